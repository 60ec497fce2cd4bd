"""Shared fixtures: the recorded datasets (skipped when absent) and synthetic series."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from chronoenv.data import data_root


@pytest.fixture(scope="session")
def datasets() -> Path:
    root = data_root()
    if not root.is_dir():
        pytest.skip(f"recorded datasets not found at {root} (set CHRONOENV_DATA)")
    return root


@pytest.fixture(scope="session")
def greg_door(datasets):
    """(train_times, train_states, [(test_times, test_states), ...]) of greg_door_2016_min."""
    folder = datasets / "greg_door_2016_min"
    train = np.loadtxt(folder / "training_data.txt")
    tests = [
        (np.loadtxt(folder / f"test_times_{i}.txt"), np.loadtxt(folder / f"test_data_{i}.txt"))
        for i in range(7)
    ]
    return train[:, 0], train[:, 1], tests
