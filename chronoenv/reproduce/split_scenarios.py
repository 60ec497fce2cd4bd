"""The paper's door and velocity experiments: a train/test split scored by the protocol."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from chronoenv.data import Split, load_split
from chronoenv.reproduce.grid import Candidate, candidate_grid
from chronoenv.reproduce.report import ScenarioResult, run_protocol

# Dataset folders of each scenario, as in the shared datasets' README.
SPLIT_SCENARIOS = {
    "door": ("greg_door_2016_min", "tom_door_2013_min"),
    "velocity": ("witham_velocity",),
}


@dataclass(frozen=True)
class SplitRun:
    """What one split contributes: its name, the candidates and the (X, y) pairs."""

    split: Split
    candidates: list[Candidate]

    @property
    def tests(self) -> dict[str, tuple]:
        return {
            f"{self.split.name}:{name}": (series.times, series.values)
            for name, series in zip(self.split.test_names, self.split.tests, strict=True)
        }


def run_split_scenario(
    scenario: str,
    data: Path,
    out: Path,
    models: Iterable[str] | None = None,
    progress: bool = True,
    log: Callable[[str], None] = print,
) -> list[ScenarioResult]:
    """Score every candidate of `models` on each split of `scenario`; write OUT/SCENARIO/."""
    folders = SPLIT_SCENARIOS[scenario]
    value_type = "binary" if scenario == "door" else "continuous"
    results = []
    for folder in folders:
        path = data / folder
        if not path.is_dir() and len(folders) > 1:
            log(f"{scenario}: {path} not found, skipped")
            continue
        split = load_split(path)
        run = SplitRun(split, candidate_grid(value_type, models))
        results.append(
            run_protocol(
                name=split.name,
                candidates=run.candidates,
                train=(split.train.times, split.train.values),
                tests=run.tests,
                out=out / scenario,
                progress=progress,
            )
        )
    if not results:
        raise FileNotFoundError(f"no dataset of scenario {scenario!r} under {data}")
    return results
