"""The static model: the training mean."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from predictors._validation import VALUE_TYPE_OPTIONS, resolve_value_type
from predictors.base import BASELINE_CLIP, TemporalModel, clip_binary


class Mean(TemporalModel):
    """Predicts the training mean at every time (clipped to [0.001, 0.999] for binary states).

    Parameters
    ----------
    value_type : {"auto", "binary", "continuous", "count"}
        What y measures; "auto" calls y binary when it holds only 0 and 1.
    """

    name: ClassVar[str] = "mean"
    label: ClassVar[str] = "Mean"
    table_rank: ClassVar[int] = 10

    _fitted_attributes = ("value_type_", "n_positions_", "n_samples_", "sum_", "mean_")
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {"value_type": VALUE_TYPE_OPTIONS}

    def __init__(self, *, value_type: str = "auto"):
        self.value_type = value_type

    def fit(self, X: Any, y: Any) -> Mean:
        for name in ("n_samples_", "sum_"):
            self.__dict__.pop(name, None)
        return self.partial_fit(X, y)

    def partial_fit(self, X: Any, y: Any) -> Mean:
        """Add samples to the running mean (the first call fixes the value type)."""
        first = not hasattr(self, "n_samples_")
        _, _, values = self._validate_fit_data(X, y, reset=first)
        if first:
            self.value_type_ = resolve_value_type(self.value_type, values)
            self.n_positions_ = 0
            self.n_samples_, self.sum_ = 0, 0.0
        else:
            resolve_value_type(self.value_type_, values)
        self.n_samples_ += int(values.shape[0])
        self.sum_ += float(values.sum())
        self.mean_ = self.sum_ / self.n_samples_
        return self

    def predict(self, X: Any) -> np.ndarray:
        times, _ = self._check_predict_X(X)
        return clip_binary(np.full(times.shape[0], self.mean_), self.value_type_, BASELINE_CLIP)
