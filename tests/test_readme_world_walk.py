"""The README's walk from an empty folder to `world check`, `compare --world`, `forecast`
and `train` on one's own building: its bash blocks run in order, as written, in an empty
folder (`chronoenv` is this checkout's `python -m chronoenv`)."""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
WALK = re.search(
    r"<!-- world-walk -->(.*?)<!-- /world-walk -->",
    (ROOT / "README.md").read_text(encoding="utf-8"),
    re.S,
)
BLOCKS = re.findall(r"^```bash\n(.*?)^```", WALK.group(1) if WALK else "", re.M | re.S)


def test_the_walk_has_its_blocks():
    assert len(BLOCKS) == 3


@pytest.mark.slow
def test_the_walk_runs_from_an_empty_folder(tmp_path):
    shell = f'chronoenv() {{ "{sys.executable}" -m chronoenv "$@"; }}\nset -e\n'
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "CHRONOENV_CACHE": str(tmp_path / "cache"),
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
    }
    done = subprocess.run(
        ["bash", "-c", shell + "\n".join(BLOCKS)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "4 nodes, 4 edges.csv rows = 8 directed edges" in done.stdout
    assert "World('my building', 4 nodes, 8 edges) Europe/London" in done.stdout
    rows = list(csv.DictReader((tmp_path / "results" / "forecast.csv").open()))
    assert len(rows) == 8 * 12 and rows[0]["local_time"] == "2024-03-18T07:00:00+00:00"
    # Corridor -> Lab 2.01: 6 attempts in the log, 1 a success: fewer than 10, its mean.
    lab = [float(r["p_success"]) for r in rows if r["element"] == "Corridor--Lab 2.01"]
    assert lab == pytest.approx([1 / 6] * 12, abs=1e-6)
    assert "agent(dir='agent')" in (tmp_path / "results" / "with_agent" / "summary.md").read_text()
