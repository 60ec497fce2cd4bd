"""Locking a folder against a second writer.

`locked(path)` holds an advisory `flock` on the file `path` (which names the holder: pid and
host). The kernel drops the lock when its holder dies, so a lock file left by a killed
process is simply taken over.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["locked"]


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
