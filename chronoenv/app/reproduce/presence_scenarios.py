"""People presence per place (Aruba, Witham office, Brayford): one binary series per place.

The recordings have no absolute time; minute 0 is put on a Monday 00:00 UTC. Per-minute
recordings are sampled every 10 minutes (the state at each sample time), as Brayford is.
Each dataset is cut into a training part and test files of whole days or weeks, and every
model is fitted per place; the protocol then chooses parameters and tests significance over
all (place, test file) pairs of the dataset.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chronoenv.app.reproduce.grid import candidate_grid
from chronoenv.app.reproduce.scenario_report import (
    FileSplit,
    ReproduceRun,
    ScenarioResult,
    run_protocol,
)
from chronoenv.core.timegrid import MONDAY_ORIGIN
from chronoenv.data import Presence, load_brayford, load_minute_presence
from predictors.spectrum import DAY

SAMPLE_STEP = 600.0


@dataclass(frozen=True)
class PresenceSplit:
    """How a dataset is cut: `train_days` to learn, then test files of `file_days` each."""

    loader: Callable[..., Presence]
    train_days: int
    file_days: int


PRESENCE_DATASETS = {
    "activity_aruba": PresenceSplit(load_minute_presence, train_days=42, file_days=7),
    "activity_witham": PresenceSplit(load_minute_presence, train_days=7, file_days=1),
    "brayford_presence": PresenceSplit(load_brayford, train_days=4, file_days=1),
}


def presence_tasks(presence: Presence, split: PresenceSplit) -> list[FileSplit]:
    """One task per place: its training series and its test files."""
    keep = np.isclose(np.mod(presence.times - presence.times[0], SAMPLE_STEP), 0.0)
    times, states = presence.times[keep], presence.presence[keep].astype(np.float64)
    day = ((times - times[0]) // DAY).astype(np.int64)
    learn = day < split.train_days
    file_index = (day - split.train_days) // split.file_days
    n_files = int(file_index.max()) + 1 if (~learn).any() else 0
    if not learn.any() or n_files == 0:
        raise ValueError(
            f"presence data of {times.size} samples cannot be cut into {split.train_days} "
            f"training days and test files"
        )
    unit = "week" if split.file_days == 7 else "day"
    tasks = []
    for p, place in enumerate(presence.places):
        tests = {
            f"{place}:{unit}_{i + 1}": (times[file_index == i], states[file_index == i, p])
            for i in range(n_files)
        }
        tasks.append(FileSplit((times[learn], states[learn, p]), tests))
    return tasks


def run_presence_scenario(run: ReproduceRun) -> list[ScenarioResult]:
    candidates = candidate_grid("binary", run.models, time_step=SAMPLE_STEP)
    results = []
    for folder, split in PRESENCE_DATASETS.items():
        if not (run.data / folder).is_dir():
            run.log(f"presence: {run.data / folder} not found, skipped")
            continue
        tasks = presence_tasks(split.loader(run.data / folder, origin=MONDAY_ORIGIN), split)
        results += run_protocol(
            folder, candidates, tasks, run.out / "presence", run.progress, protocol=run.protocol
        )
    if not results:
        raise FileNotFoundError(
            f"no presence dataset under {run.data} (looked for {', '.join(PRESENCE_DATASETS)}): "
            "the data root (--data) is the folder that holds the dataset folders"
        )
    return results
