"""Run any agent with `act(obs, info) -> int` (a planner adapter of `planners.agents`, an
`RLAgent`, the `RandomAgent`) through the same seeded episodes of a chronoenv env, so their
task costs compare directly. Each episode is `chronoenv.tasks.rollout.rollout`; its cost is
the env's task cost (`chronoenv.envs.ENV_TASKS`), the one `chronoenv compare` uses.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import gymnasium as gym
import numpy as np

from chronoenv.envs import ENV_TASKS
from chronoenv.tasks.rollout import Agent, rollout
from chronoenv.utils.checks import integer

SUMMARY_KEYS = ("return", "cost", "length", "success", "elapsed", "invalid_actions")


def evaluate_agent(
    agent: Agent,
    env_id: str,
    env_config: Mapping | None,
    seeds: Iterable[int],
    options: Mapping | Sequence[Mapping | None] | None = None,
) -> list[dict]:
    """One episode per seed of `env_id` made with `env_config`, acted by `agent.act`.

    Parameters
    ----------
    agent : Agent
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
    One dict per seed: "seed", "return" (the summed rewards), "cost" (the task cost; unit
    in `ENV_TASKS[env_id].cost_unit`), "start_time", "length" (steps), "success"
    (the last info's "is_success": goal reached, person found, ...), "elapsed"
    (simulated seconds from the reset to the end) and "invalid_actions" (steps whose
    action the mask did not allow).

    Raises
    ------
    ValueError
        An unknown env id, an agent without `act`, no seeds, or options that are not a dict
        or a sequence of one per seed; and whatever the env raises for a bad config.
    """
    if env_id not in ENV_TASKS:
        raise ValueError(f"unknown env id {env_id!r}; the chronoenv envs: {list(ENV_TASKS)}")
    if not callable(getattr(agent, "act", None)):
        raise ValueError(f"agent must have an act(obs, info) method, got {type(agent).__name__}")
    seeds = _seeds(seeds)
    per_episode = _options_per_episode(options, len(seeds))
    env = gym.make(env_id, config=env_config)
    try:
        return [
            {"seed": seed, **rollout(env, agent, seed, episode_options).as_dict()}
            for seed, episode_options in zip(seeds, per_episode, strict=True)
        ]
    finally:
        env.close()


def summarize(episodes: Sequence[Mapping]) -> dict:
    """Means over episodes of `evaluate_agent`: "return", "cost", "length", "success" (the
    rate), "elapsed", "invalid_actions"; and "episodes", their number."""
    return {"episodes": len(episodes), **episode_means(episodes, SUMMARY_KEYS)}


def episode_means(episodes: Sequence[Mapping], keys: Sequence[str]) -> dict[str, float]:
    """The mean of each of `keys` over episodes of `evaluate_agent` (a bool counts 0 or 1),
    as `numpy.mean` of the key's values; ValueError when there are no episodes."""
    if not episodes:
        raise ValueError("no episodes to summarize")
    return {key: float(np.mean([float(e[key]) for e in episodes])) for key in keys}


def _seeds(seeds: Iterable[int]) -> list[int]:
    seeds = list(seeds)
    if not seeds:
        raise ValueError("seeds is empty: give at least one episode seed")
    return [integer(seed, "every seed") for seed in seeds]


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
