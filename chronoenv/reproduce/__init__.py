"""The paper's experiments reproduced on the recorded data, with its evaluation protocol."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from pathlib import Path

from chronoenv.reproduce.pedestrians import run_pedestrians
from chronoenv.reproduce.presence_scenarios import run_presence_scenario
from chronoenv.reproduce.report import ScenarioResult, write_summary
from chronoenv.reproduce.split_scenarios import SPLIT_SCENARIOS, run_split_scenario

SCENARIOS = (*SPLIT_SCENARIOS, "pedestrians", "presence")

_TITLES = {
    "door": "Door states (binary): MSE per test file",
    "velocity": "Robot navigation speed on one edge (continuous): MSE per test file",
    "pedestrians": "People counts per cell at a corridor T-junction: MSE per grid",
    "presence": "People presence per place (binary, a model per place): MSE per place and file",
}


_FILE_NOTES = {
    "door": " (test_0 is the training set itself: a reconstruction score)",
    "velocity": " (test_0 is the training set itself: a reconstruction score)",
    "pedestrians": " (grids of cell size x time step; see chronoenv/reproduce/pedestrians.py)",
    "presence": " of every place (see chronoenv/reproduce/presence_scenarios.py for the splits)",
}


def reproduce(
    scenario: str,
    data: str | Path,
    out: str | Path,
    models: Iterable[str] | None = None,
    progress: bool = True,
    log: Callable[[str], None] = print,
) -> list[ScenarioResult]:
    """Run one scenario of the paper on the datasets under `data`; results go to OUT/SCENARIO."""
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; choose from {', '.join(SCENARIOS)}")
    data, out = Path(data), Path(out)
    start = time.perf_counter()
    if scenario == "presence":
        results = run_presence_scenario(data, out, models, progress, log)
    elif scenario == "pedestrians":
        results = run_pedestrians(data, out, models, progress, log)
    else:
        results = run_split_scenario(scenario, data, out, models, progress, log)
    elapsed = time.perf_counter() - start
    note = (
        f"Each model's parameter is the one with the lowest sum of MSE over the test files"
        f"{_FILE_NOTES.get(scenario, '')}. Run time {elapsed:.0f} s."
    )
    summary = write_summary(out / scenario / "summary.md", _TITLES[scenario], results, note)
    log(f"{scenario}: wrote {summary} and {out / scenario / 'mse.csv'} ({elapsed:.0f} s)")
    return results
