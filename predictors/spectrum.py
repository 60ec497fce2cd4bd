"""The FreMEn periodogram of irregularly sampled series over candidate periods.

For samples (t_i, s_i), i = 1..l, and candidate periods T_k the spectrum is

    c_k = (1/l) * sum_i (s_i - s_bar) * exp(-2 pi j t_i / T_k)

with amplitude A_k = |c_k| and the reference phase phi_k = atan2(im, re) where
re = sum (s - s_bar) cos(w t) and im = sum (s - s_bar) sin(w t), that is phi_k = -arg(c_k).
A component then contributes 2 A_k cos(2 pi t / T_k - phi_k) to a prediction.

It is a non-uniform discrete Fourier transform, computed with FINUFFT: type 1 when the
frequencies 1/T_k are integer multiples of one base frequency (the FreMEn and HyT-KM grids
n / T_base), type 3 for arbitrary periods; small problems use the direct sum. Every method
agrees with the direct formula to ~1e-12.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from predictors._validation import check_array_1d, check_periods, real_array

WEEK = 604800
DAY = 86400

Method = Literal["auto", "direct", "nufft"]

_DIRECT_MAX_WORK = 100_000  # l * K below which the direct sum beats FINUFFT (measured)
_DIRECT_CHUNK = 1 << 16
_NUFFT_EPS = 1e-12


def fremen_periods(longest: int = WEEK, count: int = 84) -> np.ndarray:
    """The reference candidate periods longest // k for k = 1..count (integer division)."""
    if longest <= 0 or count <= 0:
        raise ValueError(f"longest and count must be positive, got {longest}, {count}")
    return (longest // np.arange(1, count + 1)).astype(np.float64)


def frequency_grid_periods(longest: float, count: int) -> np.ndarray:
    """Periods longest / n for n = 1..count: an exact uniform frequency grid."""
    if longest <= 0 or count <= 0:
        raise ValueError(f"longest and count must be positive, got {longest}, {count}")
    return longest / np.arange(1, count + 1, dtype=np.float64)


@dataclass(frozen=True)
class Spectrum:
    """Complex FreMEn coefficients per candidate period (and per series, if several)."""

    periods: np.ndarray
    coefficients: np.ndarray  # (K,) or (K, m)
    mean: np.ndarray | float

    @property
    def amplitudes(self) -> np.ndarray:
        return np.abs(self.coefficients)

    @property
    def phases(self) -> np.ndarray:
        return -np.angle(self.coefficients)

    def strongest(self, count: int, exclude: Sequence[float] | np.ndarray = ()) -> np.ndarray:
        """Indices of the `count` largest amplitudes of a single series, largest first.

        Periods in `exclude` (seconds) are skipped. Ties keep the order of `periods`.
        """
        if self.coefficients.ndim != 1:
            raise ValueError("strongest() needs the spectrum of a single series")
        amplitude = self.amplitudes.copy()
        if len(exclude):
            amplitude[np.isin(self.periods, np.asarray(exclude, dtype=np.float64))] = -np.inf
        order = np.argsort(-amplitude, kind="stable")
        order = order[np.isfinite(amplitude[order])]
        return order[:count]


def spectrum(times: Any, values: Any, periods: Any, method: Method = "auto") -> Spectrum:
    """FreMEn spectrum of `values` sampled at `times` (unix seconds) over `periods` (seconds).

    `values` may be (l,) or (l, m) for m series sharing the sample times.
    """
    t = check_array_1d(times, "times")
    s = real_array(values, "values")
    if s.ndim not in (1, 2) or s.shape[0] != t.shape[0]:
        raise ValueError(
            f"values must have shape ({t.shape[0]},) or ({t.shape[0]}, m) to match times, "
            f"got {s.shape}"
        )
    if not np.isfinite(s).all():
        raise ValueError("values holds a non-finite value")
    T = check_periods(periods)
    if method not in ("auto", "direct", "nufft"):
        raise ValueError(f"method must be 'auto', 'direct' or 'nufft', got {method!r}")

    mean = s.mean(axis=0)
    coefficients = fourier_sums(t, s - mean, T, method) / t.shape[0]
    return Spectrum(periods=T, coefficients=coefficients, mean=mean)


def fourier_sums(
    times: np.ndarray, weights: np.ndarray, periods: np.ndarray, method: Method = "auto"
) -> np.ndarray:
    """sum_i w_i exp(-2 pi j t_i / T_k) for checked float64 inputs; (K,) or (K, m)."""
    work = times.shape[0] * periods.shape[0]
    if method == "direct" or (method == "auto" and work <= _DIRECT_MAX_WORK):
        return direct_sum(times, weights, periods)
    return _nufft_sum(times, weights, periods)


def direct_sum(times: np.ndarray, weights: np.ndarray, periods: np.ndarray) -> np.ndarray:
    """sum_i w_i exp(-2 pi j t_i / T_k) by the plain formula, in chunks of samples."""
    t0 = times.min()
    tau = times - t0
    omega = 2 * np.pi / periods
    w = weights.reshape(weights.shape[0], -1).astype(np.complex128)
    out = np.zeros((periods.shape[0], w.shape[1]), dtype=np.complex128)
    for start in range(0, tau.shape[0], _DIRECT_CHUNK):
        stop = start + _DIRECT_CHUNK
        out += np.exp(-1j * np.outer(omega, tau[start:stop])) @ w[start:stop]
    out *= _offset_phase(t0, periods)[:, None]
    return out.reshape((periods.shape[0], *weights.shape[1:]))


def _offset_phase(t0: float, periods: np.ndarray) -> np.ndarray:
    """exp(-2 pi j t0 / T) with the angle reduced modulo each period first (t0 ~ 1e9 s)."""
    return np.exp(-2j * np.pi * (np.fmod(t0, periods) / periods))


def _harmonic_numbers(periods: np.ndarray) -> tuple[float, np.ndarray] | None:
    """(T_base, n) with periods == T_base / n exactly for integers n, or None."""
    base = periods.max()
    ratio = base / periods
    n = np.rint(ratio)
    if np.all(np.abs(ratio - n) <= 1e-12 * ratio) and n.max() <= 1 << 22:
        return float(base), n.astype(np.int64)
    return None


def _nufft_sum(t: np.ndarray, weights: np.ndarray, periods: np.ndarray) -> np.ndarray:
    import finufft

    t0 = t.min()
    tau = t - t0
    w = np.zeros((weights.reshape(weights.shape[0], -1).shape[1], t.shape[0]), np.complex128)
    w.real = weights.reshape(weights.shape[0], -1).T
    harmonics = _harmonic_numbers(periods)
    if harmonics is not None:
        base, n = harmonics
        # FINUFFT folds the angles into [-pi, pi) itself; tau keeps them small enough that
        # float64 rounding stays ~1e-14 rad.
        tau *= 2 * np.pi / base
        n_max = int(n.max())
        # The fine grid of a few thousand cells stays in cache: sorting the points only costs.
        modes = finufft.nufft1d1(
            tau, w, n_modes=2 * n_max + 1, isign=-1, eps=_NUFFT_EPS, spread_sort=0
        )
        out = modes[..., n + n_max]  # mode k sits at index k + n_max
    else:
        out = finufft.nufft1d3(tau, w, 2 * np.pi / periods, isign=-1, eps=_NUFFT_EPS)
    out = np.atleast_2d(out).T * _offset_phase(t0, periods)[:, None]
    return out.reshape((periods.shape[0], *weights.shape[1:]))
