"""Forecast tables: shapes, static and model rules, the oracle against hand averages, look-ups."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import BaseEstimator
from stub_models import Constant
from tiny_maps import tiny_graph

from chronoenv.core.forecast import Forecast, build_forecast
from chronoenv.core.processes import Doors, GriddedTraversal, GridTable, RecordedTraversal
from chronoenv.core.timegrid import MONDAY_ORIGIN, TimeGrid
from chronoenv.core.world import World
from chronoenv.data.synthetic import synthetic_world
from predictors import FreMEn

DAY, HOUR, MINUTE = 86400.0, 3600.0, 60.0
T0 = MONDAY_ORIGIN
SPLIT = T0 + DAY
MINUTES = 2880  # two days: the learn day and the act day


class LastValue(BaseEstimator):
    """Predicts the last training value everywhere: shows what the model was fitted on."""

    def fit(self, X, y):
        self.value_ = float(np.asarray(y)[np.argmax(np.asarray(X)[:, 0])])
        return self

    def predict(self, X):
        return np.full(np.asarray(X).shape[0], self.value_)


def table_world() -> World:
    """Tables per minute; edge A->B has a door closed over act minutes 1445..1451.

    Learn attempts: 12 on A->B (success alternating, durations 10..21), 3 on B->A, none on
    B->C. People: node A holds minute % 3, node B 2, node C 0.
    """
    clock = TimeGrid(T0, MINUTE, MINUTES)
    m = np.arange(MINUTES)
    p = np.vstack([np.where((m // 5) % 2 == 0, 0.2, 0.8), np.ones(MINUTES), np.full(MINUTES, 0.5)])
    duration = np.vstack([10.0 + m % 10, np.full(MINUTES, 3.0), np.full(MINUTES, 4.0)])
    edges = np.array([0] * 12 + [1] * 3)
    times = np.concatenate([T0 + 3600.0 * np.arange(12), T0 + 100.0 * np.arange(1, 4)])
    durations = np.concatenate([10.0 + np.arange(12), [2.0, 3.0, 7.0]])
    success = np.concatenate([np.arange(12) % 2 == 0, [True, True, False]])
    doors = np.ones((1, MINUTES), dtype=bool)
    doors[0, 1445:1452] = False
    return World(
        tiny_graph(),
        span=(T0, T0 + MINUTES * MINUTE),
        split_time=SPLIT,
        traversal=GriddedTraversal(clock, p, duration, (edges, times, durations, success), 0.1),
        people=GridTable(clock, np.vstack([m % 3, np.full(MINUTES, 2.0), np.zeros(MINUTES)])),
        doors=Doors(GridTable(clock, doors), np.array([0, -1, -1])),
        name="tables",
    )


ACT_HOUR = TimeGrid(SPLIT, 600.0, 6)  # six 10-minute bins


def test_static_forecast_uses_learn_means_and_priors():
    forecast = build_forecast(table_world(), None, ACT_HOUR)
    assert forecast.model == "static"
    assert forecast.success.shape == forecast.duration.shape == (3, 6)
    assert forecast.people.shape == (3, 6)
    np.testing.assert_allclose(forecast.success[0], 0.5)  # 6 of 12 succeeded
    np.testing.assert_allclose(forecast.duration[0], 15.5)  # mean of 10..21
    np.testing.assert_allclose(forecast.success[1], 2 / 3)
    np.testing.assert_allclose(forecast.duration[1], 4.0)
    # B->C was never attempted: the pooled success rate, and its length at 0.5 m/s.
    np.testing.assert_allclose(forecast.success[2], 8 / 15)
    np.testing.assert_allclose(forecast.duration[2], 8.0)
    np.testing.assert_allclose(forecast.people[:, 0], [1.0, 2.0, 0.0])
    assert build_forecast(table_world(), "static", ACT_HOUR).model == "static"


def test_model_is_fitted_on_each_elements_learn_samples():
    world = table_world()
    forecast = build_forecast(world, LastValue(), ACT_HOUR)
    np.testing.assert_allclose(forecast.success[0], 0.0)  # attempt 11 failed
    np.testing.assert_allclose(forecast.duration[0], 21.0)
    np.testing.assert_allclose(forecast.success[1], 2 / 3)  # 3 < min_samples: the mean
    np.testing.assert_allclose(forecast.people[0], 1439 % 3)  # last learn minute
    few = build_forecast(world, LastValue(), ACT_HOUR, min_samples=3)
    np.testing.assert_allclose(few.success[1], 0.0)
    np.testing.assert_allclose(few.duration[1], 7.0)


def test_model_predictions_are_clipped_to_what_the_quantity_can_be():
    world = table_world()
    high = build_forecast(world, Constant(value=100.0), ACT_HOUR)
    np.testing.assert_allclose(high.success[0], 1.0)
    np.testing.assert_allclose(high.duration[0], 21.0)  # the largest learn duration
    np.testing.assert_allclose(high.people[0], 2.0)  # the largest learn count
    low = build_forecast(world, Constant(value=-5.0), ACT_HOUR)
    np.testing.assert_allclose(low.success[0], 0.0)
    np.testing.assert_allclose(low.duration[0], 10.0)
    np.testing.assert_allclose(low.people[0], 0.0)
    assert low.model == "Constant(value=-5.0)"


def test_oracle_equals_hand_averaged_truth():
    forecast = build_forecast(table_world(), "oracle", ACT_HOUR)
    assert forecast.model == "oracle"
    # Bin 0 = act minutes 1440..1449: p 0.2 on 1440..1444, 0.8 on 1445..1449 but the door
    # is closed; bin 1: closed on 1450, 1451, then 0.2 x 3 and 0.8 x 5; later bins 0.5.
    np.testing.assert_allclose(forecast.success[0], [0.1, 0.46, 0.5, 0.5, 0.5, 0.5])
    np.testing.assert_allclose(forecast.success[1:], [[1.0] * 6, [0.5] * 6])
    np.testing.assert_allclose(forecast.duration[0], 14.5)  # mean of 10..19
    np.testing.assert_allclose(forecast.duration[2], 4.0)
    # m % 3 over minutes 1440..1449 sums to 9, over 1450..1459 to 10, over 1460..1469 to 11.
    np.testing.assert_allclose(forecast.people[0], [0.9, 1.0, 1.1, 0.9, 1.0, 1.1])
    np.testing.assert_allclose(forecast.people[1:], [[2.0] * 6, [0.0] * 6])


def test_oracle_of_recorded_attempts_averages_the_no_attempt_rule():
    # Act attempts on A->B at 10:00 (success, 5 s) and 10:40 (failure, 9 s). In the bin
    # [10:00, 10:20), minutes centred at 10:00:30..10:09:30 are within 10 min of the 10:00
    # attempt, the ten later ones draw from the same hour: (1 + 0.5) / 2 and (5 + 7) / 2.
    attempts = [
        (
            np.array([SPLIT + 10 * HOUR, SPLIT + 10 * HOUR + 2400]),
            np.array([5.0, 9.0]),
            np.array([True, False]),
        ),
        (np.array([T0 + 60.0]), np.array([3.0]), np.array([False])),
        (np.empty(0), np.empty(0), np.empty(0, dtype=bool)),
    ]
    world = World(tiny_graph(), (T0, T0 + 2 * DAY), SPLIT, RecordedTraversal(attempts))
    forecast = build_forecast(world, "oracle", TimeGrid(SPLIT + 10 * HOUR, 1200.0, 1))
    # B->C, never attempted and without a stand-in, takes the pooled rate (1 of 3) with the
    # pooled median durations of successes (5 s) and failures (9 s and 3 s: 6 s).
    np.testing.assert_allclose(forecast.success[:, 0], [0.75, 0.0, 1 / 3])
    np.testing.assert_allclose(forecast.duration[:, 0], [6.0, 3.0, 5 / 3 + 4.0])
    assert forecast.people is None


def test_oracle_needs_the_act_part():
    with pytest.raises(ValueError, match="outside the act part"):
        build_forecast(table_world(), "oracle", TimeGrid(T0, 600.0, 6))


def test_lookups_equal_the_tables():
    forecast = build_forecast(table_world(), "oracle", ACT_HOUR)
    t = SPLIT + 1234.0  # bin 2
    assert forecast.edge_at(0, t) == (forecast.success[0, 2], forecast.duration[0, 2])
    assert forecast.people_at(1, t) == 2.0
    edges = np.array([0, 2, 1, 0])
    times = SPLIT + np.array([10.0, 700.0, 3000.0, 3599.0])
    p, d = forecast.edges_at(edges, times)
    loop = [forecast.edge_at(int(e), float(s)) for e, s in zip(edges, times, strict=True)]
    np.testing.assert_array_equal(p, [x for x, _ in loop])
    np.testing.assert_array_equal(d, [y for _, y in loop])
    people = forecast.people_at_nodes(np.array([[0], [1]]), times[None, :])
    assert people.shape == (2, 4)
    np.testing.assert_array_equal(people[1], 2.0)
    assert forecast.edge_at(0, SPLIT + 1e6, clip=True) == forecast.edge_at(0, SPLIT + 3599.0)


def test_lookup_errors():
    forecast = build_forecast(table_world(), None, ACT_HOUR)
    with pytest.raises(ValueError, match="outside the grid"):
        forecast.edge_at(0, SPLIT + HOUR)
    with pytest.raises(ValueError, match="outside the grid"):
        forecast.people_at_nodes([0, 1], [SPLIT, SPLIT - 1.0])
    with pytest.raises(ValueError, match="e must be an index"):
        forecast.edge_at(3, SPLIT)
    with pytest.raises(ValueError, match="edges holds index -1"):
        forecast.edges_at([-1], [SPLIT])
    with pytest.raises(ValueError, match="n must be an index"):
        forecast.people_at(-1, SPLIT)
    no_people = Forecast(ACT_HOUR, forecast.success, forecast.duration, None, "x")
    with pytest.raises(ValueError, match="no people"):
        no_people.people_at(0, SPLIT)


def test_forecast_rejects_bad_tables():
    good = np.zeros((3, 6))
    with pytest.raises(ValueError, match="success must have shape"):
        Forecast(ACT_HOUR, np.zeros((3, 5)), good, None, "x")
    with pytest.raises(ValueError, match="differ"):
        Forecast(ACT_HOUR, good, np.zeros((2, 6)), None, "x")
    bad = good.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="people holds a non-finite"):
        Forecast(ACT_HOUR, good, good, bad, "x")


def test_build_forecast_rejects_bad_arguments():
    world = table_world()
    with pytest.raises(ValueError, match="model must be"):
        build_forecast(world, "fremen", ACT_HOUR)
    with pytest.raises(ValueError, match="model must be"):
        build_forecast(world, object(), ACT_HOUR)
    with pytest.raises(ValueError, match="grid must be a TimeGrid"):
        build_forecast(world, None, (SPLIT, 600.0, 6))
    with pytest.raises(ValueError, match="min_samples"):
        build_forecast(world, None, ACT_HOUR, min_samples=0)


def test_fremen_beats_the_static_forecast_on_the_synthetic_act_part():
    world = synthetic_world(seed=2, n_rooms=4)
    grid = TimeGrid(world.split_time, 600.0, 1008)  # the act week in 10-minute bins
    truth = build_forecast(world, "oracle", grid)
    static = build_forecast(world, None, grid)
    fremen = build_forecast(world, FreMEn(order=3), grid)
    assert fremen.model.startswith("FreMEn(order=3")

    def mse(forecast, name):
        return float(np.mean((getattr(forecast, name) - getattr(truth, name)) ** 2))

    for name in ("success", "people"):
        assert mse(fremen, name) < 0.8 * mse(static, name), name
