"""Person search ("search", env "chronoenv/PersonSearch-v0"): find the person from a random
place at a time inside the window when someone is present somewhere.

The robot moves by the env's expected travel times and the env's truth decides whether the
person is where it looks. Cost (lower is better): seconds until the person is found
(`time_budget` if not found), the visiting order planned by `planners.SearchPolicy`
(presence per travel time) on the row's people belief; static travel times for every belief
but the oracle (`oracle_search_policy`). On the synthetic world the person is
`with_synthetic_person(world, person_seed)`; on a recorded presence world it is the
recorded person.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

from chronoenv.core.forecast import Forecast
from chronoenv.core.world import World
from chronoenv.data.synthetic import SYNTHETIC_PERSON
from chronoenv.data.worlds import SYNTHETIC, derived, folder_of, with_synthetic_person
from chronoenv.tasks.definition import (
    START_DAYS,
    WORKING_HOURS,
    EpisodeResult,
    TaskDefinition,
    by_belief,
    seconds_or_budget,
)
from chronoenv.tasks.places import draw_place_episodes, run_place_episode
from planners import (
    SearchAgent,
    SearchPolicy,
    oracle_search_policy,
    static_planner,
    static_search_policy,
)

__all__ = ["SearchTask", "search_policy"]


def search_policy(world: World, people: Forecast) -> SearchPolicy:
    """`planners.SearchPolicy` on `people` with the static travel times of `world`."""
    travel = derived(world, ("static planner", None), lambda: static_planner(world))
    return SearchPolicy(travel, people)


class SearchTask(TaskDefinition):
    """Find the person (see the module doc). Runs in `chronoenv/PersonSearch-v0`, whose env
    reads `start_times`."""

    name = "search"
    part = "people"
    planners = ("ratio",)
    cost_unit = "seconds to find the person"
    settings: ClassVar[Mapping[str, Any]] = MappingProxyType(
        {
            "time_budget": 3600.0,
            "look_seconds": 30.0,
            "max_steps": 1000,
            "start_hours": WORKING_HOURS,
            "start_days": START_DAYS,
        }
    )
    extra_options: ClassVar[Mapping[str, Any]] = MappingProxyType({"person_seed": 0})
    cost = staticmethod(seconds_or_budget)

    def task_world(self, world: World, world_name: str, options: Mapping) -> World:
        """The world the env searches: a world that carries the generated office's person
        (`World.person`: the built-in office and folders exported from it) gets it."""
        if world.person == SYNTHETIC_PERSON:
            return with_synthetic_person(world, int(options["person_seed"]))
        return world

    def forecast_scope(self, world_name: str, options: Mapping) -> dict:
        scope = super().forecast_scope(world_name, options)
        if world_name == SYNTHETIC or folder_of(world_name) is not None:
            scope["person_seed"] = int(options["person_seed"])
        return scope

    def env_settings(self, options: Mapping) -> dict:
        return {**super().env_settings(options), "person_seed": int(options["person_seed"])}

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        search = env.unwrapped
        return draw_place_episodes(rng, search.start_times, search.start_nodes, n)

    def make_agent(self, env, belief, planner, options) -> SearchAgent:
        self.check_planner(planner)
        world = env.unwrapped.world
        policy = by_belief(
            world,
            belief,
            "search policy",
            lambda forecast: search_policy(world, forecast),
            lambda: static_search_policy(world),
            lambda: oracle_search_policy(world),
        )
        return SearchAgent(policy)

    def run_episode(self, env, agent, episode, options, frames=None) -> EpisodeResult:
        return run_place_episode(env, agent, episode, frames)
