"""A FIFO or a device in place of a file a reader opens: every data loader, the model
loader and the agent loader fail at once with the project's error naming the file (a FIFO
would hang a read for ever; /dev/zero would never end one), and a file over a loader's cap
is refused before it is read."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
from guards import no_hang

import predictors
from chronoenv.data import _parse
from chronoenv.data.edges import load_edge_logs
from chronoenv.data.errors import DataFormatError
from chronoenv.data.pedestrians import load_pedestrians
from chronoenv.data.presence import load_brayford, load_minute_presence
from chronoenv.data.series import load_split
from predictors import ModelFileError

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX named pipes")

SPECIALS = ("FIFO", "character device")


def special_file(path: Path, kind: str) -> None:
    """Put a FIFO, or a link to /dev/zero (a character device), at `path`."""
    path.unlink(missing_ok=True)
    if kind == "FIFO":
        os.mkfifo(path)
    else:
        path.symlink_to("/dev/zero")


def split_folder(folder: Path) -> None:
    (folder / "training_data.txt").write_text("0 1\n60 0\n")
    (folder / "test_times_0.txt").write_text("120\n")
    (folder / "test_data_0.txt").write_text("1\n")


def edge_folder(folder: Path) -> None:
    (folder / "A_B.data").write_text("0 10 1\n60 12 1\n")
    (folder / "path1.txt").write_text("A_B.data\n")


def minute_folder(folder: Path) -> None:
    (folder / "location.names").write_text("kitchen\noffice\n")
    (folder / "location.min").write_text("1\n2\n")


def brayford_folder(folder: Path) -> None:
    (folder / "presence_0.txt").write_text("0\n1\n")


def pedestrians_folder(folder: Path) -> None:
    (folder / "two_days.txt").write_text("0 1\n0 1\n0 1\n0.5 0.5 0.5\n")


# (what the folder holds, the loader, the file put in place of one of its files)
READERS: dict[str, tuple[Callable[[Path], None], Callable[[Path], object], str]] = {
    "series training": (split_folder, load_split, "training_data.txt"),
    "series test times": (split_folder, load_split, "test_times_0.txt"),
    "series test values": (split_folder, load_split, "test_data_0.txt"),
    "edge log": (edge_folder, load_edge_logs, "A_B.data"),
    "edge route": (edge_folder, load_edge_logs, "path1.txt"),
    "minute names": (minute_folder, load_minute_presence, "location.names"),
    "minute ids": (minute_folder, load_minute_presence, "location.min"),
    "brayford": (brayford_folder, load_brayford, "presence_0.txt"),
    "pedestrians": (pedestrians_folder, load_pedestrians, "two_days.txt"),
}


@pytest.mark.parametrize("reader", READERS)
def test_the_well_formed_folders_load(tmp_path, reader):
    write, load, _ = READERS[reader]
    write(tmp_path)
    assert load(tmp_path) is not None  # the refusals below are of the special file alone


@pytest.mark.parametrize("kind", SPECIALS)
@pytest.mark.parametrize("reader", READERS)
def test_a_special_file_in_a_recorded_folder_is_a_data_format_error(tmp_path, reader, kind):
    write, load, name = READERS[reader]
    write(tmp_path)
    special_file(tmp_path / name, kind)
    with no_hang(), pytest.raises(DataFormatError, match=kind) as caught:
        load(tmp_path)
    assert caught.value.path == tmp_path / name
    assert str(caught.value).startswith(f"{tmp_path / name}: is a {kind}, not a regular file")


def test_a_recorded_file_over_the_cap_is_refused_before_it_is_read(tmp_path, monkeypatch):
    split_folder(tmp_path)
    size = (tmp_path / "training_data.txt").stat().st_size
    monkeypatch.setattr(_parse, "MAX_RECORDED_FILE_BYTES", size - 1)
    with pytest.raises(DataFormatError, match=f"is {size} bytes, over the {size - 1} allowed"):
        load_split(tmp_path)


@pytest.mark.parametrize("kind", SPECIALS)
def test_a_special_file_in_place_of_a_saved_model_is_a_model_file_error(tmp_path, kind):
    path = tmp_path / "model.npz"
    special_file(path, kind)
    with (
        no_hang(),
        pytest.raises(ModelFileError, match=f"is a {kind}, not a regular file") as caught,
    ):
        predictors.load(path)
    assert caught.value.path == path


@pytest.mark.parametrize("kind", SPECIALS)
@pytest.mark.parametrize("member", ["agent.json", "agent.zip"])
def test_a_special_file_in_place_of_an_agent_file_is_a_value_error_naming_it(
    tmp_path, member, kind
):
    pytest.importorskip("stable_baselines3")
    from planners.rl import load_agent
    from planners.rl.record import read_record
    from planners.rl.train import policy_weights

    path = tmp_path / member
    special_file(path, kind)
    read = read_record if member == "agent.json" else policy_weights
    with no_hang(), pytest.raises(ValueError, match=f"{path} is a {kind}, not a regular file"):
        read(path)
    if member == "agent.json":  # the first file load_agent reads
        with no_hang(), pytest.raises(ValueError, match=f"{path} is a {kind}"):
            load_agent(tmp_path)


@pytest.mark.parametrize("kind", SPECIALS)
def test_a_special_file_in_place_of_summary_csv_is_a_value_error_naming_it(tmp_path, kind):
    from chronoenv.app.compare.summary import read_csv

    path = tmp_path / "summary.csv"
    special_file(path, kind)
    with no_hang(), pytest.raises(ValueError, match=f"{path} is a {kind}, not a regular file"):
        read_csv(path)


def test_a_fifo_in_the_data_of_a_command_is_one_line_and_status_2(tmp_path, capsys):
    from chronoenv.app.cli import main

    folder = tmp_path / "data" / "greg_door_2016_min"
    folder.mkdir(parents=True)
    split_folder(folder)
    special_file(folder / "training_data.txt", "FIFO")
    argv = ["reproduce", "door", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "out")]
    with no_hang():
        assert main([*argv, "--models", "mean", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert f"{folder / 'training_data.txt'}: is a FIFO, not a regular file" in err
