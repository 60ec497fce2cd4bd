"""The chronoenv Gymnasium environments, registered on import.

`REGISTRATIONS` is the one table of the envs: each line is the keyword arguments of one
`gymnasium.register` call (the id, the entry point, and the native vector env where there
is one). `ENV_IDS` lists its ids in table order, the order lists and compare's tables show
them in; `ENV_TASKS[env_id]` is the `TASK = EnvTask(...)` that the module of the env's
entry point declares (see `chronoenv.envs.env_task`), imported when it is first read, so
importing this package loads no env module, world or model.

A new env is its module, its test and its line in `REGISTRATIONS`.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Iterator, Mapping
from typing import NamedTuple

from gymnasium.envs.registration import register, registry

from chronoenv.envs.env_task import EnvTask


class Registration(NamedTuple):
    """The arguments of one `gymnasium.register` call."""

    id: str
    entry_point: str
    vector_entry_point: str | None = None


REGISTRATIONS = (
    Registration(
        "chronoenv/TopoNav-v0",
        "chronoenv.envs.topo_nav:TopoNavEnv",
        "chronoenv.envs.vector_topo_nav:VectorTopoNavEnv",
    ),
    Registration("chronoenv/InfoTerminal-v0", "chronoenv.envs.info_terminal:InfoTerminalEnv"),
    Registration("chronoenv/PersonSearch-v0", "chronoenv.envs.person_search:PersonSearchEnv"),
    Registration("chronoenv/TaskDay-v0", "chronoenv.envs.task_day:TaskDayEnv"),
)


class EnvTasks(Mapping[str, EnvTask]):
    """The task of each registered env by id, in table order; reading one imports the module
    of its entry point (once) and returns that module's `TASK`, checked against the
    registration."""

    def __init__(self, registrations: Iterable[Registration]):
        self._registrations = {r.id: r for r in registrations}

    def __getitem__(self, env_id: str) -> EnvTask:
        registration = self._registrations[env_id]
        module = registration.entry_point.partition(":")[0]
        task = getattr(importlib.import_module(module), "TASK", None)
        declared = None
        if isinstance(task, EnvTask):
            declared = Registration(task.env_id, task.entry_point, task.vector_entry_point)
            if declared == registration:
                return task
        raise ValueError(
            f"{module}.TASK is not the EnvTask of {env_id!r} as registered: it declares "
            f"{declared}, the registration is {registration}"
        )

    def __contains__(self, env_id: object) -> bool:
        return env_id in self._registrations  # without importing the env's module

    def __iter__(self) -> Iterator[str]:
        return iter(self._registrations)

    def __len__(self) -> int:
        return len(self._registrations)

    def __repr__(self) -> str:
        return f"EnvTasks({list(self._registrations)})"


ENV_IDS = tuple(registration.id for registration in REGISTRATIONS)
ENV_TASKS = EnvTasks(REGISTRATIONS)

for _registration in REGISTRATIONS:
    if _registration.id not in registry:
        register(**_registration._asdict())

__all__ = ["ENV_IDS", "ENV_TASKS", "REGISTRATIONS", "EnvTasks", "Registration"]
