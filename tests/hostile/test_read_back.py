"""Files read back are validated before use: model files (dtypes, allocations bounded from
the header, header integers, encrypted members), forecast caches (recomputed with a
warning) and trials.jsonl records (named file:line, their trials rerun)."""

from __future__ import annotations

import json
import time
import tracemalloc

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import predictors
from chronoenv.app.compare.specs import TrialSpec, WorldSpec
from chronoenv.app.compare.store import TRIALS_FILE, BadRecordWarning, ForecastStore, record_problem
from chronoenv.app.compare.sweep import run_sweep
from chronoenv.core import forecast_cache
from chronoenv.core.forecast import Forecast
from chronoenv.core.forecast_cache import CacheEntryWarning
from chronoenv.core.timegrid import TimeGrid
from chronoenv.data.synthetic import synthetic_world
from chronoenv.envs import vector_topo_nav
from chronoenv.envs.vector_topo_nav import MAX_NUM_ENVS
from chronoenv.utils import cache_root
from predictors import FreMEn, HyperTimeEM, ModelFileError
from predictors.base import MAX_WORK_PER_TIME
from tests.app.compare.test_sweep import CALLS, stub_trial

SMALL_NAV = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "none"}
HOURLY = 1.45e9 + 3600.0 * np.arange(24 * 14)
DOOR = (np.cos(2 * np.pi * HOURLY / 86400) > 0).astype(float)


def npz_of(path):
    with np.load(path) as data:
        return {key: data[key] for key in data.files}


def encrypted_flag(path):
    """Set the zip "encrypted" bit of every member of `path` (local and central headers),
    as a crafted archive would: the data stay readable, zipfile refuses them."""
    data = bytearray(path.read_bytes())
    for signature, offset in ((b"PK\x03\x04", 6), (b"PK\x01\x02", 8)):
        at = data.find(signature)
        while at >= 0:
            data[at + offset] |= 1
            at = data.find(signature, at + 4)
    path.write_bytes(bytes(data))
    return path


@pytest.fixture
def fremen_file(tmp_path):
    return FreMEn(order=2).fit(HOURLY, DOOR).save(tmp_path / "fremen.npz")


def rewritten(path, header_text=None, **arrays):
    """The saved model at `path` with arrays replaced (and the header text, if given)."""
    stored = npz_of(path)
    stored.update(arrays)
    if header_text is not None:
        stored["__header__"] = np.frombuffer(header_text.encode(), dtype=np.uint8)
    out = path.with_name("edited.npz")
    np.savez(out, **stored)
    return out


@pytest.mark.parametrize("name", ["periods_", "amplitudes_", "phases_", "candidate_periods_"])
def test_complex_arrays_in_a_model_file_are_refused(fremen_file, name):
    value = npz_of(fremen_file)[name].astype(np.complex128) + 1j
    with pytest.raises(ModelFileError, match=f"{name} holds complex128 values, not float64"):
        predictors.load(rewritten(fremen_file, **{name: value}))


def test_a_fremen_file_asking_for_gigabytes_is_refused_fast(fremen_file):
    components = 100_000  # 6.4 MB of arrays; predicting the probe would take ~2.4 GB
    header = json.loads(npz_of(fremen_file)["__header__"].tobytes())
    header["params"]["order"] = components
    periods = 3600.0 + np.arange(components, dtype=np.float64)
    crafted = rewritten(
        fremen_file,
        json.dumps(header),
        candidate_periods_=periods,
        sums_=np.zeros((components, 2), np.complex128),
        periods_=periods,
        amplitudes_=np.zeros(components),
        phases_=np.zeros(components),
    )
    assert crafted.stat().st_size < 8 * 2**20
    tracemalloc.start()
    start = time.perf_counter()
    with pytest.raises(ModelFileError, match=f"{components} floats.*above the {MAX_WORK_PER_TIME}"):
        predictors.load(crafted)
    seconds = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert seconds < 2.0 and peak < 200 * 2**20


def test_components_that_disagree_with_the_order_are_refused(fremen_file):
    three = np.array([86400.0, 43200.0, 604800.0])
    crafted = rewritten(fremen_file, periods_=three, amplitudes_=three, phases_=three)
    with pytest.raises(ModelFileError, match="3 components, but order is 2"):
        predictors.load(crafted)


@pytest.mark.parametrize("where", ["params", "scalars"])
def test_a_5000_digit_integer_in_a_header_is_a_model_file_error(fremen_file, where):
    header = json.loads(npz_of(fremen_file)["__header__"].tobytes())
    key = "order" if where == "params" else "n_samples_"
    text = json.dumps(header).replace(f'"{key}": {header[where][key]}', f'"{key}": {"9" * 5000}')
    with pytest.raises(ModelFileError, match="beyond int64"):
        predictors.load(rewritten(fremen_file, text))


def test_an_integer_beyond_int64_is_refused_and_one_within_it_loads(fremen_file):
    header = json.loads(npz_of(fremen_file)["__header__"].tobytes())
    header["scalars"]["n_samples_"] = 2**63
    with pytest.raises(ModelFileError, match="beyond int64"):
        predictors.load(rewritten(fremen_file, json.dumps(header)))
    header["scalars"]["n_samples_"] = 2**63 - 1
    assert predictors.load(rewritten(fremen_file, json.dumps(header))).n_samples_ == 2**63 - 1


def test_the_encrypted_flag_is_a_model_file_error(fremen_file):
    with pytest.raises(ModelFileError, match=r"fremen\.npz.*is encrypted"):
        predictors.load(encrypted_flag(fremen_file))


@pytest.mark.parametrize("periods", [[5e-324], [1e-9], [86400.0, 2e-6]])
def test_periods_below_the_time_resolution_are_refused_at_fit(periods):
    with pytest.raises(ValueError, match=r"^periods holds .* below the time resolution"):
        FreMEn(order=1, periods=periods).fit(HOURLY, DOOR)
    with pytest.raises(ValueError, match=r"^periods holds .* below the time resolution"):
        HyperTimeEM(periods=periods).fit(HOURLY, DOOR)


def test_a_period_of_a_few_resolution_steps_is_still_a_model():
    # float64 steps at 1.45e9 s are 2.4e-7 s: 16 of them (3.8e-6 s) is the shortest period
    shortest = 16 * np.spacing(HOURLY.max())
    model = FreMEn(order=1, periods=[shortest]).fit(HOURLY, DOOR)
    assert np.isfinite(model.predict(HOURLY)).all()
    with pytest.raises(ValueError, match="initial_periods holds"):
        HyperTimeEM(initial_periods=[shortest / 2]).fit(HOURLY, DOOR)


# Forecast caches: compare's store and the shared cache of chronoenv.core.forecast_cache.
GRID = TimeGrid(1.45e9, 3600.0, 24)
TABLES = np.full((3, 24), 0.5)


@pytest.fixture
def stored(tmp_path):
    store = ForecastStore(tmp_path)
    store.save("k", Forecast(GRID, TABLES, TABLES * 10, None, "hist"), "d")
    return store


def test_compare_recomputes_an_encrypted_cache_entry_with_a_warning(stored):
    encrypted_flag(stored.path("k", "d"))
    with pytest.warns(CacheEntryWarning, match=r"\.npz: not a valid forecast.*is encrypted"):
        assert stored.load("k", "d") is None


@pytest.mark.parametrize(
    "change, reason",
    [
        ({"success": TABLES.astype(np.complex128)}, "success holds complex128"),
        ({"duration": np.full((3, 24), "x")}, "duration holds <U1"),
        ({"success": np.full((3, 23), 0.5)}, r"shape \(elements, 24\)"),
        ({"grid": np.array([1.45e9, 3600.0, 24.5])}, "its grid is"),
        ({"grid": np.array([1.45e9, 3600.0, 1e300])}, "bins"),
        ({"model": np.arange(3)}, "not a name"),
        ({"has_people": np.array([1, 2])}, "has_people"),
    ],
)
def test_a_damaged_cache_entry_is_recomputed_with_a_warning(stored, change, reason):
    path = stored.path("k", "d")
    np.savez(path, **{**npz_of(path), **change})
    with pytest.warns(CacheEntryWarning, match=reason):
        assert stored.load("k", "d") is None


def test_an_intact_entry_loads_equal(stored):
    loaded = stored.load("k", "d")
    np.testing.assert_array_equal(loaded.duration, TABLES * 10)
    assert loaded.people is None and loaded.grid == GRID and loaded.model == "hist"


def test_a_cache_entry_of_another_world_size_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv(cache_root.ENV_VAR, str(tmp_path))
    world = synthetic_world(n_rooms=3, weeks=2, learn_weeks=1)
    grid = TimeGrid.covering(*world.act_span, 3600.0)
    built = forecast_cache.cached_forecast(world, "hist", grid)
    (path,) = (tmp_path / "forecasts").glob("*.npz")
    np.savez(
        path, **{**npz_of(path), "success": built.success[:-1], "duration": built.duration[:-1]}
    )
    with pytest.warns(CacheEntryWarning, match=f"success has {len(world.edges) - 1} rows"):
        again = forecast_cache.cached_forecast(world, "hist", grid)
    np.testing.assert_array_equal(again.success, built.success)
    encrypted_flag(path)
    with pytest.warns(CacheEntryWarning, match="is encrypted"):
        np.testing.assert_array_equal(
            forecast_cache.cached_forecast(world, "hist", grid).success, built.success
        )


# trials.jsonl: records with fields of the wrong type are named and their trials rerun.
SPEC = TrialSpec(WorldSpec(), "nav", {"name": "none"}, "static", 0, 2)


def sweep(out):
    CALLS.clear()
    return run_sweep([SPEC], out, n_jobs=1, progress=False, trial=stub_trial, log=print)


@pytest.mark.parametrize(
    "edit, named",
    [
        (lambda r: r.update(costs="10,10"), "costs must be a list of finite numbers"),
        (lambda r: r.update(costs=[10.0, None]), "costs must be a list of finite numbers"),
        (lambda r: r.update(done=[1, 1]), "done must be a list of true/false"),
        (lambda r: r.update(done=[True]), "2 costs but 1 done flags"),
        (lambda r: r.pop("prediction_error"), "has no prediction_error"),
        (lambda r: r.update(prediction_error={"mse": "low"}), "prediction_error must be"),
        (lambda r: r["spec"].update(seed="0"), "spec.seed must be an integer"),
        (lambda r: r["spec"].update(model="none"), "spec.model must be an object with a name"),
        (lambda r: r["spec"].update(seed=1), "its spec is not the trial its key names"),
        (lambda r: r.pop("spec"), "has no spec"),
        (lambda r: r.update(key=7), "key must be text"),
        (lambda r: r.update(data=0), "data must be text"),
        (lambda r: r.update(status="done"), "status 'done' is neither"),
        (lambda r: r.update(status="error"), "error is not an object"),
        (lambda r: r.update(status="error", error={"type": 1}), "error.type must be text"),
    ],
)
def test_a_record_of_wrong_field_types_is_named_and_its_trial_rerun(tmp_path, edit, named):
    assert sweep(tmp_path).ran == 1 and len(CALLS) == 1
    log = tmp_path / TRIALS_FILE
    record = json.loads(log.read_text())
    edit(record)
    log.write_text(json.dumps(record) + "\n")
    with pytest.warns(BadRecordWarning, match=rf"trials\.jsonl:1: .*{named}"):
        again = sweep(tmp_path)
    assert again.ran == 1 and [SPEC.key] == CALLS and again.skipped_lines == 1
    assert again.records[0]["costs"] == [10.0, 10.0]


def test_a_genuine_record_has_no_problem(tmp_path):
    sweep(tmp_path)
    assert record_problem(json.loads((tmp_path / TRIALS_FILE).read_text())) is None
    assert sweep(tmp_path).ran == 0 and CALLS == []


# Sizes checked before allocating.
@pytest.mark.parametrize("num_envs", [10**7, MAX_NUM_ENVS + 1])
def test_a_vector_env_of_too_many_robots_is_refused_before_allocating(num_envs):
    tracemalloc.start()
    with pytest.raises(ValueError, match=f"num_envs is {num_envs}, over the cap of {MAX_NUM_ENVS}"):
        gym.make_vec("chronoenv/TopoNav-v0", num_envs=num_envs, config=SMALL_NAV)
    assert tracemalloc.get_traced_memory()[1] < 50 * 2**20
    tracemalloc.stop()


def test_a_vector_env_whose_observations_exceed_the_batch_cap_is_refused(monkeypatch):
    one = gym.make_vec("chronoenv/TopoNav-v0", num_envs=1, config=SMALL_NAV)
    size = spaces.flatdim(one.single_observation_space)
    one.close()
    monkeypatch.setattr(vector_topo_nav, "MAX_BATCH_FLOATS", 3 * size)
    gym.make_vec("chronoenv/TopoNav-v0", num_envs=3, config=SMALL_NAV).close()
    with pytest.raises(ValueError, match=rf"num_envs=4 robots of {size} observation floats"):
        gym.make_vec("chronoenv/TopoNav-v0", num_envs=4, config=SMALL_NAV)
