"""Writing files atomically: a reader (or a crash) sees the old file or the new one, never a
half-written one; and a group of files that belong together, the old group or the new one.

`atomic_path(path)` is the predictors' (`predictors.safe_files`: a temporary path beside `path`,
renamed onto it when the block ends without an error); `write_bytes` and `write_text` write
a whole file through it. `open_regular` and `read_regular_bytes` (also the predictors')
open a file only once it is known to be a regular file.

`committed_together(folder)` stages a group of files (a trained agent, its record, its
evaluation and its curve) in a hidden folder inside `folder` and moves them in together when
the block ends: first a manifest naming them is written into the staging folder, then each
file is renamed into `folder` with Ctrl-C held back until the last one. A run killed before
the manifest leaves the old group whole (the staging folder is deleted by the next
`recover_staged`); a run killed during the renames is finished by it. `recover_staged` runs
under the folder's lock (`chronoenv.utils.locks.output_lock`), so no live writer is disturbed.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from predictors.safe_files import (
    TEMP_MARK,
    UnsafeFileError,
    atomic_path,
    fsync_path,
    open_regular,
    read_regular_bytes,
)

__all__ = [
    "UnsafeFileError",
    "atomic_path",
    "committed_together",
    "open_regular",
    "read_regular_bytes",
    "recover_staged",
    "write_bytes",
    "write_text",
]

STAGING_PREFIX = ".staging."
MANIFEST = "manifest.json"
_STAGING_NAME = re.compile(
    rf"{re.escape(STAGING_PREFIX)}[0-9]+\.[0-9a-f]{{8}}{re.escape(TEMP_MARK)}"
)


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` atomically; the path."""
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)
    return Path(path)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically; the path."""
    return write_bytes(path, text.encode("utf-8"))


@contextmanager
def committed_together(folder: str | os.PathLike) -> Iterator[Path]:
    """A staging folder whose files (files, not folders) replace those of the same names in
    `folder` together when the block ends without an error; if it raises, `folder` is left
    as it was and the staging folder is deleted. Hold `folder`'s lock around it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    staging = folder / f"{STAGING_PREFIX}{os.getpid()}.{secrets.token_hex(4)}{TEMP_MARK}"
    staging.mkdir()
    try:
        yield staging
        names = sorted(path.name for path in staging.iterdir())
        for name in names:
            if not (staging / name).is_file() or (staging / name).is_symlink():
                raise ValueError(f"{staging / name}: only files can be committed together")
        write_text(staging / MANIFEST, json.dumps(names))
    except OSError as error:
        shutil.rmtree(staging, ignore_errors=True)
        raise _named_in(error, staging, folder) from error
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    _move_in(staging, folder)


def _named_in(error: OSError, staging: Path, folder: Path) -> OSError:
    """`error` naming the file of `folder` a user would look for, where it names one in
    `staging` (or in a staging folder nested in it)."""
    if not isinstance(error.filename, str) or not Path(error.filename).is_relative_to(staging):
        return error
    parts = Path(error.filename).relative_to(staging).parts
    final = folder.joinpath(*(part for part in parts if not _STAGING_NAME.fullmatch(part)))
    return OSError(error.errno, error.strerror, str(final))


def recover_staged(folder: str | os.PathLike) -> None:
    """Finish the commits a killed run left in `folder` (a staging folder with its manifest)
    and delete the staging folders of runs killed before that. Only under the folder's lock."""
    folder = Path(folder)
    for staging in folder.iterdir():
        if (
            not _STAGING_NAME.fullmatch(staging.name)
            or staging.is_symlink()
            or not staging.is_dir()
        ):
            continue
        if (staging / MANIFEST).is_file():
            _move_in(staging, folder)
        else:
            shutil.rmtree(staging)


def _move_in(staging: Path, folder: Path) -> None:
    """Rename the files the manifest of `staging` names into `folder` (those a killed run
    already moved are skipped), then delete `staging`."""
    names = json.loads(read_regular_bytes(staging / MANIFEST, max_bytes=1 << 20))
    with _interrupts_held():
        for name in names:
            if Path(name).name == name and (staging / name).is_file():
                os.replace(staging / name, folder / name)
        fsync_path(folder)
    shutil.rmtree(staging)


@contextmanager
def _interrupts_held() -> Iterator[None]:
    """Ctrl-C inside the block takes effect when it ends (in the main thread; elsewhere no
    signal arrives)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[tuple] = []
    previous = signal.signal(signal.SIGINT, lambda *caught: received.append(caught))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received and callable(previous):
            previous(*received[0])
