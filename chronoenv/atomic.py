"""Writing files atomically: a reader (or a crash) sees the old file or the new one, never a
half-written one; and locking a folder against a second writer.

`atomic_path(path)` gives a temporary path beside `path` (same folder, so the rename never
crosses file systems; same suffix, so writers that infer the format from it, such as
`np.savez`, `savefig` or stable-baselines3's `save`, behave as for `path`); when the block
ends, the file written there is synced to disk and renamed onto `path` with `os.replace`.
If the block raises (or is interrupted), the temporary file is removed and `path` is left
as it was.

`locked(path)` holds an advisory `flock` on the file `path` (which names the holder: pid and
host). The kernel drops the lock when its holder dies, so a lock file left by a killed
process is simply taken over.
"""

from __future__ import annotations

import os
import secrets
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "locked", "write_bytes", "write_text"]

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
    except BaseException:
        # Also on KeyboardInterrupt: no temporary file may stay behind.
        temporary.unlink(missing_ok=True)
        raise


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` atomically; the path."""
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)
    return Path(path)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically; the path."""
    return write_bytes(path, text.encode("utf-8"))


def _sync(path: Path) -> None:
    """Flush `path`'s content to the disk, so that the rename cannot outlive the data."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def locked(path: str | os.PathLike, wait: bool = True) -> Iterator[None]:
    """Hold the lock file `path` (created if need be) inside the block.

    With `wait`, block until a live holder releases it; without, raise BlockingIOError whose
    message names the holder ("pid <n> on <host>").
    """
    import fcntl

    with open(path, "a+", encoding="utf-8") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            handle.seek(0)
            raise BlockingIOError(handle.read().strip() or "another process") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
        handle.flush()
        try:
            yield
        finally:
            handle.seek(0)
            handle.truncate()
            fcntl.flock(handle, fcntl.LOCK_UN)
