"""The task of each registered env, once: its settings and its cost.

`ENV_TASKS[env_id]` says what an episode of the env is for. Its `settings` are the env
config entries that define the task (time budget, waits, when episodes start); they are the
registered env's defaults, and `chronoenv compare` runs its tasks with the same values, so
`chronoenv train`, `evaluate_agent` and `compare` score the same task the same way. Its
`cost` (lower is better, in `cost_unit`) follows from an episode's `Outcome`:

- "nav" (TopoNav): seconds from the start to the goal; the whole `time_budget` when the
  episode ends without reaching it (budget, the act part's end, `max_steps`). Episodes start
  on weekdays between 08:00 and 18:00 UTC, when the synthetic office's doors are open.
- "terminal" (InfoTerminal): person-slots missed: the shift's upper bound (the most people
  any place holds in each slot, summed over the slots, ignoring travel:
  `InfoTerminalEnv.shift_bound`) minus the return (people served less the travel charge and
  penalties). It is >= 0 for every policy, 0 only for one that always stands at the
  busiest place without travelling. Shifts fall on weekdays.
- "search" (PersonSearch): seconds until the person is found; the whole `time_budget` if
  never. Searches start on weekdays between 08:00 and 18:00 UTC.
- "schedule" (TaskDay): the priority of the day's tasks not done in their windows plus the
  fraction of the working day used (`TaskDayEnv.missed_priority`; one missed unit of
  priority weighs more than the whole day's time, as in `chronoenv compare`'s "schedule"
  task). Working days start at 08:00 UTC on weekdays and last 10 h.

This module imports no env: the envs read their task from it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

__all__ = ["DAY", "ENV_TASKS", "NAV", "SEARCH", "TERMINAL", "EnvTask", "Outcome"]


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

    Attributes
    ----------
    env_id : str
        The Gymnasium id.
    name : str
        The task's name in `chronoenv compare`.
    entry_point : str
        "module:Class" of the env (a string: registering loads no env module).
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


WORKING_HOURS = (8.0, 18.0)

NAV = EnvTask(
    env_id="chronoenv/TopoNav-v0",
    name="nav",
    entry_point="chronoenv.envs.topo_nav:TopoNavEnv",
    vector_entry_point="chronoenv.envs.vector_topo_nav:VectorTopoNavEnv",
    settings=MappingProxyType(
        {
            "time_budget": 7200.0,
            "wait_seconds": 10.0,
            "max_steps": 2000,
            "start_hours": WORKING_HOURS,
            "start_days": "weekdays",
        }
    ),
    cost_unit="seconds to the goal",
    cost=seconds_or_budget,
)
TERMINAL = EnvTask(
    env_id="chronoenv/InfoTerminal-v0",
    name="terminal",
    entry_point="chronoenv.envs.info_terminal:InfoTerminalEnv",
    settings=MappingProxyType(
        {
            "shift_start_hour": 8.0,
            "shift_hours": 10.0,
            "slot_minutes": 30.0,
            "travel_cost_per_second": 1 / 600,
            "start_days": "weekdays",
        }
    ),
    cost_unit="person-slots missed",
    cost=shift_shortfall,
)
SEARCH = EnvTask(
    env_id="chronoenv/PersonSearch-v0",
    name="search",
    entry_point="chronoenv.envs.person_search:PersonSearchEnv",
    settings=MappingProxyType(
        {
            "time_budget": 3600.0,
            "look_seconds": 30.0,
            "max_steps": 1000,
            "start_hours": WORKING_HOURS,
            "start_days": "weekdays",
        }
    ),
    cost_unit="seconds to find the person",
    cost=seconds_or_budget,
)
DAY = EnvTask(
    env_id="chronoenv/TaskDay-v0",
    name="schedule",
    entry_point="chronoenv.envs.task_day:TaskDayEnv",
    settings=MappingProxyType(
        {
            "n_tasks": 8,
            "start_hour": 8.0,
            "day_hours": 10.0,
            "window_hours": [0.25, 0.75],
            "task_minutes": [5.0, 15.0],
            "max_priority": 3,
            "start_days": "weekdays",
        }
    ),
    cost_unit="missed priority + day fraction",
    cost=missed_priority_and_day,
)
ENV_TASKS: dict[str, EnvTask] = {task.env_id: task for task in (NAV, TERMINAL, SEARCH, DAY)}
