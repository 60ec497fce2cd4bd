"""The command line under hostile conditions: bad outputs, failing disks, an unreachable
scheduler, a second run on one --out, a killed run, malicious option values. Every case
gives a one-line error and a non-zero exit status, never a traceback."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from chronoenv.app.cli import main
from chronoenv.app.compare.store import LOCK_FILE, ForecastStore, TrialLog

# The smallest real run: one task, the static row, one seed of one episode.
TINY = ["--tasks", "nav", "--models", "mean", "--seeds", "1", "--episodes", "1", "--jobs", "1"]
TINY += ["--no-progress", "--no-render"]
CLI = "import sys; from chronoenv.app.cli import main; sys.exit(main(sys.argv[1:]))"


def compare(out: Path, *extra: str) -> int:
    return main(["compare", "--out", str(out), *TINY, *extra])


def one_error_line(capsys, *parts: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("chronoenv compare: error: ") or err.startswith("chronoenv fetch: ")
    for part in parts:
        assert part in err, err
    return err


def test_an_out_that_is_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "out").write_text("mine")
    assert compare(tmp_path / "out") == 2
    one_error_line(capsys, "exists and is not a directory")
    assert (tmp_path / "out").read_text() == "mine"


def test_an_out_below_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    assert compare(tmp_path / "file" / "out") == 2
    one_error_line(capsys, "a parent of it is a file")


def test_a_read_only_disk_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    def read_only(self, record):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self.path))

    monkeypatch.setattr(TrialLog, "append", read_only)
    assert compare(tmp_path) == 2
    one_error_line(capsys, "Read-only file system", "trials.jsonl")


def test_a_full_disk_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    def full(self, key, forecast, data=""):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.folder))

    monkeypatch.setattr(ForecastStore, "save", full)
    assert compare(tmp_path) == 2
    one_error_line(capsys, "No space left on device")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--episodes", "0"], "--episodes must be at least 1"),
        (["--splits", "0"], "--splits must be at least 1"),
        (["--tasks", "terminal", "--hours", "8-10"], "none of --tasks terminal draws"),
        (["--models", ","], "--models names no model"),
        (["--hours", "20-8"], "0 <= START < END <= 24"),
        (["--hours=-3-4"], "--hours must be START-END"),
        (["--forecast-step", "0"], "--forecast-step must be a positive number"),
        (["--forecast-step=-inf"], "--forecast-step must be a positive number"),
        (["--forecast-step", "1e-9"], "over the cap of 16777216 bins"),
        (["--models", "hist:bins=__import__('os').getpid()"], "is not a Python literal"),
        (["--data", "/nonexistent/chronoenv"], "/nonexistent/chronoenv"),
        (["--world", "synthetic", "--data", "/nonexistent"], "world 'synthetic' is generated"),
    ],
)
def test_options_that_cannot_run_are_refused_before_the_run(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert main(["compare", "--out", str(out), *TINY, *argv]) == 2
    one_error_line(capsys, message)
    assert not out.exists()


HOLD = (
    "import sys, time; from chronoenv.app.compare.store import output_lock\n"
    "with output_lock(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)\n"
)


def test_a_second_compare_on_an_out_in_use_is_refused(tmp_path, capsys):
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline() == "held\n"
        assert compare(tmp_path) == 2
        one_error_line(capsys, f"in use by pid {holder.pid} on ", "choose another --out")
        assert not (tmp_path / "trials.jsonl").exists()
    finally:
        holder.kill()
        holder.wait()


def test_a_stale_lock_of_a_dead_run_is_taken_over(tmp_path, capsys):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / LOCK_FILE).write_text(f"pid {dead.pid} on this-host\n")
    assert compare(tmp_path) == 0
    assert (tmp_path / "trials.jsonl").exists()
    assert (tmp_path / LOCK_FILE).read_text() == ""  # released at the end


def test_fetch_refuses_a_cache_that_is_a_file_and_a_nan_timeout(tmp_path, capsys):
    (tmp_path / "cache").write_text("")
    argv = ["fetch", "brayford_presence", "--cache-dir", str(tmp_path / "cache")]
    assert main([*argv, "--mirror", "file:///nowhere", "--no-progress"]) == 2
    one_error_line(capsys, "chronoenv fetch: error: ")
    assert main([*argv, "--timeout", "nan"]) == 2
    one_error_line(capsys, "--timeout must be > 0 seconds, got nan")


@pytest.mark.slow
def test_an_unreachable_dask_scheduler_is_a_one_line_error(tmp_path):
    pytest.importorskip("dask.distributed")
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"}
    argv = ["compare", "--out", str(tmp_path), *TINY, "--backend", "dask"]
    result = subprocess.run(
        [sys.executable, "-c", CLI, *argv, "--scheduler", "tcp://127.0.0.1:1"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.startswith("chronoenv compare: error: cannot reach the Dask scheduler")
    assert result.stderr.count("\n") == 1


def children(pid: int) -> list[int]:
    """Every descendant of `pid` (from /proc)."""
    parents: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            parents.setdefault(parent, []).append(int(entry.name))
    found, todo = [], [pid]
    while todo:
        kids = parents.get(todo.pop(), [])
        found += kids
        todo += kids
    return found


def running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["loky", "dask"])
def test_killing_a_compare_run_ends_its_workers_within_seconds(tmp_path, backend):
    if backend == "dask":
        pytest.importorskip("dask.distributed")
    argv = ["compare", "--out", str(tmp_path), "--tasks", "nav", "--models", "mean,hist,fremen"]
    argv += ["--seeds", "4", "--episodes", "20", "--jobs", "2", "--no-progress", "--no-render"]
    argv += ["--backend", backend]
    run = subprocess.Popen(
        [sys.executable, "-c", CLI, *argv], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    # Killed once the workers run jobs (a forecast was saved): a worker still starting when
    # its parent dies ends as soon as it has started (its first act is to watch its parent).
    deadline = time.monotonic() + 180
    while not list(tmp_path.glob("forecasts/*.npz")) and time.monotonic() < deadline:
        assert run.poll() is None, "the run ended before it could be killed"
        time.sleep(0.2)
    workers = children(run.pid)
    assert len(workers) >= 2, "the run started no worker processes"
    run.send_signal(signal.SIGKILL)
    run.wait()
    deadline = time.monotonic() + 10
    while any(running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    alive = [pid for pid in workers if running(pid)]
    for pid in alive:
        os.kill(pid, signal.SIGKILL)
    assert alive == []


def test_a_trial_log_that_is_a_directory_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "trials.jsonl").mkdir()
    assert compare(tmp_path) == 2
    one_error_line(capsys, "trials.jsonl")


def test_a_forecasts_folder_that_is_a_file_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "forecasts").write_text("")
    assert compare(tmp_path) == 2
    one_error_line(capsys, "forecasts")


def test_fetch_from_a_mirror_of_an_unsupported_scheme_is_a_one_line_error(tmp_path, capsys):
    argv = ["fetch", "brayford_presence", "--cache-dir", str(tmp_path), "--no-progress"]
    assert main([*argv, "--mirror", "gopher://127.0.0.1:1"]) == 2
    one_error_line(capsys, "chronoenv fetch: error: gopher://127.0.0.1:1/brayford_presence/")
