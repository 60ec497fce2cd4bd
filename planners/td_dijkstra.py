"""Time-dependent shortest paths with waiting, over a Forecast's time bins.

An edge departing at time t in bin b arrives at t + c[b] (c from `RetryCost`: the expected,
quantile or CVaR time of the edge with retries). Waiting at a node is free and allowed, so the
earliest arrival over an edge when ready at t is

    A(t) = min over waits w >= 0 of t + w + c(t + w)
         = min(t + c[b], min over b' > b of s_b' + c[b'])

with s_b' the start of bin b': inside one bin a later departure arrives later, so the only
waits worth taking end at a bin start. A(t) never decreases with t (FIFO), which makes
Dijkstra on earliest arrival times exact. The second term is a suffix minimum over bins,
precomputed once per (map, forecast, cost), so one relaxation costs O(1). Times before the
grid take the first bin's costs, times after it the last bin's.

The search runs compiled (numba) over CSR arrays (`GraphArrays`).

A planner built with an `EdgeBelief` (`planners.belief`) plans on it instead of the bare
forecast: before each search from time t it reprices the edges the robot has tried, every
bin from t's to the belief's horizon taking the belief at the later of t and the bin's
start (and the attempt duration that goes with it, `EdgeBelief.edge_tables`). Its tables are
its own copy, so a shared planner of the same forecast is never changed.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from dataclasses import dataclass
from typing import NamedTuple

import networkx as nx
import numba
import numpy as np

from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import World
from planners.belief import EdgeBelief
from planners.edge_costs import RetryCost
from planners.graph_arrays import GraphArrays

NO_GOAL = -1


@dataclass(frozen=True, eq=False)
class CostTables:
    """Per-bin edge costs in CSR slot order and their suffix minima.

    Attributes
    ----------
    grid : TimeGrid
    cost : ndarray, shape (bins, slots)
        Seconds from departure to arrival for an edge departing in each bin.
    best_later : ndarray, shape (bins, slots)
        min over b' > b of (start of b' + cost[b']): the earliest arrival by waiting for a later
        bin; +inf in the last bin.
    bin_starts : ndarray, shape (bins,)
        The grid's bin starts.
    """

    grid: TimeGrid
    cost: np.ndarray
    best_later: np.ndarray
    bin_starts: np.ndarray

    @classmethod
    def build(cls, arrays: GraphArrays, forecast: Forecast, retry_cost: RetryCost) -> CostTables:
        if not isinstance(forecast, Forecast):
            raise ValueError(f"forecast must be a chronoenv Forecast, got {type(forecast)}")
        if forecast.success.shape[0] != arrays.n_edges:
            raise ValueError(
                f"forecast has {forecast.success.shape[0]} edges but the map has {arrays.n_edges}"
            )
        per_edge = retry_cost(forecast.success, forecast.duration)
        cost = np.ascontiguousarray(per_edge[arrays.edge_of_slot].T)
        best_later = np.empty_like(cost)
        bin_starts = forecast.grid.times
        _fill_best_later(cost, bin_starts, best_later)
        return cls(forecast.grid, cost, best_later, bin_starts)

    def bin(self, t: float) -> int:
        return self.grid.index(t, clip=True)

    def copy(self) -> CostTables:
        return CostTables(self.grid, self.cost.copy(), self.best_later.copy(), self.bin_starts)


@numba.njit(cache=True)
def _fill_best_later(cost, bin_starts, best_later):
    """best_later[b, s] = min over b' > b of bin_starts[b'] + cost[b', s] (inf for the last
    bin), one backward pass. The sums are the ones `_departure` recomputes.
    """
    n_bins, n_slots = cost.shape
    best_later[n_bins - 1, :] = np.inf
    for b in range(n_bins - 2, -1, -1):
        for s in range(n_slots):
            best_later[b, s] = min(best_later[b + 1, s], bin_starts[b + 1] + cost[b + 1, s])


class CompiledGraph(NamedTuple):
    """A map and its cost tables as the compiled kernels read them, one structure instead
    of a list of arrays (`TimeDependentPlanner.compiled`; the searches take its fields of
    `SearchGraph`).

    The CSR arrays of `GraphArrays` (indptr, targets, sources, edge_of_slot) and the
    tables of `CostTables` (cost, best_later, bin_starts), with the grid's start and step.
    A planner's belief reprices `cost` and `best_later` in place, so one CompiledGraph
    stays valid for the planner's life.

    Numba types a NamedTuple argument in Python, field by field, at every call, and a plain
    tuple in C. So Python hands the hot kernels `tuple(graph)` and they name the fields
    again with `CompiledGraph(*values)`: the order is this class's by construction, and a
    tuple of another arity does not compile.
    """

    indptr: np.ndarray  # (n_nodes + 1,) int64
    targets: np.ndarray  # (n_slots,) int64
    sources: np.ndarray  # (n_slots,) int64
    edge_of_slot: np.ndarray  # (n_slots,) int64
    cost: np.ndarray  # (bins, n_slots) float64
    best_later: np.ndarray  # (bins, n_slots) float64
    bin_starts: np.ndarray  # (bins,) float64
    grid_start: float
    step: float

    @classmethod
    def of(cls, arrays: GraphArrays, tables: CostTables) -> CompiledGraph:
        """The arrays of `arrays` and `tables` (shared, not copied), checked to agree."""
        slots = arrays.targets.shape[0]
        if tables.cost.shape != tables.best_later.shape or tables.cost.shape[1:] != (slots,):
            raise ValueError(
                f"cost tables {tables.cost.shape} / {tables.best_later.shape} do not fit a map "
                f"of {slots} edge slots"
            )
        return cls(
            indptr=arrays.indptr,
            targets=arrays.targets,
            sources=arrays.sources,
            edge_of_slot=arrays.edge_of_slot,
            cost=tables.cost,
            best_later=tables.best_later,
            bin_starts=tables.bin_starts,
            grid_start=float(tables.grid.start),
            step=float(tables.grid.step),
        )


class SearchGraph(NamedTuple):
    """The fields of a `CompiledGraph` that `earliest_arrivals` reads (`search_graph_of`):
    the searches' callers pass it from Python, a few arrays fewer to unbox per call."""

    indptr: np.ndarray
    targets: np.ndarray
    cost: np.ndarray
    best_later: np.ndarray
    grid_start: float
    step: float

    @classmethod
    def of(cls, graph: CompiledGraph) -> SearchGraph:
        return cls(*(getattr(graph, field) for field in cls._fields))


@numba.njit(cache=True)
def search_graph_of(graph):
    """`SearchGraph.of` inside compiled code (numba takes no field names as strings)."""
    return SearchGraph(
        graph.indptr, graph.targets, graph.cost, graph.best_later, graph.grid_start, graph.step
    )


class SearchScratch(NamedTuple):
    """The arrays one search fills (`arrival` and `via` per node) and its heap (`keys`,
    `items`), reusable from search to search (`search_scratch`)."""

    arrival: np.ndarray  # (n_nodes,) float64: earliest arrival, inf if unreached
    via: np.ndarray  # (n_nodes,) int64: the slot of the last edge to each node, -1 for none
    keys: np.ndarray  # (n_slots + 1,) float64
    items: np.ndarray  # (n_slots + 1,) int64


@numba.njit(cache=True)
def search_scratch(graph):
    """Room for `earliest_arrivals` on `graph` (a SearchGraph or CompiledGraph): one push
    per improving relaxation, so the heap holds at most n_slots + 1 entries."""
    n_nodes, n_slots = graph.indptr.shape[0] - 1, graph.targets.shape[0]
    return SearchScratch(
        np.empty(n_nodes),
        np.empty(n_nodes, dtype=np.int64),
        np.empty(n_slots + 1),
        np.empty(n_slots + 1, dtype=np.int64),
    )


@numba.njit(cache=True)
def earliest_arrivals(graph, source, start_time, goal, scratch):
    """Fill `scratch.arrival` (earliest arrival per node, inf if unreached) and
    `scratch.via` (the slot of the last edge to each node, -1 for none) from `source` ready
    at `start_time` on `graph` (a SearchGraph).

    Stops once `goal` is settled (NO_GOAL: settle every node). A binary heap with lazy
    deletion in `scratch.keys` / `scratch.items`; at most one push per improving
    relaxation. A node is settled when its heap entry holding its arrival is popped; every
    other entry of a node is stale (pushes only improve, so an older entry has a later key).
    FIFO costs (no later departure arrives earlier) keep settled nodes from improving.
    """
    indptr, targets, cost, best_later = graph.indptr, graph.targets, graph.cost, graph.best_later
    grid_start, step = graph.grid_start, graph.step
    arrival, via, keys, items = scratch
    n_bins = cost.shape[0]
    arrival[:] = np.inf
    via[:] = -1
    arrival[source] = start_time
    keys[0], items[0], size = start_time, source, 1
    while size > 0:
        t, u = keys[0], items[0]
        size -= 1
        # Pop: sift the last element down from the root.
        key, item, i = keys[size], items[size], 0
        while True:
            child = 2 * i + 1
            if child >= size:
                break
            if child + 1 < size and keys[child + 1] < keys[child]:
                child += 1
            if keys[child] >= key:
                break
            keys[i], items[i] = keys[child], items[child]
            i = child
        keys[i], items[i] = key, item
        if t > arrival[u]:
            continue  # stale
        if u == goal:
            break
        b = math.floor((t - grid_start) / step)
        b = min(max(b, 0), n_bins - 1)
        for s in range(indptr[u], indptr[u + 1]):
            v = targets[s]
            a = min(t + cost[b, s], best_later[b, s])
            if a < arrival[v]:
                arrival[v] = a
                via[v] = s
                # Push: sift up from the end.
                i = size
                size += 1
                while i > 0:
                    parent = (i - 1) >> 1
                    if keys[parent] <= a:
                        break
                    keys[i], items[i] = keys[parent], items[parent]
                    i = parent
                keys[i], items[i] = a, v


@numba.njit(cache=True)
def arrivals_of_values(graph_values, source, start_time, goal, arrival, via):
    """`earliest_arrivals` called from Python with `tuple(search_graph)`, filling the
    caller's `arrival` and `via` (numpy allocates them quicker than numba hands its arrays
    back)."""
    graph = SearchGraph(*graph_values)
    n_slots = graph.targets.shape[0]
    keys, items = np.empty(n_slots + 1), np.empty(n_slots + 1, dtype=np.int64)
    earliest_arrivals(graph, source, start_time, goal, SearchScratch(arrival, via, keys, items))


@numba.njit(cache=True)
def _departure(graph, slot, ready):
    """(time, bin) to leave by `slot` when ready at `ready`: the earliest departure among
    those arriving earliest (no wait unless waiting arrives strictly earlier).
    """
    cost, bin_starts = graph.cost, graph.bin_starts
    n_bins = cost.shape[0]
    b = min(max(math.floor((ready - graph.grid_start) / graph.step), 0), n_bins - 1)
    best = graph.best_later[b, slot]
    if not best < ready + cost[b, slot]:
        return ready, b
    # The same sums as `_fill_best_later`, so the minimum is met exactly.
    for later in range(b + 1, n_bins):
        if bin_starts[later] + cost[later, slot] == best:
            return bin_starts[later], later
    return ready, b  # unreachable: best_later[b] is one of the sums above


@numba.njit(cache=True)
def earliest_route(graph, source, start_time, goal):
    """Search `graph` (a CompiledGraph) to `goal`, then trace the route back. Per leg, the
    int columns (slot, edge, action, source, target) and the float columns (departure,
    arrival), the `Leg` fields; no rows when the goal is `source`, None when it is
    unreachable.
    """
    scratch = search_scratch(graph)
    earliest_arrivals(search_graph_of(graph), source, start_time, goal, scratch)
    arrival, via, sources = scratch.arrival, scratch.via, graph.sources
    if not arrival[goal] < np.inf:
        return None
    n_legs = 0
    v = goal
    while v != source:
        n_legs += 1
        v = sources[via[v]]
    ints = np.empty((n_legs, 5), dtype=np.int64)
    floats = np.empty((n_legs, 2))
    v = goal
    for i in range(n_legs - 1, -1, -1):
        slot = via[v]
        v = sources[slot]
        ints[i, 0], ints[i, 1], ints[i, 2] = slot, graph.edge_of_slot[slot], slot - graph.indptr[v]
        ints[i, 3], ints[i, 4] = v, graph.targets[slot]
    ready = start_time
    for i in range(n_legs):
        depart, b = _departure(graph, ints[i, 0], ready)
        floats[i, 0] = depart
        floats[i, 1] = depart + graph.cost[b, ints[i, 0]]
        ready = floats[i, 1]
    return ints, floats


@numba.njit(cache=True)
def route_of_values(graph_values, source, start_time, goal):
    """`earliest_route` called from Python with `tuple(graph)`."""
    return earliest_route(CompiledGraph(*graph_values), source, start_time, goal)


@numba.njit(cache=True)
def first_leg_of(graph, source, start_time, goal, scratch):
    """(slot, departure) of the first leg of `earliest_route`'s route from `source` to
    `goal` (not `source`) on `graph` (a CompiledGraph), searching in `scratch`; slot -1
    when the goal is unreachable. Only the first leg is traced and timed: its departure is
    `_departure` from `start_time`, as in `earliest_route`."""
    earliest_arrivals(search_graph_of(graph), source, start_time, goal, scratch)
    if not scratch.arrival[goal] < np.inf:
        return -1, start_time
    via, sources = scratch.via, graph.sources
    slot = via[goal]
    while sources[slot] != source:
        slot = via[sources[slot]]
    return slot, _departure(graph, slot, start_time)[0]


TRIP_ENDED = 0  # at the goal, out of time or out of tries
TRIP_NEEDS_CHUNK = 1  # the truth of a chunk of cells is not drawn yet
TRIP_UNREACHABLE = 2  # no route to the goal


class TripTruth(NamedTuple):
    """A realised truth of edge attempts on a clock of cells, as `walk_trip_on` reads it (e.g.
    a view of one robot's `chronoenv.envs.topo_nav.EdgeTruth`): `success` and `duration`
    (cells, edges) of an attempt started in a cell, `filled` (chunks,) whether a chunk of
    `chunk_cells` cells is drawn; cell c covers [origin + c step, origin + (c + 1) step),
    the last cell also every later time."""

    success: np.ndarray  # (cells, >= edges) bool
    duration: np.ndarray  # (cells, >= edges) float64
    filled: np.ndarray  # (chunks,) bool
    origin: float
    step: float
    chunk_cells: int


@numba.njit(cache=True)
def clock_cell(origin, step, last_cell, t):
    """The cell of time `t` on a clock of cells from `origin`, `step` seconds each
    (`(t - origin) // step`, as a `TripTruth` and the envs' clock count them), the last one
    for every later time (numba does not bounds-check the tables it indexes).

    Floor division is the exact quotient's floor, and its fmod costs more than the rest of
    a robot's step; a rounded quotient strictly between two integers has that same floor
    (rounding is monotone and integers are floats), so `//` runs only where the rounded
    quotient is a whole number (a time on a cell boundary, e.g. an episode's start)."""
    seconds = t - origin
    quotient = seconds / step
    whole = np.floor(quotient)
    if not whole < quotient:
        whole = seconds // step
    return min(int(whole), last_cell)


class TripLog(NamedTuple):
    """Rows of edge attempts as `walk_trip_on` writes them: edge, start time, seconds,
    success (one trip's, or TaskDay's whole day, logged from a row on)."""

    edge: np.ndarray  # (tries,) int64
    start: np.ndarray  # (tries,) float64
    seconds: np.ndarray  # (tries,) float64
    success: np.ndarray  # (tries,) bool


@numba.njit(cache=True)
def walk_trip_on(graph, truth, log, scratch, node, now, goal, end, tries, logged):
    """Follow the earliest-arrival routes of `graph` (a CompiledGraph) to `goal` on `truth`
    (a TripTruth), searching in `scratch`, re-planned from the robot's node and time before
    every move, the routes `TimeDependentPlanner.plan` gives: wait until the first leg's
    departure (at most to `end`), or attempt it, taking the truth of the attempt's cell; a
    success moves the robot on. At most `tries` rounds (waits and attempts), stopping at
    the goal or once the time reaches `end`. Attempts go to `log` (a TripLog) from row
    `logged` on, which must leave room for `tries` rows.

    Returns (status, node, time, tries left, rows of `log` filled, chunk): TRIP_ENDED;
    TRIP_NEEDS_CHUNK before the attempt that needs `chunk` (draw it and call again from the
    returned state); TRIP_UNREACHABLE. `chunk` is -1 unless TRIP_NEEDS_CHUNK.
    """
    n_cells = truth.success.shape[0]
    while tries > 0:
        if node == goal or not now < end:
            break
        slot, depart = first_leg_of(graph, node, now, goal, scratch)
        if slot < 0:
            return TRIP_UNREACHABLE, node, now, tries, logged, -1
        if depart > now:
            now = min(depart, end)
            tries -= 1
            continue
        cell = clock_cell(truth.origin, truth.step, n_cells - 1, now)
        chunk = cell // truth.chunk_cells
        if not truth.filled[chunk]:
            return TRIP_NEEDS_CHUNK, node, now, tries, logged, chunk
        edge = graph.edge_of_slot[slot]
        arrive = now + truth.duration[cell, edge]
        success = truth.success[cell, edge]
        log.edge[logged], log.start[logged] = edge, now
        log.seconds[logged], log.success[logged] = arrive - now, success
        logged += 1
        now = arrive
        if success:
            node = graph.targets[slot]
        tries -= 1
    return TRIP_ENDED, node, now, tries, logged, -1


class Leg(NamedTuple):
    """One edge of a route: wait at `source` until `depart`, traverse, arrive at `target`.

    `slot` is the CSR slot, `edge` the index in the graph's edge order (World.edges), `action`
    the edge's position among `source`'s outgoing edges (the env's action).
    """

    slot: int
    edge: int
    action: int
    source: int
    target: int
    depart: float
    arrive: float


class Route:
    """A planned route from `source` (ready at `start_time`) to `goal`, node indices.

    Held as the planner's arrays, one row per leg: `ints` (slot, edge, action, source,
    target) and `floats` (depart, arrive); `legs` turns them into `Leg`s when first asked.
    """

    __slots__ = ("_floats", "_ints", "_legs", "goal", "source", "start_time")

    def __init__(
        self, source: int, goal: int, start_time: float, ints: np.ndarray, floats: np.ndarray
    ):
        self.source, self.goal, self.start_time = source, goal, start_time
        self._ints, self._floats = ints, floats
        self._legs: tuple[Leg, ...] | None = None

    def __repr__(self) -> str:
        return (
            f"Route({self.source} -> {self.goal}, {len(self)} legs, start {self.start_time}, "
            f"arrival {self.arrival})"
        )

    def __len__(self) -> int:
        return self._ints.shape[0]

    @property
    def legs(self) -> tuple[Leg, ...]:
        if self._legs is None:
            rows = zip(self._ints.tolist(), self._floats.tolist(), strict=True)
            self._legs = tuple(Leg(*i, *f) for i, f in rows)
        return self._legs

    def first_leg(self) -> Leg | None:
        """The first leg (None for an empty route), without building the others."""
        if not len(self):
            return None
        return Leg(*self._ints[0].tolist(), *self._floats[0].tolist())

    @property
    def arrival(self) -> float:
        """Planned (expected, or risk-budgeted) arrival time at the goal."""
        return float(self._floats[-1, 1]) if len(self) else self.start_time

    @property
    def duration(self) -> float:
        return self.arrival - self.start_time

    @property
    def nodes(self) -> list[int]:
        return [self.source, *self._ints[:, 4].tolist()]

    @property
    def waits(self) -> list[float]:
        """Time waited before each leg."""
        ready = np.concatenate([[self.start_time], self._floats[:-1, 1]])
        return (self._floats[:, 0] - ready).tolist()


class TimeDependentPlanner:
    """Earliest-arrival routes with waiting on a map under a Forecast.

    Parameters
    ----------
    graph : World or networkx.DiGraph
        The map; its edge order must be the forecast's row order (as for a World).
    forecast : Forecast
        Success probability and attempt duration per edge and time bin.
    cost : RetryCost, optional
        How an edge is priced (default: expected time with retries, success floored at 0.01).
    name : str, optional
        Defaults to the forecast's model name.
    belief : EdgeBelief, optional
        A within-episode belief around `forecast` (its `forecast` must be this one): the
        planner reads it at every search (see the module doc).
    """

    def __init__(
        self,
        graph: World | nx.DiGraph,
        forecast: Forecast,
        cost: RetryCost | None = None,
        name: str | None = None,
        belief: EdgeBelief | None = None,
    ):
        self.cost = RetryCost() if cost is None else cost
        if not isinstance(self.cost, RetryCost):
            raise ValueError(f"cost must be a RetryCost, got {type(self.cost).__name__}")
        if belief is not None and (
            not isinstance(belief, EdgeBelief) or belief.forecast is not forecast
        ):
            raise ValueError("belief must be an EdgeBelief around the planner's forecast")
        self.arrays = GraphArrays.from_graph(graph)
        self.forecast = forecast
        self.tables = CostTables.build(self.arrays, forecast, self.cost)
        self.name = forecast.model if name is None else name
        self.belief = belief
        if belief is not None:
            self._base = self.tables
            self.tables = self._base.copy()
            # edge_of_slot is a permutation (one slot per edge): its inverse
            self._slot_of_edge = np.argsort(self.arrays.edge_of_slot)
            self._repriced: set[int] = set()
            self._priced_at: tuple[int, float] | None = None
        self.compiled = CompiledGraph.of(self.arrays, self.tables)
        self.search_graph = SearchGraph.of(self.compiled)
        # What the kernels take from Python (see `CompiledGraph`).
        self.compiled_values = tuple(self.compiled)
        self._search_values = tuple(self.search_graph)

    def __repr__(self) -> str:
        return (
            f"TimeDependentPlanner({self.name!r}, {self.arrays.n_nodes} nodes, "
            f"{self.tables.grid.count} bins, {self.cost.describe()})"
        )

    def arrival_times(self, source: Hashable, start_time: float) -> np.ndarray:
        """Earliest (planned) arrival at every node from `source` ready at `start_time`."""
        arrival, _ = self._search(self.arrays.index_of_node(source), start_time, NO_GOAL)
        return arrival

    def travel_time(self, source: Hashable, goal: Hashable, start_time: float) -> float:
        """Planned seconds from `start_time` to arrival at `goal` (waits included)."""
        g = self.arrays.index_of_node(goal)
        arrival, _ = self._search(self.arrays.index_of_node(source), start_time, g)
        return self._reached(arrival, g, source) - float(start_time)

    def plan(self, source: Hashable, goal: Hashable, start_time: float) -> Route:
        """The earliest-arrival route from `source` to `goal`, ready at `start_time`."""
        s, g = self.arrays.index_of_node(source), self.arrays.index_of_node(goal)
        start_time = checked_time(start_time)
        self._reprice(start_time)
        columns = route_of_values(self.compiled_values, s, start_time, g)
        if columns is None:
            raise ValueError(f"node {self.arrays.nodes[g]!r} is not reachable from {source!r}")
        return Route(s, g, start_time, *columns)

    def priced_values(self, now: float) -> tuple:
        """`compiled_values` with a belief's tables brought to `now` first, as `plan` and
        the searches do: for a kernel that searches the planner's graph at `now` itself."""
        self._reprice(checked_time(now))
        return self.compiled_values

    def retime(self, route: Route) -> Route:
        """`route` followed under this planner's costs: each leg leaves at its planned
        departure, or on arrival at its start if that is later.
        """
        floats, ready = np.empty((len(route), 2)), route.start_time
        for i, leg in enumerate(route.legs):
            depart = max(ready, leg.depart)
            ready = depart + float(self.tables.cost[self.tables.bin(depart), leg.slot])
            floats[i] = depart, ready
        return Route(route.source, route.goal, route.start_time, route._ints, floats)

    def _search(self, s: int, start_time: float, goal: int) -> tuple[np.ndarray, np.ndarray]:
        start_time = checked_time(start_time)
        self._reprice(start_time)
        arrival = np.empty(self.arrays.n_nodes)
        via = np.empty(self.arrays.n_nodes, dtype=np.int64)
        arrivals_of_values(self._search_values, s, start_time, goal, arrival, via)
        return arrival, via

    def _reprice(self, now: float) -> None:
        """Bring the tables to the belief at `now`: the edges tried within the belief's
        horizon (and those repriced before, back to the forecast) get the bins from now's to
        the horizon's recomputed, and their suffix minima before them."""
        belief = self.belief
        if belief is None or self._priced_at == (belief.version, now):
            return
        tables, base = self.tables, self._base
        edges = belief.active(now)
        first, last = tables.bin(now), tables.bin(now + belief.horizon)
        times = np.maximum(tables.bin_starts[first : last + 1], now)
        for e in edges | self._repriced:
            slots = self._slot_of_edge[e : e + 1]
            tables.cost[:, slots] = base.cost[:, slots]
            tables.best_later[:, slots] = base.best_later[:, slots]
            if e not in edges:
                continue
            success, duration = belief.edge_tables(e, times, self.cost.min_success)
            tables.cost[first : last + 1, slots] = self.cost(success, duration)[:, None]
            # best_later[b] = min(best_later[b + 1], start[b + 1] + cost[b + 1]) for b < last.
            arrival = tables.bin_starts[1 : last + 1, None] + tables.cost[1 : last + 1, slots]
            stacked = np.vstack([arrival, base.best_later[last, slots][None, :]])
            later = np.minimum.accumulate(stacked[::-1], axis=0)[::-1]
            tables.best_later[:last, slots] = later[:-1]
        self._repriced = edges
        self._priced_at = (belief.version, now)

    def _reached(self, arrival: np.ndarray, g: int, source) -> float:
        if not np.isfinite(arrival[g]):
            raise ValueError(f"node {self.arrays.nodes[g]!r} is not reachable from {source!r}")
        return float(arrival[g])


def checked_time(t) -> float:
    if isinstance(t, bool) or not isinstance(t, int | float | np.integer | np.floating):
        raise ValueError(f"start_time must be a number of unix seconds, got {t!r}")
    if not math.isfinite(t):
        raise ValueError(f"start_time must be finite, got {t!r}")
    return float(t)
