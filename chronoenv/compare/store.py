"""A sweep's files: `trials.jsonl` (one record per finished trial, appended and flushed as it
finishes) and the model forecasts (`forecasts/<hash>.npz`), so that a re-run resumes.

An interrupted run can leave a truncated last line: `TrialLog.repair` cuts it off before the
next append, and `TrialLog.records` skips (and counts) any line that is not a JSON object.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from chronoenv.forecast import Forecast
from chronoenv.timegrid import TimeGrid

TRIALS_FILE = "trials.jsonl"
FORECASTS_DIR = "forecasts"

__all__ = ["FORECASTS_DIR", "TRIALS_FILE", "ForecastStore", "TrialLog"]


class TrialLog:
    """The append-only JSON-lines file of trial records at `path`."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.skipped_lines = 0

    def repair(self) -> bool:
        """Cut a partial last line (no final newline) off the file; True if one was cut."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            return False
        data = self.path.read_bytes()
        if data.endswith(b"\n"):
            return False
        with self.path.open("r+b") as file:
            file.truncate(data.rfind(b"\n") + 1)
        return True

    def records(self) -> list[dict]:
        """Every complete record in file order; lines that do not parse are skipped and
        counted in `skipped_lines`."""
        self.skipped_lines = 0
        if not self.path.exists():
            return []
        records = []
        with self.path.open(encoding="utf-8") as file:
            for line in file:
                if not line.strip():
                    continue
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:
                    self.skipped_lines += 1
                    continue
                if isinstance(record, dict) and "key" in record:
                    records.append(record)
                else:
                    self.skipped_lines += 1
        return records

    def latest(self, keys: Iterable[str] | None = None) -> dict[str, dict]:
        """The last record of each trial key (of `keys` only, if given)."""
        wanted = None if keys is None else set(keys)
        latest = {}
        for record in self.records():
            if wanted is None or record["key"] in wanted:
                latest[record["key"]] = record
        return latest

    def finished(self) -> set[str]:
        """Keys of the trials whose last record succeeded (a failed one runs again)."""
        return {key for key, r in self.latest().items() if r.get("status") == "ok"}

    def append(self, record: dict) -> None:
        """Write one record as a line, flushed and synced to disk."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        line = json.dumps(record, allow_nan=False) + "\n"
        with self.path.open("a", encoding="utf-8") as file:
            file.write(line)
            file.flush()
            os.fsync(file.fileno())


class ForecastStore:
    """Model forecasts saved as npz under `folder`, one file per forecast key."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)

    def path(self, key: str) -> Path:
        digest = hashlib.sha256(key.encode()).hexdigest()[:24]
        return self.folder / f"{digest}.npz"

    def load(self, key: str) -> Forecast | None:
        """The saved forecast of `key`, or None if there is none (or it is unreadable)."""
        path = self.path(key)
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["key"]) != key:
                    return None
                start, step, count = data["grid"]
                people = data["people"] if bool(data["has_people"]) else None
                return Forecast(
                    TimeGrid(float(start), float(step), int(count)),
                    data["success"],
                    data["duration"],
                    people,
                    str(data["model"]),
                )
        except (OSError, ValueError, KeyError):
            return None

    def save(self, key: str, forecast: Forecast) -> Path:
        """Write the forecast atomically (a temporary file renamed into place)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.path(key)
        temporary = path.with_suffix(f".{os.getpid()}.tmp.npz")
        grid = forecast.grid
        np.savez(
            temporary,
            key=np.array(key),
            grid=np.array([grid.start, grid.step, grid.count], dtype=np.float64),
            success=forecast.success,
            duration=forecast.duration,
            has_people=np.array(forecast.people is not None),
            people=forecast.people if forecast.people is not None else np.zeros((0, grid.count)),
            model=np.array(forecast.model),
        )
        os.replace(temporary, path)
        return path
