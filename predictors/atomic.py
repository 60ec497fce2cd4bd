"""Writing a file atomically: a reader (or a crash) sees the old file or the new one, never a
half-written one.

`atomic_path(path)` gives a temporary path beside `path` (same folder, so the rename never
crosses file systems; same suffix, so writers that infer the format from it, such as
`np.savez`, `savefig` or stable-baselines3's `save`, behave as for `path`); when the block
ends, the file written there is synced to disk and renamed onto `path` with `os.replace`,
and the rename itself is made durable. If the block raises (or is interrupted), the
temporary file is removed and `path` is left as it was; an OSError that names no file (a
write onto a full disk) is raised again naming `path`. `atomic_write(path, mode)` is the
same with the temporary file opened.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

__all__ = ["TEMP_MARK", "atomic_path", "atomic_write"]

TEMP_MARK = ".tmp"


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path to write `path`'s new content to; renamed onto `path` on success.

    The parent folder is created. The block must write a file at the yielded path; if it
    raises, the temporary file is deleted and the exception propagates.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    temporary = final.with_name(
        f".{final.stem}.{os.getpid()}.{secrets.token_hex(4)}{TEMP_MARK}{final.suffix}"
    )
    try:
        yield temporary
        _sync(temporary)
        os.replace(temporary, final)
    except OSError as error:
        temporary.unlink(missing_ok=True)
        if error.filename is None and error.errno is not None:
            # A write's error (a full disk) names no file: name the one being written.
            raise OSError(error.errno, error.strerror, str(final)) from error
        raise
    except BaseException:
        # Also on KeyboardInterrupt: no temporary file may stay behind.
        temporary.unlink(missing_ok=True)
        raise
    if os.name == "posix":
        _sync(final.parent)


@contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[IO[Any]]:
    """`atomic_path` with the temporary file opened in `mode` ("w": text as UTF-8, or
    "wb")."""
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    encoding = None if mode == "wb" else "utf-8"
    with atomic_path(path) as temporary, temporary.open(mode, encoding=encoding) as file:
        yield file


def _sync(path: Path) -> None:
    """Flush `path` (a file's content, or a folder's entries) to the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
