"""Open-RMF nav graphs imported into a world folder (the graph only: the log comes from a CSV).

A nav graph YAML holds `levels.<L>.vertices`, each `[x, y, {name, ...}]`, and
`levels.<L>.lanes`, each `[a, b, {...}]`: a directed lane from vertex a to vertex b (indices
into the level's vertices); a lane with `bidirectional: true` in its options goes both ways.
A vertex without a name is called `<L>#<index>`. The folder's traversals.csv has its header
only: append the robot's log there.
"""

from __future__ import annotations

from pathlib import Path

from chronoenv.data._files import PathLike
from chronoenv.data.importers._common import corridors_of, number, read_yaml
from chronoenv.data.world_csv import WorldFolderError
from chronoenv.data.world_folder import WorldParts
from chronoenv.data.world_write import no_attempts, write_world_folder


def import_rmf(
    nav_graph_yaml: PathLike,
    *,
    out: PathLike,
    name: str | None = None,
    timezone: str = "UTC",
    overwrite: bool = False,
) -> Path:
    """Write the world folder `out` of the Open-RMF nav graph `nav_graph_yaml`."""
    source, document = read_yaml(nav_graph_yaml)
    if not isinstance(document, dict) or not isinstance(document.get("levels"), dict):
        raise WorldFolderError(source, "expected a mapping `levels` of level name to graph")
    levels = document["levels"]
    if not levels:
        raise WorldFolderError(source, "expected a mapping `levels` of level name to graph")
    nodes: dict[str, tuple[float, float]] = {}
    edges: list[tuple[str, str]] = []
    for level, graph in levels.items():
        if not isinstance(graph, dict):
            raise WorldFolderError(source, f"level {level!r}: expected vertices and lanes")
        names = _vertices(source, str(level), graph.get("vertices") or [], nodes)
        edges += _lanes(source, str(level), graph.get("lanes") or [], names, edges)
    order = {node: i for i, node in enumerate(nodes)}
    edges.sort(key=lambda edge: order[edge[0]])  # the World's order: grouped by start node
    parts = WorldParts(
        name=name or str(document.get("building_name") or source.stem),
        nodes=nodes,
        corridors=corridors_of(edges, nodes),
        traversals=no_attempts(),
        timezone=timezone,
        description=f"imported from the Open-RMF nav graph {source.name}",
    )
    return write_world_folder(parts, out, overwrite=overwrite)


def _vertices(source: Path, level: str, vertices: list, nodes: dict) -> list[str]:
    names = []
    for i, vertex in enumerate(vertices):
        where = f"level {level!r} vertex {i}"
        if not isinstance(vertex, list) or len(vertex) < 2:
            raise WorldFolderError(source, f"{where}: expected [x, y, {{name, ...}}]")
        options = vertex[2] if len(vertex) > 2 and isinstance(vertex[2], dict) else {}
        name = str(options.get("name") or f"{level}#{i}")
        if name in nodes:
            raise WorldFolderError(source, f"{where}: the name {name!r} is already taken")
        nodes[name] = (
            number(source, vertex[0], f"{where} x"),
            number(source, vertex[1], f"{where} y"),
        )
        names.append(name)
    return names


def _lanes(
    source: Path, level: str, lanes: list, names: list[str], known: list[tuple[str, str]]
) -> list[tuple[str, str]]:
    edges: list[tuple[str, str]] = []
    for i, lane in enumerate(lanes):
        where = f"level {level!r} lane {i}"
        ends = lane[:2] if isinstance(lane, list) else []
        if len(ends) != 2 or not all(
            isinstance(v, int) and not isinstance(v, bool) and 0 <= v < len(names) for v in ends
        ):
            raise WorldFolderError(
                source, f"{where}: expected [a, b, {{...}}] with vertex indices 0..{len(names) - 1}"
            )
        a, b = names[ends[0]], names[ends[1]]
        options = lane[2] if len(lane) > 2 and isinstance(lane[2], dict) else {}
        for edge in [(a, b), (b, a)] if options.get("bidirectional") else [(a, b)]:
            if edge in known or edge in edges or a == b:
                raise WorldFolderError(source, f"{where}: lane {a!r} -> {b!r} repeated or a loop")
            edges.append(edge)
    return edges
