"""InfoTerminal on a tiny world with known people and travel times."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from guards import COPIES, assert_same_results, no_hang

from chronoenv.core.processes import GriddedTraversal, GridTable
from chronoenv.core.timegrid import MONDAY_ORIGIN, TimeGrid
from chronoenv.core.world import World
from chronoenv.envs import info_terminal
from chronoenv.envs.info_terminal import InfoTerminalEnv, exact_sums, suffix_sums
from chronoenv.envs.place_env import PlaceEnv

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


def world_with_people(values: np.ndarray) -> World:
    """WORLD's map and travel times with people `values` (n_nodes, clock bins)."""
    return World(
        WORLD.graph,
        WORLD.span,
        WORLD.split_time,
        WORLD.traversal,
        people=GridTable(WORLD.clock, values),
        name="varying people",
    )


def naive_slot_rewards(world: World, env: InfoTerminalEnv, places: list[str]) -> list[float]:
    """The rewards of visiting `places` slot by slot from A at SHIFT, cell by cell: the
    people at each of the slot's minutes from the arrival on, over the slot's minutes."""
    rewards, node, travel = [], "A", env.places.travel
    for slot, place in enumerate(places):
        seconds = travel[world.node_index[node], world.node_index[place]]
        minutes = SHIFT + slot * 1800.0 + 60.0 * np.arange(30)
        present = [
            world.people(world.node_index[place], t) for t in minutes if t >= minutes[0] + seconds
        ]
        rewards.append(float(np.sum(present)) / 30 - seconds / 600)
        node = place
    return rewards


@pytest.mark.parametrize("fractional", [True, False])
def test_rewards_follow_people_that_change_by_the_minute(fractional):
    values = np.random.default_rng(3).integers(0, 5, (4, WORLD.clock.count)).astype(float)
    if fractional:  # sums that depend on their order: summed as numpy sums each slot
        values *= 0.37
    world = world_with_people(values)
    env = InfoTerminalEnv({**SHORT_SHIFT, "world": world})
    env.reset(seed=0, options={"start_time": SHIFT, "start_node": "A"})
    places = ["B", "B", "C", "A"]
    rewards = [env.step(world.node_index[p])[1] for p in places]
    np.testing.assert_allclose(rewards, naive_slot_rewards(world, env, places), rtol=1e-12)
    assert env.shift_bound(SHIFT) == pytest.approx(
        sum(
            values[:, 480 + 1440 + 30 * s : 480 + 1440 + 30 * (s + 1)].mean(axis=1).max()
            for s in range(4)
        )
    )


def test_suffix_sums_are_the_numpy_sums_of_whole_counts():
    people = np.random.default_rng(0).integers(0, 9, (3, 4, 30)).astype(float)
    sums = suffix_sums(people)
    for n, s, c in np.ndindex(3, 4, 31):
        assert sums[n, s, c] == people[n, s, c:].sum()


@pytest.mark.parametrize(
    ("values", "exact"),
    [
        ([[0.0, 2.0, 7.0]], True),
        ([[True, False, True]], True),
        ([[0.5, 1.0, 2.0]], False),
        ([[-0.0, 1.0, 2.0]], False),
        ([[2.0**50, 0.0, 1.0]], False),
    ],
)
def test_sums_are_exact_only_for_whole_counts_far_below_2_to_53(values, exact):
    table = GridTable(TimeGrid(0.0, 60.0, 3), np.array(values))
    assert exact_sums(table, 30) is exact


def test_a_shift_dropped_from_the_kept_ones_gives_the_same_episode(monkeypatch):
    def episode(env):
        env.reset(seed=0, options={"start_time": SHIFT, "start_node": "A"})
        return [env.step(i % 3)[:2] for i in range(4)]

    values = np.random.default_rng(4).integers(0, 5, (4, WORLD.clock.count)).astype(float)
    config = {**SHORT_SHIFT, "world": world_with_people(values)}
    expected = episode(InfoTerminalEnv(config))
    monkeypatch.setattr(info_terminal, "SHIFT_CACHE_CELLS", 1)  # keeps one shift
    env = InfoTerminalEnv(config)
    for start in (SHIFT, SHIFT + 600.0, SHIFT):  # the second start drops the first
        env.reset(seed=0, options={"start_time": start, "start_node": "A"})
    assert list(env._shifts) == [SHIFT]
    got = episode(env)
    assert [reward for _, reward in got] == [reward for _, reward in expected]
    for (observation, _), (want, _) in zip(got, expected, strict=True):
        assert observation.keys() == want.keys()
        for key in want:
            np.testing.assert_array_equal(observation[key], want[key], err_msg=key)


def steps_through_resets(env: PlaceEnv, mask: np.ndarray, episodes: int) -> list:
    """What `env` returns from now on: the rest of its episode, then `episodes` more from
    unseeded resets (drawn from the env's own rng), stepping valid actions of a seeded rng."""
    actions, results = np.random.default_rng(3), []
    for _ in range(episodes + 1):
        while True:
            step = env.step(int(actions.choice(np.flatnonzero(mask))))
            results.append(step)
            mask = step[4]["action_mask"]
            if step[2] or step[3]:
                break
        results.append(env.reset())
        mask = results[-1][1]["action_mask"]
    return results


def assert_a_copy_steps_as_the_original(env: PlaceEnv, how: str) -> None:
    """Copy `env` two steps into an episode; both then give the same results through resets."""
    _, info = env.reset(seed=7)
    for _ in range(2):
        info = env.step(int(np.flatnonzero(info["action_mask"])[-1]))[4]
    twin = COPIES[how](env)
    with no_hang(120):
        copied = steps_through_resets(twin, info["action_mask"], episodes=4)
    original = steps_through_resets(env, info["action_mask"], episodes=4)
    assert len(original) > 10
    assert_same_results(copied, original)


@pytest.mark.parametrize("how", sorted(COPIES))
def test_a_copy_made_mid_episode_steps_as_the_original_through_resets(how):
    assert_a_copy_steps_as_the_original(InfoTerminalEnv(SHORT_SHIFT), how)
