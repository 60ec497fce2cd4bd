"""The safe-file layer under hostile paths: a symbolic or hard link planted where the tool
locks or appends, a FIFO where it reads, a sparse file of 64 GiB where it hashes, a user's
own file beside its temporary ones, and a run interrupted while it replaces a group of files.
Nothing may hang, nothing of the user's may be written or deleted, and an interrupted group
leaves the old files or the new ones."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from guards import no_hang

from chronoenv.app.cli import main
from chronoenv.app.compare.store import ForecastStore, TrialLog
from chronoenv.core.forecast import Forecast
from chronoenv.core.forecast_cache import CacheEntryWarning, read_forecast
from chronoenv.core.timegrid import TimeGrid
from chronoenv.data.fetch import ChecksumError, DownloadError, fetch, verify
from chronoenv.data.registry import Dataset, DatasetFile
from chronoenv.utils.atomic import MANIFEST, STAGING_PREFIX, committed_together, recover_staged
from chronoenv.utils.locks import LOCK_FILE, OutputInUseError, locked, output_lock
from predictors.safe_files import UnsafeFileError, atomic_path, open_regular, remove_temporaries

USER_TEXT = "a user's own notes\n"
NAME = "toy"
CONTENT = b"1 0\n2 1\n"
GIB = 1 << 30


def user_file(tmp_path: Path) -> Path:
    path = tmp_path / "mine.txt"
    path.write_text(USER_TEXT)
    return path


def registry(contents: dict[str, bytes]) -> dict[str, Dataset]:
    files = tuple(
        DatasetFile(path, len(data), hashlib.sha256(data).hexdigest())
        for path, data in contents.items()
    )
    return {NAME: Dataset(NAME, files, None, "generated test data")}


def local_mirror(tmp_path: Path, contents: dict[str, bytes]) -> Path:
    root = tmp_path / "mirror"
    (root / NAME).mkdir(parents=True)
    for path, data in contents.items():
        (root / NAME / path).write_bytes(data)
    return root


# Links planted where the tool locks or appends ------------------------------------------


def test_compare_refuses_a_lock_that_is_a_symbolic_link_and_leaves_its_target(tmp_path, capsys):
    mine = user_file(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_FILE).symlink_to(mine)
    argv = ["compare", "--out", str(out), "--tasks", "nav", "--models", "mean", "--seeds", "1"]
    assert main([*argv, "--episodes", "1", "--jobs", "1", "--no-progress", "--no-render"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "symbolic link" in err and str(out / LOCK_FILE) in err, err
    assert mine.read_text() == USER_TEXT
    assert not (out / "trials.jsonl").exists()


def test_a_lock_that_is_a_hard_link_fifo_or_folder_is_refused(tmp_path):
    mine = user_file(tmp_path)
    os.link(mine, tmp_path / "hard.lock")
    os.mkfifo(tmp_path / "fifo.lock")
    (tmp_path / "folder.lock").mkdir()
    for name, kind in (("hard", "hard link"), ("fifo", "a FIFO"), ("folder", "regular file")):
        with (
            no_hang(),
            pytest.raises(UnsafeFileError, match=kind),
            locked(tmp_path / f"{name}.lock"),
        ):
            pass
    assert mine.read_text() == USER_TEXT


def test_a_symbolic_link_as_trials_jsonl_is_neither_read_nor_appended_to(tmp_path):
    mine = user_file(tmp_path)
    log = TrialLog(tmp_path / "trials.jsonl")
    log.path.symlink_to(mine)
    for use in (lambda: log.append({"key": "k"}), log.records, log.repair):
        with pytest.raises(UnsafeFileError, match="symbolic link"):
            use()
    assert mine.read_text() == USER_TEXT


def test_a_dangling_symbolic_link_as_trials_jsonl_creates_nothing(tmp_path):
    log = TrialLog(tmp_path / "trials.jsonl")
    log.path.symlink_to(tmp_path / "elsewhere.txt")
    with pytest.raises(UnsafeFileError):
        log.append({"key": "k"})
    assert not (tmp_path / "elsewhere.txt").exists()


def test_fetch_refuses_a_dataset_lock_that_is_a_symbolic_link(tmp_path):
    mine = user_file(tmp_path)
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / f".{NAME}.lock").symlink_to(mine)
    contents = {"notes.txt": CONTENT}
    with pytest.raises(UnsafeFileError, match="symbolic link"):
        fetch(
            NAME, cache, str(local_mirror(tmp_path, contents)), False, registry=registry(contents)
        )
    assert mine.read_text() == USER_TEXT


# FIFOs and huge files where the tool reads -------------------------------------------------


def forecast() -> Forecast:
    grid = TimeGrid(0.0, 60.0, 3)
    return Forecast(grid, np.full((2, 3), 0.5), np.full((2, 3), 9.0), None, "mean")


def test_a_fifo_in_place_of_a_saved_forecast_is_recomputed_with_a_warning(tmp_path):
    store = ForecastStore(tmp_path)
    os.mkfifo(store.path("key"))
    with no_hang(), pytest.warns(CacheEntryWarning, match="FIFO"):
        assert store.load("key") is None
    store.save("key", forecast())  # replaces the FIFO
    loaded = store.load("key")
    assert loaded is not None and np.array_equal(loaded.duration, forecast().duration)


def test_a_fifo_in_place_of_a_forecast_cache_entry_is_rebuilt_with_a_warning(tmp_path):
    os.mkfifo(tmp_path / "entry.npz")
    with no_hang(), pytest.warns(CacheEntryWarning, match="FIFO"):
        assert read_forecast(tmp_path / "entry.npz", TimeGrid(0.0, 60.0, 3)) is None


def test_a_fifo_in_a_mirror_folder_fails_the_fetch_instead_of_hanging(tmp_path):
    contents = {"notes.txt": CONTENT}
    mirror = local_mirror(tmp_path, {})
    os.mkfifo(mirror / NAME / "notes.txt")
    with no_hang(), pytest.raises(DownloadError, match="not a regular file"):
        fetch(NAME, tmp_path / "cache", str(mirror), False, registry=registry(contents))
    assert not (tmp_path / "cache" / NAME / "notes.txt").exists()


def test_verify_fails_fast_on_a_sparse_file_of_64_gib(tmp_path):
    contents = {"notes.txt": CONTENT}
    copy = tmp_path / "copy"
    copy.mkdir()
    with (copy / "notes.txt").open("wb") as sparse:
        sparse.truncate(64 * GIB)
    started = time.perf_counter()
    with pytest.raises(ChecksumError, match="size mismatch") as info:
        verify(NAME, copy, registry=registry(contents))
    assert time.perf_counter() - started < 5  # hashing 64 GiB would take minutes
    assert f"got {64 * GIB} (not hashed)" in str(info.value)


def test_open_regular_checks_the_size_before_reading(tmp_path):
    (tmp_path / "big").write_bytes(b"x" * 100)
    with pytest.raises(UnsafeFileError, match="100 bytes, over the 99 allowed"):
        open_regular(tmp_path / "big", max_bytes=99)
    with open_regular(tmp_path / "big", max_bytes=100) as file:
        assert file.read() == b"x" * 100


# Deleting only what the tool created --------------------------------------------------------


def test_fetch_clean_up_leaves_a_users_tmp_file_in_the_dataset_folder(tmp_path):
    contents = {"notes.txt": CONTENT}
    folder = tmp_path / "cache" / NAME
    folder.mkdir(parents=True)
    (folder / "tmp_notes.txt").write_text(USER_TEXT)
    (folder / "tmpk1ll3d").write_text(USER_TEXT)  # pooch's old pattern: no longer ours
    left = folder / ".notes.4242.0123abcd.tmp.txt"  # atomic_path's, for notes.txt
    left.write_bytes(b"half")
    fetch(
        NAME,
        tmp_path / "cache",
        str(local_mirror(tmp_path, contents)),
        False,
        registry=registry(contents),
    )
    assert (folder / "tmp_notes.txt").read_text() == USER_TEXT
    assert (folder / "tmpk1ll3d").read_text() == USER_TEXT
    assert not left.exists()
    assert (folder / "notes.txt").read_bytes() == CONTENT


def test_remove_temporaries_deletes_only_its_own_pattern(tmp_path):
    target = tmp_path / "agent.zip"
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as temporary:
        temporary.write_bytes(b"x")
        raise KeyboardInterrupt
    assert not temporary.exists()  # an interrupted writer removes its own
    ours = tmp_path / ".agent.12.00ff00ff.tmp.zip"
    ours.write_bytes(b"killed")
    strangers = [
        ".agent.12.00ff00ff.tmp.txt",
        ".agent.x.00ff00ff.tmp.zip",
        "agent.tmp.zip",
        ".agent.tmp",
    ]
    for name in strangers:
        (tmp_path / name).write_text(USER_TEXT)
    (tmp_path / ".agent.13.00ff00ff.tmp.zip").symlink_to(tmp_path / strangers[0])
    assert remove_temporaries(target) == [ours]
    assert all((tmp_path / name).read_text() == USER_TEXT for name in strangers)


# Groups of files committed together --------------------------------------------------------


def write_group(folder: Path, version: str) -> None:
    for name in ("agent.zip", "agent.json", "evaluation.json"):
        (folder / name).write_text(version)


def group_of(folder: Path) -> dict[str, str]:
    return {path.name: path.read_text() for path in folder.iterdir() if path.is_file()}


def test_an_interrupted_group_leaves_the_old_files_and_no_staging(tmp_path):
    write_group(tmp_path, "old")
    with pytest.raises(KeyboardInterrupt), committed_together(tmp_path) as staging:
        (staging / "agent.zip").write_text("new")
        raise KeyboardInterrupt
    assert group_of(tmp_path) == dict.fromkeys(
        ("agent.zip", "agent.json", "evaluation.json"), "old"
    )
    assert [p.name for p in tmp_path.iterdir() if p.is_dir()] == []
    with committed_together(tmp_path) as staging:
        write_group(staging, "new")
    assert group_of(tmp_path) == dict.fromkeys(
        ("agent.zip", "agent.json", "evaluation.json"), "new"
    )


def staged(folder: Path, version: str, manifest: bool) -> Path:
    staging = folder / f"{STAGING_PREFIX}99.0a0b0c0d.tmp"
    staging.mkdir()
    write_group(staging, version)
    if manifest:
        (staging / MANIFEST).write_text(json.dumps(sorted(group_of(staging))))
    return staging


def test_a_group_killed_during_its_renames_is_finished_under_the_next_lock(tmp_path):
    write_group(tmp_path, "old")
    staging = staged(tmp_path, "new", manifest=True)
    os.replace(staging / "agent.zip", tmp_path / "agent.zip")  # killed after the first rename
    with output_lock(tmp_path):
        pass
    assert group_of(tmp_path) == {
        **dict.fromkeys(("agent.zip", "agent.json", "evaluation.json"), "new"),
        LOCK_FILE: "",
    }
    assert not staging.exists()


def test_a_group_killed_before_its_manifest_is_discarded_under_the_next_lock(tmp_path):
    write_group(tmp_path, "old")
    staging = staged(tmp_path, "new", manifest=False)
    with output_lock(tmp_path):
        pass
    assert group_of(tmp_path)["agent.json"] == "old" and not staging.exists()
    recover_staged(tmp_path)  # nothing left to do


def test_ctrl_c_after_train_overwrite_saved_the_agent_leaves_the_old_training(
    tmp_path, monkeypatch
):
    pytest.importorskip("stable_baselines3")
    import chronoenv.app.train_command as command

    write_group(tmp_path, "old")

    def saved_then_interrupted(*args, save_path, **kwargs):
        Path(f"{save_path}.zip").write_text("new")
        Path(f"{save_path}.json").write_text("new")
        raise KeyboardInterrupt  # during the evaluation that follows

    monkeypatch.setattr(command, "train_agent", saved_then_interrupted)
    config = json.dumps({"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}})
    argv = ["train", "chronoenv/TopoNav-v0", "--timesteps", "16", "--config", config]
    argv += ["--predictor", "hist"]
    assert main([*argv, "--out", str(tmp_path), "--overwrite", "--no-progress"]) == 130
    assert {name: text for name, text in group_of(tmp_path).items() if name != LOCK_FILE} == (
        dict.fromkeys(("agent.zip", "agent.json", "evaluation.json"), "old")
    )
    assert [p for p in tmp_path.iterdir() if p.is_dir()] == []


# One lock for every command that writes an output folder -----------------------------------

HOLD = (
    "import sys, time; from chronoenv.utils.locks import output_lock\n"
    "with output_lock(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)\n"
)


def reproduce_door(data: Path, out: Path) -> int:
    argv = ["reproduce", "door", "--data", str(data), "--out", str(out), "--models", "mean"]
    return main([*argv, "--no-progress"])


def test_a_second_reproduce_on_one_out_is_refused_and_a_rerun_after_does_not_fail(tmp_path, capsys):
    from tests.app.reproduce.test_reproduce import write_split

    write_split(tmp_path / "data" / "greg_door_2016_min")
    out = tmp_path / "out"
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline() == "held\n"
        assert reproduce_door(tmp_path / "data", out) == 2
        err = capsys.readouterr().err
        assert f"in use by pid {holder.pid}" in err and err.count("\n") == 1, err
        assert not (out / "door").exists()
    finally:
        holder.kill()
        holder.wait()
    for _ in range(2):
        assert reproduce_door(tmp_path / "data", out) == 0
    rows = (out / "door" / "mse.csv").read_text().splitlines()
    assert len(rows) == 1 + 2  # the header and Mean on two files, not written twice


def test_reproduce_inside_a_held_lock_is_refused(tmp_path):
    from chronoenv.app.reproduce import reproduce

    with output_lock(tmp_path), pytest.raises(OutputInUseError, match="in use by pid"):
        reproduce("door", tmp_path / "data", tmp_path)
