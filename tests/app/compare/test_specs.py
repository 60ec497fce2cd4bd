"""Model specs from the command line, labels, and trial keys."""

from __future__ import annotations

import json

import pytest

from chronoenv.app.compare.command import BACKENDS, TASKS
from chronoenv.app.compare.specs import TrialSpec, WorldSpec, parse_model, spec_label
from chronoenv.app.compare.sweep import BACKENDS as SWEEP_BACKENDS
from chronoenv.app.compare.task_envs import TASK_NAMES


def test_model_specs_from_text():
    assert parse_model("fremen") == {"name": "fremen"}
    assert parse_model(" HyT_EM ") == {"name": "hyt-em"}
    assert parse_model("static") == {"name": "static"}
    assert parse_model("none") == {"name": "static"}  # the earlier spelling
    assert parse_model("hyt-em:n_components=3:max_periods=2") == {
        "name": "hyt-em",
        "n_components": 3,
        "max_periods": 2,
    }
    assert parse_model("fremen:periods=None") == {"name": "fremen", "periods": None}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("prophet", "unknown model"),
        ("fremen:order", "key=value"),
        ("fremen:order=three", "literal"),
        ("oracle:x=1", "takes no parameters"),
        ("fremen:bogus=1", "has no parameter 'bogus'"),
        ("fremen:order=-1", "'order' parameter"),
        ("hist:bins='24'", "'bins' parameter"),
        ("", "non-empty"),
    ],
)
def test_bad_model_specs_are_named(text, message):
    with pytest.raises(ValueError, match=message):
        parse_model(text)


def test_labels():
    assert spec_label({"name": "static"}) == "static"
    assert spec_label({"name": "oracle"}) == "oracle"
    assert spec_label({"name": "hist", "bins": 12}) == "hist(bins=12)"
    assert spec_label({"name": "hyt-em", "n_components": 3, "max_periods": 2}) == (
        "hyt-em(max_periods=2,n_components=3)"
    )


def spec(data_dir=None, **changes) -> TrialSpec:
    fields = {
        "world": WorldSpec("witham", {}, data_dir),
        "task": "nav",
        "model": {"name": "fremen", "order": 3},
        "planner": "expected",
        "seed": 2,
        "episodes": 5,
        "options": {"start_hours": [8.0, 18.0]},
    }
    fields.update(changes)
    return TrialSpec(**fields)


def test_a_spec_survives_json_and_its_key_ignores_the_data_directory():
    original = spec("/data/here")
    again = TrialSpec.from_dict(json.loads(json.dumps(original.as_dict())))
    assert again == original
    assert spec("/data/here").key == spec("/elsewhere").key == spec(None).key
    assert spec().key != spec(seed=3).key
    assert spec().key != spec(model={"name": "fremen", "order": 2}).key
    assert json.loads(spec().key)["world"] == {"name": "witham", "options": {}}


def test_the_command_line_names_the_registered_tasks_and_backends():
    assert TASKS == TASK_NAMES
    assert BACKENDS == SWEEP_BACKENDS
