"""The tasks by name: `TASKS`, `TASK_NAMES` and `task_named`."""

from __future__ import annotations

from chronoenv.tasks.day import DayScheduleTask
from chronoenv.tasks.definition import TaskDefinition
from chronoenv.tasks.navigation import NavigationTask
from chronoenv.tasks.search import SearchTask
from chronoenv.tasks.terminal import TerminalTask

TASKS: dict[str, TaskDefinition] = {
    task.name: task for task in (NavigationTask(), TerminalTask(), SearchTask(), DayScheduleTask())
}
TASK_NAMES = tuple(TASKS)

__all__ = [
    "TASKS",
    "TASK_NAMES",
    "DayScheduleTask",
    "NavigationTask",
    "SearchTask",
    "TaskDefinition",
    "TerminalTask",
    "task_named",
]


def task_named(name: str) -> TaskDefinition:
    """The task called `name`; ValueError naming the known ones otherwise."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; tasks: {', '.join(TASK_NAMES)}")
    return TASKS[name]
