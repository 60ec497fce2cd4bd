"""The `chronoenv` command: demo, reproduce, compare, fetch, world, forecast, train
(`chronoenv COMMAND -h` for each one's options and their defaults)."""

# The one command-line module: `COMMANDS` is the table of commands, each with its options
# and a small function that turns the parsed options into plain Python arguments of the
# library. `main` ends every command the same way: Ctrl-C is one line and status 130, a bad
# option or a failing disk one line and status 2; `--debug` shows the traceback instead.

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

from chronoenv.app.compare.command import BACKENDS, FULL, QUICK, RELEARN_CHOICES, TASKS
from chronoenv.data.fetch import DEFAULT_TIMEOUT_S, MIRROR_ENV_VAR
from chronoenv.tasks.hours import START_DAYS, WORKING_HOURS
from chronoenv.utils.cache_root import DEFAULT as DEFAULT_CACHE
from chronoenv.utils.cache_root import ENV_VAR as CACHE_ENV_VAR

INTERRUPTED = "interrupted; rerun the same command to resume"
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, what a shell reports for a process Ctrl-C ended
DEBUG_HELP = "on an error or Ctrl-C, show the traceback instead of one line"


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Adds "(default: ...)" to every option's help that does not say its default already;
    options whose default is None or a flag's False say in their help what happens."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default is None or action.default is False:
            return text
        return super()._get_help_string(action) or text


class Command(NamedTuple):
    """A `chronoenv` command: its one-line help, what adds its options to its parser, and
    what runs it from the parsed options (the exit status). A `lazy` command's options are
    added only when the command is run: they come from modules that take a second to
    import."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    lazy: bool = False


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    """The parser of the `chronoenv` command (`argv`: the arguments it will parse, which
    tell whether a lazy command's options are needed)."""
    parser = argparse.ArgumentParser(
        prog="chronoenv", description=__doc__, formatter_class=DefaultsHelpFormatter
    )
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    named = next((arg for arg in argv if not arg.startswith("-")), None)
    for name, command in COMMANDS.items():
        sub = commands.add_parser(
            name,
            help=command.help,
            description=command.help,
            formatter_class=DefaultsHelpFormatter,
        )
        if not command.lazy or name == named:
            command.add_arguments(sub)
        _add_late_debug(sub)
    return parser


def _add_late_debug(parser: argparse.ArgumentParser) -> None:
    """--debug also after the command; SUPPRESS keeps a --debug given before it."""
    parser.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=DEBUG_HELP)


def main(argv: list[str] | None = None) -> int:
    """Run `chronoenv` on `argv` (None: sys.argv); the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(argv).parse_args(argv)
    run = COMMANDS[args.command].run
    if args.debug:
        return run(args)
    try:
        return run(args)
    except KeyboardInterrupt:
        _say(args.command, INTERRUPTED)
        return EXIT_INTERRUPTED
    except (ValueError, OSError, ImportError) as error:  # a full disk and a bad option alike
        _say(args.command, f"error: {_reason(error)}")
        return EXIT_ERROR
    except Exception as error:  # a bug: still one line, the traceback behind --debug
        if _interrupted(error):
            _say(args.command, INTERRUPTED)
            return EXIT_INTERRUPTED
        _say(
            args.command,
            f"error: {type(error).__name__}: {_reason(error)} (rerun with --debug to see where)",
        )
        return EXIT_ERROR


def _interrupted(error: BaseException) -> bool:
    """Whether Ctrl-C is behind `error`: numba returns from compiled code with the
    KeyboardInterrupt set, which Python raises as a SystemError caused by it, and a compiled
    call inside another (a numba object unpickled on first use) stacks one SystemError on
    another."""
    seen: set[int] = set()
    cause: BaseException | None = error
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return True
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return False


def _say(command: str, text: str) -> None:
    print(f"chronoenv {command}: {text}", file=sys.stderr)


def _reason(error: BaseException) -> str:
    """An error's message: the first line (an OSError's names its path), but the whole of a
    ValueError's, whose lines each say something (a ChecksumError's: one per file)."""
    text = str(error).strip() or type(error).__name__
    return text if isinstance(error, ValueError) else text.splitlines()[0]


def model_names(value: str | None, absent: str = "every model") -> list[str] | None:
    """The names (or specs) of a --models option, None when it is `absent` (what the
    command then runs); ValueError when it names none."""
    if value is None:
        return None
    names = [name.strip() for name in value.split(",") if name.strip()]
    if not names:
        raise ValueError(
            f"--models names no model ({value!r}): give comma-separated names, or leave "
            f"--models out for {absent}"
        )
    return names


# ---------------------------------------------------------------------------- demo


def _add_demo_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--weeks", type=int, default=4, help="training weeks")
    parser.add_argument("--seed", type=int, default=0, help="the generated door's seed")
    parser.add_argument("--models", default=None, help="comma-separated subset of the models")


def _run_demo(args: argparse.Namespace) -> int:
    from chronoenv.app.demo import MAX_TRAINING_WEEKS, TEST_WEEKS, run_demo

    if args.weeks < 1:
        raise ValueError(f"--weeks must be at least 1 training week, got {args.weeks}")
    if args.weeks > MAX_TRAINING_WEEKS:
        raise ValueError(
            f"--weeks must be at most {MAX_TRAINING_WEEKS} training weeks (the demo "
            f"tests on the {TEST_WEEKS} after them), got {args.weeks}"
        )
    if args.seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {args.seed}")
    print(run_demo(weeks=args.weeks, seed=args.seed, models=model_names(args.models)))
    return 0


# ----------------------------------------------------------------------- reproduce


def _add_reproduce_arguments(parser: argparse.ArgumentParser) -> None:
    from chronoenv.app.reproduce import ALL, PROTOCOLS, SCENARIOS, VALIDATION_FRACTION

    parser.add_argument(
        "scenario",
        choices=(*SCENARIOS, ALL),
        help=f"the experiment to run ({ALL}: every one in turn)",
    )
    parser.add_argument("--data", type=Path, default=None, help="datasets root (CHRONOENV_DATA)")
    parser.add_argument("--out", type=Path, default=Path("results"), help="output directory")
    parser.add_argument("--models", default=None, help="comma-separated subset of the models")
    parser.add_argument(
        "--protocol",
        choices=PROTOCOLS,
        default="paper",
        help="paper: parameters chosen on the test files (file 0 = the training set "
        f"included); held-out: also chosen on the last {100 * VALIDATION_FRACTION:.0f} %% of the "
        "training samples, file 0 excluded, reported beside the paper's",
    )
    parser.add_argument(
        "--readme",
        type=Path,
        default=None,
        help="splice OUT/README_table.md into this README between its table markers",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def _run_reproduce(args: argparse.Namespace) -> int:
    from chronoenv.app.reproduce import reproduce
    from chronoenv.app.reproduce.claims import TABLE_FILE, splice_table, table_in
    from chronoenv.data import data_dir

    if args.readme is not None:  # checked before the run, which may take minutes
        try:
            table_in(args.readme)
        except (OSError, ValueError) as err:
            raise ValueError(f"--readme: {err}") from err
    results = reproduce(
        args.scenario,
        data_dir(args.data),
        args.out,
        model_names(args.models),
        not args.no_progress,
        protocol=args.protocol,
    )
    if args.readme is not None:
        splice_table(args.readme, (args.out / TABLE_FILE).read_text(encoding="utf-8"))
    failures = [line for result in results for line in result.failures]
    for line in failures:
        _say("reproduce", f"model failed: {line}")
    return 1 if failures else 0


# ------------------------------------------------------------------------- compare


def _add_compare_arguments(parser: argparse.ArgumentParser) -> None:
    """What `chronoenv compare` compares (`_add_compare_run_arguments`: how it runs)."""
    first, last = WORKING_HOURS
    parser.add_argument(
        "--world",
        default=None,
        help="a world of chronoenv.data.worlds.WORLDS, e.g. synthetic or witham, or a world "
        "folder (a directory with world.toml) (None: synthetic, or witham with --data)",
    )
    parser.add_argument(
        "--data",
        type=Path,
        default=None,
        help="recorded datasets root (None: $CHRONOENV_DATA); alone it means --world witham",
    )
    parser.add_argument("--tasks", default=",".join(TASKS), help="comma-separated tasks")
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
    _add_compare_run_arguments(parser)
    parser.add_argument(
        "--hours",
        default=None,
        help=f"local hours START-END when nav and search start (None: the tasks' own, {first:g}-"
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


def _add_compare_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("results/compare"), help="output dir")
    parser.add_argument("--backend", choices=BACKENDS, default="loky", help="where trials run")
    parser.add_argument(
        "--scheduler", default=None, help="Dask scheduler / Ray address (None: local)"
    )
    parser.add_argument("--jobs", type=int, default=-1, help="local parallel jobs (-1: all)")
    parser.add_argument("--quick", action="store_true", help="the small default (minutes)")


_COMPARE_DEFAULT_MODELS = (
    "the preset's models (--models static compares the static planner and the oracle alone)"
)


def _run_compare(args: argparse.Namespace) -> int:
    from chronoenv.app.compare.command import comparison_from_options, run_compare

    comparison = comparison_from_options(
        tasks=args.tasks.split(","),
        models=model_names(args.models, _COMPARE_DEFAULT_MODELS),
        start_hours=None if args.hours is None else _hours(args.hours),
        start_days=args.days,
        agents=[] if args.agents is None else [d for d in args.agents.split(",") if d.strip()],
        **_options(args, "world", "data", "seeds", "episodes", "forecast_step", "splits"),
        **_options(args, "relearn", "quick"),
    )
    return run_compare(
        comparison,
        args.out,
        progress=not args.no_progress,
        render=not args.no_render,
        **_options(args, "backend", "jobs", "scheduler"),
    )


def _options(args: argparse.Namespace, *names: str) -> dict[str, Any]:
    """The parsed options `names`, passed on under the same names."""
    return {name: getattr(args, name) for name in names}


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


# --------------------------------------------------------------------------- fetch


def _add_fetch_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("names", nargs="*", metavar="DATASET", help="datasets to download")
    parser.add_argument(
        "--list",
        action="store_true",
        help="list the known datasets (with DATASET names: their files, sizes and sha256) and exit",
    )
    parser.add_argument(
        "--cache-dir",
        type=Path,
        default=None,
        help=f"cache root (default ${CACHE_ENV_VAR} or {DEFAULT_CACHE})",
    )
    parser.add_argument(
        "--mirror",
        default=None,
        help="base URL or local directory laid out as <mirror>/<dataset>/<file> (default "
        f"${MIRROR_ENV_VAR})",
    )
    parser.add_argument(
        "--verify",
        type=Path,
        default=None,
        metavar="ROOT",
        help="check the copies in ROOT/<dataset>/ against the registry instead of downloading",
    )
    parser.add_argument(
        "--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="seconds per connection/read"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _run_fetch(args: argparse.Namespace) -> int:
    """One line per dataset on stdout: its folder, or its listing (`--list` with names adds
    a line per file: its path, size and sha256)."""
    from chronoenv.data.fetch import fetch, listing, verify
    from chronoenv.data.registry import REGISTRY, get_dataset

    if args.list:
        datasets = [get_dataset(name) for name in args.names] or REGISTRY.values()
        for dataset in datasets:
            print("\n".join(listing(dataset, files=bool(args.names))))
        return 0
    if not args.names:
        raise ValueError(f"name a dataset or use --list; known: {', '.join(REGISTRY)}")
    if not args.timeout > 0:
        raise ValueError(f"--timeout must be > 0 seconds, got {args.timeout}")
    for name in args.names:
        if args.verify is not None:
            folder = verify(name, args.verify / name)
        else:
            folder = fetch(
                name, args.cache_dir, args.mirror, not args.no_progress, timeout=args.timeout
            )
        print(folder)
    return 0


# --------------------------------------------------------------------------- world


def _add_world_arguments(parser: argparse.ArgumentParser) -> None:
    from chronoenv.data.world_write import EXPORTABLE

    actions = parser.add_subparsers(
        dest="action", required=True, metavar="ACTION", help="check, import or export"
    )
    check = _sub_parser(
        actions,
        "check",
        "summarise a world folder (nodes, edges, log span, attempts per edge, warnings)",
    )
    check.add_argument("path", type=Path, metavar="PATH", help="the world folder")
    _add_late_debug(check)
    imports = _sub_parser(actions, "import", "write a world folder from another format")
    formats = imports.add_subparsers(
        dest="format", required=True, metavar="FORMAT", help="strands or rmf"
    )
    strands = _sub_parser(
        formats, "strands", "a STRANDS topological map and its navigation statistics"
    )
    strands.add_argument("source", type=Path, metavar="TMAP.yaml", help="the topological map")
    strands.add_argument(
        "--stats",
        type=Path,
        default=None,
        metavar="NAV_STATS",
        help="navigation statistics (JSON lines or a JSON array; None: an empty log)",
    )
    rmf = _sub_parser(
        formats, "rmf", "an Open-RMF nav graph (the map only: append the log to traversals.csv)"
    )
    rmf.add_argument("source", type=Path, metavar="NAV_GRAPH.yaml", help="the nav graph")
    for sub in (strands, rmf):
        _add_late_debug(sub)
        _add_world_out_arguments(sub)
        sub.add_argument("--name", default=None, help="the world's name (None: the file's stem)")
        sub.add_argument("--timezone", default="UTC", help="the building's IANA time zone")
    export = _sub_parser(actions, "export", "write a built-in world as a world folder")
    export.add_argument("name", choices=EXPORTABLE, help="the built-in world")
    export.add_argument(
        "--data",
        type=Path,
        default=None,
        help="recorded datasets root for witham ($CHRONOENV_DATA)",
    )
    _add_world_out_arguments(export)
    _add_late_debug(export)


def _sub_parser(actions, name: str, text: str) -> argparse.ArgumentParser:
    """The parser of an action of a command (e.g. `world check`)."""
    return actions.add_parser(
        name, help=text, description=text, formatter_class=DefaultsHelpFormatter
    )


def _add_world_out_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="the world folder to write")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --out")


def _run_world(args: argparse.Namespace) -> int:
    if args.action == "check":
        from chronoenv.data.world_report import check_world

        print(check_world(args.path).text())
        return 0
    if args.action == "export":
        from chronoenv.data import data_dir
        from chronoenv.data.world_write import export_world

        data = data_dir(args.data) if args.name == "witham" else None
        write = functools.partial(export_world, args.name, args.out, data)
    else:
        from chronoenv.data.importers import import_rmf, import_strands

        named = {"name": args.name, "timezone": args.timezone, "out": args.out}
        if args.format == "strands":
            write = functools.partial(import_strands, args.source, args.stats, **named)
        else:
            write = functools.partial(import_rmf, args.source, **named)
    if args.out.exists() and not args.overwrite:
        raise ValueError(f"--out {args.out} exists: pass --overwrite to replace it")
    folder = write(overwrite=args.overwrite)
    print(f"wrote world folder {folder} (check it: chronoenv world check {folder})")
    return 0


# ------------------------------------------------------------------------ forecast

STEP_UNITS = {"s": 1.0, "min": 60.0, "h": 3600.0}


def _add_forecast_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", type=Path, required=True, help="the world folder")
    parser.add_argument(
        "--model",
        default="hist",
        help="the temporal model, parameters as name:key=value (e.g. hyt-em:n_components=3)",
    )
    parser.add_argument(
        "--from",
        dest="start",
        default=None,
        help="first row time: ISO 8601 (without an offset: the world's local time) or unix "
        "seconds (None: the first step after the log); may lie after the log's end",
    )
    parser.add_argument(
        "--until",
        default=None,
        help="fit on the attempts before this time (ISO or unix s; None: the whole log)",
    )
    parser.add_argument("--hours", type=float, default=24.0, help="hours forecast")
    parser.add_argument("--step", default="15min", help="row step: 15min, 1h, 900s or seconds")
    parser.add_argument(
        "--out",
        type=Path,
        required=True,
        help="FILE.csv or FILE.json; the figure is written beside it as FILE.png",
    )


def _run_forecast(args: argparse.Namespace) -> int:
    from chronoenv.app.compare.specs import parse_model
    from chronoenv.app.world_forecast import forecast_world, write_forecast
    from chronoenv.data.world_folder import read_world_folder, world_of

    read = read_world_folder(args.world)
    timezone = read.parts.timezone
    forecast = forecast_world(
        read,
        parse_model(args.model),
        start=_instant(args.start, timezone, "--from"),
        hours=args.hours,
        step=_step_seconds(args.step),
        until=_instant(args.until, timezone, "--until"),
    )
    written = write_forecast(forecast, args.out, world_of(read))
    print(f"wrote {', '.join(map(str, written))}")
    return 0


def _instant(text: str | None, timezone: str, option: str) -> float | None:
    """Unix seconds of an ISO 8601 time (naive: in `timezone`) or of unix seconds."""
    from datetime import datetime
    from zoneinfo import ZoneInfo

    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        pass
    try:
        moment = datetime.fromisoformat(text)
    except ValueError:
        raise ValueError(
            f"{option} must be ISO 8601 (e.g. 2024-03-25T07:00) or unix seconds, got {text!r}"
        ) from None
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=ZoneInfo(timezone))
    return moment.timestamp()


def _step_seconds(text: str) -> float:
    """Seconds of a --step such as 15min, 1h, 900s or 900."""
    for unit, seconds in STEP_UNITS.items():
        number = text.strip().removesuffix(unit)
        if number != text.strip() or unit == "s":
            try:
                value = float(number) * seconds
            except ValueError:
                continue
            if math.isfinite(value) and value > 0:
                return value
    raise ValueError(f"--step must be a positive duration such as 15min, 1h or 900s, got {text!r}")


# --------------------------------------------------------------------------- train


def _add_train_arguments(parser: argparse.ArgumentParser) -> None:
    """What `chronoenv train` trains (`_add_train_run_arguments`: how it trains and
    evaluates). The defaults are the RL code's, which needs the optional extra `rl`."""
    try:
        from chronoenv.envs import ENV_IDS
        from planners.rl.algorithms import ALGORITHMS, DEFAULT_ALGO_KWARGS, MASKABLE_PPO, PPO
    except ImportError as err:  # pragma: no cover - without stable-baselines3
        parser.set_defaults(_missing=str(err))
        return
    parser.add_argument("env_id", metavar="ENV_ID", help=f"one of {', '.join(ENV_IDS)}")
    parser.add_argument(
        "--algo", default=MASKABLE_PPO, help=f"{', '.join(ALGORITHMS)} (default {MASKABLE_PPO})"
    )
    parser.add_argument("--timesteps", type=int, default=10_000, help="env steps (default 10000)")
    parser.add_argument(
        "--predictor",
        default="fremen",
        help="what the agent forecasts: a name (default fremen) or a JSON spec such as "
        '\'{"name": "hist", "bins": 24}\'',
    )
    parser.add_argument(
        "--config",
        default=None,
        help='JSON object of the env config, e.g. \'{"world_options": {"n_rooms": 4}}\'',
    )
    parser.add_argument(
        "--world",
        default=None,
        help="the env config's \"world\": a built-in world's name or a world folder (None: "
        "--config's, else synthetic)",
    )
    parser.add_argument(
        "--algo-kwargs",
        default=None,
        help="JSON object of algorithm arguments over the defaults "
        f"({json.dumps(DEFAULT_ALGO_KWARGS[PPO])} for the PPOs), e.g. '{{\"n_steps\": 512}}'",
    )
    parser.add_argument("--seed", type=int, default=0, help="seeds the algorithm and the envs")
    _add_train_run_arguments(parser)


def _add_train_run_arguments(parser: argparse.ArgumentParser) -> None:
    from chronoenv.app.train_command import DEFAULT_N_ENVS
    from planners.rl.train import DEFAULT_TORCH_THREADS

    parser.add_argument(
        "--n-envs",
        type=int,
        default=DEFAULT_N_ENVS,
        help=f"envs stepped together in one process (default {DEFAULT_N_ENVS}): the env's "
        "native vector env where it has one, else SB3's DummyVecEnv",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("results") / "train", help="output directory"
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the agent and evaluation an earlier training left in --out",
    )
    parser.add_argument("--tensorboard", type=Path, default=None, help="TensorBoard log dir")
    parser.add_argument(
        "--episodes", type=int, default=100, help="evaluation episodes per policy (default 100)"
    )
    parser.add_argument(
        "--torch-threads",
        type=int,
        default=DEFAULT_TORCH_THREADS,
        help=f"torch threads (default {DEFAULT_TORCH_THREADS}: small networks train faster)",
    )
    policy = parser.add_mutually_exclusive_group()
    policy.add_argument(
        "--deterministic",
        dest="deterministic",
        action="store_const",
        const=True,
        default=None,
        help="evaluate the agent's most probable actions",
    )
    policy.add_argument(
        "--stochastic",
        dest="deterministic",
        action="store_const",
        const=False,
        help="evaluate the agent sampling its policy (seeded by --seed); default for "
        "TopoNav (see planners.rl.agent.samples_by_default), else --deterministic",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _run_train(args: argparse.Namespace) -> int:
    if hasattr(args, "_missing"):
        print(f"chronoenv train needs the extra rl ({args._missing})", file=sys.stderr)
        return EXIT_ERROR
    from chronoenv.app.train_command import run_train

    predictor = args.predictor
    if predictor.lstrip().startswith("{"):
        predictor = _json_object(predictor, "--predictor")
    return run_train(
        args.env_id,
        predictor=predictor,
        env_config=_train_config(args.config, args.world),
        algo_kwargs=_json_object(args.algo_kwargs, "--algo-kwargs"),
        progress=not args.no_progress,
        **_options(args, "algo", "timesteps", "seed", "n_envs", "out", "overwrite"),
        **_options(args, "tensorboard", "episodes", "torch_threads", "deterministic"),
    )


def _train_config(text: str | None, world: str | None) -> dict:
    """The env config of train's --config with --world's world; a world folder as its
    absolute path with the content trained on (as `chronoenv compare --world` names it, so
    that `compare --agents` finds the agent's world the same)."""
    from chronoenv.app.compare.command import folder_spec

    config = _json_object(text, "--config")
    if world is not None:
        if config.get("world", world) != world:
            raise ValueError(f"--world {world} and --config's world {config['world']!r} differ")
        config["world"] = world
    named = config.get("world")
    spec = folder_spec(named) if isinstance(named, str) else None
    if spec is None:
        return config
    options = {**config.get("world_options", {}), **spec.world_options}
    return {**config, "world": spec.name, "world_options": options}


def _json_object(text: str | None, option: str) -> dict:
    """The JSON object in `text` (None: {}), else ValueError naming the option."""
    if text is None:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"{option}: not JSON ({err.msg} at column {err.colno})") from err
    if not isinstance(value, dict):
        raise ValueError(f"{option} must be a JSON object, got {text!r}")
    return value


COMMANDS: dict[str, Command] = {
    "demo": Command(
        "fit every model on a generated door and print errors", _add_demo_arguments, _run_demo
    ),
    "reproduce": Command(
        "reproduce an experiment of the paper",
        _add_reproduce_arguments,
        _run_reproduce,
        lazy=True,
    ),
    "compare": Command(
        "rank temporal models by the task cost they cause", _add_compare_arguments, _run_compare
    ),
    "fetch": Command(
        "download a dataset into the cache, checking sha256", _add_fetch_arguments, _run_fetch
    ),
    "world": Command(
        "check, import (STRANDS, Open-RMF) or export a world folder",
        _add_world_arguments,
        _run_world,
        lazy=True,
    ),
    "forecast": Command(
        "forecast a world folder's edges and people with a temporal model",
        _add_forecast_arguments,
        _run_forecast,
    ),
    "train": Command(
        "train an RL agent on a registered env (extra rl)",
        _add_train_arguments,
        _run_train,
        lazy=True,
    ),
}


if __name__ == "__main__":
    sys.exit(main())
