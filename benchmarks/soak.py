"""Soak: does memory stay flat over long runs? 1e6 steps of TopoNav and 20k steps of the
native vector env at N = 64 robots, random actions, resets (autoresets) included; the
resident set size (RSS) is sampled every tenth of the run, and its growth is measured from
the end of a warm-up tenth (caches, truth tables and allocator pools filled) to the end.

A suite of `python -m benchmarks.run` (`--only soak`). A run passes when each growth is
under GROWTH_LIMIT_MB.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import chronoenv  # noqa: F401  (registers the ids)
from chronoenv.utils.markdown import markdown_table

TOPO_NAV = "chronoenv/TopoNav-v0"
CONFIG = {"predictor": {"name": "fremen", "order": 2}}
SINGLE_STEPS = 1_000_000
VECTOR_STEPS = 20_000
VECTOR_ENVS = 64
GROWTH_LIMIT_MB = 50.0
SAMPLES = 10  # RSS samples per run; the first interval is the warm-up
_PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 2**20


def rss_mb() -> float:
    """This process's resident set size in MB (Linux /proc)."""
    with open("/proc/self/statm", encoding="ascii") as statm:
        return int(statm.read().split()[1]) * _PAGE_MB


def soak(step_chunk: Callable[[int], None], steps: int, label: str) -> list[float]:
    """RSS before the run and after each of SAMPLES equal chunks of `steps` steps."""
    chunk = max(1, steps // SAMPLES)
    samples = [rss_mb()]
    with tqdm(total=steps, desc=label, unit="step", unit_scale=True) as bar:
        for _ in range(SAMPLES):
            step_chunk(chunk)
            samples.append(rss_mb())
            bar.update(chunk)
    return samples


def single_env_chunks(seed: int = 0) -> Callable[[int], None]:
    env = gym.make(TOPO_NAV, config=CONFIG)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    n = _actions(env.action_space)

    def run(count: int) -> None:
        for action in rng.integers(0, n, count).tolist():
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()

    return run


def vector_env_chunks(seed: int = 0) -> Callable[[int], None]:
    env = gym.make_vec(
        TOPO_NAV, num_envs=VECTOR_ENVS, vectorization_mode="vector_entry_point", config=CONFIG
    )
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    n = _actions(env.single_action_space)

    def run(count: int) -> None:
        for _ in range(count):
            env.step(rng.integers(0, n, VECTOR_ENVS))

    return run


def _actions(space: gym.Space) -> int:
    if not isinstance(space, gym.spaces.Discrete):
        raise TypeError(f"the soak draws Discrete actions, the env has {space}")
    return int(space.n)


def report(runs: dict[str, list[float]]) -> str:
    rows: list[list[object]] = []
    for label, samples in runs.items():
        growth = samples[-1] - samples[1]
        rows.append(
            [
                label,
                f"{samples[1]:.1f}",
                f"{samples[-1]:.1f}",
                f"{growth:+.1f}",
                f"{max(samples[1:]) - samples[1]:+.1f}",
                "yes" if growth < GROWTH_LIMIT_MB else "NO",
            ]
        )
    table = markdown_table(
        [
            "run",
            "RSS after warm-up MB",
            "RSS at end MB",
            "growth MB",
            "peak growth MB",
            f"< {GROWTH_LIMIT_MB:g} MB",
        ],
        rows,
    )
    return (
        "## Soak: memory over long runs\n\nRandom actions, FreMEn order 2 forecast; warm-up "
        f"= the first tenth of each run.\n\n{table}"
    )


def run(single_steps: int = SINGLE_STEPS, vector_steps: int = VECTOR_STEPS) -> str:
    runs = {
        f"TopoNav-v0, {single_steps:,} steps": soak(single_env_chunks(), single_steps, "TopoNav"),
        f"VectorTopoNavEnv N={VECTOR_ENVS}, {vector_steps:,} steps": soak(
            vector_env_chunks(), vector_steps, "vector"
        ),
    }
    return report(runs)
