"""Gaussian clusters of events in warped hypertime, under the paper's distance.

An event is a point with `n_value_dims` Euclidean coordinates (a value, a position) followed
by one angle per period (its place on that period's circle). The difference between an
event and a cluster centre is Euclidean in the value dimensions and, on each circle, the
signed angle between the two points: its magnitude is the arc length
r * arccos(<u, v> / r^2) of the paper with r = 1, and its sign lets covariances carry the
direction of the offset.

Arrays over clusters and points are cluster-major, (k, n, ...), so that every batched
product is a BLAS matrix product per cluster.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

# Relative part of the covariance regularisation (times the mean variance of a cluster).
RELATIVE_RIDGE = 1e-6
MIN_MEMBERS = 2
_KMEANS_ITERATIONS = 100
_EM_TOLERANCE = 1e-6  # change of the mean log-likelihood per event that ends EM


def angular_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The signed angle from b to a on the unit circle, in [-pi, pi]."""
    delta = a - b
    return delta - (2 * np.pi) * np.rint(delta / (2 * np.pi))


def differences(points: np.ndarray, centres: np.ndarray, n_value_dims: int) -> np.ndarray:
    """Hypertime difference of every point (n, d) from every centre (k, d): (k, n, d)."""
    nv = n_value_dims
    delta = np.empty((centres.shape[0], points.shape[0], points.shape[1]))
    delta[..., :nv] = points[None, :, :nv] - centres[:, None, :nv]
    delta[..., nv:] = angular_difference(points[None, :, nv:], centres[:, None, nv:])
    return delta


def squared_mahalanobis(delta: np.ndarray, precisions: np.ndarray) -> np.ndarray:
    """delta_kn^T P_k delta_kn for differences (k, n, d) and precisions (k, d, d): (k, n)."""
    return np.sum((delta @ precisions) * delta, axis=2)


def reference_weights(squared_distances: np.ndarray) -> np.ndarray:
    """The reference weight min(1, 1/D)^2 of a point for a cluster, finite for D = 0."""
    return 1.0 / np.maximum(squared_distances, 1.0) ** 2


def gaussian_weights(squared_distances: np.ndarray) -> np.ndarray:
    """exp(-D / 2): the Gaussian kernel, an alternative to the reference weight."""
    return np.exp(-0.5 * squared_distances)


def regularise(covariances: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """Covariances (k, d, d) plus (1e-6 * trace / d) I plus diag(floor): never singular."""
    d = covariances.shape[-1]
    ridge = RELATIVE_RIDGE * np.trace(covariances, axis1=1, axis2=2) / d
    out = covariances + ridge[:, None, None] * np.eye(d)
    out[:, np.arange(d), np.arange(d)] += floor
    return out


@dataclass(frozen=True)
class Clusters:
    """Centres (k, d), regularised covariances (k, d, d) and soft member counts n_c (k,)."""

    centres: np.ndarray
    covariances: np.ndarray
    counts: np.ndarray

    @property
    def precisions(self) -> np.ndarray:
        return np.linalg.inv(self.covariances)

    def subset(self, keep: np.ndarray) -> Clusters:
        return Clusters(self.centres[keep], self.covariances[keep], self.counts[keep])


@dataclass(frozen=True)
class _Events:
    """Event coordinates (n, d) and the unit vectors of their angles, computed once."""

    points: np.ndarray
    n_value_dims: int
    cos: np.ndarray  # (n, P)
    sin: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray, n_value_dims: int) -> _Events:
        angles = points[:, n_value_dims:]
        return cls(points, n_value_dims, np.cos(angles), np.sin(angles))

    def differences(self, centres: np.ndarray) -> np.ndarray:
        return differences(self.points, centres, self.n_value_dims)

    def squared_distances(self, centres: np.ndarray) -> np.ndarray:
        """Squared hypertime distance (Euclidean, arcs on circles) from centres: (k, n)."""
        return np.sum(self.differences(centres) ** 2, axis=2)

    def centres(self, weights: np.ndarray) -> np.ndarray:
        """Weighted means (k, d) for weights (k, n): arithmetic for values, circular for
        angles."""
        values = weights @ self.points[:, : self.n_value_dims]
        values /= weights.sum(axis=1, keepdims=True)
        return np.hstack([values, np.arctan2(weights @ self.sin, weights @ self.cos)])


def fit_clusters(
    points: np.ndarray,
    k: int,
    n_value_dims: int,
    floor: np.ndarray,
    rng: np.random.Generator,
    em_iterations: int,
) -> Clusters:
    """k-means with the hypertime distance, covariances per cluster, then EM refinement.

    `points` holds the value coordinates first, then the angles; `floor` (d,) is the
    smallest variance allowed per dimension. Clusters left with fewer than two members
    (k-means) or less than two members' responsibility (EM) are dropped, so the result may
    have fewer than `k` clusters. Needs at least two points.
    """
    events = _Events.of(points, n_value_dims)
    value_std = points[:, :n_value_dims].std(axis=0)
    # k-means compares value units with radians; standardising puts them on a par.
    standardised = points.copy()
    standardised[:, :n_value_dims] /= np.where(value_std > 0, value_std, 1.0)
    labels = _kmeans_labels(replace(events, points=standardised), k, rng)
    responsibilities = np.eye(labels.max() + 1)[:, labels]
    clusters, delta = _maximisation(events, responsibilities, floor)
    previous = -np.inf
    for _ in range(em_iterations):
        responsibilities, log_likelihood = _expectation(delta, clusters)
        keep = responsibilities.sum(axis=1) >= MIN_MEMBERS
        if not keep.all():
            clusters, delta, previous = clusters.subset(keep), delta[keep], -np.inf
            continue
        clusters, delta = _maximisation(events, responsibilities, floor)
        if log_likelihood - previous < _EM_TOLERANCE:
            break
        previous = log_likelihood
    return clusters


def _kmeans_labels(events: _Events, k: int, rng: np.random.Generator) -> np.ndarray:
    """Cluster of every event (0..k'-1, k' <= k) after k-means++ seeding and Lloyd
    iterations; clusters with fewer than two members are dissolved into their neighbours."""
    centres = _kmeans_plus_plus(events, k, rng)
    labels = np.full(events.points.shape[0], -1)
    for _ in range(_KMEANS_ITERATIONS):
        new_labels = np.argmin(events.squared_distances(centres), axis=0)
        if np.array_equal(new_labels, labels):
            break
        labels = new_labels
        one_hot = np.eye(k)[:, labels]
        occupied = one_hot.sum(axis=1) > 0
        centres[occupied] = events.centres(one_hot[occupied])
    # Too few members for a covariance: hand them to the nearest cluster that has enough.
    kept = np.bincount(labels, minlength=k) >= MIN_MEMBERS
    if kept.all():
        return labels
    nearest_kept = np.argmin(events.squared_distances(centres[kept]), axis=0)
    renumbered = np.cumsum(kept) - 1
    return np.where(kept[labels], renumbered[labels], nearest_kept)


def _kmeans_plus_plus(events: _Events, k: int, rng: np.random.Generator) -> np.ndarray:
    points = events.points
    centres = np.empty((k, points.shape[1]))
    centres[0] = points[rng.integers(points.shape[0])]
    nearest = events.squared_distances(centres[:1])[0]
    for j in range(1, k):
        total = nearest.sum()
        p = nearest / total if total > 0 else None
        centres[j] = points[rng.choice(points.shape[0], p=p)]
        nearest = np.minimum(nearest, events.squared_distances(centres[j : j + 1])[0])
    return centres


def _maximisation(
    events: _Events, responsibilities: np.ndarray, floor: np.ndarray
) -> tuple[Clusters, np.ndarray]:
    """Clusters from responsibilities (k, n), and the differences (k, n, d) from their centres.

    Each covariance is the responsibility-weighted second moment of the offsets about its
    own centre.
    """
    counts = responsibilities.sum(axis=1)
    centres = events.centres(responsibilities)
    delta = events.differences(centres)
    weighted = delta * (responsibilities / counts[:, None])[:, :, None]
    covariances = weighted.transpose(0, 2, 1) @ delta
    return Clusters(centres, regularise(covariances, floor), counts), delta


def _expectation(delta: np.ndarray, clusters: Clusters) -> tuple[np.ndarray, float]:
    """Gaussian responsibilities (k, n) from the differences (k, n, d), and the mean
    log-likelihood per point."""
    distances = squared_mahalanobis(delta, clusters.precisions)
    _, log_det = np.linalg.slogdet(clusters.covariances)
    log_prior = np.log(clusters.counts / clusters.counts.sum())
    constant = log_prior - 0.5 * (log_det + delta.shape[2] * np.log(2 * np.pi))
    log_joint = constant[:, None] - 0.5 * distances
    top = log_joint.max(axis=0)
    log_total = top + np.log(np.exp(log_joint - top).sum(axis=0))
    return np.exp(log_joint - log_total), float(log_total.mean())
