"""The planner an RL agent of each env is measured against, on the agent's own forecast: the
planner agent of the env's task (`chronoenv.tasks`), the same one `chronoenv compare` runs
for a model row, without learning.

- TopoNav: `planners.NavigationAgent` on the time-dependent planner (expected time with
  retries) of the env's forecast;
- InfoTerminal: `planners.ShiftAgent`, the whole shift by `planners.ShiftPlanner` on the
  forecast's people and the env's travel table;
- PersonSearch: `planners.SearchAgent`, `planners.SearchPolicy` on the forecast's people
  with static travel times;
- TaskDay: `chronoenv.tasks.day.DayAgent`, `planners.schedule_day` on the forecast's
  planner, replanned at every step over the tasks still open.

Every planner sees what the agent sees (the env's configured predictor), never the truth
unless the predictor is "oracle".
"""

from __future__ import annotations

import gymnasium as gym

from chronoenv.core.forecast import Forecast
from chronoenv.envs import ENV_TASKS
from chronoenv.envs.info_terminal import TASK as TERMINAL
from chronoenv.envs.person_search import TASK as SEARCH
from chronoenv.envs.task_day import TASK as DAY
from chronoenv.envs.topo_nav import TASK as NAV
from chronoenv.tasks.catalog import task_named
from chronoenv.tasks.rollout import Agent

TOPO_NAV, INFO_TERMINAL, PERSON_SEARCH, TASK_DAY = (
    task.env_id for task in (NAV, TERMINAL, SEARCH, DAY)
)


def planner_agent(env_id: str, env: gym.Env) -> Agent:
    """The planner baseline of `env_id` for `env` (made with the agent's config)."""
    if env_id not in ENV_TASKS:
        raise ValueError(f"no planner baseline for env id {env_id!r}")
    task = task_named(ENV_TASKS[env_id].name)
    forecast = getattr(env.unwrapped, "forecast", None)
    if not isinstance(forecast, Forecast):
        raise TypeError(f"env {env.unwrapped!r} has no forecast: not a chronoenv env")
    return task.make_agent(env, forecast, task.planners[0], {})
