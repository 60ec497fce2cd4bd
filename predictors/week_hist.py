"""The weekly histogram: the training mean per bin of the UTC week, lightly smoothed."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from predictors._validation import check_time_only, check_Xy, resolve_value_type
from predictors.base import BASELINE_CLIP, TemporalModel, clip_binary
from predictors.spectrum import WEEK

FIRST_MONDAY = 345600  # 1970-01-05 00:00 UTC, the first Monday of unix time


def week_bins(times: np.ndarray, bins: int) -> np.ndarray:
    """Bin of the week from Monday 00:00 UTC: ((t - Monday) mod 604800) * bins // 604800,
    in integer arithmetic on whole seconds."""
    seconds = (np.floor(times).astype(np.int64) - FIRST_MONDAY) % WEEK
    return seconds * bins // WEEK


def circular_smooth(values: np.ndarray, half_width: int) -> np.ndarray:
    """`values` (bins,) convolved on the circle with the triangular kernel
    (1, 2, ..., h + 1, ..., 2, 1) of half-width h = `half_width` bins (h = 0: unchanged)."""
    if half_width == 0:
        return values
    kernel = (half_width + 1 - np.abs(np.arange(-half_width, half_width + 1))).astype(float)
    wrapped = np.concatenate([values[-half_width:], values, values[:half_width]])
    return np.convolve(wrapped, kernel, mode="valid")


class WeekHist(TemporalModel):
    """The mean of the training values per time of the week: `bins` equal bins of the UTC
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
        Bins per week (2016: 5 minutes; 168: hours).
    smoothing : int
        Half-width h of the triangular smoothing kernel, in bins (0: none).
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

    _fitted_attributes = ("value_type_", "n_positions_", "counts_", "sums_", "bin_means_")

    def __init__(self, bins: int = 2016, smoothing: int = 0, value_type: str = "auto"):
        self.bins = bins
        self.smoothing = smoothing
        self.value_type = value_type

    def fit(self, X, y) -> WeekHist:
        for name in ("counts_", "sums_"):
            self.__dict__.pop(name, None)
        return self.partial_fit(X, y)

    def partial_fit(self, X, y) -> WeekHist:
        """Add samples to the per-bin sums (the first call fixes the value type)."""
        for name, least in (("bins", 1), ("smoothing", 0)):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < least:
                raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
        if 2 * self.smoothing + 1 > self.bins:
            raise ValueError(
                f"smoothing must leave the kernel within the week: 2 * {self.smoothing} + 1 "
                f"> bins = {self.bins}"
            )
        times, positions, values = check_Xy(X, y)
        check_time_only(positions, "WeekHist")
        if not hasattr(self, "counts_"):
            self.value_type_ = resolve_value_type(self.value_type, values)
            self.n_positions_ = 0
            self.counts_ = np.zeros(self.bins, dtype=np.int64)
            self.sums_ = np.zeros(self.bins)
        else:
            resolve_value_type(self.value_type_, values)
        index = week_bins(times, self.bins)
        self.counts_ += np.bincount(index, minlength=self.bins)
        self.sums_ += np.bincount(index, weights=values, minlength=self.bins)
        counts = circular_smooth(self.counts_.astype(np.float64), self.smoothing)
        sums = circular_smooth(self.sums_, self.smoothing)
        empty = 0.5 if self.value_type_ == "binary" else self.sums_.sum() / self.counts_.sum()
        self.bin_means_ = np.divide(sums, counts, out=np.full(self.bins, empty), where=counts > 0)
        return self

    def predict(self, X) -> np.ndarray:
        times, _ = self._check_predict_X(X)
        p = self.bin_means_[week_bins(times, self.bins)]
        return clip_binary(p, self.value_type_, BASELINE_CLIP)
