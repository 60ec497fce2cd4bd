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
from planners.td_dijkstra import TimeDependentPlanner, earliest_arrivals, search_heap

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
    """The planner's arrays and the wait the compiled passes read (`GoalTimes.plan`)."""

    indptr: np.ndarray
    targets: np.ndarray
    cost: np.ndarray
    best_later: np.ndarray
    grid_start: float
    step: float
    wait: float


class GoalTimes:
    """Fills the time-to-goal tables of N robots from one planner.

    `fill(nodes, times, goals)` writes `node_seconds[r]` (the node's planned seconds to the
    goal) and `action_seconds[r, a]` (through action a: its outgoing slots, then the wait
    action last; inf beyond the node's degree and where the goal is unreachable).
    """

    def __init__(self, planner: TimeDependentPlanner, n_robots: int, n_actions: int, wait: float):
        self.planner = planner
        self.wait = float(wait)
        self.node_seconds = np.zeros(n_robots)
        self.action_seconds = np.full((n_robots, n_actions), np.inf)
        # The planner's arrays, for `robot_goal_seconds`: updated in place, never replaced.
        a, t = planner.arrays, planner.tables
        self.plan = GoalPlan(
            a.indptr, a.targets, t.cost, t.best_later, t.grid.start, t.grid.step, self.wait
        )
        self.plan_values = tuple(self.plan)  # what the compiled passes take

    def fill(self, nodes: np.ndarray, times: np.ndarray, goals: np.ndarray) -> None:
        _fill_goal_seconds(
            self.plan_values, nodes, times, goals, self.node_seconds, self.action_seconds
        )


@numba.njit(cache=True)
def _fill_goal_seconds(plan_values, nodes, times, goals, node_out, out):
    # A plain tuple crosses into numba quickly; a named one is typed field by field per call.
    plan = GoalPlan(*plan_values)
    scratch = goal_search_scratch(plan)
    for r in range(nodes.shape[0]):
        node_out[r] = robot_goal_seconds(plan, nodes[r], times[r], goals[r], scratch, out[r])


@numba.njit(cache=True)
def goal_search_scratch(plan):
    """The arrays `robot_goal_seconds` searches in: (arrival, via) per node, the heap."""
    n_nodes = plan.indptr.shape[0] - 1
    keys, items = search_heap(plan.targets.shape[0])
    return np.empty(n_nodes), np.empty(n_nodes, dtype=np.int64), keys, items


@numba.njit(cache=True)
def robot_goal_seconds(plan, u, t, g, scratch, out):
    """One robot's row of `GoalTimes`: writes `out[a]`, the seconds to goal `g` through each
    action at node `u` at time `t`, and returns the node's seconds (searching in the arrays
    of `goal_search_scratch`)."""
    indptr, targets, cost, best_later = plan.indptr, plan.targets, plan.cost, plan.best_later
    grid_start, step = plan.grid_start, plan.step
    arrival, via, keys, items = scratch
    out[:] = np.inf
    if u == g:
        out[:] = 0.0
        return 0.0
    earliest_arrivals(
        indptr, targets, cost, best_later, grid_start, step, u, t, g, arrival, via, keys, items
    )
    node_seconds = arrival[g] - t
    b = min(max(math.floor((t - grid_start) / step), 0), cost.shape[0] - 1)
    for s in range(indptr[u], indptr[u + 1]):
        there = t + cost[b, s]
        v = targets[s]
        if v != g:
            earliest_arrivals(
                indptr,
                targets,
                cost,
                best_later,
                grid_start,
                step,
                v,
                there,
                g,
                arrival,
                via,
                keys,
                items,
            )
            there = arrival[g]
        out[s - indptr[u]] = there - t
    after_wait = t + plan.wait
    earliest_arrivals(
        indptr,
        targets,
        cost,
        best_later,
        grid_start,
        step,
        u,
        after_wait,
        g,
        arrival,
        via,
        keys,
        items,
    )
    out[out.shape[0] - 1] = arrival[g] - t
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
    goal_time = np.empty((n, 1), dtype=np.float32)
    action_goal_time = np.empty((n, n_actions), dtype=np.float32)
    action_delay = np.empty((n, n_actions), dtype=np.float32)
    _fill_goal_features(
        node_seconds,
        action_seconds,
        np.ascontiguousarray(mask, dtype=np.int8),
        float(horizon),
        goal_time,
        action_goal_time,
        action_delay,
    )
    return goal_time, action_goal_time, action_delay


@numba.njit(cache=True)
def _fill_goal_features(
    node_seconds, action_seconds, mask, horizon, goal_time, action_goal_time, action_delay
):
    for r in range(action_seconds.shape[0]):
        robot_goal_features(
            node_seconds[r],
            action_seconds[r],
            mask[r],
            horizon,
            goal_time[r],
            action_goal_time[r],
            action_delay[r],
        )


@numba.njit(cache=True)
def robot_goal_features(
    node_seconds, action_seconds, mask, horizon, goal_time, action_goal_time, action_delay
):
    """One robot's rows of `goal_observations`, computed in float64 and stored in the given
    (float32) arrays: `goal_time` (1,), `action_goal_time` and `action_delay` (A,)."""
    goal_time[0] = min(node_seconds / horizon, 1.0)
    for a in range(action_seconds.shape[0]):
        seconds = action_seconds[a]
        if mask[a] != 0 and math.isfinite(seconds):
            action_goal_time[a] = min(seconds / horizon, 1.0)
            excess = max(seconds - node_seconds, 0.0)  # rounding can leave -1e-12
            action_delay[a] = excess / (excess + DELAY_HALF)
        else:
            action_goal_time[a] = 1.0
            action_delay[a] = 1.0


def stay_observation(seconds: np.ndarray) -> np.ndarray:
    """The float32 "stay" observation (N, 1) of N robots that last moved `seconds` ago:
    s / (s + DELAY_HALF), 0 on arrival, towards 1 the longer a robot waits or retries."""
    seconds = np.asarray(seconds, dtype=np.float64)
    return (seconds / (seconds + DELAY_HALF)).astype(np.float32)[:, None]
