"""A whole comparison: temporal models ranked by the task cost they cause.

`run_comparison` builds the trials (every task x row x seed, rows = the static planner, the
models, the oracle), runs them with `run_sweep` (resumable), and writes OUT/summary.csv,
OUT/summary.md and the figures: error_vs_cost.png (the key plot), cost_per_model.png and
episode_<task>.png (one rendered episode per task: where the best model and the static
planner differ most).
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from chronoenv.app.compare.agent_rows import agent_records, agent_row, check_agent
from chronoenv.app.compare.forecasts import world_of
from chronoenv.app.compare.frames import render_episode
from chronoenv.app.compare.metrics import TaskSummary, summarise
from chronoenv.app.compare.specs import TrialSpec, WorldSpec, spec_label
from chronoenv.app.compare.store import FORECASTS_DIR, TRIALS_FILE, ForecastStore, data_fingerprint
from chronoenv.app.compare.summary import plot_costs, plot_error_vs_cost, write_csv, write_markdown
from chronoenv.app.compare.sweep import SweepResult, run_sweep
from chronoenv.app.compare.task_envs import TASK_NAMES, task_named
from chronoenv.app.compare.trial import forecast_key
from chronoenv.core.models import ORACLE, STATIC
from chronoenv.core.timegrid import HOUR
from chronoenv.data.worlds import SYNTHETIC
from chronoenv.tasks.definition import RELEARN
from chronoenv.utils.atomic import committed_together
from chronoenv.utils.checks import positive_int

ORACLE_SPEC = {"name": ORACLE}
COLUMN_INCHES = 3.5  # a paper's column

__all__ = ["Comparison", "ComparisonResult", "run_comparison"]


@dataclass(frozen=True)
class Comparison:
    """What to compare: `models` (spec dicts; the static and oracle rows are added) on
    `tasks` of `world`, `seeds` trials of `episodes` episodes each per (task, row).
    `options` maps a task name to option overrides (see each task's `default_options`).
    `agents` are directories of `chronoenv train` whose agents are rows too
    (`chronoenv.app.compare.agent_rows`)."""

    world: WorldSpec = field(default_factory=WorldSpec)
    tasks: Sequence[str] = TASK_NAMES
    models: Sequence[Mapping[str, Any]] = ()
    seeds: int = 5
    episodes: int = 20
    options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    forecast_step: float = 900.0
    relearn: Sequence[str] = RELEARN
    splits: int = 1
    agents: Sequence[str] = ()

    @functools.cached_property
    def worlds(self) -> list[WorldSpec]:
        """The world of each learn/act split: `world` itself for one split; for K > 1
        (rolling origin, recorded worlds) the world split at K successive times: the
        quantiles 0.3 .. 0.7 (evenly spaced) of its recorded attempt times, else of its span,
        each rounded to the hour. Computed once per comparison (it reads every attempt)."""
        positive_int(self.splits, "splits")
        if self.splits == 1:
            return [self.world]
        if self.world.name == SYNTHETIC:
            raise ValueError("splits apply to recorded worlds; the synthetic one has weeks")
        world = world_of(self.world)
        times = np.concatenate(
            [world.traversal.samples(e, *world.span)[0] for e in range(len(world.edges))]
        )
        if times.size == 0:
            times = np.linspace(*world.span, 1001)
        levels = np.linspace(0.3, 0.7, self.splits)
        splits = np.round(np.quantile(times, levels) / HOUR) * HOUR
        if np.unique(splits).size < splits.size:
            raise ValueError(
                f"splits={self.splits} puts split times within an hour of each other on world "
                f"{world.name!r}: its attempts from the 30 % to the 70 % quantile span "
                f"{(splits[-1] - splits[0]) / HOUR:.0f} h; choose fewer splits"
            )
        options = self.world.options
        return [replace(self.world, options={**options, "split": float(t)}) for t in splits]

    def task_options(self, task) -> dict:
        """The options of `task`: its defaults, "relearn" (where it learns) from `relearn`,
        then the overrides of `options`."""
        given = dict(self.options.get(task.name, {}))
        if "relearn" in task.default_options:
            given.setdefault("relearn", list(self.relearn))
        return task.options(given)

    def rows(self) -> list[dict]:
        """The row specs: static, the models (duplicates dropped), oracle."""
        rows = {spec_label(m): dict(m) for m in ({"name": STATIC}, *self.models, ORACLE_SPEC)}
        return list(rows.values())


@dataclass(frozen=True)
class ComparisonResult:
    summaries: list[TaskSummary]
    sweep: SweepResult
    notes: list[str]
    files: list[Path]
    seconds: float


def trial_specs(comparison: Comparison, log: Callable[[str], None] = print) -> list[TrialSpec]:
    """Every trial of the comparison; tasks the world cannot run are skipped with a note."""
    positive_int(comparison.seeds, "seeds")
    unknown = sorted(set(comparison.options) - set(comparison.tasks))
    if unknown:
        raise ValueError(f"options given for task {unknown[0]!r}, which is not compared")
    world = world_of(comparison.world)
    worlds = comparison.worlds
    rows = comparison.rows()
    specs: list[TrialSpec] = []
    for name in comparison.tasks:
        task = task_named(name)
        options = comparison.task_options(task)
        reason = task.unsupported(task.task_world(world, comparison.world.name, options))
        if reason is not None:
            log(f"skipping task {name!r}: {reason}")
            continue
        specs.extend(
            TrialSpec(
                split,
                name,
                model,
                task.planners[0],
                seed,
                comparison.episodes,
                options,
                comparison.forecast_step,
            )
            for split, model, seed in itertools.product(worlds, rows, range(comparison.seeds))
        )
    if not specs:
        raise ValueError(f"no task of {list(comparison.tasks)} can run on world {world.name!r}")
    return specs


def run_comparison(
    comparison: Comparison,
    out: str | Path,
    backend: str = "loky",
    n_jobs: int = -1,
    scheduler: str | None = None,
    progress: bool = True,
    render: bool = True,
    log: Callable[[str], None] = print,
) -> ComparisonResult:
    """Run (or resume) the comparison into OUT and write its summary and figures.

    Every agent of `comparison.agents` is loaded and checked once, before any trial (a wrong
    agent stops the run), and that load plays its rows. summary.csv, summary.md and the
    figures are committed together (`chronoenv.utils.atomic.committed_together`): a run
    interrupted while writing them leaves the previous run's set whole."""
    start = time.perf_counter()
    out = Path(out)
    notes: list[str] = []

    def note(message: str) -> None:
        notes.append(message)
        log(message)

    specs = trial_specs(comparison, note)
    agents = [
        check_agent(
            d, comparison.world, comparison.tasks, comparison.options, comparison.forecast_step
        )
        for d in comparison.agents
    ]
    for agent in agents:
        if agent.note:
            note(agent.note)
    sweep = run_sweep(specs, out, backend, n_jobs, scheduler, progress, log=log)
    if sweep.skipped_lines:
        note(f"{sweep.skipped_lines} unreadable line(s) of trials.jsonl were skipped")
    agent_rows = [
        record
        for agent in agents
        for record in agent_records(
            agent.directory,
            comparison.world,
            comparison.tasks,
            comparison.seeds,
            comparison.episodes,
            comparison.options,
            comparison.forecast_step,
            loaded=agent.loaded,
        )
    ]
    summaries = summarise([*sweep.records, *agent_rows])
    with committed_together(out) as staging:
        staged = _write_summary(comparison, specs, sweep, summaries, out, staging, render, note)
        seconds = time.perf_counter() - start
        header = _header(comparison, sweep, summaries, seconds, backend)
        figures = [f for f in staged if f.suffix == ".png"]
        per_split = _per_split(comparison, sweep.records)
        staged.insert(
            1,
            write_markdown(
                summaries,
                staging / "summary.md",
                "chronoenv compare: temporal models ranked by task cost",
                header + notes,
                sweep.errors,
                figures,
                per_split,
            ),
        )
    files = [out / f.name for f in staged]
    trials = out / TRIALS_FILE
    if trials.exists():  # the log every trial appends to, read back on a rerun
        files.append(trials)
    return ComparisonResult(summaries, sweep, notes, files, seconds)


def _write_summary(
    comparison: Comparison,
    specs: Sequence[TrialSpec],
    sweep: SweepResult,
    summaries: list[TaskSummary],
    out: Path,
    staging: Path,
    render: bool,
    note: Callable[[str], None],
) -> list[Path]:
    """summary.csv and the figures of the comparison in `staging` (episodes rendered from
    the forecasts stored in `out`)."""
    files = [
        write_csv(summaries, staging / "summary.csv"),
        plot_error_vs_cost(summaries, staging / "error_vs_cost.png"),
        plot_costs(summaries, staging / "cost_per_model.png"),
        plot_costs(summaries, staging / "cost_per_model_column.png", width=COLUMN_INCHES),
    ]
    if render:
        files += _render_episodes(specs, sweep.records, summaries, out, staging, note)
    return files


def _header(
    comparison: Comparison,
    sweep: SweepResult,
    summaries: list[TaskSummary],
    seconds: float,
    backend: str,
) -> list[str]:
    """The lines that head summary.md: what was compared, how, and how long it took."""
    world = world_of(comparison.world)
    header = [
        f"world {world.name!r}; tasks {', '.join(s.task for s in summaries)}; rows "
        f"{', '.join(spec_label(m) for m in comparison.rows())}"
        + "".join(f", {spec_label(agent_row(d))}" for d in comparison.agents),
        f"{comparison.seeds} seed(s) x {comparison.episodes} episode(s) per (task, row); "
        f"forecast bins of {comparison.forecast_step:g} s; {sweep.ran} trial(s) and "
        f"{sweep.fitted} forecast(s) run now, {len(sweep.errors)} failed; "
        f"{seconds:.0f} s (backend {backend})",
        "learning of the model rows (nav, schedule): "
        + (", ".join(comparison.relearn) or "none")
        + "; the static and oracle rows never learn",
    ]
    if comparison.splits > 1:
        times = [_utc(w.options["split"]) for w in comparison.worlds]
        header.append(
            f"{comparison.splits} learn/act splits (rolling origin) at {', '.join(times)} UTC; "
            "costs pooled over them, episodes paired within each"
        )
    return header


def _per_split(comparison: Comparison, records: Sequence[Mapping]) -> list[tuple[str, list]]:
    """With several splits, each split's own summaries, headed by its split time."""
    if comparison.splits == 1:
        return []
    sections = []
    for world in comparison.worlds:
        mine = [r for r in records if r["spec"]["world"] == world.as_dict()]
        sections.append((f"split at {_utc(world.options['split'])} UTC", summarise(mine)))
    return sections


def _utc(t: float) -> str:
    return datetime.fromtimestamp(t, UTC).strftime("%Y-%m-%d %H:%M")


def _render_episodes(
    specs: Sequence[TrialSpec],
    records: Sequence[Mapping],
    summaries: Sequence[TaskSummary],
    out: Path,
    folder: Path,
    note: Callable[[str], None],
) -> list[Path]:
    """episode_<task>.png in `folder`: an episode of seed 0 with the agent of the task's
    best row that is not the oracle (the lowest mean cost): the episode where its cost
    differs most from the static planner's (the first one if they never differ). The
    forecasts are those stored in `out`."""
    store = ForecastStore(out / FORECASTS_DIR)
    shown = specs[0].world.as_dict()  # with several splits, the episodes of the first
    costs = {
        (r["spec"]["task"], spec_label(r["spec"]["model"]), r["spec"]["seed"]): r["costs"]
        for r in records
        if r.get("status") == "ok" and r["spec"]["world"] == shown
    }
    paths = []
    for summary in summaries:
        rows = [r for r in summary.rows if r.kind != "oracle" and r.cost is not None]
        if not rows:
            continue
        best = min(rows, key=lambda r: (r.measured_cost.mean, r.model != STATIC)).model
        spec = next(
            s
            for s in specs
            if (s.task, s.label, s.seed, s.world) == (summary.task, best, 0, specs[0].world)
        )
        ours = costs.get((summary.task, best, 0))
        static = costs.get((summary.task, STATIC, 0))
        index, context = 0, "; shown: the first episode (no static costs to compare)"
        if ours and static and len(ours) == len(static):
            index = int(np.argmax(np.abs(np.subtract(ours, static))))
            if best != STATIC:
                context = (
                    f"; the static planner's: {static[index]:.4g}. Shown because {best}, the "
                    "cheapest row, differs most from static here"
                )
        key = forecast_key(spec)
        try:
            paths.append(
                render_episode(
                    spec,
                    folder / f"episode_{summary.task}.png",
                    None if key is None else store.load(key, data_fingerprint(spec.world)),
                    index=index,
                    context=context,
                )
            )
        except (ValueError, RuntimeError) as error:
            note(f"could not render an episode of {summary.task!r}: {error}")
    return paths
