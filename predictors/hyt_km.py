"""HyT-KM: clusters in warped hypertime with an automatic number of periods and clusters."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from numbers import Integral, Real
from typing import Any, ClassVar

import numpy as np
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from predictors._hypertime_clusters import (
    COVARIANCES,
    Points,
    fit_clusters,
    gaussian_weights,
    reference_weights,
    squared_mahalanobis,
)
from predictors._threads import one_thread
from predictors._validation import check_array_1d, resolve_value_type
from predictors.base import TemporalModel
from predictors.hypertime import angles
from predictors.spectrum import Spectrum, fourier_sums, frequency_grid_periods

FOUR_WEEKS = 2419200.0
_CHUNK_FLOATS = 1 << 22  # bound on the (clusters x times x grid values) work arrays
WEIGHTS = {"reference": reference_weights, "gaussian": gaussian_weights}
NORMALISATIONS = ("auto", "cells", "samples")
# "auto" normalises binary states over the samples when they occupy less than this share of
# the cells of their span (the authors' data are sampled about once per time_step).
DENSE_SAMPLING = 0.5
# The most time cells a fit may span (8 years of minutes: ~34 MB per float64 row).
MAX_CELLS = 2**22


@dataclass(frozen=True)
class TimeBins:
    """The time cells of width `step` centred on t0 + b * step (t0 the first sample),
    b = 0..n_bins-1, and which of them hold samples; samples taken every `step` seconds sit
    on the centres."""

    centres: np.ndarray  # (B,) centre of every cell with data, ascending
    index: np.ndarray  # (n,) position of each sample's cell in `centres`
    n_bins: int  # cells spanned from the first to the last sample, with data or not
    numbers: np.ndarray  # (B,) b of every cell with data
    step: float

    @classmethod
    def from_times(cls, times, time_step: float) -> TimeBins:
        t = check_array_1d(times, "times")
        if not (np.isfinite(time_step) and time_step > 0):
            raise ValueError(f"time_step must be a positive number of seconds, got {time_step!r}")
        t0 = t.min()
        cells = (t.max() - t0) / time_step + 1
        if not cells <= MAX_CELLS:
            raise ValueError(
                f"the training times span {cells:.3g} cells of time_step = {time_step:g} s, "
                f"more than the {MAX_CELLS} HyperTimeKM allocates: raise time_step"
            )
        number = np.floor((t - t0) / time_step + 0.5).astype(np.int64)
        occupied, index = np.unique(number, return_inverse=True)
        return cls(t0 + occupied * time_step, index, int(occupied[-1]) + 1, occupied, time_step)

    @property
    def all_centres(self) -> np.ndarray:
        """(n_bins,) the centre of every cell of the span, gaps included."""
        return self.centres[0] + self.step * np.arange(self.n_bins)

    def sums(self, weights: np.ndarray) -> np.ndarray:
        """Sum of `weights` (n,) over the samples of every cell with data."""
        return np.bincount(self.index, weights=weights, minlength=self.centres.shape[0])


def residual_spectrum(bins: TimeBins, residuals, periods) -> Spectrum:
    """G(w) = mean over cells with data of S_b exp(-2 pi j w t_b), w = 1 / period.

    S_b is the sum of `residuals` (observation minus model, per sample) over cell b: for
    binary states the observed positives minus the predicted ones. `mean` is the mean S_b.
    """
    s = bins.sums(check_array_1d(residuals, "residuals"))
    periods = np.asarray(periods, dtype=np.float64)
    coefficients = fourier_sums(bins.centres, s, periods)
    return Spectrum(periods=periods, coefficients=coefficients / s.shape[0], mean=s.mean())


@dataclass(frozen=True)
class _Mixture:
    """Scaled clusters in hypertime: intensity(t[, z]) = sum_c gamma_c w(D_c)."""

    periods: np.ndarray
    centres: Points  # values (k, v) with v = 0 or 1, unit vectors (k, P, 2)
    precisions: np.ndarray  # (k, v + P, v + P)
    gammas: np.ndarray  # (k,)
    weight: str  # a key of WEIGHTS
    signed: bool  # signed angles on the circles (continuous values), else the authors' arcs

    def weights(
        self, times: np.ndarray, value_grid: np.ndarray | None
    ) -> Iterator[tuple[slice, np.ndarray]]:
        """Yield (chunk slice, weights (k, m) or (k, m, G)) over chunks of `times`."""
        k, d = self.precisions.shape[:2]
        per_time = 1 if value_grid is None else value_grid.shape[0]
        step = max(1, _CHUNK_FLOATS // (per_time * k * max(d, 1)))
        circles = Points(np.zeros((k, 0)), self.centres.units)
        for start in range(0, times.shape[0], step):
            chunk = slice(start, start + step)
            phases = angles(times[chunk], self.periods)
            arcs = Points.of(np.zeros((phases.shape[0], 0)), phases).offsets(circles, self.signed)
            yield chunk, WEIGHTS[self.weight](self._squared_distances(arcs, value_grid))

    def _squared_distances(self, arcs: np.ndarray, value_grid: np.ndarray | None):
        """D (k, m) from the arcs (k, m, P), or (k, m, G) with a value grid.

        With a value offset e, D = P_vv e^2 + 2 e (P_va . arcs) + arcs^T P_aa arcs, so the
        arcs are computed once per time, not once per time and grid value.
        """
        if value_grid is None:
            return squared_mahalanobis(arcs, self.precisions)
        value_part = self.precisions[:, 0, 0][:, None, None]
        cross = np.einsum("kmp,kp->km", arcs, self.precisions[:, 0, 1:])[:, :, None]
        quadratic = squared_mahalanobis(arcs, self.precisions[:, 1:, 1:])[:, :, None]
        offset = (value_grid[None, :] - self.centres.values[:, :1])[:, None, :]
        return value_part * offset**2 + 2 * offset * cross + quadratic

    def intensity(self, times: np.ndarray, value_grid: np.ndarray | None) -> np.ndarray:
        """Expected events per cell (n,), or per cell and grid value (n, G)."""
        shape = times.shape if value_grid is None else (times.shape[0], value_grid.shape[0])
        out = np.empty(shape)
        for chunk, w in self.weights(times, value_grid):
            out[chunk] = np.tensordot(self.gammas, w, axes=1)
        return out

    def mean(self, times: np.ndarray, value_grid: np.ndarray | None) -> np.ndarray:
        """Expected events per cell (binary), or the mean of p(z | t) over the grid."""
        if value_grid is None:
            return self.intensity(times, None)
        return _normalised(self.intensity(times, value_grid)) @ value_grid


def _gammas(counts: np.ndarray, weight_totals: np.ndarray) -> np.ndarray:
    """n_c / total weight; a cluster whose weight underflowed everywhere contributes 0."""
    return np.divide(counts, weight_totals, out=np.zeros_like(counts), where=weight_totals > 0)


def _normalised(intensity: np.ndarray) -> np.ndarray:
    """Rows of an (n, G) intensity scaled to sum to 1 (a row that underflowed: uniform)."""
    total = intensity.sum(axis=1, keepdims=True)
    uniform = np.full_like(intensity, 1.0 / intensity.shape[1])
    return np.divide(intensity, total, out=uniform, where=total > 0)


@dataclass(frozen=True)
class _Candidate:
    """A model tried during the search, with its training-grid residual statistics."""

    periods: np.ndarray
    mixture: _Mixture | None  # None: the constant model
    diff: float  # sqrt(sum over cells with data of S_b^2)
    t_sigma: float  # sum of |G| over the remaining candidate periods
    spectrum: Spectrum  # of the residual over the remaining candidate periods

    @property
    def k(self) -> int:
        return 0 if self.mixture is None else int(self.mixture.gammas.shape[0])


@dataclass(frozen=True)
class _Training:
    """The training set (values standardised if continuous) and its time grid."""

    times: np.ndarray
    values: np.ndarray
    binary: bool
    bins: TimeBins
    multiplicity: np.ndarray  # (n_bins,) weight of every cell in the gamma normalisation
    value_grid: np.ndarray | None  # continuous values: the z grid p(z | t) is taken over
    weight: str
    covariance: str
    # The events in hypertime per set of periods: every restart of a search step uses them.
    _events: dict[bytes, tuple[Points, np.ndarray]] = field(
        default_factory=dict, repr=False, compare=False
    )

    @property
    def n_events(self) -> int:
        return int(self.values.sum()) if self.binary else self.values.shape[0]

    def constant_per_cell(self) -> float:
        """The model without periods: the same prediction in every cell."""
        return float(self.values.sum() / self.multiplicity.sum())

    def score(self, periods, mixture, cell_mean: np.ndarray, remaining) -> _Candidate:
        """The candidate whose prediction in the cells with data is `cell_mean` (B,).

        S_b = (sum of y over cell b) - (samples in b) * prediction(b): with one sample per
        cell, the authors' positives minus predicted events (`fremen.py`, `chosen_period`).
        """
        residuals = self.values - cell_mean[self.bins.index]
        spectrum = residual_spectrum(self.bins, residuals, remaining)
        s = self.bins.sums(residuals)
        diff = float(np.sqrt(np.sum(s**2)))
        return _Candidate(periods, mixture, diff, float(spectrum.amplitudes.sum()), spectrum)

    def events(self, periods: np.ndarray) -> tuple[Points, np.ndarray]:
        """(the events as points in the hypertime of `periods`, the smallest variance
        allowed per dimension of their offsets), built once per set of periods."""
        key = periods.tobytes()
        if key not in self._events:
            if self.binary:
                events = self.times[self.values == 1]
                points = Points.of(np.zeros((events.shape[0], 0)), angles(events, periods))
                floor = np.empty(0)
            else:
                assert self.value_grid is not None  # continuous values always have one
                points = Points.of(self.values[:, None], angles(self.times, periods))
                floor = np.array([(self.value_grid[1] - self.value_grid[0]) ** 2 / 12])
            # The variance of a uniform spread over one time cell, as an arc on each circle.
            floor = np.concatenate([floor, (2 * np.pi * self.bins.step / periods) ** 2 / 12])
            self._events[key] = points, floor
        return self._events[key]

    def fit(self, periods: np.ndarray, k: int, remaining, rng) -> _Candidate:
        """One fit of k clusters with `periods` (the authors' `learning.py`,
        `iteration_step`, and `model.py`, `model_creation`)."""
        points, floor = self.events(periods)
        signed = not self.binary
        clusters = fit_clusters(points, k, floor, rng, self.covariance, signed)
        k = clusters.counts.shape[0]
        unscaled = _Mixture(
            periods, clusters.centres, clusters.precisions, np.ones(k), self.weight, signed
        )
        chunks = unscaled.weights(self.bins.all_centres, self.value_grid)
        if self.binary:
            w = np.concatenate([w for _, w in chunks], axis=1)
            mixture = replace(unscaled, gammas=_gammas(clusters.counts, w @ self.multiplicity))
            occupied_mean = (mixture.gammas @ w)[self.bins.numbers]
        else:
            totals = np.zeros(k)
            for chunk, w in chunks:
                totals += np.einsum("kmg,m->k", w, self.multiplicity[chunk])
            mixture = replace(unscaled, gammas=_gammas(clusters.counts, totals))
            occupied_mean = mixture.mean(self.bins.centres, self.value_grid)
        return self.score(periods, mixture, occupied_mean, remaining)


class HyperTimeKM(TemporalModel):
    """HyT-KM of the warped-hypertime paper (Krajnik et al., RA-L 2019), as the authors'
    code builds it (gestom/hypertime, `src/models/python/`).

    Events, the positive samples of binary states (every sample, its value standardised as
    a coordinate, for continuous values), are clustered in hypertime: one unit circle per
    chosen period. The time axis is cut into `time_step` cells centred on t0 + b * time_step
    (t0 the first sample) from the first to the last sample (`grid.py`,
    `time_space_positions`); a cell "has data" when it holds a sample. The steps:

    1. Candidates W = n / `longest_period`, n = 0..`n_candidates` (`fremen.py`,
       `build_frequencies`; 4 weeks down to 4 h by default).
    2. First period (`initialization.py`, `whole_initialization`): the constant model
       predicts (all events) / (all cells) in every cell. S_b = events in cell b minus the
       prediction, on the cells with data; G(w) = mean over those cells of
       S_b exp(-2 pi j w t_b); the first period is 1/w at the largest |G| (`fremen.py`,
       `chosen_period`, `max_influence`), or none if that is w = 0 (then the model is the
       training mean). w = 0 then leaves W (`learning.py`, `proposed_method`).
    3. Each new period P (`learning.py`, `proposed_method` and `step_evaluation`): P leaves
       W; periods + [P] are fitted with k = the cluster count of the last ACCEPTED model (1
       at first), then k + 1, ...: each k takes the best of `search_restarts` fits by
       T_Sigma, the sum over the remaining W of |G| of its residual, and the count grows
       while T_Sigma decreases (at most `max_clusters` and the number of events). The best
       fit's training error is diff = sqrt(sum over cells with data of S_b^2). P is
       accepted when diff is below the last accepted model's (always for the first
       period); the next P is 1/w at the largest |G| of the accepted fit's residual. The
       search stops at the first rejected period or after `max_periods`.
    4. Final model (`learning.py`, `proposed_method`): `final_restarts` fits with the
       accepted periods and cluster count, the lowest diff kept.

    One fit (`model.py`, `model_parameters`; `clustering.py`, `k_means`): k distinct random
    events as initial centres; hard assignment by the Euclidean norm of the offsets (value
    difference, arc arccos(<u, c>) per circle; see `predictors._hypertime_clusters`);
    centres are arithmetic means of the members' (cos, sin) (not renormalised) and values;
    until the summed distance changes by < 0.01, at most 100 rounds. No EM. The covariance
    of every cluster (`model.py`, `covariance_matrices`) is that of the offsets of ALL
    events from its centre (`covariance="members"`: of its own members only, as the paper's
    text says), plus a ridge of 1e-6 times its mean variance and, per dimension, the
    variance of a uniform spread over one cell ((2 pi time_step / T)^2 / 12 on a circle,
    step^2 / 12 on the value grid), so it is never singular.

    Prediction (`model.py`, `iter_over_freqs`): D_c the squared Mahalanobis norm of the
    offsets from centre c, w_c = min(1, 1/D_c)^2 (`weight="reference"`), and
    p(t) = sum_c gamma_c w_c(t) with gamma_c = n_c / (sum over every cell of the span, gaps
    included, of w_c at the cell centre) (`model.py`, `model_creation`): the expected
    events per cell, clipped to [0, 1] for binary states. The authors' data are sampled
    once per cell; binary states sampled more sparsely than `time_step` give events per
    cell, not per sample: set `time_step` to the sampling interval, or
    `normalisation="samples"` (the sum runs over the training samples instead, so the
    summed prediction over them equals the number of positives). Continuous values (the
    authors' code models events only): y is standardised (predictions do not depend on its
    units); offsets on the circles are signed angles from the centre's direction and each
    covariance is its members' by default, because unsigned arcs from a shortened mean
    vector, or one covariance of all samples, lose the link between value and phase (a
    clean daily speed rhythm was predicted flat). p(z | t) is the intensity over
    `value_bins` cell centres spanning the training range of z, normalised per time, and
    the prediction is its mean, mapped back to y's units; gamma sums over the cells and
    every grid value. Constant y or fewer than two events give the training mean. Counts
    and position columns are not supported (ValueError).

    Parameters
    ----------
    max_periods : int
        Most periods the model may use (the authors': 4).
    time_step : float
        Width of the time cells, in seconds (the authors': 60).
    longest_period : float
        Candidate periods are longest_period / n, n = 1..n_candidates (4 weeks).
    n_candidates : int
        Number of candidate frequencies besides 0 (168: periods down to 4 h).
    max_clusters : int
        Upper bound of the cluster-count search (the authors' had none).
    search_restarts, final_restarts : int
        Random restarts per cluster count in the search (3) and after it (6).
    value_bins : int
        Cells of the value grid for continuous values.
    weight : {"reference", "gaussian"}
        w_c as a function of D_c: the authors' min(1, 1/D)^2 (flat within one standard
        deviation, tails ~ 1/D^2), or exp(-D / 2).
    covariance : {"all", "members"} or None
        Each cluster's covariance from the offsets of all events (the authors' code) or of
        its members only (the paper's text); None: "all" for binary states, "members" for
        continuous values.
    normalisation : {"auto", "cells", "samples"}
        What gamma_c sums the weight over: every cell of the span (the authors') or the
        training samples; "auto": the samples for binary states that occupy less than half
        of the cells of their span (robot attempts at irregular times would otherwise be
        predicted as events per cell), else the cells.
    value_type : {"auto", "binary", "continuous"}
    random_state : int or None
        Seed of every random choice (initial centres of every restart); None draws a fresh
        one.

    Attributes
    ----------
    periods_ : ndarray (P,)
        Chosen periods in seconds, in order of selection.
    n_clusters_ : int
        Clusters of the final model; 0 for the constant model.
    centres_ : ndarray (k, v + 2P)
        Cluster centres: the standardised value (v = 1 for continuous values, else 0), then
        the (cos, sin) mean of each period.
    precisions_, gammas_ : ndarray (k, v + P, v + P), (k,)
        Inverse covariances of the offsets and scales gamma_c.
    mean_, value_scale_ : float
        The training mean and, for continuous values, the standard deviation of y (z =
        (y - mean_) / value_scale_); 1 for binary states.
    value_grid_ : ndarray (G,)
        The z grid of continuous values (empty for binary states).
    weight_ : str
        The weight function the gammas were computed with.
    training_errors_ : ndarray (P + 1,)
        diff = sqrt(sum over cells with data of S_b^2) of the accepted models with 0..P
        periods (the last one after the final restarts).

    Examples
    --------
    >>> import numpy as np
    >>> from predictors import HyperTimeKM
    >>> t = 1451865600.0 + np.arange(0, 14 * 86400, 600.0)
    >>> y = ((t % 86400) // 3600 == 9).astype(float)  # open 09:00-10:00 UTC
    >>> model = HyperTimeKM(time_step=600.0).fit(t, y)
    >>> float(model.periods_[0])
    86400.0
    >>> bool(model.predict([t[0] + 9.5 * 3600])[0] > 0.5)
    True
    """

    name: ClassVar[str] = "hyt-km"
    label: ClassVar[str] = "HyT-KM"
    table_rank: ClassVar[int] = 60

    _fitted_attributes = (
        "value_type_",
        "n_positions_",
        "mean_",
        "value_scale_",
        "periods_",
        "n_clusters_",
        "centres_",
        "precisions_",
        "gammas_",
        "value_grid_",
        "training_errors_",
        "weight_",
    )
    # The caps keep the candidate grid and the value grid's work arrays within memory.
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "max_periods": [Interval(Integral, 0, None, closed="left")],
        "time_step": [Interval(Real, 0, None, closed="neither")],
        "longest_period": [Interval(Real, 0, None, closed="neither")],
        "n_candidates": [Interval(Integral, 1, 2**20, closed="both")],
        "max_clusters": [Interval(Integral, 1, None, closed="left")],
        "search_restarts": [Interval(Integral, 1, None, closed="left")],
        "final_restarts": [Interval(Integral, 0, None, closed="left")],
        "value_bins": [Interval(Integral, 2, 2**16, closed="both")],
        "weight": [StrOptions(set(WEIGHTS))],
        "covariance": [StrOptions(set(COVARIANCES)), None],
        "normalisation": [StrOptions(set(NORMALISATIONS))],
        "value_type": [StrOptions({"auto", "binary", "continuous"})],
        "random_state": [Interval(Integral, 0, None, closed="left"), None],
    }

    def __init__(
        self,
        max_periods: int = 4,
        time_step: float = 60.0,
        longest_period: float = FOUR_WEEKS,
        n_candidates: int = 168,
        max_clusters: int = 20,
        search_restarts: int = 3,
        final_restarts: int = 6,
        value_bins: int = 100,
        weight: str = "reference",
        covariance: str | None = None,
        normalisation: str = "auto",
        value_type: str = "auto",
        random_state: int | None = 0,
    ):
        self.max_periods = max_periods
        self.time_step = time_step
        self.longest_period = longest_period
        self.n_candidates = n_candidates
        self.max_clusters = max_clusters
        self.search_restarts = search_restarts
        self.final_restarts = final_restarts
        self.value_bins = value_bins
        self.weight = weight
        self.covariance = covariance
        self.normalisation = normalisation
        self.value_type = value_type
        self.random_state = random_state

    def fit(self, X, y) -> HyperTimeKM:
        times, _, values = self._validate_fit_data(X, y)
        value_type = resolve_value_type(self.value_type, values)
        # In time order (ties by value) the random choices do not depend on the row order.
        order = np.lexsort((values, times))
        times, values = times[order], values[order]
        binary = value_type == "binary"
        mean, scale = _location_and_scale(values, binary)
        z = values if binary else (values - mean) / scale
        bins = TimeBins.from_times(times, float(self.time_step))
        normalisation = self.normalisation
        if normalisation == "auto":
            sparse = bins.numbers.size < DENSE_SAMPLING * bins.n_bins
            normalisation = "samples" if binary and sparse else "cells"
        if normalisation == "cells":
            multiplicity = np.ones(bins.n_bins)
        else:
            multiplicity = np.zeros(bins.n_bins)
            multiplicity[bins.numbers] = np.bincount(bins.index)
        training = _Training(
            times=times,
            values=z,
            binary=binary,
            bins=bins,
            multiplicity=multiplicity,
            value_grid=None if binary else self._value_grid(z),
            weight=self.weight,
            covariance=self.covariance or ("all" if binary else "members"),
        )
        rng = np.random.default_rng(self.random_state)
        # Many small products and transforms: threads (BLAS, FINUFFT's OpenMP) only add
        # overhead, and much of it when the cores are busy.
        with one_thread():
            model, errors = self._search(training, rng)

        self.value_type_ = value_type
        self.n_positions_ = 0
        self.mean_, self.value_scale_ = mean, scale
        self.periods_ = model.periods
        self.training_errors_ = np.array(errors)
        self.weight_ = self.weight
        self.value_grid_ = np.empty(0) if training.value_grid is None else training.value_grid
        if model.mixture is None:
            v = 0 if binary else 1
            self.n_clusters_ = 0
            self.centres_, self.precisions_ = np.empty((0, v)), np.empty((0, v, v))
            self.gammas_ = np.empty(0)
        else:
            self.n_clusters_ = model.k
            self.centres_ = model.mixture.centres.flat()
            self.precisions_ = model.mixture.precisions
            self.gammas_ = model.mixture.gammas
        return self

    def predict(self, X) -> np.ndarray:
        """p(state = 1 | t) in [0, 1] for binary states, the mean of p(a | t) otherwise."""
        times, _ = self._check_predict_X(X)
        if self.n_clusters_ == 0:
            return np.full(times.shape[0], self.mean_)
        if self.value_type_ == "binary":
            return np.clip(self._mixture().intensity(times, None), 0.0, 1.0)
        return self.mean_ + self.value_scale_ * self._mixture().mean(times, self.value_grid_)

    def predict_distribution(self, X, grid) -> np.ndarray:
        """p(a | t) over the values `grid`, shape (n, len(grid)), rows summing to 1.

        For binary states `grid` must be [0, 1] and the columns are [1 - p, p].
        """
        check_is_fitted(self)
        grid = check_array_1d(grid, "grid")
        if self.value_type_ == "binary":
            return self._binary_distribution(X, grid)
        times, _ = self._check_predict_X(X)
        if self.n_clusters_ == 0:
            out = np.zeros((times.shape[0], grid.shape[0]))
            out[:, np.argmin(np.abs(grid - self.mean_))] = 1.0
            return out
        z_grid = (grid - self.mean_) / self.value_scale_
        return _normalised(self._mixture().intensity(times, z_grid))

    def _mixture(self) -> _Mixture:
        centres = Points.from_flat(self.centres_, self.centres_.shape[1] - 2 * self.periods_.size)
        signed = self.value_type_ != "binary"
        return _Mixture(
            self.periods_, centres, self.precisions_, self.gammas_, self.weight_, signed
        )

    def _search(self, training: _Training, rng: np.random.Generator):
        """The final model and the diffs of the accepted models with 0, 1, ... periods."""
        candidates = frequency_grid_periods(float(self.longest_period), self.n_candidates)
        constant = np.full(training.bins.centres.shape[0], training.constant_per_cell())
        model = training.score(np.empty(0), None, constant, candidates)
        errors = [model.diff]
        if np.ptp(training.values) == 0 or training.n_events < 2 or self.max_periods == 0:
            return model, errors
        # The first period may be none: w = 0 (the residual's mean) is the strongest.
        strongest = int(np.argmax(model.spectrum.amplitudes))
        if abs(model.spectrum.mean) >= model.spectrum.amplitudes[strongest]:
            return model, errors
        period, remaining, k = candidates[strongest], candidates, 1
        while True:
            remaining = remaining[remaining != period]
            periods = np.append(model.periods, period)
            trial = self._search_clusters(training, periods, k, remaining, rng)
            if model.mixture is not None and trial.diff >= model.diff:
                break
            model, k = trial, trial.k
            errors.append(model.diff)
            if model.periods.shape[0] >= self.max_periods or remaining.shape[0] == 0:
                break
            period = remaining[int(np.argmax(model.spectrum.amplitudes))]
        fits = [training.fit(model.periods, k, remaining, rng) for _ in range(self.final_restarts)]
        if fits:
            model = min(fits, key=lambda c: c.diff)
            errors[-1] = model.diff
        return model, errors

    def _search_clusters(
        self, training: _Training, periods: np.ndarray, k: int, remaining, rng
    ) -> _Candidate:
        """The best fit of `periods` by T_Sigma, counting clusters up from k."""
        most = min(self.max_clusters, training.n_events)

        def best_of(count: int) -> _Candidate:
            fits = [
                training.fit(periods, count, remaining, rng) for _ in range(self.search_restarts)
            ]
            return min(fits, key=lambda c: c.t_sigma)

        count = min(k, most)
        best = best_of(count)
        while count < most:
            count += 1
            trial = best_of(count)
            if trial.t_sigma >= best.t_sigma:
                break
            best = trial
        return best

    def _value_grid(self, values: np.ndarray) -> np.ndarray:
        low, high = values.min(), values.max()
        step = (high - low) / self.value_bins
        return low + (np.arange(self.value_bins) + 0.5) * step


def _location_and_scale(values: np.ndarray, binary: bool) -> tuple[float, float]:
    """(mean, standard deviation) of y, computed without overflow; scale 1 for binary
    states or constant y."""
    if binary:
        return float(values.mean()), 1.0
    top = float(np.max(np.abs(values)))
    if top == 0:
        return 0.0, 1.0
    unit = values / top
    mean, std = float(unit.mean()) * top, float(unit.std()) * top
    if not (np.isfinite(mean) and np.isfinite(std)):
        raise ValueError(f"y is too large to standardise (largest |y| = {top:.3g})")
    return mean, std if std > 0 else 1.0
