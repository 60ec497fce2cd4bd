"""`chronoenv compare` end to end on the synthetic world, with tiny settings."""

from __future__ import annotations

import csv
import json

import matplotlib.image
import pytest

from chronoenv.app.cli import main
from predictors import Hist

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_compare_writes_every_output(tmp_path, capsys):
    out = tmp_path / "run"
    argv = [
        "compare",
        "--tasks",
        "nav,terminal",
        "--models",
        "mean,hist:bins=12",
        "--seeds",
        "1",
        "--episodes",
        "2",
        "--jobs",
        "1",
        "--out",
        str(out),
        "--no-progress",
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "## nav" in printed and "## terminal" in printed and "hist(bins=12)" in printed
    wrote = next(line for line in printed.splitlines() if line.startswith("wrote "))
    for name in ("summary.csv", "summary.md", "error_vs_cost.png", "trials.jsonl"):
        assert str(out / name) in wrote, name
    lines = (out / "trials.jsonl").read_text().splitlines()
    assert len(lines) == 2 * 4  # 2 tasks x (static, mean, hist, oracle) x 1 seed
    assert all(json.loads(line)["status"] == "ok" for line in lines)
    with (out / "summary.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert {(r["task"], r["model"]) for r in rows} == {
        (task, model)
        for task in ("nav", "terminal")
        for model in ("static", "mean", "hist(bins=12)", "oracle")
    }
    summary = (out / "summary.md").read_text()
    assert "## nav" in summary and "Kendall tau" in summary and "error_vs_cost.png" in summary
    for name in ("error_vs_cost", "cost_per_model", "episode_nav", "episode_terminal"):
        path = out / f"{name}.png"
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        image = matplotlib.image.imread(path)
        assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--tasks", "fly"], "unknown task"),
        (["--models", "prophet"], "unknown model"),
        (["--hours", "8"], "--hours"),
        (["--world", "atlantis"], "world must be"),
        (["--backend", "loky", "--scheduler", "tcp://127.0.0.1:1"], "scheduler"),
    ],
)
def test_bad_options_exit_with_a_named_error(tmp_path, capsys, argv, message):
    assert main(["compare", "--out", str(tmp_path), "--no-progress", *argv]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--episodes", "0"], "--episodes must be at least 1, got 0"),
        (["--seeds", "0"], "--seeds must be at least 1, got 0"),
        (["--jobs", "0"], "--jobs must be"),
        (["--hours", "20-8"], "0 <= START < END <= 24"),
        (["--hours", "8-25"], "0 <= START < END <= 24"),
        (["--forecast-step", "0"], "--forecast-step must be a positive number of seconds"),
        (["--forecast-step", "nan"], "--forecast-step must be a positive number of seconds"),
        (["--forecast-step", "1e-9"], "over the cap of 16777216 bins"),
    ],
)
def test_options_no_trial_can_run_with_are_refused_up_front(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert main(["compare", "--out", str(out), "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()  # refused before the run began


def test_a_run_with_failed_trials_exits_1_with_one_line_per_kind(tmp_path, capsys, monkeypatch):
    def planted_failure(self, X, y):
        raise ValueError("the bins cannot be filled\n(a second line)")

    monkeypatch.setattr(Hist, "fit", planted_failure)  # --jobs 1 fits in this process
    argv = ["compare", "--tasks", "nav", "--models", "hist", "--seeds", "2"]
    argv += ["--episodes", "1", "--jobs", "1", "--out", str(tmp_path), "--no-progress"]
    assert main([*argv, "--no-render"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith("chronoenv compare: 2 trial(s) failed at the forecast stage: ")
    assert err[0].endswith("ValueError: the bins cannot be filled")


def test_world_and_task_names_are_matched_as_model_names_are():
    from chronoenv.app.compare.command import comparison_from_options

    comparison = comparison_from_options(
        world=" Synthetic ", tasks=["NAV", " Terminal"], models=["Mean"]
    )
    assert comparison.world.name == "synthetic"
    assert list(comparison.tasks) == ["nav", "terminal"]
