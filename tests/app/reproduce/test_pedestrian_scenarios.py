"""Pedestrians: the static-detections test, the two-part intensity, the weekly histogram."""

import numpy as np
import pytest

from chronoenv.app.reproduce.grid import HYT_EM_COMPONENTS
from chronoenv.app.reproduce.pedestrian_scenarios import (
    TWO_PART,
    CountGrid,
    _candidates,
    _per_cell,
    count_grid,
    recording_windows,
    run_pedestrians,
)
from chronoenv.app.reproduce.scenario_report import ReproduceRun
from chronoenv.app.reproduce.scores_csv import read_scores_csv
from chronoenv.app.reproduce.static_detections import fit_two_part, static_excess
from chronoenv.data import Detections
from predictors import Hist, HyperTimeEM

DAY = 86400.0


def test_only_counts_the_rates_make_implausible_are_static():
    counts = np.array([[0.0, 1.0, 10.0], [2.0, 0.0, 3.0]])
    rates = np.ones_like(counts)
    # Bonferroni bound 0.05 / 6: P(N >= 10 | 1) = 1.1e-7 is below it, P(N >= 3 | 1) = 0.080
    # and P(N >= 2 | 1) = 0.26 are not.
    np.testing.assert_array_equal(static_excess(counts, rates), [[0, 0, 9], [0, 0, 0]])
    # a looser alpha: P(N >= 3 | 1) = 0.0803 < 0.5 / 6 = 0.0833
    np.testing.assert_allclose(static_excess(counts, rates, alpha=0.5), [[0, 0, 9], [0, 0, 2]])


def test_a_count_where_the_rate_is_zero_is_all_static():
    np.testing.assert_array_equal(static_excess(np.array([0.0, 1.0]), np.zeros(2)), [0.0, 1.0])


@pytest.mark.parametrize(
    ("counts", "rates", "alpha", "message"),
    [
        (np.ones(2), np.ones(3), 0.05, "same shape"),
        (np.array([-1.0, 0.0]), np.ones(2), 0.05, "counts"),
        (np.ones(2), np.array([np.nan, 1.0]), 0.05, "rates"),
        (np.ones(2), np.ones(2), 1.0, "alpha"),
    ],
)
def test_bad_input_names_the_argument(counts, rates, alpha, message):
    with pytest.raises(ValueError, match=message):
        static_excess(counts, rates, alpha)


def test_counts_the_model_explains_leave_the_static_part_empty():
    rng = np.random.default_rng(0)
    cells = np.array(np.meshgrid(np.arange(3.0), np.arange(3.0))).reshape(2, -1).T
    X = np.column_stack([np.repeat(1800.0 * np.arange(4), 9), np.tile(cells, (4, 1))])
    y = rng.poisson(1.0, 36).astype(float)
    model = HyperTimeEM(
        n_components=2, value_type="count", initial_periods=[DAY], max_periods=1
    ).fit(X, y)
    dynamic, static = fit_two_part(model, X, y)
    np.testing.assert_array_equal(static.predict(X), np.zeros(36))
    np.testing.assert_allclose(dynamic.predict(X), model.predict(X))


def _grid_with_a_burst():
    """Counts on 12 x 12 cells of 20 cm over 16 half hours: people along a corridor (x
    around 1 m) busiest at midday, and one cell holding 300 extra detections in one half
    hour (a thing that stood still)."""
    rng = np.random.default_rng(0)
    times = 9 * 3600.0 + 1800.0 * (np.arange(16) + 0.5)
    axis = 0.2 * (np.arange(12) + 0.5)
    cx, cy = np.meshgrid(axis, axis)
    centres = np.column_stack([cx.ravel(), cy.ravel()])
    hour = (times % DAY) / 3600
    rate = (
        3.0 * np.exp(-((hour - 13) ** 2) / 8)[:, None] * np.exp(-((centres[:, 0] - 1.1) ** 2) / 0.1)
    )
    counts = rng.poisson(rate).astype(float)
    burst = 11 * 12 + 2  # the cell at (0.5, 2.3) m, far from the corridor
    counts[14, burst] += 300.0
    X = np.column_stack([np.repeat(times, len(centres)), np.tile(centres, (len(times), 1))])
    return X, counts, burst, times, centres


def test_the_two_part_intensity_spreads_a_burst_evenly_over_the_day():
    X, counts, burst, times, centres = _grid_with_a_burst()
    model = HyperTimeEM(
        n_components=2, value_type="count", initial_periods=[DAY], max_periods=1
    ).fit(X, counts.ravel())
    dynamic, static = fit_two_part(model, X, counts.ravel())
    excess = static_excess(counts.ravel(), model.predict(X))
    # the burst is found and holds almost all the excess (the rest: a few people at the
    # window's ends, where the daily Gaussians' tails fall faster than the true profile)
    assert excess.reshape(counts.shape)[14, burst] > 250
    assert excess.reshape(counts.shape)[14, burst] > 0.9 * excess.sum()
    assert static.periods_.size == 0
    static_counts = static.predict_grid(times, centres)
    # time-constant, holding the excess (its calibration keeps the total), most at the burst
    np.testing.assert_allclose(static_counts, np.broadcast_to(static_counts[0], counts.shape))
    assert static_counts.sum() == pytest.approx(excess.sum())
    assert static_counts[0].argmax() == burst
    # the dynamic part keeps the people along the corridor; the burst no longer pulls it
    dynamic_counts = dynamic.predict_grid(times, centres)
    assert dynamic_counts.sum() == pytest.approx(counts.sum() - excess.sum())
    assert centres[dynamic_counts.sum(axis=0).argmax(), 0] == pytest.approx(1.1)
    fitted_on_all = model.predict_grid(times, centres)
    assert dynamic_counts[14, burst] < 0.1 * fitted_on_all[14, burst]


def test_with_one_training_day_the_weekly_histogram_is_scored_once_and_equals_mean():
    rng = np.random.default_rng(1)
    times = np.concatenate([rng.uniform(9, 17, 300), rng.uniform(33, 41, 300)]) * 3600
    d = Detections(times, rng.uniform(0, 1, (600, 2)), (0.0, 2 * DAY), (0.0, 1.0), (0.0, 1.0))
    learn, act = recording_windows(d)
    candidates, _, _, _ = _candidates(["Mean", "WeekHist"], d, learn, progress=False)
    assert [(model, parameter) for model, parameter, _ in candidates] == [
        ("Mean", None),
        ("WeekHist", 0),
    ]
    train, test = count_grid(d, learn, 0.2, 600.0), count_grid(d, act, 0.2, 600.0)
    mean, week = (predict(train, test) for _, _, predict in candidates)
    np.testing.assert_array_equal(week, mean)
    np.testing.assert_allclose(mean[0], train.counts.mean(axis=0))


def test_a_histogram_per_cell_is_the_cell_mean_per_bin_or_overall():
    """Hist_4 (6-hour bins): training time cells in bins 0, 0, 1; test time cells in bins
    0, 1 and 2, which the training window never saw (the cell's mean)."""
    centres = np.zeros((2, 2))
    train = CountGrid(
        np.array([1.0, 2.0, 7.0]) * 3600, centres, np.array([[1.0, 0], [3, 0], [5, 2]]), 0.1, 60
    )
    test = CountGrid(np.array([1.5, 8.0, 13.0]) * 3600, centres, np.zeros((3, 2)), 0.1, 60)
    predicted = _per_cell(Hist(4, value_type="count"), train, test)
    np.testing.assert_allclose(predicted, [[2.0, 0.0], [5.0, 2.0], [3.0, 2 / 3]], rtol=1e-15)


def test_the_scenario_scores_the_two_part_intensity_beside_hyt_em(tmp_path):
    """A small two-day recording: people along a line x = 0.5 m busiest at midday, and a
    thing standing still at (0.15, 0.85) m for the last half hour of day 1."""
    rng = np.random.default_rng(2)
    hours = np.concatenate([rng.normal(13, 2, 400), rng.normal(37, 2, 400)])
    hours = hours[(hours % 24 > 8.6) & (hours % 24 < 17.9)]
    walking = np.column_stack([rng.normal(0.5, 0.05, hours.size), rng.uniform(0, 1, hours.size)])
    standing = 17.0 + rng.uniform(0, 0.5, 300)
    times = np.concatenate([hours, standing, [8.6, 17.9, 32.6, 41.9]]) * 3600
    positions = np.vstack([walking, np.tile([0.15, 0.85], (300, 1)), np.full((4, 2), 0.5)]).clip(
        0, 1
    )
    folder = tmp_path / "lincoln_pedestrians"
    folder.mkdir()
    header = f"0 {2 * DAY:.0f}\n0 1\n0 1\n"
    rows = "\n".join(f"{t:.0f} {x:.4f} {y:.4f}" for t, (x, y) in zip(times, positions, strict=True))
    (folder / "two_days.txt").write_text(header + rows + "\n")

    run = ReproduceRun(
        tmp_path,
        tmp_path / "out",
        models=["HyT-EM"],
        progress=False,
        log=lambda line: None,
        protocol="held-out",
    )
    results = run_pedestrians(run)
    out = tmp_path / "out" / "pedestrians"
    for name in ("mse.csv", "mse_detected.csv", "validation.csv", "validation_detected.csv"):
        rows_by_model = {(s.model, s.parameter) for s in read_scores_csv(out / name)}
        assert rows_by_model == {(m, k) for m in ("HyT-EM", TWO_PART) for k in HYT_EM_COMPONENTS}
    assert len(read_scores_csv(out / "mse.csv")) == 2 * len(HYT_EM_COMPONENTS) * 9
    assert [r.name for r in results] == [
        "lincoln_pedestrians",
        "lincoln_pedestrians (cells with detections)",
        "lincoln_pedestrians (held-out)",
        "lincoln_pedestrians (cells with detections) (held-out)",
    ]
    assert (out / "lincoln_pedestrians_static.png").stat().st_size > 0
    assert not (out / "lincoln_pedestrians_reduction.png").exists()  # no Mean to relate to


def test_grid_samples_follow_the_order_of_the_counts():
    positions = np.array([[0.05, 0.15], [0.15, 0.05]])
    d = Detections(np.array([100.0, 700.0]), positions, (0.0, 1200.0), (0.0, 0.2), (0.0, 0.2))
    grid = count_grid(d, (0.0, 1200.0), cell=0.1, step=600.0)
    X, y = grid.samples(), grid.counts.ravel()
    np.testing.assert_allclose(X[y > 0], [[300.0, 0.05, 0.15], [900.0, 0.15, 0.05]])
    assert X.shape == (8, 3)
