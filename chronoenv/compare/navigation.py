"""The tasks that move a robot across the map in the TopoNav env: one route ("nav"), and a day
of tasks with time windows ("schedule").

Both read the edge part of a forecast through a `planners.TimeDependentPlanner` (expected
time with retries, or its CVaR for the risk-averse "cvar" planner), and both run in the
registered env "chronoenv/TopoNav-v0", whose act-part truth realises every attempt: the
forecast only decides what the robot tries. Both run with the env task's settings
(`chronoenv.envs.topo_nav.TASK`: the env's defaults); the planners plan continuous waits, and
the env's wait action lasts `wait_seconds` (10 s: 60 s overshot a door's opening by up to
a minute, which made even the oracle slower than the static planner on the synthetic
office).

Learning (option "relearn", `RELEARN`): with "episode" a model row's planner plans on an
`EdgeBelief` around its forecast that the agent revises after every attempt (a failed attempt
costs the world's timeout, estimated as the median duration of the learn part's failed
attempts, `failure_seconds`); the belief starts afresh with every episode (and every
scheduled day).

Costs (lower is better):
- nav: the env's task cost (`chronoenv.envs.topo_nav.TASK`): seconds from the start until the
  goal is reached; an episode that does not reach it within `time_budget` (or
  `max_steps`) costs `time_budget`.
- schedule: the tasks are planned by `planners.schedule_day` on the row's planner, then
  executed on the truth in the planned order: the robot drives to each task's node
  (`planners.NavigationAgent`, one TopoNav leg per move), waits for the window to open,
  and does the task if it can finish before the window closes (else it skips it). Cost =
  the priority of the tasks not done (left out or skipped) + the time from the start to the
  end of the last task done, as a fraction of the day (`day_hours`): one missed unit of
  priority weighs more than the whole day's time, as in the scheduler's own objective.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

import chronoenv.envs  # noqa: F401  (registers the envs)
from chronoenv.envs.base import daily_starts, fitting_starts
from chronoenv.envs.rollout import rollout
from chronoenv.envs.task_day import TASK as TASK_DAY
from chronoenv.envs.topo_nav import TASK as NAV
from chronoenv.timegrid import HOUR, TimeWindow
from chronoenv.world import World
from chronoenv.worlds import derived
from planners import (
    EdgeBelief,
    NavigationAgent,
    RetryCost,
    TimeDependentPlanner,
    oracle_planner,
    schedule_day,
    static_planner,
)
from planners import Task as TimedTask

from .specs import WorldSpec
from .task_base import (
    RELEARN,
    STATIC,
    Belief,
    EpisodeResult,
    Task,
    by_belief,
    draw_times,
    on_step,
    reset_seeds,
)

RETRY_COSTS = {"expected": RetryCost(), "cvar": RetryCost("cvar", 0.9)}


def failure_seconds(world: World) -> float | None:
    """What a failed attempt costs the robot: the median duration of the learn part's failed
    attempts (None when none failed); computed once per world."""

    def build() -> float | None:
        samples = [world.edge_samples(e) for e in range(len(world.edges))]
        failed = np.concatenate([d[~s] for _, d, s in samples])
        return float(np.median(failed)) if failed.size else None

    return derived(world, "failure seconds", build)


def row_planner(
    world: World, belief: Belief, cost: RetryCost, learn: bool = False
) -> TimeDependentPlanner:
    """The route planner of a row: static, oracle (cached per world) or on a forecast (on
    an `EdgeBelief` around it when `learn`)."""

    def of_forecast(forecast) -> TimeDependentPlanner:
        if not learn:
            return TimeDependentPlanner(world, forecast, cost)
        edges = EdgeBelief(forecast, failure_duration=failure_seconds(world))
        return TimeDependentPlanner(world, forecast, cost, belief=edges)

    return by_belief(
        world,
        belief,
        ("planner", cost),
        of_forecast,
        lambda: static_planner(world, cost),
        lambda: oracle_planner(world, cost=cost),
    )


def _learns(options: Mapping) -> bool:
    return "episode" in options["relearn"]


def topo_nav_env(task: Task, world, step, render_mode, predictor, settings: Mapping) -> gym.Env:
    """The TopoNav env that scores a nav or schedule task with the env config `settings`,
    its edges coloured by the truth."""
    config = {**task.env_config(world, step, predictor), **settings, "render_edges": "truth"}
    return gym.make(NAV.env_id, config=config, render_mode=render_mode)


class NavTask(Task):
    """One route from a start node to a goal, starting at a time inside the window."""

    name = "nav"
    part = "edges"
    planners = tuple(RETRY_COSTS)
    cost_unit = NAV.cost_unit
    default_options: ClassVar[Mapping[str, Any]] = {**NAV.settings, "relearn": list(RELEARN)}

    def make_env(
        self, world: WorldSpec, options, step, render_mode=None, predictor=STATIC
    ) -> gym.Env:
        settings = {key: options[key] for key in NAV.settings}
        return topo_nav_env(self, world, step, render_mode, predictor, settings)

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        nav = env.unwrapped
        clock, layout, settings = nav.clock, nav.layout, nav.settings
        fits = fitting_starts(clock.times, clock, settings.start_window, settings.time_budget)
        times = draw_times(rng, clock.times[fits], n)
        starts = layout.start_nodes[rng.integers(0, layout.start_nodes.size, n)]
        episodes = []
        for t, start, seed in zip(times, starts, reset_seeds(rng, n), strict=True):
            reachable = layout.reachable[start]
            goal = reachable[rng.integers(0, reachable.size)]
            episodes.append(
                {"start_time": float(t), "start_node": int(start), "goal": int(goal), "seed": seed}
            )
        return episodes

    def make_agent(self, env, belief, planner, options) -> NavigationAgent:
        self.check_planner(planner)
        world, cost = env.unwrapped.world, RETRY_COSTS[planner]
        return NavigationAgent(row_planner(world, belief, cost, _learns(options)))

    def run_episode(self, env, agent, episode, options, frames=None) -> EpisodeResult:
        reset = {k: episode[k] for k in ("start_time", "start_node", "goal")}
        agent.forget()
        result = rollout(env, agent, episode["seed"], reset, on_step(frames))
        agent.observe(result.info)
        return EpisodeResult(result.cost, result.success, tuple(agent.attempts))


class ScheduleTask(Task):
    """A day of `n_tasks` tasks at random nodes with random windows, durations, priorities."""

    name = "schedule"
    part = "edges"
    planners = ("expected",)
    cost_unit = TASK_DAY.cost_unit
    default_options: ClassVar[Mapping[str, Any]] = {
        **TASK_DAY.settings,
        "wait_seconds": NAV.settings["wait_seconds"],
        "max_steps": 5000,
        "relearn": list(RELEARN),
    }

    def window(self, options) -> TimeWindow:
        start = float(options["start_hour"])
        end = start + float(options["day_hours"])
        return TimeWindow(start, end, options["start_days"] == "weekdays")

    def make_env(
        self, world: WorldSpec, options, step, render_mode=None, predictor=STATIC
    ) -> gym.Env:
        settings = {
            "time_budget": float(options["day_hours"]) * HOUR,
            "wait_seconds": float(options["wait_seconds"]),
            "max_steps": int(options["max_steps"]),
            "start_days": options["start_days"],
        }
        return topo_nav_env(self, world, step, render_mode, predictor, settings)

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        nav = env.unwrapped
        clock, layout = nav.clock, nav.layout
        day = float(options["day_hours"]) * HOUR
        starts = daily_starts(
            nav.world, clock, float(options["start_hour"]), day, self.window(options), "working day"
        )
        times = draw_times(rng, starts, n)
        low_window, high_window = (float(h) * HOUR for h in options["window_hours"])
        low_task, high_task = (float(m) * 60.0 for m in options["task_minutes"])
        if not 0 < low_window <= high_window <= day:
            raise ValueError(f"window_hours {options['window_hours']} must lie in (0, day_hours]")
        k = int(options["n_tasks"])
        episodes = []
        for t, seed in zip(times, reset_seeds(rng, n), strict=True):
            start = int(layout.start_nodes[rng.integers(0, layout.start_nodes.size)])
            length = rng.uniform(low_window, high_window, k)
            opens = t + rng.uniform(0.0, 1.0, k) * (day - length)
            tasks = {
                "node": rng.integers(0, layout.n_nodes, k).tolist(),
                "opens": opens.tolist(),
                "closes": (opens + length).tolist(),
                "duration": rng.uniform(low_task, high_task, k).tolist(),
                "priority": rng.integers(1, int(options["max_priority"]) + 1, k).tolist(),
            }
            episodes.append({"start_time": float(t), "start_node": start, "seed": seed, **tasks})
        return episodes

    def make_agent(self, env, belief, planner, options) -> TimeDependentPlanner:
        self.check_planner(planner)
        world, cost = env.unwrapped.world, RETRY_COSTS[planner]
        return row_planner(world, belief, cost, _learns(options))

    def run_episode(self, env, agent, episode, options, frames=None) -> EpisodeResult:
        nodes = env.unwrapped.world.nodes
        tasks = [
            TimedTask(nodes[node], opens, closes, duration, float(priority))
            for node, opens, closes, duration, priority in zip(
                episode["node"],
                episode["opens"],
                episode["closes"],
                episode["duration"],
                episode["priority"],
                strict=True,
            )
        ]
        start_time, node = episode["start_time"], episode["start_node"]
        day_end = start_time + float(options["day_hours"]) * HOUR
        driver = NavigationAgent(agent)
        driver.forget()
        plan = schedule_day(agent, tasks, nodes[node], start_time)
        self._seed_truth(env, episode, frames)
        t, done_priority, last_end = start_time, 0.0, start_time
        for i in plan.order:
            task, target = tasks[i], int(episode["node"][i])
            if target != node:
                if not t < day_end:
                    break
                leg = {"start_time": t, "start_node": node, "goal": target}
                result = rollout(env, driver, None, leg, on_step(frames))
                driver.observe(result.info)
                t = result.info["sim_time"]
                if not result.success:
                    break
                node = target
            begin = max(t, task.opens)
            if begin + task.duration <= task.closes:
                t = last_end = begin + task.duration
                done_priority += task.priority
        missed = sum(task.priority for task in tasks) - done_priority
        day_fraction = (last_end - start_time) / (day_end - start_time)
        return EpisodeResult(float(missed + day_fraction), missed == 0, tuple(driver.attempts))

    @staticmethod
    def _seed_truth(env, episode, frames) -> None:
        """Reset with the episode's seed: the truth every later leg of the day realises."""
        start, layout = episode["start_node"], env.unwrapped.layout
        goal = int(layout.reachable[start][0])
        env.reset(
            seed=episode["seed"],
            options={"start_time": episode["start_time"], "start_node": start, "goal": goal},
        )
        if frames is not None:
            frames.record(env)
