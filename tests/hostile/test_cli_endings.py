"""How every `chronoenv` command ends when it cannot finish: Ctrl-C is one line and status
130, an OSError (full disk, read-only disk) one line naming the path and status 2, a bug one
line and status 2; `--debug` (before or after the command) shows the traceback instead."""

from __future__ import annotations

import errno
import importlib
import json
import os
import pathlib
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from chronoenv.app.cli import main

ROOT = Path(__file__).resolve().parents[2]
CLI = "import sys; from chronoenv.app.cli import main; sys.exit(main(sys.argv[1:]))"
INTERRUPTED = "interrupted; rerun the same command to resume"
TINY = ["--tasks", "nav", "--models", "mean", "--seeds", "1", "--episodes", "1", "--jobs", "1"]
TINY += ["--no-progress", "--no-render"]
SMALL_OFFICE = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}}
TINY_TRAIN = ["--predictor", "hist", "--config", json.dumps(SMALL_OFFICE), "--n-envs", "2"]
TINY_TRAIN += ["--algo-kwargs", '{"n_steps": 16, "batch_size": 32, "n_epochs": 1}']
TINY_TRAIN += ["--episodes", "1", "--no-progress"]

# Each command's argv and the library function it calls (patched to fail).
COMMANDS = {
    "demo": (["demo"], "chronoenv.app.demo", "run_demo"),
    "reproduce": (["reproduce", "door"], "chronoenv.app.reproduce", "reproduce"),
    "compare": (["compare", *TINY], "chronoenv.app.compare.command", "run_compare"),
    "fetch": (["fetch", "brayford_presence"], "chronoenv.data.fetch", "fetch"),
    "train": (["train", "chronoenv/TopoNav-v0"], "chronoenv.app.train_command", "run_train"),
}


def failing(monkeypatch, command: str, error: BaseException) -> list[str]:
    """`command`'s argv, with the library function it calls raising `error`."""
    argv, module, name = COMMANDS[command]
    if command == "train":
        pytest.importorskip("stable_baselines3")

    def fail(*args, **kwargs):
        raise error

    # By module object: chronoenv.data's `fetch` function hides its module's dotted name.
    monkeypatch.setattr(importlib.import_module(module), name, fail)
    return argv


def run_and_stderr(capsys, argv: list[str]) -> tuple[int, str]:
    status = main(argv)
    return status, capsys.readouterr().err


@pytest.mark.parametrize("command", COMMANDS)
def test_ctrl_c_in_any_command_is_one_line_and_status_130(monkeypatch, capsys, command):
    argv = failing(monkeypatch, command, KeyboardInterrupt())
    assert run_and_stderr(capsys, argv) == (130, f"chronoenv {command}: {INTERRUPTED}\n")


@pytest.mark.parametrize("command", COMMANDS)
def test_an_os_error_in_any_command_is_one_line_naming_the_path(monkeypatch, capsys, command):
    error = PermissionError(errno.EACCES, os.strerror(errno.EACCES), "/srv/out/summary.md")
    argv = failing(monkeypatch, command, error)
    assert run_and_stderr(capsys, argv) == (
        2,
        f"chronoenv {command}: error: [Errno 13] Permission denied: '/srv/out/summary.md'\n",
    )


def test_ctrl_c_inside_compiled_code_is_an_interruption_too(monkeypatch, capsys):
    """A numba call interrupted by Ctrl-C returns with KeyboardInterrupt set: Python raises
    SystemError from it."""
    error = SystemError("CPUDispatcher(...) returned a result with an exception set")
    error.__cause__ = KeyboardInterrupt()
    argv = failing(monkeypatch, "demo", error)
    assert run_and_stderr(capsys, argv) == (130, f"chronoenv demo: {INTERRUPTED}\n")


def test_ctrl_c_two_compiled_calls_deep_is_an_interruption_too(monkeypatch, capsys):
    """Ctrl-C while numba unpickles an object inside a compiled call: a SystemError caused
    by a SystemError caused by the KeyboardInterrupt (seen in `chronoenv train`)."""
    inner = SystemError("<function _numba_unpickle> returned a result with an exception set")
    inner.__cause__ = KeyboardInterrupt()
    error = SystemError("CPUDispatcher(goal_profile) returned a result with an exception set")
    error.__cause__ = inner
    argv = failing(monkeypatch, "demo", error)
    assert run_and_stderr(capsys, argv) == (130, f"chronoenv demo: {INTERRUPTED}\n")


def test_an_error_raised_while_handling_another_is_still_a_bug(monkeypatch, capsys):
    error = RuntimeError("boom")
    error.__context__ = ValueError("first")
    argv = failing(monkeypatch, "demo", error)
    assert run_and_stderr(capsys, argv)[0] == 2


def test_a_bug_is_one_line_without_a_traceback(monkeypatch, capsys):
    argv = failing(monkeypatch, "demo", RuntimeError("boom\nsecond line"))
    assert run_and_stderr(capsys, argv) == (
        2,
        "chronoenv demo: error: RuntimeError: boom (rerun with --debug to see where)\n",
    )


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_shows_the_error_itself(monkeypatch, capsys, where):
    argv = failing(monkeypatch, "demo", KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        main(["--debug", *argv] if where == "before" else [*argv, "--debug"])
    with pytest.raises(ValueError, match="--weeks must be at least 1 training week"):
        main(
            ["--debug", "demo", "--weeks", "0"]
            if where == "before"
            else ["demo", "--weeks", "0", "--debug"]
        )
    assert capsys.readouterr().err == ""


def disk_full(monkeypatch) -> None:
    """Every whole-file write fails as on a full disk: an OSError naming no file."""

    def full(self, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(pathlib.Path, "write_bytes", full)


def test_compare_onto_a_full_disk_is_one_line_naming_the_file(tmp_path, monkeypatch, capsys):
    disk_full(monkeypatch)
    status, err = run_and_stderr(capsys, ["compare", "--out", str(tmp_path), *TINY])
    summary = tmp_path / "summary.md"
    assert (status, err) == (
        2,
        f"chronoenv compare: error: [Errno 28] No space left on device: '{summary}'\n",
    )
    assert sorted(p.name for p in tmp_path.iterdir() if ".tmp" in p.name) == []


def test_train_onto_a_full_disk_is_one_line_naming_the_file(tmp_path, monkeypatch, capsys):
    pytest.importorskip("stable_baselines3")
    disk_full(monkeypatch)
    argv = ["train", "chronoenv/TopoNav-v0", "--timesteps", "32", "--out", str(tmp_path)]
    status, err = run_and_stderr(capsys, [*argv, *TINY_TRAIN])
    sidecar = tmp_path / "agent.json"
    assert (status, err) == (
        2,
        f"chronoenv train: error: [Errno 28] No space left on device: '{sidecar}'\n",
    )


def test_a_read_only_out_is_one_line_naming_it(tmp_path, monkeypatch, capsys):
    # The tests run as root, whom chmod does not stop: the file system's answer is simulated.
    out = tmp_path / "readonly" / "out"
    make_dir = pathlib.Path.mkdir

    def read_only(self, *args, **kwargs):
        if self.is_relative_to(tmp_path / "readonly"):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self))
        return make_dir(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "mkdir", read_only)
    status, err = run_and_stderr(capsys, ["compare", "--out", str(out), *TINY])
    assert (status, err) == (
        2,
        f"chronoenv compare: error: [Errno 30] Read-only file system: '{out}'\n",
    )


def started(argv: list[str], folder: Path, ready: str) -> subprocess.Popen:
    """`chronoenv argv` in a process group of its own (as a shell runs it), once the
    pattern `ready` matches a file in `folder` (the run is under way)."""
    run = subprocess.Popen(
        [sys.executable, "-c", CLI, *argv],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 240
    while not list(folder.glob(ready)):
        assert run.poll() is None, run.communicate()[1]
        assert time.monotonic() < deadline, "the run did not get under way"
        time.sleep(0.1)
    return run


def ctrl_c(run: subprocess.Popen) -> tuple[int, str]:
    """Ctrl-C in a terminal: SIGINT to the whole process group; the status and stderr."""
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    return run.returncode, err


def test_ctrl_c_mid_compare_with_workers_is_one_line_and_130(tmp_path):
    argv = ["compare", "--out", str(tmp_path), "--tasks", "nav", "--models", "mean,hist,fremen"]
    argv += ["--seeds", "4", "--episodes", "20", "--jobs", "2", "--no-progress", "--no-render"]
    run = started(argv, tmp_path, "forecasts/*.npz")
    assert ctrl_c(run) == (130, f"chronoenv compare: {INTERRUPTED}\n")


def test_ctrl_c_mid_train_is_one_line_and_130(tmp_path):
    pytest.importorskip("stable_baselines3")
    argv = ["train", "chronoenv/TopoNav-v0", "--timesteps", "1000000", "--out", str(tmp_path)]
    argv += ["--tensorboard", str(tmp_path / "tb"), *TINY_TRAIN]
    run = started(argv, tmp_path, "tb/*/events.out.tfevents.*")
    assert ctrl_c(run) == (130, f"chronoenv train: {INTERRUPTED}\n")
