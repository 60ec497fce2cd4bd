"""What both importers need: a user's YAML read safely (yaml.safe_load: no Python objects)
with errors naming it, numbers checked, and directed edges turned into edges.csv rows."""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from chronoenv.data._files import PathLike
from chronoenv.data._parse import read_recorded_bytes
from chronoenv.data.world_csv import WorldFolderError
from chronoenv.data.world_folder import Corridor
from chronoenv.data.world_write import corridors_keeping_order


def read_yaml(path: PathLike) -> tuple[Path, object]:
    """(path, the document) of the YAML file `path`."""
    source = Path(path).expanduser()
    data = read_recorded_bytes(source)  # a FIFO or device is refused, not waited on
    try:
        return source, yaml.safe_load(data)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        if mark is None:
            raise WorldFolderError(source, f"is not valid YAML: {error}") from None
        raise WorldFolderError(
            source,
            f"is not valid YAML: {getattr(error, 'problem', error)}",
            mark.line + 1,
            mark.column + 1,
        ) from None


def number(source: Path, value: object, what: str) -> float:
    """`value` as a float (a YAML int or float), else an error naming `what`."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise WorldFolderError(source, f"{what} must be a number, got {value!r}")
    return float(value)


def corridors_of(
    edges: list[tuple[str, str]], nodes: dict[str, tuple[float, float]]
) -> tuple[Corridor, ...]:
    """edges.csv rows of directed `edges` (grouped by start node, in the order wanted), each
    as long as the distance of its ends' positions (unknown where they share one)."""
    lengths = {(a, b): math.dist(nodes[a], nodes[b]) or None for a, b in edges}
    return corridors_keeping_order(lengths, nodes)
