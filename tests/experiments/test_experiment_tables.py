"""The README's generated tables: experiments/rl_table.py on a hand-written evaluation,
experiments/quick_table.py on a hand-written summary.csv; the experiments' bad arguments."""

import csv
import importlib.util
import json
import re
from pathlib import Path

import pytest

from chronoenv.app.compare.summary import CSV_COLUMNS

ROOT = Path(__file__).resolve().parents[2]


def load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "experiments" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def evaluation(ci95):
    policy = {"mean_cost": 622.71, "ci95": ci95, "success_rate": 0.95}
    return {
        "env_id": "chronoenv/TopoNav-v0",
        "cost_unit": "seconds to the goal",
        "training": {"timesteps": 200704, "n_envs": 8, "seconds": 67.7, "steps_per_second": 2965},
        "agent": policy,
        "planner": {**policy, "mean_cost": 646.2, "success_rate": 1.0},
        "random": {**policy, "mean_cost": 1502.4, "success_rate": 0.0},
    }


def test_rl_table_rows_from_evaluation_json(tmp_path):
    rl_table = load_script("rl_table")
    for name, ci95 in (("a", [304.33, 941.0]), ("b", None)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "evaluation.json").write_text(json.dumps(evaluation(ci95)))
    lines = rl_table.rl_table([tmp_path / "a", tmp_path / "b"]).splitlines()
    assert lines[0] == "| " + " | ".join(rl_table.HEADER) + " |"
    assert lines[2] == (
        "| `chronoenv/TopoNav-v0` | seconds to the goal | 200,704 (8 envs) "
        "| 622.7 [304.3, 941] (95%) | 646.2 [304.3, 941] (100%) | 1502 [304.3, 941] (0%) "
        "| 68 s (2965 steps/s) |"
    )
    assert "| 622.7 (95%) |" in lines[3]  # one episode: no interval


def test_rl_table_names_a_run_without_an_evaluation(tmp_path):
    rl_table = load_script("rl_table")
    with pytest.raises(SystemExit, match=r"evaluation\.json"):
        rl_table.rl_table([tmp_path])


def test_quick_table_rows_from_a_summary_csv(tmp_path):
    quick_table = load_script("quick_table")
    keys = ("model", "mean_cost", "saving", "saving_ci_low", "saving_ci_high")
    values = [
        ("static", "544.2", "", "", ""),
        ("oracle", "409.04", "", "", ""),
        ("hist", "433.3", "110.9", "2.961", "219.6"),
        ("mean", "456.1", "88.41", "-9.551", "186.2"),
    ]
    with (tmp_path / "summary.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, CSV_COLUMNS, restval="")
        writer.writeheader()
        for line in values:
            fields = dict(zip(keys, line, strict=True))
            writer.writerow({"task": "nav", "trials": 1, "failed_trials": 0, **fields})
    table = quick_table.quick_table(tmp_path / "summary.csv").splitlines()
    assert table[0] == "| task | static | oracle | hist | mean |"
    assert table[2] == "| nav | 544 | 409 | 433 (111 [2.96, 220])* | 456 (88.4 [-9.55, 186]) |"


def test_quick_table_names_a_missing_or_foreign_summary(tmp_path):
    quick_table = load_script("quick_table")
    (tmp_path / "notes.csv").write_text("a,b\n1,2\n")
    for path in (tmp_path / "missing.csv", tmp_path / "notes.csv"):
        with pytest.raises(SystemExit, match=rf"{path.name}: not a summary\.csv"):
            quick_table.quick_table(path)


def test_pedestrian_checks_name_a_data_root_without_the_detections(tmp_path):
    checks = load_script("pedestrians_static_checks")
    with pytest.raises(SystemExit, match=re.escape(str(tmp_path / "lincoln_pedestrians"))):
        checks.main([str(tmp_path)])
    with pytest.raises(SystemExit, match="usage"):
        checks.main([str(tmp_path), "extra"])
