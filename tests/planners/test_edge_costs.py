"""Retry costs against the geometric distribution summed term by term."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planners.edge_costs import (
    RetryCost,
    expected_retry_time,
    retry_time_cvar,
    retry_time_quantile,
)


def geometric_pmf(p: float) -> tuple[np.ndarray, np.ndarray]:
    """Attempts k = 1..K and P(N = k), K far enough that the tail is below 1e-15."""
    k = np.arange(1, 20_000)
    pmf = (1 - p) ** (k - 1) * p
    keep = np.cumsum(pmf) < 1 - 1e-15
    keep[np.argmin(keep)] = True  # the first term that completes the mass
    return k[keep], pmf[keep]


def naive_quantile(p: float, level: float) -> int:
    k, pmf = geometric_pmf(p)
    return int(k[np.flatnonzero(np.cumsum(pmf) >= level - 1e-12)[0]])


def naive_cvar(p: float, level: float) -> float:
    """(1 / (1 - level)) * integral over u in [level, 1] of the u-quantile, by atoms."""
    k, pmf = geometric_pmf(p)
    upper = np.cumsum(pmf)
    lower = upper - pmf
    mass_above = np.clip(upper - np.maximum(lower, level), 0, None)
    return float((k * mass_above).sum() / (1 - level))


def test_expected_time_is_duration_over_success_with_a_floor():
    np.testing.assert_allclose(
        expected_retry_time([1.0, 0.5, 0.25, 0.0], [10.0, 10.0, 4.0, 3.0]),
        [10.0, 20.0, 16.0, 300.0],
    )
    assert expected_retry_time([0.0], [3.0], min_success=0.1)[0] == pytest.approx(30.0)


@given(st.floats(0.02, 1.0), st.floats(0.01, 0.99))
def test_quantile_and_cvar_match_the_geometric_distribution(p, level):
    d = 7.0
    quantile = retry_time_quantile([p], [d], level)[0]
    cvar = retry_time_cvar([p], [d], level)[0]
    assert quantile == pytest.approx(d * naive_quantile(p, level))
    assert cvar == pytest.approx(d * naive_cvar(p, level), rel=1e-6)
    assert cvar >= quantile - 1e-9 and cvar >= d / p - 1e-9


def test_hand_values_of_the_risk_measures():
    # p = 1/2: P(N <= k) = 1 - 2^-k, so the 0.9-quantile is 4 attempts; CVaR 0.9 = 4 + 2^-4 /
    # (0.5 * 0.1) = 5.25 attempts.
    assert retry_time_quantile([0.5], [10.0], 0.9)[0] == pytest.approx(40.0)
    assert retry_time_cvar([0.5], [10.0], 0.9)[0] == pytest.approx(52.5)
    # A certain edge costs its duration at every level.
    assert retry_time_quantile([1.0], [3.0], 0.999)[0] == 3.0
    assert retry_time_cvar([1.0], [3.0], 0.999)[0] == 3.0
    # Exactly on a level: 1 - 0.5^2 = 0.75 is reached with k = 2, not 3.
    assert retry_time_quantile([0.5], [1.0], 0.75)[0] == 2.0


def test_retry_cost_dispatches_and_validates():
    assert RetryCost()([0.5], [2.0])[0] == pytest.approx(4.0)
    assert RetryCost("quantile", 0.9)([0.5], [10.0])[0] == pytest.approx(40.0)
    assert RetryCost("cvar", 0.9)([0.5], [10.0])[0] == pytest.approx(52.5)
    with pytest.raises(ValueError, match="measure"):
        RetryCost("median")
    with pytest.raises(ValueError, match="level"):
        RetryCost("cvar", 1.0)
    with pytest.raises(ValueError, match="min_success"):
        RetryCost(min_success=0.0)
    with pytest.raises(ValueError, match="probability"):
        expected_retry_time([1.5], [1.0])
    with pytest.raises(ValueError, match="non-negative"):
        expected_retry_time([1.0], [-1.0])
    with pytest.raises(ValueError, match="same shape"):
        expected_retry_time([1.0, 1.0], [1.0])
