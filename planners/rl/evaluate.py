"""Run any agent with `act(obs, info) -> int` (a planner adapter of `planners.agents`, an
`RLAgent`, the `RandomAgent`) through the same seeded episodes of a chronoenv env, so their
task costs compare directly.

Task cost, lower is better:
- TopoNav: seconds from the start to the goal; the whole `time_budget` when the episode
  ends without reaching it (budget, the act part's end, `max_steps`);
- PersonSearch: seconds until the person is found; the whole `time_budget` if never;
- InfoTerminal: minus the shift's return (people served less travel cost and penalties);
  the regret against the best placements differs from it by a constant per episode;
- TaskDay: the priority of the tasks not done plus the fraction of the day used (the
  episode's last info: "missed_priority" + "day_fraction").
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import chronoenv.envs  # noqa: F401  (registers the env ids)


def seconds_or_budget(config: Mapping, episode: Mapping, info: Mapping) -> float:
    """The episode's elapsed seconds if it succeeded, else the config's time budget."""
    return float(episode["elapsed"]) if episode["success"] else float(config["time_budget"])


def minus_return(config: Mapping, episode: Mapping, info: Mapping) -> float:
    """Minus the episode's return."""
    return -float(episode["return"])


def missed_priority_and_day(config: Mapping, episode: Mapping, info: Mapping) -> float:
    """The priority missed plus the fraction of the day used, from the last info."""
    return float(info["missed_priority"]) + float(info["day_fraction"])


@dataclass(frozen=True)
class TaskCost:
    """An env's task cost: what it measures, and how it follows from the env's whole
    config (`env.unwrapped.config`), the episode's "return", "elapsed", "success" and the
    episode's last info."""

    unit: str
    of_episode: Callable[[Mapping, Mapping, Mapping], float]


TASK_COSTS: dict[str, TaskCost] = {
    "chronoenv/TopoNav-v0": TaskCost("seconds to the goal", seconds_or_budget),
    "chronoenv/InfoTerminal-v0": TaskCost("minus the shift's return", minus_return),
    "chronoenv/PersonSearch-v0": TaskCost("seconds to find the person", seconds_or_budget),
    "chronoenv/TaskDay-v0": TaskCost("missed priority + day fraction", missed_priority_and_day),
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
    (info["is_success"] at the end, else whether it terminated: goal reached, person
    found, shift served), "elapsed"
    (simulated seconds from the reset to the end) and "invalid_actions" (steps whose
    action the mask did not allow).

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
    rate), "elapsed", "invalid_actions"; and "episodes", their number."""
    if not episodes:
        raise ValueError("no episodes to summarize")
    keys = ("return", "cost", "length", "success", "elapsed", "invalid_actions")
    table = np.array([[float(e[key]) for key in keys] for e in episodes])
    return {"episodes": len(episodes), **dict(zip(keys, table.mean(axis=0).tolist(), strict=True))}


def _episode(env, agent, seed: int, options: Mapping | None, cost) -> dict:
    obs, info = env.reset(seed=seed, options=options)
    start = info["sim_time"]
    total, length, invalid, done, terminated = 0.0, 0, 0, False, False
    while not done:
        action, mask = agent.act(obs, info), info["action_mask"]
        obs, reward, terminated, truncated, info = env.step(action)
        invalid += not bool(mask[action])
        total += float(reward)
        length += 1
        done = terminated or truncated
    episode = {
        "seed": seed,
        "return": total,
        "length": length,
        "success": bool(info.get("is_success", terminated)),
        "elapsed": float(info["sim_time"] - start),
        "invalid_actions": invalid,
    }
    return {**episode, "cost": cost(env.unwrapped.config, episode, info)}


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
