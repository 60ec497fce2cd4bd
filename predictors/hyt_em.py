"""HyT-EM: Gaussian mixtures over space x warped hypertime (Krajnik et al., RA-L 2019)."""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any, ClassVar

import numpy as np
from scipy.special import expit
from scipy.stats import poisson
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from predictors._gmm import Mixture, fit_mixture, log_sum_exp
from predictors._threads import one_thread
from predictors._validation import (
    VALUE_TYPE_OPTIONS,
    check_array_1d,
    check_periods,
    check_periods_resolved,
    resolve_value_type,
)
from predictors.base import TemporalModel
from predictors.hypertime import hypertime_features
from predictors.spectrum import fremen_periods, spectrum

BINARY, VALUE, INTENSITY = "binary", "value", "intensity"
VALIDATION_BLOCKS = 5  # stretches of the recording with a held-out end each


@dataclass
class _Round:
    """One model of the period search: its periods, mixtures and calibration."""

    kind: str
    periods: list[float]
    mixtures: list[Mixture]
    gamma: float = 1.0
    class_counts: np.ndarray = field(default_factory=lambda: np.zeros(2))
    value_mean: float = 0.0
    value_std: float = 1.0


class HyperTimeEM(TemporalModel):
    """HyT-EM_k: mixtures of k Gaussians over (value, position, cos 2 pi t/T_1, sin ..., ...).

    The period search follows the paper: start with `initial_periods` (none by default),
    fit, take the strongest FreMEn period of the training residual (prediction - y) not yet
    in the model, extend the hypertime by its circle and refit, while the training error
    decreases and at most `max_periods` times; the last model whose error decreased is kept.
    The training error of a mixture almost always decreases with another period, so on a
    short recording the search keeps periods that only fit its noise. With
    `selection="validation"` the recording is cut in time into 5 stretches, the last
    `validation_fraction` of each is held out, the search is run on the rest, and of its
    rounds (no period, the first period, the first two, ...) the one with the lowest squared
    error on the held-out samples is kept: when no period helps on data the search did not
    see, the model keeps none (the class frequency or mean, as Mean). The model with the
    chosen periods is then fitted again on all the samples.

    Three kinds of data, chosen by `value_type` and the columns of X:

    - Binary states: one mixture over the (position, hypertime) of the positives (y = 1) and
      one over the negatives; p = gamma P e^La / (P e^La + N e^Lb) with class counts P, N and
      log-likelihoods La, Lb, clipped to [0, 1]; gamma makes the mean prediction over the
      training samples equal the training mean. The value coordinate the reference also put
      in these vectors is constant within a class and is left out (it only adds a degenerate
      direction). The search stops early when a class has no more samples than k.
    - Continuous values (and counts without positions): one mixture over
      (z, position, hypertime), z the standardised value; `predict` is E[y | x, t] in closed
      form (Gaussian conditioning) times gamma; `predict_distribution` is the normalised
      mixture density on a value grid.
    - Counts at positions (`value_type="count"` and position columns, e.g. people per cell):
      an intensity model. One mixture over (position, time_scale * hypertime) of the samples
      weighted by their counts; the prediction is gamma times the density, gamma making the
      predicted and observed training totals agree. The reference used time_scale = 10 and
      seeded the periods 86400 and 604800 for people.

    Mixtures are fitted on distinct vectors weighted by multiplicity, with a covariance ridge
    `reg_covar`, from the most compact of 10 k-means++ starts (as OpenCV's EM); see
    `predictors._gmm`. EM finds different optima from different starts, and on the door data
    those differ in test error by up to 10 %: each round is therefore fitted `n_init` times
    and the fit with the lowest training error (the search's own criterion) is kept.

    Parameters
    ----------
    n_components : int
        k, the Gaussians per mixture.
    max_periods : int
        Most periods in the model (each adds a cos/sin pair of dimensions).
    periods : array-like, optional
        Candidate periods (s); default the FreMEn reference set 604800 // k, k = 1..84.
    value_type : {"auto", "binary", "continuous", "count"}
    initial_periods : array-like, optional
        Periods in the model before the search starts.
    time_scale : float
        Radius of the hypertime circles of the intensity model, against positions in metres.
    max_iter, tol, reg_covar : EM iterations, relative log-likelihood tolerance and
        covariance ridge. EM stops when the weighted mean log-likelihood changes by less
        than tol * max(1, |log-likelihood|). 1e-3 (scikit-learn's magnitude) needs a quarter
        of the rounds on the door (94 against 408 for k = 5, files 0..6: 0.4329 against
        0.4799), but in the door grid (3 restarts) k = 2 and 3 lose (best 0.4447 against
        0.4354), so the default stays 1e-6.
    n_init : int
        Fits per round of the search (restarts), the lowest training error kept.
    random_state : int
        Seed of the k-means++ initialisation.
    selection : {"training", "validation"}
        What chooses the periods: the training error (the paper's), or the error on
        held-out samples. Measured with the reproduce grids (k = 1..5, 3 restarts, sum of
        MSE of the best k, paper / held-out protocol), training -> validation: presence
        Witham office 2.424 -> 2.004 / 2.665 -> 2.004 (Hist_24: 2.036), Brayford 3.657 ->
        2.837 / 4.184 -> 2.837, Aruba 3.102 -> 3.123 / 3.102 -> 3.123; but door greg
        0.4354 -> 0.4519 / 0.3744 -> 0.4102, tom 0.2148 -> 0.2048 / 0.1850 -> 0.2987,
        velocity 0.0368 -> 0.0395 / 0.0299 -> 0.0300. On the pedestrians (intensity
        model, seeded with 86400, up to 5 periods, sum over the 9 grids) "validation" keeps
        the daily period alone for every k (k = 3: 183.95, as max_periods=1) where
        "training" adds sub-daily periods (184.50). The door loses, so the default stays
        "training"; "validation" helps where the training error keeps periods that do not
        carry over (the presence recordings of Witham office and Brayford).
    validation_fraction : float
        The share of the samples held out by `selection="validation"` (the end of each of
        5 stretches of the recording).

    Attributes
    ----------
    periods_ : ndarray
        The periods kept by the search.
    training_errors_ : ndarray
        The training squared error of each kept round (one entry, the final model's, with
        `selection="validation"`).
    selection_errors_ : ndarray
        The criterion that chose the periods, per round of the search: the training errors,
        or the squared errors on the held-out samples (the lowest one chose the periods).
    """

    name: ClassVar[str] = "hyt-em"
    label: ClassVar[str] = "HyT-EM"
    table_rank: ClassVar[int] = 50
    takes_positions: ClassVar[bool] = True

    _fitted_attributes = (
        "value_type_",
        "n_positions_",
        "kind_",
        "periods_",
        "training_errors_",
        "selection_errors_",
        "class_counts_",
        "gamma_",
        "value_mean_",
        "value_std_",
        "mixture_weights_",
        "mixture_means_",
        "mixture_covariances_",
    )
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "n_components": [Interval(Integral, 1, None, closed="left")],
        "max_periods": [Interval(Integral, 0, None, closed="left")],
        "periods": ["array-like", None],
        "value_type": VALUE_TYPE_OPTIONS,
        "initial_periods": ["array-like", None],
        "time_scale": [Interval(Real, 0, None, closed="neither")],
        "max_iter": [Interval(Integral, 0, None, closed="left")],
        "tol": [Interval(Real, 0, None, closed="left")],
        "reg_covar": [Interval(Real, 0, None, closed="neither")],
        "n_init": [Interval(Integral, 1, None, closed="left")],
        "random_state": [Interval(Integral, 0, None, closed="left"), None],
        "selection": [StrOptions({"training", "validation"})],
        "validation_fraction": [Interval(Real, 0, 1, closed="neither")],
    }

    def __init__(
        self,
        n_components: int = 2,
        max_periods: int = 5,
        periods=None,
        value_type: str = "auto",
        initial_periods=None,
        time_scale: float = 10.0,
        max_iter: int = 100,
        tol: float = 1e-6,
        reg_covar: float = 1e-6,
        n_init: int = 1,
        random_state: int = 0,
        selection: str = "training",
        validation_fraction: float = 0.2,
    ):
        self.n_components = n_components
        self.max_periods = max_periods
        self.periods = periods
        self.value_type = value_type
        self.initial_periods = initial_periods
        self.time_scale = time_scale
        self.max_iter = max_iter
        self.tol = tol
        self.reg_covar = reg_covar
        self.n_init = n_init
        self.random_state = random_state
        self.selection = selection
        self.validation_fraction = validation_fraction

    def fit(self, X, y) -> HyperTimeEM:
        times, positions, values = self._validate_fit_data(X, y)
        candidates = fremen_periods() if self.periods is None else check_periods(self.periods)
        periods = [] if self.initial_periods is None else list(check_periods(self.initial_periods))
        check_periods_resolved(candidates, times)
        check_periods_resolved(np.asarray(periods), times, "initial_periods")
        self.value_type_ = resolve_value_type(self.value_type, values)
        self.n_positions_ = positions.shape[1]
        if self.value_type_ == "binary":
            self.kind_ = BINARY
        elif self.value_type_ == "count" and self.n_positions_:
            self.kind_ = INTENSITY
        else:
            self.kind_ = VALUE
        fit_kind = {BINARY: self._binary, VALUE: self._value, INTENSITY: self._intensity}[
            self.kind_
        ]

        rng = np.random.default_rng(self.random_state)
        data = (times, positions, values)
        if self.selection == "validation":
            fit_part, held_out = _split_blocks(data, self.validation_fraction)
            rounds, _ = self._search(fit_kind, candidates, periods, fit_part, rng)
            selection_errors = [self._error(m, held_out) for m in rounds]
            periods = rounds[int(np.argmin(selection_errors))].periods
            model, error, _ = self._fit_round(fit_kind, periods, data, rng)
            if model is None:  # the chosen periods cannot be fitted on all samples
                model, error, _ = self._fit_round(fit_kind, [], data, rng)
            if model is None:
                model = self._constant(values)
                error = self._error(model, data)
            errors = [error]
        else:
            rounds, errors = self._search(fit_kind, candidates, periods, data, rng)
            model, selection_errors = rounds[-1], errors
        self._store(model)
        self.training_errors_ = np.asarray(errors)
        self.selection_errors_ = np.asarray(selection_errors)
        return self

    def _search(self, fit_kind, candidates, periods, data, rng):
        """(the model of each kept round, their training errors): the period search on
        `data`, each round kept while its training error decreases."""
        model, error, prediction = self._fit_round(fit_kind, periods, data, rng)
        if model is None:  # the initial periods cannot be fitted: fall back to none
            periods = []
            model, error, prediction = self._fit_round(fit_kind, periods, data, rng)
        times, positions, values = data
        if model is None:  # too few samples of a class or of occupied cells: the mean
            model = self._constant(values)
            prediction = self._predict(model, times, positions)
            error = _squared_error(prediction, values)
        rounds, errors = [model], [error]
        while len(periods) < self.max_periods:
            ranked = spectrum(times, prediction - values, candidates).strongest(1, exclude=periods)
            if ranked.size == 0:
                break
            extended = [*periods, float(candidates[ranked[0]])]
            candidate, error, prediction = self._fit_round(fit_kind, extended, data, rng)
            if candidate is None or not error < errors[-1]:
                break
            periods, model = extended, candidate
            rounds, errors = [*rounds, model], [*errors, error]
        return rounds, errors

    def _fit_round(
        self, fit_kind, periods, data, rng
    ) -> tuple[_Round | None, float, np.ndarray | None]:
        """(model, training error, training prediction) of the restart with the lowest
        training error (the search's criterion)."""
        best, best_error, best_prediction = None, np.inf, None
        # Products of (n, d) by (d, k or a few k) with d <= 13: a second BLAS thread gains
        # nothing on them and costs several times the work when another process holds the
        # other core.
        with one_thread("blas"):
            for _ in range(self.n_init if periods or self.n_positions_ else 1):
                fitted = fit_kind(periods, *data, rng)
                if fitted is None:
                    return None, np.inf, None
                model, prediction = fitted
                error = _squared_error(prediction, data[2])
                if error < best_error:
                    best, best_error, best_prediction = model, error, prediction
        return best, best_error, best_prediction

    def _error(self, model: _Round, data) -> float:
        times, positions, values = data
        return _squared_error(self._predict(model, times, positions), values)

    def predict(self, X) -> np.ndarray:
        times, positions = self._check_predict_X(X)
        return self._predict(self._fitted_round(), times, positions)

    def predict_grid(self, times, positions) -> np.ndarray:
        """Predictions at every (time, position) pair: (len(times), len(positions)).

        The same values as `predict` on the stacked pairs, without building them: cells x
        times of a people map cost one matrix product per Gaussian.
        """
        check_is_fitted(self)
        times = check_array_1d(times, "times")
        positions = np.asarray(positions, dtype=np.float64)
        if positions.ndim == 1 and self.n_positions_ == 1:
            positions = positions[:, None]
        if positions.ndim != 2 or positions.shape[1] != self.n_positions_:
            raise ValueError(
                f"positions must have shape (m, {self.n_positions_}) for a model fitted with "
                f"{self.n_positions_} position column(s), got shape {positions.shape}"
            )
        if not np.isfinite(positions).all():
            raise ValueError("positions holds a non-finite value")
        if self.kind_ == VALUE or not self.n_positions_ or not self.mixture_weights_.size:
            X = np.column_stack(
                [np.repeat(times, len(positions)), np.tile(positions, (len(times), 1))]
            )
            return self.predict(X).reshape(times.shape[0], positions.shape[0])
        model = self._fitted_round()
        h = self._context(model.periods, times, np.empty((times.shape[0], 0)))
        # The context is [position, hypertime]: positions are the first block.
        log_p = [m.log_density_product(positions, h).T for m in model.mixtures]
        if model.kind == INTENSITY:
            return model.gamma * np.exp(log_p[0])
        negatives, positives = model.class_counts
        posterior = expit(log_p[1] + np.log(positives) - log_p[0] - np.log(negatives))
        return np.clip(model.gamma * posterior, 0.0, 1.0)

    def predict_distribution(self, X, grid) -> np.ndarray:
        """p(a | x, t) on the value grid, each row normalised to sum to 1: (n, len(grid)).

        Binary states need grid [0, 1]; counts at positions give the Poisson law of the
        predicted intensity; other values the mixture's conditional density.
        """
        times, positions = self._check_predict_X(X)
        grid = check_array_1d(grid, "grid")
        if self.kind_ == BINARY:
            return self._binary_distribution(X, grid)
        if self.kind_ == INTENSITY:
            log_p = poisson.logpmf(np.round(grid)[None, :], self.predict(X)[:, None])
        else:
            mixture = self._mixtures()[0]
            context = self._context(self.periods_, times, positions)
            z = (grid - self.value_mean_) / self.value_std_
            # The vectors are [z, context]: every (grid value, sample) pair at once.
            log_p = mixture.log_density_product(z[:, None], context).T
        log_p -= log_sum_exp(log_p)[:, None]
        return np.exp(log_p)

    # -- one round of the search: periods -> (a fitted _Round, its prediction on the training
    # samples), or None when it cannot be fitted

    def _binary(self, periods, times, positions, values, rng) -> tuple[_Round, np.ndarray] | None:
        positive = values > 0.5
        counts = np.array([np.count_nonzero(~positive), np.count_nonzero(positive)], float)
        if counts.min() == 0 or not (periods or self.n_positions_):
            model = _Round(BINARY, periods, [], class_counts=counts)
            return model, self._predict(model, times, positions)
        if counts.min() <= self.n_components:
            return None
        # Minute samples repeat few (position, hypertime) points: both mixtures are fitted,
        # and the posterior evaluated, on the distinct points, each weighted by its count
        # in the class.
        points, inverse = _distinct(self._context(periods, times, positions))
        per_class = [
            np.bincount(inverse, weights=in_class, minlength=points.shape[0])
            for in_class in (~positive, positive)
        ]
        mixtures = [self._fit_distinct(points[n > 0], n[n > 0], rng) for n in per_class]
        model = _Round(BINARY, periods, mixtures, class_counts=counts)
        posterior = self._posterior(model, points)
        model.gamma = counts[1] / ((per_class[0] + per_class[1]) @ posterior)
        return model, np.clip(model.gamma * posterior, 0.0, 1.0)[inverse]

    def _value(self, periods, times, positions, values, rng) -> tuple[_Round, np.ndarray]:
        mean, std = values.mean(), values.std()
        std = std if std > 0 else 1.0
        vectors = np.column_stack([(values - mean) / std, self._context(periods, times, positions)])
        model = _Round(VALUE, periods, [self._fit(vectors, rng)], value_mean=mean, value_std=std)
        # Predicted once with gamma = 1: scaling that prediction is the prediction with gamma
        # (for counts the clip at 0 commutes with gamma >= 0).
        prediction = self._predict(model, times, positions)
        fitted_mean = prediction.mean()
        model.gamma = values.mean() / fitted_mean if fitted_mean != 0 else 1.0
        return model, model.gamma * prediction

    def _intensity(
        self, periods, times, positions, values, rng
    ) -> tuple[_Round, np.ndarray] | None:
        if np.any(values < 0):
            raise ValueError("y must hold non-negative counts for the intensity model")
        occupied = values > 0
        if np.count_nonzero(occupied) <= self.n_components:
            return None
        vectors = self._context(periods, times, positions)
        # Counts stand for their grid cells: a cell's spread, not a point, bounds a Gaussian.
        ridge = np.maximum(self.reg_covar, _cell_variance(vectors))
        model = _Round(
            INTENSITY, periods, [self._fit(vectors[occupied], rng, values[occupied], ridge)]
        )
        prediction = self._predict(model, times, positions)  # with gamma = 1, as in _value
        model.gamma = values.sum() / prediction.sum()
        return model, model.gamma * prediction

    def _constant(self, values: np.ndarray) -> _Round:
        """The model without mixtures: the class frequency, or the mean count per sample."""
        if self.kind_ == BINARY:
            positive = np.count_nonzero(values > 0.5)
            return _Round(
                BINARY, [], [], class_counts=np.array([values.size - positive, positive], float)
            )
        return _Round(self.kind_, [], [], gamma=float(values.mean()))

    def _fit(self, vectors: np.ndarray, rng, weights=None, ridge=None) -> Mixture:
        """A mixture over the distinct rows of `vectors`, weighted by multiplicity."""
        unique, inverse = _distinct(vectors)
        counts = np.bincount(inverse, weights=weights, minlength=unique.shape[0])
        return self._fit_distinct(unique, counts.astype(float), rng, ridge)

    def _fit_distinct(self, points: np.ndarray, counts: np.ndarray, rng, ridge=None) -> Mixture:
        return fit_mixture(
            points,
            counts,
            self.n_components,
            rng,
            self.max_iter,
            self.tol,
            self.reg_covar if ridge is None else ridge,
        )

    # -- prediction from a _Round (during the search, or rebuilt from the fitted attributes)

    def _context(self, periods, times: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """The (position, hypertime) part of the vectors; hypertime scaled for intensities."""
        scale = self.time_scale if self.kind_ == INTENSITY else 1.0
        h = hypertime_features(times, np.asarray(periods, dtype=np.float64), scale)
        return np.column_stack([positions, h]) if positions.shape[1] else h

    def _posterior(self, model: _Round, context: np.ndarray) -> np.ndarray:
        """P e^La / (P e^La + N e^Lb), before gamma."""
        negatives, positives = model.class_counts
        if not model.mixtures:
            return np.full(context.shape[0], positives / (positives + negatives))
        log_neg = model.mixtures[0].log_density(context) + np.log(negatives)
        log_pos = model.mixtures[1].log_density(context) + np.log(positives)
        return expit(log_pos - log_neg)

    def _predict(self, model: _Round, times: np.ndarray, positions: np.ndarray) -> np.ndarray:
        context = self._context(model.periods, times, positions)
        if model.kind == BINARY:
            return np.clip(model.gamma * self._posterior(model, context), 0.0, 1.0)
        if model.kind == INTENSITY:
            if not model.mixtures:
                return np.full(context.shape[0], model.gamma)
            return model.gamma * np.exp(model.mixtures[0].log_density(context))
        z = _conditional_mean(model.mixtures[0], context)
        p = model.gamma * (model.value_mean + model.value_std * z)
        return np.maximum(p, 0.0) if self.value_type_ == "count" else p

    def _fitted_round(self) -> _Round:
        check_is_fitted(self)
        return _Round(
            self.kind_,
            list(self.periods_),
            self._mixtures(),
            self.gamma_,
            self.class_counts_,
            self.value_mean_,
            self.value_std_,
        )

    def _mixtures(self) -> list[Mixture]:
        return [
            Mixture(w, m, c)
            for w, m, c in zip(
                self.mixture_weights_, self.mixture_means_, self.mixture_covariances_, strict=True
            )
        ]

    def _store(self, model: _Round) -> None:
        self.periods_ = np.asarray(model.periods, dtype=np.float64)
        self.gamma_ = float(model.gamma)
        self.class_counts_ = np.asarray(model.class_counts, dtype=np.float64)
        self.value_mean_, self.value_std_ = float(model.value_mean), float(model.value_std)
        # Mixtures of one model share k and d; k may be below n_components (few points).
        mixtures = model.mixtures
        k = max((len(m.weights) for m in mixtures), default=0)
        d = mixtures[0].means.shape[1] if mixtures else 0
        self.mixture_weights_ = np.zeros((len(mixtures), k))
        self.mixture_means_ = np.zeros((len(mixtures), k, d))
        self.mixture_covariances_ = np.tile(np.eye(d), (len(mixtures), k, 1, 1))
        for i, m in enumerate(mixtures):
            n = len(m.weights)
            self.mixture_weights_[i, :n] = m.weights
            self.mixture_means_[i, :n] = m.means
            self.mixture_covariances_[i, :n] = m.covariances


def _split_blocks(data, fraction: float):
    """(the samples kept, the samples held out) of (times, positions, values): the recording
    cut in time into VALIDATION_BLOCKS stretches of equal sample count, the last `fraction`
    of each stretch held out, so that the held-out samples cover the whole recording (a
    single block at the end of one week would be its weekend alone)."""
    order = np.argsort(data[0], kind="stable")
    n = order.shape[0]
    stretch = np.minimum(np.arange(n) * VALIDATION_BLOCKS // n, VALIDATION_BLOCKS - 1)
    starts = np.searchsorted(stretch, np.arange(VALIDATION_BLOCKS))
    ends = np.append(starts[1:], n)
    cut = ends - np.rint(fraction * (ends - starts)).astype(np.int64)
    held = np.arange(n) >= cut[stretch]
    if held.all() or not held.any():
        held = np.arange(n) == n - 1  # too few samples for blocks: the last one
    return tuple(a[order[~held]] for a in data), tuple(a[order[held]] for a in data)


def _squared_error(prediction: np.ndarray, values: np.ndarray) -> float:
    residual = prediction - values
    return float(residual @ residual)


def _distinct(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the distinct rows of `vectors` rounded to 1e-12, in lexicographic order; the index
    of each row's distinct row) as np.unique(axis=0), by one lexsort instead of sorting
    rows as records (several times slower)."""
    rounded = vectors.round(12)
    if rounded.shape[0] == 0:
        return rounded, np.zeros(0, dtype=np.int64)
    order = np.lexsort(rounded.T[::-1])
    ordered = rounded[order]
    new = np.ones(ordered.shape[0], dtype=bool)
    new[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    inverse = np.empty(ordered.shape[0], dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return ordered[new], inverse


def _cell_variance(vectors: np.ndarray) -> np.ndarray:
    """Per dimension, the variance of a uniform spread over the smallest gap between
    distinct values (the cell width of gridded data): gap^2 / 12."""
    out = np.zeros(vectors.shape[1])
    for j in range(vectors.shape[1]):
        gaps = np.diff(np.unique(vectors[:, j].round(12)))
        if gaps.size:
            out[j] = gaps.min() ** 2 / 12
    return out


def _conditional_mean(mixture: Mixture, context: np.ndarray) -> np.ndarray:
    """E[z | context] for a mixture over (z, context) by Gaussian conditioning."""
    if context.shape[1] == 0:
        return np.full(context.shape[0], mixture.weights @ mixture.means[:, 0])
    marginal = Mixture(mixture.weights, mixture.means[:, 1:], mixture.covariances[:, 1:, 1:])
    log_joint = marginal.component_log_density(context)
    resp = np.exp(log_joint - log_sum_exp(log_joint)[:, None])
    out = np.zeros(context.shape[0])
    for c in range(mixture.weights.shape[0]):
        cov = mixture.covariances[c]
        slope = np.linalg.solve(cov[1:, 1:], cov[1:, 0])
        out += resp[:, c] * (mixture.means[c, 0] + (context - mixture.means[c, 1:]) @ slope)
    return out
