"""A sweep's files: `trials.jsonl` (one record per finished trial, appended and flushed as it
finishes), the model forecasts (`forecasts/<hash>.npz`, each written atomically), and the
lock that keeps a second run out of an output folder in use (`chronoenv.locks.output_lock`,
the lock of every command's output folder).

`trials.jsonl` is opened without following a symbolic link and must be a regular file of its
own (`chronoenv.atomic.open_regular`): a link to a user's file is refused, not appended to. A
forecast file that is not a regular file (a FIFO would hang the read) is computed again, with
a CacheFileWarning.

Records and forecasts carry the fingerprint of the data they were computed from
(`data_fingerprint`: the files' paths, sizes and modification times), so that a run on other
data into the same folder recomputes them instead of serving the old ones.

An interrupted run can leave a truncated last line: `TrialLog.repair` cuts it off, with a
warning, before the next append, and `TrialLog.records` skips (and counts) any line that is
not a JSON object.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from chronoenv.atomic import UnsafeFileError, atomic_path, open_regular
from chronoenv.data import data_dir
from chronoenv.data._files import fingerprint
from chronoenv.data.synthetic import GENERATOR_VERSION
from chronoenv.forecast import Forecast
from chronoenv.forecast_cache import CacheFileWarning
from chronoenv.locks import LOCK_FILE, OutputInUseError, output_lock
from chronoenv.timegrid import TimeGrid
from chronoenv.worlds import SYNTHETIC

from .specs import WorldSpec, current_record

TRIALS_FILE = "trials.jsonl"
FORECASTS_DIR = "forecasts"

__all__ = [
    "FORECASTS_DIR",
    "LOCK_FILE",
    "TRIALS_FILE",
    "ForecastStore",
    "OutputInUseError",
    "TrialLog",
    "TruncatedLineWarning",
    "data_fingerprint",
    "output_lock",
]


class TruncatedLineWarning(UserWarning):
    """An append-only log ended in a cut line (an interrupted write), which was dropped."""


def data_fingerprint(world: WorldSpec) -> str:
    """The fingerprint of the files a world is built from: for the generated world (no
    data) its generator's version, else that of its datasets root
    (`chronoenv.data.data_dir(world.data_dir)`)."""
    if world.name == SYNTHETIC:
        return f"generator {GENERATOR_VERSION}"
    return fingerprint(data_dir(world.data_dir))


class TrialLog:
    """The append-only JSON-lines file of trial records at `path`.

    `wanted` arguments map trial keys to the data fingerprint their records must carry
    (their "data" entry; a record without one carries ""): a record of other data is ignored.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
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
        counted in `skipped_lines`."""
        self.skipped_lines = 0
        if not self.path.exists() and not self.path.is_symlink():
            return []
        records = []
        with self._open("rb") as file:
            for line in file:
                if not line.strip():
                    continue
                record = _record(line)
                if record is None:
                    self.skipped_lines += 1
                else:
                    records.append(current_record(record))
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
        (or it is unreadable: it is then computed again)."""
        path = self.path(key, data)
        if not path.exists():
            return None
        try:
            with open_regular(path) as file, np.load(file, allow_pickle=False) as saved:
                if str(saved["key"]) != key or str(saved["data"]) != data:
                    return None
                start, step, count = saved["grid"]
                people = saved["people"] if bool(saved["has_people"]) else None
                return Forecast(
                    TimeGrid(float(start), float(step), int(count)),
                    saved["success"],
                    saved["duration"],
                    people,
                    str(saved["model"]),
                )
        except UnsafeFileError as err:
            warnings.warn(f"{err}: computing the forecast again", CacheFileWarning, stacklevel=2)
            return None
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return None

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
