"""The flat layout of a Dict observation space: Gymnasium's `spaces.flatten` as float32.

`spaces.flatten` of a Dict concatenates its keys in the space's key order: Discrete keys
one-hot, Box and MultiBinary keys as they are. Every value of the chronoenv observation
spaces is float32 or 0/1, so the flat vectors are float32.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def flat_box(space: spaces.Dict) -> spaces.Box:
    """The float32 Box of `space`'s flattened observations (`spaces.flatten_space`)."""
    flat = spaces.flatten_space(space)
    if not isinstance(flat, spaces.Box):  # a Dict of Discrete, Box, MultiBinary flattens so
        raise ValueError(f"the observation space flattens to {flat}, not a Box")
    return spaces.Box(
        flat.low.astype(np.float32), flat.high.astype(np.float32), flat.shape, np.float32
    )


def flat_slices(space: spaces.Dict) -> dict[str, slice]:
    """Each key's columns in a flattened observation of `space`."""
    slices, start = {}, 0
    for key, sub in space.spaces.items():
        width = spaces.flatdim(sub)
        slices[key] = slice(start, start + width)
        start += width
    return slices
