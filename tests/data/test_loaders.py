"""The recorded-data loaders: small files written here with known contents, the errors a
malformed or missing file raises, and facts of the shared recordings from their README."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_values import WITHAM_PLACES

from chronoenv.data import (
    DataFormatError,
    DataNotFoundError,
    Series,
    data_dir,
    data_root,
    load_brayford,
    load_edge_logs,
    load_minute_presence,
    load_pedestrians,
    load_split,
)

REPO = Path(__file__).resolve().parents[2]


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def write_split(folder: Path, train: str, tests: dict[int, tuple[str, str]]) -> Path:
    write(folder / "training_data.txt", train)
    for index, (times, data) in tests.items():
        write(folder / f"test_times_{index}.txt", times)
        write(folder / f"test_data_{index}.txt", data)
    return folder


# ---------------------------------------------------------------- data_dir


def test_data_dir_returns_a_given_directory(tmp_path):
    assert data_dir(tmp_path) == tmp_path
    assert data_dir(str(tmp_path)) == tmp_path


def test_data_dir_names_a_missing_given_path(tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(DataNotFoundError, match="nowhere") as info:
        data_dir(missing)
    assert isinstance(info.value, FileNotFoundError)
    assert str(missing) in str(info.value)


def test_data_dir_reads_the_environment_variable(tmp_path, monkeypatch):
    monkeypatch.setenv("CHRONOENV_DATA", str(tmp_path))
    assert data_dir() == tmp_path


def test_data_root_is_where_data_dir_looks_even_when_missing(tmp_path, monkeypatch):
    missing = tmp_path / "unset_data"
    monkeypatch.setenv("CHRONOENV_DATA", str(missing))
    assert data_root() == missing
    assert data_root(tmp_path) == tmp_path == data_dir(tmp_path)
    monkeypatch.delenv("CHRONOENV_DATA")
    assert data_root() == REPO.parent / "shared" / "datasets"


def test_data_dir_names_a_missing_environment_directory(tmp_path, monkeypatch):
    missing = tmp_path / "unset_data"
    monkeypatch.setenv("CHRONOENV_DATA", str(missing))
    with pytest.raises(DataNotFoundError) as info:
        data_dir()
    assert str(missing) in str(info.value)
    assert "CHRONOENV_DATA" in str(info.value)


def test_data_dir_without_path_or_variable_names_the_checkout_default(monkeypatch):
    monkeypatch.delenv("CHRONOENV_DATA", raising=False)
    default = REPO.parent / "shared" / "datasets"
    if default.is_dir():
        assert data_dir() == default
    else:
        with pytest.raises(DataNotFoundError, match="CHRONOENV_DATA is not set"):
            data_dir()


# ---------------------------------------------------------------- splits


def test_load_split_reads_train_and_tests(tmp_path):
    folder = write_split(
        tmp_path / "my_door",
        "1000 0\n1060 1\n1120 1\n",
        {0: ("2000\n2060\n", "1\n0\n"), 1: ("3000\n", "0.25\n")},
    )
    split = load_split(folder)
    assert split.name == "my_door"
    assert len(split.train) == 3
    np.testing.assert_array_equal(split.train.times, [1000.0, 1060.0, 1120.0])
    np.testing.assert_array_equal(split.train.values, [0.0, 1.0, 1.0])
    assert split.train.times.dtype == np.float64
    assert split.test_names == ["test_0", "test_1"]
    np.testing.assert_array_equal(split.tests[0].times, [2000.0, 2060.0])
    np.testing.assert_array_equal(split.tests[0].values, [1.0, 0.0])
    np.testing.assert_array_equal(split.tests[1].values, [0.25])


@pytest.mark.parametrize("indices", [(0, 1, 2), tuple(range(11)), (2, 10, 9)])
def test_load_split_discovers_test_files_in_numeric_order(tmp_path, indices):
    tests = {i: (f"{1000 * i}\n{1000 * i + 60}\n", f"{i}\n{i}\n") for i in indices}
    split = load_split(write_split(tmp_path / "s", "0 1\n", tests))
    assert split.test_names == [f"test_{i}" for i in sorted(indices)]
    assert [test.values[0] for test in split.tests] == [float(i) for i in sorted(indices)]
    assert [test.times[1] for test in split.tests] == [1000.0 * i + 60 for i in sorted(indices)]


def test_load_split_without_test_files_has_no_tests(tmp_path):
    split = load_split(write_split(tmp_path / "s", "5 1\n", {}))
    assert split.tests == [] and split.test_names == []


def test_load_split_accepts_tabs_crlf_and_trailing_blank_lines(tmp_path):
    folder = write_split(tmp_path / "s", "10\t1\r\n  20   0  \r\n\n\n   \n", {})
    split = load_split(folder)
    np.testing.assert_array_equal(split.train.times, [10.0, 20.0])
    np.testing.assert_array_equal(split.train.values, [1.0, 0.0])


def test_load_split_missing_directory(tmp_path):
    with pytest.raises(DataNotFoundError, match="does not exist") as info:
        load_split(tmp_path / "absent")
    assert str(tmp_path / "absent") in str(info.value)


def test_load_split_missing_training_file(tmp_path):
    (tmp_path / "s").mkdir()
    with pytest.raises(DataNotFoundError) as info:
        load_split(tmp_path / "s")
    assert str(tmp_path / "s" / "training_data.txt") in str(info.value)


@pytest.mark.parametrize(
    ("present", "absent"),
    [("test_times_3.txt", "test_data_3.txt"), ("test_data_4.txt", "test_times_4.txt")],
)
def test_load_split_test_file_without_its_pair_names_both(tmp_path, present, absent):
    folder = write_split(tmp_path / "s", "0 1\n", {0: ("1\n", "1\n")})
    write(folder / present, "5\n")
    with pytest.raises(DataNotFoundError) as info:
        load_split(folder)
    assert str(folder / present) in str(info.value)
    assert str(folder / absent) in str(info.value)


def test_load_split_test_files_of_different_lengths_name_both(tmp_path):
    folder = write_split(tmp_path / "s", "0 1\n", {2: ("1\n2\n3\n", "1\n0\n")})
    with pytest.raises(DataFormatError) as info:
        load_split(folder)
    message = str(info.value)
    assert message.startswith(f"{folder / 'test_times_2.txt'}: has 3 rows")
    assert f"{folder / 'test_data_2.txt'} has 2" in message


def test_load_split_rejects_a_test_file_name_without_an_integer(tmp_path):
    folder = write_split(tmp_path / "s", "0 1\n", {0: ("1\n", "1\n")})
    write(folder / "test_times_final.txt", "1\n")
    with pytest.raises(DataFormatError, match=r"test_times_<integer>\.txt"):
        load_split(folder)


def test_load_split_rejects_two_files_with_one_number(tmp_path):
    folder = write_split(tmp_path / "s", "0 1\n", {1: ("1\n", "1\n")})
    write(folder / "test_times_01.txt", "1\n")
    with pytest.raises(DataFormatError, match="same number 1"):
        load_split(folder)


@pytest.mark.parametrize(
    ("text", "line", "problem"),
    [
        ("1 0\n2\n3 1\n", 2, "expected a line of 2 field(s) (time value), found 1: '2'"),
        ("1 0\n2 1\n3 1 7\n", 3, "found 3: '3 1 7'"),
        ("1 0\n2 abc\n", 2, "'abc' is not a number"),
        ("1 0\n2 1\n3 nan\n", 3, "'nan' is not a finite number"),
        ("1 0\ninf 1\n", 2, "'inf' is not a finite number"),
        ("1 0\n\n3 1\n", 2, "found a blank line"),
    ],
)
def test_malformed_line_names_file_and_line(tmp_path, text, line, problem):
    folder = write_split(tmp_path / "s", text, {})
    path = folder / "training_data.txt"
    with pytest.raises(DataFormatError) as info:
        load_split(folder)
    message = str(info.value)
    assert message.startswith(f"{path}:{line}: ")
    assert problem in message
    assert info.value.line == line and info.value.path == path


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
separator = st.sampled_from([" ", "\t", "  ", " \t "])


@settings(max_examples=40, deadline=None)
@given(
    rows=st.lists(st.tuples(finite, finite), min_size=1, max_size=30),
    sep=separator,
    newline=st.sampled_from(["\n", "\r\n"]),
    trailing=st.sampled_from(["", "\n", "\n \n\n"]),
)
def test_split_training_round_trips_any_finite_numbers(
    tmp_path_factory, rows, sep, newline, trailing
):
    folder = tmp_path_factory.mktemp("split")
    text = newline.join(f"{sep}{t!r}{sep}{v!r}" for t, v in rows) + newline + trailing
    write(folder / "training_data.txt", text)
    train = load_split(folder).train
    np.testing.assert_array_equal(train.times, [t for t, _ in rows])
    np.testing.assert_array_equal(train.values, [v for _, v in rows])


def test_format_error_survives_pickling(tmp_path):
    folder = write_split(tmp_path / "s", "1 x\n", {})
    with pytest.raises(DataFormatError) as info:
        load_split(folder)
    copy = pickle.loads(pickle.dumps(info.value))
    assert str(copy) == str(info.value) and copy.line == 1


def test_empty_training_file_is_an_error(tmp_path):
    folder = write_split(tmp_path / "s", "\n\n", {})
    with pytest.raises(DataFormatError, match="holds no rows"):
        load_split(folder)


def test_series_rejects_mismatched_or_non_finite_arrays():
    with pytest.raises(ValueError, match="shapes"):
        Series(np.arange(3.0), np.arange(2.0))
    with pytest.raises(ValueError, match="values holds a non-finite value"):
        Series(np.arange(2.0), [1.0, np.nan])


# ---------------------------------------------------------------- pedestrians

PEDESTRIAN_TEXT = "100 200\n-1 5\n0 3\n110 0.5 1.25\n150 -1 3\n199 4.75 0\n"


def test_load_pedestrians_reads_header_and_detections(tmp_path):
    path = write(tmp_path / "peds" / "two_days.txt", PEDESTRIAN_TEXT)
    for argument in (path, path.parent, str(path.parent)):
        detections = load_pedestrians(argument)
        assert len(detections) == 3
        np.testing.assert_array_equal(detections.times, [110.0, 150.0, 199.0])
        np.testing.assert_array_equal(detections.positions, [[0.5, 1.25], [-1, 3], [4.75, 0]])
        assert detections.time_range == (100.0, 200.0)
        assert detections.x_range == (-1.0, 5.0)
        assert detections.y_range == (0.0, 3.0)


def test_load_pedestrians_header_only_is_no_detections(tmp_path):
    detections = load_pedestrians(write(tmp_path / "p.txt", "1 2\n3 4\n5 6\n"))
    assert detections.times.shape == (0,) and detections.positions.shape == (0, 2)


def test_load_pedestrians_malformed_header_line(tmp_path):
    path = write(tmp_path / "p.txt", "100 200\n-1\n0 3\n110 0 1\n")
    with pytest.raises(DataFormatError) as info:
        load_pedestrians(path)
    assert str(info.value).startswith(f"{path}:2: expected a header line of 2 field(s)")


def test_load_pedestrians_inverted_range(tmp_path):
    path = write(tmp_path / "p.txt", "100 200\n-1 5\n3 0\n")
    with pytest.raises(DataFormatError, match=r":3: y_min 3 exceeds y_max 0"):
        load_pedestrians(path)


def test_load_pedestrians_detection_outside_the_header_range(tmp_path):
    path = write(tmp_path / "p.txt", "100 200\n-1 5\n0 3\n110 0 1\n120 6 1\n")
    with pytest.raises(DataFormatError) as info:
        load_pedestrians(path)
    assert str(info.value) == f"{path}:5: x 6 lies outside the header's range [-1, 5]"


def test_load_pedestrians_short_file(tmp_path):
    path = write(tmp_path / "p.txt", "100 200\n")
    with pytest.raises(DataFormatError, match=r":2: .* found the end of the file"):
        load_pedestrians(path)


def test_load_pedestrians_missing_file(tmp_path):
    with pytest.raises(DataNotFoundError) as info:
        load_pedestrians(tmp_path)
    assert str(tmp_path / "two_days.txt") in str(info.value)


# ---------------------------------------------------------------- per-minute presence


def write_minute_log(folder: Path, *, activity: bool = True) -> Path:
    write(folder / "location.names", "Hall\nKitchen  \n  Office\n")
    write(folder / "location.min", "1\n1\n3\n2\n")
    if activity:
        write(folder / "activity.names", "None\nCooking \n")
        write(folder / "activity.min", "0\n1\n1\n0\n")
    return folder


def test_load_minute_presence_reads_places_and_activities(tmp_path):
    presence = load_minute_presence(write_minute_log(tmp_path / "home"), origin=1000.0)
    assert presence.places == ["Hall", "Kitchen", "Office"]
    np.testing.assert_array_equal(presence.times, [1000.0, 1060.0, 1120.0, 1180.0])
    assert presence.step == 60.0
    np.testing.assert_array_equal(presence.location, [0, 0, 2, 1])
    expected = [[1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 1, 0]]
    np.testing.assert_array_equal(presence.presence, np.array(expected, dtype=bool))
    assert presence.presence.dtype == bool
    assert presence.activities == ["None", "Cooking"]
    np.testing.assert_array_equal(presence.activity, [0, 1, 1, 0])


def test_load_minute_presence_without_activity(tmp_path):
    presence = load_minute_presence(write_minute_log(tmp_path / "home", activity=False))
    assert presence.activities is None and presence.activity is None
    np.testing.assert_array_equal(presence.times, [0.0, 60.0, 120.0, 180.0])


def test_load_minute_presence_with_zero_based_location_ids(tmp_path):
    folder = write_minute_log(tmp_path / "home", activity=False)
    write(folder / "location.min", "0\n2\n")
    presence = load_minute_presence(folder, first_location_id=0)
    np.testing.assert_array_equal(presence.location, [0, 2])
    assert presence.presence[1].tolist() == [False, False, True]


def test_load_minute_presence_id_without_a_name(tmp_path):
    folder = write_minute_log(tmp_path / "home")
    write(folder / "location.min", "1\n2\n4\n")
    with pytest.raises(DataFormatError) as info:
        load_minute_presence(folder)
    message = str(info.value)
    assert message.startswith(f"{folder / 'location.min'}:3: location id 4 has no name in")
    assert str(folder / "location.names") in message and "(ids 1..3)" in message


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        # id 0 is not a name by default
        ("location.min", "0\n", r"location.min:1: location id 0 has no name"),
        ("activity.min", "0\n1\n0.5\n0\n", r"activity.min:3: activity id 0.5 is not an integer"),
        (
            "location.names",
            "Hall\nKitchen\nHall\n",
            r"location.names:3: name 'Hall' repeats line 1",
        ),
    ],
)
def test_load_minute_presence_names_the_bad_line(tmp_path, name, text, message):
    folder = write_minute_log(tmp_path / "home")
    write(folder / name, text)
    with pytest.raises(DataFormatError, match=message):
        load_minute_presence(folder)


def test_load_minute_presence_activity_of_another_length(tmp_path):
    folder = write_minute_log(tmp_path / "home")
    write(folder / "activity.min", "0\n1\n")
    with pytest.raises(DataFormatError) as info:
        load_minute_presence(folder)
    assert str(info.value).startswith(f"{folder / 'activity.min'}: has 2 rows but")
    assert str(folder / "location.min") in str(info.value)


def test_load_minute_presence_activity_without_names(tmp_path):
    folder = write_minute_log(tmp_path / "home")
    (folder / "activity.names").unlink()
    with pytest.raises(DataNotFoundError) as info:
        load_minute_presence(folder)
    assert str(folder / "activity.names") in str(info.value)


def test_load_minute_presence_checks_its_arguments(tmp_path):
    folder = write_minute_log(tmp_path / "home")
    with pytest.raises(ValueError, match="origin"):
        load_minute_presence(folder, origin=float("nan"))
    with pytest.raises(TypeError, match="first_location_id"):
        load_minute_presence(folder, first_location_id=1.0)


def test_load_minute_presence_missing_directory(tmp_path):
    with pytest.raises(DataNotFoundError, match="absent"):
        load_minute_presence(tmp_path / "absent")


# ---------------------------------------------------------------- brayford presence


def test_load_brayford_reads_places_in_numeric_order(tmp_path):
    folder = tmp_path / "office"
    write(folder / "presence_10.txt", "1\n1\n0\n")
    write(folder / "presence_2.txt", "0\n1\n0\n")
    presence = load_brayford(folder, origin=500.0)
    assert presence.places == ["presence_2", "presence_10"]
    np.testing.assert_array_equal(presence.times, [500.0, 1100.0, 1700.0])
    expected = np.array([[0, 1], [1, 1], [0, 0]], dtype=bool)
    np.testing.assert_array_equal(presence.presence, expected)
    assert presence.step == 600.0
    assert presence.location is None and presence.activity is None and presence.activities is None


def test_load_brayford_files_of_different_lengths(tmp_path):
    folder = tmp_path / "office"
    write(folder / "presence_0.txt", "1\n0\n")
    write(folder / "presence_1.txt", "1\n0\n1\n")
    with pytest.raises(DataFormatError) as info:
        load_brayford(folder)
    assert str(info.value).startswith(f"{folder / 'presence_1.txt'}: has 3 rows but")


def test_load_brayford_flag_other_than_0_or_1(tmp_path):
    folder = tmp_path / "office"
    path = write(folder / "presence_0.txt", "1\n0\n2\n")
    with pytest.raises(DataFormatError) as info:
        load_brayford(folder)
    assert str(info.value) == f"{path}:3: 2 is not 0 or 1"


def test_load_brayford_without_files(tmp_path):
    with pytest.raises(DataNotFoundError, match=r"presence_<i>\.txt"):
        load_brayford(tmp_path)


# ---------------------------------------------------------------- edge logs


def write_edges(folder: Path) -> Path:
    write(folder / "Lab_Hall.data", "300 5.5 1\n100 7.25 0\n200 6 1\n")
    write(folder / "Hall_Lab.data", "")
    write(folder / "Hall_Kitchen.data", "50 12 1\n")
    write(folder / "path_0.txt", "Lab_Hall.data\nHall_Kitchen.data\n")
    write(folder / "path1.txt", "Hall_Lab.data\n\n")
    return folder


def test_load_edge_logs_reads_attempts_sorted_by_time(tmp_path):
    logs = load_edge_logs(write_edges(tmp_path / "map"))
    assert logs.edges == [("Hall", "Kitchen"), ("Hall", "Lab"), ("Lab", "Hall")]
    assert logs.nodes == ["Hall", "Kitchen", "Lab"]
    lab_hall = logs.attempts[("Lab", "Hall")]
    np.testing.assert_array_equal(lab_hall.times, [100.0, 200.0, 300.0])
    np.testing.assert_array_equal(lab_hall.durations, [7.25, 6.0, 5.5])
    np.testing.assert_array_equal(lab_hall.success, [False, True, True])
    assert lab_hall.success.dtype == bool and len(lab_hall) == 3


def test_load_edge_logs_keeps_an_edge_without_attempts(tmp_path):
    empty = load_edge_logs(write_edges(tmp_path / "map")).attempts[("Hall", "Lab")]
    assert len(empty) == 0
    assert empty.times.shape == empty.durations.shape == empty.success.shape == (0,)
    assert empty.success.dtype == bool


def test_load_edge_logs_reads_routes(tmp_path):
    logs = load_edge_logs(write_edges(tmp_path / "map"))
    assert logs.routes == {
        "path1": [("Hall", "Lab")],
        "path_0": [("Lab", "Hall"), ("Hall", "Kitchen")],
    }


@pytest.mark.parametrize("name", ["Way_Point_Hall.data", "Hall.data", "_Hall.data"])
def test_load_edge_logs_rejects_an_ambiguous_file_name(tmp_path, name):
    folder = write_edges(tmp_path / "map")
    path = write(folder / name, "1 2 1\n")
    with pytest.raises(DataFormatError, match="exactly one underscore") as info:
        load_edge_logs(folder)
    assert str(info.value).startswith(f"{path}:")


@pytest.mark.parametrize(
    ("row", "problem"),
    [("7 -1.5 1", "duration -1.5 s is negative"), ("7 2 3", "success flag 3 is not 0 or 1")],
)
def test_load_edge_logs_rejects_bad_values(tmp_path, row, problem):
    folder = write_edges(tmp_path / "map")
    path = write(folder / "Hall_Kitchen.data", f"1 2 1\n{row}\n")
    with pytest.raises(DataFormatError) as info:
        load_edge_logs(folder)
    assert str(info.value) == f"{path}:2: {problem}"


def test_load_edge_logs_route_naming_no_edge_file(tmp_path):
    folder = write_edges(tmp_path / "map")
    path = write(folder / "path_9.txt", "Lab_Hall.data\nLab_Roof.data\n")
    with pytest.raises(DataFormatError) as info:
        load_edge_logs(folder)
    assert str(info.value).startswith(f"{path}:2: 'Lab_Roof.data' is not an edge file")


def test_load_edge_logs_without_edge_files(tmp_path):
    with pytest.raises(DataNotFoundError, match=r"no <From>_<To>\.data files"):
        load_edge_logs(tmp_path)


# ---------------------------------------------------------------- the shared recordings


def test_shared_greg_door(datasets):
    split = load_split(datasets / "greg_door_2016_min")
    assert split.name == "greg_door_2016_min"
    assert len(split.train) == 96_480
    assert round(float(split.train.values.mean()), 3) == 0.118
    assert split.test_names == [f"test_{i}" for i in range(7)]
    assert [len(test) for test in split.tests] == [96_480] + [10_081] * 6
    # The test weeks start on Mondays 2016-03-21 .. 04-25 00:00 UTC.
    assert [test.times[0] for test in split.tests[1:]] == [
        1458518400 + 604800 * k for k in range(6)
    ]


def test_shared_witham_velocity(datasets):
    split = load_split(datasets / "witham_velocity")
    assert len(split.train) == 800
    assert [len(test) for test in split.tests] == [800, 101, 87]


def test_shared_tom_door_has_relative_times(datasets):
    split = load_split(datasets / "tom_door_2013_min")
    assert len(split.train) == 7 * 1440
    assert len(split.tests) == 4
    assert split.tests[0].times[0] == 0.0


def test_shared_edges(datasets):
    logs = load_edge_logs(datasets / "witham_wharf_edges")
    assert len(logs.edges) == 62
    assert sum(len(attempts) for attempts in logs.attempts.values()) == 30_625
    # README: "~20 nodes"; the distinct names in the file names are 18.
    assert len(logs.nodes) == 18
    assert ("LabDoor1", "LabDoor2") in logs.attempts and ("WayPoint3", "Kitchen") in logs.attempts
    assert len(logs.attempts[("WayPoint2", "Printer")]) == 0
    assert all(np.all(np.diff(a.times) >= 0) for a in logs.attempts.values())
    assert logs.routes["path_2"] == [("LabDoor1", "LabDoor2"), ("Ramp1", "Ramp2")]
    assert sorted(logs.routes["path0"]) == logs.edges


def test_shared_pedestrians(datasets):
    detections = load_pedestrians(datasets / "lincoln_pedestrians")
    assert len(detections) == 87_749
    assert detections.time_range == (1496793600.0, 1496966400.0)
    assert detections.x_range == (-8.0, 12.0) and detections.y_range == (-3.0, 17.0)


def test_shared_aruba(datasets):
    presence = load_minute_presence(datasets / "activity_aruba")
    assert presence.presence.shape == (120_960, 10)
    assert presence.times[-1] == 60.0 * (120_960 - 1)
    assert np.all(presence.presence.sum(axis=1) == 1)
    assert presence.places[0] == "Master_Bedroom" and "Bed_to_Toilet" in presence.activities
    # Sleeping happens in the master bedroom: the 1-based location ids are right.
    sleeping = presence.activity == presence.activities.index("Sleeping")
    in_bedroom = presence.location == presence.places.index("Master_Bedroom")
    assert np.mean(in_bedroom[sleeping]) > 0.95


def test_shared_witham_activity(datasets):
    presence = load_minute_presence(datasets / "activity_witham")
    assert presence.presence.shape == (14 * 1440, 8)
    assert presence.places == WITHAM_PLACES
    # Location "Outside" and activity "Outside" are the same minutes.
    outside = presence.presence[:, presence.places.index("Outside")]
    np.testing.assert_array_equal(
        outside, presence.activity == presence.activities.index("Outside")
    )


def test_shared_brayford(datasets):
    presence = load_brayford(datasets / "brayford_presence")
    assert presence.places == [f"presence_{i}" for i in range(8)]
    assert presence.presence.shape == (1008, 8)
    assert presence.times[-1] == 600.0 * 1007
