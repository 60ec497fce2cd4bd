"""A sweep's files: `trials.jsonl` (one record per finished trial, appended and flushed as it
finishes), the model forecasts (`forecasts/<hash>.npz`, each written atomically), and the
lock that keeps a second run out of an output folder in use (`chronoenv.utils.locks.output_lock`,
the lock of every command's output folder).

`trials.jsonl` is opened without following a symbolic link and must be a regular file of its
own (`chronoenv.utils.atomic.open_regular`): a link to a user's file is refused, not appended to. A
forecast file that is not a regular file (a FIFO would hang the read) is computed again, with
a CacheEntryWarning.

Records and forecasts carry the fingerprint of the data they were computed from
(`data_fingerprint`: the files' paths, sizes and modification times; a world folder's
content), so that a run on other data into the same folder recomputes them instead of
serving the old ones.

An interrupted run can leave a truncated last line: `TrialLog.repair` cuts it off, with a
warning, before the next append, and `TrialLog.records` skips (and counts) any line that is
not a JSON object.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import warnings
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np

from chronoenv.app.compare.specs import WorldSpec, canonical_json, current_record
from chronoenv.core.forecast import Forecast
from chronoenv.core.forecast_cache import cache_arrays, forecast_from_file
from chronoenv.data import data_dir
from chronoenv.data._files import fingerprint
from chronoenv.data.synthetic import GENERATOR_VERSION
from chronoenv.data.worlds import SYNTHETIC
from chronoenv.utils.atomic import atomic_path, open_regular
from chronoenv.utils.locks import LOCK_FILE, OutputInUseError, output_lock

TRIALS_FILE = "trials.jsonl"
FORECASTS_DIR = "forecasts"

__all__ = [
    "FORECASTS_DIR",
    "LOCK_FILE",
    "TRIALS_FILE",
    "BadRecordWarning",
    "ForecastStore",
    "OutputInUseError",
    "TrialLog",
    "TruncatedLineWarning",
    "data_fingerprint",
    "output_lock",
    "record_problem",
]


class TruncatedLineWarning(UserWarning):
    """An append-only log ended in a cut line (an interrupted write), which was dropped."""


class BadRecordWarning(UserWarning):
    """A line of trials.jsonl is not a valid trial record: it is skipped (its trial reruns)."""


def data_fingerprint(world: WorldSpec) -> str:
    """The fingerprint of the files a world is built from: for the generated world (no
    data) its generator's version, for a world folder the sha256 of its content, else that
    of its datasets root (`chronoenv.data.data_dir(world.data_dir)`)."""
    if world.fingerprint is not None:
        return f"world folder {world.fingerprint}"
    if world.name == SYNTHETIC:
        return f"generator {GENERATOR_VERSION}"
    return fingerprint(data_dir(world.data_dir))


class TrialLog:
    """The append-only JSON-lines file of trial records at `path`.

    `check` (e.g. `record_problem`) says what is wrong with a record, None when nothing is.
    `wanted` arguments map trial keys to the data fingerprint their records must carry
    (their "data" entry; a record without one carries ""): a record of other data is ignored.
    """

    def __init__(self, path: str | Path, check: Callable[[Mapping], str | None] | None = None):
        self.path = Path(path)
        self.check = check
        self.skipped_lines = 0

    def repair(self) -> bool:
        """Drop a cut last line (one without its final newline that is not a whole JSON
        object) with a TruncatedLineWarning; True if one was dropped. A whole last record
        that only lacks its newline gets it."""
        if not self.path.exists() and not self.path.is_symlink():
            return False
        with self._open("r+b") as file:
            data = file.read()
            if not data or data.endswith(b"\n"):
                return False
            start = data.rfind(b"\n") + 1
            if _record(data[start:]) is not None:
                file.write(b"\n")
                return False
            file.truncate(start)
        line = data.count(b"\n") + 1
        warnings.warn(
            f"{self.path}:{line}: dropped a cut last line ({len(data) - start} bytes, an "
            "interrupted write)",
            TruncatedLineWarning,
            stacklevel=2,
        )
        return True

    def records(self) -> list[dict]:
        """Every complete record in file order; lines that do not parse are skipped and
        counted in `skipped_lines`, and so are records `check` finds a problem in, each
        with a BadRecordWarning naming file:line."""
        self.skipped_lines = 0
        if not self.path.exists() and not self.path.is_symlink():
            return []
        records = []
        with self._open("rb") as file:
            for number, line in enumerate(file, 1):
                if not line.strip():
                    continue
                record = _record(line)
                if record is None:
                    self.skipped_lines += 1
                elif (problem := self.check and self.check(record)) is None:
                    records.append(current_record(record))
                else:
                    self.skipped_lines += 1
                    warnings.warn(
                        f"{self.path}:{number}: {problem}; skipped, its trial runs again",
                        BadRecordWarning,
                        stacklevel=2,
                    )
        return records

    def latest(self, wanted: Mapping[str, str] | Iterable[str] | None = None) -> dict[str, dict]:
        """The last record of each trial key (of `wanted` only, if given: its keys, and when
        it is a mapping, only records of the data fingerprint it gives the key)."""
        if wanted is not None and not isinstance(wanted, Mapping):
            wanted = dict.fromkeys(wanted)
        latest = {}
        for record in self.records():
            key = record["key"]
            if wanted is None or (key in wanted and wanted[key] in (None, record.get("data", ""))):
                latest[key] = record
        return latest

    def finished(self, wanted: Mapping[str, str] | Iterable[str] | None = None) -> set[str]:
        """Keys of the trials whose last record succeeded (a failed one runs again)."""
        return {key for key, r in self.latest(wanted).items() if r.get("status") == "ok"}

    def append(self, record: dict) -> None:
        """Write one record as a line, flushed and synced to disk."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        line = json.dumps(record, allow_nan=False) + "\n"
        with self._open("a") as file:
            file.write(line)
            file.flush()
            os.fsync(file.fileno())

    def _open(self, mode: str):
        """The log opened in `mode`, refused (UnsafeFileError) unless it is a regular file of
        its own: no symbolic or hard link, no FIFO."""
        return open_regular(self.path, mode, follow_symlinks=False)


def _record(line: bytes) -> dict | None:
    """The trial record a line holds (a JSON object with a "key"), else None."""
    try:
        record = json.loads(line)
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError):
        return None
    return record if isinstance(record, dict) and "key" in record else None


def _text(array: np.ndarray | None) -> str | None:
    """The string a 0-d text array holds, else None."""
    return str(array) if array is not None and array.dtype.kind == "U" and not array.shape else None


def record_problem(record: Mapping) -> str | None:
    """What is wrong with a trial record read back from trials.jsonl, or None when every
    field the summaries read has its type: a spec whose canonical form is the record's
    key, "data" text, and an "ok" record's costs (finite numbers), done flags (as many),
    error metric and prediction errors, or an "error" record's error."""
    problem = _fields_problem(record, _RECORD_FIELDS) or _spec_problem(record)
    if problem:
        return problem
    status = record.get("status")
    if status == "ok":
        problem = _fields_problem(record, _OK_FIELDS)
        if problem is None and len(record["costs"]) != len(record["done"]):
            problem = f"{len(record['costs'])} costs but {len(record['done'])} done flags"
        return problem
    if status == "error":
        return _fields_problem(record.get("error"), _ERROR_FIELDS, "error")
    return f"status {status!r:.40} is neither 'ok' nor 'error'"


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _is_list_of(check: Callable[[object], bool]) -> Callable[[object], bool]:
    return lambda value: isinstance(value, list) and all(check(v) for v in value)


# field -> (what it must be, its check); a field that may be absent is marked optional.
_Field = tuple[str, Callable[[object], bool], bool]
_RECORD_FIELDS: dict[str, _Field] = {
    "key": ("text", lambda v: isinstance(v, str), False),
    "spec": ("an object", lambda v: isinstance(v, dict), False),
    "data": ("text", lambda v: isinstance(v, str), True),
}
_OK_FIELDS: dict[str, _Field] = {
    "costs": ("a list of finite numbers", _is_list_of(_is_number), False),
    "done": ("a list of true/false", _is_list_of(lambda v: isinstance(v, bool)), False),
    "error_metric": ("text", lambda v: isinstance(v, str), False),
    "prediction_error": (
        "an object of finite numbers",
        lambda v: isinstance(v, dict) and all(_is_number(e) for e in v.values()),
        False,
    ),
}
_ERROR_FIELDS: dict[str, _Field] = {
    "type": ("text", lambda v: isinstance(v, str), False),
    "message": ("text", lambda v: isinstance(v, str), False),
    "stage": ("text", lambda v: isinstance(v, str), True),
}
_SPEC_FIELDS: dict[str, _Field] = {
    "world": ("an object", lambda v: isinstance(v, dict), False),
    "task": ("text", lambda v: isinstance(v, str), False),
    "model": (
        "an object with a name",
        lambda v: isinstance(v, dict) and isinstance(v.get("name"), str),
        False,
    ),
    "planner": ("text", lambda v: isinstance(v, str), False),
    "seed": ("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool), False),
    "episodes": ("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool), False),
}


def _fields_problem(value: object, expected: Mapping[str, _Field], where: str = "") -> str | None:
    """The first field of `value` (an object) missing or not as `expected` says."""
    prefix = f"{where}." if where else ""
    if not isinstance(value, dict):
        return f"{where or 'the record'} is not an object"
    for name, (what, check, optional) in expected.items():
        if name not in value:
            if optional:
                continue
            return f"it has no {prefix}{name}"
        if not check(value[name]):
            return f"its {prefix}{name} must be {what}, got {value[name]!r:.60}"
    return None


def _spec_problem(record: Mapping) -> str | None:
    """Why the record's spec is not the trial its key names, or None."""
    spec = record["spec"]
    problem = _fields_problem(spec, _SPEC_FIELDS, "spec")
    if problem:
        return problem
    try:
        identity = {**spec, "world": WorldSpec.from_dict(spec["world"]).identity()}
    except (KeyError, TypeError, ValueError):
        return "its world is not a world spec"
    if canonical_json(identity) != record["key"]:
        return "its spec is not the trial its key names"
    return None


class ForecastStore:
    """Model forecasts saved as npz under `folder`, one file per (forecast key, data
    fingerprint)."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)

    def path(self, key: str, data: str = "") -> Path:
        digest = hashlib.sha256(f"{key}\0{data}".encode()).hexdigest()[:24]
        return self.folder / f"{digest}.npz"

    def load(self, key: str, data: str = "") -> Forecast | None:
        """The saved forecast of `key` computed from data `data`, or None if there is none
        (or it is not a valid forecast file: it is then computed again, with a
        `chronoenv.core.forecast_cache.CacheEntryWarning`)."""
        path = self.path(key, data)
        saved = cache_arrays(path)
        if saved is None:
            return None
        if _text(saved.get("key")) != key or _text(saved.get("data")) != data:
            return None
        return forecast_from_file(path, saved)

    def save(self, key: str, forecast: Forecast, data: str = "") -> Path:
        """Write the forecast atomically (a temporary file renamed into place)."""
        grid = forecast.grid
        path = self.path(key, data)
        with atomic_path(path) as temporary:
            np.savez(
                temporary,
                key=np.array(key),
                data=np.array(data),
                grid=np.array([grid.start, grid.step, grid.count], dtype=np.float64),
                success=forecast.success,
                duration=forecast.duration,
                has_people=np.array(forecast.people is not None),
                people=forecast.people
                if forecast.people is not None
                else np.zeros((0, grid.count)),
                model=np.array(forecast.model),
            )
        return path
