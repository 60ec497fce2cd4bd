"""What a robot believes about each edge's success within an episode: the forecast, revised by
the attempts it has made.

The posterior (Beta pseudo-counts around the forecast): at time t the forecast's success
probability f(e, t) counts as `strength` attempts, Beta(s f, s (1 - f)); an attempt the robot
made on edge e at time t_i with outcome y_i (1 success, 0 failure) counts
w_i(t) = exp(-(t - t_i) / memory) attempts from then on (nothing before it). The belief is
the posterior mean

    p(e, t) = (s f(e, t) + sum_i w_i(t) y_i) / (s + sum_i w_i(t)).

A failure at a closed door therefore lowers the edge's belief at once (to s f / (s + 1) with
one failure), lower still with every retry, and the belief returns to the forecast as the
attempts age: the door may have opened since. Outcomes of one edge are not independent over
minutes (a closed door stays closed a while); the decay is what says for how long they tell
something. With no attempts the belief is the forecast. An attempt older than
`HORIZON` = 8 memories weighs less than e^-8 (3e-4) and is dropped: beyond that the belief
is the forecast.

What a failure costs: the forecast's attempt duration D is the mean over successes and
failures, D = f d_s + (1 - f) c, with c the `failure_duration` (the robot's timeout). At
belief p the mean attempt takes D' = p d_s + (1 - p) c = c + (p / f) (D - c), which needs no
d_s; `edge_tables` returns it, kept between D and c (a success does not make an edge faster
than forecast, and a forecast that is not such a mixture cannot tell d_s). The expected time
with retries is then D' / p = D / f + c (1 / p - 1 / f) (Wald's identity): each extra
expected failure costs the timeout. Without a `failure_duration` D' = D.

`EdgeBelief` is shared: the agent that acts `observe`s each attempt's outcome, and every
planner built on the belief (`TimeDependentPlanner(..., belief=...)`) reads it when it plans.
"""

from __future__ import annotations

import math

import numpy as np

from chronoenv.core.forecast import Forecast

DEFAULT_STRENGTH = 1.0
DEFAULT_MEMORY = 900.0
HORIZON = 8.0  # memories after which an attempt is forgotten


class EdgeBelief:
    """The within-episode success belief of every edge (see the module doc).

    Parameters
    ----------
    forecast : Forecast
        The prior: the forecast's success probability per edge and bin.
    strength : float
        How many attempts the forecast is worth (s > 0).
    memory : float
        Seconds over which an observed attempt's weight falls by a factor e.
    failure_duration : float, optional
        Seconds a failed attempt costs (the robot's timeout), or None (see the module doc).
    """

    def __init__(
        self,
        forecast: Forecast,
        strength: float = DEFAULT_STRENGTH,
        memory: float = DEFAULT_MEMORY,
        failure_duration: float | None = None,
    ):
        if not isinstance(forecast, Forecast):
            raise ValueError(f"forecast must be a chronoenv Forecast, got {type(forecast)}")
        for name, value in (("strength", strength), ("memory", memory)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if failure_duration is not None and not (
            isinstance(failure_duration, int | float)
            and math.isfinite(failure_duration)
            and failure_duration > 0
        ):
            raise ValueError(
                f"failure_duration must be None or positive seconds, got {failure_duration!r}"
            )
        self.failure_duration = None if failure_duration is None else float(failure_duration)
        self.forecast = forecast
        self.strength = float(strength)
        self.memory = float(memory)
        self._times: dict[int, list[float]] = {}
        self._outcomes: dict[int, list[float]] = {}
        self._latest = -math.inf
        self.version = 0

    def __repr__(self) -> str:
        return (
            f"EdgeBelief({self.forecast.model!r}, strength={self.strength:g}, "
            f"memory={self.memory:g} s, {sum(map(len, self._times.values()))} attempts)"
        )

    @property
    def horizon(self) -> float:
        """Seconds after which an attempt no longer counts."""
        return HORIZON * self.memory

    def active(self, now: float) -> set[int]:
        """The edges whose belief at `now` is not the forecast's: tried within the horizon."""
        reach = now - self.horizon
        return {e for e, times in self._times.items() if any(reach <= t <= now for t in times)}

    @property
    def latest(self) -> float:
        """The time of the latest observed attempt (-inf when there is none)."""
        return self._latest

    def observe(self, edge: int, time: float, success: bool) -> None:
        """Record an attempt on `edge` (index) started at `time` with its outcome."""
        n_edges = self.forecast.success.shape[0]
        if isinstance(edge, bool) or not isinstance(edge, int | np.integer):
            raise ValueError(f"edge must be an edge index, got {edge!r}")
        if not 0 <= edge < n_edges:
            raise ValueError(f"edge must be an index in 0..{n_edges - 1}, got {edge}")
        if not math.isfinite(time):
            raise ValueError(f"time must be a finite unix time, got {time!r}")
        self._times.setdefault(int(edge), []).append(float(time))
        self._outcomes.setdefault(int(edge), []).append(1.0 if success else 0.0)
        self._latest = max(self._latest, float(time))
        self.version += 1

    def forget(self) -> None:
        """Drop every observed attempt: the belief is the forecast again (a new episode)."""
        if self._times:
            self._times.clear()
            self._outcomes.clear()
            self._latest = -math.inf
            self.version += 1

    def success(self, edge: int, times) -> np.ndarray:
        """The posterior success probability of `edge` at `times` (array of unix times)."""
        t = np.asarray(times, dtype=np.float64)
        prior = self.forecast.success[edge, self.forecast.grid.index(t, clip=True)]
        if edge not in self._times:
            return prior
        observed = np.asarray(self._times[edge])
        age = t[..., None] - observed
        counts = (age >= 0) & (age <= self.horizon)
        weight = np.where(counts, np.exp(-np.where(counts, age, 0.0) / self.memory), 0.0)
        outcomes = np.asarray(self._outcomes[edge])
        posterior = (self.strength * prior + weight @ outcomes) / (self.strength + weight.sum(-1))
        return np.clip(posterior, 0.0, 1.0)  # a mean of values in [0, 1], up to rounding

    def edge_tables(self, edge: int, times, min_success: float) -> tuple[np.ndarray, np.ndarray]:
        """(belief p, mean attempt duration D') of `edge` at `times` (see the module doc);
        `min_success` floors the forecast's probability in the ratio p / f."""
        t = np.asarray(times, dtype=np.float64)
        bins = self.forecast.grid.index(t, clip=True)
        success = self.success(edge, t)
        duration = self.forecast.duration[edge, bins]
        failure = self.failure_duration
        if failure is None:
            return success, duration
        prior = np.maximum(self.forecast.success[edge, bins], min_success)
        mixed = failure + success / prior * (duration - failure)
        low, high = np.minimum(duration, failure), np.maximum(duration, failure)
        return success, np.clip(mixed, low, high)
