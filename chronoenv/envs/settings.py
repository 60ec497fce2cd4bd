"""The settings of the tasks whose episodes run against a time budget (TopoNav and
PersonSearch): the budget in seconds and in steps, the window drawn episodes start in, and
the reward's scale and invalid-action penalty, each declared and checked once."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from chronoenv.core.timegrid import TimeWindow
from chronoenv.envs.common import option, window_option
from chronoenv.utils.checks import non_negative_number, positive_int, positive_number


# kw_only: a task's own fields without defaults may follow these fields with defaults.
@dataclass(frozen=True, kw_only=True)
class EpisodeSettings:
    """The keys a budgeted task shares, checked; a task's settings class extends it.

    Attributes
    ----------
    time_budget : float
        Seconds an episode may last.
    max_steps : int
        Steps an episode may last.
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
            "time_budget": option(config, "time_budget", positive_number),
            "max_steps": option(config, "max_steps", positive_int),
            "start_hours": None if config["start_hours"] is None else window.hours,
            "start_days": config["start_days"],
            "reward_scale": option(config, "reward_scale", positive_number),
            "invalid_action_penalty": option(config, "invalid_action_penalty", non_negative_number),
        }

    @property
    def start_window(self) -> TimeWindow:
        return TimeWindow.of(self.start_hours, self.start_days)
