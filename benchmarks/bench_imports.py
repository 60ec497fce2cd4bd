"""What starting chronoenv costs: importing the envs (which registers the ids without
importing an env module), importing the predictors package (its names resolve on first
use) and reading its every estimator (with scikit-learn), building the `chronoenv` parser
of a command, and making an env, each in a fresh interpreter.
CPU seconds (user + system) are reported beside wall seconds: on a busy machine they are the
steadier measure."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

from chronoenv.utils.markdown import markdown_table

ROOT = Path(__file__).resolve().parents[1]
REPEAT = 5
PARSER = "import sys; from chronoenv.app.cli import build_parser; build_parser(sys.argv[1:])"
CASES: dict[str, list[str]] = {
    "python -c pass (the interpreter alone)": ["-c", "pass"],
    "import chronoenv.envs": ["-c", "import chronoenv.envs"],
    "import predictors": ["-c", "import predictors"],
    "predictors.ESTIMATORS (every model)": ["-c", "import predictors; predictors.ESTIMATORS"],
    "chronoenv parser for fetch": ["-c", PARSER, "fetch"],
    "chronoenv parser for reproduce": ["-c", PARSER, "reproduce"],
    "gym.make chronoenv/TopoNav-v0 (static forecast)": [
        "-c",
        "import gymnasium as gym, chronoenv; gym.make('chronoenv/TopoNav-v0')",
    ],
}


def fresh_run(args: list[str]) -> tuple[float, float]:
    """(wall, CPU) seconds of one `python ARGS` with this repository on the path."""
    environment = {**os.environ, "PYTHONPATH": os.fspath(ROOT)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], env=environment, check=True, capture_output=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall, cpu


def run() -> str:
    rows = []
    for name, args in CASES.items():
        runs = [fresh_run(args) for _ in range(REPEAT)]
        wall, cpu = min(w for w, _ in runs), min(c for _, c in runs)
        rows.append([name, f"{wall:.2f}", f"{cpu:.2f}"])
    table = markdown_table(["fresh interpreter", "wall s (best)", "CPU s (best)"], rows)
    return f"## Start-up costs (best of {REPEAT})\n\n{table}"
