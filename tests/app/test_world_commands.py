"""`chronoenv world check|import|export` and `chronoenv forecast` on world folders: what they
print and write, checked against the folder's own rows counted by hand; bad input is one
line naming file:line:col."""

from __future__ import annotations

import csv
import json
from datetime import datetime
from zoneinfo import ZoneInfo

import numpy as np
import pytest
import yaml
from world_folders import (
    TRAVERSALS_CSV,
    office_door_open,
    write_folder,
    write_office,
)

from chronoenv.app.cli import main
from chronoenv.data import read_world_folder


def run(capsys, *args: str) -> tuple[int, str, str]:
    status = main(list(args))
    out, err = capsys.readouterr()
    return status, out, err


def test_world_check_prints_attempts_and_rates_per_edge(tmp_path, capsys):
    folder = write_folder(tmp_path)
    status, out, _ = run(capsys, "world", "check", str(folder))
    assert status == 0
    assert "3 nodes, 3 edges.csv rows = 6 directed edges" in out
    # By hand from TRAVERSALS_CSV: Lab 1 -> main_hall once, a success.
    rows = list(csv.DictReader(TRAVERSALS_CSV.splitlines()))
    assert sum(r["from"] == "Lab 1" and r["to"] == "main_hall" for r in rows) == 1
    assert any(
        line.split() == ["Lab", "1--main_hall", "1", "100.0", "%"] for line in out.splitlines()
    )
    assert "time zone Europe/London" in out


def test_world_check_of_a_bad_folder_is_one_line_naming_file_line_and_column(tmp_path, capsys):
    folder = write_folder(tmp_path, traversals_csv=TRAVERSALS_CSV + "1704106800,Lab 1,Sofas,3,1\n")
    status, out, err = run(capsys, "world", "check", str(folder))
    assert status == 2 and out == ""
    assert err.count("\n") == 1
    assert f"{folder / 'traversals.csv'}:6:" in err and "Sofas" in err


def test_world_export_writes_a_folder_and_refuses_to_overwrite_it(tmp_path, capsys):
    out = tmp_path / "synthetic"
    status, printed, _ = run(capsys, "world", "export", "synthetic", "--out", str(out))
    assert status == 0 and str(out) in printed
    parts = read_world_folder(out).parts
    assert parts.people is not None and len(parts.traversals) > 0
    status, _, err = run(capsys, "world", "export", "synthetic", "--out", str(out))
    assert status == 2 and "--overwrite" in err


def test_world_import_strands_and_rmf(tmp_path, capsys):
    tmap = [
        {
            "meta": {"node": name},
            "node": {
                "name": name,
                "pose": {"position": {"x": x, "y": 0.0}},
                "edges": [{"edge_id": f"{name}_{to}", "node": to}],
            },
        }
        for name, x, to in (("Dock", 0.0, "Door 1"), ("Door 1", 2.0, "Dock"))
    ]
    (tmp_path / "map.tmap").write_text(yaml.safe_dump(tmap))
    stats = {
        "origin": "Dock",
        "target": "Door 1",
        "edge_id": "Dock_Door 1",
        "status": "success",
        "date_started": "",
        "date_finished": "",
        "operation_time": 4.5,
        "_meta": {"epoch": 1704096000},
    }
    (tmp_path / "stats.jsonl").write_text(json.dumps(stats) + "\n")
    out = tmp_path / "strands"
    args = ["world", "import", "strands", str(tmp_path / "map.tmap"), "--out", str(out)]
    status, _, _ = run(capsys, *args, "--stats", str(tmp_path / "stats.jsonl"))
    assert status == 0
    log = read_world_folder(out).parts.traversals
    assert (log.origin, log.target, log.duration.tolist()) == (("Dock",), ("Door 1",), [4.5])
    graph = {"levels": {"L1": {"vertices": [[0, 0, {"name": "a"}], [3, 4, {}]], "lanes": []}}}
    graph["levels"]["L1"]["lanes"] = [[0, 1, {"bidirectional": True}]]
    (tmp_path / "nav.yaml").write_text(yaml.safe_dump(graph))
    status, _, _ = run(
        capsys, "world", "import", "rmf", str(tmp_path / "nav.yaml"), "--out", str(tmp_path / "r")
    )
    assert status == 0
    (corridor,) = read_world_folder(tmp_path / "r", allow_empty_log=True).parts.corridors
    assert (corridor.start, corridor.end, corridor.length_m) == ("a", "L1#1", 5.0)


def test_forecast_writes_local_times_p_success_and_durations_of_successes(tmp_path, capsys):
    folder = write_folder(tmp_path)
    out = tmp_path / "forecast.csv"
    # 2024-04-01 is after the log's end, and in British Summer Time (UTC+1).
    args = ["forecast", "--world", str(folder), "--model", "static", "--out", str(out)]
    status, _, _ = run(capsys, *args, "--from", "2024-04-01T10:00", "--hours", "2", "--step", "1h")
    assert status == 0 and out.with_suffix(".png").stat().st_size > 0
    rows = list(csv.DictReader(out.open()))
    edges = {r["element"] for r in rows}
    assert len(edges) == 6 and len(rows) == 12
    first = next(r for r in rows if r["element"] == "main_hall--Lab 1")
    assert first["local_time"] == "2024-04-01T10:00:00+01:00"
    assert float(first["time"]) == datetime(2024, 4, 1, 9, tzinfo=ZoneInfo("UTC")).timestamp()
    # main_hall -> Lab 1: its one attempt failed (60 s lost). The static model: p = 0; the
    # duration given success is the length at the nominal speed (3 m / 0.5 m/s), not 60 s.
    assert float(first["p_success"]) == 0.0 and float(first["duration_s"]) == 6.0
    room = next(r for r in rows if r["element"] == "main_hall--Room.2")
    assert (float(room["p_success"]), float(room["duration_s"])) == (1.0, 8.25)


def test_forecast_of_a_door_by_hist_follows_its_hours_beyond_the_log(tmp_path, capsys):
    folder = write_office(tmp_path, days=21)
    out = tmp_path / "door.json"
    status, _, _ = run(
        capsys,
        *("forecast", "--world", str(folder), "--model", "hist", "--out", str(out)),
        *("--from", "2024-03-27T00:00", "--hours", "24", "--step", "1h"),
    )
    assert status == 0
    document = json.loads(out.read_text())
    assert document["timezone"] == "Europe/London" and len(document["times"]) == 24
    log = read_world_folder(folder).parts.traversals
    # By hand: the success rate of the door's attempts per UTC hour of the day (Hist's bins).
    door = ("Corridor 0", "Office_0")
    mine = np.array([e == door for e in zip(log.origin, log.target, strict=True)])
    hours = ((log.start[mine] % 86400) // 3600).astype(int)
    forecast = document["edges"]["Corridor 0--Office_0"]["p_success"]
    shut_hours = []
    for row, t in enumerate(document["times"]):
        hour = int(t % 86400 // 3600)
        seen = log.success[mine][hours == hour]
        if seen.size:
            # Hist clips a probability to [0.001, 0.999].
            assert forecast[row] == pytest.approx(np.clip(seen.mean(), 0.001, 0.999))
        if seen.size and not office_door_open(np.array(hour + 0.5), np.arange(7)).any():
            shut_hours.append(forecast[row])
    # Hours the door is shut on every day of the week are forecast shut (the log is UTC+0).
    assert len(shut_hours) >= 3 and set(shut_hours) == {0.001}


def test_forecast_reads_its_world_folder_once(tmp_path, capsys, monkeypatch):
    import chronoenv.data.world_folder as world_folder

    folder = write_folder(tmp_path)
    reads = []
    read = world_folder.read_world_folder
    monkeypatch.setattr(
        world_folder, "read_world_folder", lambda *a, **k: reads.append(a) or read(*a, **k)
    )
    out = tmp_path / "forecast.json"
    status, _, _ = run(
        capsys, "forecast", "--world", str(folder), "--model", "static", "--out", str(out)
    )
    assert status == 0 and out.with_suffix(".png").stat().st_size > 0
    assert len(reads) == 1
