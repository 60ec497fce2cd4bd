"""TopoNav on a tiny hand-made world whose truth is known, and on a small synthetic office."""

from __future__ import annotations

import math

import gymnasium as gym
import networkx as nx
import numpy as np
import pytest
from tiny_maps import SPLIT, tiny_map_world

import chronoenv  # noqa: F401  (registers the ids)
from chronoenv.core.processes import GriddedTraversal
from chronoenv.core.timegrid import MONDAY_ORIGIN, TimeGrid
from chronoenv.core.world import World
from chronoenv.envs.topo_nav import EdgeTruth, SignedEdgeTruth, TopoNavEnv
from planners.td_dijkstra import TimeDependentPlanner

DAY, WEEK = 86400.0, 604800.0
assert SPLIT == MONDAY_ORIGIN + DAY  # learn part: Monday; act part: Tuesday
ACT_END = SPLIT + DAY
BLOCKED_MINUTES = 60  # A -> B fails in the act part's first hour
AB_SECONDS, OTHER_SECONDS = 40.0, 20.0
SMALL_OFFICE = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "hist"}


def tiny_world(dead_end: bool = False) -> World:
    """A - B - C both ways (10 m edges); A -> B always fails in the act part's first hour.

    Attempts take exactly 40 s on A -> B and 20 s elsewhere (no duration noise). With
    `dead_end`, a node D with a single edge D -> A, so D is reached from nowhere.
    """
    graph = nx.DiGraph()
    for name, x in (("A", 0.0), ("B", 10.0), ("C", 20.0)):
        graph.add_node(name, pos=(x, 0.0))
    for u, v in (("A", "B"), ("B", "A"), ("B", "C"), ("C", "B")):
        graph.add_edge(u, v, length=10.0)
    if dead_end:
        graph.add_node("D", pos=(0.0, 10.0))
        graph.add_edge("D", "A", length=10.0)
    clock = TimeGrid(MONDAY_ORIGIN, 60.0, 2 * 1440)
    edges = list(graph.edges)
    success = np.ones((len(edges), clock.count))
    duration = np.full(success.shape, OTHER_SECONDS)
    ab = edges.index(("A", "B"))
    success[ab, 1440 : 1440 + BLOCKED_MINUTES] = 0.0
    duration[ab] = AB_SECONDS
    no_attempts = (np.empty(0, np.int64), np.empty(0), np.empty(0), np.empty(0, bool))
    traversal = GriddedTraversal(clock, success, duration, no_attempts, duration_noise=0.0)
    return World(graph, (clock.start, clock.end), SPLIT, traversal, name="tiny")


TINY = tiny_world()


# The settings the hand-computed cases below were worked out with (one-minute waits, any
# start time, no shaping: rewards are minus elapsed minutes): not the registered defaults.
TINY_SETTINGS = {
    "time_budget": 3600.0,
    "wait_seconds": 60.0,
    "start_hours": None,
    "start_days": "all",
    "goal_shaping": 0.0,
}


def tiny_env(**config) -> TopoNavEnv:
    return TopoNavEnv({"world": TINY, "predictor": "none", **TINY_SETTINGS, **config})


def start(env, t, node="A", goal="C"):
    return env.reset(seed=0, options={"start_time": t, "start_node": node, "goal": goal})


def test_failed_attempt_leaves_the_robot_in_place_and_costs_its_duration():
    env = tiny_env()
    start(env, SPLIT + 10.0)
    obs, reward, terminated, truncated, info = env.step(0)  # A -> B, blocked
    assert obs["node"] == TINY.node_index["A"]
    assert info["outcome"] == "failed"
    assert info["duration"] == AB_SECONDS
    assert info["sim_time"] == SPLIT + 10.0 + AB_SECONDS
    assert reward == pytest.approx(-AB_SECONDS / 60)
    assert not terminated and not truncated


def test_successful_moves_reach_the_goal_and_terminate():
    env = tiny_env()
    t0 = SPLIT + BLOCKED_MINUTES * 60 + 5.0
    start(env, t0)
    obs, reward, terminated, _, info = env.step(0)  # A -> B, open again
    assert (obs["node"], info["outcome"], terminated) == (TINY.node_index["B"], "moved", False)
    assert reward == pytest.approx(-AB_SECONDS / 60)
    # B's outgoing edges in the world's order: B -> A (slot 0), B -> C (slot 1).
    obs, reward, terminated, truncated, info = env.step(1)
    assert obs["node"] == TINY.node_index["C"]
    assert terminated and not truncated
    assert info["sim_time"] == t0 + AB_SECONDS + OTHER_SECONDS


def test_wait_and_invalid_actions_stay_and_cost_the_wait():
    env = tiny_env(wait_seconds=90.0, invalid_action_penalty=2.5)
    start(env, SPLIT + 10.0)
    assert env.action_space.n == 3  # B and C have two outgoing edges, plus waiting
    _, reward, _, _, info = env.step(2)
    assert (info["outcome"], info["duration"], reward) == ("waited", 90.0, -1.5)
    obs, reward, terminated, truncated, info = env.step(1)  # A has only one outgoing edge
    assert obs["node"] == TINY.node_index["A"]
    assert (info["outcome"], info["duration"]) == ("invalid", 90.0)
    assert reward == pytest.approx(-1.5 - 2.5)
    assert not terminated and not truncated
    assert info["sim_time"] == SPLIT + 10.0 + 180.0


def test_masks_mark_the_slots_of_the_node_degree():
    env = tiny_env()
    _, info = start(env, SPLIT + 10.0)
    np.testing.assert_array_equal(info["action_mask"], [1, 0, 1])
    np.testing.assert_array_equal(env.action_masks(), [True, False, True])
    assert env.action_masks().dtype == bool
    env.step(2)
    env.reset(options={"start_time": SPLIT + 4000.0, "start_node": "B", "goal": "C"})
    np.testing.assert_array_equal(env.action_masks(), [True, True, True])


def test_masks_match_the_out_degree_on_the_synthetic_office():
    env = TopoNavEnv(SMALL_OFFICE)
    world, degree = env.world, env.layout.max_degree
    for node in world.nodes:
        env.reset(seed=1, options={"start_node": node, "goal": _other(world, node)})
        mask = env.action_masks()
        assert mask[:degree].sum() == world.graph.out_degree(node)
        assert mask[degree]  # waiting is always valid
        expected = [world.edges.index(e) for e in world.graph.out_edges(node)]
        slots = env.layout.slot_edge[world.node_index[node], : len(expected)]
        np.testing.assert_array_equal(slots, expected)


def _other(world, node):
    return next(n for n in world.nodes if n != node)


def test_budget_truncates_and_is_not_termination():
    env = tiny_env(time_budget=100.0)
    start(env, SPLIT + 10.0)
    ends = [env.step(0)[2:4] for _ in range(3)]  # three failed attempts: 40, 80, 120 s
    assert ends == [(False, False), (False, False), (False, True)]


def test_act_part_end_truncates_and_a_further_step_is_refused():
    env = tiny_env()
    start(env, ACT_END - 50.0)
    _, _, terminated, truncated, info = env.step(2)
    assert info["sim_time"] == ACT_END + 10.0
    assert truncated and not terminated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(2)


def test_max_steps_truncates():
    env = tiny_env(max_steps=2)
    start(env, SPLIT + 10.0)
    assert env.step(2)[3] is False
    assert env.step(2)[3] is True


def test_step_before_reset_and_actions_outside_the_space_raise():
    env = tiny_env()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    start(env, SPLIT + 10.0)
    with pytest.raises(ValueError, match="action"):
        env.step(3)
    with pytest.raises(ValueError, match="action"):
        env.step(-1)
    for not_an_action in (1.7, True, "0"):
        with pytest.raises(ValueError, match="not an integer"):
            env.step(not_an_action)


def test_numpy_integer_actions_step_as_ints():
    as_int, as_numpy = tiny_env(), tiny_env()
    start(as_int, SPLIT + 10.0)
    start(as_numpy, SPLIT + 10.0)
    for action, numpy_action in [(2, np.int64(2)), (0, np.array([0])), (1, np.uint8(1))]:
        expected, got = as_int.step(action), as_numpy.step(numpy_action)
        assert got[1:4] == expected[1:4]
        assert got[4]["outcome"] == expected[4]["outcome"]
        for key, value in expected[0].items():
            np.testing.assert_array_equal(got[0][key], value)


def test_rewards_sum_to_minus_the_elapsed_minutes():
    env = tiny_env()
    t0 = SPLIT + 3000.0  # A -> B opens at SPLIT + 3600
    start(env, t0)
    total, done = 0.0, False
    for action in (0, *[2] * 10, 0, 1):  # fail, wait ten minutes, A -> B, B -> C
        _, reward, terminated, truncated, info = env.step(action)
        total += reward
        done = terminated or truncated
        if done:
            break
    assert done
    assert info["sim_time"] == t0 + AB_SECONDS + 600.0 + AB_SECONDS + OTHER_SECONDS
    assert total == pytest.approx(-(info["sim_time"] - t0) / 60)


def test_oracle_observation_shows_the_truth_per_slot_and_the_time_features():
    env = TopoNavEnv({"world": TINY, "predictor": "oracle"})
    t0 = SPLIT + 10.0
    obs, _ = start(env, t0)
    # At A: one edge (A -> B, blocked for the first hour, the longest duration) and padding.
    np.testing.assert_allclose(obs["edge_success"], [0.0, 0.0])
    np.testing.assert_allclose(obs["edge_duration"], [1.0, 0.0])
    cell_start = SPLIT  # the clock cell holding t0
    day, week = 2 * math.pi * (cell_start % DAY) / DAY, 2 * math.pi * (cell_start % WEEK) / WEEK
    np.testing.assert_allclose(
        obs["time"], [math.cos(day), math.sin(day), math.cos(week), math.sin(week)], atol=1e-6
    )
    obs, _ = start(env, SPLIT + 2 * 3600.0, node="B")
    np.testing.assert_allclose(obs["edge_success"], [1.0, 1.0])
    np.testing.assert_allclose(obs["edge_duration"], [OTHER_SECONDS / AB_SECONDS] * 2)
    assert obs["goal"] == TINY.node_index["C"]
    assert env.observation_space.contains(obs)


def test_observations_are_fresh_arrays_every_call():
    env = tiny_env()
    first, _ = start(env, SPLIT + 10.0)
    kept = {key: np.copy(value) for key, value in first.items()}
    second = env.step(2)[0]
    arrays = [key for key, value in first.items() if isinstance(value, np.ndarray)]
    assert len(arrays) == 8
    for key in arrays:
        assert not np.shares_memory(first[key], second[key])
    env.step(2)
    for key in arrays:  # the caller keeps them: later steps leave them as they were
        np.testing.assert_array_equal(first[key], kept[key])


def test_same_seed_gives_the_same_trajectory():
    def trajectory(seed):
        env = TopoNavEnv(SMALL_OFFICE)
        obs, info = env.reset(seed=seed)
        actions = np.random.default_rng(7).integers(0, env.action_space.n, 300)
        out = [(obs["node"], obs["goal"], info["sim_time"])]
        for a in actions:
            obs, reward, terminated, truncated, info = env.step(a)
            out.append((obs["node"], reward, info["sim_time"], info["outcome"]))
            if terminated or truncated:
                obs, info = env.reset()
                out.append((obs["node"], obs["goal"], info["sim_time"]))
        return out

    assert trajectory(3) == trajectory(3)
    assert trajectory(3) != trajectory(4)


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copy_made_mid_episode_steps_as_the_original(how):
    import copy
    import pickle

    original = TopoNavEnv(SMALL_OFFICE)
    original.reset(seed=5)
    for _ in range(3):
        original.step(original.layout.max_degree)
    clone = pickle.loads(pickle.dumps(original)) if how == "pickle" else copy.deepcopy(original)
    rng = np.random.default_rng(2)
    for _ in range(400):
        action = int(rng.choice(np.flatnonzero(original._mask)))
        mine, theirs = original.step(action), clone.step(action)
        assert theirs[1:4] == mine[1:4]
        assert theirs[4].keys() == mine[4].keys()
        for key, value in mine[0].items():
            np.testing.assert_array_equal(theirs[0][key], value)
        if mine[2] or mine[3]:
            for env in (original, clone):
                env.reset()
    assert original.goal_times.goal == clone.goal_times.goal


def test_truth_is_the_worlds_traverse_drawn_from_the_env_rng():
    env = TopoNavEnv(SMALL_OFFICE)
    env.reset(seed=11)
    t0 = env.clock.start + 1000.0
    env.reset(options={"start_time": t0})
    env.step(env.layout.max_degree)  # a wait draws the first day of truth cells
    rng = np.random.default_rng(11)
    rng.random(3), rng.random(3)  # the two episode starts drew three uniforms each
    edges = np.arange(len(env.world.edges))
    success, duration = env.world.traverse(edges[None, :], env.clock.times[:1440, None], rng)
    np.testing.assert_array_equal(env.truth.success[0, :1440, :-1], success)
    np.testing.assert_array_equal(env.truth.duration[0, :1440, :-1], duration)


def test_signed_truth_holds_the_same_draws_as_the_truth_in_one_number_each(monkeypatch):
    env = TopoNavEnv(SMALL_OFFICE)
    world, clock, wait = env.world, env.clock, env.settings.wait_seconds
    draw = EdgeTruth._draw

    def with_negative_zeros(truth, cells, rng):  # a world may answer -0.0 s (it is >= 0)
        success, duration = draw(truth, cells, rng)
        return success, np.where(np.arange(len(duration))[:, None] % 7 == 0, -0.0, duration)

    monkeypatch.setattr(EdgeTruth, "_draw", with_negative_zeros)
    plain, signed = EdgeTruth(world, clock, 2, wait), SignedEdgeTruth(world, clock, 2, wait)
    for truth in (plain, signed):
        truth.fill(1, 1, np.random.default_rng(4))
    cells = slice(1440, 2880)
    attempts = signed.signed[1, cells]
    np.testing.assert_array_equal(np.abs(attempts), plain.duration[1, cells])
    np.testing.assert_array_equal(~np.signbit(attempts), plain.success[1, cells])
    assert plain.success[1, cells, :-1].any() and not plain.success[1, cells, :-1].all()
    zero_success = plain.success[1, cells, :-1][::7]
    assert zero_success.any() and not zero_success.all()  # -0.0 s both moving and failing
    assert signed.filled[1, 1] and not signed.filled[0].any()
    assert not hasattr(signed, "success") and not hasattr(signed, "duration")


def test_drawn_starts_lie_in_the_act_part_with_room_for_the_budget():
    env = TopoNavEnv(SMALL_OFFICE)
    env.reset(seed=0)
    budget = env.settings.time_budget
    for _ in range(50):
        _, info = env.reset()
        assert env.clock.start <= info["sim_time"] <= env.clock.end - budget
        assert env._goal in env.layout.reachable[env._node]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"start_node": "Nowhere"}, "unknown node"),
        ({"goal": "Nowhere"}, "unknown node"),
        ({"start_time": SPLIT - 60.0}, "outside the act part"),
        ({"start_time": ACT_END}, "outside the act part"),
        ({"start_time": float("nan")}, "outside the act part"),
        ({"start_time": "noon"}, "unix time"),
        ({"start_node": "A", "goal": "A"}, "is the start node"),
        ({"start_node": "A", "goal": "D"}, "cannot be reached"),
        ({"speed": 2}, "unknown reset option"),
    ],
)
def test_bad_options_raise_at_reset(options, message):
    env = TopoNavEnv({"world": tiny_world(dead_end=True), "predictor": "none"})
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"speed": 1.0}, "unknown config key"),
        ({"time_budget": 2 * DAY}, "does not fit"),
        ({"time_budget": -1.0}, "time_budget"),
        ({"wait_seconds": 0}, "wait_seconds"),
        ({"max_steps": 1.5}, "max_steps"),
        ({"render_edges": "doors"}, "render_edges"),
        ({"predictor": "prophet"}, "unknown predictor"),
        ({"predictor": {"name": "fremen", "k": 3}}, "no parameter 'k'"),
    ],
)
def test_bad_config_raises_at_construction(config, message):
    with pytest.raises(ValueError, match=message):
        tiny_env(**config)


def test_unknown_world_name_raises():
    with pytest.raises(ValueError, match="world must be"):
        TopoNavEnv({"world": "atlantis"})


def test_a_world_where_no_node_reaches_another_is_refused():
    graph = nx.DiGraph()
    graph.add_node("A", pos=(0.0, 0.0))
    graph.add_node("B", pos=(1.0, 0.0))
    graph.add_edge("A", "A", length=1.0)
    clock = TimeGrid(MONDAY_ORIGIN, 60.0, 2 * 1440)
    no_attempts = (np.empty(0, np.int64), np.empty(0), np.empty(0), np.empty(0, bool))
    traversal = GriddedTraversal(
        clock, np.ones((1, clock.count)), np.ones((1, clock.count)), no_attempts, 0.0
    )
    world = World(graph, (clock.start, clock.end), SPLIT, traversal)
    with pytest.raises(ValueError, match="no node from which another can be reached"):
        TopoNavEnv({"world": world, "predictor": "none"})


def test_render_returns_an_rgb_frame_and_none_without_a_mode():
    env = TopoNavEnv({"world": TINY, "predictor": "oracle"}, render_mode="rgb_array")
    start(env, SPLIT + 10.0)
    frame = env.render()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
    assert frame.min() < 100 < frame.max()  # something is drawn on the white page
    truth = TopoNavEnv({"world": TINY, "predictor": "none", "render_edges": "truth"}, "rgb_array")
    start(truth, SPLIT + 10.0)
    assert truth.render().shape == (360, 480, 3)
    env.close()
    with pytest.warns(UserWarning, match="render_mode"):
        assert tiny_env().render() is None
    with pytest.raises(ValueError, match="render_mode"):
        TopoNavEnv({"world": TINY, "predictor": "none"}, render_mode="human")


def test_gym_make_builds_the_env_with_its_config():
    env = gym.make("chronoenv/TopoNav-v0", config={"world": TINY, "predictor": "none"})
    assert isinstance(env.unwrapped, TopoNavEnv)
    assert env.unwrapped.world is TINY


# Goal-aware observations and shaping, on the three-node map of tests/tiny_maps.py
# (`tiny_map_world`): A -> B fails in the act part's first hour, everything else succeeds.
TINY_MAP = tiny_map_world()


def map_env(**config) -> TopoNavEnv:
    return TopoNavEnv({"world": TINY_MAP, "predictor": "oracle", **config})


def test_time_to_goal_features_are_the_planned_arrival_times_by_hand():
    env = map_env()
    budget = env.settings.time_budget
    # Half an hour before A -> B opens: retrying now is planned at 30 s / 0.01 (the floor
    # of the success probability) then 40 s; waiting for the opening arrives at +1870 s.
    obs, _ = env.reset(
        seed=0, options={"start_time": SPLIT + 1800.0, "start_node": "A", "goal": "C"}
    )
    assert obs["goal_time"][0] == pytest.approx(1870.0 / budget)
    np.testing.assert_allclose(obs["action_goal_time"], [3040.0 / budget, 1.0, 1870.0 / budget])
    np.testing.assert_allclose(obs["action_delay"], [1170 / 1200, 1.0, 0.0])  # e / (e + 30 s)
    # After the opening, at B: back to A then the whole way (30 + 30 + 40 s), straight to C
    # (40 s), or wait 10 s first (50 s).
    obs, _ = env.reset(options={"start_time": SPLIT + 7200.0, "start_node": "B", "goal": "C"})
    assert obs["goal_time"][0] == pytest.approx(40.0 / budget)
    np.testing.assert_allclose(
        obs["action_goal_time"], np.array([100.0, 40.0, 50.0]) / budget, rtol=1e-6
    )
    np.testing.assert_allclose(obs["action_delay"], [60 / 90, 0.0, 10 / 40], rtol=1e-6)


def test_time_to_goal_features_equal_the_planner_on_the_agents_forecast():
    env = map_env(predictor="hist")
    planner = TimeDependentPlanner(env.world, env.forecast)
    budget, b_slots = env.settings.time_budget, env.layout.max_degree + 1
    for t in SPLIT + np.array([100.0, 1800.0, 3500.0, 5000.0]):
        obs, _ = env.reset(seed=0, options={"start_time": t, "start_node": "B", "goal": "C"})
        assert obs["goal_time"][0] == pytest.approx(planner.travel_time("B", "C", t) / budget)
        expected = []
        for slot, target in enumerate(("A", "C")):
            there = t + planner.tables.cost[planner.tables.bin(t), slot + 1]  # B: slots 1, 2
            arrival = there if target == "C" else planner.arrival_times(target, there)[2]
            expected.append((arrival - t) / budget)
        wait = env.settings.wait_seconds
        expected.append((planner.arrival_times("B", t + wait)[2] - t) / budget)
        assert len(expected) == b_slots
        np.testing.assert_allclose(obs["action_goal_time"], expected, rtol=1e-6)


def test_stay_counts_the_seconds_since_the_last_move():
    env = map_env()  # waits of 10 s; A -> B fails (30 s) until SPLIT + 3600 s, then moves
    obs, _ = env.reset(
        seed=0, options={"start_time": SPLIT + 3560.0, "start_node": "A", "goal": "C"}
    )
    assert obs["stay"][0] == 0.0
    stays = []
    for action in (0, 2, 0, 1):  # fail, wait, move to B, move to C (the goal)
        obs, *_ = env.step(action)
        stays.append(float(obs["stay"][0]))
    np.testing.assert_allclose(stays, [30 / 60, 40 / 70, 0.0, 0.0], rtol=1e-6)


def route_returns(env, t0, actions):
    """(return, reached) of the actions from A at t0 towards C."""
    env.reset(seed=0, options={"start_time": t0, "start_node": "A", "goal": "C"})
    total = 0.0
    for action in actions:
        _, reward, terminated, truncated, _ = env.step(action)
        total += reward
        if terminated or truncated:
            return total, terminated
    return total, False


def test_goal_shaping_shifts_every_route_by_the_start_potential_only():
    t0 = SPLIT + 7200.0  # all edges open: the best route A -> B -> C takes 70 s
    routes = {"best": (0, 1), "detour": (0, 0, 0, 1), "wait first": (2, 2, 0, 1)}
    plain = map_env(goal_shaping=0.0)
    shaped = map_env(goal_shaping=1.0)
    start_potential = 70.0 / 60  # minus the shaping potential at the start: 70 s in minutes
    returns = {}
    for name, actions in routes.items():
        unshaped, reached = route_returns(plain, t0, actions)
        with_shaping, reached_shaped = route_returns(shaped, t0, actions)
        assert reached and reached_shaped
        assert with_shaping - unshaped == pytest.approx(start_potential)
        returns[name] = (unshaped, with_shaping)
    assert returns["best"][0] == pytest.approx(-70.0 / 60)
    best = max(returns, key=lambda name: returns[name][1])
    assert best == max(returns, key=lambda name: returns[name][0]) == "best"


def test_registered_defaults_start_on_weekday_working_hours():
    env = TopoNavEnv()
    hours, days = [], []
    for seed in range(60):
        _, info = env.reset(seed=seed)
        week = (info["sim_time"] - MONDAY_ORIGIN) % WEEK
        hours.append((week % DAY) / 3600)
        days.append(week // DAY)
    assert min(hours) >= 8 and max(hours) < 18
    assert max(days) < 5


def test_episode_end_reports_success():
    env = map_env()
    env.reset(seed=0, options={"start_time": SPLIT + 7200.0, "start_node": "A", "goal": "C"})
    info = env.step(0)[4]
    assert "is_success" not in info
    *_, terminated, _, info = env.step(1)
    assert terminated and info["is_success"] is True
    env = map_env(max_steps=1)
    env.reset(seed=0, options={"start_time": SPLIT + 7200.0, "start_node": "A", "goal": "C"})
    *_, truncated, info = env.step(2)
    assert truncated and info["is_success"] is False
