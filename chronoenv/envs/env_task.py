"""The `EnvTask` each env module declares: its registration (id and entry points) and the
task it runs, one of `chronoenv.tasks`.

An env module declares its task once, at module level, as `TASK = EnvTask(...)`:
`chronoenv.envs` registers each env from its table `REGISTRATIONS` and lists the tasks in
`ENV_TASKS`, which checks each declaration against its registration. The task's rules, cost
and episodes are defined once, in `chronoenv.tasks` (`TaskDefinition`); an `EnvTask` takes its
`name`, `settings` (the env config entries that define the task: the registered env's
defaults), `cost_unit` and `cost` from that definition, so `chronoenv train`,
`evaluate_agent` and `compare` score the same task the same way.

This module imports nothing of chronoenv (registering the ids loads no env, task, world or
model): the envs read their `EnvTask` from it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["EnvTask"]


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
        `cost(env, outcome) -> float` on the env that ran the episode (unwrapped), outcome a
        `chronoenv.tasks.definition.Outcome`.
    vector_entry_point : str or None
        "module:Class" of a native vector env (None: Gymnasium's vector wrappers).
    """

    env_id: str
    name: str
    entry_point: str
    settings: Mapping[str, Any]
    cost_unit: str
    cost: Callable[[Any, Any], float]
    vector_entry_point: str | None = None

    @classmethod
    def of(
        cls, task: Any, env_id: str, entry_point: str, vector_entry_point: str | None = None
    ) -> EnvTask:
        """The declaration of an env that runs `task` (a `chronoenv.tasks` definition): its
        name, settings, cost unit and cost are the task's."""
        return cls(
            env_id=env_id,
            name=task.name,
            entry_point=entry_point,
            settings=task.settings,
            cost_unit=task.cost_unit,
            cost=task.cost,
            vector_entry_point=vector_entry_point,
        )
