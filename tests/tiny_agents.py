"""Agents trained for 64 steps on a small generated office: enough to save, load and compare
one, in a test (needs the rl extra)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from chronoenv.app.compare.specs import WorldSpec

SMALL = WorldSpec("synthetic", {"n_rooms": 4, "weeks": 2, "learn_weeks": 1})
TINY_PPO = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}


def tiny_agent(
    folder: Path, env_id: str = "chronoenv/TopoNav-v0", world_options: Mapping | None = None
) -> Path:
    """`folder` holding a MaskablePPO agent of `env_id` trained 64 steps on a Hist forecast
    of the small office (or of the world `world_options` give)."""
    from planners.rl import train_agent

    options = dict(SMALL.options if world_options is None else world_options)
    train_agent(
        env_id,
        "maskable_ppo",
        64,
        "hist",
        {"world_options": options},
        progress=False,
        save_path=folder / "agent",
        algo_kwargs=TINY_PPO,
    )
    return folder
