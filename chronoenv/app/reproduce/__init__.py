"""The paper's experiments reproduced on the recorded data, with its evaluation protocol."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from pathlib import Path

from chronoenv.app.reproduce.claims import write_claims
from chronoenv.app.reproduce.pedestrian_scenarios import run_pedestrians
from chronoenv.app.reproduce.presence_scenarios import run_presence_scenario
from chronoenv.app.reproduce.scenario_report import (
    PROTOCOLS,
    VALIDATION_FRACTION,
    ReproduceRun,
    ScenarioResult,
    write_summary,
)
from chronoenv.app.reproduce.split_scenarios import SPLIT_SCENARIOS, run_split_scenario
from chronoenv.app.reproduce.tables import significance_word
from chronoenv.utils.locks import output_lock
from predictors.evaluation import best_model_errors, paired_t_test

SCENARIOS = (*SPLIT_SCENARIOS, "pedestrians", "presence")
ALL = "all"

_TITLES = {
    "door": "Door states (binary): MSE per test file",
    "velocity": "Robot navigation speed on one edge (continuous): MSE per test file",
    "pedestrians": "People counts per cell at a corridor T-junction: MSE per grid",
    "presence": "People presence per place (binary, a model per place): MSE per place and file",
}


_FILE_NOTES = {
    "door": " (test_0 is the training set itself: a reconstruction score)",
    "velocity": " (test_0 is the training set itself: a reconstruction score)",
    "pedestrians": (
        " (grids of cell size x time step; see "
        "chronoenv/app/reproduce/pedestrian_scenarios.py). With one training day the weekly "
        "histogram has no data on the test day's weekday and predicts "
        "each cell's training mean, as Mean, whatever its smoothing: it is scored once "
        "(WeekHist_0)"
    ),
    "presence": (
        " of every place (see chronoenv/app/reproduce/presence_scenarios.py for the splits)"
    ),
}


def hypertime_against_fremen_5(result: ScenarioResult) -> str:
    """The paper's claim on a door: the best hypertime model against FreMEn_5."""
    hypertime = [m for m in ("HyT-EM", "HyT-KM") if m in result.best]
    labels = {s.label for s in result.scores}
    if not hypertime or "FreMEn_5" not in labels:
        return ""
    best = min(hypertime, key=result.total)
    label = result.best_label(best)
    _, errors = best_model_errors(result.scores, {best: result.best[best], "FreMEn": 5})
    a, b = errors[label], errors["FreMEn_5"]
    _, p = paired_t_test(a, b)
    return (
        f"{result.name}: the best hypertime model {label} (sum {a.sum():.5f}) against FreMEn_5 "
        f"(sum {b.sum():.5f}): {significance_word(p)} better (one-sided paired t-test, "
        f"p = {p:.3g})."
    )


def reproduce(
    scenario: str,
    data: str | Path,
    out: str | Path,
    models: Iterable[str] | None = None,
    progress: bool = True,
    log: Callable[[str], None] = print,
    protocol: str = "paper",
) -> list[ScenarioResult]:
    """Run one scenario of the paper (or `"all"` of them) on the datasets under `data`;
    results go to OUT/SCENARIO, OUT/claims.json gets this scenario's claims (merged with
    those of scenarios run before into the same OUT), and OUT/README_table.md, the README's
    results table, is written from that file.

    `protocol="held-out"` adds, beside the paper's protocol, each model's parameter chosen
    on a validation block (the last 20 % of the training samples), scored without the test
    file that is the training set itself. A model that failed is in the results'
    `failures`, one line each; the other models are reported. The run holds OUT's lock
    (`chronoenv.utils.locks.output_lock`): a second run on the same OUT is refused with
    OutputInUseError while this one runs.
    """
    if scenario not in (*SCENARIOS, ALL):
        raise ValueError(
            f"unknown scenario {scenario!r}; choose from {', '.join((*SCENARIOS, ALL))}"
        )
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    data, out = Path(data), Path(out)
    with output_lock(out):
        if scenario != ALL:
            return _reproduce(scenario, data, out, models, progress, log, protocol)
        results = []
        for name in SCENARIOS:
            results += _reproduce(name, data, out, models, progress, log, protocol)
        table = write_claims(out, None)
        log(f"all: wrote {table}")
        return results


def _reproduce(
    scenario: str,
    data: Path,
    out: Path,
    models: Iterable[str] | None,
    progress: bool,
    log: Callable[[str], None],
    protocol: str,
) -> list[ScenarioResult]:
    """One scenario of `reproduce` (its output folder's lock held)."""
    start = time.perf_counter()
    run = ReproduceRun(data, out, models, progress, log, protocol)
    if scenario == "presence":
        results = run_presence_scenario(run)
    elif scenario == "pedestrians":
        results = run_pedestrians(run)
    else:
        results = run_split_scenario(scenario, run)
    elapsed = time.perf_counter() - start
    note = (
        f"Paper's protocol: each model's parameter is the one with the lowest sum of MSE over "
        f"the test files{_FILE_NOTES.get(scenario, '')}."
    )
    if protocol == "held-out":
        note += (
            f" Held-out protocol (sections marked so): each model's parameter is chosen on a "
            f"validation block, the last {VALIDATION_FRACTION:.0%} of the training samples "
            f"(the model fitted on the rest), and scored on the test files without the one "
            f"that is the training set itself."
        )
    note += f" Run time {elapsed:.0f} s."
    if scenario == "door":
        note += "\n\n" + "\n".join(hypertime_against_fremen_5(r) for r in results)
    summary = write_summary(out / scenario / "summary.md", _TITLES[scenario], results, note)
    write_claims(out, {scenario: results})
    log(f"{scenario}: wrote {summary} and {out / scenario / 'mse.csv'} ({elapsed:.0f} s)")
    return results
