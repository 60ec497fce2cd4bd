"""Download a registered dataset into a local cache, checking every file's size and sha256.

`fetch(name)` puts the files of `name` in `<cache>/<name>/` and returns that folder, ready for
the loaders. A file already there is kept when its size and then its sha256 (from the
registry) match; the others are downloaded into a temporary file beside them
(`chronoenv.utils.atomic.atomic_path`) that is moved into place only once its hash matches, so an
interrupted or rejected transfer never leaves a file at the final path (and a failed fetch
resumes where it stopped). The download stops a body at the registered size (a server
cannot fill the disk), checks the size and the sha256 as the bytes arrive (the error names
the file, both sizes and both digests), bounds every wait by `timeout`, reads `file://`
mirrors (regular files only: a FIFO there is refused, not waited on), and draws one progress
bar over the dataset. One fetch of a dataset runs at a time (`chronoenv.utils.locks.output_lock`
on `<cache>/.<name>.lock`, the lock every command takes); the temporary files a killed fetch
left are removed by the next one (only names of `atomic_path`'s pattern for a registered
file: a user's own files in the folder are never touched), and a destination that a
symbolic link leads out of the cache is refused. `verify` compares each file's size before
it hashes it.

The cache is `cache_dir`, else CHRONOENV_CACHE, else `~/.cache/chronoenv`. Files come from
`<mirror>/<name>/<path>` when a mirror is given (`--mirror` / `base_url`, or
CHRONOENV_MIRROR; `file://` URLs and plain local directories work too), else from the
dataset's upstream URL in the registry. `verify(name, folder)` checks a copy you already
have; `listing(dataset)` describes one. The `chronoenv fetch` command is in `chronoenv.app.cli`.
"""

from __future__ import annotations

import hashlib
import os
import urllib.parse
import urllib.request
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from chronoenv.data._files import PathLike, require_dir
from chronoenv.data.errors import DataNotFoundError
from chronoenv.data.registry import Dataset, DatasetFile, get_dataset, sha256_of
from chronoenv.utils.cache_root import ENV_VAR as CACHE_ENV_VAR
from chronoenv.utils.cache_root import OFF as CACHE_OFF
from chronoenv.utils.cache_root import cache_root
from chronoenv.utils.locks import output_lock
from predictors.safe_files import atomic_path, open_regular, remove_temporaries

MIRROR_ENV_VAR = "CHRONOENV_MIRROR"
# Seconds to wait for the connection and then for each read; a stalled server raises.
DEFAULT_TIMEOUT_S = 30.0
_CHUNK_BYTES = 1 << 16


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
    actual_sha256: str | None  # None: not computed, the sizes differ

    def __str__(self) -> str:
        if self.actual_sha256 is None:
            return (
                f"{self.path}: size mismatch: expected {self.expected_size} bytes (sha256 "
                f"{self.expected_sha256}), got {self.actual_size} (not hashed)"
            )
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
    """CHRONOENV_CACHE when it is set, else `~/.cache/chronoenv`.

    ValueError when CHRONOENV_CACHE is "off": the forecast cache reads that value of the same
    variable as "do not cache", which gives a download no folder (it is not one named "off").
    """
    root = cache_root()
    if root is None:
        raise ValueError(
            f"{CACHE_ENV_VAR}={CACHE_OFF} turns caching off, but a dataset is downloaded into "
            "a cache folder: give one with --cache-dir DIR (cache_dir=)"
        )
    return root


def file_url(dataset: Dataset, file: DatasetFile, base_url: str | None = None) -> str:
    """The URL `file` of `dataset` is downloaded from.

    `<base_url>/<name>/<path>` with a mirror (`base_url`, else CHRONOENV_MIRROR), else
    `<upstream>/<path>`. A mirror without a URL scheme is a local directory (its `file://`
    URL). ValueError when there is neither a mirror nor an upstream URL.
    """
    mirror = base_url or os.environ.get(MIRROR_ENV_VAR)
    if mirror and not urllib.parse.urlsplit(mirror).scheme:
        mirror = Path(mirror).expanduser().resolve().as_uri()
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

    Files already there with the registered sha256 are kept; the others are downloaded,
    checked and moved into place one by one. A tqdm bar over bytes is shown on stderr when
    `progress`. `registry` replaces REGISTRY (e.g. for a dataset of your own); `timeout`
    bounds, in seconds, the wait for the connection and for each read.

    Raises ValueError for an unknown name (listing the known ones), when no URL is known, or
    when a symbolic link would lead a file out of the cache; DownloadError naming the URL
    when a transfer fails or sends more than the registered size; ChecksumError naming the
    file with the expected and actual size and sha256 when the content is wrong.
    """
    if not timeout > 0:
        raise ValueError(f"timeout must be > 0 seconds, got {timeout}")
    dataset = get_dataset(name, registry)
    root = default_cache_dir() if cache_dir is None else Path(cache_dir).expanduser()
    folder = root / dataset.name
    urls = {file.path: file_url(dataset, file, base_url) for file in dataset.files}
    folder.mkdir(parents=True, exist_ok=True)
    _check_inside(root, folder, dataset.files)
    with (
        output_lock(root, lock_name=f".{dataset.name}.lock", option="--cache-dir", wait=True),
        tqdm(
            total=dataset.size,
            desc=dataset.name,
            unit="B",
            unit_scale=True,
            unit_divisor=1024,
            disable=not progress,
        ) as bar,
    ):
        done = 0
        for file in dataset.files:
            destination = folder / file.path
            remove_temporaries(destination)
            bar.set_postfix_str(file.path, refresh=False)
            if not _holds(destination, file):
                with atomic_path(destination) as temporary:
                    _download(urls[file.path], temporary, file, destination, timeout, bar)
            done += file.size
            bar.update(done - bar.n)  # a file kept from the cache counts as fetched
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


def _mismatch(path: Path, file: DatasetFile) -> Mismatch | None:
    """None when the existing file `path` holds `file`'s registered content, else how not;
    the size is compared first, and a file of another size is not hashed."""
    size = path.stat().st_size
    if size != file.size:
        return Mismatch(path, file.size, size, file.sha256, None)
    actual = sha256_of(path)
    if actual == file.sha256:
        return None
    return Mismatch(path, file.size, size, file.sha256, actual)


def _holds(path: Path, file: DatasetFile) -> bool:
    """Whether `path` is a regular file with `file`'s registered size and sha256 (anything
    else there is replaced by the download)."""
    return path.is_file() and not path.is_symlink() and _mismatch(path, file) is None


def _download(
    url: str, output_file: Path, file: DatasetFile, destination: Path, timeout: float, bar: tqdm
) -> None:
    """Stream `url` into `output_file` (to be moved to `destination`), hashing it; stop with
    DownloadError as soon as it would exceed `file`'s registered size, then check the size
    and sha256 (ChecksumError naming `destination`)."""
    digest = hashlib.sha256()
    received = 0
    with open(output_file, "wb") as sink:
        for chunk in _url_chunks(url, timeout):
            if received + len(chunk) > file.size:
                raise DownloadError(
                    url,
                    f"the body exceeds the registered size of {file.size} bytes "
                    f"(stopped after {received})",
                )
            sink.write(chunk)
            digest.update(chunk)
            received += len(chunk)
            bar.update(len(chunk))
    if received != file.size or digest.hexdigest() != file.sha256:
        raise ChecksumError(
            [Mismatch(destination, file.size, received, file.sha256, digest.hexdigest())]
        )


def _url_chunks(url: str, timeout: float) -> Iterator[bytes]:
    """The body of `url` in chunks; DownloadError naming the URL on any failure."""
    if urllib.parse.urlsplit(url).scheme == "file":
        yield from _file_chunks(url)
        return
    import requests

    received = 0
    try:
        with requests.get(url, stream=True, timeout=timeout) as response:
            response.raise_for_status()
            for chunk in response.iter_content(_CHUNK_BYTES):
                received += len(chunk)
                yield chunk
    except requests.HTTPError as error:
        status = error.response.status_code if error.response is not None else "?"
        reason = error.response.reason if error.response is not None else error
        raise DownloadError(url, f"HTTP error {status} {reason}") from error
    except requests.RequestException as error:
        problem = _reason(error, timeout)
        if received or isinstance(error, requests.exceptions.ChunkedEncodingError):
            after = f" after {received} bytes" if received else ""
            problem = f"transfer interrupted{after}: {problem}"
        elif isinstance(error, requests.ConnectionError | requests.Timeout):
            problem = f"cannot connect: {problem}"
        raise DownloadError(url, problem) from error


def _file_chunks(url: str) -> Iterator[bytes]:
    path = Path(urllib.request.url2pathname(urllib.parse.urlsplit(url).path))
    try:
        with open_regular(path) as source:
            while chunk := source.read(_CHUNK_BYTES):
                yield chunk
    except OSError as error:
        raise DownloadError(url, f"cannot read: {error.strerror or error}") from error


def _check_inside(root: Path, folder: Path, files: Sequence[DatasetFile]) -> None:
    """ValueError when `folder` or the destination of a file resolves (through a symbolic
    link) outside the cache root."""
    real_root = root.resolve()
    for path in (folder, *(folder / file.path for file in files)):
        if not path.resolve().is_relative_to(real_root):
            raise ValueError(
                f"{path} leads out of the cache {root} (to {path.resolve()}, through a "
                "symbolic link): refusing to write there"
            )


def _reason(error: object, timeout: float) -> str:
    # requests reports a read timeout inside a body as a ConnectionError wrapping urllib3's
    # ReadTimeoutError, so the message is what tells.
    if isinstance(error, TimeoutError) or "timed out" in str(error).lower():
        return f"timed out (no data for {timeout:g} s)"
    return str(error) or type(error).__name__


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def listing(dataset: Dataset, files: bool = False) -> list[str]:
    """One line on `dataset`; with `files`, then one line per file: path, bytes, sha256."""
    source = dataset.upstream or f"no upstream URL yet (use --mirror or {MIRROR_ENV_VAR})"
    lines = [
        f"{dataset.name}: {_count(len(dataset.files), 'file')}, {dataset.size} bytes; "
        f"{dataset.description}; {source}"
    ]
    if files:
        lines += [f"  {file.path} {file.size} {file.sha256}" for file in dataset.files]
    return lines
