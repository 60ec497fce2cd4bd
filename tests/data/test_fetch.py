"""fetch / verify against local HTTP servers on 127.0.0.1: small generated files under a test
registry, servers that fail in the ways real ones do, and the real shared files of one
dataset served as a mirror. Nothing here talks to any other host."""

from __future__ import annotations

import hashlib
import http.server
import pickle
import socket
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from chronoenv.app.cli import main
from chronoenv.data import DataNotFoundError
from chronoenv.data.fetch import (
    CACHE_ENV_VAR,
    MIRROR_ENV_VAR,
    ChecksumError,
    DownloadError,
    fetch,
    verify,
)
from chronoenv.data.registry import (
    REGISTRY,
    Dataset,
    DatasetFile,
    get_dataset,
    manifest_of,
    parse_manifest,
)

NAME = "toy"
# More than one 64 KiB read chunk in the big file; an empty file; a file in a subfolder.
CONTENTS = {
    "notes.txt": b"1 0\n2 1\n3 0\n",
    "empty.txt": b"",
    "sub/big.bin": np.random.default_rng(7).bytes(150_000),
}


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def toy_registry(contents: dict[str, bytes], upstream: str | None = None) -> dict[str, Dataset]:
    files = tuple(DatasetFile(path, len(data), sha256(data)) for path, data in contents.items())
    return {NAME: Dataset(NAME, files, upstream, "generated test data")}


def write_tree(root: Path, contents: dict[str, bytes]) -> Path:
    for path, data in contents.items():
        (root / path).parent.mkdir(parents=True, exist_ok=True)
        (root / path).write_bytes(data)
    return root


def files_under(folder: Path) -> set[str]:
    """Every file below `folder`, hidden ones (temporary downloads) included."""
    return {path.relative_to(folder).as_posix() for path in folder.rglob("*") if path.is_file()}


@pytest.fixture(autouse=True)
def isolated_environment(tmp_path, monkeypatch):
    """No proxy (so that 127.0.0.1 is reached directly), no mirror, a cache inside tmp_path."""
    for var in ("http_proxy", "https_proxy", "all_proxy", "HTTP_PROXY", "HTTPS_PROXY"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.delenv("ALL_PROXY", raising=False)
    monkeypatch.setenv("no_proxy", "*")
    monkeypatch.delenv(MIRROR_ENV_VAR, raising=False)
    monkeypatch.setenv(CACHE_ENV_VAR, str(tmp_path / "default_cache"))


@pytest.fixture
def serve() -> Iterator[Callable[[type[http.server.BaseHTTPRequestHandler]], str]]:
    """start(handler_class) -> "http://127.0.0.1:<port>"; every server is shut down after."""
    running = []

    def start(handler: type[http.server.BaseHTTPRequestHandler]) -> str:
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        thread = threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True)
        thread.start()
        running.append((server, thread))
        return f"http://127.0.0.1:{server.server_address[1]}"

    yield start
    for server, thread in running:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


def mirror_handler(root: Path, requests: list[str]) -> type[http.server.BaseHTTPRequestHandler]:
    """Serves the files under `root`, recording each requested path."""

    class Handler(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, directory=str(root), **kwargs)

        def do_GET(self):
            requests.append(self.path)
            super().do_GET()

        def log_message(self, *args):
            pass

    return Handler


class BodyHandler(http.server.BaseHTTPRequestHandler):
    """Answers every GET with `sent` bytes of `body`, announcing `announced` as the length."""

    body = b""
    sent: int | None = None
    announce = True

    def do_GET(self):
        sent = len(self.body) if self.sent is None else self.sent
        self.send_response(200)
        if self.announce:
            self.send_header("Content-Length", str(len(self.body)))
        self.end_headers()
        self.wfile.write(self.body[:sent])
        self.wfile.flush()
        self.close_connection = True

    def log_message(self, *args):
        pass


@pytest.fixture
def mirror(tmp_path, serve):
    """(base URL, requested paths) of a server holding CONTENTS as <root>/toy/<path>."""
    root = tmp_path / "mirror"
    write_tree(root / NAME, CONTENTS)
    requests: list[str] = []
    return serve(mirror_handler(root, requests)), requests


# ---------------------------------------------------------------- success and resume


def test_fetch_downloads_every_file_into_the_named_cache_folder(tmp_path, mirror):
    base_url, requests = mirror
    folder = fetch(
        NAME, tmp_path / "cache", base_url, progress=False, registry=toy_registry(CONTENTS)
    )
    assert folder == tmp_path / "cache" / NAME
    assert files_under(folder) == set(CONTENTS)
    for path, data in CONTENTS.items():
        assert (folder / path).read_bytes() == data
    assert sorted(requests) == sorted(f"/{NAME}/{path}" for path in CONTENTS)


def test_fetch_skips_files_already_present_with_the_right_checksum(tmp_path, mirror):
    base_url, requests = mirror
    registry = toy_registry(CONTENTS)
    folder = fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=registry)
    stamps = {path: (folder / path).stat().st_mtime_ns for path in CONTENTS}
    requests.clear()
    assert fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=registry) == folder
    assert requests == []
    assert {path: (folder / path).stat().st_mtime_ns for path in CONTENTS} == stamps


def test_fetch_downloads_again_only_the_missing_and_the_corrupt_files(tmp_path, mirror):
    base_url, requests = mirror
    registry = toy_registry(CONTENTS)
    folder = fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=registry)
    (folder / "notes.txt").write_bytes(b"1 1\n2 1\n3 1\n")  # same size, other content
    (folder / "sub" / "big.bin").unlink()
    requests.clear()
    fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=registry)
    assert sorted(requests) == [f"/{NAME}/notes.txt", f"/{NAME}/sub/big.bin"]
    for path, data in CONTENTS.items():
        assert (folder / path).read_bytes() == data


def test_fetch_uses_the_environment_variables_for_mirror_and_cache(tmp_path, mirror, monkeypatch):
    base_url, _ = mirror
    monkeypatch.setenv(MIRROR_ENV_VAR, base_url + "/")
    monkeypatch.setenv(CACHE_ENV_VAR, str(tmp_path / "env_cache"))
    folder = fetch(NAME, progress=False, registry=toy_registry(CONTENTS))
    assert folder == tmp_path / "env_cache" / NAME
    assert (folder / "sub" / "big.bin").read_bytes() == CONTENTS["sub/big.bin"]


def test_a_cache_turned_off_asks_for_a_folder_rather_than_writing_to_off(tmp_path, monkeypatch):
    write_tree(tmp_path / "local" / NAME, CONTENTS)
    monkeypatch.setenv(CACHE_ENV_VAR, "off")
    monkeypatch.chdir(tmp_path)
    mirror = (tmp_path / "local").as_uri()
    with pytest.raises(ValueError, match="--cache-dir"):
        fetch(NAME, None, mirror, progress=False, registry=toy_registry(CONTENTS))
    assert not (tmp_path / "off").exists()
    folder = fetch(NAME, tmp_path / "c", mirror, progress=False, registry=toy_registry(CONTENTS))
    assert folder == tmp_path / "c" / NAME


def test_fetch_takes_files_from_the_upstream_url_without_a_mirror(tmp_path, mirror):
    base_url, requests = mirror
    registry = toy_registry(CONTENTS, upstream=f"{base_url}/{NAME}")
    folder = fetch(NAME, tmp_path / "cache", progress=False, registry=registry)
    assert (folder / "notes.txt").read_bytes() == CONTENTS["notes.txt"]
    assert f"/{NAME}/notes.txt" in requests


def test_fetch_reads_a_file_url_mirror(tmp_path):
    write_tree(tmp_path / "local" / NAME, CONTENTS)
    folder = fetch(
        NAME,
        tmp_path / "cache",
        (tmp_path / "local").as_uri(),
        progress=False,
        registry=toy_registry(CONTENTS),
    )
    assert (folder / "sub" / "big.bin").read_bytes() == CONTENTS["sub/big.bin"]


def test_a_mirror_given_as_a_local_directory_is_read_as_its_file_url(tmp_path, monkeypatch):
    write_tree(tmp_path / "local" / NAME, CONTENTS)
    monkeypatch.chdir(tmp_path)
    for cache, mirror in (("a", str(tmp_path / "local")), ("b", "local")):  # "b": from the cwd
        folder = fetch(
            NAME, tmp_path / cache, mirror, progress=False, registry=toy_registry(CONTENTS)
        )
        assert folder == tmp_path / cache / NAME
        assert (folder / "sub" / "big.bin").read_bytes() == CONTENTS["sub/big.bin"]


def test_progress_bar_is_drawn_on_stderr_only_when_asked(tmp_path, mirror, capsys):
    base_url, _ = mirror
    registry = toy_registry(CONTENTS)
    fetch(NAME, tmp_path / "quiet", base_url, progress=False, registry=registry)
    assert capsys.readouterr().err == ""
    fetch(NAME, tmp_path / "loud", base_url, progress=True, registry=registry)
    err = capsys.readouterr().err
    assert NAME in err
    assert "100%" in err


# ---------------------------------------------------------------- failures leave nothing behind


def test_wrong_checksum_raises_naming_file_and_both_digests_and_leaves_no_file(tmp_path, mirror):
    base_url, _ = mirror
    claimed = b"1 1\n2 1\n3 1\n"  # what the registry says; the server has CONTENTS
    registry = toy_registry({**CONTENTS, "notes.txt": claimed})
    with pytest.raises(ChecksumError) as info:
        fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=registry)
    message = str(info.value)
    assert "notes.txt" in message
    assert sha256(claimed) in message
    assert sha256(CONTENTS["notes.txt"]) in message
    assert isinstance(info.value, ValueError)
    folder = tmp_path / "cache" / NAME
    assert "notes.txt" not in files_under(folder)
    assert not [path for path in files_under(folder) if path.endswith(".part")]


def test_a_body_longer_than_registered_is_stopped_at_the_registered_size(tmp_path, serve):
    registry = toy_registry({"a.txt": b"01234"})
    base_url = serve(type("Longer", (BodyHandler,), {"body": b"0123456789"}))
    with pytest.raises(DownloadError, match="exceeds the registered size of 5 bytes"):
        fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=registry)
    assert files_under(tmp_path / "cache" / NAME) == set()


def test_a_body_shorter_than_registered_raises_with_both_sizes(tmp_path, serve):
    registry = toy_registry({"a.txt": b"0123456789"})
    base_url = serve(type("Shorter", (BodyHandler,), {"body": b"01234"}))
    with pytest.raises(ChecksumError, match="expected 10 bytes, got 5") as info:
        fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=registry)
    assert sha256(b"01234") in str(info.value)
    assert files_under(tmp_path / "cache" / NAME) == set()


def test_transfer_shorter_than_its_content_length_raises_and_leaves_no_file(tmp_path, serve):
    body = np.random.default_rng(1).bytes(100_000)
    base_url = serve(type("Truncating", (BodyHandler,), {"body": body, "sent": 50_000}))
    with pytest.raises(DownloadError, match="interrupted") as info:
        fetch(
            NAME, tmp_path / "cache", base_url, progress=False, registry=toy_registry({"a": body})
        )
    assert info.value.url == f"{base_url}/{NAME}/a"
    assert str(info.value).startswith(f"{base_url}/{NAME}/a: ")
    assert files_under(tmp_path / "cache" / NAME) == set()


def test_transfer_closed_halfway_without_content_length_fails_the_size_check(tmp_path, serve):
    body = np.random.default_rng(2).bytes(100_000)
    handler = type("Unannounced", (BodyHandler,), {"body": body, "sent": 50_000, "announce": False})
    base_url = serve(handler)
    with pytest.raises(ChecksumError, match="expected 100000 bytes, got 50000"):
        fetch(
            NAME, tmp_path / "cache", base_url, progress=False, registry=toy_registry({"a": body})
        )
    assert files_under(tmp_path / "cache" / NAME) == set()


def test_a_stalled_server_times_out(tmp_path, serve):
    release = threading.Event()

    class Stalling(BodyHandler):
        def do_GET(self):
            self.send_response(200)
            self.send_header("Content-Length", "1000")
            self.end_headers()
            self.wfile.write(b"x" * 10)
            self.wfile.flush()
            release.wait(timeout=10)

    base_url = serve(Stalling)
    start = time.monotonic()
    try:
        with pytest.raises(DownloadError, match="timed out"):
            fetch(
                NAME,
                tmp_path / "cache",
                base_url,
                progress=False,
                registry=toy_registry({"a": b"x" * 1000}),
                timeout=0.3,
            )
    finally:
        release.set()
    assert time.monotonic() - start < 5
    assert files_under(tmp_path / "cache" / NAME) == set()


def test_a_missing_file_on_the_server_raises_naming_the_url(tmp_path, mirror):
    base_url, _ = mirror
    registry = toy_registry({"absent.txt": b"nothing"})
    with pytest.raises(DownloadError, match="404") as info:
        fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=registry)
    assert f"{base_url}/{NAME}/absent.txt" in str(info.value)
    assert files_under(tmp_path / "cache" / NAME) == set()


def test_a_closed_port_raises_cannot_connect(tmp_path):
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with pytest.raises(DownloadError, match="cannot connect"):
        fetch(
            NAME,
            tmp_path / "cache",
            f"http://127.0.0.1:{port}",
            progress=False,
            registry=toy_registry({"a": b"1"}),
        )


def test_temporary_files_of_a_killed_fetch_are_removed_by_the_next(tmp_path, mirror):
    base_url, _ = mirror
    folder = tmp_path / "cache" / NAME
    # The names atomic_path gives the temporary files of notes.txt and sub/big.bin.
    leftovers = {
        ".notes.4242.0123abcd.tmp.txt": b"half a download",
        "sub/.big.7.deadbeef.tmp.bin": b"h",
    }
    write_tree(folder, leftovers)
    fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=toy_registry(CONTENTS))
    assert files_under(folder) == set(CONTENTS)


def test_symbolic_links_out_of_the_cache_are_refused(tmp_path, mirror):
    base_url, requests = mirror
    outside = tmp_path / "outside"
    outside.mkdir()
    folder = tmp_path / "cache" / NAME
    folder.mkdir(parents=True)
    (folder / "sub").symlink_to(outside, target_is_directory=True)
    with pytest.raises(ValueError, match=r"sub/big\.bin leads out of the cache"):
        fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=toy_registry(CONTENTS))
    (folder / "sub").unlink()
    (folder / "notes.txt").symlink_to(outside / "notes.txt")
    with pytest.raises(ValueError, match=r"notes\.txt leads out of the cache"):
        fetch(NAME, tmp_path / "cache", base_url, progress=False, registry=toy_registry(CONTENTS))
    assert list(outside.iterdir()) == [] and requests == []


def test_errors_survive_pickling():
    download = pickle.loads(pickle.dumps(DownloadError("http://127.0.0.1:1/a", "HTTP error 404")))
    assert download.url == "http://127.0.0.1:1/a"
    assert str(download) == "http://127.0.0.1:1/a: HTTP error 404"


# ---------------------------------------------------------------- names and URLs


def test_unknown_dataset_name_lists_the_known_ones(tmp_path):
    with pytest.raises(ValueError, match="unknown dataset 'nope'") as info:
        fetch("nope", tmp_path, "http://127.0.0.1:9", progress=False)
    for name in ("greg_door_2016_min", "witham_velocity", "brayford_presence"):
        assert name in str(info.value)
    with pytest.raises(ValueError, match="known datasets: toy"):
        get_dataset("nope", toy_registry(CONTENTS))


def test_without_mirror_or_upstream_url_the_error_says_how_to_give_one(tmp_path):
    with pytest.raises(ValueError, match=MIRROR_ENV_VAR) as info:
        fetch(NAME, tmp_path, progress=False, registry=toy_registry(CONTENTS))
    assert f"chronoenv fetch {NAME} --mirror URL" in str(info.value)
    assert "base_url" not in str(info.value)


def test_bad_timeout_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="timeout"):
        fetch(NAME, tmp_path, "http://127.0.0.1:9", registry=toy_registry(CONTENTS), timeout=0)


# ---------------------------------------------------------------- verify


def test_verify_accepts_an_intact_copy_and_ignores_extra_files(tmp_path):
    folder = write_tree(tmp_path / "copy", {**CONTENTS, "README.md": b"mine"})
    assert verify(NAME, folder, registry=toy_registry(CONTENTS)) == folder


def test_verify_lists_missing_files(tmp_path):
    folder = write_tree(tmp_path / "copy", {"notes.txt": CONTENTS["notes.txt"]})
    with pytest.raises(DataNotFoundError) as info:
        verify(NAME, folder, registry=toy_registry(CONTENTS))
    assert str(folder / "empty.txt") in str(info.value)
    assert str(folder / "sub" / "big.bin") in str(info.value)
    with pytest.raises(DataNotFoundError, match="does not exist"):
        verify(NAME, tmp_path / "nowhere", registry=toy_registry(CONTENTS))


def test_verify_lists_every_altered_file_with_both_digests_or_sizes(tmp_path):
    altered = {"notes.txt": b"changed", "sub/big.bin": CONTENTS["sub/big.bin"][:-1] + b"!"}
    folder = write_tree(tmp_path / "copy", {**CONTENTS, **altered})
    with pytest.raises(ChecksumError) as info:
        verify(NAME, folder, registry=toy_registry(CONTENTS))
    assert [m.path for m in info.value.mismatches] == [folder / "notes.txt", folder / "sub/big.bin"]
    message = str(info.value)
    assert sha256(altered["sub/big.bin"]) in message  # same size: hashed
    assert sha256(CONTENTS["sub/big.bin"]) in message
    # Another size: not hashed at all.
    assert (
        f"size mismatch: expected 12 bytes (sha256 {sha256(CONTENTS['notes.txt'])}), got 7"
        in message
    )
    assert sha256(altered["notes.txt"]) not in message
    copy = pickle.loads(pickle.dumps(info.value))
    assert str(copy) == message


# ---------------------------------------------------------------- registry entries


@pytest.mark.parametrize("path", ["", "/etc/passwd", "../up.txt", "a/../b", "a//b", "a\\b", "./a"])
def test_file_paths_must_stay_inside_the_dataset_folder(path):
    with pytest.raises(ValueError, match="path"):
        DatasetFile(path, 1, "0" * 64)


def test_file_size_and_sha256_are_checked():
    with pytest.raises(ValueError, match=r"size of a\.txt"):
        DatasetFile("a.txt", -1, "0" * 64)
    with pytest.raises(ValueError, match=r"sha256 of a\.txt"):
        DatasetFile("a.txt", 1, "0" * 63)
    with pytest.raises(ValueError, match=r"sha256 of a\.txt"):
        DatasetFile("a.txt", 1, "A" * 64)


def test_dataset_names_and_file_lists_are_checked():
    file = DatasetFile("a.txt", 1, "0" * 64)
    with pytest.raises(ValueError, match="name"):
        Dataset("../up", (file,), None, "")
    with pytest.raises(ValueError, match="at least one file"):
        Dataset("x", (), None, "")
    with pytest.raises(ValueError, match=r"a\.txt more than once"):
        Dataset("x", (file, file), None, "")


def test_manifest_of_a_folder_and_back(tmp_path):
    folder = write_tree(tmp_path / "set", CONTENTS)
    expected = "".join(
        f"{sha256(CONTENTS[path])} {len(CONTENTS[path])} {path}\n" for path in sorted(CONTENTS)
    )
    assert manifest_of(folder) == expected
    assert parse_manifest("\n" + expected) == tuple(
        DatasetFile(path, len(CONTENTS[path]), sha256(CONTENTS[path])) for path in sorted(CONTENTS)
    )


def test_a_malformed_manifest_line_is_named():
    good = f"{'0' * 64} 3 a.txt"
    with pytest.raises(ValueError, match="manifest line 2"):
        parse_manifest(f"{good}\n{'0' * 64} three b.txt\n")
    with pytest.raises(ValueError, match="manifest line 3: sha256"):
        parse_manifest(f"{good}\n\n{'z' * 64} 3 b.txt\n")


def test_every_registered_dataset_has_files_and_a_known_or_absent_upstream():
    assert len(REGISTRY) == 8
    for name, dataset in REGISTRY.items():
        assert dataset.name == name
        assert dataset.files
        assert dataset.upstream is None or dataset.upstream.startswith("https://")


# ---------------------------------------------------------------- the real shared files


def test_registry_matches_every_shared_file(datasets):
    for name, dataset in REGISTRY.items():
        folder = datasets / name
        assert verify(name, folder) == folder
        on_disk = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}
        assert on_disk == {file.path for file in dataset.files}, name


def test_fetch_of_a_real_dataset_through_a_local_mirror_equals_the_original(
    tmp_path, datasets, serve
):
    requests: list[str] = []
    base_url = serve(mirror_handler(datasets, requests))
    folder = fetch("witham_velocity", tmp_path / "cache", base_url, progress=False)
    original = datasets / "witham_velocity"
    names = sorted(path.name for path in original.iterdir())
    assert sorted(path.name for path in folder.iterdir()) == names
    for name in names:
        assert (folder / name).read_bytes() == (original / name).read_bytes()
    assert len(requests) == len(names)


# ---------------------------------------------------------------- the command


def run_fetch(argv: list[str]) -> int:
    return main(["fetch", *argv])


def test_command_fetches_and_prints_the_folder(tmp_path, datasets, serve, capsys):
    base_url = serve(mirror_handler(datasets, []))
    argv = [
        "brayford_presence",
        "--mirror",
        base_url,
        "--cache-dir",
        str(tmp_path),
        "--no-progress",
    ]
    assert run_fetch(argv) == 0
    out, err = capsys.readouterr()
    assert out == f"{tmp_path / 'brayford_presence'}\n"
    assert err == ""
    assert (tmp_path / "brayford_presence" / "presence_3.txt").read_bytes() == (
        datasets / "brayford_presence" / "presence_3.txt"
    ).read_bytes()


def test_command_verifies_a_copy(datasets, capsys):
    assert run_fetch(["witham_velocity", "--verify", str(datasets)]) == 0
    assert capsys.readouterr().out == f"{datasets / 'witham_velocity'}\n"


def test_command_lists_the_datasets(capsys):
    assert run_fetch(["--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in lines] == list(REGISTRY)


def test_command_lists_the_files_and_checksums_of_a_named_dataset(capsys):
    assert run_fetch(["--list", "brayford_presence"]) == 0
    header, *rows = capsys.readouterr().out.splitlines()
    assert header.startswith("brayford_presence: 8 files, 16128 bytes; ")
    dataset = REGISTRY["brayford_presence"]
    assert rows == [f"  {f.path} {f.size} {f.sha256}" for f in dataset.files]
    assert run_fetch(["--list", "brayford_presense"]) == 2
    assert "unknown dataset 'brayford_presense'" in capsys.readouterr().err


def test_a_listing_counts_one_file_in_the_singular(capsys):
    from chronoenv.data.fetch import listing

    lines = listing(toy_registry({"notes.txt": CONTENTS["notes.txt"]})[NAME])
    assert len(lines) == 1 and lines[0].startswith("toy: 1 file, 12 bytes; ")


def test_command_reports_errors_with_status_2(tmp_path, capsys):
    assert run_fetch(["nope", "--cache-dir", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("chronoenv fetch: error: unknown dataset 'nope'")
    assert run_fetch([]) == 2
    assert "--list" in capsys.readouterr().err
