"""The README's RL baseline table from the `evaluation.json` of `chronoenv train` runs.

    chronoenv train chronoenv/TopoNav-v0 --timesteps 200000 --out results/rl/nav
    ...
    python experiments/rl_table.py results/rl/nav results/rl/day ...

One row per run, in the order given: the env, its cost unit, the timesteps trained (and
the number of env copies), then the agent's, the planner's and the random policy's mean
cost [95 % interval] (success rate), and the training time (evaluations excluded).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from pathlib import Path

from chronoenv.utils.markdown import markdown_table

POLICIES = ("agent", "planner", "random")
HEADER = ["env", "cost", "timesteps", "MaskablePPO", "planner", "random", "training"]


def short(value: float) -> str:
    """Four significant digits, as the README shows them."""
    return f"{value:.4g}"


def policy_cell(summary: Mapping) -> str:
    """ "mean [low, high] (success %)" of one policy's summary in evaluation.json."""
    interval = summary["ci95"]
    bounds = "" if interval is None else f" [{short(interval[0])}, {short(interval[1])}]"
    return f"{short(summary['mean_cost'])}{bounds} ({summary['success_rate']:.0%})"


def rl_row(evaluation: Mapping) -> list[str]:
    """The table row of one run's evaluation.json."""
    training = evaluation["training"]
    return [
        f"`{evaluation['env_id']}`",
        evaluation["cost_unit"],
        f"{training['timesteps']:,} ({training['n_envs']} envs)",
        *(policy_cell(evaluation[name]) for name in POLICIES),
        f"{training['seconds']:.0f} s ({training['steps_per_second']:.0f} steps/s)",
    ]


def rl_table(runs: list[Path]) -> str:
    rows = []
    for run in runs:
        path = run / "evaluation.json"
        try:
            rows.append(rl_row(json.loads(path.read_text())))
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise SystemExit(f"{path}: not an evaluation of chronoenv train ({err!r})") from err
    return markdown_table(HEADER, rows)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: python experiments/rl_table.py RUN_DIR [RUN_DIR ...]")
    print(rl_table([Path(arg) for arg in sys.argv[1:]]))
