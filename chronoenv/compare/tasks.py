"""The tasks of `chronoenv compare` by name (see `navigation` and `places` for each one's
episodes, agents and cost)."""

from __future__ import annotations

from .navigation import NavTask, ScheduleTask
from .places import SearchTask, TerminalTask
from .task_base import Task

TASKS: dict[str, Task] = {
    task.name: task for task in (NavTask(), TerminalTask(), SearchTask(), ScheduleTask())
}
TASK_NAMES = tuple(TASKS)

__all__ = ["TASKS", "TASK_NAMES", "task_named"]


def task_named(name: str) -> Task:
    """The task called `name`; ValueError naming the known ones otherwise."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; tasks: {', '.join(TASK_NAMES)}")
    return TASKS[name]
