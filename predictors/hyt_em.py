"""HyT-EM: Gaussian mixtures over warped hypertime (Krajnik et al., RA-L 2019)."""

from __future__ import annotations

import numpy as np
from scipy.special import expit
from sklearn.utils.validation import check_is_fitted

from predictors._gmm import Mixture, fit_mixture, log_sum_exp
from predictors._validation import (
    check_array_1d,
    check_periods,
    check_time_only,
    check_Xy,
    resolve_value_type,
)
from predictors.base import TemporalModel
from predictors.hypertime import hypertime_features
from predictors.spectrum import fremen_periods, spectrum


class HyperTimeEM(TemporalModel):
    """HyT-EM_k: mixtures of k Gaussians over (value, cos 2 pi t/T_1, sin 2 pi t/T_1, ...).

    The period search follows the paper: start with no period, fit, take the strongest
    FreMEn period of the training residual (prediction - y) not yet in the model, extend the
    hypertime by its circle and refit, while the training error decreases and at most
    `max_periods` times; the last model whose error decreased is kept.

    Binary states: one mixture over the hypertime of the positives (y = 1) and one over the
    negatives; p(t) = gamma P e^La / (P e^La + N e^Lb) with class counts P, N and
    log-likelihoods La, Lb, then clipped to [0, 1]. gamma makes the mean prediction over the
    training samples equal the training mean. The value coordinate the reference also put in
    these vectors is constant within a class, so it is left out (it only adds a degenerate
    direction). The search stops early when a class has no more samples than k.

    Continuous values and counts: one mixture over (z, hypertime) with z the standardised
    value; predict is the conditional mean E[y | t] in closed form (Gaussian conditioning)
    times gamma, and `predict_distribution` the normalised mixture density on a value grid.

    Mixtures are fitted on distinct hypertime points weighted by their multiplicity, with a
    covariance ridge `reg_covar`; see `predictors._gmm`.

    Parameters
    ----------
    n_components : int
        k, the Gaussians per mixture.
    max_periods : int
        Most periods added (each adds a cos/sin pair of dimensions).
    periods : array-like, optional
        Candidate periods (s); default the FreMEn reference set 604800 // k, k = 1..84.
    value_type : {"auto", "binary", "continuous", "count"}
    max_iter, tol, reg_covar : EM iterations, relative log-likelihood tolerance, ridge.
    random_state : int
        Seed of the k-means++ initialisation.
    """

    _fitted_attributes = (
        "value_type_",
        "n_positions_",
        "periods_",
        "training_errors_",
        "class_counts_",
        "gamma_",
        "value_mean_",
        "value_std_",
        "mixture_weights_",
        "mixture_means_",
        "mixture_covariances_",
    )

    def __init__(
        self,
        n_components: int = 2,
        max_periods: int = 5,
        periods=None,
        value_type: str = "auto",
        max_iter: int = 100,
        tol: float = 1e-6,
        reg_covar: float = 1e-6,
        n_init: int = 1,
        random_state: int = 0,
    ):
        self.n_components = n_components
        self.max_periods = max_periods
        self.periods = periods
        self.value_type = value_type
        self.max_iter = max_iter
        self.tol = tol
        self.reg_covar = reg_covar
        self.n_init = n_init
        self.random_state = random_state

    def fit(self, X, y) -> HyperTimeEM:
        times, positions, values = check_Xy(X, y)
        check_time_only(positions, "HyperTimeEM")
        self._check_params()
        candidates = fremen_periods() if self.periods is None else check_periods(self.periods)
        self.value_type_ = resolve_value_type(self.value_type, values)
        self.n_positions_ = 0
        if self.value_type_ == "binary":
            fit_round = self._binary_round(times, values)
        else:
            fit_round = self._continuous_round(times, values)

        periods: list[float] = []
        state = fit_round(periods)
        errors = [self._squared_error(state, times, values)]
        while len(periods) < self.max_periods and state is not None:
            residual = self._predict_state(state, times) - values
            ranked = spectrum(times, residual, candidates).strongest(1, exclude=periods)
            if ranked.size == 0:
                break
            candidate = fit_round([*periods, float(candidates[ranked[0]])])
            if candidate is None:
                break
            error = self._squared_error(candidate, times, values)
            if not error < errors[-1]:
                break
            periods.append(float(candidates[ranked[0]]))
            state, errors = candidate, [*errors, error]
        self._store(state)
        self.training_errors_ = np.asarray(errors)
        return self

    def predict(self, X) -> np.ndarray:
        times, _ = self._check_predict_X(X)
        return self._predict_state(self._state(), times)

    def predict_distribution(self, X, grid) -> np.ndarray:
        """p(a | t) on the value grid, each row normalised to sum to 1: (n, len(grid))."""
        times, _ = self._check_predict_X(X)
        grid = check_array_1d(grid, "grid")
        if self.value_type_ == "binary":
            if not np.array_equal(grid, [0.0, 1.0]):
                raise ValueError(f"grid must be [0, 1] for binary states, got {grid.tolist()}")
            p = self.predict(X)
            return np.column_stack([1.0 - p, p])
        mixture = self._mixtures()[0]
        h = hypertime_features(times, self.periods_)
        z = (grid - self.value_mean_) / self.value_std_
        log_p = np.empty((times.shape[0], grid.shape[0]))
        for j, value in enumerate(z):
            log_p[:, j] = mixture.log_density(np.column_stack([np.full(len(h), value), h]))
        log_p -= log_sum_exp(log_p)[:, None]
        return np.exp(log_p)

    # -- fitting rounds: a list of periods -> a model state (or None when it cannot be fitted)

    def _binary_round(self, times: np.ndarray, values: np.ndarray):
        positive = values > 0.5
        counts = np.array([np.count_nonzero(~positive), np.count_nonzero(positive)], float)

        def fit_round(periods: list[float]):
            if not periods:
                return {"periods": periods, "mixtures": [], "counts": counts, "gamma": 1.0}
            if counts.min() <= self.n_components:
                return None
            h = hypertime_features(times, np.asarray(periods))
            mixtures = [self._fit(h[~positive]), self._fit(h[positive])]
            state = {"periods": periods, "mixtures": mixtures, "counts": counts, "gamma": 1.0}
            state["gamma"] = counts[1] / self._posterior(state, times).sum()
            return state

        return fit_round

    def _continuous_round(self, times: np.ndarray, values: np.ndarray):
        mean, std = values.mean(), values.std()
        std = std if std > 0 else 1.0
        z = (values - mean) / std

        def fit_round(periods: list[float]):
            h = hypertime_features(times, np.asarray(periods))
            mixture = self._fit(np.column_stack([z, h]))
            state = {"periods": periods, "mixtures": [mixture], "mean": mean, "std": std}
            state["gamma"] = 1.0
            fitted_mean = self._predict_state(state, times).mean()
            state["gamma"] = values.mean() / fitted_mean if fitted_mean != 0 else 1.0
            return state

        return fit_round

    def _fit(self, vectors: np.ndarray) -> Mixture:
        """A mixture over the distinct rows of `vectors`, weighted by multiplicity."""
        unique, counts = np.unique(vectors.round(12), axis=0, return_counts=True)
        rng = np.random.default_rng(self.random_state)
        return fit_mixture(
            unique,
            counts.astype(float),
            self.n_components,
            rng,
            self.max_iter,
            self.tol,
            self.reg_covar,
            self.n_init,
        )

    # -- prediction from a state (a dict during fitting, the fitted attributes afterwards)

    def _posterior(self, state: dict, times: np.ndarray) -> np.ndarray:
        """P e^La / (P e^La + N e^Lb), before gamma."""
        negatives, positives = state["counts"]
        if not state["mixtures"]:
            return np.full(times.shape[0], positives / (positives + negatives))
        h = hypertime_features(times, np.asarray(state["periods"]))
        log_neg = state["mixtures"][0].log_density(h) + np.log(max(negatives, 1e-300))
        log_pos = state["mixtures"][1].log_density(h) + np.log(max(positives, 1e-300))
        return expit(log_pos - log_neg)

    def _predict_state(self, state: dict, times: np.ndarray) -> np.ndarray:
        if "counts" in state:
            return np.clip(state["gamma"] * self._posterior(state, times), 0.0, 1.0)
        mixture = state["mixtures"][0]
        h = hypertime_features(times, np.asarray(state["periods"]))
        z = _conditional_mean(mixture, h)
        p = state["gamma"] * (state["mean"] + state["std"] * z)
        return np.maximum(p, 0.0) if self.value_type_ == "count" else p

    def _squared_error(self, state: dict, times: np.ndarray, values: np.ndarray) -> float:
        residual = self._predict_state(state, times) - values
        return float(residual @ residual)

    def _state(self) -> dict:
        check_is_fitted(self)
        state = {"periods": list(self.periods_), "mixtures": self._mixtures(), "gamma": self.gamma_}
        if self.value_type_ == "binary":
            state["counts"] = self.class_counts_
        else:
            state["mean"], state["std"] = self.value_mean_, self.value_std_
        return state

    def _mixtures(self) -> list[Mixture]:
        return [
            Mixture(w, m, c)
            for w, m, c in zip(
                self.mixture_weights_,
                self.mixture_means_,
                self.mixture_covariances_,
                strict=True,
            )
        ]

    def _store(self, state: dict) -> None:
        self.periods_ = np.asarray(state["periods"], dtype=np.float64)
        self.gamma_ = float(state["gamma"])
        self.class_counts_ = np.asarray(state.get("counts", np.zeros(2)), dtype=np.float64)
        self.value_mean_ = float(state.get("mean", 0.0))
        self.value_std_ = float(state.get("std", 1.0))
        mixtures = state["mixtures"]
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

    def _check_params(self) -> None:
        if not isinstance(self.n_components, int | np.integer) or self.n_components < 1:
            raise ValueError(f"n_components must be a positive integer, got {self.n_components!r}")
        if not isinstance(self.max_periods, int | np.integer) or self.max_periods < 0:
            raise ValueError(
                f"max_periods must be a non-negative integer, got {self.max_periods!r}"
            )
        if not self.reg_covar > 0:
            raise ValueError(f"reg_covar must be positive, got {self.reg_covar!r}")


def _conditional_mean(mixture: Mixture, h: np.ndarray) -> np.ndarray:
    """E[z | h] for a mixture over (z, h) by Gaussian conditioning."""
    if h.shape[1] == 0:
        return np.full(h.shape[0], mixture.weights @ mixture.means[:, 0])
    marginal = Mixture(mixture.weights, mixture.means[:, 1:], mixture.covariances[:, 1:, 1:])
    log_joint = marginal.component_log_density(h)
    resp = np.exp(log_joint - log_sum_exp(log_joint)[:, None])
    out = np.zeros(h.shape[0])
    for c in range(mixture.weights.shape[0]):
        cov = mixture.covariances[c]
        slope = np.linalg.solve(cov[1:, 1:], cov[1:, 0])
        out += resp[:, c] * (mixture.means[c, 0] + (h - mixture.means[c, 1:]) @ slope)
    return out
