"""The weekly histogram: the training mean per bin of the local week, lightly smoothed."""

from __future__ import annotations

from numbers import Integral
from typing import Any, ClassVar

import numpy as np
from sklearn.utils._param_validation import Interval

from predictors._local_time import local_seconds
from predictors._validation import VALUE_TYPE_OPTIONS
from predictors.hist import BinnedMean
from predictors.spectrum import WEEK

FIRST_MONDAY = 345600  # 1970-01-05 00:00 (UTC or local seconds), the first Monday of unix time


def week_bins(times: np.ndarray, bins: int, timezone: str = "UTC") -> np.ndarray:
    """Bin of the week from Monday 00:00 local: ((l - Monday) mod 604800) * bins // 604800,
    in integer arithmetic on the whole local seconds l of `times` in `timezone`."""
    seconds = (np.floor(local_seconds(times, timezone)).astype(np.int64) - FIRST_MONDAY) % WEEK
    return seconds * bins // WEEK


def circular_smooth(values: np.ndarray, half_width: int) -> np.ndarray:
    """`values` (bins,) convolved on the circle with the triangular kernel
    (1, 2, ..., h + 1, ..., 2, 1) of half-width h = `half_width` bins (h = 0: unchanged)."""
    if half_width == 0:
        return values
    kernel = (half_width + 1 - np.abs(np.arange(-half_width, half_width + 1))).astype(float)
    wrapped = np.concatenate([values[-half_width:], values, values[:half_width]])
    return np.convolve(wrapped, kernel, mode="valid")


class WeekHist(BinnedMean):
    """The mean of the training values per time of the week: `bins` equal bins of the local
    week from Monday 00:00 (2016: one per 5 minutes).

    No paper used it; it is the baseline that tells whether a temporal model adds anything
    beyond "the same minute of the week". With `smoothing` = h > 0 the per-bin sums and
    counts are both convolved along the week (circularly) with the triangular kernel
    (1, ..., h + 1, ..., 1) before they are divided, so a bin borrows samples from its
    neighbours up to h bins away, the nearer the more. A bin that is still empty predicts 0.5
    for binary states (as Hist does) and the training mean otherwise. Binary predictions are
    clipped to [0.001, 0.999].

    Parameters
    ----------
    bins : int
        Bins per week, 1..604800 (2016: 5 minutes; 168: hours).
    smoothing : int
        Half-width h of the triangular smoothing kernel, in bins (0: none).
    timezone : str
        The IANA time zone (e.g. "Europe/London") whose clock the week follows. Default
        "UTC" (the paper's).
    value_type : {"auto", "binary", "continuous", "count"}

    Attributes
    ----------
    counts_, sums_ : ndarray (bins,)
        Training samples and the sum of their values per bin (unsmoothed).
    bin_means_ : ndarray (bins,)
        The prediction of every bin.

    Examples
    --------
    >>> import numpy as np
    >>> from predictors import WeekHist
    >>> t = 345600.0 + np.arange(0, 2 * 604800, 3600.0)  # two weeks, hourly, from a Monday
    >>> y = (np.arange(t.size) % 168 == 9).astype(float)  # open Mondays 09:00-10:00
    >>> model = WeekHist(bins=168).fit(t, y)
    >>> model.predict([345600.0 + 5 * 604800 + 9.5 * 3600]).round(3).tolist()
    [0.999]
    """

    name: ClassVar[str] = "week-hist"
    label: ClassVar[str] = "WeekHist"
    table_rank: ClassVar[int] = 30

    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "bins": [Interval(Integral, 1, WEEK, closed="both")],
        "smoothing": [Interval(Integral, 0, None, closed="left")],
        "timezone": [str],
        "value_type": VALUE_TYPE_OPTIONS,
    }

    def __init__(
        self,
        bins: int = 2016,
        *,
        smoothing: int = 0,
        timezone: str = "UTC",
        value_type: str = "auto",
    ):
        self.bins = bins
        self.smoothing = smoothing
        self.timezone = timezone
        self.value_type = value_type

    def _validate_params(self) -> None:
        super()._validate_params()
        if 2 * self.smoothing + 1 > self.bins:
            raise ValueError(
                f"smoothing must leave the kernel within the week: 2 * {self.smoothing} + 1 "
                f"> bins = {self.bins}"
            )

    def _bin_index(self, times: np.ndarray, bins: int) -> np.ndarray:
        return week_bins(times, bins, self.timezone)

    def _smooth(self, values: np.ndarray) -> np.ndarray:
        return circular_smooth(values, self.smoothing)
