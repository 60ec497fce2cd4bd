"""Forecast time-to-goal of a robot, overall and through each of its actions.

The time-dependent planner (`planners.TimeDependentPlanner`, expected time with retries) on
the agent's own forecast answers, for a robot at node u ready at time t with goal g:

- the node's time-to-goal: its earliest planned arrival at g minus t (waits included);
- per outgoing slot k: leave now by the k-th outgoing edge (arriving at its target after
  the edge's planned cost), then the planned earliest arrival at g from there, minus t;
- for the wait action: wait `wait_seconds`, then the planned earliest arrival from u.

No action can plan an earlier arrival than the node's own (FIFO), so the excess of an
action over it is >= 0, and 0 for the action the planner takes now. The observations of
TopoNav built from these seconds (`robot_goal_features`) and its "stay" feature (seconds
since the last move) share one scale of seconds (DELAY_HALF).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numba.core import types
from numba.experimental import structref

from chronoenv.core.forecast import Forecast
from chronoenv.core.world import World
from chronoenv.data.worlds import derived_for
from planners.td_dijkstra import (
    SearchGraph,
    TimeDependentPlanner,
    earliest_arrivals,
    search_scratch,
)

# "action_delay" is excess / (excess + DELAY_HALF): 0 for the planner's action, 1/2 at
# DELAY_HALF seconds behind it, towards 1 beyond. A 10 s wait and a 20 min detour both stay
# distinguishable from the best action and from each other. "stay" scales the seconds since
# the last move alike.
DELAY_HALF = 30.0


def forecast_planner(world: World, forecast: Forecast) -> TimeDependentPlanner:
    """The planner on `forecast` whose arrival times feed the observations (one per pair)."""
    return derived_for(
        world, "goal-time planner", forecast, lambda: TimeDependentPlanner(world, forecast)
    )


class GoalPlan(NamedTuple):
    """What the compiled goal-time passes read: the planner's `SearchGraph` and the
    wait action's seconds. From Python they take `values()` (plain tuples, quick to pass;
    see `CompiledGraph`) and rebuild it with `goal_plan_of`."""

    graph: SearchGraph
    wait: float

    def values(self) -> tuple:
        return tuple(self.graph), self.wait


@numba.njit(cache=True)
def goal_plan_of(values):
    """The GoalPlan of `GoalPlan.values()`, inside compiled code."""
    return GoalPlan(SearchGraph(*values[0]), values[1])


class GoalSeconds(NamedTuple):
    """N robots' time-to-goal tables, written by `robot_goal_seconds`."""

    node: np.ndarray  # (N,) the node's planned seconds to the goal
    action: np.ndarray  # (N, n_actions) the same through each action, the wait action last


class GoalFeatures(NamedTuple):
    """The goal observations of N robots, float32 in [0, 1] (`robot_goal_features`)."""

    goal_time: np.ndarray  # (N, 1)
    action_goal_time: np.ndarray  # (N, n_actions)
    action_delay: np.ndarray  # (N, n_actions)


@structref.register
class GoalStateType(types.StructRef):
    """The numba type of a `GoalState`."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class GoalState(structref.StructRefProxy):
    """Everything `GoalTimes.observe` reads and writes, behind one reference.

    A call unboxes each array it is given (about 0.15 us apiece, some 20 here) and a plain
    tuple of them is typed element by element; a StructRef crosses as one pointer, its
    fields typed by name (a kernel given another structure does not compile).
    """

    def __new__(cls, plan, masks, horizon, seconds, features, stay, scratch):
        return structref.StructRefProxy.__new__(
            cls, plan, masks, horizon, seconds, features, stay, scratch
        )


structref.define_proxy(
    GoalState,
    GoalStateType,
    ["plan", "masks", "horizon", "seconds", "features", "stay", "scratch"],
)


@numba.njit(cache=True)
def _new_goal_state(plan_values, masks, horizon, seconds_values, features_values, stay):
    plan = goal_plan_of(plan_values)
    seconds, features = GoalSeconds(*seconds_values), GoalFeatures(*features_values)
    return GoalState(plan, masks, horizon, seconds, features, stay, search_scratch(plan.graph))


class GoalTimes:
    """One robot's goal-aware observation from one planner, refilled in place.

    `observe(node, t, goal, stay_seconds)` writes `seconds` (`node[0]`: the node's planned
    seconds to the goal; `action[0, a]`: through action a, its outgoing slots, then the
    wait action last; inf beyond the node's degree and where the goal is unreachable),
    `features` (their observations, `robot_goal_features`, with `masks[node]` the node's
    valid actions) and `stay` (the "stay" observation of `stay_seconds`), in one compiled
    call.
    """

    def __init__(
        self, planner: TimeDependentPlanner, masks: np.ndarray, wait: float, horizon: float
    ):
        n_actions = masks.shape[1]
        self.planner = planner
        self.plan = GoalPlan(planner.search_graph, float(wait))
        self.seconds = GoalSeconds(np.zeros(1), np.full((1, n_actions), np.inf))
        self.features = GoalFeatures(
            np.zeros((1, 1), dtype=np.float32),
            np.zeros((1, n_actions), dtype=np.float32),
            np.zeros((1, n_actions), dtype=np.float32),
        )
        self.stay = np.zeros((1, 1), dtype=np.float32)
        self.masks = np.ascontiguousarray(masks, dtype=np.int8)
        self.horizon = float(horizon)
        self._state = self._new_state()

    def _new_state(self) -> GoalState:
        return _new_goal_state(
            self.plan.values(),
            self.masks,
            self.horizon,
            tuple(self.seconds),
            tuple(self.features),
            self.stay,
        )

    # A StructRef does not pickle: a copy of the env rebuilds it around its own arrays.
    def __getstate__(self) -> dict:
        return {key: value for key, value in self.__dict__.items() if key != "_state"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._state = self._new_state()

    def observe(self, node: int, t: float, goal: int, stay_seconds: float) -> None:
        _observe_goal(self._state, node, t, goal, stay_seconds)


@numba.njit(cache=True)
def _observe_goal(state, node, t, goal, stay_seconds):
    seconds = state.seconds
    node_seconds = robot_goal_seconds(state.plan, node, t, goal, state.scratch, seconds.action[0])
    seconds.node[0] = node_seconds
    goal_time, action_goal_time, action_delay = state.features
    row = GoalFeatures(goal_time[0], action_goal_time[0], action_delay[0])
    robot_goal_features(node_seconds, seconds.action[0], state.masks[node], state.horizon, row)
    state.stay[0, 0] = stay_seconds / (stay_seconds + DELAY_HALF)


@numba.njit(cache=True)
def _arrival_at(graph, u, t, g, scratch):
    """The planned earliest arrival at `g` from `u` ready at `t` (`t` itself when u is g)."""
    if u == g:
        return t
    earliest_arrivals(graph, u, t, g, scratch)
    return scratch.arrival[g]


@numba.njit(cache=True)
def robot_goal_seconds(plan, u, t, g, scratch, out):
    """One robot's row of `GoalTimes`: writes `out[a]`, the seconds to goal `g` through each
    action at node `u` at time `t`, and returns the node's seconds (searching in `scratch`,
    a `SearchScratch` of the plan's graph)."""
    graph = plan.graph
    out[:] = np.inf
    if u == g:
        out[:] = 0.0
        return 0.0
    node_seconds = _arrival_at(graph, u, t, g, scratch) - t
    indptr, cost = graph.indptr, graph.cost
    b = min(max(math.floor((t - graph.grid_start) / graph.step), 0), cost.shape[0] - 1)
    for s in range(indptr[u], indptr[u + 1]):
        there = _arrival_at(graph, graph.targets[s], t + cost[b, s], g, scratch)
        out[s - indptr[u]] = there - t
    out[out.shape[0] - 1] = _arrival_at(graph, u, t + plan.wait, g, scratch) - t
    return node_seconds


@numba.njit(cache=True)
def robot_goal_features(node_seconds, action_seconds, mask, horizon, out):
    """One robot's rows of `goal_observations` into `out` (a GoalFeatures of its rows:
    `goal_time` (1,), `action_goal_time` and `action_delay` (A,)), computed in float64 and
    stored in the given (float32) arrays."""
    out.goal_time[0] = min(node_seconds / horizon, 1.0)
    for a in range(action_seconds.shape[0]):
        seconds = action_seconds[a]
        if mask[a] != 0 and math.isfinite(seconds):
            out.action_goal_time[a] = min(seconds / horizon, 1.0)
            excess = max(seconds - node_seconds, 0.0)  # rounding can leave -1e-12
            out.action_delay[a] = excess / (excess + DELAY_HALF)
        else:
            out.action_goal_time[a] = 1.0
            out.action_delay[a] = 1.0
