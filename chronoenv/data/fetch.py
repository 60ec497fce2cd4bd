"""Download a registered dataset into a local cache, checking every file's size and sha256.

`fetch(name)` puts the files of `name` in `<cache>/<name>/` and returns that folder, ready for
the loaders. Each file streams (stdlib urllib) into a temporary file in its destination
folder while it is hashed, and is moved into place with `os.replace` only once its size and
sha256 match the registry: an interrupted or rejected transfer never leaves a file at the
final path, and its temporary file is removed. Files already in the cache with the right
checksum are not downloaded again, so a failed fetch resumes where it stopped.

The cache is `cache_dir`, else CHRONOENV_CACHE, else `~/.cache/chronoenv`. Files come from
`<mirror>/<name>/<path>` when a mirror is given (`base_url` or CHRONOENV_MIRROR; `file://`
URLs work too), else from the dataset's upstream URL in the registry. `verify(name, folder)`
checks a copy you already have. `add_fetch_arguments` / `run_fetch` are the `chronoenv fetch`
command.
"""

from __future__ import annotations

import argparse
import hashlib
import http.client
import os
import secrets
import sys
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from tqdm import tqdm

from chronoenv.data._files import PathLike, require_dir
from chronoenv.data.errors import DataNotFoundError
from chronoenv.data.registry import REGISTRY, Dataset, DatasetFile, get_dataset, sha256_of

CACHE_ENV_VAR = "CHRONOENV_CACHE"
MIRROR_ENV_VAR = "CHRONOENV_MIRROR"
DEFAULT_CACHE = Path("~/.cache/chronoenv")
# Seconds to wait for the connection and then for each read; a stalled server raises.
DEFAULT_TIMEOUT_S = 30.0
_CHUNK_BYTES = 1 << 16
_TEMP_SUFFIX = ".part"


class DownloadError(OSError):
    """A file could not be downloaded (HTTP error, unreachable host, timeout, interrupted
    transfer); the message starts with the URL."""

    def __init__(self, url: str, problem: str) -> None:
        self.url = url
        self.problem = problem
        super().__init__(f"{url}: {problem}")

    def __reduce__(self):
        return type(self), (self.url, self.problem)


@dataclass(frozen=True)
class Mismatch:
    """A file whose content is not the registered one."""

    path: Path
    expected_size: int
    actual_size: int
    expected_sha256: str
    actual_sha256: str

    def __str__(self) -> str:
        sizes = (
            ""
            if self.expected_size == self.actual_size
            else f" (expected {self.expected_size} bytes, got {self.actual_size})"
        )
        return (
            f"{self.path}: sha256 mismatch: expected {self.expected_sha256}, "
            f"got {self.actual_sha256}{sizes}"
        )


class ChecksumError(ValueError):
    """Files whose size or sha256 differ from the registry; one message line per file naming
    it with the expected and the actual sha256."""

    def __init__(self, mismatches: Sequence[Mismatch]) -> None:
        self.mismatches = tuple(mismatches)
        super().__init__("\n".join(str(mismatch) for mismatch in self.mismatches))

    def __reduce__(self):
        return type(self), (self.mismatches,)


def default_cache_dir() -> Path:
    """CHRONOENV_CACHE when it is set, else `~/.cache/chronoenv`."""
    return Path(os.environ.get(CACHE_ENV_VAR) or DEFAULT_CACHE).expanduser()


def file_url(dataset: Dataset, file: DatasetFile, base_url: str | None = None) -> str:
    """The URL `file` of `dataset` is downloaded from.

    `<base_url>/<name>/<path>` with a mirror (`base_url`, else CHRONOENV_MIRROR), else
    `<upstream>/<path>`. ValueError when there is neither a mirror nor an upstream URL.
    """
    mirror = base_url or os.environ.get(MIRROR_ENV_VAR)
    path = urllib.parse.quote(file.path)
    if mirror:
        return f"{mirror.rstrip('/')}/{urllib.parse.quote(dataset.name)}/{path}"
    if dataset.upstream is None:
        raise ValueError(
            f"dataset {dataset.name} has no upstream URL in the registry; give a mirror laid out "
            f"as <mirror>/{dataset.name}/<file>: chronoenv fetch {dataset.name} --mirror URL "
            f"(or set {MIRROR_ENV_VAR})"
        )
    return f"{dataset.upstream.rstrip('/')}/{path}"


def fetch(
    name: str,
    cache_dir: PathLike | None = None,
    base_url: str | None = None,
    progress: bool = True,
    *,
    registry: Mapping[str, Dataset] | None = None,
    timeout: float = DEFAULT_TIMEOUT_S,
) -> Path:
    """Download the dataset `name` into `<cache_dir>/<name>/` and return that folder.

    Files already there with the registered size and sha256 are kept; the others are
    downloaded, checked and moved into place one by one. A tqdm bar over bytes is shown on
    stderr when `progress`. `registry` replaces REGISTRY (e.g. for a dataset of your own);
    `timeout` bounds, in seconds, the wait for the connection and for each read.

    Raises ValueError for an unknown name (listing the known ones) or when no URL is known,
    DownloadError naming the URL when a transfer fails, ChecksumError naming the file with
    the expected and actual sha256 when the content is wrong.
    """
    if timeout <= 0:
        raise ValueError(f"timeout must be > 0 seconds, got {timeout}")
    dataset = get_dataset(name, registry)
    root = default_cache_dir() if cache_dir is None else Path(cache_dir).expanduser()
    folder = root / dataset.name
    missing = [file for file in dataset.files if not _is_intact(folder / file.path, file)]
    urls = [file_url(dataset, file, base_url) for file in missing]
    with tqdm(
        total=sum(file.size for file in missing),
        desc=dataset.name,
        unit="B",
        unit_scale=True,
        unit_divisor=1024,
        disable=not progress,
    ) as bar:
        for file, url in zip(missing, urls, strict=True):
            bar.set_postfix_str(file.path, refresh=False)
            _download(url, folder / file.path, file, timeout, bar)
    return folder


def verify(
    name: str, directory: PathLike, *, registry: Mapping[str, Dataset] | None = None
) -> Path:
    """Check that `directory` holds every file of dataset `name` with its registered size and
    sha256, and return it as a Path.

    Raises DataNotFoundError listing the missing files, else ChecksumError listing every file
    whose content differs. Files in `directory` the registry does not list are ignored.
    """
    dataset = get_dataset(name, registry)
    folder = require_dir(directory, f"dataset {dataset.name}")
    absent = [
        str(folder / file.path) for file in dataset.files if not (folder / file.path).is_file()
    ]
    if absent:
        raise DataNotFoundError(
            f"dataset {dataset.name} is incomplete; missing: {', '.join(absent)}"
        )
    mismatches = [
        mismatch
        for file in dataset.files
        if (mismatch := _mismatch(folder / file.path, file)) is not None
    ]
    if mismatches:
        raise ChecksumError(mismatches)
    return folder


def _is_intact(path: Path, file: DatasetFile) -> bool:
    """Whether `path` holds `file`'s registered content (the size is compared first, so a
    file of the wrong size is not hashed to be rejected)."""
    return path.is_file() and path.stat().st_size == file.size and sha256_of(path) == file.sha256


def _mismatch(path: Path, file: DatasetFile) -> Mismatch | None:
    """None when the existing file `path` holds `file`'s registered content, else how not."""
    size = path.stat().st_size
    actual = sha256_of(path)
    if size == file.size and actual == file.sha256:
        return None
    return Mismatch(path, file.size, size, file.sha256, actual)


def _download(url: str, destination: Path, file: DatasetFile, timeout: float, bar: tqdm) -> None:
    """Stream `url` into a temporary file beside `destination`, check it, move it in place."""
    destination.parent.mkdir(parents=True, exist_ok=True)
    # Unique per process and call, so that concurrent fetches of one dataset do not collide;
    # opened with "x" (not tempfile) so that the final file gets the usual umask permissions.
    temporary = destination.with_name(
        f".{destination.name}.{os.getpid()}.{secrets.token_hex(4)}{_TEMP_SUFFIX}"
    )
    try:
        with open(temporary, "xb") as sink:
            size, sha256 = _stream(url, sink, timeout, bar)
        if size != file.size or sha256 != file.sha256:
            raise ChecksumError([Mismatch(destination, file.size, size, file.sha256, sha256)])
        os.replace(temporary, destination)
    except BaseException:
        # Also on KeyboardInterrupt: nothing half-written may stay behind.
        temporary.unlink(missing_ok=True)
        raise


def _stream(url: str, sink: BinaryIO, timeout: float, bar: tqdm) -> tuple[int, str]:
    """Write the body of `url` to `sink`; its size and sha256. DownloadError on failure."""
    request = urllib.request.Request(url, headers={"User-Agent": "chronoenv-fetch"})
    try:
        response = urllib.request.urlopen(request, timeout=timeout)
    except urllib.error.HTTPError as error:
        raise DownloadError(url, f"HTTP error {error.code} {error.reason}") from error
    except urllib.error.URLError as error:
        raise DownloadError(url, f"cannot connect: {_reason(error.reason, timeout)}") from error
    except (OSError, http.client.HTTPException) as error:
        raise DownloadError(url, f"cannot connect: {_reason(error, timeout)}") from error
    announced = response.headers.get("Content-Length")
    digest = hashlib.sha256()
    received = 0
    with response:
        while True:
            try:
                chunk = response.read(_CHUNK_BYTES)
            except (OSError, http.client.HTTPException) as error:
                raise DownloadError(
                    url, f"transfer interrupted after {received} bytes: {_reason(error, timeout)}"
                ) from error
            if not chunk:
                break
            sink.write(chunk)
            digest.update(chunk)
            received += len(chunk)
            bar.update(len(chunk))
    if announced is not None and announced.isdecimal() and received != int(announced):
        raise DownloadError(
            url, f"transfer interrupted: received {received} of the {announced} bytes announced"
        )
    return received, digest.hexdigest()


def _reason(error: object, timeout: float) -> str:
    if isinstance(error, TimeoutError):
        return f"timed out (no data for {timeout:g} s)"
    return str(error) or type(error).__name__


def add_fetch_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of `chronoenv fetch` to `parser` (run them with `run_fetch`)."""
    parser.add_argument("names", nargs="*", metavar="DATASET", help="datasets to download")
    parser.add_argument("--list", action="store_true", help="list the known datasets and exit")
    parser.add_argument(
        "--cache-dir",
        type=Path,
        default=None,
        help=f"cache root (default ${CACHE_ENV_VAR} or {DEFAULT_CACHE})",
    )
    parser.add_argument(
        "--mirror",
        default=None,
        help=f"base URL laid out as <mirror>/<dataset>/<file> (default ${MIRROR_ENV_VAR})",
    )
    parser.add_argument(
        "--verify",
        type=Path,
        default=None,
        metavar="ROOT",
        help="check the copies in ROOT/<dataset>/ against the registry instead of downloading",
    )
    parser.add_argument(
        "--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="seconds per connection/read"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_fetch(args: argparse.Namespace) -> int:
    """Run `chronoenv fetch` from the options of `add_fetch_arguments`; the exit status.

    Prints one line per dataset on stdout (its folder, or the listing); an error prints
    `chronoenv fetch: error: ...` on stderr and returns 2.
    """
    if args.list:
        for dataset in REGISTRY.values():
            source = dataset.upstream or f"no upstream URL yet (use --mirror or {MIRROR_ENV_VAR})"
            print(
                f"{dataset.name}: {len(dataset.files)} files, {dataset.size} bytes; "
                f"{dataset.description}; {source}"
            )
        return 0
    try:
        if not args.names:
            raise ValueError(f"name a dataset or use --list; known: {', '.join(REGISTRY)}")
        for name in args.names:
            if args.verify is not None:
                folder = verify(name, args.verify / name)
            else:
                folder = fetch(
                    name, args.cache_dir, args.mirror, not args.no_progress, timeout=args.timeout
                )
            print(folder)
    except (ValueError, OSError) as error:
        print(f"chronoenv fetch: error: {error}", file=sys.stderr)
        return 2
    return 0
