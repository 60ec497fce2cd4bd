"""The planner an RL agent of each env is measured against, on the agent's own forecast.

- TopoNav: `planners.NavigationAgent` on the time-dependent planner (expected time with
  retries) of the env's forecast;
- InfoTerminal: `planners.ShiftAgent`, the whole shift by `planners.ShiftPlanner` on the
  forecast's people and the env's travel table;
- PersonSearch: `planners.SearchAgent`, `planners.SearchPolicy` on the forecast's people
  with static travel times;
- TaskDay: `DayAgent`, `planners.schedule_day` on the forecast's planner, replanned at
  every step over the tasks still open.

Every planner sees what the agent sees (the env's configured predictor), never the truth
unless the predictor is "oracle".
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from chronoenv.envs.info_terminal import TASK as TERMINAL
from chronoenv.envs.person_search import TASK as SEARCH
from chronoenv.envs.rollout import Agent
from chronoenv.envs.task_day import TASK as DAY
from chronoenv.envs.topo_nav import TASK as NAV
from planners.agents import NavigationAgent, SearchAgent, ShiftAgent, current_node
from planners.placement import ShiftPlanner
from planners.schedule import Task, schedule_day
from planners.search import SearchPolicy
from planners.static import static_planner
from planners.td_dijkstra import TimeDependentPlanner

TOPO_NAV, INFO_TERMINAL, PERSON_SEARCH, TASK_DAY = (
    task.env_id for task in (NAV, TERMINAL, SEARCH, DAY)
)


class DayAgent:
    """TaskDay: the first task of the best schedule (`planners.schedule_day`) of the tasks
    still open (`info["open_tasks"]`, the day's `info["tasks"]`) from the robot's node and
    time; waits when the schedule is empty or its first task is masked."""

    def __init__(self, planner: TimeDependentPlanner):
        if not isinstance(planner, TimeDependentPlanner):
            raise ValueError(f"planner must be a TimeDependentPlanner, got {type(planner)}")
        self.planner = planner

    def act(self, obs, info: Mapping) -> int:
        mask = np.asarray(info["action_mask"]).astype(bool)
        wait = mask.shape[0] - 1
        open_tasks = np.flatnonzero(np.asarray(info["open_tasks"]) & mask[:wait])
        nodes = self.planner.arrays.nodes
        day = [info["tasks"][i] for i in open_tasks.tolist()]
        tasks = [
            Task(nodes[int(t["node"])], t["opens"], t["closes"], t["duration"], t["priority"])
            for t in day
        ]
        if not tasks:
            return wait
        plan = schedule_day(self.planner, tasks, nodes[current_node(obs, info)], info["sim_time"])
        return int(open_tasks[plan.order[0]]) if plan.order else wait


def planner_agent(env_id: str, env: gym.Env) -> Agent:
    """The planner baseline of `env_id` for `env` (made with the agent's config)."""
    task: Any = env.unwrapped
    if env_id == TOPO_NAV:
        return NavigationAgent(TimeDependentPlanner(task.world, task.forecast))
    if env_id == TASK_DAY:
        return DayAgent(task.planner)
    if env_id == INFO_TERMINAL:
        settings = task.settings
        shift = ShiftPlanner(
            task.forecast,
            task.places.travel,
            settings.slot_seconds,
            settings.travel_cost_per_second,
        )
        return ShiftAgent(shift, settings.n_slots)
    if env_id == PERSON_SEARCH:
        return SearchAgent(SearchPolicy(static_planner(task.world), task.forecast))
    raise ValueError(f"no planner baseline for env id {env_id!r}")
