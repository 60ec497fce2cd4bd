"""The info terminal ("terminal", env "chronoenv/InfoTerminal-v0"): stand where the people
are, slot by slot through a shift on a day drawn from the window's days.

The robot moves by the env's expected travel times and the env's truth decides whom it
meets. Cost (lower is better): person-slots missed: the shift's upper bound (per slot, the
most people any place holds on average, ignoring travel) minus the env's return (people
served minus the travel charge), >= 0 for every policy. Planners: "shift"
(`planners.ShiftPlanner`, the whole shift by dynamic programming with travel; the baseline
of every terminal agent) and "greedy" (`planners.GreedyPlacement`, the busiest place of
each slot).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import TimeWindow
from chronoenv.tasks.definition import START_DAYS, EpisodeResult, Outcome, TaskDefinition
from chronoenv.tasks.places import draw_place_episodes, people_belief, run_place_episode
from planners import GreedyPlacement, ShiftAgent, ShiftPlanner, TerminalAgent

__all__ = ["TerminalTask", "shift_agent", "shift_shortfall"]


def shift_shortfall(env: Any, outcome: Outcome) -> float:
    """The shift's upper bound minus the episode's return: the person-slots missed."""
    return float(env.shift_bound(outcome.start_time)) - outcome.episode_return


def shift_agent(env: Any, people: Forecast) -> ShiftAgent:
    """The whole shift planned by `planners.ShiftPlanner` on `people`, with the travel table
    and slots of the terminal env `env` (unwrapped)."""
    settings = env.settings
    shift = ShiftPlanner(
        people, env.places.travel, settings.slot_seconds, settings.travel_cost_per_second
    )
    return ShiftAgent(shift, settings.n_slots)


class TerminalTask(TaskDefinition):
    """A shift of slots at the info terminal (see the module doc). Runs in
    `chronoenv/InfoTerminal-v0`, whose env reads `shift_starts`, `settings` and `places`."""

    name = "terminal"
    part = "people"
    planners = ("shift", "greedy")
    cost_unit = "person-slots missed"
    settings: ClassVar[Mapping[str, Any]] = MappingProxyType(
        {
            "shift_start_hour": 8.0,
            "shift_hours": 10.0,
            "slot_minutes": 30.0,
            "travel_cost_per_second": 1 / 600,
            "start_days": START_DAYS,
        }
    )
    cost = staticmethod(shift_shortfall)

    def window(self, options) -> TimeWindow:
        start = float(options["shift_start_hour"])
        end = start + float(options["shift_hours"])
        return TimeWindow(start, end, options["start_days"] == "weekdays")

    def draw_episodes(self, env, rng, n, options) -> list[dict]:
        terminal = env.unwrapped
        return draw_place_episodes(rng, terminal.shift_starts, terminal.start_nodes, n)

    def make_agent(self, env, belief, planner, options):
        self.check_planner(planner)
        terminal = env.unwrapped
        people = people_belief(terminal.world, belief)
        if planner == "greedy":
            greedy = GreedyPlacement(
                people, terminal.start_nodes, window=terminal.settings.slot_seconds
            )
            return TerminalAgent(greedy)
        return shift_agent(terminal, people)

    def run_episode(self, env, agent, episode, options, frames=None) -> EpisodeResult:
        return run_place_episode(env, agent, episode, frames)
