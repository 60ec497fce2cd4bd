"""Malformed world folders: each gets one WorldFolderError naming file, line and column and
what was expected; accepted oddities (order, repeats) are warned; nothing is written."""

from __future__ import annotations

import re

import pytest
from world_folders import NODES_CSV, TRAVERSALS_CSV, write_folder

from chronoenv.data import (
    DataNotFoundError,
    WorldFolderError,
    WorldFolderWarning,
    load_world,
    read_world_folder,
)
from chronoenv.data.world_report import check_world

HEADER = "start,from,to,duration_s,success\n"


def error_of(tmp_path, **files) -> str:
    folder = write_folder(tmp_path, **files)
    with pytest.raises(WorldFolderError) as caught:
        load_world(folder)
    assert isinstance(caught.value, ValueError)
    return str(caught.value)


def where(name: str, line: int, column: int | None = None) -> str:
    return re.escape(f"{name}:{line}" + ("" if column is None else f":{column}") + ":")


@pytest.mark.parametrize(
    ("file", "content", "at", "message"),
    [
        ("nodes.csv", "node,x\nA,0\n", "1", "missing column 'y'"),
        ("edges.csv", "from,to,lenght_m\nLab 1,main_hall,3\n", "1:3", "unknown column 'lenght_m'"),
        (
            "edges.csv",
            "from,to\nLab1,main_hall\n",
            "2:1",
            "unknown node 'Lab1' .*did you mean 'Lab 1'",
        ),
        (
            "traversals.csv",
            HEADER + "1704096000,main hall,Room.2,5,1\n",
            "2:2",
            "unknown node 'main hall' .*did you mean 'main_hall'",
        ),
        ("nodes.csv", NODES_CSV + "main_hall,9,9\n", "5:1", "already on line 3"),
        ("nodes.csv", NODES_CSV + ",9,9\n", "5:1", "expected a node name"),
        (
            "edges.csv",
            "from,to\nLab 1,main_hall\nmain_hall,Room.2\nmain_hall,Lab 1\n",
            "4:2",
            "main_hall--Lab 1 is already on line 2",
        ),
        (
            "traversals.csv",
            HEADER + "1704096000,Lab 1,main_hall,abc,1\n",
            "2:4",
            "column 'duration_s': expected a finite number, got 'abc'",
        ),
        (
            "traversals.csv",
            HEADER + "1704096000,Lab 1,main_hall,nan,1\n",
            "2:4",
            "expected a finite number, got 'nan'",
        ),
        (
            "traversals.csv",
            HEADER + "1704096000,Lab 1,main_hall,-2,1\n",
            "2:4",
            "expected a number >= 0",
        ),
        (
            "traversals.csv",
            HEADER + "2024-01-01T08:00:00,Lab 1,main_hall,5,1\n",
            "2:1",
            "has no UTC offset",
        ),
        (
            "traversals.csv",
            HEADER + "yesterday,Lab 1,main_hall,5,1\n",
            "2:1",
            "expected unix seconds or an ISO 8601 time",
        ),
        (
            "traversals.csv",
            HEADER + "1704096000,Lab 1,main_hall,5,yes\n",
            "2:5",
            "expected 1/0 or true/false, got 'yes'",
        ),
        ("traversals.csv", HEADER + "1704096000,Lab 1,main_hall,5\n", "2", "expected 5 fields"),
        (
            "world.toml",
            'format = 1\nname = "x"\ntimezone = "Europe/Lundon"\n',
            "3:1",
            "'Europe/Lundon' is not an IANA time zone",
        ),
        ("world.toml", 'format = 2\nname = "x"\n', "1:1", "expected format = 1"),
        (
            "world.toml",
            'format = 1\nnmae = "x"\n',
            "2:1",
            "unknown key 'nmae'; valid: format, name",
        ),
        ("world.toml", 'format = 1\n[tasks]\nstart_node = "Lab"\n', "3:1", "unknown node 'Lab'"),
        (
            "people.csv",
            "time,node,count\n1704096000,Lab 1,2\n1704096000,Lab 1,3\n",
            "3:3",
            "has count 2 at this time on line 2",
        ),
        ("people.csv", "time,node,count\n1704096000,Lab 1,-1\n", "2:3", "expected a number >= 0"),
    ],
)
def test_each_malformed_file_gets_one_error_at_its_line_and_column(
    tmp_path, file, content, at, message
):
    text = error_of(tmp_path, **{file.replace(".", "_"): content})
    assert re.search(re.escape(f"{file}:{at}:") + ".*" + message, text), text
    assert "Traceback" not in text


def test_an_edge_the_map_lacks_in_the_log_is_named(tmp_path):
    edges = "from,to,oneway\nLab 1,main_hall,1\nmain_hall,Room.2,0\nRoom.2,Lab 1,0\n"
    text = error_of(
        tmp_path, edges_csv=edges, traversals_csv=HEADER + "1704096000,main_hall,Lab 1,5,1\n"
    )
    assert re.search(where("traversals.csv", 2, 3) + ".*no edge from 'main_hall' to 'Lab 1'", text)


def test_a_disconnected_map_names_its_components(tmp_path):
    nodes = NODES_CSV + "Shed,9,9\nYard,9,12\n"
    edges = "from,to\nLab 1,main_hall\nmain_hall,Room.2\nShed,Yard\n"
    text = error_of(tmp_path, nodes_csv=nodes, edges_csv=edges)
    assert "edges.csv: the map falls apart into 2 components" in text
    assert "{Lab 1, Room.2, main_hall}; {Shed, Yard}" in text


def test_an_empty_log_is_refused_by_load_world_and_reported_by_check(tmp_path):
    folder = write_folder(tmp_path, traversals_csv=HEADER)
    with pytest.raises(WorldFolderError, match=r"traversals.csv: has no attempts"):
        load_world(folder)
    assert "traversals.csv has no attempts yet" in check_world(folder).text()


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("nodes.csv", None, "nodes.csv: is missing"),
        ("world.toml", "format = = 1\n", "world.toml: is not valid TOML"),
        ("edges.csv", "", r"edges.csv:1: is empty: expected the header from,to"),
    ],
)
def test_missing_empty_or_unparsable_files_are_named(tmp_path, name, text, message):
    assert re.search(message, error_of(tmp_path, **{name.replace(".", "_"): text}))


def test_a_file_that_is_not_utf8_is_named(tmp_path):
    folder = write_folder(tmp_path)
    (folder / "nodes.csv").write_bytes(b"node,x,y\n\xff\xfe,0,0\n")
    with pytest.raises(WorldFolderError, match=r"nodes.csv: is not UTF-8 text"):
        load_world(folder)


def test_a_missing_folder_is_data_not_found(tmp_path):
    with pytest.raises(DataNotFoundError, match=r"world directory .* does not exist"):
        load_world(tmp_path / "nowhere")


def test_a_log_out_of_order_is_sorted_with_a_warning(tmp_path):
    rows = TRAVERSALS_CSV.splitlines(keepends=True)
    shuffled = rows[0] + "".join(reversed(rows[1:]))
    folder = write_folder(tmp_path, traversals_csv=shuffled)
    with pytest.warns(WorldFolderWarning, match="2 row\\(s\\) earlier than the row before"):
        world = load_world(folder)
    log = read_world_folder(folder).parts.traversals
    assert log.start.tolist() == [1704096000.0, 1704096000.0, 1704099600.0, 1704103200.0]
    # Equal times keep file order: the reversed file has main_hall -> Lab 1 first.
    assert log.origin[:2] == ("main_hall", "Lab 1")
    assert world.traversal.samples(0, *world.span)[0].tolist() == [1704096000.0]


def test_repeated_rows_are_kept_warned_and_counted(tmp_path):
    row = "1704096000,Lab 1,main_hall,6.5,1\n"
    folder = write_folder(tmp_path, traversals_csv=TRAVERSALS_CSV + row + row)
    with pytest.warns(WorldFolderWarning, match="2 row\\(s\\) repeat an earlier row exactly"):
        world = load_world(folder)
    assert world.traversal.samples(0, *world.span)[0].shape == (3,)


@pytest.mark.filterwarnings("ignore::chronoenv.data.WorldFolderWarning")
def test_reading_and_checking_write_nothing(tmp_path):
    folder = write_folder(
        tmp_path, people_csv="time,node,count\n1704096000,Lab 1,2\n1704099600,Lab 1,0\n"
    )
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.iterdir()}
    folder_mtime = folder.stat().st_mtime_ns
    load_world(folder)
    check_world(folder)
    after = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.iterdir()}
    assert after == before and folder.stat().st_mtime_ns == folder_mtime
    assert sorted(p.name for p in tmp_path.iterdir()) == ["world"]


def test_of_several_bad_cells_the_earliest_row_is_named_as_a_row_by_row_reading_would(tmp_path):
    rows = "1704096000,Lab 1,main_hall,5,maybe\n1704096000,Lab 1,main_hall,-1,1\n"
    text = error_of(tmp_path, traversals_csv=HEADER + rows)
    assert re.search(where("traversals.csv", 2, 5) + ".*got 'maybe'", text), text


def test_quoted_cells_and_blank_lines_keep_their_line_numbers(tmp_path):
    rows = '\n"1704096000","Lab 1",main_hall,5,1\n,,,,\n1704099600,"main_hall",Lab 1,x,1\n'
    text = error_of(tmp_path, traversals_csv=HEADER + rows)
    assert re.search(where("traversals.csv", 5, 4) + ".*got 'x'", text), text


@pytest.mark.parametrize(
    ("toml", "line", "message"),
    [
        ('format = 1\nsplit = "tomorrow"\n', 2, "expected unix seconds or an ISO 8601 time"),
        ("format = 1\nfailure_timeout_s = -3\n", 2, "must be a positive number"),
        ("format = 1\nfailure_timeout_s = 1" + "0" * 400 + "\n", 2, "must be a positive number"),
        ("format = 1\nnominal_speed_m_s = 1" + "0" * 400 + "\n", 2, "must be a positive number"),
        ('format = 1\n[truth]\ngenerator = "synthetic"\n', None, "[truth] needs"),
        ('format = 1\n[truth]\ngenrator = "x"\n', 3, "unknown key 'genrator'"),
    ],
)
def test_bad_split_timeout_and_truth_keys_are_named(tmp_path, toml, line, message):
    text = error_of(tmp_path, world_toml=toml)
    prefix = where("world.toml", line, 1) if line else re.escape("world.toml: ")
    assert re.search(prefix + ".*" + re.escape(message), text), text


def test_a_truth_array_of_the_wrong_shape_or_a_pickle_is_refused(tmp_path):
    import numpy as np

    toml = (
        'format = 1\n[truth]\ngenerator = "g"\ngenerator_version = 1\nclock_start = 0\n'
        "clock_step_s = 60\nduration_noise = 0.1\n"
    )
    folder = write_folder(tmp_path, world_toml=toml)
    (folder / "truth").mkdir()
    np.save(folder / "truth" / "success_probability.npy", np.ones((6, 10)))
    np.save(folder / "truth" / "mean_duration.npy", np.ones((5, 10)))
    with pytest.raises(WorldFolderError, match=r"mean_duration.npy: expected finite values"):
        load_world(folder)
    np.save(folder / "truth" / "mean_duration.npy", np.array([{}], dtype=object))
    with pytest.raises(WorldFolderError, match=r"mean_duration.npy: is not a .npy array"):
        load_world(folder)
