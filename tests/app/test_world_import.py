"""`chronoenv world import strands`: a building's STRANDS map + navigation statistics, imported,
gives the same `chronoenv forecast` tables and `chronoenv compare` results as the CSV world
folder of the same building (both written here, the STRANDS files from the CSV by hand)."""

from __future__ import annotations

import csv
import math
import os

import pytest
from world_folders import OFFICE_TIMEZONE, write_office, write_strands_of

from chronoenv.app.cli import main
from chronoenv.data import WorldFolderWarning, load_world, read_world_folder

# 2024-04-01 is after the office's 14-day log and in British Summer Time (UTC+1).
FORECAST = ("--from", "2024-04-01T06:00", "--hours", "6", "--step", "30min")


@pytest.fixture
def building(tmp_path):
    """(the CSV folder, the folder `world import strands` wrote) of one office."""
    folder = write_office(tmp_path, n_rooms=10, days=14, people=False, jitter_m=0.3)
    tmap, stats = write_strands_of(folder, tmp_path)
    imported = tmp_path / "imported"
    argv = ["world", "import", "strands", str(tmap), "--stats", str(stats)]
    argv += ["--name", "office", "--timezone", OFFICE_TIMEZONE, "--out", str(imported)]
    with pytest.warns(WorldFolderWarning, match="1 record"):
        assert main(argv) == 0
    return folder, imported


def test_the_imported_folder_has_the_csv_folders_map_and_log(building):
    from_csv, imported = (read_world_folder(path).parts for path in building)
    assert imported.edges == from_csv.edges and imported.nodes == from_csv.nodes
    from_csv_world, imported_world = (load_world(path) for path in building)
    lengths = [math.dist(*(from_csv.nodes[n] for n in edge)) for edge in from_csv.edges]
    assert [imported_world.length(e) for e in range(len(lengths))] == lengths
    assert [from_csv_world.length(e) for e in range(len(lengths))] == lengths
    a, b = imported.traversals, from_csv.traversals
    assert (a.origin, a.target) == (b.origin, b.target)
    assert (a.start.tolist(), a.duration.tolist()) == (b.start.tolist(), b.duration.tolist())
    assert a.success.tolist() == b.success.tolist()


@pytest.mark.parametrize("model", ["hist", "fremen"])
def test_both_folders_give_the_same_forecast_table(building, model, tmp_path, capsys):
    tables = []
    for k, folder in enumerate(building):
        out = tmp_path / f"forecast_{k}.csv"
        argv = ["forecast", "--world", str(folder), "--model", model, *FORECAST]
        assert main([*argv, "--out", str(out)]) == 0
        tables.append(list(csv.DictReader(out.open(encoding="utf-8"))))
    capsys.readouterr()
    from_csv, imported = tables
    assert len(from_csv) == 12 * 2 * 22  # 12 rows per edge, 22 corridors both ways
    assert {row["local_time"] for row in from_csv} >= {"2024-04-01T06:00:00+01:00"}
    assert imported == from_csv


def test_both_folders_give_the_same_compare_summary(building, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CHRONOENV_CACHE", "off")  # each run fits its own forecasts
    summaries = []
    for k, folder in enumerate(building):
        out = tmp_path / f"compare_{k}"
        argv = ["compare", "--world", str(folder), "--tasks", "nav", "--models", "hist,static"]
        argv += ["--seeds", "1", "--episodes", "3", "--jobs", "1", "--no-render"]
        assert main([*argv, "--no-progress", "--out", str(out)]) == 0
        summaries.append((out / "summary.csv").read_text(encoding="utf-8"))
    capsys.readouterr()
    from_csv, imported = summaries
    assert from_csv.count("\n") == 4  # the header and static, hist, oracle
    assert imported == from_csv.replace(str(building[0].resolve()), str(building[1].resolve()))


@pytest.mark.parametrize("fifo", ["map", "stats"])
def test_a_fifo_in_place_of_an_input_is_one_line_naming_it(tmp_path, fifo, capsys):
    folder = write_office(tmp_path, n_rooms=4, days=1, people=False)
    paths = dict(zip(("map", "stats"), write_strands_of(folder, tmp_path), strict=True))
    paths[fifo].unlink()
    os.mkfifo(paths[fifo])  # a read would wait for a writer for ever
    argv = ["world", "import", "strands", str(paths["map"]), "--stats", str(paths["stats"])]
    assert main([*argv, "--out", str(tmp_path / "imported")]) == 2
    _, err = capsys.readouterr()
    assert err.count("\n") == 1 and f"{paths[fifo]}: is a FIFO" in err
    assert not (tmp_path / "imported").exists()


def test_stats_that_are_not_utf8_name_the_file_and_line(tmp_path, capsys):
    folder = write_office(tmp_path, n_rooms=4, days=1, people=False)
    tmap, stats = write_strands_of(folder, tmp_path)
    stats.write_bytes(stats.read_bytes().replace(b"\n", b"\n\xff", 1))
    argv = ["world", "import", "strands", str(tmap), "--stats", str(stats)]
    assert main([*argv, "--out", str(tmp_path / "imported")]) == 2
    assert f"{stats}:2: is not UTF-8 text" in capsys.readouterr().err
