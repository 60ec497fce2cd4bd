"""The time-bin grid shared by worlds, forecasts, envs and planners, and time-of-week helpers.

Times are unix seconds (instants) as float64 everywhere; a time of day or week is read on the
clock of a time zone (an IANA name, the world's `timezone`; default "UTC").
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from chronoenv.utils.checks import finite_number, is_number, positive_int, positive_number
from predictors._local_time import local_seconds
from predictors.spectrum import DAY, WEEK

# A fixed Monday 00:00 UTC (2024-01-01): the default origin of recordings without absolute
# time, so that their minute 0 falls at the start of a week.
MONDAY_ORIGIN = 1704067200.0
HOUR = 3600
# The most bins a grid may have (2**24: 32 years of minutes, 134 MB per float64 row), so
# that a step typed in the wrong unit is refused instead of allocating terabytes.
MAX_BINS = 2**24

DAYS = ("weekdays", "all")  # the days a `TimeWindow` may cover, by name

__all__ = [
    "DAY",
    "DAYS",
    "HOUR",
    "MAX_BINS",
    "MONDAY_ORIGIN",
    "WEEK",
    "TimeGrid",
    "TimeWindow",
    "hour_of_week",
    "seconds_of_week",
]


def seconds_of_week(times, timezone: str = "UTC") -> np.ndarray:
    """Seconds since the last Monday 00:00 local time in `timezone`, in [0, 604800)."""
    return np.mod(local_seconds(times, timezone) - MONDAY_ORIGIN, WEEK)


def local_day(times, timezone: str = "UTC") -> np.ndarray:
    """The local calendar day of each time in `timezone`: days since 1970-01-01 local."""
    return np.floor_divide(local_seconds(times, timezone), DAY).astype(np.int64)


def hour_of_week(times, timezone: str = "UTC") -> np.ndarray:
    """Hour since the last Monday 00:00 local time in `timezone`, an integer in [0, 168)."""
    return (seconds_of_week(times, timezone) // HOUR).astype(np.int64)


@dataclass(frozen=True)
class TimeWindow:
    """The hours [start_hour, end_hour) of the local day and, if `weekdays_only`, Monday to
    Friday: when a task's episodes start. The default holds every time. The clock is the
    world's: `contains` takes its time zone."""

    start_hour: float = 0.0
    end_hour: float = 24.0
    weekdays_only: bool = False

    def __post_init__(self) -> None:
        if not 0 <= self.start_hour < self.end_hour <= 24:
            raise ValueError(
                f"hours must satisfy 0 <= start < end <= 24, got {self.start_hour}-{self.end_hour}"
            )

    @classmethod
    def of(cls, hours, days: str, where: str = "hours") -> TimeWindow:
        """The window of `hours` ((start, end), or None for the whole day) on `days` (one of
        `DAYS`); ValueError naming `where` otherwise."""
        if days not in DAYS:
            raise ValueError(f"{where}: days must be one of {DAYS}, got {days!r}")
        if hours is None:
            return cls(weekdays_only=days == "weekdays")
        try:
            start, end = (float(h) for h in hours)
            return cls(start, end, days == "weekdays")
        except (TypeError, ValueError) as err:
            raise ValueError(
                f"{where} must be None or (start, end) local hours with 0 <= start < end <= 24, "
                f"got {hours!r}"
            ) from err

    @property
    def hours(self) -> tuple[float, float]:
        """(start_hour, end_hour)."""
        return self.start_hour, self.end_hour

    @property
    def always(self) -> bool:
        """True if the window holds every time."""
        return self == TimeWindow()

    def contains(self, times, timezone: str = "UTC") -> np.ndarray:
        """True where a time (unix s) lies inside the window on the clock of `timezone`."""
        week = seconds_of_week(times, timezone)
        hour = (week % DAY) / HOUR
        inside = (hour >= self.start_hour) & (hour < self.end_hour)
        return inside & (week // DAY < 5) if self.weekdays_only else inside


@dataclass(frozen=True)
class TimeGrid:
    """`count` bins of `step` seconds from `start`; bin b is [start + b step, start + (b+1) step).

    Parameters
    ----------
    start : float
        Start of the first bin (unix seconds).
    step : float
        Bin width in seconds, positive.
    count : int
        Number of bins, at least 1 and at most MAX_BINS.
    """

    start: float
    step: float
    count: int

    def __post_init__(self):
        finite_number(self.start, "start")
        positive_number(self.step, "step")
        positive_int(self.count, "count")
        if self.count > MAX_BINS:
            raise ValueError(_too_many(self.count, self.step))
        object.__setattr__(self, "start", float(self.start))
        object.__setattr__(self, "step", float(self.step))
        object.__setattr__(self, "count", int(self.count))

    @classmethod
    def covering(cls, start: float, end: float, step: float) -> TimeGrid:
        """The grid of `step`-second bins from `start` whose last bin contains `end` - epsilon.

        The grid ends at or after `end` (by less than one step). ValueError, before anything
        is allocated, when it would have more than MAX_BINS bins.
        """
        if not (math.isfinite(start) and math.isfinite(end)) or end <= start:
            raise ValueError(f"end must be a finite time after start, got [{start!r}, {end!r})")
        positive_number(step, "step")
        bins = (end - start) / step - 1e-9
        if not bins <= MAX_BINS:  # also catches an overflow to inf
            raise ValueError(_too_many(bins, step))
        return cls(start, step, max(1, math.ceil(bins)))

    @property
    def end(self) -> float:
        """End of the last bin (exclusive)."""
        return self.start + self.step * self.count

    # A frozen dataclass without slots keeps a __dict__, where cached_property stores it.
    @functools.cached_property
    def times(self) -> np.ndarray:
        """Bin starts, shape (count,), read-only (built once: the grid never changes)."""
        starts = self.start + self.step * np.arange(self.count, dtype=np.float64)
        starts.flags.writeable = False
        return starts

    @property
    def centres(self) -> np.ndarray:
        """Bin centres, shape (count,): where forecasts evaluate their models."""
        return self.times + 0.5 * self.step

    def __len__(self) -> int:
        return self.count

    def index(self, t, clip: bool = False):
        """The bin holding each time: an int for a scalar, else an int64 array of t's shape.

        A time outside [start, end) raises ValueError naming it, unless `clip` is set, which
        maps it to the first or last bin.
        """
        if is_number(t):
            t = float(t)
            b = math.floor((t - self.start) / self.step) if math.isfinite(t) else None
            if b is not None and 0 <= b < self.count:
                return b
            if clip and b is not None:
                return min(max(b, 0), self.count - 1)
            raise ValueError(self._outside_message(t))
        times = np.asarray(t, dtype=np.float64)
        if not np.isfinite(times).all():
            bad = times[~np.isfinite(times)].flat[0]
            raise ValueError(f"time {bad} is not finite")
        b = np.floor((times - self.start) / self.step).astype(np.int64)
        if clip:
            return np.clip(b, 0, self.count - 1)
        outside = (b < 0) | (b >= self.count)
        if outside.any():
            raise ValueError(self._outside_message(float(times[outside].flat[0])))
        return b

    def _outside_message(self, t: float) -> str:
        return f"time {t!r} lies outside the grid [{self.start!r}, {self.end!r})"


def _too_many(bins: float, step: float) -> str:
    return (
        f"a grid of {bins:.4g} bins of {step:g} s is over the cap of {MAX_BINS} bins; use a "
        "larger step or a shorter span"
    )
