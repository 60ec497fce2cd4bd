"""The daily histogram: the training mean per bin of the local day."""

from __future__ import annotations

from numbers import Integral
from typing import Any, ClassVar, Self

import numpy as np
from sklearn.utils._param_validation import Interval

from predictors._local_time import checked_timezone, local_seconds
from predictors._validation import VALUE_TYPE_OPTIONS, resolve_value_type
from predictors.base import BASELINE_CLIP, TemporalModel, clip_binary
from predictors.spectrum import DAY


def day_bins(times: np.ndarray, bins: int, timezone: str = "UTC") -> np.ndarray:
    """((l mod 86400) * bins / 86400) mod bins in integer arithmetic on the whole local
    seconds l of `times` in `timezone` (`local_seconds`)."""
    seconds = np.floor(local_seconds(times, timezone)).astype(np.int64) % DAY
    return (seconds * bins // DAY) % bins


class BinnedMean(TemporalModel):
    """Base of the histogram baselines: the mean of the training values per bin of a cycle
    (`_bin_index`), the per-bin sums and counts optionally smoothed (`_smooth`) before they
    are divided. An empty bin predicts 0.5 for binary states (as the reference does) and the
    overall training mean otherwise; binary predictions are clipped to [0.001, 0.999].
    Subclasses set the parameters `bins` and `timezone` (the IANA zone whose clock the
    cycle follows; checked at fit) and their own."""

    bins: int
    timezone: str
    _fitted_attributes = ("value_type_", "n_positions_", "counts_", "sums_", "bin_means_")
    _fitted_dtypes: ClassVar[dict[str, np.dtype]] = {"counts_": np.dtype(np.int64)}

    def _bin_index(self, times: np.ndarray, bins: int) -> np.ndarray:
        raise NotImplementedError

    def _smooth(self, values: np.ndarray) -> np.ndarray:
        return values

    def _validate_params(self) -> None:
        super()._validate_params()
        checked_timezone(self.timezone)

    def fit(self, X: Any, y: Any) -> Self:
        for name in ("counts_", "sums_"):
            self.__dict__.pop(name, None)
        return self.partial_fit(X, y)

    def partial_fit(self, X: Any, y: Any) -> Self:
        """Add samples to the per-bin sums (the first call fixes the bins and value type)."""
        first = not hasattr(self, "counts_")
        times, _, values = self._validate_fit_data(X, y, reset=first)
        if first:
            self.value_type_ = resolve_value_type(self.value_type, values)
            self.n_positions_ = 0
            self.counts_ = np.zeros(self.bins, dtype=np.int64)
            self.sums_ = np.zeros(self.bins)
        else:
            resolve_value_type(self.value_type_, values)
            if self.bins != self.counts_.shape[0]:
                raise ValueError(
                    f"bins is {self.bins} but the model was fitted with "
                    f"{self.counts_.shape[0]}; call fit to start again"
                )
        bins = self.counts_.shape[0]
        index = self._bin_index(times, bins)
        self.counts_ += np.bincount(index, minlength=bins)
        self.sums_ += np.bincount(index, weights=values, minlength=bins)
        counts = self._smooth(self.counts_.astype(np.float64))
        sums = self._smooth(self.sums_)
        empty = 0.5 if self.value_type_ == "binary" else self.sums_.sum() / self.counts_.sum()
        self.bin_means_ = np.divide(sums, counts, out=np.full(bins, empty), where=counts > 0)
        return self

    def _check_fitted_shapes(self) -> None:
        shapes = {self.counts_.shape, self.sums_.shape, self.bin_means_.shape}
        if len(shapes) > 1 or self.counts_.ndim != 1:
            raise ValueError(f"counts_, sums_ and bin_means_ differ in shape: {sorted(shapes)}")

    def _work_per_time(self) -> int:
        return 1  # one bin

    def predict(self, X: Any) -> np.ndarray:
        times, _ = self._check_predict_X(X)
        p = self.bin_means_[self._bin_index(times, self.bin_means_.shape[0])]
        return clip_binary(p, self.value_type_, BASELINE_CLIP)


class Hist(BinnedMean):
    """The mean of the training values in `bins` equal bins of the local day.

    An empty bin predicts 0.5 for binary states (as the reference does) and the overall
    training mean otherwise. Binary predictions are clipped to [0.001, 0.999].

    Parameters
    ----------
    bins : int
        Bins per day, 1..86400 (the door experiment uses 1, 4, 12 and 24); times fall into
        bins by their whole local second, so more bins would stay empty.
    timezone : str
        The IANA time zone (e.g. "Europe/London") whose clock the day follows: a door that
        opens at 07:30 local falls in the same bin in summer and winter. Default "UTC" (the
        paper's).
    value_type : {"auto", "binary", "continuous", "count"}

    Attributes
    ----------
    counts_, sums_ : ndarray (bins,)
        Training samples and the sum of their values per bin.
    bin_means_ : ndarray (bins,)
        The prediction of every bin.
    """

    name: ClassVar[str] = "hist"
    label: ClassVar[str] = "Hist"
    table_rank: ClassVar[int] = 20

    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "bins": [Interval(Integral, 1, DAY, closed="both")],
        "timezone": [str],
        "value_type": VALUE_TYPE_OPTIONS,
    }

    def __init__(self, bins: int = 24, *, timezone: str = "UTC", value_type: str = "auto"):
        self.bins = bins
        self.timezone = timezone
        self.value_type = value_type

    def _bin_index(self, times: np.ndarray, bins: int) -> np.ndarray:
        return day_bins(times, bins, self.timezone)
