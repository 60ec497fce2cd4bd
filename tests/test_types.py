"""mypy, configured by pyproject.toml's [tool.mypy] (the three packages), reports no error,
checked from scratch (an empty cache directory) so a stale cache cannot hide one."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from mypy import api

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # ~50 s from an empty cache
def test_mypy_reports_no_error(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    stdout, stderr, status = api.run(
        ["--config-file", os.fspath(ROOT / "pyproject.toml"), "--cache-dir", os.fspath(tmp_path)]
    )
    assert status == 0, stdout + stderr
    assert stdout.rstrip().splitlines()[-1].startswith("Success: no issues found"), stdout
