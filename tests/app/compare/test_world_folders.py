"""`chronoenv compare --world FOLDER`: trials run in loky workers that load the folder
themselves, are keyed by its content (an edited traversal reruns them), skip the tasks that
need people when it has none, and take an agent `chronoenv train --world FOLDER` saved."""

from __future__ import annotations

import json

import pytest
from world_folders import write_office

from chronoenv.app.cli import main
from chronoenv.app.compare.command import comparison_from_options
from chronoenv.app.compare.comparison import run_comparison
from chronoenv.data.world_folder import world_fingerprint

TINY_PPO = json.dumps({"n_steps": 64, "batch_size": 64, "n_epochs": 1})


def nav_comparison(folder):
    return comparison_from_options(
        world=str(folder), tasks=["nav"], models=["hist"], seeds=1, episodes=2
    )


def test_trials_run_in_workers_and_rerun_when_a_traversal_changes(tmp_path):
    folder = write_office(tmp_path, n_rooms=10, days=14, people=False)
    comparison = nav_comparison(folder)
    assert comparison.world.name == str(folder.resolve())
    assert comparison.world.fingerprint == world_fingerprint(folder)
    out = tmp_path / "out"
    first = run_comparison(comparison, out, n_jobs=2, progress=False, render=False)
    assert first.sweep.ran == 3 and not first.sweep.errors  # static, hist, oracle
    again = run_comparison(nav_comparison(folder), out, n_jobs=2, progress=False, render=False)
    assert again.sweep.ran == 0
    log = folder / "traversals.csv"
    lines = log.read_text().splitlines()
    start, a, b, duration, ok = lines[1].split(",")
    lines[1] = ",".join((start, a, b, f"{float(duration) + 1:.2f}", ok))
    log.write_text("\n".join(lines) + "\n")
    edited = run_comparison(nav_comparison(folder), out, n_jobs=2, progress=False, render=False)
    assert edited.sweep.ran == 3
    costs = {r["spec"]["model"]["name"]: r["costs"] for r in first.sweep.records}
    assert set(costs) == {"static", "hist", "oracle"}


def test_tasks_that_need_people_are_skipped_with_one_line_each(tmp_path):
    folder = write_office(tmp_path, n_rooms=10, days=14, people=False)
    comparison = comparison_from_options(
        world=str(folder), tasks=["nav", "terminal", "search"], models=["static"], episodes=2
    )
    result = run_comparison(comparison, tmp_path / "out", n_jobs=1, progress=False, render=False)
    assert [s.task for s in result.summaries] == ["nav"]
    summary = (tmp_path / "out" / "summary.md").read_text()
    for task in ("terminal", "search"):
        assert summary.count(f"skipping task {task!r}") == 1


def test_data_is_refused_with_a_world_folder(tmp_path):
    folder = write_office(tmp_path, n_rooms=10, days=14, people=False)
    with pytest.raises(ValueError, match="drop --data"):
        comparison_from_options(world=str(folder), data=tmp_path)


def test_an_agent_trained_on_a_folder_is_a_row_of_compare_on_it(tmp_path, monkeypatch, capsys):
    pytest.importorskip("sb3_contrib")
    write_office(tmp_path, n_rooms=10, days=14, people=False)
    monkeypatch.chdir(tmp_path)  # a relative --world, as a user types it
    train = ["train", "chronoenv/TopoNav-v0", "--world", "office", "--timesteps", "64"]
    train += ["--algo-kwargs", TINY_PPO, "--n-envs", "1", "--episodes", "1", "--no-progress"]
    assert main([*train, "--out", "agent"]) == 0
    compare = ["compare", "--world", "office", "--tasks", "nav", "--models", "static"]
    compare += ["--seeds", "1", "--episodes", "2", "--jobs", "1", "--no-render", "--no-progress"]
    assert main([*compare, "--agents", "agent", "--out", "cmp"]) == 0
    assert "agent(dir='agent')" in (tmp_path / "cmp" / "summary.md").read_text()
    capsys.readouterr()


@pytest.mark.slow  # two `compare --quick` runs, about 40 s each on 2 cores
def test_the_exported_built_in_world_gives_the_built_in_numbers(tmp_path, monkeypatch):
    monkeypatch.setenv("CHRONOENV_CACHE", "off")  # each run fits its own forecasts
    folder = tmp_path / "office"
    assert main(["world", "export", "synthetic", "--out", str(folder)]) == 0
    for world, out in (([], "built_in"), (["--world", str(folder)], "folder")):
        argv = ["compare", "--quick", *world, "--out", str(tmp_path / out)]
        assert main([*argv, "--no-progress", "--no-render"]) == 0
    built_in = (tmp_path / "built_in" / "summary.csv").read_text()
    assert built_in.count("\n") == 29  # the header and 4 tasks x 7 rows
    assert (tmp_path / "folder" / "summary.csv").read_text() == built_in
