"""The day schedule ("schedule", env "chronoenv/TaskDay-v0"): a working day of `n_tasks` tasks
at random nodes with random windows, durations and priorities.

Each step the agent picks the next task (or waits `wait_seconds`); the robot travels to the
task's node on the truth by its planner's routes, replanned after every edge attempt, waits
for the window and does the task if it can finish before the close (see `TaskDayEnv`). The
planner agent (`DayAgent`) does the first task of the best schedule (`planners.schedule_day`)
of the tasks still open, replanned every step, on its belief's planner; in `chronoenv
compare` the robot's routes follow the same planner (`TaskDayEnv.use_planner`).

Learning (option "relearn"): with "episode" a model row's planner plans on an `EdgeBelief`
that the env revises after every attempt of the day; with "daily" the attempts of the day
(`info["attempts"]` at its end) update the model each night.

Cost (lower is better): the priority of the tasks not done in their windows + the time from
the start to the end of the last step, as a fraction of the day (`day_hours`): one missed
unit of priority weighs more than the whole day's time, as in the scheduler's objective.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from chronoenv.core.timegrid import TimeWindow
from chronoenv.tasks.definition import (
    RELEARN,
    START_DAYS,
    EpisodeResult,
    Outcome,
    TaskDefinition,
    draw_times,
    on_step,
    reset_seeds,
)
from chronoenv.tasks.navigation import RETRY_COSTS, learns, row_planner
from chronoenv.tasks.rollout import rollout
from planners import TimeDependentPlanner, TimedTask, current_node, schedule_day

__all__ = ["DayAgent", "DayScheduleTask", "missed_priority_and_day"]


def missed_priority_and_day(env: Any, outcome: Outcome) -> float:
    """The priority missed plus the fraction of the working day the episode used."""
    return float(env.missed_priority) + outcome.elapsed / float(env.settings.day_seconds)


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
            TimedTask(nodes[int(t["node"])], t["opens"], t["closes"], t["duration"], t["priority"])
            for t in day
        ]
        if not tasks:
            return wait
        plan = schedule_day(self.planner, tasks, nodes[current_node(obs, info)], info["sim_time"])
        return int(open_tasks[plan.order[0]]) if plan.order else wait


class DayScheduleTask(TaskDefinition):
    """A working day of tasks (see the module doc). Runs in `chronoenv/TaskDay-v0`, whose
    env reads `day_starts`, `start_nodes` and `use_planner`."""

    name = "schedule"
    part = "edges"
    planners = ("expected",)
    cost_unit = "missed priority + day fraction"
    settings: ClassVar[Mapping[str, Any]] = MappingProxyType(
        {
            "n_tasks": 8,
            "start_hour": 8.0,
            "day_hours": 10.0,
            "window_hours": [0.25, 0.75],
            "task_minutes": [5.0, 15.0],
            "max_priority": 3,
            "start_days": START_DAYS,
            "wait_seconds": 300.0,
            "max_steps": 200,
        }
    )
    extra_options: ClassVar[Mapping[str, Any]] = MappingProxyType({"relearn": list(RELEARN)})
    cost = staticmethod(missed_priority_and_day)

    def window(self, options) -> TimeWindow:
        start = float(options["start_hour"])
        end = start + float(options["day_hours"])
        return TimeWindow(start, end, options["start_days"] == "weekdays")

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        """A working day's start and start node; the env draws its tasks from the seed."""
        day = env.unwrapped
        times = draw_times(rng, day.day_starts, n)
        nodes = day.start_nodes[rng.integers(0, day.start_nodes.size, n)]
        return [
            {"start_time": float(t), "start_node": int(node), "seed": seed}
            for t, node, seed in zip(times, nodes, reset_seeds(rng, n), strict=True)
        ]

    def make_agent(self, env, belief, planner, options) -> DayAgent:
        self.check_planner(planner)
        world, cost = env.unwrapped.world, RETRY_COSTS[planner]
        return DayAgent(row_planner(world, belief, cost, learns(options)))

    def run_episode(self, env, agent, episode, options, frames=None) -> EpisodeResult:
        """The day in the env (its tasks drawn from the seed, or the episode's "tasks"), the
        robot's routes on the planner agent's planner (the env's own for any other agent)."""
        env.unwrapped.use_planner(agent.planner if isinstance(agent, DayAgent) else None)
        reset = {
            key: episode[key] for key in ("start_time", "start_node", "tasks") if key in episode
        }
        result = rollout(env, agent, episode["seed"], reset, on_step(frames))
        return EpisodeResult(result.cost, result.success, tuple(result.info["attempts"]))
