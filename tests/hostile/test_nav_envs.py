"""TopoNav and its vector env under misuse: actions outside the space, steps after the end,
worlds whose attempts last forever."""

from __future__ import annotations

import gymnasium as gym
import networkx as nx
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import chronoenv  # noqa: F401  (registers the ids)
from chronoenv.core.processes import GriddedTraversal
from chronoenv.core.timegrid import DAY, MONDAY_ORIGIN, TimeGrid
from chronoenv.core.world import World
from chronoenv.envs.topo_nav import TopoNavEnv

SPLIT = MONDAY_ORIGIN + DAY


class EndlessTraversal(GriddedTraversal):
    """A traversal whose attempts on edge 0 never end (duration inf)."""

    def outcome(self, edges, times, uniforms, *args):
        success, duration = super().outcome(edges, times, uniforms, *args)
        return success, np.where(np.asarray(edges) == 0, np.inf, duration)


def two_node_world(traversal_class=GriddedTraversal) -> World:
    graph = nx.DiGraph()
    graph.add_node("A", pos=(0.0, 0.0))
    graph.add_node("B", pos=(1.0, 0.0))
    graph.add_edge("A", "B", length=1.0)
    graph.add_edge("B", "A", length=1.0)
    clock = TimeGrid(MONDAY_ORIGIN, 60.0, 2 * 1440)
    no_attempts = (np.empty(0, np.int64), np.empty(0), np.empty(0), np.empty(0, bool))
    traversal = traversal_class(
        clock, np.ones((2, clock.count)), np.full((2, clock.count), 20.0), no_attempts, 0.0
    )
    return World(graph, (clock.start, clock.end), SPLIT, traversal, name="two nodes")


WORLD = two_node_world()
START = {"start_time": SPLIT + 9 * 3600.0, "start_node": "A", "goal": "B"}


def env() -> TopoNavEnv:
    nav = TopoNavEnv({"world": WORLD, "predictor": "none"})
    nav.reset(seed=0, options=START)
    return nav


@pytest.mark.parametrize("action", [1.7, "0", None, True, np.array([0, 1]), np.float64(0.0)])
def test_actions_outside_the_space_are_refused(action):
    with pytest.raises(ValueError, match="action"):
        env().step(action)


@pytest.mark.parametrize("action", [0, np.int64(0), np.array(0), np.array([0])])
def test_integer_actions_of_every_form_are_taken(action):
    assert env().step(action)[2]  # A -> B reaches the goal


def test_a_step_after_the_end_raises_like_order_enforcing():
    nav = env()
    assert nav.step(0)[2]
    with pytest.raises(ResetNeeded, match="reset"):
        nav.step(0)
    wrapped = gym.make("chronoenv/TopoNav-v0", config={"world": WORLD, "predictor": "none"})
    wrapped.reset(seed=0, options=START)
    wrapped.step(0)
    with pytest.raises(ResetNeeded):
        wrapped.step(0)


def test_a_step_before_the_first_reset_raises():
    with pytest.raises(ResetNeeded, match="reset"):
        TopoNavEnv({"world": WORLD, "predictor": "none"}).step(0)


def test_an_endless_attempt_is_a_clear_error():
    nav = TopoNavEnv({"world": two_node_world(EndlessTraversal), "predictor": "none"})
    nav.reset(seed=0, options=START)
    with pytest.raises(ValueError, match=r"edge \('A', 'B'\).*lasts inf s"):
        nav.step(0)
    vector = gym.make_vec(
        "chronoenv/TopoNav-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        config={"world": two_node_world(EndlessTraversal), "predictor": "none"},
    )
    vector.reset(seed=0, options=START)
    with pytest.raises(ValueError, match="lasts inf s"):
        vector.step(np.array([0, 0]))


def test_the_action_check_accepts_what_the_discrete_space_contains():
    from chronoenv.envs.common import check_action

    space = gym.spaces.Discrete(4, start=-1)
    for value in range(-3, 5):
        for action in (value, np.int64(value), np.uint8(value % 256), np.array(value)):
            integer = int(action)
            if space.contains(integer):
                assert check_action(space, action) == integer
            else:
                with pytest.raises(ValueError, match="is not in Discrete"):
                    check_action(space, action)
