"""The documented caps of the env settings are checked when an env is made, before anything
of its size is built: steps and time budgets (`chronoenv.envs.settings`), and the place
tasks' world sizes (`chronoenv.envs.place_env`)."""

from __future__ import annotations

import tracemalloc

import gymnasium as gym
import pytest

import chronoenv.envs  # noqa: F401 (registers the ids)
from chronoenv.envs import place_env
from chronoenv.envs.settings import MAX_STEPS, MAX_TIME_BUDGET

STEPPED = ("chronoenv/TopoNav-v0", "chronoenv/PersonSearch-v0", "chronoenv/TaskDay-v0")
BUDGETED = ("chronoenv/TopoNav-v0", "chronoenv/PersonSearch-v0")
PLACES = ("chronoenv/InfoTerminal-v0", "chronoenv/PersonSearch-v0")
SECONDS_PER_YEAR = 366 * 86400
# The built-in world's act part: its last week (3 weeks, 2 learned).
ACT_SECONDS = 7 * 86400


def make(env_id: str, **config):
    return gym.make(env_id, config={"predictor": "static", **config}).unwrapped


def test_the_caps_are_the_documented_values():
    assert MAX_STEPS == 10**6
    assert MAX_TIME_BUDGET == SECONDS_PER_YEAR


@pytest.mark.parametrize("env_id", STEPPED)
def test_max_steps_over_the_cap_is_refused_and_the_cap_is_taken(env_id):
    with pytest.raises(ValueError, match=r"config\['max_steps'\] must be at most 1000000 steps"):
        make(env_id, max_steps=10**6 + 1)
    with pytest.raises(ValueError, match=r"config\['max_steps'\]"):
        make(env_id, max_steps=10**18)
    assert make(env_id, max_steps=10**6).settings.max_steps == 10**6


@pytest.mark.parametrize("env_id", BUDGETED)
@pytest.mark.parametrize("budget", [SECONDS_PER_YEAR + 1.0, 1e300])
def test_a_time_budget_over_the_cap_is_refused(env_id, budget):
    with pytest.raises(
        ValueError, match=r"config\['time_budget'\] must be at most 3\.16224e\+07 s"
    ):
        make(env_id, time_budget=budget)


@pytest.mark.parametrize("env_id", PLACES)
def test_place_tables_over_the_cap_are_refused_before_they_are_allocated(env_id):
    make(env_id)  # the world, built once and shared, is not what is measured
    tracemalloc.start()
    try:
        # 604800 s / 1e-3 s: 6e8 bins per place, tables of terabytes.
        with pytest.raises(ValueError, match=r"config\['forecast_step'\] 0\.001 s gives world"):
            make(env_id, forecast_step=1e-3)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 64 * 2**20


@pytest.mark.parametrize("env_id", PLACES)
def test_a_forecast_step_just_within_the_cells_cap_is_taken(env_id, monkeypatch):
    n_nodes = len(make(env_id).world.nodes)
    monkeypatch.setattr(place_env, "MAX_PLACE_CELLS", n_nodes * ACT_SECONDS // 900)
    assert make(env_id, forecast_step=900.0).places.people.shape[0] == n_nodes
    with pytest.raises(ValueError, match=r"over the cap of \d+ cells of a place table"):
        make(env_id, forecast_step=899.0)


@pytest.mark.parametrize("env_id", PLACES)
def test_a_world_of_more_places_than_the_cap_is_refused(env_id, monkeypatch):
    n_nodes = len(make(env_id).world.nodes)
    monkeypatch.setattr(place_env, "MAX_PLACES", n_nodes - 1)
    with pytest.raises(ValueError, match=rf"has {n_nodes} places, over the cap of {n_nodes - 1}"):
        make(env_id)
