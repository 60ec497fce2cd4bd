"""Clusters of events in warped hypertime, built as the authors' HyT-KM builds them.

An event has `n_value_dims` Euclidean coordinates (a standardised value) followed by the
point (cos, sin) of its phase on each period's unit circle. Its offset from a cluster
centre (gestom/hypertime, `src/models/python/dataset_io.py`, `hypertime_substraction`) is
the difference of the value coordinates and, per period, the unsigned arc
arccos(<u, c>) between the event's unit vector u and the centre's vector c. Centres are
arithmetic means of unit vectors (`clustering.py`, `new_centroids`), so |c| <= 1 and the arc
to a centre is never shorter than the angle to its direction, as in the authors' code.

Arrays over clusters and points are cluster-major, (k, n, ...), so that every batched
product is a BLAS matrix product per cluster.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Relative part of the covariance regularisation (times the mean variance of a cluster).
RELATIVE_RIDGE = 1e-6
COVARIANCES = ("all", "members")
_KMEANS_ITERATIONS = 100
_KMEANS_TOLERANCE = 0.01  # change of the summed distance that ends k-means (the authors')


@dataclass(frozen=True)
class Points:
    """Values (n, v) and unit vectors (n, P, 2) of points in hypertime."""

    values: np.ndarray
    units: np.ndarray

    @classmethod
    def of(cls, values: np.ndarray, phases: np.ndarray) -> Points:
        """Points from their values (n, v) and phases (n, P) in radians."""
        return cls(values, np.stack([np.cos(phases), np.sin(phases)], axis=2))

    def __len__(self) -> int:
        return self.values.shape[0]

    def take(self, index) -> Points:
        return Points(self.values[index], self.units[index])

    def offsets(self, centres: Points, signed: bool = False) -> np.ndarray:
        """Offsets (k, n, v + P) of every point from every centre: value differences, then
        per period the arc arccos(<u, c>), or with `signed` the signed angle from the
        direction of c to u."""
        value = self.values[None, :, :] - centres.values[:, None, :]
        # Products broadcast over (k, n, P): einsum over the length-2 axis took twice the
        # whole of this method.
        u_cos, u_sin = self.units[None, :, :, 0], self.units[None, :, :, 1]
        c_cos, c_sin = centres.units[:, None, :, 0], centres.units[:, None, :, 1]
        cosine = u_cos * c_cos + u_sin * c_sin
        if signed:
            angle = np.arctan2(u_sin * c_cos - u_cos * c_sin, cosine)
        else:
            angle = np.arccos(np.clip(cosine, -1.0, 1.0))
        return np.concatenate([value, angle], axis=2)

    def means(self, one_hot: np.ndarray) -> Points:
        """Arithmetic means (k rows) of the points of each row of `one_hot` (k, n)."""
        counts = one_hot.sum(axis=1)
        values = (one_hot @ self.values) / counts[:, None]
        units = np.einsum("kn,npc->kpc", one_hot, self.units) / counts[:, None, None]
        return Points(values, units)

    def flat(self) -> np.ndarray:
        """(n, v + 2P): the values, then cos and sin of each period."""
        return np.hstack([self.values, self.units.reshape(len(self), -1)])

    @classmethod
    def from_flat(cls, flat: np.ndarray, n_value_dims: int) -> Points:
        units = flat[:, n_value_dims:].reshape(flat.shape[0], -1, 2)
        return cls(flat[:, :n_value_dims], units)


@dataclass(frozen=True)
class Clusters:
    """Centres, regularised covariances (k, d, d) and member counts n_c (k,)."""

    centres: Points
    covariances: np.ndarray
    counts: np.ndarray

    @property
    def precisions(self) -> np.ndarray:
        return np.linalg.inv(self.covariances)


def squared_mahalanobis(delta: np.ndarray, precisions: np.ndarray) -> np.ndarray:
    """delta_kn^T P_k delta_kn for offsets (k, n, d) and precisions (k, d, d): (k, n)."""
    return np.sum((delta @ precisions) * delta, axis=2)


def reference_weights(squared_distances: np.ndarray) -> np.ndarray:
    """The authors' weight min(1, 1/D)^2 of a point for a cluster (`model.py`,
    `iter_over_freqs` with `clustering.partition_matrix(version='model')`)."""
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


def kmeans(
    points: Points, k: int, rng: np.random.Generator, signed: bool = False
) -> tuple[Points, np.ndarray]:
    """Centres and the label of every point after the authors' k-means (`clustering.py`,
    `k_means` with method 'random', version 'hard', 100 iterations).

    The initial centres are k distinct points drawn at random; each round assigns every
    point to its nearest centre by the Euclidean norm of its offsets, then moves each centre
    to the arithmetic mean of its members; it stops when the summed point-to-centre
    distance changes by less than 0.01. A centre left without members keeps its place (the
    authors' code would divide by zero). Needs k <= len(points).
    """
    centres = points.take(rng.choice(len(points), size=k, replace=False))
    previous = 0.0
    for _ in range(_KMEANS_ITERATIONS):
        distances = np.sqrt(np.sum(points.offsets(centres, signed) ** 2, axis=2))
        labels = np.argmin(distances, axis=0)
        one_hot = np.zeros((k, len(points)))
        one_hot[labels, np.arange(len(points))] = 1.0
        occupied = one_hot.sum(axis=1) > 0
        moved = points.means(one_hot[occupied])
        values, units = centres.values.copy(), centres.units.copy()
        values[occupied], units[occupied] = moved.values, moved.units
        centres = Points(values, units)
        total = float(distances[labels, np.arange(len(points))].sum())
        if abs(previous - total) < _KMEANS_TOLERANCE:
            break
        previous = total
    return centres, labels


def fit_clusters(
    points: Points,
    k: int,
    floor: np.ndarray,
    rng: np.random.Generator,
    covariance: str,
    signed: bool = False,
) -> Clusters:
    """k-means in hypertime, then one covariance per cluster; no EM.

    `covariance="all"` (the authors', `model.py`, `covariance_matrices`): cluster c's
    covariance is the biased covariance (np.cov, bias=True) of the offsets of ALL points
    from centre c. `covariance="members"` (the paper's text): of its members' offsets only.
    Either is regularised by `regularise` with `floor` (d,), the smallest variance allowed
    per dimension, so it is never singular. Clusters without members are dropped.
    `signed` measures offsets on the circles by signed angles (see `Points.offsets`).
    """
    centres, labels = kmeans(points, k, rng, signed)
    counts = np.bincount(labels, minlength=k).astype(np.float64)
    keep = counts > 0
    centres, counts = Points(centres.values[keep], centres.units[keep]), counts[keep]
    labels = (np.cumsum(keep) - 1)[labels]
    delta = points.offsets(centres, signed)
    covariances = np.stack(
        [
            _biased_covariance(delta[c] if covariance == "all" else delta[c, labels == c])
            for c in range(len(counts))
        ]
    )
    return Clusters(centres, regularise(covariances, floor), counts)


def _biased_covariance(offsets: np.ndarray) -> np.ndarray:
    """np.cov(offsets.T, bias=True) of offsets (n, d), as a (d, d) matrix also for d = 1."""
    centred = offsets - offsets.mean(axis=0)
    return centred.T @ centred / offsets.shape[0]
