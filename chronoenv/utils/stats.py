"""The statistics every report shares: a mean with its Student-t confidence interval.

At level L over n values: mean +- t_{(1+L)/2, n-1} s / sqrt(n) (s the sample standard
deviation); undefined (None) for a single value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["CI_LEVEL", "Interval", "finite_sample", "t_interval", "unit_level"]

CI_LEVEL = 0.95


@dataclass(frozen=True)
class Interval:
    """A mean and its confidence interval [low, high] (None when undefined) over n values."""

    mean: float
    low: float | None
    high: float | None
    n: int


def finite_sample(values, name: str) -> np.ndarray:
    """`values` as a float64 vector; ValueError naming `name` if empty, not 1-D or not finite."""
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError(f"{name} holds a non-finite value")
    return x


def unit_level(level: float, name: str = "level") -> float:
    """`level` as a float in (0, 1); ValueError naming `name` otherwise."""
    if not (isinstance(level, int | float) and 0 < level < 1):
        raise ValueError(f"{name} must be in (0, 1), got {level!r}")
    return float(level)


def t_interval(values, level: float = CI_LEVEL) -> Interval:
    """The mean of `values` with its Student-t confidence interval at `level`."""
    x = finite_sample(values, "values")
    level = unit_level(level)
    mean = float(x.mean())
    if x.size < 2:
        return Interval(mean, None, None, 1)
    half = float(stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return Interval(mean, mean - half, mean + half, int(x.size))
