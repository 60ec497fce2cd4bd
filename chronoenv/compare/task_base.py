"""What every compared task shares: its options, its time window, the seeded episodes, and the
belief an agent plans on.

A task (`Task` subclass) knows which world it runs on and which part of a forecast it reads,
makes its registered env, draws episodes from a seed (the same episodes for every row of a
comparison: the costs are paired), builds the agent of a row, and runs one episode to its
cost (lower is better). Episodes are plain dicts of JSON values.

A row's belief is `STATIC` (the static planner: no temporal model), `ORACLE` (the act-part
truth) or a `Forecast` of a model.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from chronoenv.forecast import Forecast
from chronoenv.models import ORACLE, STATIC
from chronoenv.timegrid import DAY, HOUR, seconds_of_week
from chronoenv.world import World

from .specs import WorldSpec

Belief = str | Forecast  # STATIC, ORACLE or a model's forecast
SEED_BOUND = 2**31 - 1

__all__ = [
    "ORACLE",
    "SEED_BOUND",
    "STATIC",
    "Belief",
    "EpisodeResult",
    "FrameRecorder",
    "Task",
    "TimeWindow",
    "draw_times",
    "reset_seeds",
]


@dataclass(frozen=True)
class TimeWindow:
    """Hours of the UTC day [start_hour, end_hour) and, if `weekdays_only`, Monday-Friday:
    when a task's episodes start (and where its prediction error is measured)."""

    start_hour: float = 8.0
    end_hour: float = 18.0
    weekdays_only: bool = True

    def __post_init__(self):
        if not 0 <= self.start_hour < self.end_hour <= 24:
            raise ValueError(
                f"hours must satisfy 0 <= start < end <= 24, got {self.start_hour}-{self.end_hour}"
            )

    @classmethod
    def from_options(cls, options: Mapping) -> TimeWindow:
        """The window of a task's "hours" ([start, end]) and "days" options."""
        start, end = options["hours"]
        return cls(float(start), float(end), options["days"] == "weekdays")

    def contains(self, times) -> np.ndarray:
        """True where a time (unix s) lies inside the window."""
        week = seconds_of_week(times)
        hour = (week % DAY) / HOUR
        inside = (hour >= self.start_hour) & (hour < self.end_hour)
        return inside & (week // DAY < 5) if self.weekdays_only else inside


@dataclass(frozen=True)
class EpisodeResult:
    """An episode's cost (lower is better) and whether its goal was met."""

    cost: float
    done: bool


class FrameRecorder:
    """Renders an env at chosen moments of an episode: `record(env)` is called after the
    reset and after every step; moment k is rendered if k is in `keep` (every moment when
    `keep` is None). `count` is the number of moments seen, `frames` the (k, image) pairs.
    """

    def __init__(self, keep: set[int] | None = None):
        self.keep = keep
        self.count = 0
        self.frames: list[tuple[int, np.ndarray]] = []

    def record(self, env: gym.Env) -> None:
        if self.keep is None or self.count in self.keep:
            self.frames.append((self.count, env.render()))
        self.count += 1


class Task(ABC):
    """A task of the comparison (see the module doc). Subclasses set the class attributes
    and implement the abstract methods; options are `default_options` updated by a spec's.
    """

    name: ClassVar[str]
    part: ClassVar[str]  # the forecast part the agents read: "edges" or "people"
    planners: ClassVar[tuple[str, ...]]  # the first is the default
    default_options: ClassVar[Mapping[str, Any]]
    cost_unit: ClassVar[str]

    def options(self, given: Mapping | None = None) -> dict:
        """`default_options` updated by `given`; ValueError for an unknown key."""
        merged = dict(self.default_options)
        unknown = sorted(set(given or {}) - set(merged))
        if unknown:
            raise ValueError(
                f"unknown option {unknown[0]!r} for task {self.name!r}; options: {sorted(merged)}"
            )
        merged.update(given or {})
        if merged.get("days") not in ("weekdays", "all"):
            raise ValueError(f"option 'days' must be 'weekdays' or 'all', got {merged['days']!r}")
        return merged

    def check_planner(self, planner: str) -> None:
        if planner not in self.planners:
            raise ValueError(
                f"unknown planner {planner!r} for task {self.name!r}; planners: {self.planners}"
            )

    def window(self, options: Mapping) -> TimeWindow:
        """The hours the episodes start in (default: the "hours" and "days" options)."""
        return TimeWindow.from_options(options)

    def task_world(self, world: World, spec: WorldSpec, options: Mapping) -> World:
        """The world the task's env runs on, from the spec's world (default: the same)."""
        return world

    def forecast_scope(self, world: WorldSpec, options: Mapping) -> dict:
        """What decides the forecast a model makes for this task, beyond the world, model
        and step: the part, and whatever changes `task_world`. Equal scopes share one fit."""
        return {"part": self.part}

    def unsupported(self, world: World) -> str | None:
        """Why the task cannot run on `world`, or None if it can."""
        if self.part == "people" and not world.has_people:
            return f"world {world.name!r} has no people process"
        return None

    @staticmethod
    def env_config(world: WorldSpec, step: float, predictor: str = STATIC) -> dict:
        """The base env config: the world, and the forecast the env shows in its
        observation and rendering (default static: the agents plan on their own belief,
        and the env's truth scores them)."""
        return {
            "world": world.name,
            "world_options": dict(world.options),
            "data_dir": world.data_dir,
            "predictor": predictor,
            "forecast_step": step,
        }

    @abstractmethod
    def make_env(
        self,
        world: WorldSpec,
        options: Mapping,
        step: float,
        render_mode: str | None = None,
        predictor: str = STATIC,
    ) -> gym.Env:
        """The task's registered env on `world`, showing `predictor`'s forecast."""

    @abstractmethod
    def draw_episodes(self, env: gym.Env, rng: np.random.Generator, n: int, options: Mapping):
        """`n` episodes (dicts of JSON values) drawn from `rng`."""

    @abstractmethod
    def make_agent(self, env: gym.Env, belief: Belief, planner: str, options: Mapping):
        """The agent of a row: planner `planner` on `belief`, for `env`."""

    @abstractmethod
    def run_episode(
        self,
        env: gym.Env,
        agent,
        episode: Mapping,
        options: Mapping,
        frames: FrameRecorder | None = None,
    ) -> EpisodeResult:
        """Run one episode; `frames.record(env)` after the reset and after every step."""


def draw_times(
    rng: np.random.Generator, candidates: np.ndarray, n: int, what: str = "episode"
) -> np.ndarray:
    """`n` times drawn uniformly (with replacement) from `candidates`; ValueError if empty."""
    if candidates.size == 0:
        raise ValueError(f"no {what} start time fits the task's window in the act part")
    return candidates[rng.integers(0, candidates.size, n)]


def reset_seeds(rng: np.random.Generator, n: int) -> list[int]:
    """`n` env reset seeds: the truth's realisation of each episode."""
    return [int(s) for s in rng.integers(0, SEED_BOUND, n)]
