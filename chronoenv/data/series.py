"""Train/test splits of one signal (door states, edge speeds) as the paper evaluated them.

Layout of a split folder: `training_data.txt` with `time value` per line, and any number of
pairs `test_times_<i>.txt` / `test_data_<i>.txt` with one column each, taken in order of i.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chronoenv.data._files import PathLike, numbered_files, require_dir
from chronoenv.data._parse import read_table
from chronoenv.data.errors import DataFormatError, DataNotFoundError

TRAINING_FILE = "training_data.txt"
TIMES_PREFIX = "test_times_"
DATA_PREFIX = "test_data_"
SUFFIX = ".txt"


@dataclass(frozen=True, eq=False)
class Series:
    """A sampled signal: `values[i]` observed at `times[i]` (float64, unix seconds)."""

    times: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=np.float64)
        values = np.asarray(self.values, dtype=np.float64)
        if times.ndim != 1 or times.shape != values.shape:
            raise ValueError(
                f"times and values must be 1-D of one length, got shapes {times.shape} and "
                f"{values.shape}"
            )
        for name, arr in (("times", times), ("values", values)):
            if not np.isfinite(arr).all():
                index = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ValueError(f"{name} holds a non-finite value ({arr[index]}) at index {index}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    def __len__(self) -> int:
        return self.times.shape[0]


@dataclass(frozen=True, eq=False)
class Split:
    """A training series and its test series; `test_names[k]` is "test_<i>" of `tests[k]`."""

    name: str
    train: Series
    tests: list[Series]
    test_names: list[str]


def load_split(directory: PathLike) -> Split:
    """Read a split folder (e.g. `greg_door_2016_min`, `witham_velocity`, or your own).

    The test files are discovered by globbing and sorted by their integer i. A times file
    without its data file (or the reverse) raises DataNotFoundError, a pair of different
    lengths DataFormatError; both messages name the two files.
    """
    folder = require_dir(directory, "split")
    rows = _read_nonempty(folder / TRAINING_FILE, ("time", "value"))
    train = Series(rows[:, 0], rows[:, 1])
    times_files = numbered_files(folder, TIMES_PREFIX, SUFFIX)
    data_files = numbered_files(folder, DATA_PREFIX, SUFFIX)
    for index in sorted(times_files.keys() ^ data_files.keys()):
        present, missing = (
            (times_files[index], folder / f"{DATA_PREFIX}{index}{SUFFIX}")
            if index in times_files
            else (data_files[index], folder / f"{TIMES_PREFIX}{index}{SUFFIX}")
        )
        raise DataNotFoundError(f"{present} has no partner file: {missing} does not exist")
    tests = [_read_test(times_files[index], data_files[index]) for index in times_files]
    return Split(
        name=folder.resolve().name,
        train=train,
        tests=tests,
        test_names=[f"test_{index}" for index in times_files],
    )


def _read_test(times_path: Path, data_path: Path) -> Series:
    times = _read_nonempty(times_path, ("time",))[:, 0]
    values = _read_nonempty(data_path, ("value",))[:, 0]
    if times.shape != values.shape:
        raise DataFormatError(
            times_path, f"has {times.size} rows but {data_path} has {values.size}"
        )
    return Series(times, values)


def _read_nonempty(path: Path, fields: tuple[str, ...]) -> np.ndarray:
    rows = read_table(path, fields)
    if not rows.shape[0]:
        raise DataFormatError(path, f"holds no rows (expected lines of {' '.join(fields)})")
    return rows
