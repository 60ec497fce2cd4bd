"""Finding recorded files: a directory that must exist, files numbered by an integer, and a
fingerprint of a directory's files."""

from __future__ import annotations

import hashlib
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


def fingerprint(directory: PathLike) -> str:
    """A digest of what the files under `directory` are: every file's path (relative to it),
    size and modification time, so that a file added, removed, replaced or edited changes it.

    Cheap (one stat per file, nothing is read); DataNotFoundError if `directory` is not a
    directory.
    """
    root = require_dir(directory, "data")
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        status = path.stat()
        digest.update(f"{path.relative_to(root).as_posix()}\0{status.st_size}\0".encode())
        digest.update(f"{status.st_mtime_ns}\n".encode())
    return digest.hexdigest()[:16]
