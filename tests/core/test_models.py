"""The predictor registry: names and dicts to estimators, and their cache keys."""

from __future__ import annotations

import numpy as np
import pytest

from chronoenv.core.models import PREDICTOR_NAMES, make_predictor, predictor_key
from predictors import FreMEn, Hist, HyperTimeEM, Mean


def test_names_with_parameters_make_the_estimators():
    model = make_predictor("fremen", order=3)
    assert isinstance(model, FreMEn) and model.order == 3
    assert isinstance(make_predictor("mean"), Mean)
    assert make_predictor({"name": "hist", "bins": 12}).bins == 12
    assert make_predictor({"name": "hist", "bins": 12}, bins=4).bins == 4
    hyt = make_predictor("HyT_EM", n_components=3)
    assert isinstance(hyt, HyperTimeEM) and hyt.n_components == 3
    assert type(make_predictor("hyt-km")).__name__ == "HyperTimeKM"


def test_static_and_oracle_are_what_build_forecast_takes():
    assert make_predictor(None) is None
    assert make_predictor("static") is None
    assert make_predictor("none") is None  # the earlier spelling
    assert make_predictor({"name": "None"}) is None
    assert make_predictor("oracle") == "oracle"
    assert set(PREDICTOR_NAMES) == {
        "static",
        "oracle",
        "mean",
        "hist",
        "week-hist",
        "fremen",
        "hyt-em",
        "hyt-km",
    }


def test_an_estimator_is_cloned():
    given = Hist(bins=6)
    made = make_predictor(given)
    assert isinstance(made, Hist) and made is not given and made.bins == 6


@pytest.mark.parametrize(
    ("spec", "params", "message"),
    [
        ("prophet", {}, "unknown predictor"),
        ("fremen", {"k": 2}, "no parameter 'k'"),
        ("none", {"order": 2}, "takes no parameters"),
        ("oracle", {"order": 2}, "takes no parameters"),
        ({"order": 2}, {}, "needs the key 'name'"),
        ({"name": 3}, {}, "must be a string"),
        (Hist(), {"bins": 3}, "estimator object"),
        (42, {}, "predictor must be"),
    ],
)
def test_bad_specs_raise(spec, params, message):
    with pytest.raises(ValueError, match=message):
        make_predictor(spec, **params)


def test_keys_are_equal_for_equal_predictors_only():
    assert predictor_key("fremen", order=2) == predictor_key({"name": "FreMEn"})  # default 2
    assert predictor_key("fremen", order=2) != predictor_key("fremen", order=3)
    assert predictor_key("fremen") != predictor_key("hist")
    assert predictor_key(Hist(bins=6)) == predictor_key("hist", bins=6)
    assert predictor_key(None) == predictor_key("none") == predictor_key("static") == "static"
    periods = np.array([86400.0, 604800.0])
    key = predictor_key("fremen", periods=periods)
    assert key == predictor_key("fremen", periods=periods.copy())
    assert key != predictor_key("fremen", periods=periods[::-1].copy())
    assert len({key, predictor_key("oracle")}) == 2  # hashable
