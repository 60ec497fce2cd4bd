"""FreMEn: the strongest periodic components of a series (Krajnik et al., T-RO 2017)."""

from __future__ import annotations

from numbers import Integral
from typing import Any, ClassVar

import numpy as np
from sklearn.utils._param_validation import Interval

from predictors._validation import (
    VALUE_TYPE_OPTIONS,
    check_array_1d,
    check_periods,
    check_periods_resolved,
    resolve_value_type,
)
from predictors.base import FREMEN_CLIP, TemporalModel, clip_binary
from predictors.hypertime import angles
from predictors.spectrum import fourier_sums, fremen_periods, spectrum


class FreMEn(TemporalModel):
    """p(t) = mean + sum_j 2 A_j cos(2 pi t / T_j - phi_j) over the `order` strongest periods.

    The model keeps, per candidate period, the Fourier sums of the values and of ones, so
    `partial_fit` adds samples in O(K) each and equals a batch `fit` on all of them.

    Parameters
    ----------
    order : int
        Number of periodic components; 0 is the static (mean) model.
    periods : array-like of float, optional
        Candidate periods in seconds; default the reference's 604800 // k, k = 1..84.
    value_type : {"auto", "binary", "continuous", "count"}
        Binary predictions are clipped to [0.01, 0.99] as in the reference, counts to >= 0.

    Attributes
    ----------
    periods_, amplitudes_, phases_ : ndarray of shape (order,)
        The chosen components, strongest first.
    mean_ : float
        The training mean.
    """

    name: ClassVar[str] = "fremen"
    label: ClassVar[str] = "FreMEn"
    table_rank: ClassVar[int] = 40

    _fitted_attributes = (
        "value_type_",
        "n_positions_",
        "candidate_periods_",
        "sums_",
        "n_samples_",
        "value_sum_",
        "mean_",
        "periods_",
        "amplitudes_",
        "phases_",
    )
    _fitted_dtypes: ClassVar[dict[str, np.dtype]] = {"sums_": np.dtype(np.complex128)}
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "order": [Interval(Integral, 0, None, closed="left")],
        "periods": ["array-like", None],
        "value_type": VALUE_TYPE_OPTIONS,
    }

    def __init__(self, order: int = 2, *, periods: Any = None, value_type: str = "auto"):
        self.order = order
        self.periods = periods
        self.value_type = value_type

    def fit(self, X: Any, y: Any) -> FreMEn:
        self.__dict__.pop("sums_", None)
        return self.partial_fit(X, y)

    def partial_fit(self, X: Any, y: Any) -> FreMEn:
        """Add samples; the first call fixes the candidate periods and the value type."""
        first = not hasattr(self, "sums_")
        times, _, values = self._validate_fit_data(X, y, reset=first)
        if first:
            candidates = fremen_periods() if self.periods is None else check_periods(self.periods)
            self._check_order(candidates.shape[0])
            value_type = resolve_value_type(self.value_type, values)
            check_periods_resolved(candidates, times)  # before any state is set
            self.value_type_ = value_type
            self.n_positions_ = 0
            self.candidate_periods_ = candidates
            self.sums_ = np.zeros((candidates.shape[0], 2), dtype=np.complex128)
            self.n_samples_, self.value_sum_ = 0, 0.0
        else:
            self._check_order(self.candidate_periods_.shape[0])
            resolve_value_type(self.value_type_, values)
            check_periods_resolved(self.candidate_periods_, times)
        weights = np.column_stack([values, np.ones_like(values)])
        self.sums_ += fourier_sums(times, weights, self.candidate_periods_)
        self.n_samples_ += int(values.shape[0])
        self.value_sum_ += float(values.sum())
        self._select_components()
        return self

    def predict(self, X: Any) -> np.ndarray:
        times, _ = self._check_predict_X(X)
        phi = angles(times, self.periods_) - self.phases_
        p = self.mean_ + np.cos(phi) @ (2 * self.amplitudes_)
        return clip_binary(p, self.value_type_, FREMEN_CLIP)

    @property
    def spectrum_amplitudes_(self) -> np.ndarray:
        """Amplitude of every candidate period (in `candidate_periods_` order)."""
        return np.abs(self._coefficients())

    def _coefficients(self) -> np.ndarray:
        return (self.sums_[:, 0] - self.mean_ * self.sums_[:, 1]) / self.n_samples_

    def _select_components(self) -> None:
        self.mean_ = self.value_sum_ / self.n_samples_
        coefficients = self._coefficients()
        strongest = np.argsort(-np.abs(coefficients), kind="stable")[: self.order]
        self.periods_ = self.candidate_periods_[strongest]
        self.amplitudes_ = np.abs(coefficients[strongest])
        self.phases_ = -np.angle(coefficients[strongest])

    def _check_fitted_shapes(self) -> None:
        n_candidates = self.candidate_periods_.shape[0]
        if self.sums_.shape != (n_candidates, 2):
            raise ValueError(f"sums_ has shape {self.sums_.shape}, not ({n_candidates}, 2)")
        shapes = {self.periods_.shape, self.amplitudes_.shape, self.phases_.shape}
        if len(shapes) > 1 or self.periods_.ndim != 1:
            raise ValueError(f"periods_, amplitudes_ and phases_ differ in shape: {sorted(shapes)}")
        if self.periods_.shape[0] != min(self.order, n_candidates):
            raise ValueError(
                f"it holds {self.periods_.shape[0]} components, but order is {self.order} "
                f"of {n_candidates} candidate periods"
            )

    def _work_per_time(self) -> int:
        return int(self.periods_.size)  # the chosen components; the candidates are not read

    def _check_order(self, n_candidates: int) -> None:
        if self.order > n_candidates:
            raise ValueError(f"order={self.order} exceeds the {n_candidates} candidate periods")


def fit_per_series(
    times: Any, values: Any, order: int, periods: Any = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """FreMEn of order `order` for m series sharing their sample times, all at once.

    `values` has shape (l, m). Returns (mean (m,), periods, amplitudes, phases), the last
    three of shape (m, order), each series' components strongest first: the same model as
    `FreMEn(order, periods=periods)` fitted on each column, for grids of cells (people per cell).
    """
    candidates = fremen_periods() if periods is None else check_periods(periods)
    values = np.asarray(values, dtype=np.float64)
    times = check_array_1d(times, "times")  # checked before its resolution is measured
    check_periods_resolved(candidates, times)
    result = spectrum(times, values, candidates)
    if not 0 <= order <= candidates.shape[0]:
        raise ValueError(f"order={order} must lie in [0, {candidates.shape[0]}]")
    strongest = np.argsort(-result.amplitudes, axis=0, kind="stable")[:order].T  # (m, order)
    coefficients = np.take_along_axis(result.coefficients.T, strongest, axis=1)
    return (
        np.asarray(result.mean),
        candidates[strongest],
        np.abs(coefficients),
        -np.angle(coefficients),
    )


def predict_per_series(
    times: Any, mean: np.ndarray, periods: np.ndarray, amplitudes: np.ndarray, phases: np.ndarray
) -> np.ndarray:
    """Predictions (l, m) of the models of `fit_per_series` at `times`."""
    times = np.asarray(times, dtype=np.float64)
    out = np.broadcast_to(mean, (times.shape[0], mean.shape[0])).copy()
    for j in range(periods.shape[1]):
        phi = (2 * np.pi) * (np.fmod(times[:, None], periods[None, :, j]) / periods[None, :, j])
        out += 2 * amplitudes[:, j] * np.cos(phi - phases[:, j])
    return out
