"""WeekHist: bins of the UTC week, smoothing along the week, clipping, and its checks."""

import numpy as np
import pytest

from predictors import WeekHist, load
from predictors.week_hist import circular_smooth, week_bins

MONDAY = 1451865600.0  # 2016-01-04 00:00 UTC
WEEK = 604800.0


def test_week_bins_start_on_monday_utc():
    t = MONDAY + np.array([0.0, 299.0, 300.0, WEEK - 1.0, WEEK, 3 * WEEK + 600.5])
    np.testing.assert_array_equal(week_bins(t, 2016), [0, 0, 1, 2015, 0, 2])
    # 2016-01-09 is a Saturday: hour 5 * 24 + 13 of the week.
    assert week_bins(np.array([MONDAY + 5 * 86400 + 13.5 * 3600]), 168)[0] == 133


def test_circular_smooth_against_a_naive_sum():
    rng = np.random.default_rng(0)
    values = rng.random(12)
    for h in (0, 1, 3, 5):
        naive = [
            sum((h + 1 - abs(d)) * values[(i + d) % 12] for d in range(-h, h + 1))
            for i in range(12)
        ]
        np.testing.assert_allclose(circular_smooth(values, h), naive, rtol=1e-12)


def test_bin_means_empty_bins_and_clipping():
    # Hourly bins; Monday 09:00 open twice in two weeks, Monday 10:00 closed, rest unseen.
    t = MONDAY + np.array([9.2, 10.5, WEEK / 3600 + 9.7, WEEK / 3600 + 10.1]) * 3600
    y = np.array([1.0, 0.0, 1.0, 0.0])
    model = WeekHist(bins=168).fit(t, y)
    query = MONDAY + 7 * WEEK + np.array([9.5, 10.5, 11.5]) * 3600
    np.testing.assert_allclose(model.predict(query), [0.999, 0.001, 0.5])
    continuous = WeekHist(bins=168).fit(t, y * 0.3 + 0.1)
    np.testing.assert_allclose(continuous.predict(query), [0.4, 0.1, 0.25])


def test_smoothing_borrows_from_neighbouring_bins():
    # Counts 1 in bin 9 (value 1) and 1 in bin 11 (value 0): smoothed with h = 1, bin 10
    # sees both at weight 1 (mean 0.5) and bin 9 sees itself at 2, bin 11 at 0: 1.
    t = MONDAY + np.array([9.5, 11.5]) * 3600
    model = WeekHist(bins=168, smoothing=1, value_type="continuous").fit(t, [1.0, 0.0])
    hours = MONDAY + np.array([8.5, 9.5, 10.5, 11.5, 12.5, 13.5]) * 3600
    np.testing.assert_allclose(model.predict(hours), [1.0, 1.0, 0.5, 0.0, 0.0, 0.5])


def test_partial_fit_equals_one_fit():
    rng = np.random.default_rng(1)
    t = MONDAY + rng.uniform(0, 3 * WEEK, 500)
    y = (rng.random(500) < 0.3).astype(float)
    whole = WeekHist(smoothing=2).fit(t, y)
    parts = WeekHist(smoothing=2).partial_fit(t[:200], y[:200]).partial_fit(t[200:], y[200:])
    np.testing.assert_allclose(parts.bin_means_, whole.bin_means_, rtol=1e-12)


def test_save_and_load(tmp_path):
    t = MONDAY + np.arange(0, 2 * WEEK, 600.0)
    y = ((t % 86400) // 3600 == 9).astype(float)
    model = WeekHist(smoothing=1).fit(t, y)
    restored = load(model.save(tmp_path / "week.npz"))
    np.testing.assert_array_equal(restored.predict(t + WEEK), model.predict(t + WEEK))


@pytest.mark.parametrize(
    ("params", "name"),
    [
        ({"bins": 0}, "bins"),
        ({"smoothing": -1}, "smoothing"),
        ({"bins": 4, "smoothing": 2}, "smoothing"),
    ],
)
def test_bad_parameters_raise(params, name):
    with pytest.raises(ValueError, match=name):
        WeekHist(**params).fit([MONDAY, MONDAY + 60.0], [0.0, 1.0])


def test_positions_are_refused():
    with pytest.raises(ValueError, match="position column"):
        WeekHist().fit(np.column_stack([[MONDAY, MONDAY + 60], [0.0, 1.0]]), [0.0, 1.0])
