"""What every task shares: its rules (the settings its env runs with), its options, its time
window, its cost, the seeded episodes, and the belief an agent plans on.

A task (`TaskDefinition` subclass, one module per task in this package) is defined once: its
`settings` are the rules (time budgets, waits, step limits, when episodes start) that its
registered env takes as defaults and `chronoenv compare` runs with; its `cost` prices an
episode's `Outcome` (lower is better) in every evaluation; it knows which world it runs on
and which part of a forecast it reads, draws episodes from a seed (the same episodes for
every row of a comparison: the costs are paired), builds the planner agent of a belief (the
baseline of `chronoenv train` and the rows of `chronoenv compare`), and runs one episode in
its env to its cost. Episodes are plain dicts of JSON values. This package imports no env:
the envs (`chronoenv.envs`) read their task from it, and the tasks drive an env only through
its Gymnasium interface and the attributes their docstrings name.

A row's belief is `STATIC` (the static planner: no temporal model), `ORACLE` (the act-part
truth) or a `Forecast` of a model; `by_belief` is the one dispatch on it. A task's episodes
start in its `chronoenv.core.timegrid.TimeWindow` (options "start_hours" and "start_days", the
env config keys of the same meaning).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import gymnasium as gym
import numpy as np

from chronoenv.core.forecast import Forecast
from chronoenv.core.models import ORACLE, STATIC
from chronoenv.core.processes import NominalTraversal
from chronoenv.core.timegrid import DAYS, TimeWindow
from chronoenv.core.world import World
from chronoenv.data.worlds import derived
from chronoenv.tasks.hours import START_DAYS, WORKING_HOURS

Belief = str | Forecast  # STATIC, ORACLE or a model's forecast
SEED_BOUND = 2**31 - 1
# How the model rows' agents learn as they act (option "relearn" of the tasks that observe
# edge attempts): "episode", a within-episode belief on the forecast that every failed or
# successful attempt revises (`planners.EdgeBelief`); "daily", every model updated each
# night with the attempts the robot made on earlier act days. The static and oracle rows
# never learn: they are the two ends the models are judged between.
RELEARN = ("episode", "daily")
T = TypeVar("T")

__all__ = [
    "ORACLE",
    "RELEARN",
    "SEED_BOUND",
    "START_DAYS",
    "STATIC",
    "WORKING_HOURS",
    "Belief",
    "EpisodeResult",
    "FrameRecorder",
    "Outcome",
    "TaskDefinition",
    "by_belief",
    "draw_times",
    "env_world",
    "fitting_starts",
    "on_step",
    "reset_seeds",
    "seconds_or_budget",
]


@dataclass(frozen=True)
class Outcome:
    """What a task's cost follows from: the episode's start (unix s), its return (summed
    rewards), whether it met its goal (the last info's "is_success"), and its simulated
    seconds."""

    start_time: float
    episode_return: float
    success: bool
    elapsed: float


@dataclass(frozen=True)
class EpisodeResult:
    """An episode's cost (lower is better), whether its goal was met, the edge attempts the
    robot made ((edge, start time, duration, success); empty for the place tasks) and its
    time span [start, end] (unix s; what the place tasks read the people forecast over)."""

    cost: float
    done: bool
    attempts: tuple[tuple[int, float, float, bool], ...] = ()
    span: tuple[float, float] | None = None


def env_world(env: gym.Env) -> World:
    """The world `env` (a task's env, possibly wrapped) runs on; TypeError for another env."""
    world = getattr(env.unwrapped, "world", None)
    if not isinstance(world, World):
        raise TypeError(f"env {env.unwrapped!r} has no world: not one of the task envs")
    return world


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
            frame = env.render()
            if not isinstance(frame, np.ndarray):
                raise TypeError(
                    f"record needs an env rendering rgb_array, got {type(frame).__name__}"
                )
            self.frames.append((self.count, frame))
        self.count += 1


def on_step(frames: FrameRecorder | None) -> Callable[[gym.Env], None] | None:
    """The per-step callback of `chronoenv.tasks.rollout.rollout` that records `frames`."""
    return None if frames is None else frames.record


class TaskDefinition(ABC):
    """A task (see the module doc). Subclasses set the class attributes and implement the
    abstract methods; options are `default_options` (the `settings` and the compare-only
    `extra_options`) updated by a spec's.
    """

    name: ClassVar[str]
    part: ClassVar[str]  # the forecast part the agents read: "edges" or "people"
    planners: ClassVar[tuple[str, ...]]  # the first is the default
    settings: ClassVar[Mapping[str, Any]]  # the rules: the env's config defaults
    extra_options: ClassVar[Mapping[str, Any]] = {}
    cost_unit: ClassVar[str]

    @property
    def default_options(self) -> dict[str, Any]:
        return {**self.settings, **self.extra_options}

    @staticmethod
    @abstractmethod
    def cost(env: Any, outcome: Outcome) -> float:
        """The episode's cost (lower is better, in `cost_unit`) on the env that ran it
        (unwrapped)."""

    def options(self, given: Mapping | None = None) -> dict:
        """`default_options` updated by `given`; ValueError for an unknown key."""
        merged = self.default_options
        unknown = sorted(set(given or {}) - set(merged))
        if unknown:
            raise ValueError(
                f"unknown option {unknown[0]!r} for task {self.name!r}; options: {sorted(merged)}"
            )
        merged.update(given or {})
        if "relearn" in merged:
            relearn = merged["relearn"]
            if not isinstance(relearn, list | tuple) or not set(relearn) <= set(RELEARN):
                raise ValueError(
                    f"option 'relearn' must be a list of {RELEARN} (empty: none), got {relearn!r}"
                )
            merged["relearn"] = [mode for mode in RELEARN if mode in relearn]
        if merged.get("start_days") not in DAYS:
            raise ValueError(
                f"option 'start_days' must be one of {DAYS}, got {merged.get('start_days')!r}"
            )
        return merged

    def env_settings(self, options: Mapping) -> dict:
        """The env config entries of `options`: the task's settings."""
        return {key: options[key] for key in self.settings}

    def check_planner(self, planner: str) -> None:
        if planner not in self.planners:
            raise ValueError(
                f"unknown planner {planner!r} for task {self.name!r}; planners: {self.planners}"
            )

    def window(self, options: Mapping) -> TimeWindow:
        """The hours the episodes start in (default: the "start_hours" and "start_days"
        options)."""
        return TimeWindow.of(options["start_hours"], options["start_days"], "option 'start_hours'")

    def task_world(self, world: World, world_name: str, options: Mapping) -> World:
        """The world the task's env runs on, from the world built from the name
        `world_name` (default: the same)."""
        return world

    def forecast_scope(self, world_name: str, options: Mapping) -> dict:
        """What decides the forecast a model makes for this task, beyond the world, model
        and step: the part, and whatever changes `task_world`. Equal scopes share one fit."""
        return {"part": self.part}

    def unsupported(self, world: World) -> str | None:
        """Why the task cannot run on `world`, or None if it can."""
        if self.part == "people" and not world.has_people:
            return f"world {world.name!r} has no people process"
        fixed = isinstance(world.traversal, NominalTraversal)
        if self.part == "edges" and fixed and not world.door_edges:
            return (
                f"world {world.name!r} has no time-varying edge process (every attempt "
                "succeeds in a fixed time): no model can differ from another"
            )
        return None

    @abstractmethod
    def draw_episodes(self, env: gym.Env, rng: np.random.Generator, n: int, options: Mapping):
        """`n` episodes (dicts of JSON values) drawn from `rng` for the task's `env`."""

    @abstractmethod
    def make_agent(self, env: gym.Env, belief: Belief, planner: str, options: Mapping):
        """The planner agent of `belief` for `env`: planner `planner`, learning as
        `options.get("relearn")` says (not at all without it)."""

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


def seconds_or_budget(env: Any, outcome: Outcome) -> float:
    """The episode's seconds if it met its goal, else the env's whole time budget."""
    return outcome.elapsed if outcome.success else float(env.settings.time_budget)


def by_belief(
    world: World,
    belief: Belief,
    key: Hashable,
    of_forecast: Callable[[Forecast], T],
    static: Callable[[], T],
    oracle: Callable[[], T],
) -> T:
    """What a row acts on, by its belief: `of_forecast(belief)` for a model's forecast,
    `static()` for `STATIC` and `oracle()` for `ORACLE`; the last two built once per
    (world, key). ValueError for any other belief."""
    if isinstance(belief, Forecast):
        return of_forecast(belief)
    if isinstance(belief, str) and belief in (STATIC, ORACLE):
        build = static if belief == STATIC else oracle
        return derived(world, (belief, key), build)
    raise ValueError(f"belief must be a Forecast, {STATIC!r} or {ORACLE!r}; got {belief!r}")


def fitting_starts(times: np.ndarray, clock: Any, window: TimeWindow, seconds: float) -> np.ndarray:
    """Which of `times` an episode of `seconds` may start at (bool per time): in `window` on
    the world's clock (`clock.timezone`), with the whole episode inside the act part
    [clock.start, clock.end)."""
    inside = window.contains(times, clock.timezone)
    return (times >= clock.start) & (times + seconds <= clock.end) & inside


def draw_times(rng: np.random.Generator, candidates: np.ndarray, n: int) -> np.ndarray:
    """`n` times drawn uniformly (with replacement) from `candidates`; ValueError if empty."""
    if candidates.size == 0:
        raise ValueError("no episode start time fits the task's window in the act part")
    return candidates[rng.integers(0, candidates.size, n)]


def reset_seeds(rng: np.random.Generator, n: int) -> list[int]:
    """`n` env reset seeds: the truth's realisation of each episode."""
    return [int(s) for s in rng.integers(0, SEED_BOUND, n)]
