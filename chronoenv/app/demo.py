"""A first look on a fresh machine: every model fitted on a generated door."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from chronoenv.app.reproduce.grid import candidate_grid
from chronoenv.data.synthetic import MAX_WEEKS, synthetic_door_series
from chronoenv.utils.markdown import markdown_table
from predictors.evaluation import best_model_errors, best_parameters, evaluate
from predictors.spectrum import WEEK

TEST_WEEKS = 2  # "week+1" and "week+2"
MAX_TRAINING_WEEKS = MAX_WEEKS - TEST_WEEKS


def run_demo(weeks: int = 4, seed: int = 0, models: Sequence[str] | None = None) -> str:
    """Train on `weeks` generated weeks, test on the two weeks after; a Markdown table."""
    times, states = synthetic_door_series(weeks=weeks + TEST_WEEKS, seed=seed)
    split = times[0] + weeks * WEEK
    learn, act = times < split, times >= split
    tests = {
        "train": (times[learn], states[learn]),
        "week+1": (times[act & (times < split + WEEK)], states[act & (times < split + WEEK)]),
        "week+2": (times[times >= split + WEEK], states[times >= split + WEEK]),
    }
    start = time.perf_counter()
    scores = evaluate(candidate_grid("binary", models), tests["train"], tests, progress=True)
    elapsed = time.perf_counter() - start
    best = best_parameters(scores)
    files, errors = best_model_errors(scores, best)
    rows = [
        [label, *(f"{e:.5f}" for e in values), f"{np.sum(values):.5f}"]
        for label, values in sorted(errors.items(), key=lambda kv: np.sum(kv[1]))
    ]
    table = markdown_table(["model", *files, "sum"], rows)
    return (
        f"Generated door, {weeks} training weeks ({learn.sum():,} minutes), seed {seed}; "
        f"MSE of each model's best parameter ({elapsed:.1f} s)\n\n{table}"
    )
