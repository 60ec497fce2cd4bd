"""Gaussian mixtures with sample weights, fitted by EM, that always stay finite.

The hypertime models fit mixtures over (value, position, cos, sin, ...) vectors. Minute
sampling repeats the same hypertime point many times, so the models fit on unique points with
counts as weights, which scikit-learn's GaussianMixture cannot do. Covariances get a ridge
(`reg_covar` times the identity) and a component that loses its mass is re-seeded, so no fit
returns a singular covariance or a NaN, whatever the dimension and the number of samples.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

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
    # About the weighted mean, the expanded squares of k-means and of _Moments stay as small
    # as the spread of the points, wherever their origin.
    centre = w @ X
    X = X - centre
    moments = _Moments.of(X, w)
    mixture = moments.m_step(_kmeans_responsibilities(X, w, k, rng), reg_covar)
    previous = -np.inf
    log_likelihood = -np.inf
    for _ in range(max_iter):
        log_likelihood, resp = moments.e_step(mixture)
        mixture = moments.m_step(resp, reg_covar)
        if abs(log_likelihood - previous) <= tol * max(1.0, abs(log_likelihood)):
            break
        previous = log_likelihood
    return replace(mixture, means=mixture.means + centre), log_likelihood


@dataclass(frozen=True)
class _Moments:
    """The points as columns [1, x, x_i x_j (i <= j)], once per EM run, so that each E-step
    and each M-step is ONE matrix product with k rows instead of k passes over (n, d).
    Responsibilities are (k, n): reductions over the components run along whole rows.

    log w_c + log N(x; mu_c, Sigma_c) is linear in these rows (x^T P x - 2 mu^T P x +
    mu^T P mu with P the precision), and a component's mass, first and second moments are
    sums of them weighted by its responsibilities. The rounding of the expanded form grows
    with |x|^2 / variance: on centred points (see `_em`) it stays far below what the fits
    can tell apart (door fits: test errors within 3e-12 of the per-component form).
    """

    columns: np.ndarray  # (1 + d + d(d+1)/2, n)
    weighted_rows: np.ndarray  # (n, 1 + d + d(d+1)/2): the columns transposed, times w
    X: np.ndarray
    w: np.ndarray
    upper: tuple[np.ndarray, np.ndarray]  # (i, j) of the pairs i <= j, in the columns' order

    @classmethod
    def of(cls, X: np.ndarray, w: np.ndarray) -> _Moments:
        i, j = upper = np.triu_indices(X.shape[1])
        columns = np.vstack([np.ones((1, X.shape[0])), X.T, X.T[i] * X.T[j]])
        return cls(columns, np.ascontiguousarray((columns * w).T), X, w, upper)

    def e_step(self, mixture: Mixture) -> tuple[float, np.ndarray]:
        """(weighted mean log-likelihood, responsibilities (k, n))."""
        d = self.X.shape[1]
        U = mixture.precision_cholesky
        precision = U @ U.transpose(0, 2, 1)
        linear = np.einsum("cde,ce->cd", precision, mixture.means)
        log_det = np.log(np.diagonal(U, axis1=1, axis2=2)).sum(axis=1)
        i, j = self.upper
        quadratic = precision[:, i, j] * np.where(i == j, -0.5, -1.0)
        at_mean = log_det - 0.5 * np.einsum("cd,cd->c", linear, mixture.means)
        constant = np.log(mixture.weights) + at_mean - 0.5 * d * _LOG_2PI
        coefficients = np.hstack([constant[:, None], linear, quadratic])
        resp = coefficients @ self.columns
        top = resp.max(axis=0)
        resp -= top
        np.exp(resp, out=resp)
        total = resp.sum(axis=0)
        resp /= total
        log_likelihood = float(self.w @ (np.log(total) + top))
        return log_likelihood, resp

    def m_step(self, resp: np.ndarray, reg_covar) -> Mixture:
        """Weighted M-step from responsibilities (k, n); an empty component is re-seeded on
        the worst-explained point."""
        d = self.X.shape[1]
        sums = resp @ self.weighted_rows
        mass = sums[:, 0]
        empty = mass < 1e-12
        safe = np.maximum(mass, 1e-300)[:, None]
        means = sums[:, 1 : 1 + d] / safe
        i, j = self.upper
        second = np.empty((resp.shape[0], d, d))
        second[:, i, j] = second[:, j, i] = sums[:, 1 + d :] / safe
        covariances = second - means[:, :, None] * means[:, None, :]
        if empty.any():
            X, w = self.X, self.w
            global_cov = np.cov(X.T, aweights=w).reshape(d, d) if X.shape[0] > 1 else np.eye(d)
            worst = X[np.argmin(resp.max(axis=0))]
            means[empty], covariances[empty], mass[empty] = worst, global_cov, 1e-3
        covariances = _regularise(covariances, reg_covar)
        return Mixture(weights=mass / mass.sum(), means=means, covariances=covariances)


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
    """Hard assignments of weighted k-means as one-hot (k, n): the most compact of
    `attempts` k-means++ starts of `n_iter` Lloyd steps each (OpenCV's EM start)."""
    points = _Points(X, w, (X * X).sum(1), 2 * X, (w[:, None] * X).T.copy())
    best_labels, best_inertia = None, np.inf
    for _ in range(attempts):
        labels, inertia = _lloyd(points, _kmeans_plus_plus(points, k, rng), n_iter)
        if inertia < best_inertia:
            best_labels, best_inertia = labels, inertia
    resp = np.zeros((k, X.shape[0]))
    resp[best_labels, np.arange(X.shape[0])] = 1.0
    return resp


@dataclass(frozen=True)
class _Points:
    """Weighted points of k-means and what every Lloyd step needs of them, computed once
    for all starts."""

    X: np.ndarray
    w: np.ndarray
    squared_norms: np.ndarray  # |x|^2
    doubled: np.ndarray  # 2 x
    weighted_columns: np.ndarray  # (d, n): w x, one row per coordinate

    def squared_distances(self, centers: np.ndarray) -> np.ndarray:
        """|x|^2 - 2 x.c + |c|^2 for every point and centre, floored at 0: (n, k)."""
        d = self.doubled @ centers.T
        np.subtract(self.squared_norms[:, None], d, out=d)
        d += (centers * centers).sum(1)[None, :]
        return np.maximum(d, 0.0, out=d)


def _lloyd(points: _Points, centers: np.ndarray, n_iter: int):
    """Weighted Lloyd iterations from `centers`: (labels, weighted inertia)."""
    X, w = points.X, points.w
    n, k = X.shape[0], centers.shape[0]
    labels = np.full(n, -1, dtype=np.int64)
    for _ in range(n_iter):
        new_labels = points.squared_distances(centers).argmin(axis=1)
        if np.array_equal(new_labels, labels):
            break
        labels = new_labels
        mass = np.bincount(labels, weights=w, minlength=k)
        sums = np.stack(
            [np.bincount(labels, weights=x, minlength=k) for x in points.weighted_columns], axis=1
        )
        occupied = mass > 0
        centers[occupied] = sums[occupied] / mass[occupied, None]
    distances = points.squared_distances(centers)
    labels = distances.argmin(axis=1)
    return labels, float(w @ distances[np.arange(n), labels])


def _kmeans_plus_plus(points: _Points, k: int, rng: np.random.Generator):
    X, w = points.X, points.w
    centers = np.empty((k, X.shape[1]))
    centers[0] = X[rng.choice(X.shape[0], p=w)]
    closest = points.squared_distances(centers[:1])[:, 0]
    for c in range(1, k):
        score = w * closest
        total = score.sum()
        index = rng.choice(X.shape[0], p=score / total) if total > 0 else rng.integers(X.shape[0])
        centers[c] = X[index]
        closest = np.minimum(closest, points.squared_distances(centers[c : c + 1])[:, 0])
    return centers
