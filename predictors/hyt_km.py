"""HyT-KM: clusters in warped hypertime with an automatic number of periods and clusters."""

from __future__ import annotations

from dataclasses import dataclass, replace
from numbers import Integral, Real
from typing import Any, ClassVar

import numpy as np
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted
from threadpoolctl import threadpool_limits

from predictors._hypertime_clusters import (
    Clusters,
    differences,
    fit_clusters,
    gaussian_weights,
    reference_weights,
    squared_mahalanobis,
)
from predictors._validation import check_array_1d, resolve_value_type
from predictors.base import TemporalModel
from predictors.hypertime import angles
from predictors.spectrum import Spectrum, fourier_sums, frequency_grid_periods

FOUR_WEEKS = 2419200.0
_CHUNK_FLOATS = 1 << 22  # bound on the (points x clusters x dims) work arrays
WEIGHTS = {"reference": reference_weights, "gaussian": gaussian_weights}


@dataclass(frozen=True)
class TimeBins:
    """The time bins of width `time_step` centred on t0 + b * time_step (t0 the first sample)
    that hold at least one sample; samples taken every `time_step` seconds sit on the
    centres."""

    centres: np.ndarray  # (B,) centre of every bin with data, ascending
    index: np.ndarray  # (n,) position of each sample's bin in `centres`
    n_bins: int  # bins spanned from the first to the last sample, with data or not

    @classmethod
    def from_times(cls, times, time_step: float) -> TimeBins:
        t = check_array_1d(times, "times")
        if not (np.isfinite(time_step) and time_step > 0):
            raise ValueError(f"time_step must be a positive number of seconds, got {time_step!r}")
        t0 = t.min()
        number = np.floor((t - t0) / time_step + 0.5).astype(np.int64)
        occupied, index = np.unique(number, return_inverse=True)
        return cls(t0 + occupied * time_step, index, int(occupied[-1]) + 1)

    def sums(self, weights: np.ndarray) -> np.ndarray:
        """Sum of `weights` (n,) over the samples of every bin with data."""
        return np.bincount(self.index, weights=weights, minlength=self.centres.shape[0])


def residual_spectrum(bins: TimeBins, residuals, periods) -> Spectrum:
    """G(w) = mean over bins with data of S_b exp(-2 pi j w t_b), w = 1 / period.

    S_b is the sum of `residuals` (observation minus model, per sample) over bin b: for
    binary states the observed positives minus the predicted ones. `mean` is the mean S_b.
    """
    s = bins.sums(check_array_1d(residuals, "residuals"))
    periods = np.asarray(periods, dtype=np.float64)
    coefficients = fourier_sums(bins.centres, s, periods)
    return Spectrum(periods=periods, coefficients=coefficients / s.shape[0], mean=s.mean())


@dataclass(frozen=True)
class _Mixture:
    """Scaled clusters in hypertime: intensity(t[, a]) = sum_c gamma_c w(D_c)."""

    periods: np.ndarray
    centres: np.ndarray  # (k, d): value dimensions first, then one angle per period
    precisions: np.ndarray  # (k, d, d)
    gammas: np.ndarray  # (k,)
    weight: str  # a key of WEIGHTS

    @property
    def n_value_dims(self) -> int:
        return self.centres.shape[1] - self.periods.shape[0]

    def weights(self, times: np.ndarray, value_grid: np.ndarray | None):
        """Yield (chunk slice, weights (k, m) or (k, m, G)) over chunks of `times`."""
        k, d = self.centres.shape
        per_time = 1 if value_grid is None else value_grid.shape[0]
        step = max(1, _CHUNK_FLOATS // (per_time * k * max(d, 1)))
        for start in range(0, times.shape[0], step):
            chunk = slice(start, start + step)
            phases = angles(times[chunk], self.periods)
            angular = differences(phases, self.centres[:, self.n_value_dims :], 0)
            yield chunk, WEIGHTS[self.weight](self._squared_distances(angular, value_grid))

    def _squared_distances(self, angular: np.ndarray, value_grid: np.ndarray | None):
        """D (k, m) from the angular offsets (k, m, P), or (k, m, G) with a value grid.

        With a value offset e, D = P_vv e^2 + 2 e (P_va . angular) + angular^T P_aa angular,
        so the angles are wrapped once per time, not once per time and grid value.
        """
        if value_grid is None:
            return squared_mahalanobis(angular, self.precisions)
        value_part = self.precisions[:, 0, 0][:, None, None]
        cross = np.einsum("kmp,kp->km", angular, self.precisions[:, 0, 1:])[:, :, None]
        quadratic = squared_mahalanobis(angular, self.precisions[:, 1:, 1:])[:, :, None]
        offset = (value_grid[None, :] - self.centres[:, :1])[:, None, :]
        return value_part * offset**2 + 2 * offset * cross + quadratic

    def intensity(self, times: np.ndarray, value_grid: np.ndarray | None) -> np.ndarray:
        """Expected events per sample (n,), or per sample and grid value (n, G)."""
        shape = times.shape if value_grid is None else (times.shape[0], value_grid.shape[0])
        out = np.empty(shape)
        for chunk, w in self.weights(times, value_grid):
            out[chunk] = np.tensordot(self.gammas, w, axes=1)
        return out


def _scaled_mixture(
    periods: np.ndarray,
    clusters: Clusters,
    weight: str,
    times: np.ndarray,
    value_grid: np.ndarray | None,
) -> tuple[_Mixture, np.ndarray]:
    """The mixture with gamma_c = n_c / (sum of w_c over every training sample [x grid
    value]), and its predicted mean at the training samples."""
    k = clusters.counts.shape[0]
    unscaled = _Mixture(periods, clusters.centres, clusters.precisions, np.ones(k), weight)
    if value_grid is None:
        w = np.concatenate([w for _, w in unscaled.weights(times, None)], axis=1)
        mixture = replace(unscaled, gammas=_gammas(clusters.counts, w.sum(axis=1)))
        return mixture, np.clip(mixture.gammas @ w, 0.0, 1.0)
    totals = np.zeros(k)
    for _, w in unscaled.weights(times, value_grid):
        totals += w.reshape(k, -1).sum(axis=1)
    mixture = replace(unscaled, gammas=_gammas(clusters.counts, totals))
    return mixture, _predicted_mean(mixture, times, False, value_grid)


def _gammas(counts: np.ndarray, weight_totals: np.ndarray) -> np.ndarray:
    """n_c / total weight; a cluster whose weight underflowed everywhere contributes 0."""
    return np.divide(counts, weight_totals, out=np.zeros_like(counts), where=weight_totals > 0)


@dataclass(frozen=True)
class _Candidate:
    """A model tried during the search, with its training-grid residual statistics."""

    periods: np.ndarray
    mixture: _Mixture | None  # None: the constant model
    rms: float
    t_sigma: float
    spectrum: Spectrum


@dataclass(frozen=True)
class _Training:
    """The training set with everything the search evaluates models on."""

    times: np.ndarray
    values: np.ndarray
    binary: bool
    bins: TimeBins
    candidates: np.ndarray
    value_grid: np.ndarray | None  # continuous values: the grid p(a | t) is taken over
    time_step: float
    em_iterations: int
    weight: str

    @property
    def n_events(self) -> int:
        return int(self.values.sum()) if self.binary else self.values.shape[0]

    def score(self, periods: np.ndarray, mixture: _Mixture | None, mean: np.ndarray) -> _Candidate:
        """The candidate with the residual statistics of its `mean` at the training samples."""
        spectrum = residual_spectrum(self.bins, self.values - mean, self.candidates)
        rms = float(np.sqrt(np.mean(self.bins.sums(self.values - mean) ** 2)))
        return _Candidate(periods, mixture, rms, float(spectrum.amplitudes.sum()), spectrum)

    def fit(self, periods: np.ndarray, k: int, rng: np.random.Generator) -> _Candidate:
        if self.binary:
            points = angles(self.times[self.values == 1], periods)
            floor = np.empty(0)
        else:
            points = np.column_stack([self.values, angles(self.times, periods)])
            floor = np.array([(self.value_grid[1] - self.value_grid[0]) ** 2 / 12])
        # The variance of a uniform spread over one time bin, as an angle on each circle.
        floor = np.concatenate([floor, (2 * np.pi * self.time_step / periods) ** 2 / 12])
        n_value_dims = points.shape[1] - periods.shape[0]
        clusters = fit_clusters(points, k, n_value_dims, floor, rng, self.em_iterations)
        mixture, mean = _scaled_mixture(periods, clusters, self.weight, self.times, self.value_grid)
        return self.score(periods, mixture, mean)


def _predicted_mean(
    mixture: _Mixture, times: np.ndarray, binary: bool, value_grid: np.ndarray | None
) -> np.ndarray:
    if binary:
        return np.clip(mixture.intensity(times, None), 0.0, 1.0)
    p = _normalised(mixture.intensity(times, value_grid))
    return p @ value_grid


def _normalised(intensity: np.ndarray) -> np.ndarray:
    """Rows of an (n, G) intensity scaled to sum to 1 (a row that underflowed: uniform)."""
    total = intensity.sum(axis=1, keepdims=True)
    uniform = np.full_like(intensity, 1.0 / intensity.shape[1])
    return np.divide(intensity, total, out=uniform, where=total > 0)


class HyperTimeKM(TemporalModel):
    """HyT-KM of the warped-hypertime paper (Krajnik et al., RA-L 2019).

    Events (the positive samples of binary states; every sample, with its value as a
    coordinate, for continuous values) are clustered in hypertime: one circle per chosen
    period. The model adds periods and clusters while they help:

    1. h = 0 is the training mean (binary) or a mixture over the values alone (continuous).
    2. The residual of the current model (observation minus predicted mean, per sample) is
       summed into `time_step` bins centred on t0 + b * time_step, t0 the first sample.
       Its spectrum G over the candidate frequencies n / `longest_period`,
       n = 1..`n_candidates`, is averaged over the bins with data (`residual_spectrum`).
       The reference's frequency 0 is left out: the gamma scaling below makes the
       residual's mean ~0.
    3. The next period is the strongest |G| not yet in the model.
    4. The number of clusters starts at 1 for every set of periods; n + 1 clusters replace
       n while T_Sigma (the sum of |G| of the residual over all candidates, the chosen
       periods included) decreases, each n taking the best of `search_restarts` random
       restarts by T_Sigma; at most `max_clusters` and at least two events per cluster.
    5. A period is kept while the training-grid RMS error sqrt(mean over bins of S_b^2)
       strictly decreases against the previous model; at most `max_periods`.
    6. `final_restarts` more fits with the final periods and cluster count; the lowest
       training RMS among them and the search's model is kept.

    One fit of n clusters: k-means++ seeding and Lloyd iterations with the paper's
    distance (Euclidean on value dimensions, standardised for this step only; the arc
    between the points on each unit circle); clusters with fewer than two members are
    dissolved into their nearest neighbour. Then EM of a Gaussian mixture in the
    difference coordinates (value offsets and signed angles from the centre), up to
    `em_iterations` rounds. Centres are weighted means (circular means for angles); each
    covariance is the responsibility-weighted second moment of its own members' offsets
    about its centre (as the paper says; the reference code used all positives for every
    cluster), plus 1e-6 * trace / dim times the identity plus, per dimension, the variance
    of a uniform spread over one grid cell ((2 pi time_step / T)^2 / 12 on a circle,
    step^2 / 12 on the value grid), so it is never singular. A cluster whose
    responsibility drops below two members is removed.

    Prediction: intensity(t[, a]) = sum_c gamma_c w_c with (by default) the reference
    weight w_c = min(1, 1/D_c)^2, D_c the squared Mahalanobis distance, and
    gamma_c = n_c / sum of w_c over the training grid. The grid here is the set of
    training samples (times, times every value-grid point for continuous values): bins
    without data (gaps in the recording) do not dilute gamma, and the summed binary
    prediction over the training samples equals the number of positives before clipping
    (the paper's gamma scaling). Binary: p(t) = intensity clipped to [0, 1]. Continuous: p(a | t) is
    the intensity normalised over `value_bins` cell centres spanning the training range
    and the prediction is its mean. Constant y, or fewer than two events, give the
    constant training mean. Counts and position columns are not supported (ValueError).

    Parameters
    ----------
    max_periods : int
        Most periods the model may use (reference: 4).
    time_step : float
        Width of the time bins of the residual spectrum and of the RMS error, in seconds.
    longest_period : float
        Candidate periods are longest_period / n, n = 1..n_candidates.
    n_candidates : int
        Number of candidate frequencies (reference: 168, i.e. down to 4 h).
    max_clusters : int
        Upper bound of the cluster-count search.
    search_restarts, final_restarts : int
        Random restarts per cluster count in the search (3) and after it (6).
    em_iterations : int
        Most EM rounds after k-means (0: k-means clusters with their covariances).
    value_bins : int
        Cells of the value grid for continuous values.
    weight : {"reference", "gaussian"}
        w_c as a function of D_c: the reference's min(1, 1/D)^2 (flat within one standard
        deviation, tails ~ 1/D^2), or exp(-D / 2), the shape of the fitted clusters.
        Summing flat tops overstates overlapping clusters: on the recorded door the
        reference weight predicts > 0.9 where the training door was open 63 % of the
        time, the Gaussian is better calibrated and has lower test errors.
    value_type : {"auto", "binary", "continuous"}
    random_state : int or None
        Seed of every random choice (k-means++ seeds, restarts); None draws a fresh one.

    Attributes
    ----------
    periods_ : ndarray (P,)
        Chosen periods in seconds, in order of selection.
    n_clusters_ : int
        Clusters of the final model; 0 for the constant model.
    centres_, precisions_, gammas_ : ndarray (k, d), (k, d, d), (k,)
        Cluster centres (value dimensions first, then one angle per period), inverse
        covariances and scales gamma_c.
    mean_ : float
        The training mean.
    weight_ : str
        The weight function the gammas were computed with.
    training_errors_ : ndarray (P + 1,)
        Training-grid RMS error sqrt(mean over bins of S_b^2) of the kept models with
        0..P periods (the last one after the final restarts).
    """

    name: ClassVar[str] = "hyt-km"
    label: ClassVar[str] = "HyT-KM"

    _fitted_attributes = (
        "value_type_",
        "n_positions_",
        "mean_",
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
        "em_iterations": [Interval(Integral, 0, None, closed="left")],
        "value_bins": [Interval(Integral, 2, 2**16, closed="both")],
        "weight": [StrOptions(set(WEIGHTS))],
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
        em_iterations: int = 20,
        value_bins: int = 100,
        weight: str = "reference",
        value_type: str = "auto",
        random_state: int | None = None,
    ):
        self.max_periods = max_periods
        self.time_step = time_step
        self.longest_period = longest_period
        self.n_candidates = n_candidates
        self.max_clusters = max_clusters
        self.search_restarts = search_restarts
        self.final_restarts = final_restarts
        self.em_iterations = em_iterations
        self.value_bins = value_bins
        self.weight = weight
        self.value_type = value_type
        self.random_state = random_state

    def fit(self, X, y) -> HyperTimeKM:
        times, _, values = self._validate_fit_data(X, y)
        value_type = resolve_value_type(self.value_type, values)
        # In time order (ties by value) the random choices do not depend on the row order.
        order = np.lexsort((values, times))
        times, values = times[order], values[order]
        binary = value_type == "binary"
        value_grid = None if binary else self._value_grid(values)
        training = _Training(
            times=times,
            values=values,
            binary=binary,
            bins=TimeBins.from_times(times, float(self.time_step)),
            candidates=frequency_grid_periods(float(self.longest_period), self.n_candidates),
            value_grid=value_grid,
            time_step=float(self.time_step),
            em_iterations=self.em_iterations,
            weight=self.weight,
        )
        rng = np.random.default_rng(self.random_state)
        model = training.score(np.empty(0), None, np.full(values.shape[0], values.mean()))
        errors = [model.rms]
        if np.ptp(values) > 0 and training.n_events >= 2:
            # Many small products and transforms: threads (BLAS, FINUFFT's OpenMP) only add
            # overhead, and much of it when the cores are busy.
            with threadpool_limits(limits=1):
                model, errors = self._search(training, model, rng)

        self.value_type_ = value_type
        self.n_positions_ = 0
        self.mean_ = float(values.mean())
        self.periods_ = model.periods
        self.training_errors_ = np.array(errors)
        self.weight_ = self.weight
        self.value_grid_ = np.empty(0) if value_grid is None else value_grid
        if model.mixture is None:
            d = 0 if binary else 1
            self.n_clusters_ = 0
            self.centres_, self.precisions_ = np.empty((0, d)), np.empty((0, d, d))
            self.gammas_ = np.empty(0)
        else:
            self.n_clusters_ = int(model.mixture.gammas.shape[0])
            self.centres_ = model.mixture.centres
            self.precisions_ = model.mixture.precisions
            self.gammas_ = model.mixture.gammas
        return self

    def predict(self, X) -> np.ndarray:
        """p(state = 1 | t) in [0, 1] for binary states, the mean of p(a | t) otherwise."""
        times, _ = self._check_predict_X(X)
        if self.n_clusters_ == 0:
            return np.full(times.shape[0], self.mean_)
        binary = self.value_type_ == "binary"
        return _predicted_mean(self._mixture(), times, binary, self.value_grid_)

    def predict_distribution(self, X, grid) -> np.ndarray:
        """p(a | t) over the values `grid`, shape (n, len(grid)), rows summing to 1.

        For binary states `grid` must be [0, 1] and the columns are [1 - p, p].
        """
        check_is_fitted(self)
        grid = check_array_1d(grid, "grid")
        if self.value_type_ == "binary":
            if not np.array_equal(grid, [0.0, 1.0]):
                raise ValueError(f"grid must be [0, 1] for binary states, got {grid.tolist()}")
            p = self.predict(X)
            return np.column_stack([1.0 - p, p])
        times, _ = self._check_predict_X(X)
        if self.n_clusters_ == 0:
            out = np.zeros((times.shape[0], grid.shape[0]))
            out[:, np.argmin(np.abs(grid - self.mean_))] = 1.0
            return out
        return _normalised(self._mixture().intensity(times, grid))

    def _mixture(self) -> _Mixture:
        return _Mixture(self.periods_, self.centres_, self.precisions_, self.gammas_, self.weight_)

    def _search(
        self, training: _Training, constant: _Candidate, rng: np.random.Generator
    ) -> tuple[_Candidate, list[float]]:
        """The model with the periods and clusters the search keeps, and the training RMS
        of the kept models with 0, 1, ... periods."""
        model = constant if training.binary else self._search_clusters(training, [], rng)
        errors = [model.rms]
        while model.periods.shape[0] < self.max_periods:
            strongest = model.spectrum.strongest(1, exclude=model.periods)
            if strongest.shape[0] == 0:
                break
            periods = [*model.periods, training.candidates[strongest[0]]]
            candidate = self._search_clusters(training, periods, rng)
            if candidate.rms >= model.rms:
                break
            model = candidate
            errors.append(model.rms)
        if model.mixture is None:
            return model, errors
        k = model.mixture.gammas.shape[0]
        restarts = [training.fit(model.periods, k, rng) for _ in range(self.final_restarts)]
        model = min([model, *restarts], key=lambda c: c.rms)
        errors[-1] = model.rms
        return model, errors

    def _search_clusters(
        self, training: _Training, periods: list[float], rng: np.random.Generator
    ) -> _Candidate:
        periods = np.asarray(periods, dtype=np.float64)

        def best_of(k: int) -> _Candidate:
            fits = [training.fit(periods, k, rng) for _ in range(self.search_restarts)]
            return min(fits, key=lambda c: c.t_sigma)

        k, best = 1, best_of(1)
        while k < self.max_clusters and 2 * (k + 1) <= training.n_events:
            trial = best_of(k + 1)
            if trial.t_sigma >= best.t_sigma:
                break
            k, best = k + 1, trial
        return best

    def _value_grid(self, values: np.ndarray) -> np.ndarray:
        low, high = values.min(), values.max()
        step = (high - low) / self.value_bins
        return low + (np.arange(self.value_bins) + 0.5) * step
