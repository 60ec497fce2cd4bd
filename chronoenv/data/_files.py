"""Finding recorded files: a directory that must exist, files numbered by an integer."""

from __future__ import annotations

import os
import re
from pathlib import Path

from chronoenv.data.errors import DataFormatError, DataNotFoundError

PathLike = str | os.PathLike[str]


def require_dir(path: PathLike, what: str) -> Path:
    """`path` as a Path when it is a directory; DataNotFoundError naming it otherwise.

    `what` says what the directory should hold, for the message (e.g. "door split").
    """
    directory = Path(path).expanduser()
    if not directory.is_dir():
        state = "is not a directory" if directory.exists() else "does not exist"
        raise DataNotFoundError(f"{what} directory {directory} {state}")
    return directory


def numbered_files(directory: Path, prefix: str, suffix: str) -> dict[int, Path]:
    """The files `<prefix><i><suffix>` in `directory`, keyed by the integer i, in order of i.

    A file that matches `<prefix>*<suffix>` but whose middle is not a decimal integer, or
    two files with the same i (e.g. `_1` and `_01`), raise DataFormatError naming the file.
    """
    found: dict[int, Path] = {}
    for path in directory.glob(f"{prefix}*{suffix}"):
        middle = path.name[len(prefix) : len(path.name) - len(suffix)]
        if not re.fullmatch(r"[0-9]+", middle):
            raise DataFormatError(path, f"file name must be {prefix}<integer>{suffix}")
        index = int(middle)
        if index in found:
            raise DataFormatError(path, f"has the same number {index} as {found[index].name}")
        found[index] = path
    return dict(sorted(found.items()))
