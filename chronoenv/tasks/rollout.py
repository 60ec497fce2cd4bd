"""One episode of an agent in a chronoenv env: the loop every evaluation and comparison runs.

`rollout` resets the env (seed, options), steps it with `agent.act(obs, info)` until the
episode ends, and returns an `Episode`: its return, task cost (the env's `task.cost`, the
`cost` of its `chronoenv.tasks` definition), success, simulated seconds, length and invalid
actions.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import gymnasium as gym

from chronoenv.tasks.definition import Outcome

__all__ = ["Agent", "Episode", "rollout"]


class Agent(Protocol):
    """Anything that picks an action from an observation and the step's info."""

    def act(self, obs: Any, info: Mapping[str, Any]) -> int: ...


@dataclass(frozen=True)
class Episode:
    """An episode's record.

    Attributes
    ----------
    start_time : float
        The episode's start (unix s, the reset's `info["sim_time"]`).
    episode_return : float
        The summed rewards.
    success : bool
        The episode met its goal: the last info's "is_success" (goal reached, person
        found, shift served, every task of the day done).
    elapsed : float
        Simulated seconds from the reset to the end.
    length : int
        Steps.
    invalid_actions : int
        Steps whose action the mask did not allow.
    cost : float
        The task cost (lower is better), in the unit of the env's task.
    info : Mapping
        The last step's info.
    """

    start_time: float
    episode_return: float
    success: bool
    elapsed: float
    length: int
    invalid_actions: int
    cost: float
    info: Mapping[str, Any]

    def as_dict(self) -> dict[str, Any]:
        """The record as JSON values ("return" for the return; no info)."""
        record = asdict(self)
        del record["info"]
        record["return"] = record.pop("episode_return")
        return record


def rollout(
    env: gym.Env,
    agent: Agent,
    seed: int | None = None,
    options: Mapping[str, Any] | None = None,
    on_step: Callable[[gym.Env], None] | None = None,
) -> Episode:
    """Run one episode of `agent` in `env` from `env.reset(seed=seed, options=options)`.

    Parameters
    ----------
    env : gymnasium.Env
        A chronoenv env (possibly wrapped): its `unwrapped.task.cost` prices the episode.
    agent : Agent
        Anything with `act(obs, info) -> int`.
    seed, options
        The reset's seed and options.
    on_step : callable, optional
        Called with `env` after the reset and after every step (e.g. to render frames).

    Raises
    ------
    TypeError
        `env` is not a chronoenv env (its unwrapped env has no `task` with a `cost`).
    """
    task_env: Any = env.unwrapped
    if not callable(getattr(getattr(task_env, "task", None), "cost", None)):
        raise TypeError(f"env must be a chronoenv env, got {type(task_env).__name__}")
    obs, info = env.reset(seed=seed, options=None if options is None else dict(options))
    if on_step is not None:
        on_step(env)
    start = float(info["sim_time"])
    total, length, invalid = 0.0, 0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        action = agent.act(obs, info)
        invalid += not bool(info["action_mask"][action])
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        length += 1
        if on_step is not None:
            on_step(env)
    success = bool(info.get("is_success", terminated))
    outcome = Outcome(start, total, success, float(info["sim_time"]) - start)
    cost = float(task_env.task.cost(task_env, outcome))
    return Episode(
        outcome.start_time,
        outcome.episode_return,
        outcome.success,
        outcome.elapsed,
        length,
        invalid,
        cost,
        info,
    )
