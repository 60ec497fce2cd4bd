"""Time-varying processes bound to a world's elements, each answering "value at e, time t".

A process knows nothing of the learn/act split except through the `split_time` its world
passes in; `World` checks element indices and time spans before calling it.

Traversal processes (one per world, over its edges) share three methods:
- `samples(e, start, end) -> (times, durations, success)`: observed attempts in [start, end);
- `outcome(edges, times, uniforms, split_time) -> (success, duration)`: the act-part truth of
  attempts, a deterministic function of two uniforms per query (so that a batch equals the
  same queries one by one);
- `expected(edges, times, split_time) -> (p_success, mean_duration)`: the expectation of
  `outcome` over the uniforms (the oracle's view), the mean duration over successes and
  failures alike.
`edges` and `times` broadcast together to the queries' shape (`uniforms` has that shape and
a last axis of 2), which the answers take: a day of clock cells for every edge is asked as
edges (1, E) and times (C, 1), so that what depends on the time alone (its bin, its hour of
the week) is computed once per distinct time.
Each also has `failure_duration`: the seconds a failed attempt costs where the process
models a timeout (a generator's robot gives up on a closed door after it), or None where a
failure takes the attempt's own duration (replayed attempts carry their recorded one). The
world applies it to attempts through a closed door.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime

import numpy as np
from scipy.special import ndtri

from chronoenv.core.timegrid import HOUR, WEEK, TimeGrid, hour_of_week
from chronoenv.utils.checks import positive_number

HOURS_PER_WEEK = WEEK // HOUR

Attempts = tuple[np.ndarray, np.ndarray, np.ndarray]  # times, durations, success


@dataclass(frozen=True)
class _HourGroups:
    """An edge's act-part attempts by hour of week: `order` sorts them by hour (as indices
    into all the edge's attempts), hour h's run in it starts at `starts[h]` and holds
    `counts[h]`, whose successes and durations sum to `successes[h]` and `durations[h]`."""

    order: np.ndarray
    starts: np.ndarray
    counts: np.ndarray
    successes: np.ndarray
    durations: np.ndarray


def lognormal_factor(uniforms: np.ndarray, sigma: float) -> np.ndarray:
    """Log-normal factors of mean 1 and log-standard-deviation `sigma`, one per uniform."""
    # In place, the same operations in the same order: the same values as
    # np.exp(sigma * ndtri(uniforms) - 0.5 * sigma**2), without its two temporaries.
    factor = np.asarray(ndtri(uniforms))
    factor *= sigma
    factor -= 0.5 * sigma**2
    return np.exp(factor, out=factor)


def _is_row_and_column(across: np.ndarray, down: np.ndarray) -> bool:
    """True when `across` is one row (1, E) and `down` one column (C, 1): queries of every
    element of `across` at every value of `down`."""
    return across.ndim == down.ndim == 2 and across.shape[0] == 1 == down.shape[1]


def _empty_attempts() -> Attempts:
    return np.empty(0), np.empty(0), np.empty(0, dtype=bool)


@dataclass(frozen=True)
class GridTable:
    """Values of several elements on a regular grid: row r, bin b holds `values[r, b]`.

    A query at time t answers the value of the bin holding t.
    """

    grid: TimeGrid
    values: np.ndarray  # (rows, grid.count)

    def __post_init__(self):
        values = np.asarray(self.values)
        if values.ndim != 2 or values.shape[1] != self.grid.count:
            raise ValueError(
                f"values must have shape (rows, {self.grid.count}) to match the grid, got "
                f"{values.shape}"
            )
        if values.dtype != bool and not np.isfinite(values).all():
            row, col = np.argwhere(~np.isfinite(values))[0]
            raise ValueError(f"values holds a non-finite value at row {row}, bin {col}")
        object.__setattr__(self, "values", values)

    @property
    def rows(self) -> int:
        return self.values.shape[0]

    def at(self, rows: np.ndarray, times: np.ndarray) -> np.ndarray:
        """values[rows, bin(times)] for row indices and times that broadcast together."""
        return self.gather(rows, self.grid.index(times))

    def gather(self, rows: np.ndarray, bins: np.ndarray) -> np.ndarray:
        """values[rows, bins] for row and bin indices that broadcast together."""
        rows, bins = np.asarray(rows), np.asarray(bins)
        if _is_row_and_column(rows, bins):
            first = int(bins[0, 0]) if bins.size else 0
            if (bins[:, 0] == np.arange(first, first + bins.shape[0])).all():
                # Rows x a run of consecutive bins (a day of clock cells): a slice, no gather.
                return self.values[rows[0], first : first + bins.shape[0]].T
        return self.values[rows, bins]

    def samples(self, row: int, start: float, end: float) -> tuple[np.ndarray, np.ndarray]:
        """(bin starts, values) of the row's bins that start in [start, end): copies, the
        caller's own (`grid.times` is read-only and `values` is the world's table)."""
        times = self.grid.times
        first, stop = np.searchsorted(times, [start, end], side="left")
        return times[first:stop].copy(), self.values[row, first:stop].copy()


@dataclass(frozen=True)
class Doors:
    """Door states (True = open) on the world's clock; `of_edge[e]` is edge e's door row or -1.

    Two directed edges through one doorway share a row.
    """

    table: GridTable
    of_edge: np.ndarray  # (n_edges,) int

    @classmethod
    def none(cls, clock: TimeGrid, n_edges: int) -> Doors:
        return cls(GridTable(clock, np.zeros((0, clock.count), dtype=bool)), np.full(n_edges, -1))

    def open(self, edges: np.ndarray, times: np.ndarray) -> np.ndarray:
        """True where the edge has no door or its door is open at that time (`edges` and
        `times` broadcast together)."""
        rows = self.of_edge[edges]
        no_door = rows < 0
        if no_door.all():
            return np.ones(np.broadcast_shapes(rows.shape, np.shape(times)), dtype=bool)
        return self.table.at(np.where(no_door, 0, rows), times) | no_door

    def with_door(self, edges: Sequence[int], states: np.ndarray) -> Doors:
        """A copy with one more door, on `edges`, in `states` (bool, one per clock bin)."""
        values = np.vstack([self.table.values, np.asarray(states, dtype=bool)[None, :]])
        of_edge = self.of_edge.copy()
        of_edge[list(edges)] = values.shape[0] - 1
        return Doors(GridTable(self.table.grid, values), of_edge)


def align_by_weeks(
    times: np.ndarray, values: np.ndarray, clock: TimeGrid, max_gap: float
) -> np.ndarray:
    """A recorded series resampled onto `clock`, keeping the time of week.

    The series is shifted by the whole number of weeks that puts its first sample at or before
    the clock's start (and less than a week before). Each clock bin then takes the value of the
    latest sample at or before its start, if that sample is less than `max_gap` seconds older.
    Bins left without one (a gap in the series, or beyond its end) take the same rule at the
    same time of week one week later, one week earlier, two weeks later, and so on. A bin no
    week answers raises ValueError.
    """
    shift = np.floor((clock.start - times[0]) / WEEK) * WEEK
    shifted = times + shift
    bins = clock.times
    out = np.zeros(clock.count, dtype=values.dtype)
    missing = np.ones(clock.count, dtype=bool)
    reach = int(np.ceil((max(clock.end, shifted[-1]) - min(clock.start, shifted[0])) / WEEK)) + 1
    offsets = [0.0, *(sign * k * WEEK for k in range(1, reach + 1) for sign in (1, -1))]
    for offset in offsets:
        query = bins[missing] + offset
        latest = np.searchsorted(shifted, query, side="right") - 1
        found = latest >= 0
        found[found] = query[found] - shifted[latest[found]] < max_gap
        where = np.flatnonzero(missing)[found]
        out[where] = values[latest[found]]
        missing[where] = False
        if not missing.any():
            return out
    first = datetime.fromtimestamp(bins[missing][0], UTC)
    raise ValueError(
        f"the series has no sample within {max_gap} s of the time of week "
        f"{first:%A %H:%M} UTC (as at {first:%Y-%m-%d}) in any week"
    )


class RecordedTraversal:
    """Replay of recorded traversal attempts, one sorted list per edge.

    The act-part truth of an attempt on edge e at time t (the "no-attempt rule"):
    1. the act-part attempt on e nearest to t, if it lies within `window` seconds (ties go to
       the earlier attempt);
    2. else an attempt drawn uniformly from e's act-part attempts in the same hour of the week
       (from Monday 00:00 local time in `timezone`, the world's);
    3. else one drawn from all of e's act-part attempts;
    4. else one drawn from e's learn-part attempts;
    5. an edge never attempted is replayed by the same rules from its stand-in's attempts
       (`stand_in[e]`, typically its reverse edge: the same doorway or corridor driven the
       other way), if the stand-in has any;
    6. else it succeeds with the map's pooled rate (all recorded attempts of all edges),
       taking the pooled median successful duration, and a failure takes the pooled median
       failed duration (the time the robot spends giving up).
    Draws use the first uniform of each query; the answer is the drawn attempt's
    (success, duration). Rule 6 compares the first uniform with the pooled rate.

    `timezone` must be the world's (`World` checks that they agree).
    """

    kind = "recorded attempts"
    failure_duration = None

    def __init__(
        self,
        attempts: Sequence[Attempts],
        window: float = 600.0,
        stand_in: Sequence[int] | None = None,
        timezone: str = "UTC",
    ):
        if not np.isfinite(window) or window < 0:
            raise ValueError(f"window must be a non-negative number of seconds, got {window!r}")
        self.window = float(window)
        self._attempts = [_checked_attempts(a, e) for e, a in enumerate(attempts)]
        self.timezone = timezone
        self._hours = _hours_of_week([times for times, _, _ in self._attempts], timezone)
        # Per (edge, first act-part attempt): the world's split fixes the second.
        self._hour_groups_of: dict[tuple[int, int], _HourGroups] = {}
        self.source = self._sources(stand_in)
        durations = [d for _, d, _ in self._attempts]
        successes = [s for _, _, s in self._attempts]
        pooled_success = np.concatenate(successes) if successes else np.empty(0, dtype=bool)
        if pooled_success.size == 0:
            raise ValueError("no edge has any recorded attempt")
        pooled_duration = np.concatenate(durations)
        self.pooled_rate = float(pooled_success.mean())
        self.pooled_success_duration = _median_or(pooled_duration[pooled_success], pooled_duration)
        self.pooled_failure_duration = _median_or(pooled_duration[~pooled_success], pooled_duration)

    @property
    def n_edges(self) -> int:
        return len(self._attempts)

    def _sources(self, stand_in: Sequence[int] | None) -> np.ndarray:
        """Per edge, the edge whose attempts replay it (itself, its stand-in), or -1: pooled."""
        n = len(self._attempts)
        others = np.asarray([-1] * n if stand_in is None else stand_in, dtype=np.int64)
        if others.shape != (n,) or ((others < -1) | (others >= n)).any():
            raise ValueError(f"stand_in must hold one edge index (or -1) per edge, {n} edges")
        attempted = np.array([a[0].shape[0] > 0 for a in self._attempts], dtype=bool)
        source = np.where(attempted, np.arange(n), -1)
        borrow = ~attempted & (others >= 0)
        borrow[borrow] = attempted[others[borrow]]
        source[borrow] = others[borrow]
        return source

    def samples(self, e: int, start: float, end: float) -> Attempts:
        times, durations, success = self._attempts[e]
        first, stop = np.searchsorted(times, [start, end], side="left")
        return times[first:stop], durations[first:stop], success[first:stop]

    def outcome(
        self, edges: np.ndarray, times: np.ndarray, uniforms: np.ndarray, split_time: float
    ) -> tuple[np.ndarray, np.ndarray]:
        groups = _SourceGroups(self.source[edges], times, self.timezone)
        uniform = uniforms[..., 0].reshape(groups.frame)
        success = uniform < self.pooled_rate
        duration = np.where(success, self.pooled_success_duration, self.pooled_failure_duration)
        for e, at, query, hours in groups:
            chosen = self._choose(e, query, hours, uniform[at], split_time)
            _, durations, successes = self._attempts[e]
            success[at], duration[at] = successes[chosen], durations[chosen]
        return success.reshape(groups.shape), duration.reshape(groups.shape)

    def expected(
        self, edges: np.ndarray, times: np.ndarray, split_time: float
    ) -> tuple[np.ndarray, np.ndarray]:
        rate = self.pooled_rate
        groups = _SourceGroups(self.source[edges], times, self.timezone)
        p_success = np.full(groups.frame, rate)
        duration = np.full(
            groups.frame,
            rate * self.pooled_success_duration + (1 - rate) * self.pooled_failure_duration,
        )
        for e, at, query, hours in groups:
            p_success[at], duration[at] = self._expect(e, query, hours, split_time)
        return p_success.reshape(groups.shape), duration.reshape(groups.shape)

    def _act_start(self, e: int, split_time: float) -> int:
        return int(np.searchsorted(self._attempts[e][0], split_time, side="left"))

    def _nearest(self, e: int, first: int, query: np.ndarray) -> np.ndarray:
        """Index of the nearest act-part attempt within the window, or -1."""
        times = self._attempts[e][0][first:]
        right = np.minimum(np.searchsorted(times, query, side="left"), times.shape[0] - 1)
        left = np.maximum(right - 1, 0)
        take_left = np.abs(query - times[left]) <= np.abs(times[right] - query)
        nearest = np.where(take_left, left, right)
        within = np.abs(times[nearest] - query) <= self.window
        return np.where(within, first + nearest, -1)

    def _hour_groups(self, e: int, first: int) -> _HourGroups:
        """Edge e's attempts from index `first` on (its act part) by hour of week, built once."""
        groups = self._hour_groups_of.get((e, first))
        if groups is None:
            _, durations, success = self._attempts[e]
            hours = self._hours[e][first:]
            counts = np.bincount(hours, minlength=HOURS_PER_WEEK)
            groups = _HourGroups(
                order=first + np.argsort(hours, kind="stable"),
                starts=np.concatenate([[0], np.cumsum(counts)[:-1]]),
                counts=counts,
                successes=np.bincount(hours, success[first:], minlength=HOURS_PER_WEEK),
                durations=np.bincount(hours, durations[first:], minlength=HOURS_PER_WEEK),
            )
            self._hour_groups_of[(e, first)] = groups
        return groups

    def _choose(
        self,
        e: int,
        query: np.ndarray,
        query_hours: np.ndarray,
        uniform: np.ndarray,
        split_time: float,
    ) -> np.ndarray:
        """The attempt of edge e (which has some) replaying each query (at its hour of the
        week), by rules 1-4."""
        n = self._attempts[e][0].shape[0]
        first = self._act_start(e, split_time)
        if first == n:
            return np.floor(uniform * first).astype(np.int64)
        chosen = self._nearest(e, first, query)
        rest = chosen < 0
        groups = self._hour_groups(e, first)
        hours = query_hours[rest]
        in_hour = groups.counts[hours]
        u = uniform[rest]
        pick = first + np.floor(u * (n - first)).astype(np.int64)
        has = in_hour > 0
        offset = groups.starts[hours[has]] + np.floor(u[has] * in_hour[has]).astype(np.int64)
        pick[has] = groups.order[offset]
        chosen[rest] = pick
        return chosen

    def _expect(
        self, e: int, query: np.ndarray, query_hours: np.ndarray, split_time: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The expectation of rules 1-4 over the uniform for edge e (which has attempts), of
        queries at `query_hours` of the week."""
        times, durations, success = self._attempts[e]
        n = times.shape[0]
        first = self._act_start(e, split_time)
        if first == n:
            return (
                np.full(query.shape, success.mean()),
                np.full(query.shape, durations.mean()),
            )
        chosen = self._nearest(e, first, query)
        p_success = success[np.maximum(chosen, 0)].astype(np.float64)
        duration = durations[np.maximum(chosen, 0)].copy()
        rest = chosen < 0
        groups = self._hour_groups(e, first)
        hours = query_hours[rest]
        in_hour = groups.counts[hours]
        safe = np.maximum(in_hour, 1)
        p_success[rest] = np.where(
            in_hour > 0, groups.successes[hours] / safe, success[first:].mean()
        )
        duration[rest] = np.where(
            in_hour > 0, groups.durations[hours] / safe, durations[first:].mean()
        )
        return p_success, duration


class _SourceGroups:
    """The queries of a `RecordedTraversal` grouped by the edge whose attempts replay them.

    Iterating yields (edge, at, times, hours of week) per group: `at` picks the group's
    queries of an array of the queries reshaped to `frame`. A day of clock cells
    for every edge (sources (1, E), times (C, 1)) is framed as (C, E), a group per column,
    taking each cell's hour of the week once; other queries are framed flat, (1, n), and
    grouped by a stable sort (each group in query order).
    """

    def __init__(self, sources: np.ndarray, times: np.ndarray, timezone: str):
        times = np.asarray(times, dtype=np.float64)
        self.shape = np.broadcast_shapes(sources.shape, times.shape)
        hours = hour_of_week(times, timezone)
        self._by_column = _is_row_and_column(sources, times)
        if self._by_column:
            self.frame = self.shape
            self._sources, self._times, self._hours = sources[0], times[:, 0], hours[:, 0]
        else:
            self.frame = (1, math.prod(self.shape))
            self._sources = np.broadcast_to(sources, self.shape).reshape(-1)
            self._times = np.broadcast_to(times, self.shape).reshape(-1)
            self._hours = np.broadcast_to(hours, self.shape).reshape(-1)

    def __iter__(self) -> Iterator[tuple[int, tuple, np.ndarray, np.ndarray]]:
        if self._by_column:
            for column, e in enumerate(self._sources.tolist()):
                if e >= 0:
                    yield e, (slice(None), column), self._times, self._hours
            return
        order = np.argsort(self._sources, kind="stable")
        ordered = self._sources[order]
        cuts = np.flatnonzero(ordered[1:] != ordered[:-1]) + 1
        for group in np.split(order, cuts):
            e = int(self._sources[group[0]]) if group.size else -1
            if e >= 0:
                yield e, (0, group), self._times[group], self._hours[group]


class GriddedTraversal:
    """Traversal truth from tables on a fine grid (a generator's precomputed world).

    An attempt on edge e at time t succeeds when the first uniform is below
    `success_probability[e, bin(t)]`, and then takes `mean_duration[e, bin(t)]` times a
    log-normal factor of mean 1 and log-standard-deviation `duration_noise` (from the second
    uniform). A failed attempt takes `failure_duration` seconds (the robot's timeout), or the
    same duration as a success when `failure_duration` is None. `attempts` are the
    observations a robot recorded (edge, time, duration, success), drawn by the generator
    from the same rule.
    """

    kind = "generated tables"

    def __init__(
        self,
        grid: TimeGrid,
        success_probability: np.ndarray,
        mean_duration: np.ndarray,
        attempts: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        duration_noise: float,
        failure_duration: float | None = None,
    ):
        self.failure_duration = (
            None
            if failure_duration is None
            else positive_number(failure_duration, "failure_duration")
        )
        self.success_probability = GridTable(grid, success_probability)
        self.mean_duration = GridTable(grid, mean_duration)
        if self.mean_duration.rows != self.success_probability.rows:
            raise ValueError("success_probability and mean_duration must have the same rows")
        edges, times, durations, success = attempts
        order = np.lexsort((times, edges))
        self._times, self._durations = times[order], durations[order]
        self._success = success[order]
        self._bounds = np.searchsorted(edges[order], np.arange(self.n_edges + 1))
        self.duration_noise = float(duration_noise)

    @property
    def n_edges(self) -> int:
        return self.success_probability.rows

    def samples(self, e: int, start: float, end: float) -> Attempts:
        lo, hi = self._bounds[e], self._bounds[e + 1]
        first, stop = lo + np.searchsorted(self._times[lo:hi], [start, end], side="left")
        return self._times[first:stop], self._durations[first:stop], self._success[first:stop]

    def outcome(
        self, edges: np.ndarray, times: np.ndarray, uniforms: np.ndarray, split_time: float
    ) -> tuple[np.ndarray, np.ndarray]:
        bins = self.success_probability.grid.index(times)  # both tables' grid
        success = uniforms[..., 0] < self.success_probability.gather(edges, bins)
        duration = lognormal_factor(uniforms[..., 1], self.duration_noise)
        duration *= self.mean_duration.gather(edges, bins)
        if self.failure_duration is not None:
            np.copyto(duration, self.failure_duration, where=~success)
        return success, duration

    def expected(
        self, edges: np.ndarray, times: np.ndarray, split_time: float
    ) -> tuple[np.ndarray, np.ndarray]:
        bins = self.success_probability.grid.index(times)
        p_success = self.success_probability.gather(edges, bins)
        duration = self.mean_duration.gather(edges, bins)
        if self.failure_duration is not None:
            duration = p_success * duration + (1.0 - p_success) * self.failure_duration
        return p_success, duration


class NominalTraversal:
    """Edges without recorded traversals: every attempt succeeds in a fixed duration.

    Used by worlds recorded from presence sensors, whose maps have lengths but no robot.
    """

    kind = "nominal (always succeeds)"
    failure_duration = None

    def __init__(self, durations: Sequence[float]):
        self.durations = np.asarray(durations, dtype=np.float64)
        if self.durations.ndim != 1 or not (self.durations > 0).all():
            raise ValueError("durations must be a 1-D array of positive seconds")

    @property
    def n_edges(self) -> int:
        return self.durations.shape[0]

    def samples(self, e: int, start: float, end: float) -> Attempts:
        return _empty_attempts()

    def outcome(
        self, edges: np.ndarray, times: np.ndarray, uniforms: np.ndarray, split_time: float
    ) -> tuple[np.ndarray, np.ndarray]:
        shape = uniforms.shape[:-1]
        return np.ones(shape, dtype=bool), np.broadcast_to(self.durations[edges], shape).copy()

    def expected(
        self, edges: np.ndarray, times: np.ndarray, split_time: float
    ) -> tuple[np.ndarray, np.ndarray]:
        shape = np.broadcast_shapes(np.shape(edges), np.shape(times))
        return np.ones(shape), np.broadcast_to(self.durations[edges], shape).copy()


Traversal = RecordedTraversal | GriddedTraversal | NominalTraversal


def _checked_attempts(attempts: Attempts, e: int) -> Attempts:
    times, durations, success = (np.asarray(a) for a in attempts)
    times = times.astype(np.float64)
    durations = durations.astype(np.float64)
    if not (times.ndim == durations.ndim == success.ndim == 1) or not (
        times.shape == durations.shape == success.shape
    ):
        raise ValueError(f"attempts of edge {e}: times, durations and success must be 1-D alike")
    if not (np.isfinite(times).all() and np.isfinite(durations).all()):
        raise ValueError(f"attempts of edge {e} hold a non-finite time or duration")
    if (durations < 0).any():
        raise ValueError(f"attempts of edge {e} hold a negative duration")
    if (np.diff(times) < 0).any():
        raise ValueError(f"attempts of edge {e} are not sorted by time")
    return times, durations, success.astype(bool)


def _hours_of_week(times: Sequence[np.ndarray], timezone: str) -> list[np.ndarray]:
    """`hour_of_week` of each array of `times`, computed in one call over all of them."""
    hours = hour_of_week(np.concatenate([np.empty(0), *times]), timezone)
    return np.split(hours, np.cumsum([t.shape[0] for t in times]))[:-1]


def _median_or(values: np.ndarray, fallback: np.ndarray) -> float:
    """The median of `values`, or of `fallback` when `values` is empty."""
    return float(np.median(values if values.size else fallback))
