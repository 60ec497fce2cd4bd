"""People detected by a lidar at a corridor junction (`lincoln_pedestrians`).

The file has three header lines `t_min t_max`, `x_min x_max`, `y_min y_max` (unix seconds,
metres), then one detection `time x y` per line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chronoenv.data._files import PathLike
from chronoenv.data._parse import check_rows, read_headed_table
from chronoenv.data.errors import DataFormatError

PEDESTRIANS_FILE = "two_days.txt"
_HEADER = (("t_min", "t_max"), ("x_min", "x_max"), ("y_min", "y_max"))
_FIELDS = ("time", "x", "y")


@dataclass(frozen=True, eq=False)
class Detections:
    """Detected people: `positions[i]` (x, y in metres) seen at `times[i]` (unix seconds).

    The ranges are the header's bounds of the recording; every detection lies within them.
    """

    times: np.ndarray
    positions: np.ndarray
    time_range: tuple[float, float]
    x_range: tuple[float, float]
    y_range: tuple[float, float]

    def __len__(self) -> int:
        return self.times.shape[0]


def load_pedestrians(path: PathLike) -> Detections:
    """Read a detections file, or `two_days.txt` in the folder `path`.

    A range whose minimum exceeds its maximum, or a detection outside the header's ranges,
    raises DataFormatError at its line.
    """
    file = Path(path).expanduser()
    if file.is_dir():
        file = file / PEDESTRIANS_FILE
    header, rows = read_headed_table(file, _HEADER, _FIELDS)
    for line, ((low_name, high_name), (low, high)) in enumerate(
        zip(_HEADER, header, strict=True), start=1
    ):
        if low > high:
            raise DataFormatError(file, f"{low_name} {low:g} exceeds {high_name} {high:g}", line)
    for column, (name, (low, high)) in enumerate(zip(_FIELDS, header, strict=True)):
        _check_within(file, name, rows[:, column], low, high)
    time_range, x_range, y_range = ((float(low), float(high)) for low, high in header)
    return Detections(
        times=rows[:, 0].copy(),
        positions=rows[:, 1:].copy(),
        time_range=time_range,
        x_range=x_range,
        y_range=y_range,
    )


def _check_within(file: Path, name: str, values: np.ndarray, low: float, high: float) -> None:
    check_rows(
        file,
        (values >= low) & (values <= high),
        lambda row: (
            f"{name} {values[row]:.10g} lies outside the header's range [{low:g}, {high:g}]"
        ),
        first_line=len(_HEADER) + 1,
    )
