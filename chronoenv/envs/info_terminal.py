"""InfoTerminal: stand where the people are, slot by slot through a shift."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from chronoenv.envs.base import (
    TIME_FEATURES,
    ChronoEnv,
    PlaceTables,
    node_option,
    non_negative_number,
    positive_number,
    readonly,
    reset_options,
    time_option,
    utc_label,
    window_option,
)
from chronoenv.envs.tasks import TERMINAL
from chronoenv.timegrid import DAY, HOUR, TimeWindow


@dataclass(frozen=True)
class ShiftSettings:
    """InfoTerminal's checked configuration values (see `InfoTerminalEnv`)."""

    shift_start_hour: float
    shift_seconds: float
    slot_seconds: float
    n_slots: int
    travel_cost_per_second: float
    invalid_action_penalty: float
    start_window: TimeWindow

    @classmethod
    def from_config(cls, config: Mapping) -> ShiftSettings:
        start_hour = non_negative_number(config, "shift_start_hour")
        if start_hour >= 24:
            raise ValueError(f"config['shift_start_hour'] must be below 24, got {start_hour}")
        shift_seconds = positive_number(config, "shift_hours") * HOUR
        slot_seconds = positive_number(config, "slot_minutes") * 60.0
        n_slots = shift_seconds / slot_seconds
        if abs(n_slots - round(n_slots)) > 1e-9:
            raise ValueError(
                f"config['shift_hours'] ({config['shift_hours']}) must be a whole number of "
                f"slots of config['slot_minutes'] ({config['slot_minutes']}) minutes"
            )
        return cls(
            shift_start_hour=start_hour,
            shift_seconds=shift_seconds,
            slot_seconds=slot_seconds,
            n_slots=round(n_slots),
            travel_cost_per_second=non_negative_number(config, "travel_cost_per_second"),
            invalid_action_penalty=non_negative_number(config, "invalid_action_penalty"),
            start_window=window_option(config, None, "start_days"),
        )


class InfoTerminalEnv(ChronoEnv):
    """Place an information terminal robot where the most people are, slot by slot.

    ## Description
    A shift (default 08:00-18:00 UTC of one day of the act part) is cut into slots (default
    30 min). At the start of each slot the robot picks a place (node) and goes there; it
    arrives after the expected travel time (the fastest path over the truth's expected
    attempt durations, `expected_travel_times`) and serves the people present (the truth,
    `World.people`) for the rest of the slot. The robot sees the configured predictor's
    forecast of people per place, never the truth (unless the predictor is "oracle").
    The world needs a people process (the synthetic office, "aruba", "witham_activity",
    "brayford", "pedestrians").

    ## Action Space
    `Discrete(n_nodes)`: the place to stand at for the coming slot (staying is the current
    node). A place no path leads to is invalid: the robot stays and pays
    `invalid_action_penalty`. `info["action_mask"]` / `action_masks()` mark the valid ones.

    ## Observation Space
    A flat `Dict`:
    - "node": `Discrete(n_nodes)`, where the robot stands;
    - "time": `Box(-1, 1, (4,))`, cos/sin of the time of day and of week at the slot start;
    - "slot": `Box(0, 1, (1,))`, the fraction of the shift's slots already served;
    - "people": `Box(0, 1, (n_nodes,))`, the forecast people per place at the slot's centre,
      divided by the forecast's largest value;
    - "travel": `Box(0, 1, (n_nodes,))`, travel seconds to each place over the slot length
      (1 for a whole slot or more, or no path);
    - "action_mask": `MultiBinary(n_nodes)`.

    ## Rewards
    Per slot: the truth's people at the chosen place summed over the slot's clock cells
    (minutes) from the arrival on, divided by the slot's cells (so a slot fully served
    with 2 people present earns 2), minus `travel_cost_per_second` times the travel
    seconds, minus `invalid_action_penalty` for an invalid action.

    ## Starting State
    `reset(seed, options)` with options "start_time" (the shift's start, unix s; the shift
    must fit in the act part) and "start_node". Unset ones are drawn from `np_random`:
    the shift's day uniformly among the act part's days of "start_days" (default
    weekdays) that hold a whole shift, the node uniformly.

    ## Episode End
    Terminated after the shift's last slot: the shift is the task (the observation shows
    how much of it is left), so its end is a terminal state, not a time limit. Never
    truncated: the shift always lies inside the act part.

    ## Arguments
    `gymnasium.make("chronoenv/InfoTerminal-v0", config={...})` with the base keys of
    `ChronoEnv` and "shift_start_hour" (8.0, UTC), "shift_hours" (10.0), "slot_minutes"
    (30.0), "travel_cost_per_second" (1/600: ten minutes of travel cost one person-slot),
    "start_days" ("weekdays" or "all": the days drawn shifts fall on) and
    "invalid_action_penalty" (1.0). The task's entries are
    `chronoenv.envs.tasks.TERMINAL.settings`, the ones `chronoenv compare` runs its
    "terminal" task with; the task cost is TERMINAL's: `shift_bound` minus the return.

    `info` holds "sim_time" (unix s, the next slot's start), "duration" (the slot's seconds,
    0 at reset), "action_mask", and after a step "people" (the slot's served people) and
    "travel" (seconds).

    ## Version History
    - v0: shifts are drawn on weekdays ("start_days"; before: any day), as in the compare
      task "terminal"; its cost (person-slots missed) is the task cost of every evaluation
      (before: minus the return).
    """

    task = TERMINAL

    def __init__(self, config: Mapping | None = None, render_mode: str | None = None):
        super().__init__(config, render_mode)
        self.settings = ShiftSettings.from_config(self.config)
        self.places = PlaceTables.of(self.world, self.forecast)
        self.shift_starts = self._shift_starts()
        n_nodes = len(self.world.nodes)
        self.action_space = spaces.Discrete(n_nodes)
        self.observation_space = spaces.Dict(
            {
                "node": spaces.Discrete(n_nodes),
                "time": spaces.Box(-1.0, 1.0, (TIME_FEATURES,), np.float32),
                "slot": spaces.Box(0.0, 1.0, (1,), np.float32),
                "people": spaces.Box(0.0, 1.0, (n_nodes,), np.float32),
                "travel": spaces.Box(0.0, 1.0, (n_nodes,), np.float32),
                "action_mask": spaces.MultiBinary(n_nodes),
            }
        )
        self._travel_obs = self.places.travel_obs(self.settings.slot_seconds)
        cells = max(1, round(self.settings.slot_seconds / self.clock.step))
        self._cell_offsets = readonly(self.clock.step * np.arange(cells, dtype=np.float64))
        self._node = self._slot = 0
        self._shift_start = float("nan")
        self._mask = self.places.mask[0]

    @classmethod
    def default_config(cls) -> dict:
        return {
            **super().default_config(),
            **TERMINAL.settings,
            "invalid_action_penalty": 1.0,
        }

    def _shift_starts(self) -> np.ndarray:
        """Start times of the whole shifts of the act part on the start days, one per day."""
        first_day = math.floor(self.clock.start / DAY) * DAY
        starts = np.arange(first_day, self.clock.end, DAY) + self.settings.shift_start_hour * HOUR
        inside = (
            (starts >= self.clock.start)
            & (starts + self.settings.shift_seconds <= self.clock.end)
            & self.settings.start_window.contains(starts)
        )
        if not inside.any():
            hours, start_hour = self.settings.shift_seconds / HOUR, self.settings.shift_start_hour
            raise ValueError(
                f"the act part of world {self.world.name!r} holds no whole shift of {hours:g} h "
                f"from {start_hour:g} h UTC on config['start_days'] "
                f"{self.config['start_days']!r}"
            )
        return readonly(starts[inside])

    def shift_bound(self, start_time: float) -> float:
        """The most people a shift from `start_time` can serve: per slot, the truth's mean
        people over the slot's clock cells at the busiest place, summed over the slots (a
        robot that is already there and never travels earns it)."""
        settings = self.settings
        slots = start_time + settings.slot_seconds * np.arange(settings.n_slots)
        times = slots[:, None] + self._cell_offsets[None, :]
        nodes = np.arange(len(self.world.nodes))[:, None, None]
        people = self.world.people(nodes, times[None, :, :])
        return float(people.mean(axis=2).max(axis=0).sum())

    @property
    def sim_time(self) -> float:
        """The start of the current slot (the shift's end after the last one)."""
        return self._shift_start + self._slot * self.settings.slot_seconds

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = reset_options(options, ("start_time", "start_node"), type(self).__name__)
        u_day, u_node = self.np_random.random(2)
        if "start_time" in options:
            start = time_option(options["start_time"], self.clock)
            if start + self.settings.shift_seconds > self.clock.end:
                raise ValueError(
                    f"options['start_time'] {start!r}: the shift of "
                    f"{self.settings.shift_seconds:g} s would run past the act part's end "
                    f"{self.clock.end}"
                )
        else:
            start = float(self.shift_starts[int(u_day * self.shift_starts.size)])
        if "start_node" in options:
            self._node = node_option(self.world, options["start_node"], "start_node")
        else:
            self._node = int(u_node * len(self.world.nodes))
        self._shift_start, self._slot = start, 0
        observation = self._observation()
        return observation, self._info(start, 0.0, self._mask.copy())

    def step(self, action):
        settings = self.settings
        if not 0 <= self._slot < settings.n_slots:
            raise RuntimeError("step() outside an episode: call reset() first")
        a = int(action)
        if not 0 <= a < self.action_space.n:
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        invalid = not self._mask[a]
        place = self._node if invalid else a
        travel = float(self.places.travel[self._node, place])
        slot_start = self.sim_time
        times = slot_start + self._cell_offsets
        served = times[times >= slot_start + travel]
        people = self.world.people(np.full(served.shape, place), served)
        served_people = float(people.sum()) / self._cell_offsets.size
        reward = served_people - settings.travel_cost_per_second * travel
        if invalid:
            reward -= settings.invalid_action_penalty
        self._node = place
        self._slot += 1
        terminated = self._slot == settings.n_slots
        observation = self._observation()
        info = self._info(self.sim_time, settings.slot_seconds, self._mask.copy())
        info["people"], info["travel"] = served_people, travel
        return observation, reward, terminated, False, info

    def _observation(self) -> dict:
        t = self.sim_time
        cell = min(self.clock.cell(t), self.clock.count - 1)
        centre = t + 0.5 * self.settings.slot_seconds
        b = self.forecast.grid.index(centre, clip=True)
        self._mask = self.places.mask[self._node]
        return {
            "node": self._node,
            "time": self.clock.features[cell].copy(),
            "slot": np.array([self._slot / self.settings.n_slots], dtype=np.float32),
            "people": self.places.people_obs[b].copy(),
            "travel": self._travel_obs[self._node].copy(),
            "action_mask": self._mask.copy(),
        }

    def _render_scene(self) -> dict:
        t = self.sim_time
        b = self.forecast.grid.index(t, clip=True)
        return {
            "node_values": self.forecast.people[:, b],
            "robot": self._node,
            "title": (
                f"{self.world.name}  {utc_label(t)}  slot {self._slot}/{self.settings.n_slots}"
                f"\n{self.forecast.model}"
            ),
        }
