"""Navigation ("nav", env "chronoenv/TopoNav-v0"): one route across the map from a start node
to a goal, starting at a time inside the window.

The agents read the edge part of a forecast through a `planners.TimeDependentPlanner`
(expected time with retries, or its CVaR for the risk-averse "cvar" planner); the env's
act-part truth realises every attempt: the forecast only decides what the robot tries. The
planners plan continuous waits, and the env's wait action lasts `wait_seconds` (10 s: 60 s
overshot a door's opening by up to a minute, which made even the oracle slower than the
static planner on the synthetic office).

Learning (option "relearn", `RELEARN`): with "episode" a model row's planner plans on an
`EdgeBelief` around its forecast that the agent revises after every attempt (a failed attempt
costs the world's timeout, estimated as the median duration of the learn part's failed
attempts, `failure_seconds`); the belief starts afresh with every episode.

Cost (lower is better): seconds from the start until the goal is reached; an episode that
does not reach it within `time_budget` (or `max_steps`) costs `time_budget`.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from chronoenv.core.world import World
from chronoenv.data.worlds import derived
from chronoenv.tasks.definition import (
    RELEARN,
    START_DAYS,
    WORKING_HOURS,
    Belief,
    EpisodeResult,
    TaskDefinition,
    by_belief,
    draw_times,
    fitting_starts,
    on_step,
    reset_seeds,
    seconds_or_budget,
)
from chronoenv.tasks.rollout import rollout
from planners import (
    EdgeBelief,
    NavigationAgent,
    RetryCost,
    TimeDependentPlanner,
    oracle_planner,
    static_planner,
)

RETRY_COSTS = {"expected": RetryCost(), "cvar": RetryCost("cvar", 0.9)}

__all__ = ["RETRY_COSTS", "NavigationTask", "failure_seconds", "learns", "row_planner"]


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
    """The route planner of a belief: static, oracle (cached per world) or on a forecast (on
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


def learns(options: Mapping) -> bool:
    """Whether the agent revises its belief within an episode (option "relearn")."""
    return "episode" in options.get("relearn", ())


class NavigationTask(TaskDefinition):
    """One route from a start node to a goal, starting at a time inside the window (see the
    module doc). Runs in `chronoenv/TopoNav-v0`, whose env reads `clock`, `layout` and
    `settings` (`TopoNavLayout`, `NavSettings`)."""

    name = "nav"
    part = "edges"
    planners = tuple(RETRY_COSTS)
    cost_unit = "seconds to the goal"
    settings: ClassVar[Mapping[str, Any]] = MappingProxyType(
        {
            "time_budget": 7200.0,
            "wait_seconds": 10.0,
            "max_steps": 2000,
            "start_hours": WORKING_HOURS,
            "start_days": START_DAYS,
        }
    )
    extra_options: ClassVar[Mapping[str, Any]] = MappingProxyType({"relearn": list(RELEARN)})
    cost = staticmethod(seconds_or_budget)

    def env_settings(self, options: Mapping) -> dict:
        """The task's settings, and the edges drawn as the truth scores them."""
        return {**super().env_settings(options), "render_edges": "truth"}

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        nav = env.unwrapped
        clock, layout, settings = nav.clock, nav.layout, nav.settings
        fits = fitting_starts(clock.times, clock, settings.start_window, settings.time_budget)
        times = draw_times(rng, clock.times[fits], n)
        starts = layout.start_nodes[rng.integers(0, layout.start_nodes.size, n)]
        episodes = []
        for t, start, seed in zip(times, starts, reset_seeds(rng, n), strict=True):
            goals = layout.goals[start]
            goal = goals[rng.integers(0, goals.size)]
            episodes.append(
                {"start_time": float(t), "start_node": int(start), "goal": int(goal), "seed": seed}
            )
        return episodes

    def make_agent(self, env, belief, planner, options) -> NavigationAgent:
        self.check_planner(planner)
        world, cost = env.unwrapped.world, RETRY_COSTS[planner]
        return NavigationAgent(row_planner(world, belief, cost, learns(options)))

    def run_episode(self, env, agent, episode, options, frames=None) -> EpisodeResult:
        reset = {k: episode[k] for k in ("start_time", "start_node", "goal")}
        agent.forget()
        result = rollout(env, agent, episode["seed"], reset, on_step(frames))
        agent.observe(result.info)
        return EpisodeResult(result.cost, result.success, tuple(agent.attempts))
