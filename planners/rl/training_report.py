"""What `chronoenv train` shows a user: per policy the mean task cost with its 95 % interval
and the success rate on the same seeded episodes (`evaluation.json`), and the learning
curve (`learning_curve.png`: evaluation cost against timesteps, the planner and the random
policy as lines). Both files are written atomically (`chronoenv.utils.atomic`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from chronoenv.utils.atomic import atomic_path, write_text
from chronoenv.utils.stats import CI_LEVEL, t_interval
from planners.rl.evaluate import episode_means


def policy_summary(episodes: Sequence[Mapping]) -> dict:
    """ "mean_cost", "ci95" ([low, high], Student-t; None for one episode), "success_rate",
    "episodes", "mean_return" and "mean_length" of `evaluate_agent` episodes: the means of
    `planners.rl.evaluate.episode_means`, and the cost's as its interval's centre."""
    means = episode_means(episodes, ("success", "return", "length"))
    cost = t_interval([float(e["cost"]) for e in episodes], CI_LEVEL)
    interval = None if cost.low is None or cost.high is None else [cost.low, cost.high]
    return {
        "mean_cost": cost.mean,
        "ci95": interval,
        "success_rate": means["success"],
        "episodes": len(episodes),
        "mean_return": means["return"],
        "mean_length": means["length"],
    }


def write_json(path: Path, value) -> None:
    """`value` as indented JSON at `path`, atomically."""
    write_text(path, json.dumps(value, indent=1) + "\n")


def plot_learning_curve(
    path: Path,
    curve: Sequence[tuple[int, float]],
    lines: Mapping[str, float],
    unit: str,
    title: str,
) -> None:
    """A PNG of the agent's evaluation cost (`curve`: (timesteps, mean cost) points)
    against timesteps, each of `lines` (name -> mean cost) as a horizontal line."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.4, 4.0), dpi=100)
    axes = figure.add_subplot()
    if curve:
        steps, costs = zip(*curve, strict=True)
        axes.plot(steps, costs, marker="o", label="agent")
    for (name, cost), style in zip(lines.items(), ("--", ":", "-."), strict=False):
        axes.axhline(
            cost, linestyle=style, color="grey" if name == "random" else "black", label=name
        )
    axes.set_xlabel("timesteps")
    axes.set_ylabel(f"mean evaluation cost ({unit})")
    axes.set_title(title, fontsize=10)
    axes.legend(loc="upper right")
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png")
