"""trials.jsonl survives interrupts; saved forecasts come back equal."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from chronoenv.app.compare.specs import WorldSpec
from chronoenv.app.compare.store import (
    LOCK_FILE,
    ForecastStore,
    OutputInUseError,
    TrialLog,
    TruncatedLineWarning,
    data_fingerprint,
    output_lock,
)
from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import TimeGrid
from chronoenv.data.synthetic import GENERATOR_VERSION


def test_a_truncated_last_line_is_cut_off_and_appends_stay_valid(tmp_path):
    path = tmp_path / "trials.jsonl"
    path.write_text('{"key": "a", "status": "ok"}\n{"key": "b", "sta')
    log = TrialLog(path)
    assert [r["key"] for r in log.records()] == ["a"]
    assert log.skipped_lines == 1
    with pytest.warns(TruncatedLineWarning, match=r"trials\.jsonl:2: dropped a cut last line"):
        assert log.repair() is True
    assert path.read_text() == '{"key": "a", "status": "ok"}\n'
    assert log.repair() is False
    log.append({"key": "b", "status": "ok"})
    assert [json.loads(line)["key"] for line in path.read_text().splitlines()] == ["a", "b"]


def test_latest_and_finished_records(tmp_path):
    log = TrialLog(tmp_path / "trials.jsonl")
    assert log.records() == [] and log.finished() == set()
    log.append({"key": "a", "status": "error"})
    log.append({"key": "b", "status": "ok"})
    log.append({"key": "a", "status": "ok", "run": 2})
    (tmp_path / "trials.jsonl").open("a").write("not json\n[1, 2]\n")
    assert log.latest()["a"]["run"] == 2
    assert set(log.latest(["b"])) == {"b"}
    assert log.finished() == {"a", "b"}
    assert log.skipped_lines == 2


def test_a_whole_last_record_without_its_newline_is_kept(tmp_path):
    path = tmp_path / "trials.jsonl"
    path.write_text('{"key": "a", "status": "ok"}\n{"key": "b", "status": "ok"}')
    log = TrialLog(path)
    assert log.repair() is False
    log.append({"key": "c", "status": "ok"})
    assert [r["key"] for r in log.records()] == ["a", "b", "c"]


def test_records_of_other_data_do_not_count(tmp_path):
    log = TrialLog(tmp_path / "trials.jsonl")
    log.append({"key": "a", "status": "ok", "data": "old"})
    log.append({"key": "b", "status": "ok"})
    assert log.finished({"a": "new", "b": ""}) == {"b"}
    assert log.finished({"a": "old", "b": "new"}) == {"a"}
    assert set(log.latest({"a": "new"})) == set()


def test_the_data_fingerprint_follows_the_files(tmp_path):
    # the synthetic world reads no data: its fingerprint is its generator's version
    assert data_fingerprint(WorldSpec()) == f"generator {GENERATOR_VERSION}"
    (tmp_path / "door").mkdir()
    (tmp_path / "door" / "a.txt").write_text("1 0\n")
    world = WorldSpec("witham", {}, str(tmp_path))
    first = data_fingerprint(world)
    assert len(first) == 16 and data_fingerprint(world) == first
    (tmp_path / "door" / "a.txt").write_text("1 0\n2 1\n")  # another size
    second = data_fingerprint(world)
    (tmp_path / "door" / "b.txt").write_text("")
    third = data_fingerprint(world)
    os.utime(tmp_path / "door" / "b.txt", ns=(0, 0))  # only the mtime changes
    assert len({first, second, third, data_fingerprint(world)}) == 4


def test_a_forecast_round_trips(tmp_path):
    grid = TimeGrid(1000.0, 900.0, 3)
    rng = np.random.default_rng(0)
    with_people = Forecast(grid, rng.random((2, 3)), rng.random((2, 3)), rng.random((4, 3)), "m")
    without = Forecast(grid, rng.random((2, 3)), rng.random((2, 3)), None, "n")
    store = ForecastStore(tmp_path / "forecasts")
    assert store.load("k1") is None
    store.save("k1", with_people)
    store.save("k2", without)
    back = store.load("k1")
    assert back.grid == grid and back.model == "m"
    np.testing.assert_array_equal(back.people, with_people.people)
    np.testing.assert_array_equal(back.success, with_people.success)
    assert store.load("k2").people is None
    assert not list((tmp_path / "forecasts").glob("*.tmp*"))
    store.path("k1").write_bytes(b"garbage")
    assert store.load("k1") is None


def test_a_forecast_of_other_data_is_not_served(tmp_path):
    grid = TimeGrid(0.0, 900.0, 2)
    forecast = Forecast(grid, np.ones((1, 2)), np.ones((1, 2)), None, "m")
    store = ForecastStore(tmp_path)
    store.save("k", forecast, data="abc")
    assert store.load("k", "abc") is not None
    assert store.load("k") is None and store.load("k", "abd") is None
    store.path("k", "abc").write_bytes(store.path("k", "abc").read_bytes()[:100])  # cut
    assert store.load("k", "abc") is None


HOLD = (
    "import sys, time; from chronoenv.app.compare.store import output_lock\n"
    "with output_lock(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)\n"
)


def test_a_locked_output_folder_refuses_a_second_user_until_its_holder_dies(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline() == "held\n"
        with (
            pytest.raises(OutputInUseError, match=rf"in use by pid {holder.pid} on "),
            output_lock(tmp_path),
        ):
            pass
    finally:
        holder.kill()
        holder.wait()
    # The killed holder's lock file stays, naming it; its lock went with it.
    assert f"pid {holder.pid}" in (tmp_path / LOCK_FILE).read_text()
    with output_lock(tmp_path):
        assert f"pid {os.getpid()}" in (tmp_path / LOCK_FILE).read_text()
    with output_lock(tmp_path):  # released at the end of the block: usable again
        pass


def test_a_lock_on_a_file_or_a_folder_below_a_file_is_a_value_error(tmp_path):
    (tmp_path / "file").write_text("")
    with (
        pytest.raises(ValueError, match="exists and is not a directory"),
        output_lock(tmp_path / "file"),
    ):
        pass
    with (
        pytest.raises(ValueError, match="a parent of it is a file"),
        output_lock(tmp_path / "file" / "out"),
    ):
        pass
