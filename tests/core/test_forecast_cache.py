"""Forecasts cached on disk: a second build reads the file, keys separate what differs,
files load without pickle, a broken file is rebuilt, "off" turns the cache off."""

from __future__ import annotations

import ast
import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from chronoenv.core import forecast_cache
from chronoenv.core.forecast import build_forecast
from chronoenv.core.models import make_predictor
from chronoenv.core.timegrid import TimeGrid
from chronoenv.data.recorded_worlds import replay_world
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


def test_the_world_fingerprint_hashes_the_map_then_the_sizes_and_samples_of_each_kind():
    """The byte scheme of the keys (a change of it misses every file cached before): the
    map, the span, the lengths with the nominal speed, then per kind of element (edges, then
    nodes) the size of each of its arrays as int64 and its arrays one after another as
    float64."""
    digest = hashlib.sha256()
    digest.update(repr((WORLD.name, list(WORLD.nodes), list(WORLD.edges))).encode())
    digest.update(repr((WORLD.act_span, WORLD.split_time)).encode())
    lengths = [WORLD.length(e) for e in range(len(WORLD.edges))]
    digest.update(repr((lengths, WORLD.nominal_speed, True)).encode())
    edges = [WORLD.edge_samples(e) for e in range(len(WORLD.edges))]
    nodes = [WORLD.people_samples(n) for n in range(len(WORLD.nodes))]
    for samples in (edges, nodes):
        for arrays in samples:
            for array in arrays:
                digest.update(len(array).to_bytes(8, sys.byteorder, signed=True))
        for arrays in samples:
            for array in arrays:
                digest.update(np.asarray(array, dtype=np.float64).tobytes())
    assert WORLD.has_people
    assert forecast_cache.world_fingerprint(WORLD) == digest.hexdigest()


def two_edge_world(first_edge_attempts: int, second_edge_attempts: int, nominal_speed=1.0):
    """A two-edge replay world whose learn part holds the given number of attempts per edge,
    each at t = 1 s taking 1 s and succeeding: every learn sample is 1.0."""
    graph = nx.DiGraph()
    graph.add_nodes_from([("a", {"pos": (0.0, 0.0)}), ("b", {"pos": (1.0, 0.0)})])
    graph.add_edge("a", "b", length=1.0)
    graph.add_edge("b", "a", length=1.0)

    def attempts(count: int, act_time: float):
        times = np.r_[np.ones(count), act_time]
        return times, np.ones(count + 1), np.ones(count + 1, dtype=bool)

    logs = [attempts(first_edge_attempts, 7200.0), attempts(second_edge_attempts, 7300.0)]
    return replay_world(graph, logs, split=3600.0, name="two edges", nominal_speed=nominal_speed)


def test_worlds_whose_samples_split_differently_between_edges_get_different_keys():
    two_then_one, one_then_two = two_edge_world(2, 1), two_edge_world(1, 2)
    for world in (two_then_one, one_then_two):  # the same nine 1.0 samples in all
        samples = np.concatenate([np.r_[a] for e in range(2) for a in world.edge_samples(e)])
        np.testing.assert_array_equal(samples, np.ones(9))
    grid = TimeGrid.covering(*two_then_one.act_span, 3600.0)
    assert forecast_cache.cache_key(two_then_one, "hist", grid) != forecast_cache.cache_key(
        one_then_two, "hist", grid
    )


def test_worlds_of_different_nominal_speeds_get_different_keys():
    """The nominal speed makes the duration prior of an edge without attempts."""
    slow, fast = two_edge_world(0, 1, nominal_speed=0.5), two_edge_world(0, 1, nominal_speed=2.0)
    grid = TimeGrid.covering(*slow.act_span, 3600.0)
    durations = [build_forecast(w, None, grid).duration[0, 0] for w in (slow, fast)]
    assert durations == [1.0 / 0.5, 1.0 / 2.0]  # length / speed
    assert forecast_cache.cache_key(slow, "hist", grid) != forecast_cache.cache_key(
        fast, "hist", grid
    )


def test_forecasts_and_downloads_share_the_cache_folder_without_mixing(tmp_path, monkeypatch):
    from chronoenv.data.fetch import default_cache_dir

    monkeypatch.setenv(cache_root.ENV_VAR, str(tmp_path))
    assert default_cache_dir() == tmp_path  # datasets in its dataset folders
    assert forecast_cache.cache_directory() == tmp_path / "forecasts"
    monkeypatch.delenv(cache_root.ENV_VAR)
    home_cache = cache_root.DEFAULT.expanduser()
    assert default_cache_dir() == home_cache
    assert forecast_cache.cache_directory() == home_cache / "forecasts"


# Modules the forecast path imports whose code does not make a forecast's numbers: reading
# and writing model files, limiting BLAS threads, and the world (its data, which the world
# fingerprint hashes, not its code).
NOT_NUMERIC = {"predictors.safe_files", "predictors._threads", "chronoenv.core.world"}


def imported_modules(module: str) -> set[str]:
    """The modules of `predictors` and `chronoenv.core` that `module`'s source imports (at
    any depth in it)."""
    tree = ast.parse(Path(importlib.util.find_spec(module).origin).read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found |= {f"{node.module}.{alias.name}" for alias in node.names}
    modules = set()
    for package in ("predictors", "chronoenv.core"):
        folder = Path(importlib.util.find_spec(package).origin).parent
        modules |= {f"{package}.{source.stem}" for source in folder.glob("*.py")}
    return found & modules


def test_the_code_fingerprint_covers_every_module_the_forecast_path_imports():
    from predictors import ESTIMATORS

    roots = {
        *("chronoenv.core.forecast", "chronoenv.core.models"),
        *(cls.__module__ for cls in ESTIMATORS),
    }
    reached, todo = set(), list(roots)
    while todo:
        module = todo.pop()
        if module not in reached:
            reached.add(module)
            todo += imported_modules(module) - NOT_NUMERIC
    assert reached == set(forecast_cache.FORECAST_MODULES)


def test_the_code_fingerprint_hashes_the_listed_sources_and_no_other():
    digest = hashlib.sha256()
    for name in forecast_cache.FORECAST_MODULES:
        source = Path(importlib.import_module(name).__file__)
        digest.update(source.name.encode() + source.read_bytes())
    assert forecast_cache.code_fingerprint() == digest.hexdigest()
    assert not {"predictors.evaluation", *NOT_NUMERIC} & set(forecast_cache.FORECAST_MODULES)
