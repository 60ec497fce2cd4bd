"""Every suite `python -m benchmarks.run` runs can be imported (a broken import stops the run)."""

import importlib

import pytest

from benchmarks.run import SUITES


@pytest.mark.parametrize("suite", SUITES)
def test_each_benchmark_suite_imports_and_has_run(suite):
    assert callable(importlib.import_module(f"benchmarks.{suite}").run)
