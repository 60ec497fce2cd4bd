"""Saved predictors: atomic saves, and one clear error for every damaged or hostile file."""

from __future__ import annotations

import io
import json
import os
import pickle
import struct
import tracemalloc
import zipfile
import zlib

import numpy as np
import pytest
from fast_models import fast_models, model_id
from sklearn.base import clone

import predictors
from predictors import FreMEn, Hist, HyperTimeEM, Mean, ModelFileError
from predictors.base import MAX_CONTENT_BYTES

MODELS = fast_models()
IDS = [model_id(m) for m in MODELS]


def door_like(n=2000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(1.45e9, 1.45e9 + 14 * 86400, n))
    return t, (rng.random(n) < 0.3 + 0.25 * np.cos(2 * np.pi * t / 86400)).astype(float)


@pytest.fixture
def saved_hist(tmp_path):
    t, y = door_like()
    return Hist(bins=24).fit(t, y).save(tmp_path / "hist.npz")


def contents(path):
    """(header dict, {name: array}) of a saved model, read back with numpy."""
    with np.load(path) as data:
        arrays = {key: data[key] for key in data.files}
    return json.loads(arrays.pop("__header__").tobytes()), arrays


def write(path, header, arrays):
    """A file laid out as `save` lays it out, with this header and these arrays."""
    blob = header if isinstance(header, bytes) else json.dumps(header).encode()
    np.savez(path, __header__=np.frombuffer(blob, dtype=np.uint8), **arrays)
    return path


def edited(saved, tmp_path, change_header=None, change_arrays=None):
    header, arrays = contents(saved)
    if change_header:
        change_header(header)
    if change_arrays:
        change_arrays(arrays)
    return write(tmp_path / "edited.npz", header, arrays)


def refused(path, match=""):
    with pytest.raises(ModelFileError, match=rf"{path.name}.*{match}"):
        predictors.load(path)


# -- saving


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_an_interrupted_overwrite_keeps_the_previous_model(model, tmp_path, monkeypatch):
    t, y = door_like()
    old = clone(model).fit(t, y)
    path = old.save(tmp_path / "model.npz")
    before = path.read_bytes()

    def cut_short(file, *args, **kwargs):
        file.write(b"PK\x03\x04 half a model")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", cut_short)
    with pytest.raises(KeyboardInterrupt):
        clone(model).fit(t, 1.0 - y).save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.npz"]  # no partial left
    np.testing.assert_array_equal(predictors.load(path).predict(t[:50]), old.predict(t[:50]))


def test_a_save_replaces_the_file_whole(tmp_path):
    t, y = door_like()
    path = Mean().fit(t, y).save(tmp_path / "mean")
    assert path.name == "mean.npz"
    Mean().fit(t, 1.0 - y).save(path)
    assert predictors.load(path).mean_ == pytest.approx(1.0 - y.mean())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mean.npz"]


# -- damaged, edited and foreign files: ModelFileError naming the file, nothing else


@pytest.mark.parametrize("fraction", [0.05, 0.3, 0.5, 0.7, 0.95, 0.999])
def test_truncated_files_are_refused(saved_hist, tmp_path, fraction):
    data = saved_hist.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[: int(len(data) * fraction)])
    refused(cut)


def test_a_flipped_byte_in_an_array_fails_its_checksum(saved_hist, tmp_path):
    data = bytearray(saved_hist.read_bytes())
    data[data.index(b"NUMPY") + 200] ^= 0xFF
    flipped = tmp_path / "flipped.npz"
    flipped.write_bytes(bytes(data))
    refused(flipped, "CRC")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda h: h.pop("params"), "lacks 'params'"),  # was KeyError
        (lambda h: h.pop("class"), "lacks 'class'"),
        (lambda h: h.update(params={"bins": 24, "colour": "red"}), r"no parameters \['colour'\]"),
        (lambda h: h.update(params={"bins": -3}), "'bins' parameter of Hist"),
        (lambda h: h.update(params=[24]), "'params' is not a mapping"),  # was TypeError
        (lambda h: h.update(scalars="none"), "'scalars' is not a mapping"),
        (lambda h: h.update({"class": "os.system"}), "unknown model class 'os.system'"),
        (lambda h: h.update({"class": ["Hist"]}), "unknown model class"),
        (lambda h: h.update(version=99), "format version 99"),
        (lambda h: h.update(format="pickle"), "does not declare the format"),
        (
            lambda h: h["scalars"].pop("value_type_"),
            r"lacks the fitted attributes \['value_type_'\]",
        ),
        (lambda h: h["scalars"].update(value_type_="banana"), "value_type_ is 'banana'"),
        (lambda h: h["scalars"].update(n_positions_=3), "n_positions_ is 3"),
        (lambda h: h["scalars"].update(n_positions_=[0]), "n_positions_ holds list"),
    ],
    ids=[
        "no-params",
        "no-class",
        "unknown-param",
        "invalid-param",
        "params-list",
        "scalars-text",
        "foreign-class",
        "class-list",
        "future-version",
        "other-format",
        "missing-attribute",
        "bad-value-type",
        "positions-on-time-only",
        "list-scalar",
    ],
)
def test_edited_headers_are_refused(saved_hist, tmp_path, change, message):
    refused(edited(saved_hist, tmp_path, change_header=change), message)


@pytest.mark.parametrize(
    ("header", "message"),
    [
        (b"\xff\xfe not utf-8", "corrupt"),
        (b"{'format': 'single quotes'}", "corrupt"),
        (b"[" * 100_000 + b"]" * 100_000, "corrupt: RecursionError"),  # was RecursionError
        (b"[1, 2, 3]", "does not declare the format"),
        (b"null", "does not declare the format"),
    ],
    ids=["not-utf8", "not-json", "deeply-nested", "a-list", "null"],
)
def test_unreadable_headers_are_refused(tmp_path, header, message):
    refused(write(tmp_path / "header.npz", header, {}), message)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a.update(bin_means_=np.full(3, 0.5)), "differ in shape"),
        (lambda a: a.update(counts_=np.ones((24, 1), int)), "differ in shape"),
        (lambda a: a.update(bin_means_=np.full(24, np.nan)), "bin_means_ holds non-finite values"),
        (
            lambda a: a.update(bin_means_=np.array(["open"] * 24)),
            "bin_means_ holds <U4 values, not float64",
        ),
        (lambda a: a.pop("counts_"), r"lacks the fitted attributes \['counts_'\]"),
    ],
    ids=["wrong-length", "wrong-rank", "nan", "text", "missing-array"],
)
def test_edited_arrays_are_refused(saved_hist, tmp_path, change, message):
    refused(edited(saved_hist, tmp_path, change_arrays=change), message)


def test_a_text_scalar_where_a_number_belongs_is_refused(tmp_path):
    t, y = door_like()
    saved = FreMEn(order=2).fit(t, y).save(tmp_path / "fremen.npz")
    path = edited(saved, tmp_path, change_header=lambda h: h["scalars"].update(mean_="0.4"))
    refused(path, "cannot predict")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a.update(phases_=np.zeros(5)), "differ in shape"),
        (lambda a: a.update(sums_=np.zeros((3, 2), complex)), r"sums_ has shape \(3, 2\)"),
        (lambda a: a.update(periods_=np.zeros((2, 2))), "cannot predict|differ in shape"),
    ],
    ids=["phases", "sums", "periods-2d"],
)
def test_edited_fremen_arrays_are_refused(tmp_path, change, message):
    saved = FreMEn(order=2).fit(*door_like()).save(tmp_path / "fremen.npz")
    refused(edited(saved, tmp_path, change_arrays=change), message)


def test_a_spatial_model_declaring_absurd_positions_is_refused(tmp_path):
    t, y = door_like(300)
    X = np.column_stack([t, np.random.default_rng(0).uniform(0, 5, t.size)])
    saved = HyperTimeEM(max_periods=1).fit(X, y).save(tmp_path / "em.npz")
    assert predictors.load(saved).n_features_in_ == 2
    path = edited(saved, tmp_path, lambda h: h["scalars"].update(n_positions_=10**9))
    refused(path, r"n_positions_ is 1000000000, not in \[0, 1024\]")


class _Payload:
    """Unpickling this creates a file: proof that a load executed the file's content."""

    target = ""

    def __reduce__(self):
        return (open, (self.target, "w"))


def test_pickled_objects_are_never_unpickled(tmp_path):
    marker = tmp_path / "executed"
    _Payload.target = str(marker)
    path = tmp_path / "pickle.npz"
    header, arrays = contents(Mean().fit(*door_like(200)).save(tmp_path / "mean.npz"))
    arrays["mean_"] = np.array([_Payload()], dtype=object)
    np.savez(
        path,
        allow_pickle=True,
        __header__=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8),
        **arrays,
    )
    refused(path, "Object arrays cannot be loaded")
    pickled = tmp_path / "plain_pickle.npz"
    pickled.write_bytes(pickle.dumps(_Payload()))
    refused(pickled, "not a zip file")
    assert not marker.exists()


def _with_compression_method(data: bytes, method: int) -> bytes:
    """The archive with every member's compression method field set to `method`."""
    out = bytearray(data)
    for signature, offset in ((b"PK\x03\x04", 8), (b"PK\x01\x02", 10)):
        start = out.find(signature)
        while start != -1:
            out[start + offset : start + offset + 2] = struct.pack("<H", method)
            start = out.find(signature, start + 4)
    return bytes(out)


def test_an_unknown_compression_method_is_refused(saved_hist, tmp_path):
    odd = tmp_path / "odd.npz"
    odd.write_bytes(_with_compression_method(saved_hist.read_bytes(), 99))
    refused(odd, "NotImplementedError")  # was NotImplementedError


def test_members_that_are_not_arrays_are_refused(saved_hist, tmp_path):
    extra = tmp_path / "extra.npz"
    extra.write_bytes(saved_hist.read_bytes())
    with zipfile.ZipFile(extra, "a") as archive:
        archive.writestr("run.sh", "rm -rf /")
    refused(extra, "unexpected member 'run.sh'")


def test_structured_arrays_are_refused(tmp_path):
    header, arrays = contents(Mean().fit(*door_like(200)).save(tmp_path / "mean.npz"))
    arrays["sum_"] = np.zeros(2, dtype=[("a", "f8"), ("b", "i4")])
    refused(
        write(tmp_path / "structured.npz", header, arrays), r"sum_ holds .* values, not float64"
    )


def _zip_bomb(path, unpacked_bytes, declared_bytes=None):
    """An .npz whose one member is a valid deflate stream of `unpacked_bytes` zeros, its
    size declared as `declared_bytes` (default: the truth).

    A full flush resets the compressor, so one compressed MiB repeated is the stream of
    many: the archive is written without compressing them all.
    """
    mib = 2**20
    compressor = zlib.compressobj(9, zlib.DEFLATED, -15)
    block = compressor.compress(bytes(mib)) + compressor.flush(zlib.Z_FULL_FLUSH)
    count = unpacked_bytes // mib
    declared = count * mib if declared_bytes is None else declared_bytes
    stream = block * count + compressor.flush()
    crc = 0
    for _ in range(count):
        crc = zlib.crc32(bytes(mib), crc)
    name = b"__header__.npy"
    local = struct.pack(
        "<4sHHHHHIIIHH", b"PK\x03\x04", 20, 0, 8, 0, 0, crc, len(stream), declared, len(name), 0
    )
    central = struct.pack(
        "<4sHHHHHHIIIHHHHHII",
        b"PK\x01\x02",
        20,
        20,
        0,
        8,
        0,
        0,
        crc,
        len(stream),
        declared,
        len(name),
        0,
        0,
        0,
        0,
        0,
        0,
    )
    directory = central + name
    offset = len(local) + len(name) + len(stream)
    end = struct.pack("<4sHHHHIIH", b"PK\x05\x06", 0, 0, 1, 1, len(directory), offset, 0)
    path.write_bytes(local + name + stream + directory + end)
    return path


def peak_memory_of_a_refused_load(path, match: str) -> int:
    """The peak of the memory Python allocated (bytes) while `predictors.load(path)` raised
    a ModelFileError matching `match`."""
    tracemalloc.start()
    try:
        with pytest.raises(ModelFileError, match=match):
            predictors.load(path)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_zip_bomb_is_refused_before_it_is_unpacked(tmp_path):
    bomb = _zip_bomb(tmp_path / "bomb.npz", 2**30)
    assert bomb.stat().st_size < 1.1 * 2**20  # ~1 MB unpacking to 1 GiB
    with zipfile.ZipFile(bomb) as archive:  # a well-formed archive
        assert archive.infolist()[0].file_size == 2**30
    peak = peak_memory_of_a_refused_load(bomb, r"bomb\.npz.*unpack to 1073741824 bytes.*64 MiB")
    assert peak < 4 * 2**20


def test_a_zip_bomb_that_understates_its_size_stops_at_the_stated_size(tmp_path):
    bomb = _zip_bomb(tmp_path / "liar.npz", 2**30, declared_bytes=2**20)
    peak = peak_memory_of_a_refused_load(bomb, r"liar\.npz.*BadZipFile")
    assert peak < 8 * 2**20  # the stated MiB, a few times over while it is unpacked


def test_a_file_beyond_the_cap_is_not_read_whole(tmp_path):
    big = tmp_path / "big.npz"
    with big.open("wb") as f:
        f.truncate(MAX_CONTENT_BYTES + 1)  # sparse: no disk used
    refused(big, "larger than the 64 MiB")


def test_a_directory_or_missing_path_is_not_found(tmp_path):
    for path in (tmp_path, tmp_path / "missing.npz"):
        with pytest.raises(FileNotFoundError, match=str(path)):
            predictors.load(path)


def test_refusals_are_value_errors_with_the_path(saved_hist, tmp_path):
    data = io.BytesIO(saved_hist.read_bytes()[:-30])
    cut = tmp_path / "cut end.npz"
    cut.write_bytes(data.getvalue())
    with pytest.raises(ValueError) as caught:
        predictors.load(str(cut))
    assert isinstance(caught.value, ModelFileError)
    assert caught.value.path == cut
    assert os.fspath(cut) in str(caught.value)
