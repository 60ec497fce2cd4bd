"""Worlds built from the recorded datasets (see /work/shared/datasets/README.md).

Every builder takes `root`, the directory holding the dataset folders (default `data_dir()`:
CHRONOENV_DATA, else ../shared/datasets), and `split`: a fraction of the recorded span in
(0, 1), or a unix time inside it, where the learn part ends and the act part begins.

- `witham_world`: the Witham Wharf office map (`witham_wharf_edges`), every recorded attempt
  replayed by the no-attempt rule of `chronoenv.core.processes.RecordedTraversal`; an edge the
  robot never tried replays its reverse edge (the same doorway or corridor the other way),
  and an edge without either takes the map's pooled success rate.
- `witham_office_world`: the Witham Wharf map of `witham_world` with the office's people of
  `activity_witham` on its nodes (`WITHAM_PLACE_NODES`), for the tasks that read people.
- `aruba_world`, `witham_activity_world`: one person's place per minute (`activity_aruba`,
  `activity_witham`); `brayford_world`: presence at 8 places per 10 minutes
  (`brayford_presence`). These files have no absolute time: minute 0 is put at `origin`,
  by default a Monday 00:00 UTC (2024-01-01), so that times of week are meaningful. There is
  no map in them: the places stand on a circle of radius 10 m, every pair joined both ways,
  and a robot crosses any edge in its length / 0.5 m/s, always successfully.
- `pedestrians_world`: detections per minute in the four areas of a T-junction
  (`lincoln_pedestrians`): the junction and its west, east and north arms, joined as a star.
  Minutes of the recording without a detection count 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import networkx as nx
import numpy as np

from chronoenv.core.processes import GridTable, NominalTraversal, RecordedTraversal
from chronoenv.core.timegrid import HOUR, MONDAY_ORIGIN, WEEK, TimeGrid, seconds_of_week
from chronoenv.core.world import NOMINAL_SPEED, TaskNodes, World
from chronoenv.data import (
    Presence,
    load_brayford,
    load_edge_logs,
    load_minute_presence,
    load_pedestrians,
)
from chronoenv.data import data_dir as find_data_dir

# The edge of `witham_velocity`, 3 m long: its median successful duration calibrates the
# robot's speed, and every edge's length is estimated as its median successful duration
# times that speed.
WITHAM_KNOWN_EDGE = ("LabDoor1", "LabDoor2")
WITHAM_KNOWN_LENGTH = 3.0
PLACE_CIRCLE_RADIUS = 10.0

# Areas of the Lincoln T-junction, in the sensor's metres: the north arm is y >= 1.5; below
# it the junction spans -1 <= x < 3, the west arm lies left of it and the east arm right.
NORTH_ARM_MIN_Y = 1.5
JUNCTION_X = (-1.0, 3.0)
PEDESTRIAN_AREAS = ("Junction", "WestArm", "EastArm", "NorthArm")

# Where the places of `activity_witham` stand on the Witham Wharf map, matched by name and
# role (the recordings give no coordinates): the kitchenette at the Kitchen node, the resting
# area at the Sofas, the workplaces at the lab desk and in the aisles, the entrances at the
# ground floor's centre and the ramp below it, the bathrooms at the way point between them.
# "Outside" is off the map: the person is on no node.
WITHAM_PLACE_NODES = {
    "Kitchenette": "Kitchen",
    "Resting_Area": "Sofas",
    "Student_Workplaces": "LabDesk",
    "Postdocs_Workplaces": "Aisle1",
    "Main_Entrance": "GroundCentral",
    "Entrance_Hall": "Ramp2",
    "Bathrooms": "WayPoint4",
}
WEEK_MINUTES = WEEK // 60

__all__ = [
    "WITHAM_PLACE_NODES",
    "aruba_world",
    "brayford_world",
    "pedestrians_world",
    "recorded_span",
    "replay_world",
    "witham_activity_world",
    "witham_office_world",
    "witham_world",
]


def witham_world(
    root: str | Path | None = None, split: float | None = None, window: float = 600.0
) -> World:
    """The Witham Wharf map: 18 nodes, 62 directed edges, 30,625 replayed attempts.

    The span runs from the hour of the first attempt to the hour after the last. The robot
    hardly moved in weeks 3-4 and most attempts come late, so the default `split` (None) is
    the whole hour nearest the median attempt time: half the attempts in each part. Edge
    `length` is the median successful duration times the speed calibrated on the 3 m edge
    LabDoor1 -> LabDoor2 (None for an edge without a success); node positions for drawing
    are a Kamada-Kawai layout of those lengths. `window` is the no-attempt rule's reach; every
    edge's stand-in is its reverse edge.
    """
    logs = load_edge_logs(find_data_dir(root) / "witham_wharf_edges")
    edges = logs.edges
    attempts = [logs.attempts[e] for e in edges]
    known = logs.attempts.get(WITHAM_KNOWN_EDGE)
    speed = NOMINAL_SPEED
    if known is not None and known.success.any():
        speed = WITHAM_KNOWN_LENGTH / float(np.median(known.durations[known.success]))
    graph = nx.DiGraph()
    graph.add_nodes_from(logs.nodes)
    for (u, v), a in zip(edges, attempts, strict=True):
        length = float(np.median(a.durations[a.success])) * speed if a.success.any() else None
        graph.add_edge(u, v, length=length)
    _layout(graph)
    return replay_world(
        graph,
        [(a.times, a.durations, a.success) for a in attempts],
        split,
        window,
        name="witham_wharf",
        nominal_speed=speed,
    )


def recorded_span(times: np.ndarray) -> tuple[float, float]:
    """From the hour of the first attempt to the hour after the last (unix seconds)."""
    return math.floor(times.min() / HOUR) * HOUR, (math.floor(times.max() / HOUR) + 1) * HOUR


def replay_world(
    graph: nx.DiGraph,
    attempts: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
    split: float | None = None,
    window: float = 600.0,
    *,
    name: str,
    nominal_speed: float = NOMINAL_SPEED,
    people: GridTable | None = None,
    timezone: str = "UTC",
    task_nodes: TaskNodes | None = None,
) -> World:
    """A World replaying recorded (times, durations, success) attempts, one per graph edge.

    The span is `recorded_span` of all attempts; the default `split` (None) is the whole hour
    nearest the median attempt time (the middle of the span if that hour is one of its ends);
    each edge's stand-in is its reverse edge, and `window`
    is the no-attempt rule's reach (`RecordedTraversal`). `people` must be on the clock
    `TimeGrid.covering(*recorded_span(...), 60)`; `task_nodes` is the World's.
    """
    edges = list(graph.edges)
    times = np.concatenate([a[0] for a in attempts])
    span = recorded_span(times)
    index = {edge: i for i, edge in enumerate(edges)}
    reverse = [index.get((v, u), -1) for u, v in edges]
    traversal = RecordedTraversal(attempts, window, stand_in=reverse, timezone=timezone)
    if split is None:
        split = round(float(np.median(times)) / HOUR) * HOUR
        if not span[0] < split < span[1]:  # a log of a few hours: its hour is the span's edge
            split = (span[0] + span[1]) / 2
    return World(
        graph,
        span,
        split_time_in(split, span),
        traversal,
        people=people,
        name=name,
        nominal_speed=nominal_speed,
        timezone=timezone,
        task_nodes=task_nodes,
    )


def witham_office_world(
    root: str | Path | None = None, split: float | None = None, window: float = 600.0
) -> World:
    """`witham_world(root, split, window)` with the person of `activity_witham` on its map.

    The presence log has 14 days and no absolute time (its minute 0 is a Monday 00:00), the
    edge logs two months: every minute of the map's span takes the place the log has at the
    same minute of the week, from its first week in the learn part and from its second week
    in the act part, so what the act part shows is never what the learn part saw. A place
    stands at its node of `WITHAM_PLACE_NODES` (presence 1 there, 0 elsewhere; "Outside" is
    on no node).
    """
    world = witham_world(root, split, window)
    presence = load_minute_presence(find_data_dir(root) / "activity_witham")
    if presence.location is None or presence.location.shape[0] < 2 * WEEK_MINUTES:
        raise ValueError("activity_witham must hold a place per minute over two weeks")
    unknown = sorted(set(WITHAM_PLACE_NODES) - set(presence.places))
    if unknown:
        raise ValueError(f"activity_witham has no place {unknown[0]!r} to put on the map")
    clock = world.clock
    minute_of_week = (seconds_of_week(clock.times) // 60).astype(np.int64)
    week = np.where(clock.times < world.split_time, 0, 1)
    place = presence.location[week * WEEK_MINUTES + minute_of_week]
    people = np.zeros((len(world.nodes), clock.count))
    for name, node in WITHAM_PLACE_NODES.items():
        people[world.node_index[node]] = place == presence.places.index(name)
    return World(
        world.graph,
        world.span,
        world.split_time,
        world.traversal,
        people=GridTable(clock, people),
        doors=world.doors,
        name="witham_wharf_office",
        nominal_speed=world.nominal_speed,
        resolution=clock.step,
        timezone=world.timezone,
    )


def aruba_world(
    root: str | Path | None = None, split: float = 0.5, origin: float = MONDAY_ORIGIN
) -> World:
    """A person's place per minute in the CASAS Aruba home over 12 weeks (presence 0/1)."""
    return _recorded_presence_world("aruba", root, split, origin)


def witham_activity_world(
    root: str | Path | None = None, split: float = 0.5, origin: float = MONDAY_ORIGIN
) -> World:
    """A person's place per minute at the Witham Wharf office over 14 days (presence 0/1)."""
    return _recorded_presence_world("witham_activity", root, split, origin)


def brayford_world(
    root: str | Path | None = None, split: float = 0.5, origin: float = MONDAY_ORIGIN
) -> World:
    """Presence of people at 8 office places every 10 minutes over one week (0/1)."""
    return _recorded_presence_world("brayford", root, split, origin)


# Each recorded presence world by name: its dataset and that dataset's loader.
_PRESENCE_DATASETS = {
    "aruba": ("activity_aruba", load_minute_presence),
    "witham_activity": ("activity_witham", load_minute_presence),
    "brayford": ("brayford_presence", load_brayford),
}


def _recorded_presence_world(name: str, root, split: float, origin: float) -> World:
    dataset, load = _PRESENCE_DATASETS[name]
    return _presence_world(load(find_data_dir(root) / dataset, origin=origin), split, name)


def pedestrians_world(
    root: str | Path | None = None, split: float = 0.5, step: float = 60.0
) -> World:
    """Detections per `step` seconds in the four areas of the Lincoln T-junction.

    The span is the file's header time range (two days, so the default split is midnight
    between them); positions are the areas' mean detection positions.
    """
    detections = load_pedestrians(find_data_dir(root) / "lincoln_pedestrians")
    t_min, t_max = detections.time_range
    # The header's range is inclusive: a detection at t_max needs one bin more.
    grid = TimeGrid.covering(t_min, t_max + step * (detections.times.max() >= t_max), step)
    area = _pedestrian_area(detections.positions)
    counts = np.zeros((len(PEDESTRIAN_AREAS), grid.count))
    np.add.at(counts, (area, grid.index(detections.times)), 1.0)
    graph = nx.DiGraph()
    for i, name in enumerate(PEDESTRIAN_AREAS):
        inside = detections.positions[area == i]
        if inside.shape[0] == 0:
            raise ValueError(f"lincoln_pedestrians has no detection in the {name} area")
        graph.add_node(name, pos=tuple(float(c) for c in inside.mean(axis=0)))
    hub = PEDESTRIAN_AREAS[0]
    for arm in PEDESTRIAN_AREAS[1:]:
        _add_both_ways(graph, hub, arm)
    return _people_world(graph, grid, counts, split, "lincoln_pedestrians")


def _pedestrian_area(positions: np.ndarray) -> np.ndarray:
    """Index into PEDESTRIAN_AREAS of each (x, y)."""
    x, y = positions[:, 0], positions[:, 1]
    area = np.where(x < JUNCTION_X[0], 1, np.where(x >= JUNCTION_X[1], 2, 0))
    return np.where(y >= NORTH_ARM_MIN_Y, 3, area)


def _presence_world(presence: Presence, split: float, name: str) -> World:
    graph = nx.DiGraph()
    angles = 2 * np.pi * np.arange(len(presence.places)) / len(presence.places)
    for place, angle in zip(presence.places, angles, strict=True):
        graph.add_node(
            place,
            pos=(PLACE_CIRCLE_RADIUS * math.cos(angle), PLACE_CIRCLE_RADIUS * math.sin(angle)),
        )
    for i, a in enumerate(presence.places):
        for b in presence.places[i + 1 :]:
            _add_both_ways(graph, a, b)
    grid = TimeGrid(float(presence.times[0]), presence.step, presence.times.shape[0])
    return _people_world(graph, grid, presence.presence.T.astype(np.float64), split, name)


def _people_world(
    graph: nx.DiGraph, grid: TimeGrid, people: np.ndarray, split: float, name: str
) -> World:
    """The World of `people` (a row per node of `graph`) over `grid`, its span, whose edges
    are traversed at the nominal speed."""
    span = (grid.start, grid.end)
    return World(
        graph,
        span,
        split_time_in(split, span),
        _nominal_traversal(graph),
        people=GridTable(grid, people),
        name=name,
    )


def _add_both_ways(graph: nx.DiGraph, a, b) -> None:
    length = math.dist(graph.nodes[a]["pos"], graph.nodes[b]["pos"])
    graph.add_edge(a, b, length=length)
    graph.add_edge(b, a, length=length)


def _nominal_traversal(graph: nx.DiGraph) -> NominalTraversal:
    return NominalTraversal([length / NOMINAL_SPEED for _, _, length in graph.edges(data="length")])


def _layout(graph: nx.DiGraph) -> None:
    """Kamada-Kawai positions (deterministic) from the known lengths (1 m where unknown)."""
    undirected = nx.Graph()
    undirected.add_nodes_from(graph)
    for u, v, length in graph.edges(data="length"):
        undirected.add_edge(u, v, distance=length if length is not None else 1.0)
    positions = nx.kamada_kawai_layout(undirected, weight="distance")
    nx.set_node_attributes(
        graph, {n: (float(p[0]), float(p[1])) for n, p in positions.items()}, "pos"
    )


def split_time_in(split: float, span: Sequence[float]) -> float:
    """A fraction of the span in (0, 1), or a unix time inside it."""
    start, end = span
    if not math.isfinite(split):
        raise ValueError(f"split must be a fraction in (0, 1) or a unix time, got {split!r}")
    if 0 < split < 1:
        return start + split * (end - start)
    if start < split < end:
        return float(split)
    raise ValueError(
        f"split {split!r} is neither a fraction in (0, 1) nor a time inside the recorded span "
        f"({start}, {end})"
    )
