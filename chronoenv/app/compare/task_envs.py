"""The tasks of `chronoenv compare` by name (each defined once in `chronoenv.tasks`), and the
env a task's trials run in: the task's registered env, with the task's options."""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym

from chronoenv.app.compare.specs import WorldSpec
from chronoenv.core.models import STATIC
from chronoenv.envs import ENV_IDS, ENV_TASKS
from chronoenv.tasks.catalog import TASK_NAMES, TASKS, TaskDefinition, task_named

__all__ = ["TASKS", "TASK_NAMES", "env_id_of", "make_env", "task_named"]


def env_id_of(task: TaskDefinition) -> str:
    """The id of the registered env that runs `task`."""
    for env_id in ENV_IDS:
        if ENV_TASKS[env_id].name == task.name:
            return env_id
    raise ValueError(f"no registered env runs task {task.name!r}")


def make_env(
    task: TaskDefinition,
    world: WorldSpec,
    options: Mapping,
    step: float,
    render_mode: str | None = None,
    predictor=STATIC,
) -> gym.Env:
    """The task's registered env on `world` with the task's `options`, showing `predictor`'s
    forecast (default static: the agents plan on their own belief, and the env's truth
    scores them)."""
    config = {
        "world": world.name,
        "world_options": world.world_options,
        "data_dir": world.data_dir,
        "predictor": predictor,
        "forecast_step": step,
        **task.env_settings(options),
    }
    return gym.make(env_id_of(task), config=config, render_mode=render_mode)
