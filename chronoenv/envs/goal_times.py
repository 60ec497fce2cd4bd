"""Forecast time-to-goal of a robot, overall and through each of its actions.

The time-dependent planner (`planners.TimeDependentPlanner`, expected time with retries) on
the agent's own forecast answers, for a robot at node u ready at time t with goal g:

- the node's time-to-goal: its earliest planned arrival at g minus t (waits included);
- per outgoing slot k: leave now by the k-th outgoing edge (arriving at its target after
  the edge's planned cost), then the planned earliest arrival at g from there, minus t;
- for the wait action: wait `wait_seconds`, then the planned earliest arrival from u.

No action can plan an earlier arrival than the node's own (FIFO), so the excess of an
action over it is >= 0, and 0 for the action the planner takes now. The observations of
TopoNav built from these seconds (`goal_observations`) and its "stay" feature (seconds
since the last move, `stay_observation`) share one scale of seconds (DELAY_HALF).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from chronoenv.forecast import Forecast
from chronoenv.world import World
from chronoenv.worlds import derived_for
from planners.td_dijkstra import (
    CompiledGraph,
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
    """What the compiled goal-time passes read: the planner's `CompiledGraph` and the
    wait action's seconds. From Python they take `values()` (plain tuples, quick to pass;
    see `CompiledGraph`) and rebuild it with `goal_plan_of`."""

    graph: CompiledGraph
    wait: float

    def values(self) -> tuple:
        return tuple(self.graph), self.wait


@numba.njit(cache=True)
def goal_plan_of(values):
    """The GoalPlan of `GoalPlan.values()`, inside compiled code."""
    return GoalPlan(CompiledGraph(*values[0]), values[1])


class GoalSeconds(NamedTuple):
    """N robots' time-to-goal tables, written by `robot_goal_seconds`."""

    node: np.ndarray  # (N,) the node's planned seconds to the goal
    action: np.ndarray  # (N, n_actions) the same through each action, the wait action last


class GoalTimes:
    """Fills the time-to-goal tables of N robots from one planner.

    `fill(nodes, times, goals)` writes `node_seconds[r]` (the node's planned seconds to the
    goal) and `action_seconds[r, a]` (through action a: its outgoing slots, then the wait
    action last; inf beyond the node's degree and where the goal is unreachable).
    """

    def __init__(self, planner: TimeDependentPlanner, n_robots: int, n_actions: int, wait: float):
        self.planner = planner
        self.wait = float(wait)
        self.seconds = GoalSeconds(np.zeros(n_robots), np.full((n_robots, n_actions), np.inf))
        self.node_seconds, self.action_seconds = self.seconds
        # The planner's arrays, for `robot_goal_seconds`: updated in place, never replaced.
        self.plan = GoalPlan(planner.compiled, self.wait)
        self.plan_values = self.plan.values()  # what the compiled passes take

    def fill(self, nodes: np.ndarray, times: np.ndarray, goals: np.ndarray) -> None:
        _fill_goal_seconds(self.plan_values, nodes, times, goals, tuple(self.seconds))


@numba.njit(cache=True)
def _fill_goal_seconds(plan_values, nodes, times, goals, seconds_values):
    plan, seconds = goal_plan_of(plan_values), GoalSeconds(*seconds_values)
    scratch = search_scratch(plan.graph)
    for r in range(nodes.shape[0]):
        seconds.node[r] = robot_goal_seconds(
            plan, nodes[r], times[r], goals[r], scratch, seconds.action[r]
        )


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


def goal_observations(
    node_seconds: np.ndarray,
    action_seconds: np.ndarray,
    mask: np.ndarray,
    horizon: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The float32 observations of N robots' time-to-goal tables, each in [0, 1].

    ("goal_time" (N, 1): the node's seconds / `horizon`, clipped to 1; "action_goal_time"
    (N, A): each action's seconds / `horizon`, clipped to 1; "action_delay" (N, A): each
    action's seconds e beyond the node's as e / (e + DELAY_HALF)), each 1 for masked
    actions and an unreachable goal.
    """
    n, n_actions = action_seconds.shape
    features = GoalFeatures(
        np.empty((n, 1), dtype=np.float32),
        np.empty((n, n_actions), dtype=np.float32),
        np.empty((n, n_actions), dtype=np.float32),
    )
    _fill_goal_features(
        (node_seconds, action_seconds),
        np.ascontiguousarray(mask, dtype=np.int8),
        float(horizon),
        tuple(features),
    )
    return features


class GoalFeatures(NamedTuple):
    """The goal observations of N robots (`goal_observations`), float32 in [0, 1]."""

    goal_time: np.ndarray  # (N, 1)
    action_goal_time: np.ndarray  # (N, n_actions)
    action_delay: np.ndarray  # (N, n_actions)


@numba.njit(cache=True)
def _fill_goal_features(seconds_values, mask, horizon, features_values):
    seconds, features = GoalSeconds(*seconds_values), GoalFeatures(*features_values)
    for r in range(seconds.action.shape[0]):
        robot_goal_features(
            seconds.node[r],
            seconds.action[r],
            mask[r],
            horizon,
            GoalFeatures(
                features.goal_time[r], features.action_goal_time[r], features.action_delay[r]
            ),
        )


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


def stay_observation(seconds: np.ndarray) -> np.ndarray:
    """The float32 "stay" observation (N, 1) of N robots that last moved `seconds` ago:
    s / (s + DELAY_HALF), 0 on arrival, towards 1 the longer a robot waits or retries."""
    seconds = np.asarray(seconds, dtype=np.float64)
    return (seconds / (seconds + DELAY_HALF)).astype(np.float32)[:, None]
