"""Where people are over time: per-minute room logs (`activity_aruba`, `activity_witham`)
and 10-minute presence flags per place (`brayford_presence`).

The recorded files carry no absolute time: sample i is at `origin + i * step`.

Ids in the per-minute logs: in the shared recordings the location ids are 1-based (id 1 is
the first line of `location.names`; in `activity_witham`, location 1 "Outside" coincides
minute for minute with activity 0 "Outside") while the activity ids are 0-based (id 0, the
first name, occurs). Hence the defaults `first_location_id=1`, `first_activity_id=0`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chronoenv.data._files import PathLike, numbered_files, require_dir
from chronoenv.data._parse import check_rows, read_lines, read_table
from chronoenv.data.errors import DataFormatError, DataNotFoundError
from chronoenv.utils.checks import finite_number, is_integer

MINUTE = 60.0
BRAYFORD_STEP = 600.0
BRAYFORD_PREFIX = "presence_"
BRAYFORD_SUFFIX = ".txt"


@dataclass(frozen=True, eq=False)
class Presence:
    """Presence of people at places over a regular time grid.

    `presence[i, p]` is True when someone is at `places[p]` at `times[i]` (unix seconds,
    `step` apart). For a single person's log, `location[i]` is the index into `places` of
    where they are (so `presence[i, location[i]]` holds), and `activity[i]` the index into
    `activities` of what they do; both are None when not recorded.
    """

    places: list[str]
    times: np.ndarray
    presence: np.ndarray
    location: np.ndarray | None
    activities: list[str] | None
    activity: np.ndarray | None
    step: float


def load_minute_presence(
    directory: PathLike,
    origin: float = 0.0,
    *,
    first_location_id: int = 1,
    first_activity_id: int = 0,
) -> Presence:
    """Read a per-minute log: `location.min` + `location.names`, optionally `activity.*`.

    Minute i (line i + 1) is at `origin + 60 * i`. The id of the name on line k of a
    `.names` file is `first_*_id + k - 1`; an id with no name raises DataFormatError at its
    line. `activity.min` and `activity.names` must come together and match `location.min`
    in length.
    """
    origin = finite_number(origin, "origin")
    _check_id(first_location_id, "first_location_id")
    _check_id(first_activity_id, "first_activity_id")
    folder = require_dir(directory, "per-minute presence")
    location_min, location_names = folder / "location.min", folder / "location.names"
    places = _read_names(location_names)
    location = _read_ids(location_min, location_names, places, first_location_id, "location")
    activities = activity = None
    activity_min, activity_names = folder / "activity.min", folder / "activity.names"
    if activity_min.exists() != activity_names.exists():
        present, missing = (
            (activity_min, activity_names)
            if activity_min.exists()
            else (activity_names, activity_min)
        )
        raise DataNotFoundError(f"{present} needs {missing}, which does not exist")
    if activity_min.exists():
        activities = _read_names(activity_names)
        activity = _read_ids(
            activity_min, activity_names, activities, first_activity_id, "activity"
        )
        if activity.shape != location.shape:
            raise DataFormatError(
                activity_min, f"has {activity.size} rows but {location_min} has {location.size}"
            )
    return Presence(
        places=places,
        times=origin + MINUTE * np.arange(location.size),
        presence=location[:, None] == np.arange(len(places)),
        location=location,
        activities=activities,
        activity=activity,
        step=MINUTE,
    )


def load_brayford(directory: PathLike, origin: float = 0.0) -> Presence:
    """Read `presence_<i>.txt` files: one 0/1 flag per line, every 600 s, one file a place.

    Places are named by the file stems, in order of i; all files must have one length.
    """
    origin = finite_number(origin, "origin")
    folder = require_dir(directory, "presence")
    files = numbered_files(folder, BRAYFORD_PREFIX, BRAYFORD_SUFFIX)
    if not files:
        raise DataNotFoundError(f"no {BRAYFORD_PREFIX}<i>{BRAYFORD_SUFFIX} files in {folder}")
    paths = list(files.values())
    columns = [_read_flags(path) for path in paths]
    for path, column in zip(paths, columns, strict=True):
        if column.shape != columns[0].shape:
            raise DataFormatError(
                path, f"has {column.size} rows but {paths[0]} has {columns[0].size}"
            )
    return Presence(
        places=[path.stem for path in paths],
        times=origin + BRAYFORD_STEP * np.arange(columns[0].size),
        presence=np.column_stack(columns),
        location=None,
        activities=None,
        activity=None,
        step=BRAYFORD_STEP,
    )


def _check_id(value: int, name: str) -> None:
    if not is_integer(value):
        raise TypeError(f"{name} must be an integer, got {value!r}")


def _read_names(path: Path) -> list[str]:
    names = read_lines(path)
    if not names:
        raise DataFormatError(path, "holds no names")
    first_line: dict[str, int] = {}
    for line, name in enumerate(names, start=1):
        if name in first_line:
            raise DataFormatError(path, f"name {name!r} repeats line {first_line[name]}", line)
        first_line[name] = line
    return names


def _read_ids(
    path: Path, names_path: Path, names: list[str], first_id: int, kind: str
) -> np.ndarray:
    """The indices into `names` of the ids in `path`, one a line."""
    ids = _read_column(path, f"{kind}_id")
    check_rows(path, ids == np.round(ids), lambda row: f"{kind} id {ids[row]:g} is not an integer")
    index = ids - first_id
    check_rows(
        path,
        (index >= 0) & (index < len(names)),
        lambda row: (
            f"{kind} id {ids[row]:.0f} has no name in {names_path} (ids "
            f"{first_id}..{first_id + len(names) - 1})"
        ),
    )
    return index.astype(np.intp)


def _read_flags(path: Path) -> np.ndarray:
    flags = _read_column(path, "presence")
    check_rows(path, (flags == 0) | (flags == 1), lambda row: f"{flags[row]:g} is not 0 or 1")
    return flags.astype(bool)


def _read_column(path: Path, field: str) -> np.ndarray:
    values = read_table(path, (field,))[:, 0]
    if not values.size:
        raise DataFormatError(path, f"holds no rows (expected one {field} a line)")
    return values
