"""Writing files atomically: a reader (or a crash) sees the old file or the new one, never a
half-written one.

`atomic_path(path)` is the predictors' (`predictors.atomic`: a temporary path beside `path`,
renamed onto it when the block ends without an error); `write_bytes` and `write_text` write
a whole file through it. Importing this module imports `predictors` (scikit-learn, about a
second): the lock of `chronoenv.locks` lives apart, for the commands that need only it.
"""

from __future__ import annotations

import os
from pathlib import Path

from predictors.atomic import atomic_path

__all__ = ["atomic_path", "write_bytes", "write_text"]


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` atomically; the path."""
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)
    return Path(path)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically; the path."""
    return write_bytes(path, text.encode("utf-8"))
