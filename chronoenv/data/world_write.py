"""Writing world folders (format of `chronoenv.data.world_folder`), and the built-in worlds
exported in it.

A folder is written whole into a temporary folder beside `out` and renamed into place, so a
reader (or a crash) sees no folder, the old one or the new one, never a half-written one.
Numbers are written with `repr`, so reading them back gives the same float64 values.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from chronoenv.core.processes import GriddedTraversal
from chronoenv.core.world import World
from chronoenv.data._files import PathLike
from chronoenv.data.recorded_worlds import witham_world
from chronoenv.data.synthetic import GENERATOR_VERSION, SYNTHETIC_PERSON, default_world
from chronoenv.data.world_folder import (
    DOOR_COLUMNS,
    DOOR_TABLE,
    DOORS_FILE,
    EDGES_FILE,
    FORMAT_VERSION,
    NODES_FILE,
    PEOPLE_FILE,
    TRAVERSAL_COLUMNS,
    TRAVERSALS_FILE,
    TRUTH_DIR,
    UNKNOWN_LENGTH,
    WORLD_FILE,
    Corridor,
    PeopleLog,
    TraversalLog,
    Truth,
    WorldParts,
)
from chronoenv.utils.atomic import write_bytes, write_text

# Time zones of the built-in worlds: Witham Wharf is in Lincoln (UK).
WITHAM_TIMEZONE = "Europe/London"
EXPORTABLE = ("synthetic", "witham")


def write_world_folder(world: World | WorldParts, out: PathLike, overwrite: bool = False) -> Path:
    """Write `world` (a World, or the parts of a folder) as the world folder `out`.

    A World gives its map, lengths, every recorded attempt of its traversal process (doors
    applied: an attempt through a closed door is a failure) and its people table, one row
    per node and bin. An existing `out` is replaced only with `overwrite`.
    """
    parts = world if isinstance(world, WorldParts) else parts_of_world(world)
    target = Path(out).expanduser()
    if target.exists() and not overwrite:
        raise FileExistsError(f"{target} exists; pass overwrite=True to replace it")
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        staging.chmod(0o777 & ~_umask())  # mkdtemp's 0700 would hide the folder from others
        for name, text in folder_texts(parts).items():
            write_text(staging / name, text)
        if parts.truth is not None:
            _write_truth_arrays(parts.truth, staging / TRUTH_DIR)
        _move_into_place(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return target


def _write_truth_arrays(truth: Truth, folder: Path) -> None:
    folder.mkdir()
    arrays = {
        "success_probability": truth.success_probability,
        "mean_duration": truth.mean_duration,
    }
    if truth.doors.shape[0]:
        arrays[DOOR_TABLE] = truth.doors
    for name, array in arrays.items():
        buffer = io.BytesIO()
        np.save(buffer, array, allow_pickle=False)
        write_bytes(folder / f"{name}.npy", buffer.getvalue())


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _move_into_place(staging: Path, target: Path) -> None:
    if not target.exists():
        staging.rename(target)
        return
    retired = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
    target.rename(retired / target.name)
    staging.rename(target)
    shutil.rmtree(retired, ignore_errors=True)


def folder_texts(parts: WorldParts) -> dict[str, str]:
    """The text of each file of the folder of `parts`, by file name."""
    texts = {
        WORLD_FILE: _world_toml(parts),
        NODES_FILE: _csv(
            ("node", "x", "y"), ((n, repr(x), repr(y)) for n, (x, y) in parts.nodes.items())
        ),
        EDGES_FILE: _csv(("from", "to", "length_m", "oneway"), map(_edge_row, parts.corridors)),
        TRAVERSALS_FILE: _csv(TRAVERSAL_COLUMNS, _traversal_rows(parts.traversals)),
    }
    if parts.people is not None:
        texts[PEOPLE_FILE] = _csv(("time", "node", "count"), _people_rows(parts.people))
    if parts.truth is not None and parts.truth.doors.shape[0]:
        edges = parts.edges
        texts[DOORS_FILE] = _csv(
            DOOR_COLUMNS,
            (
                (*edges[e], str(door))
                for e, door in enumerate(parts.truth.door_of_edge.tolist())
                if door >= 0
            ),
        )
    return texts


def _world_toml(parts: WorldParts) -> str:
    lines = [
        f"format = {FORMAT_VERSION}",
        f"name = {_toml_string(parts.name)}",
        f"timezone = {_toml_string(parts.timezone)}",
    ]
    if parts.description:
        lines.append(f"description = {_toml_string(parts.description)}")
    lines.append(f"nominal_speed_m_s = {parts.nominal_speed!r}")
    if parts.split is not None:
        lines.append(f"split = {parts.split!r}")
    if parts.failure_timeout is not None:
        lines.append(f"failure_timeout_s = {parts.failure_timeout!r}")
    tasks = parts.tasks
    task_lines = []
    if tasks.start_node is not None:
        task_lines.append(f"start_node = {_toml_string(str(tasks.start_node))}")
    for key, names in (("goal_nodes", tasks.goal_nodes), ("terminal_nodes", tasks.terminal_nodes)):
        if names is not None:
            task_lines.append(f"{key} = [{', '.join(_toml_string(str(n)) for n in names)}]")
    if task_lines:
        lines += ["", "[tasks]", *task_lines]
    if parts.truth is not None:
        lines += ["", "[truth]", *_truth_lines(parts.truth)]
    return "\n".join(lines) + "\n"


def _truth_lines(truth: Truth) -> list[str]:
    lines = [
        f"generator = {_toml_string(truth.generator)}",
        f"generator_version = {truth.generator_version}",
        f"clock_start = {truth.clock_start!r}",
        f"clock_step_s = {truth.clock_step!r}",
        f"duration_noise = {truth.duration_noise!r}",
    ]
    if truth.person is not None:
        lines.append(f"person = {_toml_string(truth.person)}")
    if truth.node_kinds:
        kinds = ", ".join(
            f"{_toml_string(n)} = {_toml_string(k)}" for n, k in truth.node_kinds.items()
        )
        lines.append(f"node_kinds = {{ {kinds} }}")
    return lines


def _toml_string(text: str) -> str:
    # A JSON string is a TOML basic string (the same escapes).
    return json.dumps(text, ensure_ascii=False)


def _csv(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def _edge_row(corridor: Corridor) -> tuple[str, str, str, str]:
    length = UNKNOWN_LENGTH if corridor.length_m is None else repr(corridor.length_m)
    return corridor.start, corridor.end, length, "1" if corridor.oneway else "0"


def _traversal_rows(log: TraversalLog) -> Iterable[tuple[str, str, str, str, str]]:
    for start, a, b, duration, success in zip(
        log.start.tolist(),
        log.origin,
        log.target,
        log.duration.tolist(),
        log.success.tolist(),
        strict=True,
    ):
        yield repr(start), a, b, repr(duration), "1" if success else "0"


def _people_rows(people: PeopleLog) -> Iterable[tuple[str, str, str]]:
    for time, node, count in zip(
        people.time.tolist(), people.node, people.count.tolist(), strict=True
    ):
        yield repr(time), node, repr(count)


def parts_of_world(world: World, description: str = "") -> WorldParts:
    """The folder content of `world` (see `write_world_folder`)."""
    nodes = {str(n): _position(world, n) for n in world.nodes}
    return WorldParts(
        name=world.name,
        nodes=nodes,
        corridors=_corridors(world, nodes),
        traversals=_logged_attempts(world),
        people=_people_log(world),
        timezone=world.timezone,
        description=description,
        nominal_speed=world.nominal_speed,
    )


def _position(world: World, node) -> tuple[float, float]:
    x, y = world.graph.nodes[node]["pos"]
    return float(x), float(y)


def _corridors(world: World, nodes: dict[str, tuple[float, float]]) -> tuple[Corridor, ...]:
    lengths = {(str(u), str(v)): world.length(e) for e, (u, v) in enumerate(world.edges)}
    return corridors_keeping_order(lengths, nodes)


def corridors_keeping_order(
    lengths: dict[tuple[str, str], float | None], nodes: dict[str, tuple[float, float]]
) -> tuple[Corridor, ...]:
    """edges.csv rows for directed edges (with their lengths, in the World order wanted):
    two-way rows for the edges whose reverse has the same length if they give that order
    back (edge indices must not move), else one one-way row per edge."""
    paired: list[Corridor] = []
    written: set[tuple[str, str]] = set()
    for (u, v), length in lengths.items():
        if (u, v) in written:
            continue
        both = (v, u) in lengths and lengths[(v, u)] == length
        written.update({(u, v), (v, u)} if both else {(u, v)})
        paired.append(Corridor(u, v, length, oneway=not both))
    probe = WorldParts("probe", nodes, tuple(paired), no_attempts())
    if probe.edges == list(lengths):
        return tuple(paired)
    return tuple(Corridor(u, v, length, oneway=True) for (u, v), length in lengths.items())


def no_attempts() -> TraversalLog:
    """An empty log (a map whose traversals.csv waits for the robot's attempts)."""
    return TraversalLog(np.empty(0), (), (), np.empty(0), np.empty(0, dtype=bool))


def _logged_attempts(world: World) -> TraversalLog:
    """Every attempt the traversal process recorded, with the world's doors applied."""
    columns: list[list[np.ndarray]] = [[], [], []]
    counts = []
    failure = world.traversal.failure_duration
    for e in range(len(world.edges)):
        times, durations, success = world.traversal.samples(e, *world.span)
        closed = ~world.doors.open(np.full(times.shape, e), times)
        if failure is not None:
            durations = np.where(closed, failure, durations)
        for column, values in zip(columns, (times, durations, success & ~closed), strict=True):
            column.append(values)
        counts.append(times.shape[0])
    times, durations, success = (np.concatenate(c) for c in columns)
    order = np.argsort(times, kind="stable")
    edge_of = np.repeat(np.arange(len(world.edges)), counts)[order]
    origins, targets = (np.array([str(edge[i]) for edge in world.edges]) for i in (0, 1))
    return TraversalLog(
        times[order],
        tuple(origins[edge_of].tolist()),
        tuple(targets[edge_of].tolist()),
        durations[order],
        success[order].astype(bool),
    )


def _people_log(world: World) -> PeopleLog | None:
    table = world.people_table
    if table is None:
        return None
    bins = table.grid.times
    inside = np.flatnonzero((bins >= world.span[0]) & (bins < world.span[1]))
    # Bin by bin, every node in each: the rows of people.csv in time order.
    columns = np.repeat(inside, table.rows)
    rows = np.tile(np.arange(table.rows), inside.size)
    return PeopleLog(
        bins[columns],
        tuple(np.array([str(node) for node in world.nodes])[rows].tolist()),
        table.values[rows, columns].astype(np.float64),
    )


def export_world(
    name: str, out: PathLike, data: PathLike | None = None, overwrite: bool = False
) -> Path:
    """Write the built-in world `name` ("synthetic" or "witham") as the world folder `out`.

    "witham" is `recorded_worlds.witham_world(data)` (its attempts, lengths and layout), in
    the Europe/London time zone. "synthetic" is `synthetic.default_world()`: its map, the
    robot's log over the whole span (doors applied) and its people per minute; its doors
    and per-minute traversal tables are not carried (the folder replays the log instead).
    """
    if name == "witham":
        world = witham_world(None if data is None else Path(data))
        parts = parts_of_world(world, "Witham Wharf office (STRANDS), recorded in 2014")
        parts = dataclasses.replace(parts, timezone=WITHAM_TIMEZONE)
    elif name == "synthetic":
        parts = synthetic_parts(default_world())
    else:
        raise ValueError(
            f"world {name!r} cannot be exported; choose one of {', '.join(EXPORTABLE)}"
        )
    return write_world_folder(parts, out, overwrite=overwrite)


def synthetic_parts(world: World) -> WorldParts:
    """The folder content of a `synthetic.synthetic_world` (a GriddedTraversal world): its
    parts with its split, timeout, per-minute tables, doors, node kinds and person routine."""
    traversal = world.traversal
    if not isinstance(traversal, GriddedTraversal):
        raise ValueError(f"world {world.name!r} has no generated tables to export as truth")
    clock = traversal.success_probability.grid
    truth = Truth(
        generator="synthetic",
        generator_version=GENERATOR_VERSION,
        clock_start=clock.start,
        clock_step=clock.step,
        duration_noise=traversal.duration_noise,
        success_probability=traversal.success_probability.values,
        mean_duration=traversal.mean_duration.values,
        doors=world.doors.table.values,
        door_of_edge=world.doors.of_edge,
        person=SYNTHETIC_PERSON,
        node_kinds={str(n): str(k) for n, k in world.graph.nodes(data="kind") if k is not None},
    )
    parts = parts_of_world(world, "the built-in generated office building")
    return dataclasses.replace(
        parts,
        split=world.split_time,
        failure_timeout=traversal.failure_duration,
        truth=truth,
    )
