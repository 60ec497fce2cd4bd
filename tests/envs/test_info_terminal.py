"""InfoTerminal on a tiny world with known people and travel times."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from chronoenv.core.processes import GriddedTraversal, GridTable
from chronoenv.core.timegrid import MONDAY_ORIGIN, TimeGrid
from chronoenv.core.world import World
from chronoenv.envs.info_terminal import InfoTerminalEnv

DAY, HOUR = 86400.0, 3600.0
SPLIT = MONDAY_ORIGIN + DAY  # act part: Tuesday
SHIFT = SPLIT + 8 * HOUR
PEOPLE = {"A": 1.0, "B": 3.0, "C": 0.0, "D": 0.0}


def people_world(with_people: bool = True) -> World:
    """A - B - C both ways and D -> A; A -> B takes 40 s, the others 20 s.

    People are constant: 1 at A, 3 at B, none at C and D.
    """
    graph = nx.DiGraph()
    for name, pos in (("A", (0, 0)), ("B", (10, 0)), ("C", (20, 0)), ("D", (0, 10))):
        graph.add_node(name, pos=pos)
    for u, v in (("A", "B"), ("B", "A"), ("B", "C"), ("C", "B"), ("D", "A")):
        graph.add_edge(u, v, length=10.0)
    clock = TimeGrid(MONDAY_ORIGIN, 60.0, 2 * 1440)
    edges = list(graph.edges)
    duration = np.full((len(edges), clock.count), 20.0)
    duration[edges.index(("A", "B"))] = 40.0
    no_attempts = (np.empty(0, np.int64), np.empty(0), np.empty(0), np.empty(0, bool))
    traversal = GriddedTraversal(clock, np.ones_like(duration), duration, no_attempts, 0.0)
    people = GridTable(clock, np.repeat([[PEOPLE[n]] for n in graph.nodes], clock.count, 1))
    return World(
        graph,
        (clock.start, clock.end),
        SPLIT,
        traversal,
        people=people if with_people else None,
        name="people",
    )


WORLD = people_world()
SHORT_SHIFT = {"world": WORLD, "predictor": "oracle", "shift_hours": 2.0}


def test_rewards_count_the_people_served_after_arrival_minus_travel():
    env = InfoTerminalEnv(SHORT_SHIFT)
    env.reset(seed=0, options={"start_time": SHIFT, "start_node": "A"})
    index = WORLD.node_index
    _, reward, terminated, _, info = env.step(index["B"])  # 40 s away: misses minute 0
    assert reward == pytest.approx(29 * 3.0 / 30 - 40.0 / 600)
    assert (info["people"], info["travel"], info["duration"]) == (2.9, 40.0, 1800.0)
    assert info["sim_time"] == SHIFT + 1800.0 and not terminated
    assert env.step(index["B"])[1] == pytest.approx(3.0)  # staying serves the whole slot
    assert env.step(index["C"])[1] == pytest.approx(0.0 - 20.0 / 600)
    _, reward, terminated, truncated, info = env.step(index["A"])  # C -> B -> A, 40 s
    assert reward == pytest.approx(29 * 1.0 / 30 - 40.0 / 600)
    assert terminated and not truncated  # four slots of 30 min: the shift is over
    assert info["sim_time"] == SHIFT + 2 * HOUR
    with pytest.raises(RuntimeError, match="reset"):
        env.step(index["A"])


def test_an_unreachable_place_is_invalid_and_the_robot_stays():
    env = InfoTerminalEnv({**SHORT_SHIFT, "invalid_action_penalty": 0.5})
    _, info = env.reset(seed=0, options={"start_time": SHIFT, "start_node": "A"})
    np.testing.assert_array_equal(info["action_mask"], [1, 1, 1, 0])  # nothing reaches D
    np.testing.assert_array_equal(env.action_masks(), [True, True, True, False])
    obs, reward, _, _, _ = env.step(WORLD.node_index["D"])
    assert obs["node"] == WORLD.node_index["A"]
    assert reward == pytest.approx(1.0 - 0.5)


def test_observation_shows_forecast_people_travel_and_the_shift_progress():
    env = InfoTerminalEnv(SHORT_SHIFT)
    obs, _ = env.reset(seed=0, options={"start_time": SHIFT, "start_node": "A"})
    np.testing.assert_allclose(obs["people"], [1 / 3, 1.0, 0.0, 0.0], atol=1e-7)
    np.testing.assert_allclose(obs["travel"], [0.0, 40 / 1800, 60 / 1800, 1.0], atol=1e-7)
    np.testing.assert_array_equal(obs["slot"], [0.0])
    np.testing.assert_allclose(obs["time"][:2], [np.cos(np.pi * 2 / 3), np.sin(np.pi * 2 / 3)])
    obs = env.step(WORLD.node_index["B"])[0]
    np.testing.assert_array_equal(obs["slot"], [0.25])
    assert env.observation_space.contains(obs)


def test_drawn_shift_is_a_whole_shift_of_the_act_part():
    env = InfoTerminalEnv(SHORT_SHIFT)
    for seed in range(5):
        _, info = env.reset(seed=seed)
        assert info["sim_time"] == SHIFT  # the act part holds a single day
        assert 0 <= env._node < 4


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"start_time": SPLIT + DAY - HOUR}, "past the act part's end"),
        ({"start_time": SPLIT - HOUR}, "outside the act part"),
        ({"start_node": "E"}, "unknown node"),
        ({"goal": "A"}, "unknown reset option"),
    ],
)
def test_bad_options_raise_at_reset(options, message):
    env = InfoTerminalEnv(SHORT_SHIFT)
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"slot_minutes": 25.0}, "whole number of slots"),
        ({"shift_start_hour": 24.0}, "below 24"),
        ({"shift_hours": 23.0}, "no whole shift"),
        ({"travel_cost_per_second": -1.0}, "travel_cost_per_second"),
        ({"world": people_world(with_people=False)}, "no people process"),
    ],
)
def test_bad_config_raises_at_construction(config, message):
    with pytest.raises(ValueError, match=message):
        InfoTerminalEnv({**SHORT_SHIFT, **config})


def test_render_shades_places_by_forecast_people():
    env = InfoTerminalEnv(SHORT_SHIFT, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
