"""The daily histogram: the training mean per bin of the UTC day."""

from __future__ import annotations

from numbers import Integral
from typing import Any, ClassVar

import numpy as np
from sklearn.utils._param_validation import Interval

from predictors._validation import VALUE_TYPE_OPTIONS, resolve_value_type
from predictors.base import BASELINE_CLIP, TemporalModel, clip_binary
from predictors.spectrum import DAY


def day_bins(times: np.ndarray, bins: int) -> np.ndarray:
    """((t mod 86400) * bins / 86400) mod bins in integer arithmetic on whole UTC seconds."""
    seconds = np.floor(times).astype(np.int64) % DAY
    return (seconds * bins // DAY) % bins


class Hist(TemporalModel):
    """The mean of the training values in `bins` equal bins of the UTC day.

    An empty bin predicts 0.5 for binary states (as the reference does) and the overall
    training mean otherwise. Binary predictions are clipped to [0.001, 0.999].

    Parameters
    ----------
    bins : int
        Bins per day, 1..86400 (the door experiment uses 1, 4, 12 and 24); times fall into
        bins by their whole UTC second, so more bins would stay empty.
    value_type : {"auto", "binary", "continuous", "count"}
    """

    name: ClassVar[str] = "hist"
    label: ClassVar[str] = "Hist"

    _fitted_attributes = ("value_type_", "n_positions_", "counts_", "sums_", "bin_means_")
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "bins": [Interval(Integral, 1, DAY, closed="both")],
        "value_type": VALUE_TYPE_OPTIONS,
    }

    def __init__(self, bins: int = 24, *, value_type: str = "auto"):
        self.bins = bins
        self.value_type = value_type

    def fit(self, X: Any, y: Any) -> Hist:
        for name in ("counts_", "sums_"):
            self.__dict__.pop(name, None)
        return self.partial_fit(X, y)

    def partial_fit(self, X: Any, y: Any) -> Hist:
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
        index = day_bins(times, bins)
        self.counts_ += np.bincount(index, minlength=bins)
        self.sums_ += np.bincount(index, weights=values, minlength=bins)
        empty = 0.5 if self.value_type_ == "binary" else self.sums_.sum() / self.counts_.sum()
        self.bin_means_ = np.divide(
            self.sums_, self.counts_, out=np.full(bins, empty), where=self.counts_ > 0
        )
        return self

    def _check_fitted_shapes(self) -> None:
        shapes = {self.counts_.shape, self.sums_.shape, self.bin_means_.shape}
        if len(shapes) > 1 or self.counts_.ndim != 1:
            raise ValueError(f"counts_, sums_ and bin_means_ differ in shape: {sorted(shapes)}")

    def predict(self, X: Any) -> np.ndarray:
        times, _ = self._check_predict_X(X)
        p = self.bin_means_[day_bins(times, self.bin_means_.shape[0])]
        return clip_binary(p, self.value_type_, BASELINE_CLIP)
