"""Run any agent with `act(obs, info) -> int` (a planner adapter of `planners.agents`, an
`RLAgent`, the `RandomAgent`) through the same seeded episodes of a chronoenv env, so their
task costs compare directly.

Task cost, lower is better, from the episode's infos:
- TopoNav: seconds from the start until the goal is reached, or until the episode is
  truncated (time budget, the act part's end, `max_steps`);
- PersonSearch: seconds until the person is found, or until truncation;
- InfoTerminal: minus the people served over the shift (the sum of `info["people"]`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import chronoenv.envs  # noqa: F401  (registers the env ids)


def elapsed_seconds(start: Mapping, steps: Sequence[Mapping]) -> float:
    """Simulated seconds from the reset's info to the last step's."""
    return float(steps[-1]["sim_time"] - start["sim_time"])


def minus_people_served(start: Mapping, steps: Sequence[Mapping]) -> float:
    """Minus the people the steps served (`info["people"]` of InfoTerminal)."""
    return -float(sum(info["people"] for info in steps))


@dataclass(frozen=True)
class TaskCost:
    """An env's task cost: what it measures and how it follows from the episode's infos
    (the reset's and then one per step)."""

    unit: str
    of_episode: Callable[[Mapping, Sequence[Mapping]], float]


TASK_COSTS: dict[str, TaskCost] = {
    "chronoenv/TopoNav-v0": TaskCost("seconds to the goal", elapsed_seconds),
    "chronoenv/InfoTerminal-v0": TaskCost("minus the people served", minus_people_served),
    "chronoenv/PersonSearch-v0": TaskCost("seconds to find the person", elapsed_seconds),
}


def evaluate_agent(
    agent,
    env_id: str,
    env_config: Mapping | None,
    seeds: Iterable[int],
    options: Mapping | Sequence[Mapping | None] | None = None,
) -> list[dict]:
    """One episode per seed of `env_id` made with `env_config`, acted by `agent.act`.

    Parameters
    ----------
    agent
        Anything with `act(obs, info) -> int`.
    env_id, env_config
        A chronoenv env id and its config (`gymnasium.make(env_id, config=env_config)`),
        the predictor entry included.
    seeds
        The episodes' reset seeds, in order.
    options
        Reset options: one dict for every episode, or one dict (or None) per seed.

    Returns
    -------
    One dict per seed: "seed", "return" (the summed rewards), "cost" (the task cost, see
    the module docstring; unit in `TASK_COSTS[env_id].unit`), "length" (steps), "success"
    (the episode terminated: goal reached, person found, shift served) and
    "invalid_actions" (steps whose action the mask did not allow).

    Raises
    ------
    ValueError
        An unknown env id, an agent without `act`, no seeds, or options that are not a dict
        or a sequence of one per seed; and whatever the env raises for a bad config.
    """
    if env_id not in TASK_COSTS:
        raise ValueError(f"unknown env id {env_id!r}; the chronoenv envs: {list(TASK_COSTS)}")
    if not callable(getattr(agent, "act", None)):
        raise ValueError(f"agent must have an act(obs, info) method, got {type(agent).__name__}")
    seeds = _seeds(seeds)
    per_episode = _options_per_episode(options, len(seeds))
    cost = TASK_COSTS[env_id].of_episode
    env = gym.make(env_id, config=env_config)
    try:
        return [
            _episode(env, agent, seed, episode_options, cost)
            for seed, episode_options in zip(seeds, per_episode, strict=True)
        ]
    finally:
        env.close()


def summarize(episodes: Sequence[Mapping]) -> dict:
    """Means over episodes of `evaluate_agent`: "return", "cost", "length", "success" (the
    rate), "invalid_actions"; and "episodes", their number."""
    if not episodes:
        raise ValueError("no episodes to summarize")
    keys = ("return", "cost", "length", "success", "invalid_actions")
    table = np.array([[float(e[key]) for key in keys] for e in episodes])
    return {"episodes": len(episodes), **dict(zip(keys, table.mean(axis=0).tolist(), strict=True))}


def _episode(env, agent, seed: int, options: Mapping | None, cost) -> dict:
    obs, start = env.reset(seed=seed, options=options)
    info, steps = start, []
    total, invalid, done, terminated = 0.0, 0, False, False
    while not done:
        action, mask = agent.act(obs, info), info["action_mask"]
        obs, reward, terminated, truncated, info = env.step(action)
        invalid += not bool(mask[action])
        total += float(reward)
        steps.append(info)
        done = terminated or truncated
    return {
        "seed": seed,
        "return": total,
        "cost": cost(start, steps),
        "length": len(steps),
        "success": bool(terminated),
        "invalid_actions": invalid,
    }


def _seeds(seeds: Iterable[int]) -> list[int]:
    seeds = list(seeds)
    if not seeds:
        raise ValueError("seeds is empty: give at least one episode seed")
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
            raise ValueError(f"seeds must be integers, got {seed!r}")
    return [int(seed) for seed in seeds]


def _options_per_episode(options, n_episodes: int) -> list[Mapping | None]:
    if options is None or isinstance(options, Mapping):
        return [options] * n_episodes
    if not isinstance(options, Sequence) or isinstance(options, str):
        raise ValueError(
            f"options must be a dict or one dict per seed, got {type(options).__name__}"
        )
    if len(options) != n_episodes:
        raise ValueError(f"options holds {len(options)} dicts for {n_episodes} seeds")
    return list(options)
