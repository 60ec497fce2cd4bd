"""A new model is its module (and its test), a new env its module (and its test) and its
line in the registration table: planted in a copy of the packages, each is listed,
specified, gridded and made with no other file touched. The registries' rules: what a
declaration must hold, and how it is refused."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import ClassVar

import pytest

import chronoenv.envs
from chronoenv.envs import Registration
from predictors import ESTIMATORS, Mean, base

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("chronoenv", "planners", "predictors")

PLANTED_MODEL = '''
"""A planted model: the mean, under a new name."""

from typing import ClassVar

from predictors.mean import Mean


class PlantedMean(Mean):
    name: ClassVar[str] = "planted-mean"
    label: ClassVar[str] = "Planted"
    table_rank: ClassVar[int] = 35
'''

PLANTED_ENV = '''
"""A planted env: TopoNav under a new id."""

from chronoenv.envs.env_task import EnvTask
from chronoenv.envs.topo_nav import TASK as NAV
from chronoenv.envs.topo_nav import TopoNavEnv

TASK = EnvTask(
    env_id="chronoenv/Planted-v0",
    name="planted",
    entry_point="chronoenv.envs.planted_env:PlantedEnv",
    settings=NAV.settings,
    cost_unit="seconds to the goal",
    cost=NAV.cost,
)


class PlantedEnv(TopoNavEnv):
    task = TASK
'''

PLANTED_REGISTRATION = (
    '    Registration("chronoenv/Planted-v0", "chronoenv.envs.planted_env:PlantedEnv"),\n'
)

PROBE = """
import json

import gymnasium as gym

import chronoenv.envs
import predictors
from chronoenv.app.compare.specs import parse_model
from chronoenv.core.models import make_predictor
from chronoenv.app.reproduce.grid import MODEL_NAMES, candidate_grid

small = {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}
config = {"world_options": small, "predictor": "planted-mean"}
env = gym.make("chronoenv/Planted-v0", config=config)
print(json.dumps({
    "estimators": [cls.label for cls in predictors.ESTIMATORS],
    "spec": type(make_predictor("planted-mean")).__name__,
    "compare": parse_model("planted-mean"),
    "grid": MODEL_NAMES,
    "candidates": [label for label, _, _ in candidate_grid("binary", ["planted"])],
    "env_ids": chronoenv.envs.ENV_IDS,
    "env": type(env.unwrapped).__name__,
    "cost_unit": chronoenv.envs.ENV_TASKS["chronoenv/Planted-v0"].cost_unit,
    "observation": sorted(env.reset(seed=0)[0]),
}))
"""


def test_a_planted_model_and_env_are_everywhere_with_no_other_file_touched(tmp_path):
    for package in PACKAGES:
        shutil.copytree(
            ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    (tmp_path / "predictors" / "planted_mean.py").write_text(PLANTED_MODEL, encoding="utf-8")
    (tmp_path / "chronoenv" / "envs" / "planted_env.py").write_text(PLANTED_ENV, encoding="utf-8")
    add_line_after(
        tmp_path / "chronoenv" / "envs" / "__init__.py", "    ),\n", PLANTED_REGISTRATION
    )
    environment = {**os.environ, "PYTHONPATH": os.fspath(tmp_path)}
    result = subprocess.run(
        [sys.executable, "-c", PROBE],
        cwd=tmp_path,
        env=environment,
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    seen = json.loads(result.stdout)
    labels = ["Mean", "Hist", "WeekHist", "Planted", "FreMEn", "HyT-EM", "HyT-KM"]
    assert seen["estimators"] == labels and seen["grid"] == labels
    assert seen["spec"] == "PlantedMean"
    assert seen["compare"] == {"name": "planted-mean"}
    assert seen["candidates"] == ["Planted"]
    assert seen["env_ids"] == [
        "chronoenv/TopoNav-v0",
        "chronoenv/Planted-v0",
        "chronoenv/InfoTerminal-v0",
        "chronoenv/PersonSearch-v0",
        "chronoenv/TaskDay-v0",
    ]
    assert seen["env"] == "PlantedEnv" and seen["cost_unit"] == "seconds to the goal"
    assert "node" in seen["observation"]


def add_line_after(path: Path, anchor: str, line: str) -> None:
    """Insert `line` after the first line of `path` that is `anchor`."""
    text = path.read_text(encoding="utf-8")
    assert anchor in text, f"{anchor!r} not in {path}"
    path.write_text(text.replace(anchor, anchor + line, 1), encoding="utf-8")


def test_importing_the_envs_and_asking_for_an_id_loads_no_env_module():
    probe = (
        "import json, sys, chronoenv.envs as envs; assert 'chronoenv/TaskDay-v0' in "
        "envs.ENV_TASKS; print(json.dumps(sorted(m for m in sys.modules if m.startswith(("
        "'chronoenv.', 'predictors', 'planners', 'sklearn')))))"
    )
    environment = {**os.environ, "PYTHONPATH": os.fspath(ROOT)}
    result = subprocess.run(
        [sys.executable, "-c", probe], env=environment, capture_output=True, text=True, check=True
    )
    loaded = ["chronoenv.envs", "chronoenv.envs.env_task"]
    assert json.loads(result.stdout) == loaded


def test_the_estimators_keep_their_table_order():
    assert [cls.label for cls in ESTIMATORS] == [
        "Mean",
        "Hist",
        "WeekHist",
        "FreMEn",
        "HyT-EM",
        "HyT-KM",
    ]
    assert base.estimators() == ESTIMATORS


@pytest.fixture
def fresh_registry(monkeypatch):
    """The estimator registries as they are, restored after the test."""
    monkeypatch.setattr(base, "_REGISTRY", dict(base._REGISTRY))
    monkeypatch.setattr(base, "_ESTIMATORS", dict(base._ESTIMATORS))


def test_an_inherited_name_lists_no_new_estimator(fresh_registry):
    class CountingMean(Mean):
        pass

    assert CountingMean not in base.estimators() and CountingMean.name == "mean"


def test_a_declared_estimator_is_listed_by_its_rank(fresh_registry):
    class First(Mean):
        name: ClassVar[str] = "first"
        label: ClassVar[str] = "First"
        table_rank: ClassVar[int] = -1

    assert base.estimators() == (First, *ESTIMATORS)


def test_an_incomplete_or_taken_declaration_is_refused(fresh_registry):
    with pytest.raises(TypeError, match="'table_rank'"):

        class Unranked(Mean):
            name: ClassVar[str] = "unranked"
            label: ClassVar[str] = "Unranked"

    with pytest.raises(TypeError, match="name 'fremen' is FreMEn's"):

        class Copy(Mean):
            name: ClassVar[str] = "fremen"
            label: ClassVar[str] = "Copy"
            table_rank: ClassVar[int] = 99

    with pytest.raises(TypeError, match="label 'Hist' is Hist's"):

        class Hist2(Mean):
            name: ClassVar[str] = "hist-2"
            label: ClassVar[str] = "Hist"
            table_rank: ClassVar[int] = 99

    assert base.estimators() == ESTIMATORS


def test_the_task_table_reads_each_module_task_and_checks_its_id():
    tasks = chronoenv.envs.ENV_TASKS
    assert list(tasks) == list(chronoenv.envs.ENV_IDS) and len(tasks) == 4
    from chronoenv.envs import topo_nav

    assert tasks["chronoenv/TopoNav-v0"] is topo_nav.TASK
    assert "chronoenv/Nothing-v0" not in tasks
    with pytest.raises(KeyError):
        tasks["chronoenv/Nothing-v0"]
    other_id = Registration("chronoenv/Other-v0", "chronoenv.envs.topo_nav:TopoNavEnv")
    no_vector = Registration("chronoenv/TopoNav-v0", "chronoenv.envs.topo_nav:TopoNavEnv")
    no_task = Registration("chronoenv/Tasks-v0", "chronoenv.envs.env_task:EnvTask")
    for wrong in (other_id, no_vector, no_task):
        with pytest.raises(ValueError, match=r"\.TASK is not the EnvTask of .* as registered"):
            chronoenv.envs.EnvTasks([wrong])[wrong.id]


def test_the_table_registers_every_id_with_its_entry_points():
    import gymnasium as gym

    for registration in chronoenv.envs.REGISTRATIONS:
        spec = gym.spec(registration.id)
        assert spec.entry_point == registration.entry_point
        assert spec.vector_entry_point == registration.vector_entry_point
    assert chronoenv.envs.ENV_IDS == (
        "chronoenv/TopoNav-v0",
        "chronoenv/InfoTerminal-v0",
        "chronoenv/PersonSearch-v0",
        "chronoenv/TaskDay-v0",
    )
