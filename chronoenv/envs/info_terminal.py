"""InfoTerminal: stand where the people are, slot by slot through a shift."""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from chronoenv.core.processes import GridTable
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
SHIFT_CACHE_CELLS = 2**22  # the people cells of the shifts an env keeps (64 MiB with sums)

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
        The shift's start, hour of the world's local day in [0, 24).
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


@dataclass(frozen=True, eq=False)
class ShiftTables:
    """What a shift from one start time fixes: `cells[s]`, slot s's clock-cell times
    (rising); `people[n, s, c]`, the truth's people at node n in slot s's cell c; `sums`,
    people[n, s, c:].sum() at [n, s, c] (None where that is not exact, `exact_sums`);
    `rows[s]`, the "time", "slot" and "people" entries of the observation at slot s's start
    (s = n_slots: the shift's end), float32."""

    cells: list[list[float]]
    people: np.ndarray  # (n_nodes, n_slots, cells_per_slot)
    sums: np.ndarray | None  # (n_nodes, n_slots, cells_per_slot + 1)
    rows: np.ndarray  # (n_slots + 1, 5 + n_nodes)

    def served(self, place: int, slot: int, first: int) -> float:
        """The people at `place` summed over slot `slot`'s cells from `first` on."""
        if self.sums is not None:
            return float(self.sums[place, slot, first])
        return float(self.people[place, slot, first:].sum())


def exact_sums(people: GridTable | None, terms: int) -> bool:
    """Whether every sum of up to `terms` values of `people` is exact in float64 in any
    order: whole counts >= 0 (no -0.0) whose `terms`-fold maximum is below 2**53."""
    if people is None:
        return False
    values = np.asarray(people.values, dtype=np.float64)
    whole = bool(np.all(values == np.floor(values))) and not np.signbit(values).any()
    return whole and float(values.max(initial=0.0)) * terms < 2.0**53


def suffix_sums(people: np.ndarray) -> np.ndarray:
    """people[..., c:].sum() at [..., c], c = 0 .. cells (0 there), read-only; exact only
    where `exact_sums` holds (a running sum adds in another order than `np.sum`)."""
    sums = np.zeros((*people.shape[:-1], people.shape[-1] + 1))
    sums[..., :-1] = np.cumsum(people[..., ::-1], axis=-1)[..., ::-1]
    return readonly(sums)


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
    - "time": `Box(-1, 1, (4,))`, cos/sin of the local time of day and of week at the slot start;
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
    `chronoenv compare` runs its "terminal" task with (by default a shift 08:00-18:00 local time on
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
    - v0, later: "time" reads the world's local clock (before: UTC time, which differed in
      world folders of other zones; the catalog's worlds are UTC).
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
        self._exact_sums = exact_sums(self.world.people_table, cells)
        self._shifts: dict[float, ShiftTables] = {}
        shift_cells = len(self.world.nodes) * self._n_slots * cells
        self._max_shifts = max(1, SHIFT_CACHE_CELLS // shift_cells)
        self._spaces()
        self._shift = self._shift_tables(float(self.shift_starts[0]))  # until the first reset

    def shift_bound(self, start_time: float) -> float:
        """The most people a shift from `start_time` can serve: per slot, the truth's mean
        people over the slot's clock cells at the busiest place, summed over the slots (a
        robot that is already there and never travels earns it)."""
        people = self._shift_tables(start_time).people[self.start_nodes]
        return float(people.mean(axis=2).max(axis=0).sum())

    def _shift_tables(self, start_time: float) -> ShiftTables:
        """The tables of the shift from `start_time`, kept for the next episodes that start
        then (the oldest dropped beyond `SHIFT_CACHE_CELLS`)."""
        shift = self._shifts.get(start_time)
        if shift is None:
            shift = self._build_shift(start_time)
            if len(self._shifts) >= self._max_shifts:
                del self._shifts[next(iter(self._shifts))]
            self._shifts[start_time] = shift
        return shift

    def _build_shift(self, start_time: float) -> ShiftTables:
        # the slots' starts and the shift's end (the observation after the last slot)
        starts = start_time + self._slot_seconds * np.arange(self._n_slots + 1)
        cells = starts[:-1, None] + self._cell_offsets[None, :]
        nodes = np.arange(len(self.world.nodes))[:, None, None]
        people = readonly(self.world.people(nodes, cells[None, :, :]))
        slot_bins = self.forecast.grid.index(starts + 0.5 * self._slot_seconds, clip=True)
        # `starts` are the slot starts as `sim_time` gives them (the same sums, bit for bit)
        time = self.clock.features[[self.clock.cell(t) for t in starts.tolist()]]
        progress = (np.arange(self._n_slots + 1) / self._n_slots)[:, None].astype(np.float32)
        rows = np.concatenate((time, progress, self.places.people_obs[slot_bins]), axis=1)
        sums = suffix_sums(people) if self._exact_sums else None
        return ShiftTables(cells.tolist(), people, sums, readonly(rows))

    @property
    def sim_time(self) -> float:
        """The start of the current slot (the shift's end after the last one)."""
        return self._shift_start + self._slot * self._slot_seconds

    def _task_spaces(self, n_nodes: int) -> dict[str, spaces.Box]:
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
        self._shift_start, self._slot = start_time, 0
        self._shift = self._shift_tables(start_time)

    def _visit(self, place: int, travel: float) -> Visit:
        slot = self._slot
        cells = self._shift.cells[slot]
        # the cells from the arrival on (times rise along a slot)
        first = bisect_left(cells, cells[0] + travel)
        served_people = self._shift.served(place, slot, first) / len(cells)
        reward = served_people - self.settings.travel_cost_per_second * travel
        self._slot = slot + 1
        done = self._slot == self._n_slots
        return Visit(
            reward, self._slot_seconds, done, False, {"people": served_people, "travel": travel}
        )

    def _float_buffer(self) -> np.ndarray:
        pieces = self._shift.rows[self._slot], self._travel_obs[self._node]
        return np.concatenate(pieces, dtype=np.float32, casting="same_kind")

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
