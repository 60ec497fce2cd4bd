"""`check_world`: what a world folder holds, summed up for its owner to read before use."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from zoneinfo import ZoneInfo

from chronoenv.data._files import PathLike
from chronoenv.data.world_folder import edge_id, read_world_folder


@dataclass(frozen=True)
class EdgeSummary:
    """The attempts on one directed edge (`edge_id`) in the log."""

    edge: str
    attempts: int
    successes: int

    @property
    def success_rate(self) -> float | None:
        return self.successes / self.attempts if self.attempts else None


@dataclass(frozen=True)
class WorldReport:
    """A world folder's summary; `text()` renders it. Times are unix seconds."""

    path: Path
    name: str
    timezone: str
    nodes: int
    corridors: int
    edges: tuple[EdgeSummary, ...]
    log_span: tuple[float, float] | None
    people_observations: int | None
    fingerprint: str
    warnings: tuple[str, ...]

    @property
    def attempts(self) -> int:
        return sum(edge.attempts for edge in self.edges)

    @property
    def edges_without_data(self) -> list[str]:
        return [edge.edge for edge in self.edges if edge.attempts == 0]

    def local_time(self, time: float) -> str:
        """`time` in the world's time zone, to the minute, with its offset."""
        moment = datetime.fromtimestamp(time, ZoneInfo(self.timezone))
        return moment.isoformat(sep=" ", timespec="minutes")

    def text(self) -> str:
        lines = [
            f"world {self.name!r} ({self.path}), time zone {self.timezone}",
            f"  {self.nodes} nodes, {self.corridors} edges.csv rows = {len(self.edges)} "
            "directed edges",
            self._span_line(),
            "  people: "
            + (
                "none (tasks that need people will be skipped)"
                if self.people_observations is None
                else f"{self.people_observations} observations"
            ),
            f"  fingerprint sha256 {self.fingerprint}",
            "  attempts and success rate per edge:",
        ]
        width = max(len(edge.edge) for edge in self.edges)
        for edge in self.edges:
            rate = edge.success_rate
            shown = "no data" if rate is None else f"{edge.attempts:6d}  {100 * rate:5.1f} %"
            lines.append(f"    {edge.edge:<{width}}  {shown}")
        missing = self.edges_without_data
        lines.append(
            f"  edges with no data: {len(missing)}"
            + (" (replayed from the reverse edge, else the map's pooled rate)" if missing else "")
        )
        lines.append(f"  warnings: {len(self.warnings)}")
        lines += [f"    {warning}" for warning in self.warnings]
        return "\n".join(lines)

    def _span_line(self) -> str:
        if self.log_span is None:
            return "  log: no attempts (load_world needs traversals.csv rows)"
        first, last = self.log_span
        return (
            f"  log: {self.attempts} attempts from {self.local_time(first)} to "
            f"{self.local_time(last)} ({(last - first) / 86400:.1f} days)"
        )


def check_world(path: PathLike) -> WorldReport:
    """The report of the world folder `path`; WorldFolderError at its first problem.

    An empty log is reported (as a warning) rather than refused, so a map just imported can
    be checked before its log is added.
    """
    read = read_world_folder(path, allow_empty_log=True)
    parts = read.parts
    log = parts.traversals
    per_edge = log.of_edges(parts.edges)
    notes = read.warnings
    if len(log) == 0:
        notes = (*notes, "traversals.csv has no attempts yet: load_world needs the robot's log")
    return WorldReport(
        path=read.path,
        name=parts.name,
        timezone=parts.timezone,
        nodes=len(parts.nodes),
        corridors=len(parts.corridors),
        edges=tuple(
            EdgeSummary(edge_id(*edge), len(times), int(success.sum()))
            for edge, (times, _, success) in zip(parts.edges, per_edge, strict=True)
        ),
        log_span=(float(log.start[0]), float(log.start[-1])) if len(log) else None,
        people_observations=None if parts.people is None else len(parts.people.time),
        fingerprint=read.fingerprint,
        warnings=notes,
    )
