"""Models that keep learning across the act part's days: each night, every model is updated with
the edge attempts the robot itself made that day (the "daily" mode of option "relearn").

`NightlyRelearner` holds a model row's forecast and, per edge and quantity (success, attempt
duration), the estimator the robot runs:
- a model with `partial_fit` (Mean, Hist, FreMEn) is fitted on the edge's learn-part attempts
  the first night the robot tried the edge, then each night `partial_fit` with that day's
  attempts (the incremental update it was built for);
- any other model (the hypertime models) is refitted each night on the learn-part attempts
  plus every attempt the robot has made so far; to keep a night's work bounded only the
  success model is refitted, and the attempt duration stays the learn part's forecast.
Only edges tried that day change. As in `chronoenv.core.forecast.build_forecast`, an edge with
fewer than `MIN_SAMPLES` attempts in all takes their mean, success is clipped to [0, 1] and
durations to the range of the edge's attempts.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from sklearn.base import clone

from chronoenv.app.compare.forecasts import make_estimator
from chronoenv.core.forecast import MIN_SAMPLES, Forecast
from chronoenv.core.world import World

Attempt = tuple[int, float, float, bool]  # edge, start time, duration, success

__all__ = ["NightlyRelearner"]


class NightlyRelearner:
    """A model row's forecast, updated night by night (see the module doc).

    Parameters
    ----------
    world : World
        The world whose learn part the forecast was fitted on (its edge samples).
    model : Mapping
        The row's model spec.
    forecast : Forecast
        The row's forecast of the learn part: the first day's belief.
    """

    def __init__(self, world: World, model: Mapping, forecast: Forecast):
        self.world = world
        self.template = make_estimator(model, world.timezone)
        self.incremental = hasattr(self.template, "partial_fit")
        self.forecast = forecast
        self._fitted: dict[tuple[int, str], Any] = {}
        # Per edge tried: (times, durations, success) of its learn-part attempts followed by
        # every attempt the robot made on it so far, and how many of them are the learn part.
        self._samples: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._learn_size: dict[int, int] = {}

    def night(self, attempts: Iterable[Attempt]) -> Forecast:
        """The forecast after a night's update with the day's `attempts`."""
        by_edge: dict[int, list[Attempt]] = {}
        for attempt in attempts:
            by_edge.setdefault(int(attempt[0]), []).append(attempt)
        if not by_edge:
            return self.forecast
        success, duration = self.forecast.success.copy(), self.forecast.duration.copy()
        for e, new in by_edge.items():
            if e not in self._samples:
                times, durations, succeeded = self.world.edge_samples(e)
                self._samples[e] = (times, durations, succeeded.astype(np.float64))
                self._learn_size[e] = times.size
            day_t, day_d, day_s = np.array([a[1:] for a in new], dtype=np.float64).T
            seen_t, seen_d, seen_s = self._samples[e]
            times, durations, successes = self._samples[e] = (
                np.concatenate([seen_t, day_t]),
                np.concatenate([seen_d, day_d]),
                np.concatenate([seen_s, day_s]),
            )
            success[e] = self._row(e, "success", times, successes, len(new))
            if self.incremental:
                duration[e] = self._row(e, "duration", times, durations, len(new))
        self.forecast = Forecast(
            self.forecast.grid, success, duration, self.forecast.people, self.forecast.model
        )
        return self.forecast

    def _row(
        self, e: int, quantity: str, times: np.ndarray, values: np.ndarray, n_new: int
    ) -> np.ndarray:
        """Edge e's new row of `quantity` over the forecast's grid from its samples `times`,
        `values`, the last `n_new` of them the day's attempts."""
        grid = self.forecast.grid
        if values.size < MIN_SAMPLES:
            return np.full(grid.count, values.mean())
        if self.incremental:
            key = (e, quantity)
            fitted = values.size - n_new
            if key not in self._fitted:
                # The learn part, or everything seen when it is too short to fit on.
                learned = self._learn_size[e]
                fitted = learned if learned >= MIN_SAMPLES else values.size
                self._fitted[key] = clone(self.template).fit(times[:fitted, None], values[:fitted])
            estimator = self._fitted[key]
            if fitted < values.size:
                estimator.partial_fit(times[fitted:, None], values[fitted:])
        else:
            estimator = clone(self.template).fit(times[:, None], values)
        low, high = (0.0, 1.0) if quantity == "success" else (values.min(), values.max())
        return np.clip(estimator.predict(grid.centres[:, None]), low, high)
