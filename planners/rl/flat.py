"""Flat observations for training: the chronoenv Dict observations as one float32 vector.

SB3 takes a Dict observation through `MultiInputPolicy`: its rollout buffer, tensors and
features extractor work key by key, which costs more per step than the network on a
TopoNav-sized observation. The same observation flattened (Gymnasium's
`spaces.flatten`: Discrete keys one-hot, Box and MultiBinary keys as they are, in the
Dict space's key order) is the very vector `MultiInputPolicy` builds from the Dict, so
`MlpPolicy` on it is the same network, fed with one array.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from gymnasium import spaces

from chronoenv.envs.flat_space import flat_box

FLAT_POLICY, DICT_POLICY = "MlpPolicy", "MultiInputPolicy"


def policy_name(observation_space: spaces.Space) -> str:
    """The SB3 policy of an observation space: MultiInputPolicy for a Dict, else MlpPolicy."""
    return DICT_POLICY if isinstance(observation_space, spaces.Dict) else FLAT_POLICY


def check_flattenable(space: spaces.Space) -> spaces.Dict:
    """`space` if it is a Dict of Discrete, Box and MultiBinary spaces, else ValueError."""
    if not isinstance(space, spaces.Dict):
        raise ValueError(f"only a Dict observation space is flattened, got {space}")
    for key, sub in space.spaces.items():
        if not isinstance(sub, spaces.Discrete | spaces.Box | spaces.MultiBinary):
            raise ValueError(f"observation key {key!r}: cannot flatten a {type(sub).__name__}")
    return space


class BatchFlattener:
    """Flattens N observations of a Dict space at once: `flatten(batch)` maps a dict of
    arrays with a leading axis of N to an (N, D) float32 array whose rows are
    `gymnasium.spaces.flatten(space, observation)`. `space` is the flat Box (float32: the
    values of these spaces are float32 or 0/1)."""

    def __init__(self, space: spaces.Space):
        self.dict_space = check_flattenable(space)
        self.space = flat_box(self.dict_space)
        # Each Discrete key's one-hot rows, and the value its first row stands for.
        self._one_hot = {
            key: (np.eye(int(sub.n), dtype=np.float32), int(sub.start))
            for key, sub in self.dict_space.spaces.items()
            if isinstance(sub, spaces.Discrete)
        }

    def flatten(self, batch: Mapping[str, np.ndarray]) -> np.ndarray:
        parts = []
        for key in self.dict_space.spaces:
            value = np.asarray(batch[key])
            if key in self._one_hot:
                rows, start = self._one_hot[key]
                parts.append(rows.take(value - start, axis=0))
            else:
                parts.append(value.reshape(value.shape[0], -1))
        return np.concatenate(parts, axis=1, dtype=np.float32)
