"""Agents with the planners' interface, `act(obs, info) -> int`: a trained SB3 model and the
uniformly random policy over the valid actions (the baseline an agent must beat)."""

from __future__ import annotations

import inspect
from collections.abc import Mapping

import numpy as np
from gymnasium import spaces


def action_mask(info: Mapping) -> np.ndarray:
    """info["action_mask"] as bool; ValueError when the env gave none."""
    if "action_mask" not in info:
        raise ValueError("info has no 'action_mask': not a chronoenv env step")
    return np.asarray(info["action_mask"]).astype(bool)


class RLAgent:
    """A trained stable-baselines3 / sb3-contrib model acting in one (not vectorised) env.

    `act` asks `model.predict` for the observation. A model whose `predict` takes
    `action_masks` (sb3-contrib's MaskablePPO) gets `info["action_mask"]` and never takes a
    masked action; PPO and DQN act on the observation alone (the env penalises an invalid
    action).

    `flatten_from`, the env's observation space, for a model trained on its flattened
    observations (`planners.rl.train_agent(..., flatten=True)`): each observation is
    flattened (`gymnasium.spaces.flatten`) before the model sees it.
    """

    def __init__(self, model, deterministic: bool = True, flatten_from: spaces.Space | None = None):
        if not callable(getattr(model, "predict", None)):
            raise ValueError(f"model must have a predict method, got {type(model).__name__}")
        if flatten_from is not None and not isinstance(flatten_from, spaces.Space):
            raise ValueError(f"flatten_from must be a gymnasium Space, got {flatten_from!r}")
        self.model = model
        self.deterministic = bool(deterministic)
        self.flatten_from = flatten_from
        self.uses_masks = "action_masks" in inspect.signature(model.predict).parameters

    def act(self, obs, info: Mapping) -> int:
        if self.flatten_from is not None:
            obs = spaces.flatten(self.flatten_from, obs)
        if self.uses_masks:
            action, _ = self.model.predict(
                obs, deterministic=self.deterministic, action_masks=action_mask(info)
            )
        else:
            action, _ = self.model.predict(obs, deterministic=self.deterministic)
        return int(action)


class RandomAgent:
    """Picks uniformly among the valid actions of `info["action_mask"]`, from its own
    `np.random.default_rng(seed)`."""

    def __init__(self, seed: int | None = 0):
        self.rng = np.random.default_rng(seed)

    def act(self, obs, info: Mapping) -> int:
        valid = np.flatnonzero(action_mask(info))
        if valid.size == 0:
            raise ValueError("the action mask allows no action")
        return int(valid[self.rng.integers(valid.size)])
