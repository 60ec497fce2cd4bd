"""The world registry and the per-world cache."""

from __future__ import annotations

import os

import numpy as np
import pytest
from world_folders import TRAVERSALS_CSV, write_folder

from chronoenv.data import world_folder
from chronoenv.data.synthetic import synthetic_world
from chronoenv.data.world_folder import world_fingerprint
from chronoenv.data.world_write import synthetic_parts, write_world_folder
from chronoenv.data.worlds import (
    WORLD_NAMES,
    WORLDS,
    derived,
    folder_fingerprint,
    folder_of,
    forecast_for,
    resolve_world,
    with_synthetic_person,
)

SMALL = {"n_rooms": 2, "weeks": 2, "learn_weeks": 1}


def test_world_names_are_the_registered_builders():
    assert WORLD_NAMES[0] == "synthetic" and not WORLDS["synthetic"].recorded
    assert all(WORLDS[name].recorded for name in WORLD_NAMES[1:])


def test_named_worlds_are_built_once_per_name_and_options():
    world = resolve_world("synthetic", None, SMALL)
    assert resolve_world("synthetic", "/elsewhere", dict(SMALL)) is world  # no data read
    assert resolve_world("synthetic", None, {**SMALL, "seed": 1}) is not world
    assert resolve_world(world) is world


@pytest.mark.parametrize(
    ("spec", "options", "match"),
    [
        ("nowhere", None, "one of"),
        (3, None, "one of"),
        ("synthetic", {"rooms": 2}, "do not fit"),
    ],
)
def test_bad_world_specs_are_rejected(spec, options, match):
    with pytest.raises(ValueError, match=match):
        resolve_world(spec, None, options)


def test_options_with_a_world_object_are_rejected():
    with pytest.raises(ValueError, match="named world"):
        resolve_world(synthetic_world(**SMALL), None, {"seed": 1})


def test_derived_tables_are_built_once_per_world_and_key():
    world, calls = synthetic_world(**SMALL), []

    def build():
        calls.append(1)
        return len(calls)

    assert derived(world, "k", build) == 1 == derived(world, "k", build)
    assert derived(world, "other", build) == 2
    assert derived(synthetic_world(**SMALL), "k", build) == 3


def test_forecasts_and_the_synthetic_person_are_cached_per_world():
    world = resolve_world("synthetic", None, SMALL)
    forecast = forecast_for(world, "none", 900.0)
    assert forecast_for(world, {"name": "none"}, 900) is forecast
    assert forecast.grid.step == 900.0
    person = with_synthetic_person(world, 3)
    assert with_synthetic_person(world, 3) is person
    assert with_synthetic_person(world, 4) is not person
    assert person.graph is world.graph


def test_a_world_folder_is_built_once_per_content_and_refused_once_changed(tmp_path):
    folder = write_folder(tmp_path)
    world = resolve_world(str(folder))
    assert (world.name, world.nodes, world.timezone) == (
        "triangle",
        ["Lab 1", "main_hall", "Room.2"],
        "Europe/London",
    )
    assert folder_of(str(folder)) == folder.resolve() and folder_of("synthetic") is None
    read = world_fingerprint(folder)
    assert resolve_world(str(folder), None, {"fingerprint": read}) is world
    (folder / "traversals.csv").write_text(TRAVERSALS_CSV + "1704106800,Lab 1,main_hall,7,1\n")
    assert resolve_world(str(folder)) is not world  # new content, a new world
    with pytest.raises(ValueError, match="changed after this run read it"):
        resolve_world(str(folder), None, {"fingerprint": "0" * 64})


def test_editing_a_truth_file_changes_the_folder_fingerprint(tmp_path, monkeypatch):
    folder = write_world_folder(synthetic_parts(synthetic_world(**SMALL)), tmp_path / "w")
    read, original = [], world_folder._FolderFiles.read

    def recorded(self, name: str) -> bytes:
        read.append(name)
        return original(self, name)

    monkeypatch.setattr(world_folder._FolderFiles, "read", recorded)
    before = folder_fingerprint(folder)
    assert set(read) <= set(world_folder.FOLDER_FILES)  # the key covers every file read
    assert {"doors.csv", "truth/doors.npy", "truth/success_probability.npy"} <= set(read)
    table = folder / "truth" / "success_probability.npy"
    stat = table.stat()
    np.save(table, 1.0 - np.load(table), allow_pickle=False)
    os.utime(table, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))  # a later write's time
    after = folder_fingerprint(folder)
    assert after != before and after == world_fingerprint(folder)


def test_a_directory_without_world_toml_is_named_in_the_error(tmp_path):
    with pytest.raises(ValueError, match=r"without world\.toml"):
        resolve_world(str(tmp_path))
    with pytest.raises(ValueError, match="or a world folder"):
        resolve_world("no such world")
