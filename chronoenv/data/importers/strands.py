"""STRANDS topological maps and navigation statistics, imported into a world folder.

The map is the YAML list of `{meta, node: {name, pose: {position: {x, y}}, edges: [{edge_id,
node, ...}]}}` (an edge leads from its node to `edges[i].node`); the statistics are the
mongo export of the navigation statistics, as JSON lines or a JSON array of records with
`origin, target, edge_id, status, date_started, date_finished, operation_time` and the
attempt's start in unix seconds in `_meta.epoch` (or `epoch`). `status == "success"` is a
success, any other status a failure; `operation_time` (seconds) is the attempt's duration.
Records from `origin` "none" (the robot was at no node) are skipped with a warning.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from chronoenv.data._files import PathLike
from chronoenv.data._parse import read_recorded_text
from chronoenv.data.importers._common import corridors_of, number, read_yaml
from chronoenv.data.world_csv import WorldFolderError, unknown_node_message
from chronoenv.data.world_folder import TraversalLog, WorldFolderWarning, WorldParts, edge_id
from chronoenv.data.world_write import no_attempts, write_world_folder

SUCCESS_STATUS = "success"
NO_NODE = "none"


def import_strands(
    tmap_yaml: PathLike,
    stats: PathLike | None = None,
    *,
    out: PathLike,
    name: str | None = None,
    timezone: str = "UTC",
    overwrite: bool = False,
) -> Path:
    """Write the world folder `out` of the STRANDS map `tmap_yaml` and its navigation
    statistics `stats` (without them, traversals.csv is left with its header only)."""
    source, document = read_yaml(tmap_yaml)
    nodes, edges = _map(source, document)
    log = (
        no_attempts() if stats is None else _statistics(Path(stats).expanduser(), nodes, set(edges))
    )
    parts = WorldParts(
        name=name or source.stem,
        nodes=nodes,
        corridors=corridors_of(edges, nodes),
        traversals=log,
        timezone=timezone,
        description=f"imported from the STRANDS topological map {source.name}",
    )
    return write_world_folder(parts, out, overwrite=overwrite)


def _map(source: Path, document: object) -> tuple[dict[str, tuple[float, float]], list]:
    if not isinstance(document, list) or not document:
        raise WorldFolderError(source, "expected a list of {meta, node} entries")
    nodes: dict[str, tuple[float, float]] = {}
    outgoing: list[tuple[str, list]] = []
    for i, entry in enumerate(document, start=1):
        node = entry.get("node", entry) if isinstance(entry, dict) else None
        if not isinstance(node, dict) or not isinstance(node.get("name"), str) or not node["name"]:
            raise WorldFolderError(source, f"entry {i}: expected node.name, a non-empty string")
        title = f"node {node['name']!r}"
        if node["name"] in nodes:
            raise WorldFolderError(source, f"entry {i}: {title} appears twice")
        position = (node.get("pose") or {}).get("position") or {}
        nodes[node["name"]] = (
            number(source, position.get("x"), f"{title} pose.position.x"),
            number(source, position.get("y"), f"{title} pose.position.y"),
        )
        outgoing.append((node["name"], node.get("edges") or []))
    return nodes, _edges(source, nodes, outgoing)


def _edges(source: Path, nodes, outgoing: list[tuple[str, list]]) -> list[tuple[str, str]]:
    edges: list[tuple[str, str]] = []
    for start, links in outgoing:
        for link in links:
            if not isinstance(link, dict):
                raise WorldFolderError(source, f"node {start!r}: expected an edge, got {link!r}")
            end = link.get("node")
            if not isinstance(end, str) or end not in nodes:
                raise WorldFolderError(
                    source,
                    f"node {start!r}, edge {link.get('edge_id')!r}: "
                    + unknown_node_message(str(end), nodes),
                )
            if (start, end) in edges or start == end:
                raise WorldFolderError(
                    source, f"node {start!r}: edge to {end!r} repeated or a loop"
                )
            edges.append((start, end))
    return edges


def _records(path: Path) -> list[tuple[str, object]]:
    """(where, record) of a JSON array or of JSON lines."""
    text = read_recorded_text(path)
    try:
        if text.lstrip().startswith("["):
            return [(f"record {i}", r) for i, r in enumerate(json.loads(text), start=1)]
        return [
            (f"line {i}", json.loads(line))
            for i, line in enumerate(text.splitlines(), start=1)
            if line.strip()
        ]
    except json.JSONDecodeError as error:
        raise WorldFolderError(path, f"is not JSON or JSON lines: {error}") from None


def _statistics(path: Path, nodes, edges: set[tuple[str, str]]) -> TraversalLog:
    rows = []
    skipped = 0
    for where, record in _records(path):
        if not isinstance(record, dict):
            raise WorldFolderError(path, f"{where}: expected an object, got {record!r}")
        if record.get("origin") == NO_NODE:
            skipped += 1
            continue
        rows.append(_attempt(path, where, record, nodes, edges))
    if skipped:
        warnings.warn(
            f"{path}: {skipped} record(s) from origin {NO_NODE!r} (at no node) skipped",
            WorldFolderWarning,
            stacklevel=3,
        )
    rows.sort(key=lambda row: row[0])
    return TraversalLog(
        np.array([r[0] for r in rows], dtype=np.float64),
        tuple(r[1] for r in rows),
        tuple(r[2] for r in rows),
        np.array([r[3] for r in rows], dtype=np.float64),
        np.array([r[4] for r in rows], dtype=bool),
    )


def _attempt(path: Path, where: str, record: dict, nodes, edges) -> tuple:
    origin, target = record.get("origin"), record.get("target")
    for key, node in (("origin", origin), ("target", target)):
        if node not in nodes:
            raise WorldFolderError(
                path, f"{where}: {key}: {unknown_node_message(str(node), nodes)}"
            )
    if (origin, target) not in edges:
        raise WorldFolderError(
            path, f"{where}: the map has no edge {edge_id(str(origin), str(target))}"
        )
    meta = record.get("_meta")
    epoch = meta.get("epoch") if isinstance(meta, dict) and "epoch" in meta else record.get("epoch")
    start = number(path, epoch, f"{where}: _meta.epoch")
    duration = number(path, record.get("operation_time"), f"{where}: operation_time")
    if duration < 0:
        raise WorldFolderError(path, f"{where}: operation_time {duration:g} s is negative")
    return start, origin, target, duration, record.get("status") == SUCCESS_STATUS
