"""How many envs an agent trains in and where they run (no stable-baselines3 needed).

An env with a native vector env (TopoNav) steps all its robots in one process with numpy,
so more envs cost little. An env without one runs each copy in a worker process
(`SubprocVecEnv`) only while there is a core for each: on more workers than cores the
processes take turns, and each builds its own env, so beyond that the copies are stepped
one by one in the training process (`DummyVecEnv`).
"""

from __future__ import annotations

import os

import gymnasium as gym

DEFAULT_N_ENVS = 8


def has_native_vector_env(env_id: str) -> bool:
    """True when `env_id` is registered with a `vector_entry_point`."""
    return gym.spec(env_id).vector_entry_point is not None


def cores() -> int:
    """The cores of this machine (1 when the OS does not tell)."""
    return os.cpu_count() or 1


def default_n_envs(env_id: str) -> int:
    """`chronoenv train`'s default number of envs: DEFAULT_N_ENVS for an env with a native
    vector env, else one per core (at most DEFAULT_N_ENVS)."""
    if has_native_vector_env(env_id):
        return DEFAULT_N_ENVS
    return min(DEFAULT_N_ENVS, cores())


def worker_processes(n_envs: int) -> bool:
    """True when `n_envs` copies of an env without a native vector env run in worker
    processes: at least two, and a core for each."""
    return 1 < n_envs <= cores()
