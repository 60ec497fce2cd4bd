"""Traversal attempts of a robot on the directed edges of a topological map
(`witham_wharf_edges`).

Layout: one file `<From>_<To>.data` per directed edge, a row per attempt
`time duration_s success_flag`; files `path*.txt` list routes, one edge file name a line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chronoenv.data._files import PathLike, require_dir
from chronoenv.data._parse import check_rows, read_lines, read_table
from chronoenv.data.errors import DataFormatError, DataNotFoundError

EDGE_SUFFIX = ".data"
ROUTE_PATTERN = "path*.txt"

Edge = tuple[str, str]


@dataclass(frozen=True, eq=False)
class EdgeAttempts:
    """The attempts to traverse one edge, sorted by start time (unix seconds).

    `durations` in seconds; `success[i]` is True when attempt i reached the edge's end.
    """

    times: np.ndarray
    durations: np.ndarray
    success: np.ndarray

    def __len__(self) -> int:
        return self.times.shape[0]


@dataclass(frozen=True, eq=False)
class EdgeLogs:
    """The attempts per directed edge (from, to), and routes as lists of edges by name."""

    attempts: dict[Edge, EdgeAttempts]
    routes: dict[str, list[Edge]]

    @property
    def nodes(self) -> list[str]:
        """The names of all edge ends, sorted."""
        return sorted({node for edge in self.attempts for node in edge})

    @property
    def edges(self) -> list[Edge]:
        """All directed edges, sorted; an edge with no attempts is an edge all the same."""
        return sorted(self.attempts)


def load_edge_logs(directory: PathLike) -> EdgeLogs:
    """Read every `<From>_<To>.data` file and every `path*.txt` route in `directory`.

    A file name without exactly one underscore, a negative duration, a flag other than 0/1,
    or a route naming no edge file raises DataFormatError naming the file (and line).
    """
    folder = require_dir(directory, "edge-log")
    edge_files = sorted(folder.glob(f"*{EDGE_SUFFIX}"))
    if not edge_files:
        raise DataNotFoundError(f"no <From>_<To>{EDGE_SUFFIX} files in {folder}")
    edge_of_file = {path.name: _edge_of(path) for path in edge_files}
    attempts = {edge_of_file[path.name]: _read_attempts(path) for path in edge_files}
    routes = {
        path.stem: _read_route(path, edge_of_file) for path in sorted(folder.glob(ROUTE_PATTERN))
    }
    return EdgeLogs(attempts=dict(sorted(attempts.items())), routes=routes)


def _edge_of(path: Path) -> Edge:
    parts = path.stem.split("_")
    if len(parts) != 2 or not all(parts):
        raise DataFormatError(
            path,
            f"an edge file name must be <From>_<To>{EDGE_SUFFIX} with exactly one underscore "
            "between two node names",
        )
    return parts[0], parts[1]


def _read_attempts(path: Path) -> EdgeAttempts:
    rows = read_table(path, ("time", "duration_s", "success_flag"))
    durations, flags = rows[:, 1], rows[:, 2]
    check_rows(path, durations >= 0, lambda row: f"duration {durations[row]:g} s is negative")
    check_rows(
        path,
        (flags == 0) | (flags == 1),
        lambda row: f"success flag {flags[row]:g} is not 0 or 1",
    )
    # The robot's logs are not always in time order; stable, so equal times keep file order.
    order = np.argsort(rows[:, 0], kind="stable")
    return EdgeAttempts(
        times=rows[order, 0], durations=durations[order], success=flags[order].astype(bool)
    )


def _read_route(path: Path, edge_of_file: dict[str, Edge]) -> list[Edge]:
    lines = read_lines(path)
    known = np.array([name in edge_of_file for name in lines], dtype=bool)
    check_rows(
        path,
        known,
        lambda row: f"{lines[row]!r} is not an edge file in {path.parent}",
    )
    return [edge_of_file[name] for name in lines]
