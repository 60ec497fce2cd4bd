"""The comparison's statistics against hand computations."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from chronoenv.app.compare.forecasts import part_truth, used_cells, used_error
from chronoenv.app.compare.metrics import (
    cvar,
    gap_closed,
    kendall_tau,
    paired_difference,
    summarise,
    t_interval,
)
from chronoenv.core.forecast import Forecast
from chronoenv.core.processes import GriddedTraversal
from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import World
from chronoenv.tasks.definition import EpisodeResult

# Student-t quantiles t_{0.975, df} from a table.
T_975 = {2: 4.302652729911275, 3: 3.182446305284263}


def test_t_interval_by_hand():
    interval = t_interval([1.0, 2.0, 3.0, 4.0])
    s = math.sqrt(((1.5**2) * 2 + (0.5**2) * 2) / 3)  # sample sd of 1..4
    half = T_975[3] * s / 2.0
    assert interval.mean == 2.5 and interval.n == 4
    assert interval.low == pytest.approx(2.5 - half, rel=1e-12)
    assert interval.high == pytest.approx(2.5 + half, rel=1e-12)
    assert interval.low == pytest.approx(0.44574, abs=1e-5)


def test_t_interval_of_one_value_is_undefined_and_constant_values_have_zero_width():
    single = t_interval([7.0])
    assert (single.mean, single.low, single.high, single.n) == (7.0, None, None, 1)
    constant = t_interval([3.0, 3.0, 3.0])
    assert constant.low == constant.high == 3.0


@pytest.mark.parametrize("bad", [[], [1.0, float("nan")], [[1.0, 2.0]]])
def test_t_interval_rejects_bad_input(bad):
    with pytest.raises(ValueError, match="values"):
        t_interval(bad)


def test_gap_closed_by_hand_and_its_zero_denominator():
    assert gap_closed(10.0, 7.0, 4.0) == 0.5
    assert gap_closed(10.0, 10.0, 4.0) == 0.0
    assert gap_closed(10.0, 4.0, 4.0) == 1.0
    assert gap_closed(10.0, 13.0, 4.0) == -0.5  # worse than static
    assert gap_closed(5.0, 3.0, 5.0) is None  # static = oracle: nothing to close
    assert gap_closed(5.0, 3.0, 5.0 - 1e-12) is None
    assert gap_closed(5.0, 3.0, 6.0) is None  # an oracle dearer than static: no gap either
    with pytest.raises(ValueError, match="model"):
        gap_closed(1.0, float("inf"), 0.0)


def test_paired_difference_by_hand():
    regret = paired_difference([5.0, 7.0, 9.0], [4.0, 4.0, 4.0])  # differences 1, 3, 5
    half = T_975[2] * 2.0 / math.sqrt(3)
    assert regret.mean == 3.0
    assert (regret.low, regret.high) == (pytest.approx(3 - half), pytest.approx(3 + half))
    with pytest.raises(ValueError, match="pair"):
        paired_difference([1.0, 2.0], [1.0])


def test_cvar_by_hand():
    assert cvar(list(range(1, 11))) == pytest.approx(10.0)  # the worst 10 % of 10: one
    # 15 episodes: the worst 1.5 episodes, the 14th at half weight
    assert cvar(list(range(15, 0, -1))) == pytest.approx((15 + 14 / 2) / 1.5)
    assert cvar([3.0, 1.0, 2.0]) == pytest.approx(3.0)  # less than one episode: the worst
    assert cvar([1.0, 2.0, 3.0, 4.0], level=0.5) == pytest.approx(3.5)
    with pytest.raises(ValueError, match="level"):
        cvar([1.0], level=1.0)


def test_kendall_tau_on_a_tiny_ranking():
    # pairs: 5 concordant, 1 discordant (costs 3 and 2 swap): tau = (5 - 1) / 6
    tau, p = kendall_tau([0.1, 0.2, 0.3, 0.4], [1.0, 3.0, 2.0, 4.0])
    assert tau == pytest.approx(4 / 6)
    assert 0 < p <= 1
    assert kendall_tau([0.1, 0.2, 0.3], [3.0, 2.0, 1.0])[0] == pytest.approx(-1.0)
    assert kendall_tau([0.1, 0.1], [1.0, 2.0]) is None  # a constant column
    assert kendall_tau([0.1], [1.0]) is None
    with pytest.raises(ValueError, match="length"):
        kendall_tau([0.1, 0.2], [1.0])


def record(model: str, seed: int, costs, error: float, status: str = "ok") -> dict:
    spec = {"task": "nav", "model": {"name": model}, "seed": seed}
    if status != "ok":
        return {"spec": spec, "status": status}
    return {
        "spec": spec,
        "status": "ok",
        "costs": list(costs),
        "done": [c < 100 for c in costs],
        "error_metric": "success_mse",
        "prediction_error": {"success_mse": error, "success_mse_all": error / 2},
    }


def test_summary_of_a_constructed_comparison():
    records = [
        record("static", 0, [10.0, 20.0], 0.3),
        record("static", 1, [30.0, 40.0], 0.3),
        record("oracle", 0, [2.0, 4.0], 0.0),
        record("oracle", 1, [6.0, 8.0], 0.0),
        record("hist", 0, [6.0, 12.0], 0.1),
        record("hist", 1, [18.0, 24.0], 0.1),
        record("fremen", 0, [8.0, 16.0], 0.2),
        record("fremen", 1, [0.0, 0.0], 0.2, status="error"),
    ]
    (summary,) = summarise(records)
    rows = {row.model: row for row in summary.rows}
    assert [row.model for row in summary.rows] == ["static", "oracle", "hist", "fremen"]
    # means: static 25, oracle 5, hist 15, fremen 12 (seed 0 only: its seed 1 failed)
    assert rows["static"].cost.mean == 25.0 and rows["oracle"].cost.mean == 5.0
    assert rows["hist"].gap_closed == pytest.approx((25 - 15) / (25 - 5))
    assert rows["fremen"].gap_closed == pytest.approx((25 - 12) / (25 - 5))
    assert rows["static"].gap_closed == 0.0 and rows["oracle"].gap_closed == 1.0
    assert rows["fremen"].failed_trials == 1 and rows["fremen"].trials == 2
    assert rows["fremen"].cost.n == 2
    # regret pairs episodes with the oracle's: hist - oracle = 4, 8, 12, 16
    assert rows["hist"].regret.mean == pytest.approx(10.0)
    assert rows["fremen"].regret.mean == pytest.approx(((8 - 2) + (16 - 4)) / 2)
    assert rows["oracle"].regret is None
    # saving pairs with the static planner: static - hist = 4, 8, 12, 16
    assert rows["hist"].saving.mean == pytest.approx(10.0)
    assert rows["fremen"].saving.mean == pytest.approx(((10 - 8) + (20 - 16)) / 2)
    assert rows["static"].saving is None
    assert rows["static"].cvar == 40.0
    assert rows["hist"].prediction_error == 0.1 and rows["hist"].prediction_error_all == 0.05
    assert rows["static"].done_rate == 1.0
    # ranking by error: hist 0.1 < fremen 0.2 < static 0.3; by cost: fremen 12 < hist 15 <
    # static 25; pairs (hist, fremen) discordant, the other two concordant: tau = 1/3
    assert summary.kendall[0] == pytest.approx(1 / 3)


def test_the_error_where_the_task_looked_by_hand():
    # Two edges, a grid of two 30-min bins; the truth succeeds with 1.0 / 0.5 on edge 0 and
    # 0.0 on edge 1 in both bins, the forecast says 0.8 everywhere.
    graph = nx.DiGraph()
    graph.add_node("A", pos=(0.0, 0.0))
    graph.add_node("B", pos=(1.0, 0.0))
    graph.add_edge("A", "B", length=1.0)
    graph.add_edge("B", "A", length=1.0)
    clock = TimeGrid(0.0, 60.0, 120)
    success = np.zeros((2, 120))
    success[0, :45] = 1.0  # edge 0: 1 in bin 0, half the minutes of bin 1 -> 0.5
    no_attempts = (np.empty(0, np.int64), np.empty(0), np.empty(0), np.empty(0, bool))
    traversal = GriddedTraversal(clock, success, np.ones((2, 120)), no_attempts, 0.0)
    world = World(graph, (0.0, 7200.0), 1.0, traversal, name="two")
    grid = TimeGrid(0.0, 1800.0, 2)
    truth = part_truth(world, "edges", grid)
    np.testing.assert_allclose(truth.success, [[1.0, 0.5], [0.0, 0.0]])
    forecast = Forecast(grid, np.full((2, 2), 0.8), np.ones((2, 2)), None, "flat")
    # One episode: two attempts on edge 0 in bin 0, one on edge 1 in bin 1.
    attempts = ((0, 100.0, 1.0, True), (0, 200.0, 1.0, True), (1, 1900.0, 1.0, False))
    episode = EpisodeResult(10.0, True, attempts)
    counts = used_cells("edges", grid, 2, [episode])
    np.testing.assert_array_equal(counts, [[2, 0], [0, 1]])
    expected = (2 * (0.8 - 1.0) ** 2 + (0.8 - 0.0) ** 2) / 3
    used = used_error(world, "edges", forecast, counts)
    assert used == {"success_mse_used": pytest.approx(expected)}
    # People tasks weigh every node over the episode's span.
    place = EpisodeResult(1.0, True, span=(1000.0, 2000.0))
    counts = used_cells("people", grid, 3, [place, place])
    np.testing.assert_array_equal(counts, np.full((3, 2), 2.0))
    assert used_error(world, "edges", forecast, np.zeros((2, 2))) == {}


def test_episodes_pair_within_a_split_and_pool_over_splits():
    def at(split: float, rec: dict) -> dict:
        rec["spec"]["world"] = {"name": "witham", "options": {"split": split}}
        return rec

    records = [
        at(1.0, record("static", 0, [10.0, 20.0], 0.3)),
        at(2.0, record("static", 0, [30.0, 40.0], 0.3)),
        at(1.0, record("hist", 0, [9.0, 18.0], 0.1)),
        at(2.0, record("hist", 0, [26.0, 40.0], 0.1)),
    ]
    (nav,) = summarise(records)
    rows = {row.model: row for row in nav.rows}
    assert rows["static"].cost.n == 4 and rows["static"].cost.mean == pytest.approx(25.0)
    # savings 1, 2, 4, 0: paired within each split, pooled over both
    assert rows["hist"].saving.mean == pytest.approx(7 / 4) and rows["hist"].saving.n == 4


def test_a_recorded_world_splits_at_successive_times(datasets):
    from chronoenv.app.compare.comparison import Comparison, trial_specs
    from chronoenv.app.compare.specs import WorldSpec

    one = Comparison(world=WorldSpec("witham", {}, str(datasets)), tasks=["nav"], seeds=1)
    two = Comparison(world=one.world, tasks=["nav"], seeds=1, splits=2)
    first, second = (w.options["split"] for w in two.worlds)
    assert two.worlds is two.worlds  # read once per comparison
    assert first < second and first % 3600 == second % 3600 == 0
    assert len(trial_specs(two, log=lambda m: None)) == 2 * len(trial_specs(one, lambda m: None))
    with pytest.raises(ValueError, match="recorded"):
        assert Comparison(splits=2).worlds
    with pytest.raises(ValueError, match="splits=100000 puts split times within an hour"):
        assert Comparison(world=one.world, tasks=["nav"], seeds=1, splits=100_000).worlds


def test_trials_run_per_task_split_row_and_seed_in_that_order():
    from chronoenv.app.compare.comparison import Comparison, trial_specs

    comparison = Comparison(tasks=["nav", "terminal"], models=[{"name": "hist"}], seeds=2)
    got = [(s.task, s.world, s.label, s.seed) for s in trial_specs(comparison, lambda m: None)]
    expected = [
        (task, comparison.world, label, seed)
        for task in ("nav", "terminal")
        for label in ("static", "hist", "oracle")
        for seed in (0, 1)
    ]
    assert got == expected
