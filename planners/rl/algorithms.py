"""The RL algorithms an agent is trained with, by name, and the action spaces they take.

stable-baselines3 and sb3-contrib are the optional extra `rl` of chronoenv: they are imported
when an algorithm's class is asked for, so `import planners.rl` works without them.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

from gymnasium import spaces

PPO, DQN, MASKABLE_PPO = "ppo", "dqn", "maskable_ppo"
ALGORITHMS = (PPO, DQN, MASKABLE_PPO)
POLICY = "MultiInputPolicy"  # the chronoenv observations are flat Dicts
# `chronoenv train`'s settings of the PPOs (per env: n_steps x n_envs steps per update):
# short rollouts and large minibatches, so that the updates of small networks do not
# dominate the training time, a little entropy against an early collapse of the policy, a
# learning rate of 1e-3, and a KL target that ends an update's epochs early. Measured on
# TopoNav's building world, 200k steps, goals of the deterministic policy: lr 1e-3 alone 84 %
# (mean 1489 s), with target_kl 0.02 90 % (1032 s), with 0.01 90 % (1127 s).
_PPO_SETTINGS = {
    "n_steps": 256,
    "batch_size": 256,
    "n_epochs": 10,
    "learning_rate": 1e-3,
    "ent_coef": 0.01,
    "target_kl": 0.02,
}
DEFAULT_ALGO_KWARGS: dict[str, dict] = {PPO: _PPO_SETTINGS, MASKABLE_PPO: _PPO_SETTINGS}


def check_algorithm(algo) -> str:
    """`algo` if it names an algorithm of `ALGORITHMS`, else ValueError."""
    if algo not in ALGORITHMS:
        raise ValueError(f"unknown algo {algo!r}; known: {list(ALGORITHMS)}")
    return algo


def check_action_space(algo: str, action_space: spaces.Space) -> None:
    """ValueError unless `action_space` is Discrete: DQN needs one, and an agent's
    `act(obs, info)` answers one action index for the three algorithms alike."""
    if not isinstance(action_space, spaces.Discrete):
        raise ValueError(f"algo {algo!r} needs a Discrete action space, got {action_space}")


def algorithm_class(algo: str) -> type:
    """The stable-baselines3 (PPO, DQN) or sb3-contrib (MaskablePPO) class of `algo`."""
    check_algorithm(algo)
    try:
        import sb3_contrib
        import stable_baselines3
    except ImportError as err:
        raise ImportError(
            f"algo {algo!r} needs stable-baselines3 and sb3-contrib: pip install 'chronoenv[rl]'"
        ) from err
    classes = {
        PPO: stable_baselines3.PPO,
        DQN: stable_baselines3.DQN,
        MASKABLE_PPO: sb3_contrib.MaskablePPO,
    }
    return classes[algo]


# The most weights a policy of a training record may have (64 MiB of float32), checked
# from its net_arch before the policy is built: chronoenv train's networks have ~10k.
MAX_POLICY_WEIGHTS = 2**24


def check_policy_size(algo_kwargs: Mapping, observation_space: spaces.Space, where: str) -> None:
    """ValueError naming `where` when `algo_kwargs["policy_kwargs"]["net_arch"]` is not a
    list of layer widths (or a dict of such lists) or would make a policy of more than
    MAX_POLICY_WEIGHTS weights on `observation_space`'s flat size."""
    net_arch = (algo_kwargs.get("policy_kwargs") or {}).get("net_arch")
    if net_arch is None:
        return
    heads = net_arch.values() if isinstance(net_arch, Mapping) else [net_arch]
    inputs, weights = spaces.flatdim(observation_space), 0
    for layers in heads:
        if not isinstance(layers, list | tuple) or not all(
            isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in layers
        ):
            raise ValueError(f"{where}: net_arch {net_arch!r:.80} is not a list of layer widths")
        widths = [inputs, *layers]
        weights += sum((a + 1) * b for a, b in itertools.pairwise(widths))
    if weights > MAX_POLICY_WEIGHTS:
        raise ValueError(
            f"{where}: net_arch {net_arch!r:.80} makes a policy of about {weights} weights, over "
            f"the cap of {MAX_POLICY_WEIGHTS}"
        )
