"""A World: a topological map plus the time-varying processes bound to its elements.

The world's time span is split at `split_time` into a learn part (what predictors may see,
through `edge_samples` and `people_samples`) and an act part (the truth episodes run on,
through `traverse`, `door_open` and `people`). Truth queries outside the act part are errors:
the world an agent acts in is the recorded (or generated) truth, a forecast only its belief.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from dataclasses import dataclass
from datetime import UTC, datetime

import networkx as nx
import numpy as np

from chronoenv.core.processes import (
    Doors,
    GridTable,
    RecordedTraversal,
    Traversal,
    align_by_weeks,
)
from chronoenv.core.timegrid import TimeGrid
from chronoenv.utils.checks import is_integer, positive_number
from predictors._local_time import checked_timezone as predictors_timezone

Edge = tuple[Hashable, Hashable]

# Metres per second of a robot like the SCITOS-G5 in an office: turns lengths into durations.
NOMINAL_SPEED = 0.5


@dataclass(frozen=True)
class TaskNodes:
    """Where a world's tasks may put the robot (a world folder's `[tasks]`); a field None
    is no restriction: episodes start at any node, goals and the terminal anywhere.

    `start_node`: where navigation, the day schedule and person search start (reset options
    may still name another); `goal_nodes`: the navigation and day-schedule goals drawn;
    `terminal_nodes`: the places the info terminal may stand at.
    """

    start_node: Hashable | None = None
    goal_nodes: tuple[Hashable, ...] | None = None
    terminal_nodes: tuple[Hashable, ...] | None = None


class World:
    """A topological map (networkx.DiGraph) with traversal, door and people processes.

    Parameters
    ----------
    graph : networkx.DiGraph
        Nodes carry `pos` (x, y) for drawing; edges carry `length` in metres (or None where
        unknown). `nodes` and `edges` keep the graph's iteration order as their index order.
    span : (float, float)
        [start, end) of the world's time in unix seconds.
    split_time : float
        Learn part [start, split_time), act part [split_time, end).
    traversal : RecordedTraversal, GriddedTraversal or NominalTraversal
        The traversal process over `edges` (see `chronoenv.core.processes`).
    people : GridTable, optional
        People (counts or 0/1 presence) per node, one row per node in `nodes` order.
    doors : Doors, optional
        Door states on `clock`; more can be bound with `bind_door`.
    name : str
    nominal_speed : float
        Metres per second, for durations of edges known only by their length.
    resolution : float
        Seconds per bin of `clock`, the grid of door states and of oracle averages.
    timezone : str
        The building's IANA time zone (e.g. "Europe/London"), for time of day and week.
    person : str, optional
        The person routine the world carries for the person-search task ("synthetic": the
        generated office's person, `chronoenv.data.synthetic_person`); None: its people only.
    task_nodes : TaskNodes, optional
        Where the tasks may start, draw goals and place the terminal; None: anywhere.
    """

    def __init__(
        self,
        graph: nx.DiGraph,
        span: tuple[float, float],
        split_time: float,
        traversal: Traversal,
        people: GridTable | None = None,
        doors: Doors | None = None,
        name: str = "world",
        nominal_speed: float = NOMINAL_SPEED,
        resolution: float = 60.0,
        timezone: str = "UTC",
        person: str | None = None,
        task_nodes: TaskNodes | None = None,
    ):
        if not isinstance(graph, nx.DiGraph):
            raise ValueError(f"graph must be a networkx.DiGraph, got {type(graph).__name__}")
        if graph.number_of_nodes() == 0 or graph.number_of_edges() == 0:
            raise ValueError("graph is an empty map: a world needs at least one node and one edge")
        without_pos = [n for n, pos in graph.nodes(data="pos") if pos is None]
        if without_pos:
            raise ValueError(f"graph node {without_pos[0]!r} has no 'pos' attribute")
        start, end = (float(t) for t in span)
        if not (math.isfinite(start) and math.isfinite(end) and start < end):
            raise ValueError(f"span must be finite with start < end, got {span!r}")
        if not start < split_time < end:
            raise ValueError(f"split_time {split_time!r} must lie inside the span ({start}, {end})")
        positive_number(nominal_speed, "nominal_speed")
        self.timezone = checked_timezone(timezone)
        self.person = person
        self.graph = graph
        self.task_nodes = _checked_task_nodes(task_nodes, graph)
        self.name = name
        self.nodes: list[Hashable] = list(graph.nodes)
        self.edges: list[Edge] = list(graph.edges)
        self.node_index = {node: i for i, node in enumerate(self.nodes)}
        self.edge_index = {edge: i for i, edge in enumerate(self.edges)}
        self.span = (start, end)
        self.split_time = float(split_time)
        self.nominal_speed = float(nominal_speed)
        self.clock = TimeGrid.covering(start, end, resolution)
        if traversal.n_edges != len(self.edges):
            raise ValueError(
                f"traversal covers {traversal.n_edges} edges but the graph has {len(self.edges)}"
            )
        if isinstance(traversal, RecordedTraversal) and traversal.timezone != self.timezone:
            raise ValueError(
                f"traversal replays its attempts on the clock of {traversal.timezone!r} but "
                f"timezone is {self.timezone!r}: give both the same time zone"
            )
        self.traversal = traversal
        if people is not None:
            _check_covers(people.grid, self.span, "people")
            if people.rows != len(self.nodes):
                raise ValueError(
                    f"people has {people.rows} rows but the graph has {len(self.nodes)} nodes"
                )
        self.people_table = people
        if doors is None:
            doors = Doors.none(self.clock, len(self.edges))
        elif doors.table.grid != self.clock or doors.of_edge.shape != (len(self.edges),):
            raise ValueError("doors must be on the world's clock with one entry per edge")
        self.doors = doors

    @property
    def learn_span(self) -> tuple[float, float]:
        return self.span[0], self.split_time

    @property
    def act_span(self) -> tuple[float, float]:
        return self.split_time, self.span[1]

    @property
    def has_people(self) -> bool:
        return self.people_table is not None

    @property
    def door_edges(self) -> list[int]:
        """Indices of the edges that have a door."""
        return np.flatnonzero(self.doors.of_edge >= 0).tolist()

    def index_of_node(self, node) -> int:
        """The index of a node given by name (or already by index)."""
        if isinstance(node, Hashable) and node in self.node_index:
            return self.node_index[node]
        if is_integer(node) and 0 <= node < len(self.nodes):
            return int(node)
        raise ValueError(f"unknown node {node!r} in world {self.name!r}")

    def task_node_indices(self, field: str) -> np.ndarray | None:
        """The sorted indices of the nodes `task_nodes.<field>` allows ("start_node",
        "goal_nodes" or "terminal_nodes"); None where every node is allowed."""
        allowed = None if self.task_nodes is None else getattr(self.task_nodes, field)
        if allowed is None:
            return None
        names = [allowed] if field == "start_node" else allowed
        return np.array(sorted(self.node_index[name] for name in names), dtype=np.int64)

    def index_of_edge(self, edge) -> int:
        """The index of an edge given as (from, to) (or already by index)."""
        if isinstance(edge, tuple) and edge in self.edge_index:
            return self.edge_index[edge]
        if is_integer(edge) and 0 <= edge < len(self.edges):
            return int(edge)
        raise ValueError(f"unknown edge {edge!r} in world {self.name!r}")

    def length(self, e: int) -> float | None:
        """Edge e's length in metres, or None where the map does not know it."""
        return self.graph.edges[self.edges[e]].get("length")

    # --- learn part: what predictors may see -------------------------------------------------

    def edge_samples(self, edge) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times, durations, success) of the edge's learn-part attempts.

        An attempt at a time its door was closed counts as failed (and takes the traversal's
        `failure_duration` where it has one).
        """
        e = self.index_of_edge(edge)
        times, durations, success = self.traversal.samples(e, *self.learn_span)
        closed = ~self.doors.open(np.full(times.shape, e), times)
        return times, self._closed_duration(durations, closed), success & ~closed

    def people_samples(self, node) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) of the people process at the node over the learn part."""
        n = self.index_of_node(node)
        return self._people_table().samples(n, *self.learn_span)

    # --- act part: the truth --------------------------------------------------------------

    def traverse(self, edges, times, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(success, duration) of attempts on `edges` (indices) at `times` (act part).

        `edges` and `times` broadcast together. Two uniforms are drawn from `rng` per query in
        query order, so a batch gives the same answers as the same queries one at a time. An
        attempt through a closed door fails, taking the traversal's `failure_duration` (the
        robot's timeout) where it has one, else the attempt's own duration.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        e, t, shape = self._edge_queries(edges, times)
        query_shape = np.broadcast_shapes(e.shape, t.shape)
        uniforms = rng.random((math.prod(query_shape), 2)).reshape(*query_shape, 2)
        success, duration = self.traversal.outcome(e, t, uniforms, self.split_time)
        if self._has_doors(e):
            closed = ~self.doors.open(e, t)
            duration = self._closed_duration(duration, closed)
            success = success & ~closed
        return _shaped(success, shape), _shaped(duration, shape)

    def expected_traversal(self, edges, times) -> tuple[np.ndarray, np.ndarray]:
        """(success probability, mean duration) that `traverse` would give (act part)."""
        e, t, shape = self._edge_queries(edges, times)
        p_success, duration = self.traversal.expected(e, t, self.split_time)
        if self._has_doors(e):
            closed = ~self.doors.open(e, t)
            duration = self._closed_duration(duration, closed)
            p_success = np.where(closed, 0.0, p_success)
        return _shaped(p_success, shape), _shaped(duration, shape)

    def _has_doors(self, edges: np.ndarray) -> bool:
        """True if any of `edges` has a door."""
        return bool((self.doors.of_edge[edges] >= 0).any())

    def _closed_duration(self, durations: np.ndarray, closed: np.ndarray) -> np.ndarray:
        """Durations with the attempts through a closed door set to the failure duration."""
        failure = self.traversal.failure_duration
        return durations if failure is None else np.where(closed, failure, durations)

    def door_open(self, edges, times) -> np.ndarray:
        """True where the edge has no door or its door is open (act part)."""
        e, t, shape = self._edge_queries(edges, times)
        return _shaped(self.doors.open(e, t), shape)

    def people(self, nodes, times) -> np.ndarray:
        """People (count, or presence 0/1) at `nodes` (indices) at `times` (act part)."""
        table = self._people_table()
        n, t = np.broadcast_arrays(check_indices(nodes, len(self.nodes), "nodes"), times)
        t = self._check_act_times(t)
        return table.at(n.ravel(), t.ravel()).astype(np.float64).reshape(n.shape)

    # --- binding and description ------------------------------------------------------------

    def bind_door(
        self, edge, door_series, both_directions: bool = True, max_gap: float | None = None
    ) -> None:
        """Put a recorded door on an edge (and its reverse edge, if `both_directions`).

        `door_series` is a Series-like object with `times` and `values` (0/1, 1 = open), e.g.
        `load_split(...).train`, or a (times, values) pair. Its times are shifted by a whole
        number of weeks onto the world's span, so every state keeps its time of week; bins of
        the world's clock take the latest sample at most `max_gap` seconds older (default 1.5
        sampling intervals) and gaps are filled from the same time of week in other weeks
        (see `chronoenv.core.processes.align_by_weeks`). A door already on the edge is replaced.
        """
        e = self.index_of_edge(edge)
        times, values = _door_arrays(door_series)
        if max_gap is None:
            max_gap = 1.5 * float(np.median(np.diff(times)))
        positive_number(max_gap, "max_gap")
        bound = [e]
        reverse = self.edges[e][::-1]
        if both_directions and reverse in self.edge_index:
            bound.append(self.edge_index[reverse])
        states = align_by_weeks(times, values > 0.5, self.clock, max_gap)
        self.doors = self.doors.with_door(bound, states)

    def describe(self) -> str:
        """A few lines summing up the map, the spans and the processes."""
        learn = act = 0
        for e in range(len(self.edges)):
            learn += self.traversal.samples(e, *self.learn_span)[0].shape[0]
            act += self.traversal.samples(e, *self.act_span)[0].shape[0]
        lines = [
            f"World {self.name!r}: {len(self.nodes)} nodes, {len(self.edges)} edges "
            f"({len(self.door_edges)} with doors)",
            f"  learn {_utc(self.span[0])} .. {_utc(self.split_time)}  "
            f"({(self.split_time - self.span[0]) / 86400:.1f} days)",
            f"  act   {_utc(self.split_time)} .. {_utc(self.span[1])}  "
            f"({(self.span[1] - self.split_time) / 86400:.1f} days)",
            f"  traversal: {self.traversal.kind}, {learn} learn / {act} act attempts",
        ]
        if self.people_table is None:
            lines.append("  people: none")
        else:
            values = self.people_table.values
            lines.append(
                f"  people: {values.shape[0]} nodes every {self.people_table.grid.step:g} s, "
                f"mean {values.mean():.3g}, max {values.max():.3g}"
            )
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"World({self.name!r}, {len(self.nodes)} nodes, {len(self.edges)} edges)"

    # --- checks -----------------------------------------------------------------------------

    def _people_table(self) -> GridTable:
        if self.people_table is None:
            raise ValueError(f"world {self.name!r} has no people process")
        return self.people_table

    def _edge_queries(self, edges, times) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
        """Checked edge indices and act-part times at their own shapes, at least 1-D, which
        broadcast to the queries' shape (also returned): a time is checked, and later binned,
        once however many edges ask it."""
        e = check_indices(edges, len(self.edges), "edges")
        t = np.asarray(times, dtype=np.float64)
        shape = np.broadcast_shapes(e.shape, t.shape)
        if math.prod(shape):  # as broadcast, no query asks a time of an empty side
            self._check_act_times(t)
        return (e, t, shape) if shape else (e.reshape(1), t.reshape(1), shape)

    def _check_act_times(self, times) -> np.ndarray:
        t = np.asarray(times, dtype=np.float64)
        start, end = self.act_span
        outside = ~((t >= start) & (t < end))
        if outside.any():
            raise ValueError(
                f"time {float(t[outside].flat[0])!r} lies outside the act part [{start}, {end}) of "
                f"world {self.name!r}"
            )
        return t


def _shaped(values: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """`values` (the answers to queries of `shape`, or to one query made 1-D) as a
    C-contiguous array of `shape` that the caller owns and may write."""
    if not shape:
        return values.reshape(shape)
    if values.shape == shape and values.flags.c_contiguous and values.flags.owndata:
        return values
    return np.broadcast_to(values, shape).copy()  # a view may be of the world's tables


def checked_timezone(timezone: str) -> str:
    """`timezone` when it names an IANA time zone; ValueError naming it otherwise (the
    predictors' check, worded for a world)."""
    try:
        return predictors_timezone(timezone)
    except ValueError:
        raise ValueError(
            f"timezone {timezone!r} is not an IANA time zone (e.g. 'Europe/London', 'UTC')"
        ) from None


def _checked_task_nodes(task_nodes: TaskNodes | None, graph: nx.DiGraph) -> TaskNodes | None:
    """`task_nodes` when it is None or names nodes of `graph` only (and some of each list);
    ValueError naming the field otherwise."""
    if task_nodes is None:
        return None
    if not isinstance(task_nodes, TaskNodes):
        raise ValueError(f"task_nodes must be a TaskNodes, got {type(task_nodes).__name__}")
    start = task_nodes.start_node
    if start is not None and start not in graph:
        raise ValueError(f"task_nodes.start_node {start!r} is not a node of the graph")
    for field, names in (
        ("goal_nodes", task_nodes.goal_nodes),
        ("terminal_nodes", task_nodes.terminal_nodes),
    ):
        if names is None:
            continue
        if not names:
            raise ValueError(f"task_nodes.{field} is empty: give a node, or None for every node")
        unknown = [name for name in names if name not in graph]
        if unknown:
            raise ValueError(f"task_nodes.{field} holds {unknown[0]!r}, not a node of the graph")
    return task_nodes


def check_indices(values, count: int, name: str) -> np.ndarray:
    """`values` as an integer index array into `count` elements; ValueError naming `name`."""
    arr = np.asarray(values)
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must be integer indices, got dtype {arr.dtype}")
    bad = (arr < 0) | (arr >= count)
    if bad.any():
        raise ValueError(f"{name} holds index {arr[bad].flat[0]}, outside 0..{count - 1}")
    return arr


def _check_covers(grid: TimeGrid, span: tuple[float, float], name: str) -> None:
    if grid.start > span[0] or grid.end < span[1]:
        raise ValueError(
            f"{name} covers [{grid.start}, {grid.end}), not the world's span {list(span)}"
        )


def _door_arrays(door_series) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(door_series, "times") and hasattr(door_series, "values"):
        times, values = door_series.times, door_series.values
    else:
        times, values = door_series
    times = np.asarray(times, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if times.ndim != 1 or times.shape != values.shape or times.shape[0] < 2:
        raise ValueError("door_series needs matching 1-D times and values, at least 2 samples")
    if not (np.isfinite(times).all() and np.isfinite(values).all()):
        raise ValueError("door_series holds a non-finite time or value")
    if (np.diff(times) <= 0).any():
        raise ValueError("door_series times must be strictly increasing")
    if not np.isin(values, (0.0, 1.0)).all():
        raise ValueError("door_series values must be 0 (closed) or 1 (open)")
    return times, values


def _utc(t: float) -> str:
    return datetime.fromtimestamp(t, UTC).strftime("%Y-%m-%d %H:%M")
