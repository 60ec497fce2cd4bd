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

The goal is fixed for an episode, so rather than searching 1 + degree + 1 times a step, the
envs read the goal's `GoalProfile`: every node's earliest arrival at the goal as an exact
piecewise function of the ready time (`goal_profile`, computed once per goal), each answer
a look-up in its bucket index and a binary search over the few pieces of one bucket. It
equals the searches up to TOLERANCE (1e-6 s) from rounding (tested against them,
tests/envs/test_goal_times.py).

A profile is kept to MAX_PROFILE_PIECES pieces: on large maps whose forecast changes every
bin (2,000 nodes and a FreMEn forecast: 88.6M pieces, 2.1 GB and minutes to build) the
Bellman-Ford stops once the goal's pieces exceed it and the profile is "over budget"
(`GoalProfile.over_budget`). For such a goal the envs run the searches themselves
(`searched_goal_seconds`: 1 + degree + 1 `earliest_arrivals` a step, stopped at the goal),
which the profile only stands in for, so their seconds are the searches' exactly. On the
built-in worlds no profile comes near the budget.
"""

from __future__ import annotations

import math
import weakref
from typing import NamedTuple

import numba
import numpy as np
from numba.experimental import structref

from chronoenv.core.forecast import Forecast
from chronoenv.core.world import World
from chronoenv.data.worlds import derived_for
from chronoenv.envs.compiled_state import KernelHolder, StateProxy, StateType
from planners.td_dijkstra import (
    SearchGraph,
    SearchScratch,
    TimeDependentPlanner,
    clock_cell,
    earliest_arrivals,
    search_scratch,
)

# "action_delay" is excess / (excess + DELAY_HALF): 0 for the planner's action, 1/2 at
# DELAY_HALF seconds behind it, towards 1 beyond. A 10 s wait and a 20 min detour both stay
# distinguishable from the best action and from each other. "stay" scales the seconds since
# the last move alike.
DELAY_HALF = 30.0
# Per planner, the profiles of (goal, piece budget) computed so far.
_PROFILES: weakref.WeakKeyDictionary[TimeDependentPlanner, dict[tuple[int, int], GoalProfile]] = (
    weakref.WeakKeyDictionary()
)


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
    """N robots' time-to-goal tables, written by `profile_goal_seconds`."""

    node: np.ndarray  # (N,) the node's planned seconds to the goal
    action: np.ndarray  # (N, n_actions) the same through each action, the wait action last


class CellTables(NamedTuple):
    """What a robot's observation reads for its clock cell and node (`TopoNavLayout`):
    cell c covers [origin + c step, origin + (c + 1) step), the last one every later time."""

    origin: float
    step: float
    time_features: np.ndarray  # (cells, n_features) float32, `ActClock.features`
    bin_of_cell: np.ndarray  # (cells,) int64
    success_obs: np.ndarray  # (n_nodes, n_bins, max_degree) float32
    duration_obs: np.ndarray  # (n_nodes, n_bins, max_degree) float32


# The float observations of a robot in the order `GoalTimes.buffer` holds them.
FLOAT_PARTS = (
    *("time", "edge_success", "edge_duration", "goal_time"),
    *("action_goal_time", "action_delay", "stay"),
)


@structref.register
class GoalStateType(StateType):
    """The numba type of a `GoalState`."""


class GoalState(StateProxy):
    """Everything `observe_floats` (`GoalTimes.observe`) reads and writes, behind one reference (see
    `chronoenv.envs.compiled_state`)."""


structref.define_proxy(
    GoalState,
    GoalStateType,
    ["plan", "masks", "horizon", "seconds", "cells", "at", "buffer", "profile", "scratch"],
)


@numba.njit(cache=True)
def _new_goal_state(
    plan_values, masks, horizon, seconds_values, cell_values, at, buffer, profile_values, scratch
):
    plan = goal_plan_of(plan_values)
    seconds, cells = GoalSeconds(*seconds_values), CellTables(*cell_values)
    profile = GoalProfile(*profile_values)
    scratch = SearchScratch(*scratch)
    return GoalState(plan, masks, horizon, seconds, cells, at, buffer, profile, scratch)


def profile_of(planner: TimeDependentPlanner, goal: int) -> GoalProfile:
    """The `GoalProfile` of `goal` on `planner`'s search graph within MAX_PROFILE_PIECES
    (over budget beyond), computed once per planner, goal and budget (it costs far more
    than a step) and kept while the planner lives."""
    profiles = _PROFILES.setdefault(planner, {})
    key = (goal, MAX_PROFILE_PIECES)
    if key not in profiles:
        profiles[key] = GoalProfile(*goal_profile(planner.compiled, goal, MAX_PROFILE_PIECES))
    return profiles[key]


class GoalTimes(KernelHolder):
    """One robot's float observations from one planner and its cell tables, refilled in
    place by one compiled call a step.

    `observe(node, t, goal, stay_seconds)` writes `seconds` (`node[0]`: the node's planned
    seconds to the goal; `action[0, a]`: through action a, its outgoing slots, then the
    wait action last; inf beyond the node's degree and where the goal is unreachable) and
    `buffer`: the float32 observations of `FLOAT_PARTS` one after the other, `slices[part]`
    each: the cell's time features and the node's forecast slots in the cell's bin
    (`cells`), the goal features (`robot_goal_features`, with `masks[node]` the node's valid
    actions) and "stay" (of `stay_seconds`).
    """

    kernel_attributes = ("_state",)

    def __init__(
        self,
        planner: TimeDependentPlanner,
        masks: np.ndarray,
        wait: float,
        horizon: float,
        cells: CellTables,
    ):
        if planner.belief is not None:
            raise ValueError("GoalTimes needs a planner without a belief (fixed costs)")
        n_actions = masks.shape[1]
        self.planner = planner
        self.plan = GoalPlan(planner.search_graph, float(wait))
        self.seconds = GoalSeconds(np.zeros(1), np.full((1, n_actions), np.inf))
        self.cells = cells
        sizes = (cells.time_features.shape[1], *(cells.success_obs.shape[2],) * 2, 1)
        ends = np.cumsum([*sizes, n_actions, n_actions, 1])
        self.slices = {
            part: slice(int(end - size), int(end))
            for part, end, size in zip(FLOAT_PARTS, ends, np.diff(ends, prepend=0), strict=True)
        }
        self.buffer = np.zeros(int(ends[-1]), dtype=np.float32)
        self.masks = np.ascontiguousarray(masks, dtype=np.int8)
        self.horizon = float(horizon)
        self.goal = 0
        self._new_state()

    def _new_state(self) -> None:
        at = np.array([self.slices[part].start for part in FLOAT_PARTS], dtype=np.int64)
        self._state = _new_goal_state(
            self.plan.values(),
            self.masks,
            self.horizon,
            tuple(self.seconds),
            tuple(self.cells),
            at,
            self.buffer,
            tuple(profile_of(self.planner, self.goal)),
            tuple(search_scratch(self.plan.graph)),
        )

    def state_for(self, goal: int) -> GoalState:
        """The compiled state `observe_floats` refills, towards `goal` from now on (the same
        state whatever the goal: a new goal only changes the profile it reads)."""
        if goal != self.goal:
            self.goal = goal
            _use_profile(self._state, tuple(profile_of(self.planner, goal)))
        return self._state

    def observe(self, node: int, t: float, goal: int, stay_seconds: float) -> float:
        """Refill `seconds` and `buffer` (see the class); the node's seconds to the goal."""
        return observe_floats(self.state_for(goal), node, t, goal, stay_seconds)


@numba.njit(cache=True)
def _use_profile(state, profile_values):
    state.profile = GoalProfile(*profile_values)


@numba.njit(cache=True)
def observe_floats(state, node, t, goal, stay_seconds):
    """`GoalTimes.observe` on its `GoalState`, inside compiled code."""
    cells, buffer, at = state.cells, state.buffer, state.at
    cell = clock_cell(cells.origin, cells.step, cells.bin_of_cell.shape[0] - 1, t)
    b = cells.bin_of_cell[cell]
    time_features = cells.time_features[cell]
    buffer[at[0] : at[0] + time_features.shape[0]] = time_features
    degree = cells.success_obs.shape[2]
    buffer[at[1] : at[1] + degree] = cells.success_obs[node, b]
    buffer[at[2] : at[2] + degree] = cells.duration_obs[node, b]
    seconds, graph, (node_start, pieces, bucket) = (
        state.seconds,
        state.plan.graph,
        state.profile,
    )
    if node_start.shape[0] == 0:  # over budget
        node_seconds = searched_goal_seconds(
            graph, state.scratch, state.plan.wait, node, t, goal, seconds.action, 0
        )
    else:
        bins = search_bins(graph.indptr, graph.cost, graph.grid_start, graph.step, state.plan.wait)
        node_seconds = profile_goal_seconds(
            graph.indptr,
            graph.targets,
            graph.cost,
            bins,
            bucket.reshape(1, *bucket.shape),
            0,
            pieces,
            node,
            t,
            goal,
            seconds.action,
            0,
        )
    seconds.node[0] = node_seconds
    at_goal = (at[3], at[4], at[5])
    rows = buffer.reshape(1, -1)
    robot_goal_features(
        rows, 0, node_seconds, seconds.action, state.masks, node, state.horizon, at_goal
    )
    buffer[at[6]] = stay_feature(stay_seconds)
    return node_seconds


@numba.njit(cache=True, inline="always")
def stay_feature(seconds):
    """The "stay" observation of `seconds` since the robot's last move, in [0, 1)."""
    return seconds / (seconds + DELAY_HALF)


@numba.njit(cache=True, inline="always")
def goal_potential(seconds, reward_scale, budget):
    """The goal shaping's potential of a robot `seconds` from its goal: minus the scaled
    seconds, capped at the time `budget` (0 at the goal)."""
    return -reward_scale * min(seconds, budget)


@numba.njit(cache=True, inline="always")
def search_bins(indptr, cost, grid_start, bin_step, wait):
    """What `profile_goal_seconds` takes as `bins` on a search graph (its `indptr`, `cost`,
    grid start and bin step): (grid start, bin step, bucket width, the wait's seconds)."""
    width = bucket_grid(bin_step, cost.shape[0], indptr.shape[0] - 1)[0]
    return grid_start, bin_step, width, wait


@numba.njit(cache=True, inline="always")  # a call's atomic increfs cost more than its searches
def profile_goal_seconds(indptr, targets, cost, bins, bucket, row, pieces, u, t, g, out, r):
    """Robot r's goal seconds, read from a goal's profile: writes `out[r, a]`, the seconds to
    goal `g` through each action at node `u` at time `t`, and returns the node's seconds:
    the arrivals a search would give (to TOLERANCE), in one bucket look-up each instead of a
    search each. The profile is g's `GoalProfile` with its bucket index in `bucket[row]`
    (joined profiles keep one row per goal); `indptr`, `targets` and `cost` are the search
    graph's, `bins` its `search_bins`. Arrays and
    scalars only, element by element: a NamedTuple of arrays or a row view handed to an
    inlined function increfs each array atomically, per robot."""
    grid_start, bin_step, width, wait = bins
    buckets = (grid_start, width, 1.0 / width)
    n_actions = out.shape[1]
    if u == g:
        for a in range(n_actions):
            out[r, a] = 0.0
        return 0.0
    for a in range(n_actions):
        out[r, a] = np.inf
    node_seconds = bucketed_arrival(pieces, bucket, row, u, buckets, t) - t
    b = min(max(math.floor((t - grid_start) / bin_step), 0), cost.shape[0] - 1)
    for s in range(indptr[u], indptr[u + 1]):
        v, ready = targets[s], t + cost[b, s]
        there = bucketed_arrival(pieces, bucket, row, v, buckets, ready)
        out[r, s - indptr[u]] = there - t
    waited = bucketed_arrival(pieces, bucket, row, u, buckets, t + wait)
    out[r, n_actions - 1] = waited - t
    return node_seconds


@numba.njit(cache=True, inline="always")
def _start_row(out, r, u, g):
    """Fill row r of `out` with 0 and answer True at the goal (u == g), else with inf."""
    at_goal = u == g
    for a in range(out.shape[1]):
        out[r, a] = 0.0 if at_goal else np.inf
    return at_goal


@numba.njit(cache=True)
def searched_goal_seconds(graph, scratch, wait, u, t, g, out, r):
    """`profile_goal_seconds` by the searches a profile stands in for (for a goal whose
    profile is over budget): one `earliest_arrivals` on `graph` (a SearchGraph) in `scratch`
    from (u, t), one from each outgoing slot's (target, t + cost) and one from (u, t +
    `wait`), each stopped at goal g."""
    n_actions = out.shape[1]
    if _start_row(out, r, u, g):
        return 0.0
    indptr, targets, cost = graph.indptr, graph.targets, graph.cost
    node_seconds = _searched_arrival(graph, scratch, u, t, g) - t
    b = min(max(math.floor((t - graph.grid_start) / graph.step), 0), cost.shape[0] - 1)
    for s in range(indptr[u], indptr[u + 1]):
        there = _searched_arrival(graph, scratch, targets[s], t + cost[b, s], g)
        out[r, s - indptr[u]] = there - t
    out[r, n_actions - 1] = _searched_arrival(graph, scratch, u, t + wait, g) - t
    return node_seconds


@numba.njit(cache=True)
def _searched_arrival(graph, scratch, source, start_time, goal):
    earliest_arrivals(graph, source, start_time, goal, scratch)
    return scratch.arrival[goal]


@numba.njit(cache=True, inline="always")
def robot_goal_features(observation, r, node_seconds, action_seconds, mask, u, horizon, at_goal):
    """Robot r's goal features at node u (its goal seconds, `mask[u]` its valid actions),
    computed in float64, into row r of `observation` at the columns `at_goal` (goal time,
    action goal times, action delays)."""
    at_goal_time, at_action_goal_time, at_action_delay = at_goal
    observation[r, at_goal_time] = min(node_seconds / horizon, 1.0)
    for a in range(action_seconds.shape[1]):
        seconds = action_seconds[r, a]
        if mask[u, a] != 0 and math.isfinite(seconds):
            observation[r, at_action_goal_time + a] = min(seconds / horizon, 1.0)
            excess = max(seconds - node_seconds, 0.0)  # rounding can leave -1e-12
            observation[r, at_action_delay + a] = excess / (excess + DELAY_HALF)
        else:
            observation[r, at_action_goal_time + a] = 1.0
            observation[r, at_action_delay + a] = 1.0


# Sums taken in another order than a search's shift breakpoints by a few ulps (2.4e-7 s
# at unix times of 2024): pieces narrower than this are left to their left neighbour, so
# such slivers do not pile up over the rounds.
SLIVER = 1e-3
TOLERANCE = 1e-6


class GoalProfile(NamedTuple):
    """Every node's earliest planned arrival at one goal as a function of the ready time.

    Node u's function is its pieces `node_start[u]` to `node_start[u + 1]`: piece i, the
    row (start, offset, cap) of `pieces`, holds from its start (the first piece from -inf)
    to the next piece's start, where the arrival from u ready at t is min(t + offset, cap)
    (one row, so a look-up reads one place). The class is closed under what a
    search does to arrivals: an edge departing in bin b arrives at min(t + c[b], L[b])
    (`planners.td_dijkstra`), composing two such pieces gives one (min(min(t + a, b) + c,
    L) = min(t + a + c, min(b + c, L))) and so does the minimum of two. An unreachable node
    is one piece min(t + inf, inf).

    `bucket[u]` indexes node u's pieces by time (`bucketed_arrival`): the search grid cut
    into K buckets of `width` seconds (`bucket_grid`), boundary j at `bucket_edge(grid_start,
    width, j)`. Its K + 3 entries (K + 1 boundaries) are u's first piece (for -inf), the
    piece holding at each boundary, and u's last piece (for +inf), so a time between two
    entries' times lies in a piece between theirs. The buckets only narrow the search: any
    width gives the same piece, that of `_piece_between` over all of u's pieces.

    A profile over budget (its pieces would exceed the budget of `goal_profile`) holds no
    node: `node_start`, `pieces` and `bucket` are empty.
    """

    node_start: np.ndarray  # (n_nodes + 1,) int64, or (0,) over budget
    pieces: np.ndarray  # (pieces, 3) float64: start, offset, cap
    bucket: np.ndarray  # (n_nodes, K + 3) int32 positions in the pieces

    @property
    def over_budget(self) -> bool:
        return self.node_start.shape[0] == 0


# About one piece starts in a bucket of a quarter bin on the built-in worlds (3.7 a bin),
# so a look-up searches one or two pieces.
BUCKETS_PER_BIN = 4
# The entries of one goal's bucket index (n_nodes x (K + 3), 8 MiB of int32) that
# `bucket_grid` keeps to (given at least one bucket a node: 4 entries a node).
MAX_BUCKET_ENTRIES = 2**21
BUCKET_DTYPE = np.int32
# The pieces one goal's profile may hold (48 MiB of rows; the largest on the built-in worlds,
# witham's, holds 184k): beyond, the goal's seconds come from searches (see the module doc).
MAX_PROFILE_PIECES = 2**21


@numba.njit(cache=True, inline="always")
def bucket_grid(bin_step, n_bins, n_nodes):
    """(width, K) of the buckets of a search grid of `n_bins` bins of `bin_step` seconds
    on `n_nodes` nodes: BUCKETS_PER_BIN a bin, fewer (down to one bucket for several bins)
    where n_nodes x (K + 3) would exceed MAX_BUCKET_ENTRIES."""
    per_node = max(MAX_BUCKET_ENTRIES // n_nodes - 3, 1)  # the buckets a node may have
    per_bin = min(BUCKETS_PER_BIN, per_node // n_bins)
    if per_bin >= 1:
        return bin_step / per_bin, n_bins * per_bin
    bins_per_bucket = -(-n_bins // per_node)
    return bin_step * bins_per_bucket, -(-n_bins // bins_per_bucket)


@numba.njit(cache=True, inline="always")
def bucket_edge(grid_start, width, j):
    """The time of bucket boundary j (one expression for the index and its look-ups, so
    both round alike)."""
    return grid_start + j * width


@numba.njit(cache=True, inline="always")
def bucketed_arrival(pieces, bucket, row, u, buckets, t):
    """`profile_arrival` of node u's function at time `t` through its bucket index
    `bucket[row, u]` (see `GoalProfile`; `buckets` is (grid start, width, 1 / width)): the
    same piece, searched among the pieces of t's bucket only. The bucket from flooring is
    moved while t is outside its boundaries, so a rounded product never misses the piece."""
    grid_start, width, per_width = buckets
    last = bucket.shape[2] - 2  # buckets 0 (from -inf) to last (to +inf)
    x = (t - grid_start) * per_width
    i = 0 if not x >= 0.0 else (last if x >= last else int(x) + 1)
    while i > 0 and bucket_edge(grid_start, width, i - 1) > t:
        i -= 1
    while i < last and bucket_edge(grid_start, width, i) <= t:
        i += 1
    lo, hi = bucket[row, u, i], bucket[row, u, i + 1]
    while lo < hi:  # `_piece_between` on the rows' starts
        mid = (lo + hi + 1) >> 1
        if pieces[mid, 0] <= t:
            lo = mid
        else:
            hi = mid - 1
    return min(t + pieces[lo, 1], pieces[lo, 2])


@numba.njit(cache=True)
def _bucket_index(node_start, start, grid_start, width, n_buckets):
    """`GoalProfile.bucket` of the pieces `node_start` and `start`."""
    n_nodes = node_start.shape[0] - 1
    bucket = np.empty((n_nodes, n_buckets + 3), dtype=BUCKET_DTYPE)
    for u in range(n_nodes):
        first, end = node_start[u], node_start[u + 1]
        bucket[u, 0], bucket[u, n_buckets + 2] = first, end - 1
        for j in range(n_buckets + 1):
            t = bucket_edge(grid_start, width, j)
            bucket[u, j + 1] = _piece_between(start, first, end, t)
    return bucket


@numba.njit(cache=True)
def profile_arrival(start, offset, cap, first, end, t):
    """The arrival at time `t` of the function held by pieces `first` to `end` (end
    excluded): the last piece starting at or before t."""
    lo = _piece_between(start, first, end, t)
    return min(t + offset[lo], cap[lo])


@numba.njit(cache=True)
def _close(x, y):
    return x == y or abs(x - y) <= TOLERANCE


@numba.njit(cache=True)
def _push_piece(start, offset, cap, n, lo, hi, a, c):
    """Append piece [lo, hi) -> min(t + a, c) to the first `n` pieces, in canonical form
    (a term that never binds on [lo, hi) dropped, equal neighbours merged); the new count."""
    if not lo < hi or (n > 0 and hi - lo < SLIVER):
        return n
    if c <= lo + a:
        a = np.inf
    elif hi + a <= c:
        c = np.inf
    if n > 0 and _close(offset[n - 1], a) and _close(cap[n - 1], c):
        return n
    start[n], offset[n], cap[n] = lo, a, c
    return n + 1


@numba.njit(cache=True)
def _through_edge(graph, slot, start, offset, cap):
    """The pieces of t -> A(arrival over `slot` departing ready at t), A the function of
    (start, offset, cap) at the slot's target; bin b of the slot arrives at min(t + c, L)."""
    cost, best_later = graph.cost, graph.best_later
    n_bins, n = cost.shape[0], start.shape[0]
    # Bin b's departures before `split` arrive at t + c (A's pieces over [lo, split) + c),
    # the later ones at min(capped, ...) = capped (one constant piece).
    first, last = np.zeros(n_bins, dtype=np.int64), np.full(n_bins, -1, dtype=np.int64)
    size = 0
    for b in range(n_bins):
        lo, hi = _bin_bounds(graph, b, n_bins)
        c = cost[b, slot]
        if lo < min(hi, best_later[b, slot] - c):
            first[b] = 0 if lo == -np.inf else _piece_of(start, lo + c)
            last[b] = _piece_of(start, min(hi, best_later[b, slot] - c) + c)
        size += 1 + last[b] - first[b] + 1
    out_start, out_offset, out_cap = np.empty(size), np.empty(size), np.empty(size)
    count = 0
    for b in range(n_bins):
        lo, hi = _bin_bounds(graph, b, n_bins)
        c, capped = cost[b, slot], best_later[b, slot]
        split = min(hi, capped - c)
        for j in range(first[b], last[b] + 1):
            piece_lo = max(lo, start[j] - c)
            piece_hi = split if j == last[b] else min(split, start[j + 1] - c)
            count = _push_piece(
                out_start, out_offset, out_cap, count, piece_lo, piece_hi, c + offset[j], cap[j]
            )
        if split < hi:
            arrival = profile_arrival(start, offset, cap, 0, n, capped)
            count = _push_piece(
                out_start, out_offset, out_cap, count, max(lo, split), hi, np.inf, arrival
            )
    return out_start[:count], out_offset[:count], out_cap[:count]


@numba.njit(cache=True)
def _bin_bounds(graph, b, n_bins):
    """[lo, hi) of the ready times the search prices with bin b (the grid's first bin from
    -inf, its last to +inf)."""
    lo = -np.inf if b == 0 else graph.grid_start + b * graph.step
    hi = np.inf if b == n_bins - 1 else graph.grid_start + (b + 1) * graph.step
    return lo, hi


@numba.njit(cache=True)
def _piece_of(start, t):
    return _piece_between(start, 0, start.shape[0], t)


@numba.njit(cache=True)
def _piece_between(start, first, end, t):
    """The last of pieces `first` to `end` (excluded) starting at or before t (`first` when
    none does)."""
    lo, hi = first, end - 1
    while lo < hi:
        mid = (lo + hi + 1) >> 1
        if start[mid] <= t:
            lo = mid
        else:
            hi = mid - 1
    return lo


@numba.njit(cache=True)
def _lower_somewhere(lo, hi, a1, c1, a2, c2):
    """Whether min(t + a2, c2) is below min(t + a1, c1) by more than TOLERANCE for some t
    in [lo, hi): both are concave, so checking the ends and both kinks suffices."""
    if lo == -np.inf and a2 < a1 - TOLERANCE:
        return True
    if hi == np.inf and (c2 < c1 - TOLERANCE or (c1 == np.inf and a2 < a1 - TOLERANCE)):
        return True
    for t in (lo, hi, c1 - a1, c2 - a2):
        finite_inside = lo <= t <= hi and math.isfinite(t)
        if finite_inside and min(t + a2, c2) < min(t + a1, c1) - TOLERANCE:
            return True
    return False


@numba.njit(cache=True)
def _lower_envelope(s1, o1, c1, s2, o2, c2):
    """The pieces of the pointwise minimum of two functions' pieces (both from -inf)."""
    n1, n2 = s1.shape[0], s2.shape[0]
    size = n1 + n2
    out_start, out_offset, out_cap = np.empty(size), np.empty(size), np.empty(size)
    count, i, j = 0, 0, 0
    lo = -np.inf
    while i < n1 and j < n2:
        end1 = s1[i + 1] if i + 1 < n1 else np.inf
        end2 = s2[j + 1] if j + 1 < n2 else np.inf
        hi = min(end1, end2)
        if _lower_somewhere(lo, hi, o1[i], c1[i], o2[j], c2[j]):
            a, c = min(o1[i], o2[j]), min(c1[i], c2[j])
        else:  # keep the first function's piece where the second is no lower (beyond rounding)
            a, c = o1[i], c1[i]
        count = _push_piece(out_start, out_offset, out_cap, count, lo, hi, a, c)
        lo = hi
        if end1 == hi:
            i += 1
        if end2 == hi:
            j += 1
    return out_start[:count], out_offset[:count], out_cap[:count]


@numba.njit(cache=True)
def goal_profile(graph, goal, max_pieces):
    """The `GoalProfile` fields of `goal` on `graph` (a CompiledGraph): Bellman-Ford over
    functions of the ready time. Each round relaxes the edges into the nodes the previous
    round changed; an earliest-arrival route never visits a node twice (waiting is free and
    arrivals are FIFO), so n_nodes - 1 rounds reach every route and the result is exact
    (up to the rounding of sums taken in another order than a search takes them). Stops as
    soon as the nodes hold more than `max_pieces` pieces: then the fields of a profile
    over budget (empty)."""
    targets, sources = graph.targets, graph.sources
    n_nodes = graph.indptr.shape[0] - 1
    into = np.argsort(targets, kind="mergesort")
    into_start = np.searchsorted(targets[into], np.arange(n_nodes + 1))
    starts = [np.full(1, -np.inf) for _ in range(n_nodes)]
    offsets = [np.full(1, np.inf) for _ in range(n_nodes)]
    caps = [np.full(1, np.inf) for _ in range(n_nodes)]
    starts[goal], offsets[goal], caps[goal] = np.full(1, -np.inf), np.zeros(1), np.full(1, np.inf)
    changed = np.zeros(n_nodes, dtype=np.bool_)
    changed[goal] = True
    n_pieces = n_nodes
    for _ in range(n_nodes - 1):
        now = np.zeros(n_nodes, dtype=np.bool_)
        for v in range(n_nodes):
            if not changed[v]:
                continue
            for k in range(into_start[v], into_start[v + 1]):
                s = into[k]
                u = sources[s]
                if u == goal:
                    continue
                t_start, t_offset, t_cap = _through_edge(graph, s, starts[v], offsets[v], caps[v])
                l_start, l_offset, l_cap = _lower_envelope(
                    starts[u], offsets[u], caps[u], t_start, t_offset, t_cap
                )
                if not _same_pieces(l_start, l_offset, l_cap, starts[u], offsets[u], caps[u]):
                    n_pieces += l_start.shape[0] - starts[u].shape[0]
                    if n_pieces > max_pieces:
                        return _over_budget_profile()
                    starts[u], offsets[u], caps[u] = l_start, l_offset, l_cap
                    now[u] = True
        if not now.any():
            break
        changed = now
    node_start = np.zeros(n_nodes + 1, dtype=np.int64)
    for u in range(n_nodes):
        node_start[u + 1] = node_start[u] + starts[u].shape[0]
    pieces = np.empty((node_start[-1], 3))
    for u in range(n_nodes):
        rows = pieces[node_start[u] : node_start[u + 1]]
        rows[:, 0], rows[:, 1], rows[:, 2] = starts[u], offsets[u], caps[u]
    width, n_buckets = bucket_grid(graph.step, graph.cost.shape[0], n_nodes)
    bucket = _bucket_index(node_start, pieces[:, 0], graph.grid_start, width, n_buckets)
    return node_start, pieces, bucket


@numba.njit(cache=True)
def _over_budget_profile():
    return np.zeros(0, dtype=np.int64), np.empty((0, 3)), np.empty((0, 0), dtype=BUCKET_DTYPE)


@numba.njit(cache=True)
def _same_pieces(start, offset, cap, old_start, old_offset, old_cap):
    return (
        start.shape[0] == old_start.shape[0]
        and np.array_equal(start, old_start)
        and np.array_equal(offset, old_offset)
        and np.array_equal(cap, old_cap)
    )
