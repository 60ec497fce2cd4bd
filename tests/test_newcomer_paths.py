"""A new model is its module (and its test), a new env its module (and its test): planted in
a copy of the packages, each is listed, specified, gridded and made with no other file
touched. The registries' rules: what a declaration must hold, and how it is refused."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import ClassVar

import pytest

import chronoenv.envs
from chronoenv.envs.discovery import Declaration, EnvTasks, declared_envs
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

from chronoenv.envs.tasks import EnvTask
from chronoenv.envs.topo_nav import TASK as NAV
from chronoenv.envs.topo_nav import TopoNavEnv

TASK = EnvTask(
    env_id="chronoenv/Planted-v0",
    name="planted",
    entry_point="chronoenv.envs.planted_env:PlantedEnv",
    table_rank=15,
    settings=NAV.settings,
    cost_unit="seconds to the goal",
    cost=NAV.cost,
)


class PlantedEnv(TopoNavEnv):
    task = TASK
'''

PROBE = """
import json

import gymnasium as gym

import chronoenv.envs
import predictors
from chronoenv.compare.specs import parse_model
from chronoenv.models import make_predictor
from chronoenv.reproduce.grid import MODEL_NAMES, candidate_grid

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
    loaded = ["chronoenv.envs", "chronoenv.envs.discovery", "chronoenv.envs.tasks"]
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


def declaration(env_id: str = "x/A-v0", rank: str = "1", entry: str = '"m:A"') -> str:
    return textwrap.dedent(
        f"""
        from chronoenv.envs.tasks import EnvTask

        TASK = EnvTask(
            env_id={env_id!r},
            name="a",
            entry_point={entry},
            table_rank={rank},
            settings={{}},
            cost_unit="s",
            cost=len,
        )
        """
    )


def plant(folder: Path, **modules: str) -> list[str]:
    for name, source in modules.items():
        (folder / f"{name}.py").write_text(source, encoding="utf-8")
    return [os.fspath(folder)]


def test_declarations_are_read_in_rank_order_and_modules_without_one_skipped(tmp_path):
    path = plant(
        tmp_path,
        late=declaration("x/Late-v0", "20"),
        early=declaration("x/Early-v0", "5", '"x.early:Early"'),
        helper="TASKS = 1\nvalue = 'TASK = EnvTask(' \n",
    )
    found = declared_envs("x", path)
    assert [(d.module, d.env_id, d.entry_point, d.table_rank) for d in found] == [
        ("x.early", "x/Early-v0", "x.early:Early", 5),
        ("x.late", "x/Late-v0", "m:A", 20),
    ]
    assert found[0].vector_entry_point is None


@pytest.mark.parametrize(
    ("source", "message"),
    [
        (declaration(rank="RANK"), r"bad\.py:4: EnvTask's table_rank must be written as a literal"),
        (declaration(entry="ENTRY"), r"bad\.py:4: EnvTask's entry_point must be written"),
        (declaration(rank='"1"'), "table_rank must be written as a literal \\(int\\)"),
        ("TASK = make_task()\n", r"bad\.py:1: TASK must be assigned an EnvTask\(...\) call"),
    ],
)
def test_a_declaration_that_is_not_literal_is_refused_naming_file_and_line(
    tmp_path, source, message
):
    with pytest.raises(ValueError, match=message):
        declared_envs("x", plant(tmp_path, bad=source))


def test_two_modules_with_one_env_id_are_refused(tmp_path):
    path = plant(tmp_path, one=declaration("x/Same-v0"), two=declaration("x/Same-v0"))
    with pytest.raises(ValueError, match=r"x\.one and x\.two both declare the env id 'x/Same-v0'"):
        declared_envs("x", path)


def test_the_task_table_reads_each_module_task_and_checks_its_id():
    tasks = chronoenv.envs.ENV_TASKS
    assert list(tasks) == list(chronoenv.envs.ENV_IDS) and len(tasks) == 4
    from chronoenv.envs import topo_nav

    assert tasks["chronoenv/TopoNav-v0"] is topo_nav.TASK
    assert "chronoenv/Nothing-v0" not in tasks
    with pytest.raises(KeyError):
        tasks["chronoenv/Nothing-v0"]
    wrong = EnvTasks([Declaration("chronoenv.envs.topo_nav", "chronoenv/Other-v0", "m:A", None, 1)])
    with pytest.raises(ValueError, match=r"topo_nav\.TASK is not the EnvTask of"):
        wrong["chronoenv/Other-v0"]
