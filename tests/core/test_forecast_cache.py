"""Forecasts cached on disk: a second build reads the file, keys separate what differs,
files load without pickle, a broken file is rebuilt, "off" turns the cache off."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from chronoenv.core import forecast_cache
from chronoenv.core.forecast import build_forecast
from chronoenv.core.models import make_predictor
from chronoenv.core.timegrid import TimeGrid
from chronoenv.data.synthetic import synthetic_world
from chronoenv.utils import cache_root

WORLD = synthetic_world(n_rooms=3, weeks=2, learn_weeks=1)
GRID = TimeGrid.covering(*WORLD.act_span, 3600.0)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(cache_root.ENV_VAR, str(tmp_path))
    (tmp_path / "forecasts").mkdir()
    return tmp_path / "forecasts"


def refuse_to_build(*args, **kwargs):
    raise AssertionError("the forecast was built again instead of read from the cache")


def test_a_second_build_reads_the_same_tables_from_the_cache(cache, monkeypatch):
    first = forecast_cache.cached_forecast(WORLD, "hist", GRID)
    (file,) = cache.glob("*.npz")
    assert not list(cache.glob(".*"))  # written atomically: no temporary file is left
    monkeypatch.setattr(forecast_cache, "build_forecast", refuse_to_build)
    second = forecast_cache.cached_forecast(WORLD, "hist", GRID)
    reference = build_forecast(WORLD, make_predictor("hist"), GRID)
    for name in ("success", "duration", "people"):
        np.testing.assert_array_equal(getattr(second, name), getattr(reference, name))
        np.testing.assert_array_equal(getattr(first, name), getattr(reference, name))
    assert second.model == reference.model and second.grid == GRID
    with np.load(file, allow_pickle=False) as data:  # arrays and strings only
        assert set(data.files) == {"grid", "model", "success", "duration", "people"}


def test_keys_differ_by_model_parameters_grid_and_world_data(cache):
    keys = {
        forecast_cache.cache_key(WORLD, "hist", GRID),
        forecast_cache.cache_key(WORLD, {"name": "hist", "bins": 12}, GRID),
        forecast_cache.cache_key(WORLD, "hist", TimeGrid.covering(*WORLD.act_span, 900.0)),
        forecast_cache.cache_key(synthetic_world(n_rooms=3, weeks=2, learn_weeks=1, seed=1),
                                 "hist", GRID),
    }  # fmt: skip
    assert len(keys) == 4
    same_world = synthetic_world(n_rooms=3, weeks=2, learn_weeks=1)
    assert forecast_cache.cache_key(same_world, "hist", GRID) in keys


def test_a_broken_file_is_rebuilt_and_replaced(cache):
    path = cache / f"{forecast_cache.cache_key(WORLD, 'hist', GRID)}.npz"
    path.write_bytes(b"not an npz file")
    forecast = forecast_cache.cached_forecast(WORLD, "hist", GRID)
    assert forecast_cache.read_forecast(path, GRID) is not None
    np.testing.assert_array_equal(
        forecast_cache.read_forecast(path, GRID).success, forecast.success
    )


def test_off_static_and_oracle_forecasts_write_nothing(cache, monkeypatch):
    forecast_cache.cached_forecast(WORLD, "none", GRID)
    forecast_cache.cached_forecast(WORLD, "oracle", GRID)
    monkeypatch.setenv(cache_root.ENV_VAR, cache_root.OFF)
    assert forecast_cache.cache_directory() is None
    forecast_cache.cached_forecast(WORLD, "hist", GRID)
    assert not list(cache.iterdir())


def test_a_change_of_the_model_code_is_refitted_not_served_from_the_old_file(cache, monkeypatch):
    forecast_cache.cached_forecast(WORLD, "hist", GRID)
    old = forecast_cache.cache_key(WORLD, "hist", GRID)
    monkeypatch.setattr(forecast_cache, "code_fingerprint", lambda: "another version")
    assert forecast_cache.cache_key(WORLD, "hist", GRID) != old
    forecast_cache.cached_forecast(WORLD, "hist", GRID)
    assert len(list(cache.glob("*.npz"))) == 2  # built again under the new key


def test_the_world_fingerprint_hashes_the_map_then_each_sample_array_in_turn():
    """One SHA-256 update per piece, as the keys of files already cached were made."""
    digest = hashlib.sha256()
    digest.update(repr((WORLD.name, list(WORLD.nodes), list(WORLD.edges))).encode())
    digest.update(repr((WORLD.act_span, WORLD.split_time)).encode())
    digest.update(repr([WORLD.length(e) for e in range(len(WORLD.edges))]).encode())
    samples = [WORLD.edge_samples(e) for e in range(len(WORLD.edges))]
    samples += [WORLD.people_samples(n) for n in range(len(WORLD.nodes))]
    for arrays in samples:
        for array in arrays:
            digest.update(np.asarray(array, dtype=np.float64).tobytes())
    assert WORLD.has_people
    assert forecast_cache.world_fingerprint(WORLD) == digest.hexdigest()


def test_forecasts_and_downloads_share_the_cache_folder_without_mixing(tmp_path, monkeypatch):
    from chronoenv.data.fetch import default_cache_dir

    monkeypatch.setenv(cache_root.ENV_VAR, str(tmp_path))
    assert default_cache_dir() == tmp_path  # datasets in its dataset folders
    assert forecast_cache.cache_directory() == tmp_path / "forecasts"
    monkeypatch.delenv(cache_root.ENV_VAR)
    home_cache = cache_root.DEFAULT.expanduser()
    assert default_cache_dir() == home_cache
    assert forecast_cache.cache_directory() == home_cache / "forecasts"
