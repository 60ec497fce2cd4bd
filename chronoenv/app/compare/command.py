"""The `chronoenv compare` command's library side: the comparison its options describe
(`comparison_from_options`) and its run (`run_compare`), both on plain Python arguments (the
options themselves are in `chronoenv.app.cli`).

    chronoenv compare [--world NAME|FOLDER | --data DIR] [--tasks nav,terminal,search,schedule]
                      [--models NAME[,NAME...]] [--seeds N] [--out OUT]
                      [--backend loky|dask|ray] [--scheduler ADDRESS] [--quick]
                      [--agents DIR[,DIR...]]

Without --world and --data the built-in synthetic office runs (no data needed); --data
alone means the recorded Witham Wharf world; --world FOLDER a world folder (a directory
holding world.toml, `chronoenv.data.world_folder`), keyed by its content. `--quick` is a
small but meaningful default (`QUICK`): every model but HyT-KM (whose fits take minutes
per forecast), fewer seeds, measured to finish in a few minutes on 2 cores; options given
explicitly win over it.
Without --models every estimator of `predictors.ESTIMATORS` runs (by its `name`).

Exit status: 0 when every requested trial succeeded; 1 when some failed (one line per kind
of failure on stderr: stage, error, message, how many trials); 2 when the run could not start
or stopped (a bad option, an --out in use by another run or not writable, a full disk, an
unreachable scheduler), with a one-line reason. The output folder is locked while a run
uses it.

This module imports the comparison machinery only when the command runs, so that building
the `chronoenv` parser stays fast.
"""

from __future__ import annotations

import math
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import predictors

if TYPE_CHECKING:
    from chronoenv.app.compare.comparison import Comparison
    from chronoenv.app.compare.specs import WorldSpec

TASKS = ("nav", "terminal", "search", "schedule")
RELEARN_CHOICES = ("both", "episode", "daily", "none")
BACKENDS = ("loky", "dask", "ray")
# "skip": models left out of the default model list.
FULL: dict[str, Any] = {"skip": (), "seeds": 5, "episodes": 20}
QUICK: dict[str, Any] = {"skip": ("hyt-km",), "seeds": 3, "episodes": 20}

__all__ = ["FULL", "QUICK", "comparison_from_options", "run_compare"]


def _check_counts(seeds: int | None, episodes: int | None, splits: int, step: float) -> None:
    """ValueError naming the option when a count or the forecast step cannot run."""
    for option, value in (("--seeds", seeds), ("--episodes", episodes), ("--splits", splits)):
        if value is not None and value < 1:
            raise ValueError(f"{option} must be at least 1, got {value}")
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"--forecast-step must be a positive number of seconds, got {step}")


def comparison_from_options(
    *,
    world: str | None = None,
    data: Path | None = None,
    tasks: Sequence[str] = TASKS,
    models: Sequence[str] | None = None,
    seeds: int | None = None,
    episodes: int | None = None,
    start_hours: Sequence[float] | None = None,
    start_days: str | None = None,
    forecast_step: float = 900.0,
    splits: int = 1,
    relearn: str = "both",
    agents: Sequence[str] = (),
    quick: bool = False,
) -> Comparison:
    """The `chronoenv.app.compare.comparison.Comparison` that `chronoenv compare`'s options
    describe: `world` a name of `chronoenv.data.worlds.WORLDS` (None: synthetic, or witham with
    `data`) or a world folder's path, `models` spec texts such as "hist:bins=12" (None:
    every estimator, `quick`: all but those `QUICK` skips), `start_hours` [start, end] of
    the nav and search episodes, `seeds` and `episodes` None for the preset's. World and
    task names are matched case-insensitively, surrounding spaces aside."""
    from chronoenv.app.compare.comparison import Comparison
    from chronoenv.app.compare.specs import parse_model
    from chronoenv.app.compare.task_envs import task_named

    _check_counts(seeds, episodes, splits, forecast_step)
    preset = QUICK if quick else FULL
    chosen = world_spec(world, data)
    task_names = [t.strip().lower() for t in tasks if t.strip()]
    if models is None:
        models = [cls.name for cls in predictors.ESTIMATORS if cls.name not in preset["skip"]]
    # The tasks whose episodes start at a drawn hour of a window (nav and search).
    hour_tasks = [t for t in task_names if "start_hours" in task_named(t).default_options]
    if start_hours is not None and not hour_tasks:
        raise ValueError(
            "--hours sets the hours episodes start in, which none of --tasks "
            f"{','.join(task_names)} draws"
        )
    options: dict[str, dict] = {task: {} for task in task_names}
    for task in task_names:
        if start_hours is not None and task in hour_tasks:
            options[task]["start_hours"] = list(start_hours)
        if start_days is not None:
            options[task]["start_days"] = start_days
    return Comparison(
        world=chosen,
        tasks=task_names,
        models=[parse_model(m) for m in models],
        seeds=seeds if seeds is not None else preset["seeds"],
        episodes=episodes if episodes is not None else preset["episodes"],
        options={task: o for task, o in options.items() if o},
        forecast_step=forecast_step,
        relearn=_relearn(relearn),
        splits=splits,
        agents=list(agents),
    )


def world_spec(world: str | None, data: Path | None) -> WorldSpec:
    """The spec of --world (a name of `WORLDS`, matched as --models names are: case and
    surrounding spaces aside, or a world folder's path) and --data."""
    from chronoenv.app.compare.specs import WorldSpec
    from chronoenv.data import data_dir
    from chronoenv.data.worlds import SYNTHETIC, WORLDS

    name = world.strip().lower() if world else None
    folder = folder_spec(world) if world and name not in WORLDS else None
    if folder is not None:
        if data is not None:
            raise ValueError(
                f"--data is the root of recorded datasets, but --world {world} is a world "
                "folder, which holds its own data: drop --data"
            )
        return folder
    name = name or ("witham" if data is not None else SYNTHETIC)
    recorded = name in WORLDS and WORLDS[name].recorded
    if data is not None and name in WORLDS and not recorded:
        raise ValueError(
            f"--data is the root of recorded datasets, but world {name!r} is generated and "
            "reads none: drop --data, or choose a recorded world (e.g. --world witham)"
        )
    return WorldSpec(name, {}, str(data_dir(data).resolve()) if recorded else None)


def folder_spec(world: str) -> WorldSpec | None:
    """The spec of the world folder `world` names (its absolute path and the sha256 of its
    content), or None when it names no world folder."""
    from chronoenv.app.compare.specs import WorldSpec
    from chronoenv.data.worlds import folder_fingerprint, folder_of

    folder = folder_of(world.strip())
    return None if folder is None else WorldSpec(str(folder), {}, None, folder_fingerprint(folder))


def _relearn(choice: str) -> tuple[str, ...]:
    """The learning modes of a --relearn choice (see `chronoenv.tasks.definition.RELEARN`)."""
    from chronoenv.tasks.definition import RELEARN

    if choice not in RELEARN_CHOICES:
        raise ValueError(f"relearn must be one of {', '.join(RELEARN_CHOICES)}, got {choice!r}")
    return {"both": RELEARN, "none": ()}.get(choice, (choice,))


def run_compare(
    comparison: Comparison,
    out: Path,
    *,
    backend: str = "loky",
    jobs: int = -1,
    scheduler: str | None = None,
    progress: bool = True,
    render: bool = True,
) -> int:
    """Run `comparison` into `out` (locked while it runs); prints each task's table and the
    summary's path; the exit status: 0, or 1 when some trials failed (see the module doc).
    A run that cannot start or stops raises (ValueError, OSError)."""
    from chronoenv.app.compare.comparison import run_comparison
    from chronoenv.app.compare.forecasts import act_grid, world_of
    from chronoenv.app.compare.store import output_lock
    from chronoenv.app.compare.summary import task_table

    if jobs == 0:
        raise ValueError("--jobs must be a number of jobs >= 1 or negative (-1: every core)")
    # The forecast grid is sized before any trial runs: a step too fine for the world's
    # span is refused here (TimeGrid's cap), not by every trial.
    act_grid(world_of(comparison.world), comparison.forecast_step)
    with output_lock(out):
        result = run_comparison(
            comparison,
            out,
            backend=backend,
            n_jobs=jobs,
            scheduler=scheduler,
            progress=progress,
            render=render,
        )
    for summary in result.summaries:
        print(task_table(summary), end="\n\n")
    print(f"wrote {', '.join(str(p) for p in result.files)} ({result.seconds:.0f} s)")
    failed = result.sweep.errors
    for line in failure_lines(failed):
        print(f"chronoenv compare: {line}", file=sys.stderr)
    return 1 if failed else 0


def failure_lines(records: Sequence[dict]) -> list[str]:
    """One line per kind of failure (stage, error type, message) among the failed trial
    records, most frequent first, saying how many trials it failed."""
    kinds = Counter(
        (
            r["error"].get("stage", "trial"),
            r["error"]["type"],
            _one_line(r["error"]["message"]) or "(no message)",
        )
        for r in records
        if r.get("status") != "ok"
    )
    return [
        f"{count} trial(s) failed at the {stage} stage: {kind}: {message}"
        for (stage, kind, message), count in kinds.most_common()
    ]


def _one_line(error: object) -> str:
    """The first line of an error's message ("" for none)."""
    text = str(error).strip()
    return text.splitlines()[0] if text else ""
