"""The settings of the tasks whose episodes run against a time budget (TopoNav and
PersonSearch): the budget in seconds and in steps, the window drawn episodes start in, and
the reward's scale and invalid-action penalty, each declared and checked once.

Caps, checked when the env is made (before anything of the episode is built): `max_steps`
at most MAX_STEPS (a million steps; an episode also ends at its time budget, so more is no
limit at all), `time_budget` at most MAX_TIME_BUDGET seconds (a year; recorded and built-in
worlds act over days or weeks). `step_limit` is the check of every env's "max_steps"."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from chronoenv.core.timegrid import TimeWindow
from chronoenv.envs.common import option, window_option
from chronoenv.utils.checks import non_negative_number, positive_int, positive_number

MAX_STEPS = 10**6
MAX_TIME_BUDGET = 366 * 24 * 3600.0


def step_limit(value: Any, name: str) -> int:
    """`value` as a step count in 1 .. MAX_STEPS, else ValueError naming `name`."""
    steps = positive_int(value, name)
    if steps > MAX_STEPS:
        raise ValueError(f"{name} must be at most {MAX_STEPS} steps (the cap), got {steps}")
    return steps


def budget_seconds(value: Any, name: str) -> float:
    """`value` as seconds in (0, MAX_TIME_BUDGET], else ValueError naming `name`."""
    seconds = positive_number(value, name)
    if seconds > MAX_TIME_BUDGET:
        raise ValueError(
            f"{name} must be at most {MAX_TIME_BUDGET:g} s (a year, the cap), got {seconds:g}"
        )
    return seconds


# kw_only: a task's own fields without defaults may follow these fields with defaults.
@dataclass(frozen=True, kw_only=True)
class EpisodeSettings:
    """The keys a budgeted task shares, checked; a task's settings class extends it.

    Attributes
    ----------
    time_budget : float
        Seconds an episode may last, at most MAX_TIME_BUDGET.
    max_steps : int
        Steps an episode may last, at most MAX_STEPS.
    start_hours : (float, float) or None
        Hours [first, last) of the world's local day within which drawn episodes start
        (None: any hour).
    start_days : str
        "weekdays" or "all": the days drawn episodes start on.
    reward_scale : float
        Reward per second of the step (minus; 1/60: minus minutes).
    invalid_action_penalty : float
        Charged for an invalid action.
    """

    time_budget: float
    max_steps: int
    start_hours: tuple[float, float] | None
    start_days: str
    reward_scale: float = 1 / 60
    invalid_action_penalty: float = 1.0

    @staticmethod
    def episode_fields(config: Mapping) -> dict[str, Any]:
        """These fields from `config`, checked (ValueError naming the key), as keyword
        arguments of a task's settings class."""
        window = window_option(config, "start_hours", "start_days")
        return {
            "time_budget": option(config, "time_budget", budget_seconds),
            "max_steps": option(config, "max_steps", step_limit),
            "start_hours": None if config["start_hours"] is None else window.hours,
            "start_days": config["start_days"],
            "reward_scale": option(config, "reward_scale", positive_number),
            "invalid_action_penalty": option(config, "invalid_action_penalty", non_negative_number),
        }

    @property
    def start_window(self) -> TimeWindow:
        return TimeWindow.of(self.start_hours, self.start_days)
