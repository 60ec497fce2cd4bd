"""InfoTerminal: stand where the people are, slot by slot through a shift."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from chronoenv.core.timegrid import HOUR, TimeWindow
from chronoenv.envs.common import (
    daily_starts,
    local_label,
    option,
    readonly,
    shading_label,
    window_option,
)
from chronoenv.envs.env_task import EnvTask
from chronoenv.envs.place_env import PlaceEnv, Visit, place_start_nodes
from chronoenv.tasks.terminal import TerminalTask
from chronoenv.utils.checks import non_negative_number, positive_number

TERMINAL = TerminalTask()

TASK = EnvTask.of(
    TERMINAL,
    "chronoenv/InfoTerminal-v0",
    "chronoenv.envs.info_terminal:InfoTerminalEnv",
)


@dataclass(frozen=True)
class ShiftSettings:
    """InfoTerminal's keys, checked (see `InfoTerminalEnv`); defaults: `TASK`'s settings
    and the fields' defaults.

    Attributes
    ----------
    shift_start_hour : float
        The shift's start, UTC hour of the day in [0, 24).
    shift_hours : float
        The shift's length, a whole number of slots.
    slot_minutes : float
        A slot's length.
    travel_cost_per_second : float
        The reward's charge per second of travel (1/600: ten minutes cost one person-slot).
    start_days : str
        "weekdays" or "all": the days drawn shifts fall on.
    invalid_action_penalty : float
        Charged for an invalid action.
    """

    shift_start_hour: float
    shift_hours: float
    slot_minutes: float
    travel_cost_per_second: float
    start_days: str
    invalid_action_penalty: float = 1.0

    @classmethod
    def from_config(cls, config: Mapping) -> ShiftSettings:
        start_hour = option(config, "shift_start_hour", non_negative_number)
        if start_hour >= 24:
            raise ValueError(f"config['shift_start_hour'] must be below 24, got {start_hour}")
        shift_hours = option(config, "shift_hours", positive_number)
        slot_minutes = option(config, "slot_minutes", positive_number)
        n_slots = shift_hours * 60.0 / slot_minutes
        if abs(n_slots - round(n_slots)) > 1e-9:
            raise ValueError(
                f"config['shift_hours'] ({config['shift_hours']}) must be a whole number of "
                f"slots of config['slot_minutes'] ({config['slot_minutes']}) minutes"
            )
        window_option(config, None, "start_days")
        return cls(
            shift_start_hour=start_hour,
            shift_hours=shift_hours,
            slot_minutes=slot_minutes,
            travel_cost_per_second=option(config, "travel_cost_per_second", non_negative_number),
            start_days=config["start_days"],
            invalid_action_penalty=option(config, "invalid_action_penalty", non_negative_number),
        )

    @property
    def shift_seconds(self) -> float:
        return self.shift_hours * HOUR

    @property
    def slot_seconds(self) -> float:
        return self.slot_minutes * 60.0

    @property
    def n_slots(self) -> int:
        return round(self.shift_seconds / self.slot_seconds)

    @property
    def start_window(self) -> TimeWindow:
        """The days shifts are drawn on (whole days)."""
        return TimeWindow.of(None, self.start_days)


class InfoTerminalEnv(PlaceEnv):
    """Place an information terminal robot where the most people are, slot by slot.

    ## Description
    A shift (a working day of the act part) is cut into slots. At the start of each slot
    the robot picks a place (node) and goes there; it arrives after the expected travel
    time (the fastest path over the truth's expected attempt durations,
    `chronoenv.envs.place_env.expected_travel_times`) and serves the people present (the
    truth,
    `World.people`) for the rest of the slot. The robot sees the configured predictor's
    forecast of people per place, never the truth (unless the predictor is "oracle").
    The world needs a people process (the synthetic office, "aruba", "witham_activity",
    "brayford", "pedestrians").

    ## Action Space
    `Discrete(n_nodes)`: the place to stand at for the coming slot (staying is the current
    node). A place no path leads to is invalid: the robot stays and pays
    `invalid_action_penalty`. `info["action_mask"]` / `action_masks()` mark the valid ones.
    Anything not in the space (1.7, "0", n_nodes) raises ValueError.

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
    truncated: the shift always lies inside the act part. A step after the end raises
    `chronoenv.envs.common.ResetNeeded` (Gymnasium's `ResetNeeded`).

    ## Task Cost
    Person-slots missed: the shift's upper bound (the most people any place holds in each
    slot, summed over the slots, ignoring travel: `shift_bound`) minus the return (people
    served less the travel charge and penalties). It is >= 0 for every policy, 0 only for
    one that always stands at the busiest place without travelling. Shifts fall on
    weekdays.

    ## Arguments
    `gymnasium.make("chronoenv/InfoTerminal-v0", config={...})` with the base keys of
    `ChronoEnv` and the keys of `ShiftSettings`; `InfoTerminalEnv.default_config()` gives
    every default. The task's keys and their defaults are `TASK.settings`, the ones
    `chronoenv compare` runs its "terminal" task with (by default a shift 08:00-18:00 UTC on
    a weekday in slots of 30 min).
    Config keys may also be keyword arguments, merged over `config` (a key given both
    ways is a ValueError): `gymnasium.make("chronoenv/InfoTerminal-v0", world="PATH",
    predictor="hist")`.

    `info` holds "sim_time" (unix s, the next slot's start), "duration" (the slot's seconds,
    0 at reset), "action_mask", after a step "people" (the slot's served people) and
    "travel" (seconds), and at the episode's end "is_success" (True: the shift is served).

    ## Version History
    - v0: shifts are drawn on weekdays ("start_days"; before: any day), as in the compare
      task "terminal"; its cost (person-slots missed) is the task cost of every evaluation
      (before: minus the return); `info["is_success"]` at the end.
    """

    task = TASK
    settings_class = ShiftSettings

    def __init__(
        self, config: Mapping | None = None, render_mode: str | None = None, **config_keys: Any
    ):
        super().__init__(config, render_mode, **config_keys)
        self.settings = ShiftSettings.from_config(self.config)
        self.start_nodes = place_start_nodes(self.world, "terminal_nodes")
        if self.start_nodes.size < len(self.world.nodes):
            self.places = self.places.only_to(self.start_nodes)
        self.start_times = self.shift_starts = daily_starts(
            self.world,
            self.clock,
            self.settings.shift_start_hour,
            self.settings.shift_seconds,
            self.settings.start_window,
            "shift",
        )
        self._travel_obs = self.places.travel_obs(self.settings.slot_seconds)
        cells = max(1, round(self.settings.slot_seconds / self.clock.step))
        self._cell_offsets = readonly(self.clock.step * np.arange(cells, dtype=np.float64))
        self._slot = 0
        self._shift_start = float("nan")
        self._slot_seconds, self._n_slots = self.settings.slot_seconds, self.settings.n_slots
        self._shift_cells = np.zeros((self._n_slots, cells))  # set by _begin
        self._shift_people = np.zeros((len(self.world.nodes), self._n_slots, cells))
        self._slot_bins = np.zeros(self._n_slots + 1, dtype=np.int64)
        self._spaces()

    def shift_bound(self, start_time: float) -> float:
        """The most people a shift from `start_time` can serve: per slot, the truth's mean
        people over the slot's clock cells at the busiest place, summed over the slots (a
        robot that is already there and never travels earns it)."""
        settings = self.settings
        slots = start_time + settings.slot_seconds * np.arange(settings.n_slots)
        times = slots[:, None] + self._cell_offsets[None, :]
        nodes = self.start_nodes[:, None, None]
        people = self.world.people(nodes, times[None, :, :])
        return float(people.mean(axis=2).max(axis=0).sum())

    @property
    def sim_time(self) -> float:
        """The start of the current slot (the shift's end after the last one)."""
        return self._shift_start + self._slot * self._slot_seconds

    def _task_spaces(self, n_nodes: int) -> dict[str, spaces.Space]:
        return {
            "slot": spaces.Box(0.0, 1.0, (1,), np.float32),
            "people": spaces.Box(0.0, 1.0, (n_nodes,), np.float32),
            "travel": spaces.Box(0.0, 1.0, (n_nodes,), np.float32),
        }

    def _check_start(self, start_time: float) -> None:
        if start_time + self.settings.shift_seconds > self.clock.end:
            raise ValueError(
                f"options['start_time'] {start_time!r}: the shift of "
                f"{self.settings.shift_seconds:g} s would run past the act part's end "
                f"{self.clock.end}"
            )

    def _begin(self, start_time: float) -> None:
        """The shift's state, and what its steps read and the shift fixes: the slots' clock
        cells, the truth's people at every place in them, the forecast bins of their
        centres."""
        self._shift_start, self._slot = start_time, 0
        # the slots' starts and the shift's end (the observation after the last slot)
        starts = start_time + self._slot_seconds * np.arange(self._n_slots + 1)
        self._shift_cells = starts[:-1, None] + self._cell_offsets[None, :]
        nodes = np.arange(len(self.world.nodes))[:, None, None]
        self._shift_people = self.world.people(nodes, self._shift_cells[None, :, :])
        self._slot_bins = self.forecast.grid.index(starts + 0.5 * self._slot_seconds, clip=True)

    def _visit(self, place: int, travel: float) -> Visit:
        slot = self._slot
        cells = self._shift_cells[slot]
        # the cells from the arrival on (times rise along a slot)
        first = int(np.searchsorted(cells, cells[0] + travel, side="left"))
        served_people = float(self._shift_people[place, slot, first:].sum()) / cells.size
        reward = served_people - self.settings.travel_cost_per_second * travel
        self._slot = slot + 1
        done = self._slot == self._n_slots
        info = {"people": served_people, "travel": travel}
        return Visit(reward, self._slot_seconds, done, False, info)

    def _task_observation(self) -> dict[str, Any]:
        b = self._slot_bins[self._slot]
        return {
            "slot": np.array([self._slot / self._n_slots], dtype=np.float32),
            "people": self.places.people_obs[b].copy(),
            "travel": self._travel_obs[self._node].copy(),
        }

    def _render_scene(self) -> dict:
        t = self.sim_time
        b = self.forecast.grid.index(t, clip=True)
        return {
            "node_values": self.places.people[:, b],
            "robot": self._node,
            "title": (
                f"{self.world.name}  {local_label(t, self.world.timezone)}  "
                f"slot {self._slot}/{self.settings.n_slots}"
                f"\n{shading_label('people', self.forecast.model)}"
            ),
        }
