"""Recorded and synthetic long-term worlds of service robots as Gymnasium environments.

`chronoenv.load_world(PATH)` is the World of a world folder (`chronoenv.data.world_folder`).
"""

import importlib

# Registers the Gymnasium ids ("chronoenv/TopoNav-v0", ...); loads no env module.
import chronoenv.envs  # noqa: F401

__all__ = ["load_world"]


def __getattr__(name: str):
    # Loaded on first use: the World needs predictors and scikit-learn (about a second),
    # which `import chronoenv` (and so every `chronoenv` command) must not pay for.
    if name == "load_world":
        return importlib.import_module("chronoenv.data.world_folder").load_world
    raise AttributeError(f"module 'chronoenv' has no attribute {name!r}")
