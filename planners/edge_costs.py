"""What an edge costs when a failed attempt is retried: per time bin, from a Forecast.

The retry model (STRANDS-style): an attempt on an edge departing in bin b takes the bin's
duration d whether it succeeds or fails; after a failure the robot is still at the edge's
start and tries again at once, and every attempt of the sequence is judged by the same bin's
success probability p (the bin of the first departure). The number of attempts N is then
geometric, P(N = k) = (1 - p)^(k - 1) p, and the time spent on the edge is d N:

- mean: E[d N] = d / p;
- quantile at level a: d k with k the smallest integer such that P(N <= k) = 1 - (1 - p)^k >= a;
- CVaR at level a (the mean of the worst 1 - a of outcomes): d (k + (1 - p)^k / (p (1 - a)))
  with the same k (Rockafellar-Uryasev: k + E[(N - k)+] / (1 - a), and E[(N - k)+] =
  (1 - p)^k / p since N is memoryless).

p is raised to `min_success` first: a forecast success of 0 (a closed door) then costs
d / min_success instead of forever, so every edge keeps a finite cost and the planner prefers
to wait for the door. A route's cost is the sum of its edges' costs, each taken at the bin its
departure falls in. For the quantile, that sum is the route's quantile when the edges' retries
are comonotone; CVaR is subadditive, so the sum bounds the route's CVaR from above whatever
the dependence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEFAULT_MIN_SUCCESS = 0.01
MEASURES = ("mean", "quantile", "cvar")

# Slack on the quantile's count so that a level hit exactly (up to rounding) is not rounded up.
_COUNT_TOLERANCE = 1e-9


def _checked_tables(success, duration, min_success: float) -> tuple[np.ndarray, np.ndarray]:
    if not (isinstance(min_success, float | int) and 0 < min_success <= 1):
        raise ValueError(f"min_success must be in (0, 1], got {min_success!r}")
    p = np.asarray(success, dtype=np.float64)
    d = np.asarray(duration, dtype=np.float64)
    if p.shape != d.shape:
        raise ValueError(f"success {p.shape} and duration {d.shape} must have the same shape")
    if not (np.isfinite(p).all() and np.isfinite(d).all()):
        raise ValueError("success and duration must be finite")
    if ((p < 0) | (p > 1)).any():
        raise ValueError("success must be a probability in [0, 1]")
    if (d < 0).any():
        raise ValueError("duration must be non-negative seconds")
    return np.maximum(p, min_success), d


def _checked_level(level: float) -> float:
    if not (isinstance(level, float | int) and 0 < level < 1):
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    return float(level)


def expected_retry_time(success, duration, min_success: float = DEFAULT_MIN_SUCCESS) -> np.ndarray:
    """E[d N] = d / max(p, min_success), elementwise."""
    p, d = _checked_tables(success, duration, min_success)
    return d / p


def attempts_quantile(p: np.ndarray, level: float) -> np.ndarray:
    """The smallest k >= 1 with 1 - (1 - p)^k >= level, for p in (0, 1] (float array)."""
    certain = p >= 1.0
    log_failure = np.log1p(-np.where(certain, 0.5, p))
    k = np.ceil(math.log1p(-level) / log_failure - _COUNT_TOLERANCE)
    return np.where(certain, 1.0, np.maximum(k, 1.0))


def retry_time_quantile(
    success, duration, level: float, min_success: float = DEFAULT_MIN_SUCCESS
) -> np.ndarray:
    """The `level` quantile of d N, elementwise."""
    level = _checked_level(level)
    p, d = _checked_tables(success, duration, min_success)
    return d * attempts_quantile(p, level)


def retry_time_cvar(
    success, duration, level: float, min_success: float = DEFAULT_MIN_SUCCESS
) -> np.ndarray:
    """The CVaR (expected shortfall) of d N at `level`, elementwise."""
    level = _checked_level(level)
    p, d = _checked_tables(success, duration, min_success)
    k = attempts_quantile(p, level)
    return d * (k + (1.0 - p) ** k / (p * (1.0 - level)))


@dataclass(frozen=True)
class RetryCost:
    """How a planner prices an edge: `measure` of the retry time d N (see the module doc).

    Parameters
    ----------
    measure : {"mean", "quantile", "cvar"}
        "mean" plans on expected times; "quantile" and "cvar" are risk-averse.
    level : float
        Level in (0, 1) of the quantile or CVaR (unused by "mean").
    min_success : float
        Floor in (0, 1] on the success probability.
    """

    measure: str = "mean"
    level: float = 0.9
    min_success: float = DEFAULT_MIN_SUCCESS

    def __post_init__(self):
        if self.measure not in MEASURES:
            raise ValueError(f"measure must be one of {MEASURES}, got {self.measure!r}")
        _checked_level(self.level)
        if not (isinstance(self.min_success, float | int) and 0 < self.min_success <= 1):
            raise ValueError(f"min_success must be in (0, 1], got {self.min_success!r}")

    def __call__(self, success, duration) -> np.ndarray:
        """Seconds charged for the edge, elementwise over matching success/duration tables."""
        if self.measure == "mean":
            return expected_retry_time(success, duration, self.min_success)
        if self.measure == "quantile":
            return retry_time_quantile(success, duration, self.level, self.min_success)
        return retry_time_cvar(success, duration, self.level, self.min_success)

    def describe(self) -> str:
        if self.measure == "mean":
            return "expected time"
        return f"{self.measure} {self.level:g} of time"
