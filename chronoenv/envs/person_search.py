"""PersonSearch: find a person who moves between places by the time of day."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from gymnasium import spaces

from chronoenv.core.world import World
from chronoenv.envs.common import (
    fitting_starts,
    local_label,
    option,
    readonly,
    shading_label,
)
from chronoenv.envs.env_task import EnvTask
from chronoenv.envs.place_env import PlaceEnv, Visit, place_start_nodes, scalar_bin
from chronoenv.envs.settings import EpisodeSettings
from chronoenv.tasks.search import SearchTask
from chronoenv.utils.checks import integer, positive_number

SEARCH = SearchTask()

TASK = EnvTask.of(
    SEARCH,
    "chronoenv/PersonSearch-v0",
    "chronoenv.envs.person_search:PersonSearchEnv",
)


@dataclass(frozen=True, kw_only=True)
class SearchSettings(EpisodeSettings):
    """PersonSearch's keys, checked (see `PersonSearchEnv`): those of `EpisodeSettings`
    (an episode is a search) and its own; defaults: `TASK`'s settings and the fields'
    defaults.

    Attributes
    ----------
    look_seconds : float
        Seconds of a look at a place.
    person_seed : int
        The generated person's seed (the synthetic world only).
    """

    look_seconds: float
    person_seed: int = 0

    @classmethod
    def from_config(cls, config: Mapping) -> SearchSettings:
        return cls(
            **cls.episode_fields(config),
            look_seconds=option(config, "look_seconds", positive_number),
            person_seed=person_seed(config),
        )


def person_seed(config: Mapping) -> int:
    """config["person_seed"] as an int, else ValueError."""
    return option(config, "person_seed", integer)


class PersonSearchEnv(PlaceEnv):
    """Find a person who moves between the places of a map as recorded (or generated).

    ## Description
    Each step the robot goes to a place (node), taking the expected travel time (the fastest
    path over the truth's expected attempt durations,
    `chronoenv.envs.place_env.expected_travel_times`), and looks for `look_seconds`. The
    person is found when the truth has them at that place at the arrival (`World.people` >
    0). The robot sees the configured predictor's forecast of presence per place, never the
    truth (unless the predictor is "oracle").
    With "world": "synthetic" (the default) the person is
    `chronoenv.data.synthetic_person.synthetic_person_world` of the built-in office (seed
    `person_seed`); with a recorded presence world ("aruba", "witham_activity",
    "brayford") the recorded person; with any world that has a people process, anyone at a
    place counts.

    ## Action Space
    `Discrete(n_nodes)`: the place to visit (the current node: look again). A place no path
    leads to is invalid: the robot looks where it is and pays `invalid_action_penalty`.
    `info["action_mask"]` / `action_masks()` mark the valid ones. Anything not in the space
    (1.7, "0", n_nodes) raises ValueError.

    ## Observation Space
    A flat `Dict`:
    - "node": `Discrete(n_nodes)`;
    - "time": `Box(-1, 1, (4,))`, cos/sin of the local time of day and of week (per clock cell);
    - "presence": `Box(0, 1, (n_nodes,))`, the forecast people per place now, divided by
      the forecast's largest value;
    - "travel": `Box(0, 1, (n_nodes,))`, travel seconds to each place over `time_budget`;
    - "since_visit": `Box(0, 1, (n_nodes,))`, seconds since the robot last looked at each
      place in this episode over `time_budget` (1 for never);
    - "action_mask": `MultiBinary(n_nodes)`.

    ## Rewards
    `-reward_scale * seconds` of the step (travel + look; by default minus minutes), minus
    `invalid_action_penalty` for an invalid action.

    ## Starting State
    `reset(seed, options)` with options "start_time" (unix s inside the act part) and
    "start_node". Unset ones are drawn from `np_random`: the time uniformly among the act
    part's clock cells in the start window ("start_hours" on "start_days") at which someone
    is present somewhere and that leave `time_budget`, the node uniformly.

    ## Episode End
    Terminated when the person is found. Truncated when `time_budget` seconds have passed,
    when the act part ends, or after `max_steps` steps. A step after the end raises
    `chronoenv.envs.common.ResetNeeded` (Gymnasium's `ResetNeeded`).

    ## Task Cost
    Seconds until the person is found; the whole `time_budget` if never. Searches start on
    weekdays between 08:00 and 18:00 local time.

    ## Arguments
    `gymnasium.make("chronoenv/PersonSearch-v0", config={...})` with the base keys of
    `ChronoEnv` and the keys of `SearchSettings`; `PersonSearchEnv.default_config()` gives
    every default. The task's keys and their defaults are `TASK.settings`, the ones
    `chronoenv compare` runs its "search" task with (by default searches of an hour that
    start on weekdays 08:00-18:00 local time).
    Config keys may also be keyword arguments, merged over `config` (a key given both
    ways is a ValueError): `gymnasium.make("chronoenv/PersonSearch-v0", world="PATH",
    predictor="hist")`.

    `info` holds "sim_time", "duration", "action_mask", after a step "found", and at the
    episode's end "is_success" (the person was found).

    ## Version History
    - v0: searches start on weekdays 08:00-18:00 local time ("start_hours", "start_days"; before:
      any time someone is present), as in the compare task "search";
      `info["is_success"]` at the end.
    - v0, later: "time" reads the world's local clock (before: UTC time, which differed in
      world folders of other zones; the catalog's worlds are UTC).
    """

    task = TASK
    settings_class = SearchSettings

    def __init__(
        self, config: Mapping | None = None, render_mode: str | None = None, **config_keys: Any
    ):
        super().__init__(config, render_mode, **config_keys)
        self.settings = SearchSettings.from_config(self.config)
        self.start_nodes = place_start_nodes(self.world, "start_node")
        self.start_times = self._start_times()
        if self.world.people_table is None:  # for the type: _start_times raised already
            raise ValueError(f"world {self.world.name!r} has no people process")
        truth = self.world.people_table
        self._truth_grid = truth.grid
        self._present = readonly(truth.values > 0)  # (n_nodes, bins): someone is there
        self._travel_obs = self.places.travel_obs(self.settings.time_budget)
        self._last_look = np.full(len(self.world.nodes), -np.inf)
        self._time, self._deadline = 0.0, -np.inf
        self._steps = 0
        self._spaces()

    def _task_world(self, world: World) -> World:
        options = {"person_seed": person_seed(self.config)}
        return super()._task_world(SEARCH.task_world(world, str(self.config["world"]), options))

    def _start_times(self) -> np.ndarray:
        """Clock-cell times in the start window at which someone is present and
        `time_budget` still fits."""
        clock, settings = self.clock, self.settings
        people = self.world.people(np.arange(len(self.world.nodes))[:, None], clock.times)
        fits = fitting_starts(clock.times, clock, settings.start_window, settings.time_budget)
        candidates = clock.times[(people.sum(axis=0) > 0) & fits]
        if candidates.size == 0:
            raise ValueError(
                f"world {self.world.name!r} has no act-part time with someone present in the "
                f"start window ({self.settings.start_window}) that leaves "
                f"config['time_budget'] = {self.settings.time_budget} s"
            )
        return readonly(candidates)

    @property
    def sim_time(self) -> float:
        return self._time

    def _task_spaces(self, n_nodes: int) -> dict[str, spaces.Box]:
        unit = spaces.Box(0.0, 1.0, (n_nodes,), np.float32)
        return {"presence": unit, "travel": unit, "since_visit": unit}

    def _begin(self, start_time: float) -> None:
        self._time = start_time
        self._deadline = self.clock.deadline(start_time, self.settings.time_budget)
        self._steps = 0
        self._last_look[:] = -np.inf

    def _visit(self, place: int, travel: float) -> Visit:
        settings = self.settings
        arrival = self._time + travel
        # `World.people` > 0 at one place and time (arrival is never before the act part)
        found = arrival < self.clock.end and bool(
            self._present[place, scalar_bin(self._truth_grid, arrival, clip=False)]
        )
        duration = travel + settings.look_seconds
        self._last_look[place] = arrival
        self._time += duration
        self._steps += 1
        truncated = not found and (
            self._time >= self._deadline or self._steps >= settings.max_steps
        )
        reward = -settings.reward_scale * duration
        return Visit(reward, duration, found, truncated, {"found": found})

    def _float_buffer(self) -> np.ndarray:
        t = self._time
        floats = np.empty(self._n_floats, np.float32)
        fill_search_floats(
            floats,
            self.clock.features,
            self.clock.cell(t),
            self.places.people_obs,
            scalar_bin(self.forecast.grid, t, clip=True),
            self._travel_obs,
            self._node,
            self._last_look,
            t,
            self.settings.time_budget,
        )
        return floats

    def _render_scene(self) -> dict:
        t = min(self._time, np.nextafter(self.clock.end, -np.inf))
        b = self.forecast.grid.index(t, clip=True)
        return {
            "node_values": self.places.people[:, b],
            "robot": self._node,
            "title": (
                f"{self.world.name}  {local_label(t, self.world.timezone)}\n"
                f"{shading_label('people', self.forecast.model)}"
            ),
        }


@numba.njit(cache=True)
def fill_search_floats(
    floats: np.ndarray,
    time: np.ndarray,
    cell: int,
    presence: np.ndarray,
    bin_: int,
    travel: np.ndarray,
    node: int,
    last_look: np.ndarray,
    t: float,
    budget: float,
) -> None:
    """Write PersonSearch's float entries at time `t` into `floats` (float32): the rows
    `time[cell]`, `presence[bin_]`, `travel[node]` (float32 tables, indices in range) and
    "since_visit", min(t - last_look, budget) / budget per place computed in float64 and
    rounded to float32 (1 for never: -inf). The tables go in whole: a row view made per
    step costs more than passing an index."""
    n_time, n_nodes = time.shape[1], last_look.shape[0]
    floats[:n_time] = time[cell]
    floats[n_time : n_time + n_nodes] = presence[bin_]
    floats[n_time + n_nodes : n_time + 2 * n_nodes] = travel[node]
    since = n_time + 2 * n_nodes
    for place in range(n_nodes):
        floats[since + place] = min(t - last_look[place], budget) / budget
