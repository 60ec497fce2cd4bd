"""A world on disk: a folder any building (a user's or a built-in one) is written in.

Format 1 (`FORMAT_VERSION`):

- `world.toml`: `format = 1`, `name`, `timezone` (IANA, e.g. "Europe/London"; default "UTC"),
  optional `description`, optional `nominal_speed_m_s` (the robot's speed for edges known
  only by their length; default 0.5) and an optional `[tasks]` table (`World.task_nodes`,
  honoured by the envs): `start_node` (where navigation, the day schedule and person search
  start; default a node drawn per episode), `goal_nodes` (the navigation and day-schedule
  goals) and `terminal_nodes` (where the info terminal may stand), lists of node names
  (default every node).
- `nodes.csv`: `node,x,y`, positions in metres; a name is any non-empty text (spaces,
  underscores, dots; quote it if it holds a comma).
- `edges.csv`: `from,to[,length_m][,oneway]`, one row per corridor, traversable both ways
  unless `oneway` is 1/true. An empty `length_m` (or no such column) is the distance between
  the node positions; `unknown` is a length the map does not know.
- `traversals.csv`: the robot's log `start,from,to,duration_s,success`: `start` in unix
  seconds or ISO 8601 with a UTC offset, `success` 1/0 or true/false, `duration_s` the time
  to arrive for a success and the time lost before giving up for a failure. Out-of-order
  rows are sorted (stably); repeated rows are kept, with a warning that counts them.
- `people.csv` (optional): `time,node,count`, how many people were seen at a node (0: looked
  and saw nobody).
- world.toml may also give `split` (where the learn part ends: unix seconds, or an ISO 8601
  time with an offset, as a TOML datetime or a string; `load_world`'s `split` wins) and
  `failure_timeout_s` (the seconds a failed attempt costs the robot in the truth below).
- The truth (optional; a generator's world, e.g. `export_world("synthetic", ...)`): a
  `[truth]` table in world.toml, `generator` and `generator_version` (what made it),
  `clock_start` (unix s) and `clock_step_s` (its bins), `duration_noise` (the log-sd of a
  success's duration), optional `person` (a person routine the tasks may use, e.g.
  "synthetic") and `node_kinds` (node -> kind, e.g. "lab", as that routine needs), with
  numpy `.npy` arrays (read with `allow_pickle=False`) in `truth/`:
  `success_probability.npy` and `mean_duration.npy` (float64, one row per directed edge in
  the World's order, one column per bin) and, with `doors.csv` (`from,to,door`: the directed
  edges through door row `door`), `doors.npy` (bool, one row per door, 1 = open). Then
  `load_world` builds that world's own truth (a `GriddedTraversal` with `Doors`) over the
  clock's span; the log is the learn part's observations.

`load_world` builds the World the way `recorded_worlds.witham_world` is built: every attempt
of the log replayed on its directed edge, the reverse edge as stand-in. Files are read once,
as bytes; `WorldFolder.fingerprint` is the sha256 of exactly those bytes, so anything keyed on
it describes what was read even if the folder changes afterwards. Nothing is written.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import math
import tomllib
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime
from functools import cached_property, partial
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

from chronoenv.core.processes import Doors, GriddedTraversal, GridTable, align_by_weeks
from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import NOMINAL_SPEED, TaskNodes, World, checked_timezone
from chronoenv.data._files import PathLike, require_dir
from chronoenv.data._parse import read_recorded_bytes
from chronoenv.data.recorded_worlds import recorded_span, replay_world, split_time_in
from chronoenv.data.world_csv import (
    CsvTable,
    Row,
    WorldFolderError,
    first_index,
    flag_cell,
    flag_column,
    node_cell,
    node_column,
    number_cell,
    number_column,
    raise_first,
    read_csv,
    time_cell,
    time_column,
    unknown_node_message,
)

FORMAT_VERSION = 1
WORLD_FILE, NODES_FILE, EDGES_FILE = "world.toml", "nodes.csv", "edges.csv"
TRAVERSALS_FILE, PEOPLE_FILE = "traversals.csv", "people.csv"
NODE_COLUMNS = ("node", "x", "y")
EDGE_COLUMNS, EDGE_OPTIONAL = ("from", "to"), ("length_m", "oneway")
TRAVERSAL_COLUMNS = ("start", "from", "to", "duration_s", "success")
PEOPLE_COLUMNS = ("time", "node", "count")
UNKNOWN_LENGTH = "unknown"
WORLD_KEYS = (
    "format",
    "name",
    "timezone",
    "description",
    "nominal_speed_m_s",
    "split",
    "failure_timeout_s",
    "tasks",
    "truth",
)
TRUTH_KEYS = (
    "generator",
    "generator_version",
    "clock_start",
    "clock_step_s",
    "duration_noise",
    "person",
    "node_kinds",
)
TRUTH_DIR, DOORS_FILE = "truth", "doors.csv"
TRUTH_TABLES = ("success_probability", "mean_duration")
DOOR_TABLE = "doors"  # truth/doors.npy, with doors.csv
# Every file `read_world_folder` may read: a change to any of them is a change of the world.
FOLDER_FILES = (
    *(WORLD_FILE, NODES_FILE, EDGES_FILE, TRAVERSALS_FILE, PEOPLE_FILE, DOORS_FILE),
    *(f"{TRUTH_DIR}/{table}.npy" for table in (*TRUTH_TABLES, DOOR_TABLE)),
)
DOOR_COLUMNS = ("from", "to", "door")
TASK_KEYS = ("start_node", "goal_nodes", "terminal_nodes")
# The World's clock, on which people observations are laid (seconds per bin).
CLOCK_STEP = 60.0
# A people observation stands for its node until 1.5 sampling intervals have passed.
PEOPLE_REACH = 1.5

Edge = tuple[str, str]


class WorldFolderWarning(UserWarning):
    """Something in a world folder was accepted but deserves a look (e.g. repeated rows)."""


def edge_id(start: str, end: str) -> str:
    """The id of the directed edge start -> end in every output: `start--end`."""
    return f"{start}--{end}"


@dataclass(frozen=True)
class Corridor:
    """One row of edges.csv; `length_m` None where the map does not know it."""

    start: str
    end: str
    length_m: float | None
    oneway: bool = False

    @property
    def directed(self) -> list[Edge]:
        forward = (self.start, self.end)
        return [forward] if self.oneway else [forward, (self.end, self.start)]


@dataclass(frozen=True)
class TraversalLog:
    """The robot's attempts, in time order: start (unix s), edge ends, duration (s), success."""

    start: np.ndarray
    origin: tuple[str, ...]
    target: tuple[str, ...]
    duration: np.ndarray
    success: np.ndarray

    def __len__(self) -> int:
        return self.start.shape[0]

    def edge_indices(self, edges: Sequence[Edge]) -> np.ndarray:
        """The index in `edges` of each attempt's edge."""
        index = {edge: i for i, edge in enumerate(edges)}
        pairs = zip(self.origin, self.target, strict=True)
        return np.fromiter(map(index.__getitem__, pairs), np.int64, len(self))

    def of_edges(self, edges: Sequence[Edge]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(times, durations, success) per edge of `edges`, each in time order."""
        rows = self.edge_indices(edges)
        order = np.lexsort((self.start, rows))
        bounds = np.searchsorted(rows[order], np.arange(len(edges) + 1))
        return [
            (self.start[part], self.duration[part], self.success[part])
            for part in (order[a:b] for a, b in itertools.pairwise(bounds))
        ]


@dataclass(frozen=True)
class PeopleLog:
    """Observations of people: time (unix s), node, count."""

    time: np.ndarray
    node: tuple[str, ...]
    count: np.ndarray


@dataclass(frozen=True)
class Truth:
    """The `[truth]` of a folder: a generator's tables on the clock (start, step, the
    tables' columns); `doors` (n_doors, bins) with `door_of_edge` per directed edge (-1: no
    door)."""

    generator: str
    generator_version: int
    clock_start: float
    clock_step: float
    duration_noise: float
    success_probability: np.ndarray
    mean_duration: np.ndarray
    doors: np.ndarray
    door_of_edge: np.ndarray
    person: str | None = None
    node_kinds: dict[str, str] = field(default_factory=dict)

    @property
    def clock(self) -> TimeGrid:
        return TimeGrid(self.clock_start, self.clock_step, self.success_probability.shape[1])


@dataclass(frozen=True)
class WorldParts:
    """What a world folder holds, in memory: what `write_world_folder` writes."""

    name: str
    nodes: dict[str, tuple[float, float]]
    corridors: tuple[Corridor, ...]
    traversals: TraversalLog
    people: PeopleLog | None = None
    timezone: str = "UTC"
    description: str = ""
    nominal_speed: float = NOMINAL_SPEED
    tasks: TaskNodes = field(default_factory=TaskNodes)
    split: float | None = None
    failure_timeout: float | None = None
    truth: Truth | None = None

    @cached_property
    def edges(self) -> list[Edge]:
        """The directed edges in the World's order (networkx's: grouped by start node in
        nodes.csv order, each group in edges.csv order)."""
        return map_edges(self.nodes, self.corridors)


@dataclass(frozen=True)
class WorldFolder:
    """A world folder as read: its parts, the sha256 of the files read and the warnings."""

    path: Path
    parts: WorldParts
    fingerprint: str
    warnings: tuple[str, ...]


def read_world_folder(path: PathLike, allow_empty_log: bool = False) -> WorldFolder:
    """Read and validate the folder `path`; WorldFolderError at the first problem.

    `allow_empty_log` accepts a traversals.csv without attempts (a map still waiting for its
    log, e.g. just imported from Open-RMF); `load_world` needs attempts.
    """
    folder = require_dir(path, "world")
    files = _FolderFiles(folder)
    notes: list[str] = []
    settings_bytes = files.read(WORLD_FILE)
    settings = _read_settings(folder / WORLD_FILE, settings_bytes)
    nodes = _read_nodes(folder / NODES_FILE, files.read(NODES_FILE))
    corridors = _read_edges(folder / EDGES_FILE, files.read(EDGES_FILE), nodes)
    edges = {edge for corridor in corridors for edge in corridor.directed}
    traversals = _read_traversals(
        folder / TRAVERSALS_FILE, files.read(TRAVERSALS_FILE), nodes, edges, notes
    )
    if len(traversals) == 0 and not allow_empty_log:
        raise WorldFolderError(
            folder / TRAVERSALS_FILE,
            "has no attempts: a world needs the robot's log, rows of "
            + ",".join(TRAVERSAL_COLUMNS),
        )
    people_bytes = files.read_optional(PEOPLE_FILE)
    people = None
    if people_bytes is not None:
        people = _read_people(folder / PEOPLE_FILE, people_bytes, nodes, notes)
    tasks = _task_settings(folder / WORLD_FILE, settings_bytes, settings.pop("tasks", {}), nodes)
    truth = None
    if "truth" in settings:
        table = _truth_table(folder / WORLD_FILE, settings_bytes, settings["truth"], nodes)
        truth = _read_truth(files, table, corridors, nodes)
    parts = WorldParts(
        name=settings["name"],
        nodes=nodes,
        corridors=corridors,
        traversals=traversals,
        people=people,
        timezone=settings["timezone"],
        description=settings["description"],
        nominal_speed=settings["nominal_speed_m_s"],
        tasks=tasks,
        split=settings.get("split"),
        failure_timeout=settings.get("failure_timeout_s"),
        truth=truth,
    )
    return WorldFolder(folder, parts, files.digest.hexdigest(), tuple(notes))


def world_fingerprint(path: PathLike) -> str:
    """The sha256 of the files a world folder's reading takes (and that only)."""
    return read_world_folder(path, allow_empty_log=True).fingerprint


def load_world(path: PathLike, split: float | None = None, window: float = 600.0) -> World:
    """The World of the folder `path` (see the module's docstring for the format).

    `split` is where the learn part ends: a fraction of the span in (0, 1) or a unix time
    inside it; None (the default) is world.toml's `split`, else the whole hour nearest the
    median attempt, as for Witham Wharf (with a truth: the middle of its span). A folder
    with a truth gives that truth's World; else every attempt is replayed. The folder's
    warnings are issued as WorldFolderWarning.
    """
    return world_of(read_world_folder(path), split, window)


def world_of(read: WorldFolder, split: float | None = None, window: float = 600.0) -> World:
    """The World of a folder already read (`load_world`'s arguments)."""
    for note in read.warnings:
        warnings.warn(note, WorldFolderWarning, stacklevel=2)
    parts = read.parts
    split = parts.split if split is None else split
    graph = world_graph(parts)
    if parts.truth is not None:
        return _truth_world(read, graph, 0.5 if split is None else split)
    span = recorded_span(parts.traversals.start)
    return replay_world(
        graph,
        parts.traversals.of_edges(list(graph.edges)),
        split,
        window,
        people=_people_on(read, list(graph.nodes), TimeGrid.covering(*span, CLOCK_STEP)),
        **_settings_of(parts),
    )


def _truth_world(read: WorldFolder, graph: nx.DiGraph, split: float) -> World:
    """The World of a folder's truth: its tables and doors, the log as the observations."""
    parts = read.parts
    truth = parts.truth
    assert truth is not None  # load_world's branch
    clock = truth.clock
    log = parts.traversals
    edges = log.edge_indices(list(graph.edges))
    traversal = GriddedTraversal(
        clock,
        truth.success_probability,
        truth.mean_duration,
        (edges, log.start, log.duration, log.success),
        truth.duration_noise,
        parts.failure_timeout,
    )
    return World(
        graph,
        span=(clock.start, clock.end),
        split_time=split_time_in(split, (clock.start, clock.end)),
        traversal=traversal,
        people=_people_on(read, list(graph.nodes), clock),
        doors=Doors(GridTable(clock, truth.doors), truth.door_of_edge),
        resolution=clock.step,
        person=truth.person,
        **_settings_of(parts),
    )


def _settings_of(parts: WorldParts) -> dict[str, Any]:
    """The World arguments world.toml gives: name, speed, time zone, task nodes."""
    return {
        "name": parts.name,
        "nominal_speed": parts.nominal_speed,
        "timezone": parts.timezone,
        "task_nodes": parts.tasks,
    }


def _people_on(read: WorldFolder, nodes: list[str], clock: TimeGrid) -> GridTable | None:
    """The folder's people on `clock` (None without people.csv), with a warning for the
    nodes that hold their last observation."""
    if read.parts.people is None:
        return None
    people, held = people_table(read.path / PEOPLE_FILE, read.parts.people, nodes, clock)
    if held:
        warnings.warn(
            f"{read.path / PEOPLE_FILE}: {len(held)} node(s) hold their last observation "
            f"where no week has one nearby: {', '.join(map(repr, held[:5]))}",
            WorldFolderWarning,
            stacklevel=3,
        )
    return people


def world_graph(parts: WorldParts) -> nx.DiGraph:
    """The map: nodes with `pos` (and `kind` where the truth names it), directed edges with
    `length` (None: unknown)."""
    graph = map_graph(parts.nodes, parts.corridors)
    if parts.truth is not None:
        nx.set_node_attributes(graph, parts.truth.node_kinds, "kind")
    return graph


def map_graph(nodes: dict[str, tuple[float, float]], corridors: Sequence[Corridor]) -> nx.DiGraph:
    """Nodes with `pos` and directed edges with `length`, in the World's order."""
    graph = nx.DiGraph()
    for node, pos in nodes.items():
        graph.add_node(node, pos=pos)
    for corridor in corridors:
        for start, end in corridor.directed:
            graph.add_edge(start, end, length=corridor.length_m)
    return graph


def map_edges(nodes: dict[str, tuple[float, float]], corridors: Sequence[Corridor]) -> list[Edge]:
    """The directed edges of `map_graph(nodes, corridors)` in its order, without building it:
    grouped by start node in `nodes` order, each group in the order first added."""
    ends: dict[str, dict[str, None]] = {node: {} for node in nodes}
    for corridor in corridors:
        for start, end in corridor.directed:
            ends[start].setdefault(end)
    return [(start, end) for start, group in ends.items() for end in group]


def people_table(
    path: Path, people: PeopleLog, nodes: list[str], clock: TimeGrid
) -> tuple[GridTable, list[str]]:
    """(the observations on `clock`, the nodes whose last observation was held).

    Each bin takes the node's latest observation within 1.5 of the log's median sampling
    intervals, else the same time of week in another week (`align_by_weeks`); a node whose
    log leaves some time of week unanswered holds its latest observation (of any age, week
    shifted) instead. A node never observed counts 0 (read_world_folder warns of it).
    """
    times = np.unique(people.time)
    if times.shape[0] < 2:
        raise WorldFolderError(path, "needs observations at two times at least")
    reach = PEOPLE_REACH * float(np.median(np.diff(times)))
    row_of = {node: row for row, node in enumerate(nodes)}
    row_of_observation = np.fromiter(map(row_of.__getitem__, people.node), np.int64)
    order = np.lexsort((people.time, row_of_observation))
    bounds = np.searchsorted(row_of_observation[order], np.arange(len(nodes) + 1))
    values = np.zeros((len(nodes), clock.count))
    held: list[str] = []
    for row, node in enumerate(nodes):
        seen = order[bounds[row] : bounds[row + 1]]
        if not seen.size:
            continue
        times, counts = people.time[seen], people.count[seen]
        try:
            values[row] = align_by_weeks(times, counts, clock, reach)
        except ValueError:
            values[row] = align_by_weeks(times, counts, clock, math.inf)
            held.append(node)
    return GridTable(clock, values), held


class _FolderFiles:
    """Reads a folder's files once each, as bytes, hashing name and content of each."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.digest = hashlib.sha256(f"world-folder {FORMAT_VERSION}\n".encode())

    def read_optional(self, name: str) -> bytes | None:
        """The file's bytes, or None when it does not exist."""
        if not (self.folder / name).exists():
            self.digest.update(f"{name} absent\n".encode())
            return None
        return self.read(name)

    def array(self, name: str, dtype: type) -> np.ndarray:
        """The .npy file `name` (no pickle) as an array of `dtype` (that exact type)."""
        try:
            array = np.load(io.BytesIO(self.read(name)), allow_pickle=False)
        except ValueError as error:
            raise WorldFolderError(self.folder / name, f"is not a .npy array ({error})") from None
        if array.dtype != dtype:
            raise WorldFolderError(
                self.folder / name, f"expected {np.dtype(dtype)} values, got {array.dtype}"
            )
        return array

    def read(self, name: str) -> bytes:
        path = self.folder / name
        if not path.is_file():
            raise WorldFolderError(path, "is missing: a world folder needs this regular file")
        data = read_recorded_bytes(path)
        self.digest.update(f"{name} {len(data)}\n".encode())
        self.digest.update(data)
        return data


def _read_settings(path: Path, data: bytes) -> dict:
    try:
        settings = tomllib.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise WorldFolderError(path, f"is not valid TOML: {error}") from None
    for key in settings:
        if key not in WORLD_KEYS:
            raise _key_error(
                path, data, key, f"unknown key {key!r}; valid: {', '.join(WORLD_KEYS)}"
            )
    if settings.get("format") != FORMAT_VERSION:
        raise _key_error(
            path,
            data,
            "format",
            f"expected format = {FORMAT_VERSION}, got {settings.get('format')!r}",
        )
    settings.setdefault("name", path.parent.name)
    settings.setdefault("timezone", "UTC")
    settings.setdefault("description", "")
    settings.setdefault("nominal_speed_m_s", NOMINAL_SPEED)
    for key in ("name", "timezone", "description"):
        if not isinstance(settings[key], str):
            raise _key_error(path, data, key, f"{key} must be a string")
    speed = settings["nominal_speed_m_s"]
    if not _positive(speed):
        raise _key_error(path, data, "nominal_speed_m_s", "must be a positive number (m/s)")
    try:
        checked_timezone(settings["timezone"])
    except ValueError as error:
        raise _key_error(path, data, "timezone", str(error)) from None
    if "split" in settings:
        settings["split"] = _split_time(path, data, settings["split"])
    timeout = settings.get("failure_timeout_s")
    if timeout is not None and not _positive(timeout):
        raise _key_error(path, data, "failure_timeout_s", "must be a positive number (s)")
    return settings


def _finite(value: object) -> bool:
    """A finite int or float (not a bool); TOML's arbitrary-size integers beyond a float's
    range are not."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _positive(value: object) -> bool:
    return _finite(value) and value > 0  # type: ignore[operator]


def _split_time(path: Path, data: bytes, value: object) -> float:
    """`split` as unix seconds: a number, or an ISO 8601 time with an offset."""
    moment = value
    if isinstance(value, str):
        try:
            moment = datetime.fromisoformat(value)
        except ValueError:
            moment = None
    if isinstance(moment, datetime) and moment.tzinfo is not None:
        return moment.timestamp()
    if _finite(value):
        return float(value)  # type: ignore[arg-type]
    raise _key_error(
        path,
        data,
        "split",
        f"expected unix seconds or an ISO 8601 time with an offset, got {value!r}",
    )


def _truth_table(path: Path, data: bytes, truth: object, nodes) -> dict:
    """The `[truth]` table, its keys and their types checked."""
    if not isinstance(truth, dict):
        raise WorldFolderError(path, "truth must be a table ([truth])")
    for key in truth:
        if key not in TRUTH_KEYS:
            raise _key_error(
                path, data, key, f"unknown key {key!r}; valid: {', '.join(TRUTH_KEYS)}"
            )
    for key in TRUTH_KEYS[:5]:
        if key not in truth:
            raise WorldFolderError(path, f"[truth] needs {key}: give {', '.join(TRUTH_KEYS[:5])}")
    if not isinstance(truth["generator"], str) or not isinstance(truth["generator_version"], int):
        raise _key_error(
            path, data, "generator", "generator must be a string, generator_version an integer"
        )
    for key in ("clock_step_s", "duration_noise"):
        if not _positive(truth[key]):
            raise _key_error(path, data, key, f"{key} must be a positive number")
    if not _finite(truth["clock_start"]):
        raise _key_error(path, data, "clock_start", "clock_start must be unix seconds")
    kinds = truth.get("node_kinds", {})
    if not isinstance(kinds, dict) or not all(isinstance(k, str) for k in kinds.values()):
        raise _key_error(path, data, "node_kinds", "node_kinds must map node names to kinds")
    for name in kinds:
        if name not in nodes:
            raise _key_error(path, data, "node_kinds", unknown_node_message(name, nodes))
    return truth


def _read_truth(files: _FolderFiles, truth: dict, corridors, nodes) -> Truth:
    """The truth tables of `truth/` and the door of each directed edge (doors.csv)."""
    edges = map_edges(nodes, corridors)
    tables = [files.array(f"{TRUTH_DIR}/{name}.npy", np.float64) for name in TRUTH_TABLES]
    bins = tables[0].shape[1] if tables[0].ndim == 2 else -1
    for name, table in zip(TRUTH_TABLES, tables, strict=True):
        if table.shape != (len(edges), bins) or not np.isfinite(table).all():
            raise WorldFolderError(
                files.folder / TRUTH_DIR / f"{name}.npy",
                f"expected finite values of shape ({len(edges)} edges, {max(bins, 1)} bins), "
                f"got shape {table.shape}",
            )
    doors, door_of_edge = np.zeros((0, bins), dtype=bool), np.full(len(edges), -1)
    door_bytes = files.read_optional(DOORS_FILE)
    if door_bytes is not None:
        door_of_edge = _read_doors(files.folder / DOORS_FILE, door_bytes, nodes, edges)
        doors = files.array(f"{TRUTH_DIR}/{DOOR_TABLE}.npy", np.bool_)
        if doors.shape != (int(door_of_edge.max()) + 1, bins):
            raise WorldFolderError(
                files.folder / TRUTH_DIR / f"{DOOR_TABLE}.npy",
                f"expected shape ({int(door_of_edge.max()) + 1} doors, {bins} bins), got "
                f"{doors.shape}",
            )
    return Truth(
        generator=truth["generator"],
        generator_version=truth["generator_version"],
        clock_start=float(truth["clock_start"]),
        clock_step=float(truth["clock_step_s"]),
        duration_noise=float(truth["duration_noise"]),
        success_probability=tables[0],
        mean_duration=tables[1],
        doors=doors,
        door_of_edge=door_of_edge,
        person=truth.get("person"),
        node_kinds=dict(truth.get("node_kinds", {})),
    )


def _read_doors(path: Path, data: bytes, nodes, edges: list[Edge]) -> np.ndarray:
    """The door row of each directed edge (-1: none) from doors.csv."""
    table = read_csv(path, data, DOOR_COLUMNS)
    door_of_edge = np.full(len(edges), -1)
    position = {edge: i for i, edge in enumerate(edges)}
    for row in table.rows:
        edge = (node_cell(table, row, "from", nodes), node_cell(table, row, "to", nodes))
        if edge not in position:
            _no_edge(table, row)
        door = number_cell(table, row, "door", minimum=0.0)
        if door != int(door):
            raise table.error(row, "door", f"expected a door number, got {row.cells['door']!r}")
        door_of_edge[position[edge]] = int(door)
    return door_of_edge


def _key_error(path: Path, data: bytes, key: str, problem: str) -> WorldFolderError:
    """An error at the line where `key` is set (if it is)."""
    for number, line in enumerate(data.decode("utf-8").splitlines(), start=1):
        if line.strip().split("=")[0].strip() == key:
            return WorldFolderError(path, problem, number, line.index(key) + 1)
    return WorldFolderError(path, problem)


def _task_settings(
    path: Path, data: bytes, tasks: object, nodes: dict[str, tuple[float, float]]
) -> TaskNodes:
    if not isinstance(tasks, dict):
        raise WorldFolderError(path, "tasks must be a table ([tasks])")
    for key, value in tasks.items():
        if key not in TASK_KEYS:
            raise _key_error(path, data, key, f"unknown key {key!r}; valid: {', '.join(TASK_KEYS)}")
        names = [value] if key == "start_node" else value
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise _key_error(path, data, key, f"{key} must be a node name or a list of them")
        if not names:
            raise _key_error(path, data, key, f"{key} is empty: list a node, or leave it out")
        for name in names:
            if name not in nodes:
                raise _key_error(path, data, key, f"{key}: {unknown_node_message(name, nodes)}")
    goals, terminals = tasks.get("goal_nodes"), tasks.get("terminal_nodes")
    return TaskNodes(
        start_node=tasks.get("start_node"),
        goal_nodes=None if goals is None else tuple(goals),
        terminal_nodes=None if terminals is None else tuple(terminals),
    )


def _read_nodes(path: Path, data: bytes) -> dict[str, tuple[float, float]]:
    table = read_csv(path, data, NODE_COLUMNS)
    nodes: dict[str, tuple[float, float]] = {}
    lines: dict[str, int] = {}
    for row in table.rows:
        name = row.cells["node"]
        if not name:
            raise table.error(row, "node", "expected a node name, got an empty cell")
        if name in nodes:
            raise table.error(row, "node", f"node {name!r} is already on line {lines[name]}")
        nodes[name] = (number_cell(table, row, "x"), number_cell(table, row, "y"))
        lines[name] = row.line
    if not nodes:
        raise WorldFolderError(path, "has no nodes")
    return nodes


def _read_edges(
    path: Path, data: bytes, nodes: dict[str, tuple[float, float]]
) -> tuple[Corridor, ...]:
    table = read_csv(path, data, EDGE_COLUMNS, EDGE_OPTIONAL)
    corridors = []
    line_of: dict[Edge, int] = {}
    for row in table.rows:
        corridor = _corridor(table, row, nodes)
        for edge in corridor.directed:
            if edge in line_of:
                raise table.error(
                    row, "to", f"the edge {edge_id(*edge)} is already on line {line_of[edge]}"
                )
            line_of[edge] = row.line
        corridors.append(corridor)
    if not corridors:
        raise WorldFolderError(path, "has no edges")
    _check_connected(path, nodes, corridors)
    return tuple(corridors)


def _corridor(table: CsvTable, row, nodes: dict[str, tuple[float, float]]) -> Corridor:
    start = node_cell(table, row, "from", nodes)
    end = node_cell(table, row, "to", nodes)
    if start == end:
        raise table.error(row, "to", f"an edge must join two nodes, got {start!r} twice")
    length_cell = row.cells.get("length_m", "")
    length: float | None
    if length_cell == UNKNOWN_LENGTH:
        length = None
    elif length_cell:
        length = number_cell(table, row, "length_m")
        if length <= 0:
            raise table.error(row, "length_m", f"expected a positive length, got {length_cell!r}")
    else:
        length = math.dist(nodes[start], nodes[end])
        if length == 0:
            raise table.error(row, "from", f"{start!r} and {end!r} share a position: give length_m")
    oneway = table.has("oneway") and bool(row.cells["oneway"]) and flag_cell(table, row, "oneway")
    return Corridor(start, end, length, oneway)


def _check_connected(path: Path, nodes, corridors: list[Corridor]) -> None:
    graph = nx.Graph()
    graph.add_nodes_from(nodes)
    graph.add_edges_from((c.start, c.end) for c in corridors)
    if nx.is_connected(graph):
        return
    parts = sorted(nx.connected_components(graph), key=len, reverse=True)
    shown = "; ".join(
        "{" + ", ".join(sorted(part)[:5]) + (", ..." if len(part) > 5 else "") + "}"
        for part in parts[:4]
    )
    raise WorldFolderError(
        path,
        f"the map falls apart into {len(parts)} components: {shown}. Join them with edges "
        "(or remove the unreachable nodes from nodes.csv)",
    )


def _read_traversals(
    path: Path, data: bytes, nodes, edges: set[Edge], notes: list[str]
) -> TraversalLog:
    table = read_csv(path, data, TRAVERSAL_COLUMNS)
    names = list(nodes)
    index = {name: i for i, name in enumerate(names)}
    origin, target = node_column(table, "from", index), node_column(table, "to", index)
    known = (origin.values >= 0) & (target.values >= 0)
    codes = origin.values * len(names) + target.values
    allowed = np.array([index[a] * len(names) + index[b] for a, b in edges], dtype=np.int64)
    start = time_column(table, "start")
    duration = number_column(table, "duration_s", minimum=0.0)
    success = flag_column(table, "success")
    raise_first(
        table,
        [
            (origin.first_bad, lambda row: node_cell(table, row, "from", nodes)),
            (target.first_bad, lambda row: node_cell(table, row, "to", nodes)),
            (first_index(known & ~np.isin(codes, allowed)), partial(_no_edge, table)),
            (start.first_bad, lambda row: time_cell(table, row, "start")),
            (duration.first_bad, lambda row: number_cell(table, row, "duration_s", 0.0)),
            (success.first_bad, lambda row: flag_cell(table, row, "success")),
        ],
    )
    order = _sorted_order(path, start.values, notes)
    _note_repeats(path, [start.values, duration.values, success.values, codes], notes)
    return TraversalLog(
        start.values[order],
        tuple(names[i] for i in origin.values[order].tolist()),
        tuple(names[i] for i in target.values[order].tolist()),
        duration.values[order],
        success.values[order],
    )


def _no_edge(table: CsvTable, row: Row) -> None:
    start, end = row.cells["from"], row.cells["to"]
    raise table.error(row, "to", f"no edge from {start!r} to {end!r} in edges.csv")


def _read_people(path: Path, data: bytes, nodes, notes: list[str]) -> PeopleLog:
    table = read_csv(path, data, PEOPLE_COLUMNS)
    names = list(nodes)
    node = node_column(table, "node", {name: i for i, name in enumerate(names)})
    times = time_column(table, "time")
    counts = number_column(table, "count", minimum=0.0)
    first_of = _first_of_key(times.values, node.values)
    conflict = first_index(counts.values != counts.values[first_of])
    raise_first(
        table,
        [
            (node.first_bad, lambda row: node_cell(table, row, "node", nodes)),
            (times.first_bad, lambda row: time_cell(table, row, "time")),
            (counts.first_bad, lambda row: number_cell(table, row, "count", 0.0)),
            (
                conflict,
                lambda row: _count_conflict(table, row, table.row(int(first_of[conflict]))),
            ),
        ],
    )
    if len(table) == 0:
        raise WorldFolderError(path, "has no observations (remove the file if there are none)")
    order = _sorted_order(path, times.values, notes)
    _note_repeats(path, [times.values, counts.values, node.values], notes)
    seen = np.bincount(node.values, minlength=len(names))
    unseen = [name for name, count in zip(names, seen.tolist(), strict=True) if not count]
    if unseen:
        notes.append(
            f"{path}: {len(unseen)} node(s) never observed, counted as 0 people: "
            + ", ".join(repr(node) for node in unseen[:5])
            + (", ..." if len(unseen) > 5 else "")
        )
    return PeopleLog(
        times.values[order],
        tuple(names[i] for i in node.values[order].tolist()),
        counts.values[order],
    )


def _first_of_key(times: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """For each row, the first row (in file order) of the same (time, node)."""
    n = times.shape[0]
    order = np.lexsort((np.arange(n), nodes, times))
    key_t, key_n = times[order], nodes[order]
    starts = np.ones(n, dtype=bool)
    starts[1:] = (key_t[1:] != key_t[:-1]) | (key_n[1:] != key_n[:-1])
    first_of = np.empty(n, dtype=np.int64)
    first_of[order] = order[np.maximum.accumulate(np.where(starts, np.arange(n), 0))]
    return first_of


def _count_conflict(table: CsvTable, row: Row, first: Row) -> None:
    raise table.error(
        row,
        "count",
        f"node {row.cells['node']!r} has count {float(first.cells['count']):g} at this time "
        f"on line {first.line}",
    )


def _sorted_order(path: Path, times: np.ndarray, notes: list[str]) -> np.ndarray:
    """The stable time order of the rows, with a note when the file was not in it."""
    late = int((np.diff(times) < 0).sum())
    if late:
        notes.append(f"{path}: {late} row(s) earlier than the row before them; sorted by time")
    return np.argsort(times, kind="stable")


def _note_repeats(path: Path, columns: list[np.ndarray], notes: list[str]) -> None:
    """A note counting the rows equal in every column to an earlier row."""
    if not columns[0].size:
        return
    order = np.lexsort(columns)
    same = np.ones(order.shape[0] - 1, dtype=bool)
    for column in columns:
        ordered = column[order]
        same &= ordered[1:] == ordered[:-1]
    repeats = int(same.sum())
    if repeats:
        notes.append(f"{path}: {repeats} row(s) repeat an earlier row exactly; kept")
