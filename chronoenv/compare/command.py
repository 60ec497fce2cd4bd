"""The `chronoenv compare` command: its options (`add_compare_arguments`) and its run
(`run_compare`).

    chronoenv compare [--world NAME | --data DIR] [--tasks nav,terminal,search,schedule]
                      [--models NAME[,NAME...]] [--seeds N] [--out OUT]
                      [--backend loky|dask|ray] [--scheduler ADDRESS] [--quick]
                      [--agents DIR[,DIR...]]

Without --world and --data the built-in synthetic office runs (no data needed); --data
alone means the recorded Witham Wharf world. `--quick` is a small but meaningful default
(`QUICK`): every model but HyT-KM (whose fits take minutes per forecast), fewer seeds,
measured to finish in a few minutes on 2 cores; options given explicitly win over it.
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

import argparse
import math
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from chronoenv.tasks.hours import START_DAYS, WORKING_HOURS

TASKS = "nav,terminal,search,schedule"
RELEARN_CHOICES = ("both", "episode", "daily", "none")
BACKENDS = ("loky", "dask", "ray")
# "skip": models left out of the default model list.
FULL: dict[str, Any] = {"skip": (), "seeds": 5, "episodes": 20}
QUICK: dict[str, Any] = {"skip": ("hyt-km",), "seeds": 3, "episodes": 20}

__all__ = ["FULL", "QUICK", "add_compare_arguments", "comparison_from_args", "run_compare"]


def add_compare_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of `chronoenv compare` to `parser` (run them with `run_compare`)."""
    first, last = WORKING_HOURS
    parser.add_argument(
        "--world",
        default=None,
        help="a world of chronoenv.worlds.WORLDS, e.g. synthetic or witham (None: synthetic, or "
        "witham with --data)",
    )
    parser.add_argument(
        "--data",
        type=Path,
        default=None,
        help="recorded datasets root (None: $CHRONOENV_DATA); alone it means --world witham",
    )
    parser.add_argument("--tasks", default=TASKS, help="comma-separated tasks")
    parser.add_argument(
        "--models",
        default=None,
        help="comma-separated models, parameters as name:key=value (None: every estimator; "
        "--quick: all but hyt-km)",
    )
    parser.add_argument(
        "--seeds",
        type=int,
        default=None,
        help=f"trials per (task, model) (None: {FULL['seeds']}; --quick: {QUICK['seeds']})",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=None,
        help=f"episodes per trial (None: {FULL['episodes']}; --quick: {QUICK['episodes']})",
    )
    parser.add_argument("--out", type=Path, default=Path("results/compare"), help="output dir")
    parser.add_argument("--backend", choices=BACKENDS, default="loky", help="where trials run")
    parser.add_argument(
        "--scheduler", default=None, help="Dask scheduler / Ray address (None: local)"
    )
    parser.add_argument("--jobs", type=int, default=-1, help="local parallel jobs (-1: all)")
    parser.add_argument("--quick", action="store_true", help="the small default (minutes)")
    parser.add_argument(
        "--hours",
        default=None,
        help=f"UTC hours START-END when nav and search start (None: the tasks' own, {first:g}-"
        f"{last:g})",
    )
    parser.add_argument(
        "--days",
        choices=("weekdays", "all"),
        default=None,
        help=f"the days episodes start on (None: the tasks' own, {START_DAYS})",
    )
    parser.add_argument("--forecast-step", type=float, default=900.0, help="forecast bin (s)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument("--no-render", action="store_true", help="no episode pictures")
    parser.add_argument(
        "--splits",
        type=int,
        default=1,
        help="recorded worlds: K learn/act split times (rolling origin), costs pooled (1)",
    )
    parser.add_argument(
        "--relearn",
        choices=RELEARN_CHOICES,
        default="both",
        help="how the model rows learn as they act: within each episode (a belief revised "
        "by every attempt), daily (models updated each night with the robot's attempts), "
        "both (default) or none",
    )
    parser.add_argument(
        "--agents",
        default=None,
        help="comma-separated directories of `chronoenv train`: their agents as rows of their "
        "env's task (the same episodes and metrics)",
    )


def _hours(text: str) -> list[float]:
    """START-END as [start, end] with 0 <= start < end <= 24 (a window within one day)."""
    start, sep, end = text.partition("-")
    try:
        if not sep:
            raise ValueError
        hours = [float(start), float(end)]
    except ValueError:
        raise ValueError(f"--hours must be START-END in hours, e.g. 8-18; got {text!r}") from None
    if not 0 <= hours[0] < hours[1] <= 24:
        raise ValueError(
            f"--hours must be START-END with 0 <= START < END <= 24 (a window within a day), "
            f"got {text!r}"
        )
    return hours


def _check_counts(args: argparse.Namespace) -> None:
    """ValueError naming the option when a count or the forecast step cannot run."""
    counts = (("--seeds", args.seeds), ("--episodes", args.episodes), ("--splits", args.splits))
    for option, value in counts:
        if value is not None and value < 1:
            raise ValueError(f"{option} must be at least 1, got {value}")
    if args.jobs == 0:
        raise ValueError("--jobs must be a number of jobs >= 1 or negative (-1: every core)")
    if not (math.isfinite(args.forecast_step) and args.forecast_step > 0):
        raise ValueError(
            f"--forecast-step must be a positive number of seconds, got {args.forecast_step}"
        )


def comparison_from_args(args: argparse.Namespace):
    """The `chronoenv.compare.comparison.Comparison` the options describe."""
    from chronoenv.data import data_dir
    from chronoenv.worlds import SYNTHETIC, WORLDS
    from predictors import ESTIMATORS

    from .comparison import Comparison
    from .specs import WorldSpec, parse_model
    from .tasks import task_named

    _check_counts(args)
    preset = QUICK if args.quick else FULL
    # Names are matched as --models names are: case and surrounding spaces aside.
    name = args.world.strip().lower() if args.world else None
    name = name or ("witham" if args.data is not None else SYNTHETIC)
    recorded = name in WORLDS and WORLDS[name].recorded
    if args.data is not None and name in WORLDS and not recorded:
        raise ValueError(
            f"--data is the root of recorded datasets, but world {name!r} is generated and "
            "reads none: drop --data, or choose a recorded world (e.g. --world witham)"
        )
    root = str(data_dir(args.data).resolve()) if recorded else None
    tasks = [t.strip().lower() for t in args.tasks.split(",") if t.strip()]
    if args.models is None:
        names = [cls.name for cls in ESTIMATORS if cls.name not in preset["skip"]]
    else:
        names = [m for m in args.models.split(",") if m.strip()]
        if not names:
            raise ValueError(
                f"--models names no model, got {args.models!r}; --models static compares the "
                "static planner and the oracle alone"
            )
    models = [parse_model(m) for m in names]
    # The tasks whose episodes start at a drawn hour of a window (nav and search).
    hour_tasks = [t for t in tasks if "start_hours" in task_named(t).default_options]
    if args.hours is not None and not hour_tasks:
        raise ValueError(
            f"--hours sets the hours episodes start in, which none of --tasks {','.join(tasks)} "
            "draws"
        )
    options: dict[str, dict] = {task: {} for task in tasks}
    for task in tasks:
        if args.hours is not None and task in hour_tasks:
            options[task]["start_hours"] = _hours(args.hours)
        if args.days is not None:
            options[task]["start_days"] = args.days
    return Comparison(
        world=WorldSpec(name, {}, root),
        tasks=tasks,
        models=models,
        seeds=args.seeds if args.seeds is not None else preset["seeds"],
        episodes=args.episodes if args.episodes is not None else preset["episodes"],
        options={task: o for task, o in options.items() if o},
        forecast_step=args.forecast_step,
        relearn=_relearn(args.relearn),
        splits=args.splits,
        agents=[] if args.agents is None else [d for d in args.agents.split(",") if d.strip()],
    )


def _relearn(choice: str) -> tuple[str, ...]:
    """The learning modes of a --relearn choice (see `chronoenv.tasks.base.RELEARN`)."""
    from chronoenv.tasks.base import RELEARN

    return {"both": RELEARN, "none": ()}.get(choice, (choice,))


def run_compare(args: argparse.Namespace) -> int:
    """Run `chronoenv compare`; prints each task's table and the summary's path; the exit
    status (see the module doc)."""
    from .comparison import run_comparison
    from .forecasts import act_grid, world_of
    from .report import task_table
    from .store import output_lock

    try:
        comparison = comparison_from_args(args)
        # The forecast grid is sized before any trial runs: a step too fine for the world's
        # span is refused here (TimeGrid's cap), not by every trial.
        act_grid(world_of(comparison.world), comparison.forecast_step)
        with output_lock(args.out):
            result = run_comparison(
                comparison,
                args.out,
                backend=args.backend,
                n_jobs=args.jobs,
                scheduler=args.scheduler,
                progress=not args.no_progress,
                render=not args.no_render,
            )
    except (ValueError, OSError) as error:  # FileNotFoundError and a full disk included
        reason = _one_line(error) or type(error).__name__
        print(f"chronoenv compare: error: {reason}", file=sys.stderr)
        return 2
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
