"""The tasks that send a robot to places by the people forecast: the info terminal
("terminal", env "chronoenv/InfoTerminal-v0") and person search ("search", env
"chronoenv/PersonSearch-v0"). Both read the people part of a forecast; the robot moves by
the env's expected travel times and the env's truth decides whom it meets.

Both run with their env task's settings and cost (the `TASK` of `chronoenv.envs.info_terminal`
and of `chronoenv.envs.person_search`: the envs' defaults). Costs (lower is better):
- terminal: person-slots missed: the shift's upper bound (per slot, the most people any
  place holds on average, ignoring travel) minus the env's return (people served minus the
  travel charge), >= 0 for every policy. Planners: "shift" (`planners.ShiftPlanner`, the
  whole shift by dynamic programming with travel) and "greedy"
  (`planners.GreedyPlacement`, the busiest place of each slot).
- search: seconds until the person is found (`time_budget` if not found), the visiting
  order planned by `planners.SearchPolicy` (presence per travel time) on the row's people
  belief; static travel times for every row but the oracle (`oracle_search_policy`). On
  the synthetic world the person is `with_synthetic_person(world, person_seed)`, as in the
  env; on a recorded presence world it is the recorded person.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

import chronoenv.envs  # noqa: F401  (registers the envs)
from chronoenv.envs.info_terminal import TASK as TERMINAL
from chronoenv.envs.person_search import TASK as SEARCH
from chronoenv.envs.rollout import Agent, rollout
from chronoenv.forecast import Forecast
from chronoenv.timegrid import TimeWindow
from chronoenv.world import World
from chronoenv.worlds import SYNTHETIC, derived, with_synthetic_person
from planners import (
    GreedyPlacement,
    SearchAgent,
    SearchPolicy,
    ShiftAgent,
    ShiftPlanner,
    TerminalAgent,
    oracle_search_policy,
    static_forecast,
    static_planner,
    static_search_policy,
    truth_forecast,
)

from .specs import WorldSpec
from .task_base import (
    STATIC,
    Belief,
    EpisodeResult,
    Task,
    by_belief,
    on_step,
    reset_seeds,
)


def people_belief(world: World, belief: Belief) -> Forecast:
    """The people forecast of a row: learn-part means, the truth, or the model's."""
    return by_belief(
        world,
        belief,
        "people forecast",
        lambda forecast: forecast,
        lambda: static_forecast(world),
        lambda: truth_forecast(world),
    )


def draw_place_episodes(rng, candidates: np.ndarray, n_nodes: int, n: int) -> list[dict]:
    """n episodes: a start time drawn from `candidates`, a start node, a reset seed."""
    times = candidates[rng.integers(0, candidates.size, n)]
    nodes = rng.integers(0, n_nodes, n).tolist()
    return [
        {"start_time": float(t), "start_node": node, "seed": seed}
        for t, node, seed in zip(times, nodes, reset_seeds(rng, n), strict=True)
    ]


def run_place_episode(env: gym.Env, agent: Agent, episode: Mapping, frames) -> EpisodeResult:
    """One episode of a place task from its start time and node, priced by the env's task."""
    reset = {"start_time": episode["start_time"], "start_node": episode["start_node"]}
    result = rollout(env, agent, episode["seed"], reset, on_step(frames))
    span = (result.start_time, result.start_time + result.elapsed)
    return EpisodeResult(result.cost, result.success, span=span)


class TerminalTask(Task):
    """A shift of slots at the info terminal, on a day drawn from the window's days."""

    name = "terminal"
    part = "people"
    planners = ("shift", "greedy")
    cost_unit = TERMINAL.cost_unit
    default_options: ClassVar[Mapping[str, Any]] = TERMINAL.settings

    def window(self, options) -> TimeWindow:
        start = float(options["shift_start_hour"])
        end = start + float(options["shift_hours"])
        return TimeWindow(start, end, options["start_days"] == "weekdays")

    def make_env(
        self, world: WorldSpec, options, step, render_mode=None, predictor=STATIC
    ) -> gym.Env:
        settings = {key: options[key] for key in TERMINAL.settings}
        config = {**self.env_config(world, step, predictor), **settings}
        return gym.make(TERMINAL.env_id, config=config, render_mode=render_mode)

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        terminal = env.unwrapped
        return draw_place_episodes(rng, terminal.shift_starts, len(terminal.world.nodes), n)

    def make_agent(self, env, belief, planner, options):
        self.check_planner(planner)
        terminal = env.unwrapped
        settings = terminal.settings
        people = people_belief(terminal.world, belief)
        if planner == "greedy":
            return TerminalAgent(GreedyPlacement(people, window=settings.slot_seconds))
        shift = ShiftPlanner(
            people, terminal.places.travel, settings.slot_seconds, settings.travel_cost_per_second
        )
        return ShiftAgent(shift, settings.n_slots)

    def run_episode(self, env, agent, episode, options, frames=None) -> EpisodeResult:
        return run_place_episode(env, agent, episode, frames)


class SearchTask(Task):
    """Find the person from a random place at a time inside the window when someone is
    present somewhere."""

    name = "search"
    part = "people"
    planners = ("ratio",)
    cost_unit = SEARCH.cost_unit
    default_options: ClassVar[Mapping[str, Any]] = {**SEARCH.settings, "person_seed": 0}

    def task_world(self, world: World, spec: WorldSpec, options: Mapping) -> World:
        """The world the env searches: the synthetic office gets its generated person."""
        if spec.name == SYNTHETIC:
            return with_synthetic_person(world, int(options["person_seed"]))
        return world

    def forecast_scope(self, world: WorldSpec, options: Mapping) -> dict:
        scope = super().forecast_scope(world, options)
        if world.name == SYNTHETIC:
            scope["person_seed"] = int(options["person_seed"])
        return scope

    def make_env(
        self, world: WorldSpec, options, step, render_mode=None, predictor=STATIC
    ) -> gym.Env:
        settings = {key: options[key] for key in SEARCH.settings}
        config = {
            **self.env_config(world, step, predictor),
            **settings,
            "person_seed": int(options["person_seed"]),
        }
        return gym.make(SEARCH.env_id, config=config, render_mode=render_mode)

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        search = env.unwrapped
        return draw_place_episodes(rng, search.start_times, len(search.world.nodes), n)

    def make_agent(self, env, belief, planner, options) -> SearchAgent:
        self.check_planner(planner)
        world = env.unwrapped.world

        def on_forecast(forecast: Forecast) -> SearchPolicy:
            travel = derived(world, ("static planner", None), lambda: static_planner(world))
            return SearchPolicy(travel, forecast)

        policy = by_belief(
            world,
            belief,
            "search policy",
            on_forecast,
            lambda: static_search_policy(world),
            lambda: oracle_search_policy(world),
        )
        return SearchAgent(policy)

    def run_episode(self, env, agent, episode, options, frames=None) -> EpisodeResult:
        return run_place_episode(env, agent, episode, frames)
