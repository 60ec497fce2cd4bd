"""Safe file access, the one layer every command reads and writes through (chronoenv imports
it; `predictors` imports nothing of chronoenv, so it lives here).

Writing a file atomically: a reader (or a crash) sees the old file or the new one, never a
half-written one.

`atomic_path(path)` gives a temporary path beside `path` (same folder, so the rename never
crosses file systems; same suffix, so writers that infer the format from it, such as
`np.savez`, `savefig` or stable-baselines3's `save`, behave as for `path`); when the block
ends, the file written there is synced to disk and renamed onto `path` with `os.replace`,
and the rename itself is made durable. If the block raises (or is interrupted), the
temporary file is removed and `path` is left as it was; an OSError that names no file (a
write onto a full disk) is raised again naming `path`. `atomic_write(path, mode)` is the
same with the temporary file opened. `remove_temporaries(path)` deletes the temporary files
of `path` a killed writer left (only names of that pattern, so never a user's file).

Opening a file that already exists: `open_regular` opens without blocking and checks, on the
opened descriptor, that it is a regular file (a FIFO or device would hang a read for ever),
optionally within a size; with `follow_symlinks=False`, for the files the tool appends to or
locks in place, it refuses a symbolic link (`O_NOFOLLOW`) and a file with other hard links,
so that it never writes through to a file of the user's. Refusals raise `UnsafeFileError`.
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

__all__ = [
    "TEMP_MARK",
    "UnsafeFileError",
    "atomic_path",
    "atomic_write",
    "fsync_path",
    "open_regular",
    "read_regular_bytes",
    "remove_temporaries",
]

TEMP_MARK = ".tmp"
_TOKEN_BYTES = 4
# Opening modes of `open_regular`: the flags of os.open (the mode is then that of os.fdopen).
_OPEN_FLAGS = {
    "rb": os.O_RDONLY,
    "r": os.O_RDONLY,
    "ab": os.O_WRONLY | os.O_APPEND | os.O_CREAT,
    "a": os.O_WRONLY | os.O_APPEND | os.O_CREAT,
    "r+b": os.O_RDWR,
    "a+": os.O_RDWR | os.O_APPEND | os.O_CREAT,
}
_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


class UnsafeFileError(OSError, ValueError):
    """A path that is not a plain file the tool may use: a symbolic link or hard link where
    it writes in place, a FIFO, device, socket or directory, or a file over a size limit.
    The message names the path."""


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path to write `path`'s new content to; renamed onto `path` on success.

    The parent folder is created. The block must write a file at the yielded path; if it
    raises, the temporary file is deleted and the exception propagates.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    temporary = final.with_name(
        f".{final.stem}.{os.getpid()}.{secrets.token_hex(_TOKEN_BYTES)}{TEMP_MARK}{final.suffix}"
    )
    try:
        yield temporary
        fsync_path(temporary)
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
        fsync_path(final.parent)


@contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[IO[Any]]:
    """`atomic_path` with the temporary file opened in `mode` ("w": text as UTF-8, or
    "wb")."""
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    encoding = None if mode == "wb" else "utf-8"
    with atomic_path(path) as temporary, temporary.open(mode, encoding=encoding) as file:
        yield file


def fsync_path(path: Path) -> None:
    """Flush `path` (a file's content, or a folder's entries) to the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def remove_temporaries(path: str | os.PathLike) -> list[Path]:
    """Delete the temporary files `atomic_path(path)` leaves when its writer is killed
    (hidden names `.<stem>.<pid>.<token>.tmp<suffix>` beside `path`; symbolic links and
    anything else are left alone); the paths deleted. Call it only where no other writer
    of `path` can be at work (under the folder's lock)."""
    final = Path(path)
    pattern = re.compile(
        rf"\.{re.escape(final.stem)}\.[0-9]+\.[0-9a-f]{{{2 * _TOKEN_BYTES}}}"
        rf"{re.escape(TEMP_MARK + final.suffix)}"
    )
    removed: list[Path] = []
    if not final.parent.is_dir():
        return removed
    for candidate in final.parent.iterdir():
        if pattern.fullmatch(candidate.name) and stat.S_ISREG(candidate.lstat().st_mode):
            candidate.unlink()
            removed.append(candidate)
    return removed


def open_regular(
    path: str | os.PathLike,
    mode: str = "rb",
    *,
    follow_symlinks: bool = True,
    max_bytes: int | None = None,
) -> IO[Any]:
    """`path` opened in `mode` ("rb", "r", "ab", "a", "r+b" or "a+"; text as UTF-8 with
    newlines untranslated, as `csv` wants; the appending modes create the file) once it is
    known to be a regular file.

    It is opened non-blocking (a FIFO opens at once instead of waiting for a writer) and
    checked on the descriptor, so no swap between a check and the open can slip past.
    UnsafeFileError naming `path` when it is not a regular file, when it is over `max_bytes`,
    or, with `follow_symlinks=False`, when it is a symbolic link or has other hard links
    (what the tool appends to or locks must be its own file, not a way into another).
    Other OSErrors (missing file, permission) propagate as they are.
    """
    if mode not in _OPEN_FLAGS:
        raise ValueError(f"mode must be one of {sorted(_OPEN_FLAGS)}, got {mode!r}")
    flags = _OPEN_FLAGS[mode] | os.O_NONBLOCK | (0 if follow_symlinks else os.O_NOFOLLOW)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as err:
        if err.errno == errno.ELOOP and not follow_symlinks:
            raise UnsafeFileError(
                f"{path} is a symbolic link: refusing to follow it (it must be a plain file)"
            ) from None
        if err.errno in (errno.ENXIO, errno.EISDIR):  # a FIFO without reader; a directory
            raise UnsafeFileError(f"{path} is not a regular file") from None
        raise
    try:
        _check_regular(path, os.fstat(fd), not follow_symlinks, max_bytes)
        os.set_blocking(fd, True)
        if "b" in mode:
            return os.fdopen(fd, mode)
        return os.fdopen(fd, mode, encoding="utf-8", newline="")
    except BaseException:
        os.close(fd)
        raise


def read_regular_bytes(path: str | os.PathLike, max_bytes: int | None = None) -> bytes:
    """The bytes of the regular file `path` (`open_regular`'s checks, then one read)."""
    with open_regular(path, "rb", max_bytes=max_bytes) as file:
        return file.read()


def _check_regular(
    path: str | os.PathLike, status: os.stat_result, in_place: bool, max_bytes: int | None
) -> None:
    if not stat.S_ISREG(status.st_mode):
        kind = next((name for test, name in _KINDS if test(status.st_mode)), "a special file")
        raise UnsafeFileError(f"{path} is {kind}, not a regular file")
    if in_place and status.st_nlink > 1:
        raise UnsafeFileError(
            f"{path} has {status.st_nlink - 1} other hard link(s): refusing to write through "
            "to another file"
        )
    if max_bytes is not None and status.st_size > max_bytes:
        raise UnsafeFileError(f"{path} is {status.st_size} bytes, over the {max_bytes} allowed")
