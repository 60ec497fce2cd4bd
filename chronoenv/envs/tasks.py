"""What the env tasks share: an episode's `Outcome`, the `EnvTask` each env module declares
(its id, settings and cost) and the cost functions the tasks use.

An env module declares its task once, at module level, as `TASK = EnvTask(...)`:
`chronoenv.envs` registers each env from its table `REGISTRATIONS` and lists the tasks in
`ENV_TASKS`, which checks each declaration against its registration. A task's `settings`
are the env config entries that define it (time budget, waits, when episodes start); they
are the registered env's defaults, and `chronoenv compare` runs its tasks with the same
values, so `chronoenv train`, `evaluate_agent` and `compare` score the same task the same
way. Its `cost` (lower is better, in `cost_unit`) follows from an episode's `Outcome`; each
env's docstring says what its cost is.

This module imports no env: the envs read their `EnvTask` from it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = [
    "START_DAYS",
    "WORKING_HOURS",
    "EnvTask",
    "Outcome",
    "missed_priority_and_day",
    "seconds_or_budget",
    "shift_shortfall",
]

# Hours (UTC) in which the synthetic office's doors are open: when searches and navigation
# episodes start.
WORKING_HOURS = (8.0, 18.0)
# The days every task's episodes start on (its "start_days" setting).
START_DAYS = "weekdays"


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
class EnvTask:
    """The task of a registered env (see the module doc).

    `env_id`, `entry_point` and `vector_entry_point` repeat the env's line in
    `chronoenv.envs.REGISTRATIONS`; `chronoenv.envs.ENV_TASKS` refuses a declaration that
    disagrees with it.

    Attributes
    ----------
    env_id : str
        The Gymnasium id.
    name : str
        The task's name in `chronoenv compare`.
    entry_point : str
        "module:Class" of the env.
    settings : Mapping
        The env config entries that define the task: the env's defaults.
    cost_unit : str
        What the cost measures.
    cost : callable
        `cost(env, outcome) -> float` on the env that ran the episode (unwrapped).
    vector_entry_point : str or None
        "module:Class" of a native vector env (None: Gymnasium's vector wrappers).
    """

    env_id: str
    name: str
    entry_point: str
    settings: Mapping[str, Any]
    cost_unit: str
    cost: Callable[[Any, Outcome], float]
    vector_entry_point: str | None = None


def seconds_or_budget(env: Any, outcome: Outcome) -> float:
    """The episode's seconds if it met its goal, else the env's whole time budget."""
    return outcome.elapsed if outcome.success else float(env.settings.time_budget)


def shift_shortfall(env: Any, outcome: Outcome) -> float:
    """The shift's upper bound minus the episode's return: the person-slots missed."""
    return float(env.shift_bound(outcome.start_time)) - outcome.episode_return


def missed_priority_and_day(env: Any, outcome: Outcome) -> float:
    """The priority missed plus the fraction of the working day the episode used."""
    return float(env.missed_priority) + outcome.elapsed / float(env.settings.day_seconds)
