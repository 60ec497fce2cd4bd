"""Agents with the planners' interface, `act(obs, info) -> int`: a trained SB3 model and the
uniformly random policy over the valid actions (the baseline an agent must beat)."""

from __future__ import annotations

import inspect
from collections.abc import Mapping

import numpy as np
from gymnasium import spaces

from chronoenv.envs.topo_nav import TASK as NAV

# The envs whose trained agents act by sampling their policy unless told otherwise (see
# `samples_by_default`).
SAMPLING_ENVS = frozenset({NAV.env_id})


def samples_by_default(env_id: str) -> bool:
    """True when an agent of `env_id` samples its policy by default (`chronoenv train`'s
    evaluation, `load_agent`), False when it takes the most probable action.

    TopoNav samples. Its observation hides whether a door is open, and waiting or retrying
    in place leaves it all but unchanged, so a deterministic memoryless policy that once
    prefers to wait (or to retry a closed door) does so until the budget ends: a slight
    preference that costs the trained, sampling policy a 10 s wait costs the argmax
    policy the episode. Measured on the default TopoNav, 200k steps of `chronoenv train`,
    the 100 evaluation episodes, nine trainings (settings, seeds): argmax 963 to 2467 s
    (67-91 % goals), sampled 599 to 676 s (94-95 %), the planner 646 s (95 %). (The
    rl-baselines3-zoo samples by default on MiniGrid's partially observed grids and on
    Atari for this kind of reason.)
    """
    return env_id in SAMPLING_ENVS


def acts_deterministically(env_id: str, deterministic: bool | None) -> bool:
    """`deterministic`, or for None whether an agent of `env_id` takes its most probable
    actions by default (not `samples_by_default`)."""
    return not samples_by_default(env_id) if deterministic is None else bool(deterministic)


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

    With `deterministic` False, a PPO or MaskablePPO agent samples its action from the
    policy's (masked) probabilities with its own `np.random.default_rng(seed)`, so the same
    agent on the same episodes acts the same; a DQN agent is epsilon-greedy at the
    exploration rate its training ended with (SB3's `predict`).
    """

    def __init__(
        self,
        model,
        deterministic: bool = True,
        flatten_from: spaces.Space | None = None,
        seed: int | None = 0,
    ):
        if not callable(getattr(model, "predict", None)):
            raise ValueError(f"model must have a predict method, got {type(model).__name__}")
        if flatten_from is not None and not isinstance(flatten_from, spaces.Space):
            raise ValueError(f"flatten_from must be a gymnasium Space, got {flatten_from!r}")
        self.model = model
        self.deterministic = bool(deterministic)
        self.flatten_from = flatten_from
        self.uses_masks = "action_masks" in inspect.signature(model.predict).parameters
        self.rng = np.random.default_rng(seed)
        policy = getattr(model, "policy", None)
        self._samples = not self.deterministic and hasattr(policy, "get_distribution")

    @property
    def spaces(self) -> tuple[spaces.Space, spaces.Space]:
        """The (observation, action) spaces of the env the agent acts in (before any
        flattening)."""
        observed = self.model.observation_space if self.flatten_from is None else self.flatten_from
        return observed, self.model.action_space

    def act(self, obs, info: Mapping) -> int:
        if self.flatten_from is not None:
            obs = spaces.flatten(self.flatten_from, obs)
        if self._samples:
            return self._sample(obs, info)
        if self.uses_masks:
            action, _ = self.model.predict(
                obs, deterministic=self.deterministic, action_masks=action_mask(info)
            )
        else:
            action, _ = self.model.predict(obs, deterministic=self.deterministic)
        return int(action)

    def _sample(self, obs, info: Mapping) -> int:
        import torch

        policy = self.model.policy
        tensor, _ = policy.obs_to_tensor(obs)
        with torch.no_grad():
            if self.uses_masks:
                distribution = policy.get_distribution(tensor, action_masks=action_mask(info))
            else:
                distribution = policy.get_distribution(tensor)
        probabilities = distribution.distribution.probs[0].numpy().astype(np.float64)
        return int(self.rng.choice(probabilities.size, p=probabilities / probabilities.sum()))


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


# The world keys of an env config that decide the world an agent acts in ("data_dir" only
# says where its files lie); the world's seed is told apart from the rest of its options.
_WORLD_KEYS = ("world", "world_options")
_SEED = "seed"
_DEFAULT_WORLD_SEED = 0  # the world builders' default seed


def agent_env_mismatch(record, agent_spaces: tuple, env) -> str | None:
    """Check the agent of training record `record` against the env it is to act in.

    `agent_spaces` are the (observation, action) spaces it was trained on; `env` the env
    (its config and spaces) it will act in. ValueError, one line saying what differs, when
    the spaces or the world config (besides its seed) differ; for a world of another seed,
    the line to report ("trained on world seed 1, compared on seed 0": an agent may act on
    a seed it did not see), else None. The caller names the agent in either.
    """
    ours, theirs = _world(record.env_config), _world(env.unwrapped.config)
    for key in _WORLD_KEYS:
        if ours[key] != theirs[key]:
            raise ValueError(
                f"trained on {key} {ours[key]!r:.120}, compared on {theirs[key]!r:.120}"
            )
    for what, trained, compared in zip(
        ("observation", "action"),
        agent_spaces,
        (env.observation_space, env.action_space),
        strict=True,
    ):
        if trained != compared:
            raise ValueError(
                f"its {what} space {_short(trained)} is not the env's {_short(compared)}"
            )
    if ours[_SEED] != theirs[_SEED]:
        return f"trained on world seed {ours[_SEED]!r}, compared on seed {theirs[_SEED]!r}"
    return None


def _world(config: Mapping) -> dict:
    """The world of an env config: its name, its options without the seed, and the seed."""
    options = dict(config.get("world_options") or {})
    seed = options.pop(_SEED, _DEFAULT_WORLD_SEED)
    return {"world": config.get("world", "synthetic"), "world_options": options, _SEED: seed}


def _short(space: spaces.Space) -> str:
    """A space in a few words: a Dict by its keys and shapes."""
    if isinstance(space, spaces.Dict):
        return "{" + ", ".join(f"{k}: {getattr(s, 'shape', '?')}" for k, s in space.items()) + "}"
    return str(space)[:120]
