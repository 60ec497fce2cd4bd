"""The tasks that send a robot to places by the people forecast: the info terminal
("terminal", env "chronoenv/InfoTerminal-v0") and person search ("search", env
"chronoenv/PersonSearch-v0"). Both read the people part of a forecast; the robot moves by
the env's expected travel times and the env's truth decides whom it meets.

Costs (lower is better):
- terminal: person-slots missed. The shift's upper bound U is the sum over its slots of the
  most people any place holds on average in that slot (the truth, ignoring travel); the
  cost is U minus the env's return (people served minus the travel charge), so it is >= 0
  for every policy, and 0 only for a policy that always stands at the busiest place.
  Planners: "shift" (`planners.ShiftPlanner`, the whole shift by dynamic programming with
  travel) and "greedy" (`planners.GreedyPlacement`, the busiest place of each slot).
- search: seconds until the person is found (`time_budget` if not found), the visiting
  order planned by `planners.SearchPolicy` (presence per travel time) on the row's people
  belief; static travel times for every row but the oracle (`oracle_search_policy`). On
  the synthetic world the person is `with_synthetic_person(world, person_seed)`, as in the
  env; on a recorded presence world it is the recorded person.
"""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym
import numpy as np

import chronoenv.envs  # noqa: F401  (registers the envs)
from chronoenv.forecast import Forecast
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
    slot_means,
    static_forecast,
    static_planner,
    static_search_policy,
    truth_forecast,
)

from .specs import WorldSpec
from .task_base import (
    ORACLE,
    STATIC,
    Belief,
    EpisodeResult,
    FrameRecorder,
    Task,
    TimeWindow,
    reset_seeds,
)

INFO_TERMINAL = "chronoenv/InfoTerminal-v0"
PERSON_SEARCH = "chronoenv/PersonSearch-v0"


def people_belief(world: World, belief: Belief) -> Forecast:
    """The people forecast of a row: learn-part means, the truth, or the model's."""
    if isinstance(belief, Forecast):
        return belief
    if belief == STATIC:
        return derived(world, "static forecast", lambda: static_forecast(world))
    if belief == ORACLE:
        return derived(world, "truth forecast", lambda: truth_forecast(world))
    raise ValueError(f"belief must be a Forecast, {STATIC!r} or {ORACLE!r}; got {belief!r}")


def run_place_episode(
    env: gym.Env, agent, reset_options: Mapping, seed: int, frames: FrameRecorder | None
):
    """Run an episode of a place task: (return, terminated, last info)."""
    obs, info = env.reset(seed=seed, options=dict(reset_options))
    if frames is not None:
        frames.record(env)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
        total += reward
        if frames is not None:
            frames.record(env)
        if terminated or truncated:
            return total, terminated, info


def _draw_place_episodes(rng, candidates: np.ndarray, n_nodes: int, n: int) -> list[dict]:
    """n episodes: a start time drawn from `candidates`, a start node, a reset seed."""
    times = candidates[rng.integers(0, candidates.size, n)]
    nodes = _start_nodes(rng, n_nodes, n)
    return [
        {"start_time": float(t), "start_node": node, "seed": seed}
        for t, node, seed in zip(times, nodes, reset_seeds(rng, n), strict=True)
    ]


def _start_nodes(rng: np.random.Generator, n_nodes: int, n: int) -> list[int]:
    return rng.integers(0, n_nodes, n).tolist()


class TerminalTask(Task):
    """A shift of slots at the info terminal, on a day drawn from the window's days."""

    name = "terminal"
    part = "people"
    planners = ("shift", "greedy")
    cost_unit = "person-slots missed"
    default_options: Mapping = {
        "shift_start_hour": 8.0,
        "shift_hours": 10.0,
        "slot_minutes": 30.0,
        "travel_cost_per_second": 1 / 600,
        "days": "weekdays",
    }

    def window(self, options) -> TimeWindow:
        start = float(options["shift_start_hour"])
        end = start + float(options["shift_hours"])
        return TimeWindow(start, end, options["days"] == "weekdays")

    def make_env(
        self, world: WorldSpec, options, step, render_mode=None, predictor=STATIC
    ) -> gym.Env:
        keys = ("shift_start_hour", "shift_hours", "slot_minutes", "travel_cost_per_second")
        config = {**self.env_config(world, step, predictor), **{k: float(options[k]) for k in keys}}
        return gym.make(INFO_TERMINAL, config=config, render_mode=render_mode)

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        terminal = env.unwrapped
        starts = terminal.shift_starts[self.window(options).contains(terminal.shift_starts)]
        if starts.size == 0:
            raise ValueError("no shift of the act part falls on the window's days")
        return _draw_place_episodes(rng, starts, len(terminal.world.nodes), n)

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
        terminal = env.unwrapped
        settings = terminal.settings
        reset = {"start_time": episode["start_time"], "start_node": episode["start_node"]}
        total, _, _ = run_place_episode(env, agent, reset, episode["seed"], frames)
        truth = people_belief(terminal.world, ORACLE)
        slots = episode["start_time"] + settings.slot_seconds * np.arange(settings.n_slots)
        nodes = np.arange(len(terminal.world.nodes))[:, None]
        best = slot_means(truth, nodes, slots[None, :], settings.slot_seconds).max(axis=0)
        return EpisodeResult(float(best.sum() - total), True)


class SearchTask(Task):
    """Find the person from a random place at a time inside the window when someone is
    present somewhere."""

    name = "search"
    part = "people"
    planners = ("ratio",)
    cost_unit = "seconds to find"
    default_options: Mapping = {
        "time_budget": 3600.0,
        "look_seconds": 30.0,
        "max_steps": 1000,
        "person_seed": 0,
        "hours": [8.0, 18.0],
        "days": "weekdays",
    }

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
        config = {
            **self.env_config(world, step, predictor),
            "time_budget": float(options["time_budget"]),
            "look_seconds": float(options["look_seconds"]),
            "max_steps": int(options["max_steps"]),
            "person_seed": int(options["person_seed"]),
        }
        return gym.make(PERSON_SEARCH, config=config, render_mode=render_mode)

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        search = env.unwrapped
        candidates = search.start_times[self.window(options).contains(search.start_times)]
        if candidates.size == 0:
            raise ValueError("nobody is present at any time of the window in the act part")
        return _draw_place_episodes(rng, candidates, len(search.world.nodes), n)

    def make_agent(self, env, belief, planner, options) -> SearchAgent:
        self.check_planner(planner)
        world = env.unwrapped.world
        if isinstance(belief, Forecast):
            travel = derived(world, "static planner", lambda: static_planner(world))
            return SearchAgent(SearchPolicy(travel, belief))
        if belief == STATIC:
            return SearchAgent(derived(world, "static search", lambda: static_search_policy(world)))
        if belief == ORACLE:
            return SearchAgent(derived(world, "oracle search", lambda: oracle_search_policy(world)))
        raise ValueError(f"belief must be a Forecast, {STATIC!r} or {ORACLE!r}; got {belief!r}")

    def run_episode(self, env, agent, episode, options, frames=None) -> EpisodeResult:
        reset = {"start_time": episode["start_time"], "start_node": episode["start_node"]}
        _, found, info = run_place_episode(env, agent, reset, episode["seed"], frames)
        budget = float(options["time_budget"])
        cost = info["sim_time"] - episode["start_time"] if found else budget
        return EpisodeResult(float(cost), bool(found))
