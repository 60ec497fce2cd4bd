"""The two errors every loader raises: the data is missing, or the data is malformed."""

from __future__ import annotations

from pathlib import Path


class DataNotFoundError(FileNotFoundError):
    """A recorded file or directory does not exist; the message names every path tried."""


class DataFormatError(ValueError):
    """A recorded file is malformed.

    The message starts with `<path>:<line>:` when one line is at fault, else with `<path>:`;
    `path` and `line` (None for a whole-file problem) are kept as attributes.
    """

    def __init__(self, path: str | Path, problem: str, line: int | None = None) -> None:
        self.path = Path(path)
        self.problem = problem
        self.line = line
        where = str(path) if line is None else f"{path}:{line}"
        super().__init__(f"{where}: {problem}")

    def __reduce__(self):
        # Rebuild from the constructor's arguments, so the error survives pickling
        # (e.g. raised inside a joblib worker).
        return type(self), (self.path, self.problem, self.line)
