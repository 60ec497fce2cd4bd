"""The `EnvTask` each env module declares: its registration (id, entry points, rank) and the
task it runs, one of `chronoenv.tasks`.

An env module declares its task once, at module level, as `TASK = EnvTask(...)`:
`chronoenv.envs` registers every module of the package that does (`chronoenv.envs.discovery`)
and lists them in `ENV_TASKS`. The task's rules, cost and episodes are defined once, in
`chronoenv.tasks` (`TaskDefinition`); an `EnvTask` takes its `name`, `settings` (the env
config entries that define the task: the registered env's defaults), `cost_unit` and `cost`
from that definition, so `chronoenv train`, `evaluate_agent` and `compare` score the same
task the same way.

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

    `env_id`, `entry_point`, `vector_entry_point` and `table_rank` are written as literals
    in the declaration: `chronoenv.envs` reads them without importing the env module.

    Attributes
    ----------
    env_id : str
        The Gymnasium id.
    name : str
        The task's name in `chronoenv compare`.
    entry_point : str
        "module:Class" of the env.
    table_rank : int
        Where lists of the envs (`ENV_IDS`) and compare's tables put it: ascending.
    settings : Mapping
        The env config entries that define the task: the env's defaults.
    cost_unit : str
        What the cost measures.
    cost : callable
        `cost(env, outcome) -> float` on the env that ran the episode (unwrapped), outcome a
        `chronoenv.tasks.base.Outcome`.
    vector_entry_point : str or None
        "module:Class" of a native vector env (None: Gymnasium's vector wrappers).
    """

    env_id: str
    name: str
    entry_point: str
    table_rank: int
    settings: Mapping[str, Any]
    cost_unit: str
    cost: Callable[[Any, Any], float]
    vector_entry_point: str | None = None
