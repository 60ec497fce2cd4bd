"""The `chronoenv` command: demo, reproduce, compare, fetch, train (`chronoenv COMMAND -h`
for each one's options and their defaults)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from chronoenv.compare.command import add_compare_arguments, run_compare
from chronoenv.data import data_dir
from chronoenv.data.fetch import add_fetch_arguments, run_fetch


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Adds "(default: ...)" to every option's help that does not say its default already;
    options whose default is None or a flag's False say in their help what happens."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default is None or action.default is False:
            return text
        return super()._get_help_string(action) or text


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    """The parser of the `chronoenv` command.

    The reproduce and train options are added only when argv is that command: they are
    defined by the experiments and by the RL code, about a second each to import.
    """
    parser = argparse.ArgumentParser(
        prog="chronoenv", description=__doc__, formatter_class=DefaultsHelpFormatter
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, text: str) -> argparse.ArgumentParser:
        return commands.add_parser(
            name, help=text, description=text, formatter_class=DefaultsHelpFormatter
        )

    demo = command("demo", "fit every model on a generated door and print errors")
    demo.add_argument("--weeks", type=int, default=4, help="training weeks")
    demo.add_argument("--seed", type=int, default=0, help="the generated door's seed")
    demo.add_argument("--models", default=None, help="comma-separated subset of the models")

    reproduce = command("reproduce", "reproduce an experiment of the paper")
    if argv[:1] == ["reproduce"]:
        _add_reproduce_arguments(reproduce)

    add_compare_arguments(command("compare", "rank temporal models by the task cost they cause"))
    add_fetch_arguments(command("fetch", "download a dataset into the cache, checking sha256"))
    train = command("train", "train an RL agent on a registered env (extra rl)")
    if argv[:1] == ["train"]:
        _add_train_arguments(train)
    return parser


def model_names(value: str | None) -> list[str] | None:
    """The names of a --models option (None: every model); ValueError when it names none."""
    if value is None:
        return None
    names = [name.strip() for name in value.split(",") if name.strip()]
    if not names:
        raise ValueError(
            f"--models names no model ({value!r}): give comma-separated names, or leave "
            "--models out for every model"
        )
    return names


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(argv).parse_args(argv)
    if args.command == "fetch":
        return run_fetch(args)
    if args.command == "compare":
        return run_compare(args)
    if args.command == "train":
        if hasattr(args, "_missing"):
            print(f"chronoenv train needs the extra rl ({args._missing})", file=sys.stderr)
            return 2
        from planners.rl.command import run_train

        return run_train(args)
    try:
        if args.command == "demo":
            from chronoenv.demo import MAX_TRAINING_WEEKS, TEST_WEEKS, run_demo

            if args.weeks < 1:
                raise ValueError(f"--weeks must be at least 1 training week, got {args.weeks}")
            if args.weeks > MAX_TRAINING_WEEKS:
                raise ValueError(
                    f"--weeks must be at most {MAX_TRAINING_WEEKS} training weeks (the demo "
                    f"tests on the {TEST_WEEKS} after them), got {args.weeks}"
                )
            if args.seed < 0:
                raise ValueError(f"--seed must be a non-negative integer, got {args.seed}")
            models = model_names(args.models)
            print(run_demo(weeks=args.weeks, seed=args.seed, models=models))
        elif args.command == "reproduce":
            return _run_reproduce(args)
    except (ValueError, OSError) as err:  # an --out that is a file, a full disk included
        print(f"chronoenv {args.command}: error: {err}", file=sys.stderr)
        return 2
    return 0


def _add_reproduce_arguments(parser: argparse.ArgumentParser) -> None:
    from chronoenv.reproduce import ALL, PROTOCOLS, SCENARIOS, VALIDATION_FRACTION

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
    from chronoenv.reproduce import reproduce
    from chronoenv.reproduce.claims import TABLE_FILE, splice_table, table_in

    if args.readme is not None:  # checked before the run, which may take minutes
        try:
            table_in(args.readme)
        except (OSError, ValueError) as err:
            raise ValueError(f"--readme: {err}") from err
    models = model_names(args.models)
    results = reproduce(
        args.scenario,
        data_dir(args.data),
        args.out,
        models,
        not args.no_progress,
        protocol=args.protocol,
    )
    if args.readme is not None:
        splice_table(args.readme, (args.out / TABLE_FILE).read_text(encoding="utf-8"))
    failures = [line for result in results for line in result.failures]
    for line in failures:
        print(f"chronoenv reproduce: model failed: {line}", file=sys.stderr)
    return 1 if failures else 0


def _add_train_arguments(parser: argparse.ArgumentParser) -> None:
    # The options are defined beside the RL code, which needs the optional extra `rl`.
    try:
        from planners.rl.command import add_train_arguments
    except ImportError as err:  # pragma: no cover - without stable-baselines3
        parser.set_defaults(_missing=str(err))
        return
    add_train_arguments(parser)


if __name__ == "__main__":
    sys.exit(main())
