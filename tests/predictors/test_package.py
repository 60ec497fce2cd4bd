"""The package imports its names on first use: the same objects as their modules', listed by
dir(), and without scikit-learn until a model is asked for."""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import predictors
from predictors import TemporalModel

ROOT = Path(__file__).resolve().parents[2]


def fresh(code: str) -> str:
    """What `code` prints in a fresh interpreter with this repository first on the path."""
    run = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    return run.stdout.strip()


def test_a_submodule_imports_without_scikit_learn() -> None:
    code = "import sys, predictors, predictors.safe_files; print('sklearn' in sys.modules)"
    assert fresh(code) == "False"


def test_every_public_name_is_its_modules_object_and_in_dir() -> None:
    for name in predictors.__all__:
        if name == "ESTIMATORS":
            continue
        module = importlib.import_module(f"predictors.{predictors._MODULE_OF[name]}")
        assert getattr(predictors, name) is getattr(module, name)
    assert set(predictors.__all__) <= set(dir(predictors))
    assert set(predictors.__all__) == {"ESTIMATORS", *predictors._MODULE_OF}


def test_spectrum_stays_the_function_once_its_submodule_is_imported() -> None:
    code = (
        "import predictors; from predictors.spectrum import DAY; "
        "print(callable(predictors.spectrum), predictors.spectrum.__module__)"
    )
    assert fresh(code) == "True predictors.spectrum"


def test_estimators_are_the_classes_declaring_a_name_in_the_package() -> None:
    declared = set()
    for info in pkgutil.iter_modules(predictors.__path__):
        module = importlib.import_module(f"predictors.{info.name}")
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, TemporalModel) and "name" in vars(cls):
                declared.add(cls)
    assert set(predictors.ESTIMATORS) == declared
    ranks = [(cls.table_rank, cls.label) for cls in predictors.ESTIMATORS]
    assert ranks == sorted(ranks)


def test_load_reads_a_model_whose_module_was_not_imported(tmp_path: Path) -> None:
    path = tmp_path / "mean.npz"
    fresh(
        "import numpy as np; from predictors.mean import Mean; "
        f"Mean().fit(np.arange(4.0)[:, None], np.arange(4.0)).save({str(path)!r})"
    )
    code = f"import predictors.base as b; print(type(b.load({str(path)!r})).__name__)"
    assert fresh(code) == "Mean"
