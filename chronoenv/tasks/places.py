"""What the tasks that send a robot to places by the people forecast share (the info terminal,
`terminal`, and person search, `search`): the people belief of a row, the episodes (a start
time, a start node, a reset seed) and one episode run in the env, priced by its task."""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym
import numpy as np

from chronoenv.core.forecast import Forecast
from chronoenv.core.world import World
from chronoenv.tasks import definition
from chronoenv.tasks.definition import Belief, EpisodeResult
from chronoenv.tasks.rollout import Agent, rollout
from planners import static_forecast, truth_forecast

__all__ = ["draw_place_episodes", "people_belief", "run_place_episode"]


def people_belief(world: World, belief: Belief) -> Forecast:
    """The people forecast of a belief: learn-part means, the truth, or the model's."""
    return definition.by_belief(
        world,
        belief,
        "people forecast",
        lambda forecast: forecast,
        lambda: static_forecast(world),
        lambda: truth_forecast(world),
    )


def draw_place_episodes(rng, candidates: np.ndarray, start_nodes: np.ndarray, n: int) -> list[dict]:
    """n episodes: a start time drawn from `candidates`, a start node from `start_nodes`
    (indices), a reset seed."""
    times = definition.draw_times(rng, candidates, n)
    nodes = start_nodes[rng.integers(0, start_nodes.size, n)].tolist()
    return [
        {"start_time": float(t), "start_node": node, "seed": seed}
        for t, node, seed in zip(times, nodes, definition.reset_seeds(rng, n), strict=True)
    ]


def run_place_episode(env: gym.Env, agent: Agent, episode: Mapping, frames) -> EpisodeResult:
    """One episode of a place task from its start time and node, priced by the env's task."""
    reset = {"start_time": episode["start_time"], "start_node": episode["start_node"]}
    result = rollout(env, agent, episode["seed"], reset, definition.on_step(frames))
    span = (result.start_time, result.start_time + result.elapsed)
    return EpisodeResult(result.cost, result.success, span=span)
