"""The paper's experiments reproduced on the recorded data, with its evaluation protocol."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from chronoenv.reproduce.pedestrians import run_pedestrians
from chronoenv.reproduce.presence_scenarios import run_presence_scenario
from chronoenv.reproduce.report import ScenarioResult, write_summary
from chronoenv.reproduce.split_scenarios import SPLIT_SCENARIOS, run_split_scenario
from predictors.evaluation import paired_t_test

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


def hypertime_against_fremen_5(result: ScenarioResult) -> str:
    """The paper's claim on a door: the best hypertime model against FreMEn_5."""
    hypertime = [m for m in ("HyT-EM", "HyT-KM") if m in result.best]
    fremen = [s for s in result.scores if s.model == "FreMEn" and s.parameter == 5]
    if not hypertime or not fremen:
        return ""
    best = min(hypertime, key=result.total)
    label = result.best_label(best)
    files = [s.file for s in fremen]
    ours = {s.file: s.mse for s in result.scores if s.label == label}
    a = np.array([ours[f] for f in files])
    b = np.array([s.mse for s in fremen])
    _, p = paired_t_test(a, b)
    verdict = "significantly better" if p < 0.05 else "not significantly better"
    return (
        f"{result.name}: the best hypertime model {label} (sum {a.sum():.5f}) against FreMEn_5 "
        f"(sum {b.sum():.5f}): {verdict} (one-sided paired t-test, p = {p:.3g})."
    )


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
    if scenario == "door":
        note += "\n\n" + "\n".join(hypertime_against_fremen_5(r) for r in results)
    summary = write_summary(out / scenario / "summary.md", _TITLES[scenario], results, note)
    log(f"{scenario}: wrote {summary} and {out / scenario / 'mse.csv'} ({elapsed:.0f} s)")
    return results
