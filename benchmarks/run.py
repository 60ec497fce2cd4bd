"""Run every benchmark and write a Markdown report: `python -m benchmarks.run [--out FILE]`.

Suites in FIGURES also draw a figure, written beside the report under the name given there.
"""

from __future__ import annotations

import argparse
import importlib
import platform
from pathlib import Path

SUITES = [
    "bench_predictors",
    "bench_planners",
    "bench_envs",
    "bench_data",
    "bench_world",
    "bench_imports",
    "soak",
    "bench_scaling",
]
FIGURES = {"bench_scaling": "scaling.png"}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out/benchmarks.md"))
    parser.add_argument("--only", choices=SUITES, action="append", help="run only these suites")
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    header = (
        f"# chronoenv benchmarks\n\n{platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}\n"
    )
    args.out.write_text(header)
    for name in args.only or SUITES:
        suite = importlib.import_module(f"benchmarks.{name}")
        if name in FIGURES:
            report = suite.run(figure=args.out.parent / FIGURES[name])
        else:
            report = suite.run()
        print(report, flush=True)
        with args.out.open("a") as f:
            f.write("\n" + report + "\n")
    print(f"\nwritten to {args.out}")


if __name__ == "__main__":
    main()
