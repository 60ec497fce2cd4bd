"""The paper's door and velocity experiments: a train/test split scored by the protocol."""

from __future__ import annotations

import numpy as np

from chronoenv.app.reproduce.grid import candidate_grid
from chronoenv.app.reproduce.scenario_report import (
    FileSplit,
    ReproduceRun,
    ScenarioResult,
    run_protocol,
)
from chronoenv.data import load_split

# Dataset folders of each scenario, as in the shared datasets' README.
SPLIT_SCENARIOS = {
    "door": ("greg_door_2016_min", "tom_door_2013_min"),
    "velocity": ("witham_velocity",),
}


def is_training_period(times, train_times) -> bool:
    """Whether a test file scores the training period itself (the paper's test_0, a
    reconstruction score): sampled at the training times, up to less than one sampling step
    (tom_door_2013_min's test_0 is 59 s off its training times, its states 99.6 % equal)."""
    if times.shape != train_times.shape:
        return False
    step = float(np.median(np.diff(train_times))) if train_times.size > 1 else 0.0
    return bool(np.max(np.abs(times - train_times)) < max(step, np.finfo(float).tiny))


def run_split_scenario(scenario: str, run: ReproduceRun) -> list[ScenarioResult]:
    """Score every candidate of `run.models` on each split of `scenario`; write OUT/SCENARIO/."""
    folders = SPLIT_SCENARIOS[scenario]
    candidates = candidate_grid("binary" if scenario == "door" else "continuous", run.models)
    results = []
    for folder in folders:
        if not (run.data / folder).is_dir() and len(folders) > 1:
            run.log(f"{scenario}: {run.data / folder} not found, skipped")
            continue
        split = load_split(run.data / folder)
        tests = {
            f"{split.name}:{name}": (series.times, series.values)
            for name, series in zip(split.test_names, split.tests, strict=True)
        }
        reconstruction = frozenset(
            name
            for name, (times, _) in tests.items()
            if is_training_period(times, split.train.times)
        )
        task = FileSplit((split.train.times, split.train.values), tests, reconstruction)
        results += run_protocol(
            split.name, candidates, [task], run.out / scenario, run.progress, protocol=run.protocol
        )
    if not results:
        raise FileNotFoundError(
            f"no dataset of scenario {scenario!r} under {run.data} "
            f"(looked for {', '.join(folders)}): "
            "the data root (--data) is the folder that holds the dataset folders"
        )
    return results
