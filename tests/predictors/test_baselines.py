"""Mean, Hist and FreMEn against the paper's check values and hand computations."""

import numpy as np
import pytest
from reference_values import DOOR_MSE

from predictors import FreMEn, Hist, Mean, spectrum


def build(name, parameter):
    return {"Mean": lambda p: Mean(), "Hist": Hist, "FreMEn": FreMEn}[name](parameter)


@pytest.mark.parametrize(("name", "parameter"), DOOR_MSE, ids=lambda v: str(v))
def test_door_mse_matches_reference(greg_door, name, parameter):
    times, states, tests = greg_door
    model = build(name, parameter).fit(times, states)
    mse = [np.mean((model.predict(t) - s) ** 2) for t, s in tests]
    np.testing.assert_allclose(mse, DOOR_MSE[(name, parameter)], atol=1e-4)


def test_mean_clips_binary_but_not_continuous():
    t = np.arange(10.0)
    assert Mean().fit(t, np.zeros(10)).predict([5.0])[0] == 0.001
    assert Mean().fit(t, np.ones(10)).predict([5.0])[0] == 0.999
    assert Mean().fit(t, np.full(10, 2.5)).predict([5.0])[0] == 2.5


def test_hist_bins_by_utc_seconds_with_empty_bins_at_half():
    # Four 6-hour bins; samples only in bins 0 and 2.
    day = 86400
    t = np.array([0, 3600, 12 * 3600, 13 * 3600, 14 * 3600]) + 10 * day
    y = np.array([1, 0, 1, 1, 0])
    model = Hist(bins=4).fit(t, y)
    np.testing.assert_allclose(model.bin_means_, [0.5, 0.5, 2 / 3, 0.5])
    query = np.array([1800, 7 * 3600, 12.5 * 3600, 23 * 3600]) + 3 * day
    np.testing.assert_allclose(model.predict(query), [0.5, 0.5, 2 / 3, 0.5])


def test_hist_empty_bin_of_continuous_values_predicts_the_mean():
    model = Hist(bins=2).fit([0.0, 3600.0], [0.2, 0.4])
    assert model.predict([50000.0])[0] == pytest.approx(0.3)


def naive_fremen_prediction(t_train, y_train, t_query, periods, order):
    mean = y_train.mean()
    comps = []
    for T in periods:
        w = 2 * np.pi / T
        re = np.sum((y_train - mean) * np.cos(w * t_train)) / len(t_train)
        im = np.sum((y_train - mean) * np.sin(w * t_train)) / len(t_train)
        comps.append((np.hypot(re, im), np.arctan2(im, re), T))
    comps.sort(key=lambda c: -c[0])
    p = np.full(len(t_query), mean)
    for amplitude, phase, T in comps[:order]:
        p += 2 * amplitude * np.cos(2 * np.pi * t_query / T - phase)
    return p


def test_fremen_matches_a_naive_implementation():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 20 * 86400, 3000))
    y = 1.0 + np.cos(2 * np.pi * t / 86400) + 0.3 * rng.normal(size=t.size)
    query = np.linspace(20 * 86400, 27 * 86400, 500)
    model = FreMEn(order=3).fit(t, y)
    expected = naive_fremen_prediction(t, y, query, model.candidate_periods_, 3)
    np.testing.assert_allclose(model.predict(query), expected, atol=1e-9)
    assert model.value_type_ == "continuous"


def test_fremen_partial_fit_equals_fit():
    rng = np.random.default_rng(4)
    t = rng.uniform(1.45e9, 1.45e9 + 21 * 86400, 4000)
    y = (rng.random(t.size) < 0.5 + 0.4 * np.cos(2 * np.pi * t / 86400)).astype(float)
    batch = FreMEn(order=4).fit(t, y)
    incremental = FreMEn(order=4)
    for chunk in np.array_split(np.arange(t.size), 7):
        incremental.partial_fit(t[chunk], y[chunk])
    for name in ("periods_", "amplitudes_", "phases_"):
        np.testing.assert_allclose(getattr(incremental, name), getattr(batch, name), atol=1e-9)
    query = np.linspace(1.45e9, 1.46e9, 300)
    np.testing.assert_allclose(incremental.predict(query), batch.predict(query), atol=1e-9)


def test_fremen_order_zero_is_the_mean_and_binary_is_clipped():
    t = np.arange(0, 7 * 86400, 60.0)
    y = ((t % 86400) < 8640).astype(float)  # open a tenth of each day
    assert FreMEn(order=0).fit(t, y).predict([123.0])[0] == pytest.approx(y.mean())
    p = FreMEn(order=5).fit(t, y).predict(t)
    assert p.min() >= 0.01 and p.max() <= 0.99
    np.testing.assert_allclose(FreMEn(order=5).fit(t, y).predict_proba(t).sum(axis=1), 1.0)


def test_fremen_order_larger_than_candidates():
    with pytest.raises(ValueError, match="exceeds the 3 candidate periods"):
        FreMEn(order=4, periods=[100.0, 200.0, 300.0]).fit([0.0, 1.0], [0.0, 1.0])


def test_fremen_per_series_equals_one_model_per_series():
    from predictors.fremen import fit_per_series, predict_per_series

    rng = np.random.default_rng(5)
    t = np.arange(0, 2 * 86400, 600.0) + 1.49e9
    values = rng.poisson(1 + np.cos(2 * np.pi * t / 86400)[:, None] * rng.random(6)).astype(float)
    query = t[-50:] + 86400
    fitted = fit_per_series(t, values, order=3)
    together = predict_per_series(query, *fitted)
    for j in range(values.shape[1]):
        alone = FreMEn(order=3, value_type="continuous").fit(t, values[:, j])
        np.testing.assert_allclose(fitted[1][j], alone.periods_)
        np.testing.assert_allclose(together[:, j], alone.predict(query), atol=1e-9)


@pytest.mark.parametrize(
    ("times", "message"),
    [
        ([], "times is empty"),
        ([0.0, np.nan], r"times holds a non-finite value \(NaN\) at index 1"),
        ([0.0, 1j], "times holds complex numbers"),
        (["shut", "open"], "times must hold numbers"),
    ],
)
def test_fremen_per_series_names_bad_times_as_the_spectrum_does(times, message):
    from predictors.fremen import fit_per_series

    values = np.zeros(len(times))
    with pytest.raises(ValueError, match=message):
        spectrum(times, values, [10.0])
    with pytest.raises(ValueError, match=message):
        fit_per_series(times, values, order=1, periods=[10.0])


def test_a_refused_first_partial_fit_leaves_no_candidate_periods_behind():
    t = np.arange(0.0, 86400.0, 600.0) + 1.49e9
    values = (np.cos(2 * np.pi * t / 86400) > 0).astype(float)
    model = FreMEn(order=1, periods=[1e-9])  # below the resolution of times near 1.5e9 s
    with pytest.raises(ValueError, match="below the time resolution"):
        model.partial_fit(t, values)
    model.set_params(periods=[86400.0, 3600.0])
    fresh = FreMEn(order=1, periods=[86400.0, 3600.0]).fit(t, values)
    np.testing.assert_array_equal(model.partial_fit(t, values).predict(t), fresh.predict(t))
