"""The world registry and the per-world cache."""

from __future__ import annotations

import pytest

from chronoenv.data.synthetic import synthetic_world
from chronoenv.data.worlds import (
    WORLD_NAMES,
    WORLDS,
    derived,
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
