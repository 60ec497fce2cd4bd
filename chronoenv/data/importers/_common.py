"""What both importers need: a user's YAML read safely (yaml.safe_load: no Python objects)
with errors naming it, numbers checked, and directed edges turned into edges.csv rows."""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from chronoenv.data._files import PathLike
from chronoenv.data.errors import DataNotFoundError
from chronoenv.data.world_csv import WorldFolderError
from chronoenv.data.world_folder import Corridor


def read_yaml(path: PathLike) -> tuple[Path, object]:
    """(path, the document) of the YAML file `path`."""
    source = Path(path).expanduser()
    if not source.is_file():
        raise DataNotFoundError(f"YAML file {source} does not exist (or is not a file)")
    try:
        return source, yaml.safe_load(source.read_bytes())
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
    """edges.csv rows of directed `edges` (in their order): a pair both ways is one two-way
    row where the first of the two appears; a length is the distance of the positions
    (unknown where they share one)."""
    present = set(edges)
    corridors = []
    written: set[tuple[str, str]] = set()
    for start, end in edges:
        if (start, end) in written:
            continue
        both = (end, start) in present
        written.update({(start, end), (end, start)} if both else {(start, end)})
        length = math.dist(nodes[start], nodes[end]) or None
        corridors.append(Corridor(start, end, length, oneway=not both))
    return tuple(corridors)
