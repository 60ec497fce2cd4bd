"""Local clock time of instants in an IANA time zone, vectorised.

An instant t (unix seconds) reads in zone Z as the local seconds t + offset_Z(t), counted
from 1970-01-01 00:00 local: whatever needs a time of day or week (bins, windows, schedules)
takes that number modulo a day or week. The offset is piecewise constant; its changes
(daylight saving, a law) are found once per zone and calendar year by probing
`zoneinfo` every `_PROBE_STEP` seconds and bisecting each change to the second, joined into
one table per zone and range of years (kept: the recorded-traversal path asks for a few
times at a time, again and again), and then every time is looked up with one
`numpy.searchsorted`.
"""

from __future__ import annotations

import functools
import math
from datetime import UTC, datetime, timedelta
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

import numpy as np
from sklearn.utils._param_validation import InvalidParameterError

__all__ = ["UTC_NAME", "checked_timezone", "local_seconds", "utc_of_local"]

UTC_NAME = "UTC"
# Offsets are probed this often: two changes of offset closer than this that undo each
# other would be missed (no zone has had such a pair).
_PROBE_STEP = 6 * 3600
_YEAR = 31556952  # mean Gregorian year, s: only to find which years times fall in
_EPOCH_YEAR = 1970
# datetime's range: a time beyond it takes the offset of the nearest year inside it.
_FIRST_YEAR, _LAST_YEAR = 2, 9998
# Times whose years lie at most this far apart take the offsets of every year between (one
# table per zone and range, kept); farther apart, of the years present only.
_CONTIGUOUS_YEARS = 200


def checked_timezone(timezone: object, name: str = "timezone") -> str:
    """`timezone` when it is an IANA time zone name; InvalidParameterError (a ValueError)
    naming `name` otherwise."""
    if isinstance(timezone, str) and timezone:
        try:
            ZoneInfo(timezone)
            return timezone
        except (ZoneInfoNotFoundError, ValueError):
            pass
    raise InvalidParameterError(
        f"{name} must be an IANA time zone name such as 'Europe/London' or 'UTC', got {timezone!r}"
    )


def local_seconds(times: np.ndarray, timezone: str) -> np.ndarray:
    """`times` (unix s, any shape) as local seconds in `timezone`: t + its UTC offset then.

    In "UTC" the times themselves (the same array, so UTC results stay bit-identical).
    """
    times = np.asarray(times, dtype=np.float64)
    if timezone == UTC_NAME or times.size == 0:
        return times
    return times + _offsets(times, timezone)


def utc_of_local(local: np.ndarray, timezone: str) -> np.ndarray:
    """The instants whose local seconds in `timezone` are `local`: the inverse of
    `local_seconds`. A local time skipped by a change forward maps to the instant the
    offset before it gives (an hour late, say); a repeated one to either of its instants."""
    local = np.asarray(local, dtype=np.float64)
    if timezone == UTC_NAME or local.size == 0:
        return local
    guess = local - _offsets(local, timezone)
    return local - _offsets(guess, timezone)


def _offsets(times: np.ndarray, timezone: str) -> np.ndarray:
    """The UTC offset (s) of `timezone` at each of `times`."""
    starts, offsets = _table(timezone, times)
    # offsets[i] holds from starts[i]; a time before starts[0] takes offsets[0] too.
    return offsets[np.searchsorted(starts[1:], times, side="right")]


def _table(timezone: str, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`_changes` over the years of `times`: over every year from the first to the last (the
    table kept per zone and range), unless they lie too far apart, then over those present.
    NaN times have no year (their local seconds stay NaN)."""
    times = times[~np.isnan(times)]
    if times.size == 0:
        return np.array([-np.inf]), np.array([0.0])
    # A time's year by the mean year length may be one off: its neighbours are taken too.
    first = _calendar_year(float(times.min()) / _YEAR - 1)
    last = _calendar_year(float(times.max()) / _YEAR + 1)
    if last - first <= _CONTIGUOUS_YEARS:
        return _contiguous_changes(timezone, first, last)
    mean_years = np.unique(np.floor(times / _YEAR)).tolist()
    return _changes(
        timezone, sorted({_calendar_year(y + s) for y in mean_years for s in (-1, 0, 1)})
    )


def _calendar_year(mean_years: float) -> int:
    """The calendar year `mean_years` mean Gregorian years after 1970 falls in, within
    datetime's range (one off near a new year: the caller takes the neighbours too)."""
    year = math.floor(min(max(mean_years, -_EPOCH_YEAR), _LAST_YEAR)) + _EPOCH_YEAR
    return min(max(year, _FIRST_YEAR), _LAST_YEAR)


@functools.lru_cache(maxsize=256)
def _contiguous_changes(timezone: str, first: int, last: int) -> tuple[np.ndarray, np.ndarray]:
    """`_changes` over the years `first` to `last` (read-only arrays: they are shared)."""
    starts, offsets = _changes(timezone, list(range(first, last + 1)))
    starts.flags.writeable = offsets.flags.writeable = False
    return starts, offsets


def _changes(timezone: str, years: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(instants, offsets): from each instant on, the offset, over the ascending `years`;
    the first instant is the start of the first year."""
    parts = [_year_changes(timezone, year) for year in years]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


@functools.lru_cache(maxsize=4096)
def _year_changes(timezone: str, year: int) -> tuple[np.ndarray, np.ndarray]:
    """The start of `year` (UTC) with its offset, then each change of offset in the year."""
    zone = ZoneInfo(timezone)
    start = math.floor(datetime(year, 1, 1, tzinfo=UTC).timestamp())
    end = math.floor(datetime(year + 1, 1, 1, tzinfo=UTC).timestamp())
    instants, offsets = [start], [_offset(zone, start)]
    for probe in range(start + _PROBE_STEP, end + _PROBE_STEP, _PROBE_STEP):
        at = min(probe, end)
        if _offset(zone, at) != offsets[-1]:
            change = _first_second_of(zone, at - _PROBE_STEP, at)
            instants.append(change)
            offsets.append(_offset(zone, change))
    return np.array(instants, dtype=np.float64), np.array(offsets, dtype=np.float64)


def _first_second_of(zone: ZoneInfo, before: int, after: int) -> int:
    """The first whole second in (before, after] with `after`'s offset (offsets differ at
    `before` and `after`)."""
    target = _offset(zone, after)
    while after - before > 1:
        middle = (before + after) // 2
        if _offset(zone, middle) == target:
            after = middle
        else:
            before = middle
    return after


def _offset(zone: ZoneInfo, t: int) -> int:
    return int((datetime.fromtimestamp(t, zone).utcoffset() or timedelta(0)).total_seconds())
