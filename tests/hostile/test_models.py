"""Hostile input to the estimators: each fits or raises a clear error, never NaN or a crash."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sklearn.base import clone

from predictors import ESTIMATORS, HyperTimeEM, HyperTimeKM

MONDAY = 1451865600.0
DAY = 86400.0


def spatial_rare_class(seed):
    """Random positions with a class of a few samples (AttributeError before the fix)."""
    rng = np.random.default_rng(seed)
    n, d = int(rng.integers(5, 150)), int(rng.integers(1, 3))
    t = np.sort(rng.uniform(MONDAY, MONDAY + rng.uniform(1e3, 3e6), n))
    y = (rng.random(n) < rng.uniform(0.005, 0.1)).astype(float)
    return np.column_stack([t, rng.normal(size=(n, d))]), y, int(rng.integers(1, 6))


@pytest.mark.parametrize("seed", range(40))
def test_hyt_em_positions_with_a_rare_class_fit(seed):
    X, y, k = spatial_rare_class(seed)
    model = HyperTimeEM(n_components=k, max_periods=2).fit(X, y)
    p = model.predict(X)
    assert np.all(np.isfinite(p)) and np.all((p >= 0) & (p <= 1))
    if min(y.sum(), (1 - y).sum()) <= k:  # too few of a class for k Gaussians: the mean
        np.testing.assert_allclose(p, y.mean())


def test_hyt_em_intensity_with_too_few_occupied_cells_predicts_the_mean_count():
    t = MONDAY + np.arange(40) * 600.0
    X = np.column_stack([t, np.tile([0.0, 1.0], 20)])
    counts = np.zeros(40)
    counts[3] = 5.0
    model = HyperTimeEM(n_components=3, value_type="count").fit(X, counts)
    np.testing.assert_allclose(model.predict(X), counts.mean())
    np.testing.assert_allclose(model.predict_grid(t[:4], [[0.0], [1.0]]), counts.mean())


@pytest.mark.parametrize("where", ["y", "positions"])
def test_hyt_em_huge_values_are_a_clear_error(where):
    t = MONDAY + np.arange(200) * 600.0
    y = 1e300 * (1 + np.cos(2 * np.pi * t / DAY)) if where == "y" else (t % DAY < 3600) * 1.0
    X = t if where == "y" else np.column_stack([t, np.full(200, 1e200)])
    with pytest.raises(ValueError, match=r"values must lie within \+-1e\+150"):
        HyperTimeEM().fit(X, y)


def test_hyt_em_predict_grid_checks_the_positions_width():
    t = MONDAY + np.arange(300) * 600.0
    X = np.column_stack([t, np.sin(t), np.cos(t)])
    model = HyperTimeEM(max_periods=1).fit(X, (t % DAY < 7200).astype(float))
    assert model.predict_grid(t[:3], np.zeros((4, 2))).shape == (3, 4)
    with pytest.raises(ValueError, match=r"positions must have shape \(m, 2\)"):
        model.predict_grid(t[:3], np.zeros(6))
    with pytest.raises(ValueError, match="non-finite"):
        model.predict_grid(t[:3], [[0.0, np.nan]])


@pytest.mark.parametrize("scale", [1e-6, 1e4, 1e120])
def test_hyt_km_continuous_predictions_do_not_depend_on_the_units(scale):
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(MONDAY, MONDAY + 10 * DAY, 600))
    speed = 0.4 + 0.15 * np.cos(2 * np.pi * t / DAY) + 0.02 * rng.normal(size=t.size)
    model = HyperTimeKM(max_periods=1, max_clusters=3, time_step=600.0)
    tq = MONDAY + 10 * DAY + np.arange(0, DAY, 1800.0)
    base = clone(model).fit(t, speed).predict(tq)
    scaled = clone(model).fit(t, speed * scale).predict(tq)
    np.testing.assert_allclose(scaled / scale, base, rtol=1e-9)


def test_hyt_km_refuses_counts_and_positions():
    t = MONDAY + np.arange(10) * 60.0
    with pytest.raises(ValueError, match="count"):
        HyperTimeKM(value_type="count").fit(t, np.arange(10.0))
    with pytest.raises(ValueError, match="position column"):
        HyperTimeKM().fit(np.column_stack([t, t]), np.zeros(10))


samples = st.integers(min_value=2, max_value=60)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
@given(
    n=samples,
    span=st.floats(min_value=60.0, max_value=60 * DAY),
    kind=st.sampled_from(["binary", "continuous"]),
    seed=st.integers(min_value=0, max_value=2**16),
    estimator=st.sampled_from(ESTIMATORS),
)
def test_every_estimator_fits_or_refuses_and_never_returns_nan(n, span, kind, seed, estimator):
    rng = np.random.default_rng(seed)
    t = MONDAY + np.sort(rng.uniform(0, span, n))
    y = (rng.random(n) < 0.3).astype(float) if kind == "binary" else rng.lognormal(size=n)
    params = {"max_periods": 2} if estimator in (HyperTimeEM, HyperTimeKM) else {}
    if estimator is HyperTimeKM:
        params["time_step"] = max(60.0, span / 2000)
    try:
        model = estimator(**params).fit(t, y)
    except ValueError:
        return
    p = model.predict(MONDAY + rng.uniform(-span, 2 * span, 50))
    assert np.all(np.isfinite(p))
    if kind == "binary":
        assert np.all((p >= 0) & (p <= 1))
