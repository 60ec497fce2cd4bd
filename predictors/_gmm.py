"""Gaussian mixtures with sample weights, fitted by EM, that always stay finite.

The hypertime models fit mixtures over (value, position, cos, sin, ...) vectors. Minute
sampling repeats the same hypertime point many times, so the models fit on unique points with
counts as weights, which scikit-learn's GaussianMixture cannot do. Covariances get a ridge
(`reg_covar` times the identity) and a component that loses its mass is re-seeded, so no fit
returns a singular covariance or a NaN, whatever the dimension and the number of samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_LOG_2PI = np.log(2 * np.pi)


@dataclass(frozen=True)
class Mixture:
    """Weights (k,), means (k, d) and covariances (k, d, d) of a Gaussian mixture."""

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray

    @property
    def precision_cholesky(self) -> np.ndarray:
        """U with U U^T = inverse covariance, per component: (k, d, d)."""
        return np.linalg.inv(np.linalg.cholesky(self.covariances)).transpose(0, 2, 1)

    def component_log_density(self, X: np.ndarray) -> np.ndarray:
        """log w_c + log N(x; mu_c, Sigma_c) for every sample and component: (n, k)."""
        return _weighted_log_gaussians(X, self.weights, self.means, self.precision_cholesky)

    def log_density(self, X: np.ndarray, chunk: int = 1 << 16) -> np.ndarray:
        """log p(x) for every sample: (n,), in chunks of rows to bound memory."""
        U = self.precision_cholesky
        return np.concatenate(
            [
                log_sum_exp(_weighted_log_gaussians(X[i : i + chunk], self.weights, self.means, U))
                for i in range(0, X.shape[0], chunk)
            ]
            or [np.empty(0)]
        )

    def log_density_product(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """log p([a_i, b_j]) for every pair: (len(A), len(B)).

        For grids such as cells x times: with z = (x - mu) U split by the blocks of A and B,
        |z|^2 = |z_a|^2 + |z_b|^2 + 2 z_a . z_b, so each component costs one matrix product
        instead of building all len(A) * len(B) vectors.
        """
        split = A.shape[1]
        U = self.precision_cholesky
        d = self.means.shape[1]
        log_det = np.log(np.diagonal(U, axis1=1, axis2=2)).sum(axis=1)
        const = np.log(self.weights) + log_det - 0.5 * d * _LOG_2PI
        out = np.full((A.shape[0], B.shape[0]), -np.inf)
        for c in range(self.weights.shape[0]):
            za = (A - self.means[c, :split]) @ U[c, :split]
            zb = (B - self.means[c, split:]) @ U[c, split:]
            term = za @ (-zb.T)
            term -= 0.5 * ((za * za).sum(1)[:, None] + (zb * zb).sum(1)[None, :])
            term += const[c]
            np.logaddexp(out, term, out=out)
        return out


def fit_mixture(
    X: np.ndarray,
    sample_weight: np.ndarray,
    n_components: int,
    rng: np.random.Generator,
    max_iter: int = 100,
    tol: float = 1e-6,
    reg_covar: float | np.ndarray = 1e-6,
    n_init: int = 1,
) -> Mixture:
    """EM from weighted k-means++ starts; k is capped at the number of distinct points.

    With `n_init` > 1, the start with the highest weighted log-likelihood is kept.
    """
    w = sample_weight / sample_weight.sum()
    k = min(n_components, X.shape[0])
    best, best_ll = None, -np.inf
    for _ in range(n_init):
        mixture, log_likelihood = _em(X, w, k, rng, max_iter, tol, reg_covar)
        if best is None or log_likelihood > best_ll:
            best, best_ll = mixture, log_likelihood
    if best is None:
        raise ValueError(f"n_init must be at least 1, got {n_init}")
    return best


def _em(X, w, k, rng, max_iter, tol, reg_covar) -> tuple[Mixture, float]:
    resp = _kmeans_responsibilities(X, w, k, rng)
    mixture = _m_step(X, w, resp, reg_covar)
    previous = -np.inf
    log_likelihood = -np.inf
    for _ in range(max_iter):
        log_joint = mixture.component_log_density(X)
        log_norm = log_sum_exp(log_joint)
        log_likelihood = float(w @ log_norm)
        resp = np.exp(log_joint - log_norm[:, None])
        mixture = _m_step(X, w, resp, reg_covar)
        if abs(log_likelihood - previous) <= tol * max(1.0, abs(log_likelihood)):
            break
        previous = log_likelihood
    return mixture, log_likelihood


def log_sum_exp(a: np.ndarray) -> np.ndarray:
    """log sum exp over the last axis of a 2-D array (scipy's version costs ~10x here)."""
    top = a.max(axis=1)
    top = np.where(np.isfinite(top), top, 0.0)
    return np.log(np.exp(a - top[:, None]).sum(axis=1)) + top


def _weighted_log_gaussians(X, weights, means, precision_cholesky) -> np.ndarray:
    n, d = X.shape
    k = means.shape[0]
    # One matrix product for all components: z[n, c] = (x_n - mu_c) U_c.
    z = (X @ precision_cholesky.transpose(1, 0, 2).reshape(d, k * d)).reshape(n, k, d)
    z -= np.einsum("cd,cde->ce", means, precision_cholesky)[None]
    mahalanobis = np.einsum("nkd,nkd->nk", z, z)
    log_det = np.log(np.diagonal(precision_cholesky, axis1=1, axis2=2)).sum(axis=1)
    return (np.log(weights) + log_det - 0.5 * d * _LOG_2PI) - 0.5 * mahalanobis


def _m_step(X: np.ndarray, w: np.ndarray, resp: np.ndarray, reg_covar) -> Mixture:
    """Weighted M-step; an empty component is re-seeded on the worst-explained point."""
    d = X.shape[1]
    wr = resp * w[:, None]
    mass = wr.sum(axis=0)
    empty = mass < 1e-12
    means = (wr.T @ X) / np.maximum(mass, 1e-300)[:, None]
    covariances = np.empty((resp.shape[1], d, d))
    for c in range(resp.shape[1]):
        diff = X - means[c]
        covariances[c] = (wr[:, c, None] * diff).T @ diff / max(mass[c], 1e-300)
    if empty.any():
        global_cov = np.cov(X.T, aweights=w).reshape(d, d) if X.shape[0] > 1 else np.eye(d)
        worst = X[np.argmin(resp.max(axis=1))]
        means[empty], covariances[empty], mass[empty] = worst, global_cov, 1e-3
    covariances = _regularise(covariances, reg_covar)
    return Mixture(weights=mass / mass.sum(), means=means, covariances=covariances)


def _regularise(covariances: np.ndarray, reg_covar) -> np.ndarray:
    """Add a diagonal ridge (a scalar or one per dimension); grow it tenfold until every
    covariance has a Cholesky factor."""
    ridge = np.diag(
        np.broadcast_to(np.asarray(reg_covar, dtype=np.float64), covariances.shape[1:2])
    )
    out = covariances + ridge
    for c in range(out.shape[0]):
        growth = 1.0
        while True:
            try:
                np.linalg.cholesky(out[c])
                break
            except np.linalg.LinAlgError:
                growth *= 10
                out[c] = covariances[c] + growth * ridge
    return out


def _kmeans_responsibilities(
    X: np.ndarray,
    w: np.ndarray,
    k: int,
    rng: np.random.Generator,
    n_iter: int = 10,
    attempts: int = 10,
) -> np.ndarray:
    """Hard assignments of weighted k-means as one-hot (n, k): the most compact of
    `attempts` k-means++ starts of `n_iter` Lloyd steps each (OpenCV's EM start)."""
    best_labels, best_inertia = None, np.inf
    for _ in range(attempts):
        labels, inertia = _lloyd(X, w, _kmeans_plus_plus(X, w, k, rng), n_iter)
        if inertia < best_inertia:
            best_labels, best_inertia = labels, inertia
    resp = np.zeros((X.shape[0], k))
    resp[np.arange(X.shape[0]), best_labels] = 1.0
    return resp


def _lloyd(X: np.ndarray, w: np.ndarray, centers: np.ndarray, n_iter: int):
    """Weighted Lloyd iterations from `centers`: (labels, weighted inertia)."""
    k = centers.shape[0]
    labels = np.full(X.shape[0], -1, dtype=np.int64)
    for _ in range(n_iter):
        new_labels = _squared_distances(X, centers).argmin(axis=1)
        if np.array_equal(new_labels, labels):
            break
        labels = new_labels
        mass = np.bincount(labels, weights=w, minlength=k)
        sums = np.stack([np.bincount(labels, weights=w * x, minlength=k) for x in X.T], axis=1)
        occupied = mass > 0
        centers[occupied] = sums[occupied] / mass[occupied, None]
    distances = _squared_distances(X, centers)
    labels = distances.argmin(axis=1)
    return labels, float(w @ distances[np.arange(X.shape[0]), labels])


def _kmeans_plus_plus(X: np.ndarray, w: np.ndarray, k: int, rng: np.random.Generator):
    centers = np.empty((k, X.shape[1]))
    centers[0] = X[rng.choice(X.shape[0], p=w)]
    closest = _squared_distances(X, centers[:1])[:, 0]
    for c in range(1, k):
        score = w * closest
        total = score.sum()
        index = rng.choice(X.shape[0], p=score / total) if total > 0 else rng.integers(X.shape[0])
        centers[c] = X[index]
        closest = np.minimum(closest, _squared_distances(X, centers[c : c + 1])[:, 0])
    return centers


def _squared_distances(X: np.ndarray, centers: np.ndarray) -> np.ndarray:
    d = (X * X).sum(1)[:, None] - 2 * X @ centers.T + (centers * centers).sum(1)[None, :]
    return np.maximum(d, 0.0)
