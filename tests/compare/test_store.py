"""trials.jsonl survives interrupts; saved forecasts come back equal."""

from __future__ import annotations

import json

import numpy as np

from chronoenv.compare.store import ForecastStore, TrialLog
from chronoenv.forecast import Forecast
from chronoenv.timegrid import TimeGrid


def test_a_truncated_last_line_is_cut_off_and_appends_stay_valid(tmp_path):
    path = tmp_path / "trials.jsonl"
    path.write_text('{"key": "a", "status": "ok"}\n{"key": "b", "sta')
    log = TrialLog(path)
    assert [r["key"] for r in log.records()] == ["a"]
    assert log.skipped_lines == 1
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
