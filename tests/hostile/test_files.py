"""Hostile and damaged files: interrupted writes, cut logs, crafted or truncated forecast
files, hostile data files and downloads. Each test names the case and what it now gives."""

from __future__ import annotations

import contextlib
import gzip
import http.server
import json
import os
import threading
import zipfile
from pathlib import Path

import numpy as np
import pytest

from chronoenv.app.compare.store import ForecastStore, TrialLog, TruncatedLineWarning
from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import MAX_BINS, TimeGrid
from chronoenv.data import DataFormatError, DataNotFoundError
from chronoenv.data._files import fingerprint
from chronoenv.data._parse import read_table
from chronoenv.data.fetch import DownloadError, fetch
from chronoenv.data.registry import Dataset, DatasetFile, sha256_of
from chronoenv.utils.atomic import atomic_path, write_text
from predictors.safe_files import atomic_write

GRID = TimeGrid(0.0, 900.0, 2)


def forecast(value: float = 0.5) -> Forecast:
    return Forecast(GRID, np.full((1, 2), value), np.ones((1, 2)), None, "m")


# ---------------------------------------------------------------- writes


def test_an_interrupted_atomic_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = write_text(tmp_path / "summary.md", "old\n")
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as temporary:
        temporary.write_text("half of the new")
        raise KeyboardInterrupt
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.md"]


def test_the_opened_atomic_write_is_the_same_writer(tmp_path):
    target = tmp_path / "new" / "scores.csv"
    with atomic_write(target) as file:
        file.write("é,1\n")
        assert not target.exists() and Path(file.name).suffix == ".csv"
    assert target.read_bytes() == "é,1\n".encode()
    with pytest.raises(ValueError, match="boom"), atomic_write(target, "wb") as file:
        file.write(b"half")
        raise ValueError("boom")
    assert target.read_text(encoding="utf-8") == "é,1\n"
    assert [p.name for p in target.parent.iterdir()] == ["scores.csv"]
    with pytest.raises(ValueError, match="mode must be 'w' or 'wb'"), atomic_write(target, "a"):
        pass


def test_an_interrupted_forecast_save_keeps_the_saved_forecast(tmp_path, monkeypatch):
    store = ForecastStore(tmp_path)
    store.save("k", forecast(0.25))

    def dies_halfway(path, **arrays):
        Path(path).write_bytes(b"PK\x03\x04 half")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", dies_halfway)
    with pytest.raises(KeyboardInterrupt):
        store.save("k", forecast(0.75))
    monkeypatch.undo()
    np.testing.assert_array_equal(store.load("k").success, forecast(0.25).success)
    assert len(list(tmp_path.iterdir())) == 1


# ---------------------------------------------------------------- trials.jsonl


def test_a_log_cut_inside_a_multibyte_character_drops_the_line_with_a_warning(tmp_path):
    path = tmp_path / "trials.jsonl"
    whole = json.dumps({"key": "a", "status": "ok"}) + "\n"
    cut = json.dumps({"key": "b", "note": "caf\u00e9"}, ensure_ascii=False).encode()[:-4]
    path.write_bytes(whole.encode() + cut)
    with pytest.warns(TruncatedLineWarning, match=":2: dropped a cut last line"):
        assert TrialLog(path).repair()
    assert path.read_text() == whole


def test_binary_junk_and_non_record_lines_in_the_log_are_skipped_and_counted(tmp_path):
    path = tmp_path / "trials.jsonl"
    path.write_bytes(
        b'{"key": "a", "status": "ok"}\n\x00\xff\xfe junk\n[1, 2]\n{"no_key": 1}\n'
        b'{"key": "b", "status": "ok"}\n'
    )
    log = TrialLog(path)
    assert [r["key"] for r in log.records()] == ["a", "b"]
    assert log.skipped_lines == 3


# ---------------------------------------------------------------- forecast files


def test_a_forecast_file_holding_a_pickle_is_not_loaded_and_runs_nothing(tmp_path):
    store = ForecastStore(tmp_path)
    path = store.save("k", forecast())
    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return open, (str(marker), "w")

    with np.load(path) as saved:
        arrays = dict(saved)
    arrays["success"] = np.array([Payload()], dtype=object)
    np.savez(path, **arrays)  # an object array: np.save pickles it
    assert store.load("k") is None
    assert not marker.exists()


def test_a_truncated_or_renamed_forecast_file_is_computed_again(tmp_path):
    store = ForecastStore(tmp_path)
    path = store.save("k", forecast())
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    assert store.load("k") is None
    other = store.save("other", forecast())
    other.replace(store.path("k"))  # a file of another key at k's place
    assert store.load("k") is None


def test_a_forecast_file_with_a_member_missing_is_computed_again(tmp_path):
    store = ForecastStore(tmp_path)
    path = store.save("k", forecast())
    with np.load(path) as saved:
        arrays = {name: saved[name] for name in saved.files if name != "duration"}
    np.savez(path, **arrays)
    assert store.load("k") is None
    with zipfile.ZipFile(path, "w") as archive:  # a zip, but no npy members at all
        archive.writestr("readme.txt", "hello")
    assert store.load("k") is None


# ---------------------------------------------------------------- data files


@pytest.mark.parametrize(
    ("content", "line", "problem"),
    [
        (b"1 0\n2 \x00\n", 2, "is not a number"),
        (b"1 0\n2 1e400\n", 2, "'1e400' is not a finite number"),
        (b"1 0\n2 -inf\n", 2, "'-inf' is not a finite number"),
        (b"\xff\xfe1\x000\x00\n", 1, "expected a line of 2 field(s)"),
        (b"\n1 0\n", 1, "found a blank line"),
        (b"1 0\n2 1 # note\n", 2, "found 4"),
    ],
)
def test_hostile_data_lines_name_file_and_line(tmp_path, content, line, problem):
    path = tmp_path / "door.txt"
    path.write_bytes(content)
    with pytest.raises(DataFormatError) as info:
        read_table(path, ("time", "value"))
    assert str(info.value).startswith(f"{path}:{line}: ") and problem in str(info.value)


def test_a_directory_in_place_of_a_data_file_is_named(tmp_path):
    with pytest.raises(DataNotFoundError, match="is a directory, expected a file"):
        read_table(tmp_path, ("time", "value"))


def test_the_fingerprint_sees_a_file_replaced_by_one_of_the_same_size(tmp_path):
    (tmp_path / "a.txt").write_text("1 0\n")
    before = fingerprint(tmp_path)
    (tmp_path / "a.txt").write_text("1 1\n")
    os.utime(tmp_path / "a.txt", ns=(1, 1))
    assert fingerprint(tmp_path) != before


# ---------------------------------------------------------------- sizes


def test_a_grid_too_large_is_refused_before_anything_is_allocated():
    with pytest.raises(ValueError, match=f"over the cap of {MAX_BINS} bins"):
        TimeGrid.covering(0.0, 3.0e7, 1e-9)  # a year of nanosecond bins
    with pytest.raises(ValueError, match="over the cap"):
        TimeGrid.covering(0.0, 1e308, 1e-300)  # the count overflows to inf
    with pytest.raises(ValueError, match="over the cap"):
        TimeGrid(0.0, 60.0, 10**6 * 10080)  # a million weeks of minutes
    assert TimeGrid(0.0, 60.0, MAX_BINS).count == MAX_BINS


# ---------------------------------------------------------------- downloads


class EndlessBody(http.server.BaseHTTPRequestHandler):
    """Streams up to 64 MB of zeros without a Content-Length, counting what it sent."""

    sent = 0

    def do_GET(self):
        self.send_response(200)
        self.end_headers()
        chunk = b"\0" * 65536
        try:
            for _ in range(1024):
                self.wfile.write(chunk)
                type(self).sent += len(chunk)
        except (BrokenPipeError, ConnectionResetError):
            pass

    def log_message(self, *args):
        pass


def test_a_dataset_folder_that_is_a_symlink_out_of_the_cache_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "cache").mkdir()
    (tmp_path / "cache" / "toy").symlink_to(elsewhere, target_is_directory=True)
    source = tmp_path / "mirror" / "toy" / "a.txt"
    source.parent.mkdir(parents=True)
    source.write_text("1 0\n")
    files = (DatasetFile("a.txt", 4, sha256_of(source)),)
    registry = {"toy": Dataset("toy", files, None, "")}
    with pytest.raises(ValueError, match="leads out of the cache"):
        fetch(
            "toy",
            tmp_path / "cache",
            (tmp_path / "mirror").as_uri(),
            progress=False,
            registry=registry,
        )
    assert list(elsewhere.iterdir()) == []


def test_a_log_line_nested_too_deep_is_skipped_not_a_crash(tmp_path):
    path = tmp_path / "trials.jsonl"
    deep = '{"key": "x", "a": ' + "[" * 100_000 + "]" * 100_000 + "}\n"
    path.write_text('{"key": "a", "status": "ok"}\n' + deep)
    log = TrialLog(path)
    assert [r["key"] for r in log.records()] == ["a"] and log.skipped_lines == 1


def test_a_symlink_loop_in_the_data_folder_does_not_hang_the_fingerprint(tmp_path):
    (tmp_path / "a.txt").write_text("1 0\n")
    (tmp_path / "loop").symlink_to(tmp_path, target_is_directory=True)
    assert len(fingerprint(tmp_path)) == 16


def test_a_huge_bad_line_is_shown_cut_in_the_message(tmp_path):
    path = tmp_path / "door.txt"
    path.write_bytes(b"1 0\n" + b"9" * 5_000_000 + b"x 1\n")
    with pytest.raises(DataFormatError) as info:
        read_table(path, ("time", "value"))
    assert str(info.value).startswith(f"{path}:2: ") and len(str(info.value)) < 300


class GzipBomb(http.server.BaseHTTPRequestHandler):
    """A 64 MB body of zeros sent gzip-compressed (about 64 KB on the wire)."""

    body = gzip.compress(b"\0" * (64 << 20), compresslevel=9)

    def do_GET(self):
        self.send_response(200)
        self.send_header("Content-Encoding", "gzip")
        self.send_header("Content-Length", str(len(self.body)))
        self.end_headers()
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            self.wfile.write(self.body)

    def log_message(self, *args):
        pass


@pytest.mark.parametrize("handler", [EndlessBody, GzipBomb], ids=["endless body", "gzip bomb"])
def test_a_server_sending_too_much_is_stopped_at_the_registered_size(
    tmp_path, monkeypatch, handler
):
    for var in ("http_proxy", "HTTP_PROXY", "all_proxy", "ALL_PROXY"):
        monkeypatch.delenv(var, raising=False)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True).start()
    try:
        files = (DatasetFile("five.txt", 5, "0" * 64),)
        registry = {"toy": Dataset("toy", files, None, "a 5-byte file")}
        with pytest.raises(DownloadError, match="exceeds the registered size of 5 bytes"):
            fetch(
                "toy",
                tmp_path / "cache",
                f"http://127.0.0.1:{server.server_address[1]}",
                progress=False,
                registry=registry,
            )
    finally:
        server.shutdown()
        server.server_close()
    leftovers = [p for p in (tmp_path / "cache" / "toy").rglob("*") if p.is_file()]
    assert leftovers == []


def test_two_concurrent_fetches_of_one_dataset_both_end_with_the_right_files(tmp_path):
    contents = {f"f{k}.bin": os.urandom(200_000) for k in range(4)}
    for name, data in contents.items():
        (tmp_path / "mirror" / "toy").mkdir(parents=True, exist_ok=True)
        (tmp_path / "mirror" / "toy" / name).write_bytes(data)
    files = tuple(
        DatasetFile(name, len(data), sha256_of(tmp_path / "mirror" / "toy" / name))
        for name, data in contents.items()
    )
    registry = {"toy": Dataset("toy", files, None, "")}
    errors: list[BaseException] = []

    def one_fetch() -> None:
        try:
            fetch(
                "toy", tmp_path / "cache", (tmp_path / "mirror").as_uri(), False, registry=registry
            )
        except BaseException as error:  # reported by the assertion below
            errors.append(error)

    threads = [threading.Thread(target=one_fetch) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=60)
    assert errors == []
    folder = tmp_path / "cache" / "toy"
    assert sorted(p.name for p in folder.iterdir()) == sorted(contents)
    assert all((folder / name).read_bytes() == data for name, data in contents.items())
