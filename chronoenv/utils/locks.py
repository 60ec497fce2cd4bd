"""Locking a folder against a second writer: the one lock every command that writes an output
folder takes (compare, reproduce and train on their --out, fetch on its dataset).

`locked(path)` holds an advisory `flock` on the file `path` (which names the holder: pid and
host). The kernel drops the lock when its holder dies, so a lock file left by a killed
process is simply taken over. The lock file is opened without following a symbolic link and
must be a regular file of its own (`predictors.safe_files.open_regular`): a link planted in its
place to a user's file is refused, never truncated.

`output_lock(folder)` is `locked` on `<folder>/.lock` with the errors a user reads; once it
holds the lock it finishes or discards what a killed run left half-committed in the folder
(`chronoenv.utils.atomic.recover_staged`).
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

from predictors.safe_files import open_regular

__all__ = ["LOCK_FILE", "OutputInUseError", "locked", "output_lock"]

LOCK_FILE = ".lock"


class OutputInUseError(ValueError):
    """Another live process holds the lock of an output folder."""


@contextmanager
def locked(path: str | os.PathLike, wait: bool = True) -> Iterator[None]:
    """Hold the lock file `path` (created if need be) inside the block.

    With `wait`, block until a live holder releases it; without, raise BlockingIOError whose
    message names the holder ("pid <n> on <host>"). UnsafeFileError when `path` is a
    symbolic link, a hard link or not a regular file.
    """
    import fcntl

    with open_regular(path, "a+", follow_symlinks=False) as handle:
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


@contextmanager
def output_lock(
    folder: str | os.PathLike,
    *,
    lock_name: str = LOCK_FILE,
    option: str = "--out",
    wait: bool = False,
) -> Iterator[Path]:
    """Hold the lock of the output folder `folder` (created if need be) inside the block; the
    folder.

    The lock is `<folder>/<lock_name>` (`locked`): a lock left by a killed run is taken
    over, and the groups of files that run left staged are then committed or discarded.
    Without `wait`, OutputInUseError naming the holder when a live process holds it.
    ValueError naming `option` (the argument that named the folder) when `folder` is not a
    folder one can write in, or its lock file is not a plain file of its own.
    """
    from chronoenv.utils.atomic import recover_staged

    folder = Path(folder)
    lock = folder / lock_name
    with ExitStack() as stack:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            stack.enter_context(locked(lock, wait=wait))
        except FileExistsError:
            raise ValueError(f"{option} {folder} exists and is not a directory") from None
        except NotADirectoryError:
            raise ValueError(
                f"{option} {folder}: a parent of it is a file, not a directory"
            ) from None
        except PermissionError as err:
            raise ValueError(f"{option} {folder} is not writable: {err.strerror}") from None
        except BlockingIOError as err:
            raise OutputInUseError(
                f"{option} {folder} is in use by {err} (lock {lock}); wait for it to finish or "
                f"choose another {option}"
            ) from None
        recover_staged(folder)
        yield folder
