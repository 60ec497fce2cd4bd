"""PersonSearch: find a person who moves between places by the time of day."""

from __future__ import annotations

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
    positive_int,
    positive_number,
    readonly,
    reset_options,
    time_option,
    utc_label,
    window_option,
)
from chronoenv.envs.tasks import SEARCH
from chronoenv.timegrid import TimeWindow
from chronoenv.world import World
from chronoenv.worlds import SYNTHETIC, with_synthetic_person


@dataclass(frozen=True)
class SearchSettings:
    """PersonSearch's checked configuration values (see `PersonSearchEnv`)."""

    time_budget: float
    look_seconds: float
    reward_scale: float
    invalid_action_penalty: float
    max_steps: int
    start_window: TimeWindow

    @classmethod
    def from_config(cls, config: Mapping) -> SearchSettings:
        return cls(
            time_budget=positive_number(config, "time_budget"),
            look_seconds=positive_number(config, "look_seconds"),
            reward_scale=positive_number(config, "reward_scale"),
            invalid_action_penalty=non_negative_number(config, "invalid_action_penalty"),
            max_steps=positive_int(config, "max_steps"),
            start_window=window_option(config, "start_hours", "start_days"),
        )


class PersonSearchEnv(ChronoEnv):
    """Find a person who moves between the places of a map as recorded (or generated).

    ## Description
    Each step the robot goes to a place (node), taking the expected travel time (the
    fastest path over the truth's expected attempt durations, `expected_travel_times`),
    and looks for `look_seconds`. The person is found when the truth has them at that
    place at the arrival (`World.people` > 0). The robot sees the configured predictor's
    forecast of presence per place, never the truth (unless the predictor is "oracle").
    With "world": "synthetic" (the default) the person is
    `chronoenv.data.synthetic_person.synthetic_person_world` of the built-in office (seed
    `person_seed`); with a recorded presence world ("aruba", "witham_activity",
    "brayford") the recorded person; with any world that has a people process, anyone at a
    place counts.

    ## Action Space
    `Discrete(n_nodes)`: the place to visit (the current node: look again). A place no path
    leads to is invalid: the robot looks where it is and pays `invalid_action_penalty`.
    `info["action_mask"]` / `action_masks()` mark the valid ones.

    ## Observation Space
    A flat `Dict`:
    - "node": `Discrete(n_nodes)`;
    - "time": `Box(-1, 1, (4,))`, cos/sin of the time of day and of week (per clock cell);
    - "presence": `Box(0, 1, (n_nodes,))`, the forecast people per place now, divided by
      the forecast's largest value;
    - "travel": `Box(0, 1, (n_nodes,))`, travel seconds to each place over `time_budget`;
    - "since_visit": `Box(0, 1, (n_nodes,))`, seconds since the robot last looked at each
      place in this episode over `time_budget` (1 for never);
    - "action_mask": `MultiBinary(n_nodes)`.

    ## Rewards
    `-reward_scale * seconds` of the step (travel + look; default scale 1/60: minus
    minutes), minus `invalid_action_penalty` for an invalid action.

    ## Starting State
    `reset(seed, options)` with options "start_time" (unix s inside the act part) and
    "start_node". Unset ones are drawn from `np_random`: the time uniformly among the act
    part's clock cells in the start window ("start_hours" on "start_days"; by default
    weekdays 08:00-18:00 UTC) at which someone is present somewhere and that leave
    `time_budget`, the node uniformly.

    ## Episode End
    Terminated when the person is found. Truncated when `time_budget` seconds have passed,
    when the act part ends, or after `max_steps` steps.

    ## Arguments
    `gymnasium.make("chronoenv/PersonSearch-v0", config={...})` with the base keys of
    `ChronoEnv` and "time_budget" (3600 s), "look_seconds" (30), "reward_scale" (1/60),
    "invalid_action_penalty" (1.0), "max_steps" (1000), "start_hours" ((8, 18): UTC hours
    [first, last) within which drawn searches start; None: any hour), "start_days"
    ("weekdays" or "all") and "person_seed" (0; the synthetic world only). The task's
    entries are `chronoenv.envs.tasks.SEARCH.settings`, the ones `chronoenv compare` runs
    its "search" task with; the task cost is SEARCH's.

    `info` holds "sim_time", "duration", "action_mask", and after a step "found".

    ## Version History
    - v0: searches start on weekdays 08:00-18:00 UTC ("start_hours", "start_days"; before:
      any time someone is present), as in the compare task "search".
    """

    task = SEARCH

    def __init__(self, config: Mapping | None = None, render_mode: str | None = None):
        super().__init__(config, render_mode)
        self.settings = SearchSettings.from_config(self.config)
        self.places = PlaceTables.of(self.world, self.forecast)
        self.start_times = self._start_times()
        n_nodes = len(self.world.nodes)
        self.action_space = spaces.Discrete(n_nodes)
        unit = spaces.Box(0.0, 1.0, (n_nodes,), np.float32)
        self.observation_space = spaces.Dict(
            {
                "node": spaces.Discrete(n_nodes),
                "time": spaces.Box(-1.0, 1.0, (TIME_FEATURES,), np.float32),
                "presence": unit,
                "travel": unit,
                "since_visit": unit,
                "action_mask": spaces.MultiBinary(n_nodes),
            }
        )
        self._travel_obs = self.places.travel_obs(self.settings.time_budget)
        self._last_look = np.full(n_nodes, -np.inf)
        self._time, self._deadline = 0.0, -np.inf
        self._node = self._steps = 0
        self._mask = self.places.mask[0]

    @classmethod
    def default_config(cls) -> dict:
        return {
            **super().default_config(),
            **SEARCH.settings,
            "reward_scale": 1 / 60,
            "invalid_action_penalty": 1.0,
            "person_seed": 0,
        }

    def _task_world(self, world: World) -> World:
        if isinstance(self.config["world"], str) and self.config["world"] == SYNTHETIC:
            seed = self.config["person_seed"]
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
                raise ValueError(f"config['person_seed'] must be an integer, got {seed!r}")
            return with_synthetic_person(world, int(seed))
        return world

    def _start_times(self) -> np.ndarray:
        """Clock-cell times in the start window at which someone is present and
        `time_budget` still fits."""
        clock = self.clock
        people = self.world.people(np.arange(len(self.world.nodes))[:, None], clock.times)
        fits = clock.times + self.settings.time_budget <= clock.end
        inside = self.settings.start_window.contains(clock.times)
        candidates = clock.times[(people.sum(axis=0) > 0) & fits & inside]
        if candidates.size == 0:
            raise ValueError(
                f"world {self.world.name!r} has no act-part time with someone present in the "
                f"start window ({self.settings.start_window}) that leaves "
                f"config['time_budget'] = {self.settings.time_budget} s"
            )
        return readonly(candidates)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = reset_options(options, ("start_time", "start_node"), type(self).__name__)
        u_time, u_node = self.np_random.random(2)
        if "start_time" in options:
            start = time_option(options["start_time"], self.clock)
        else:
            start = float(self.start_times[int(u_time * self.start_times.size)])
        if "start_node" in options:
            self._node = node_option(self.world, options["start_node"], "start_node")
        else:
            self._node = int(u_node * len(self.world.nodes))
        self._time = start
        self._deadline = min(start + self.settings.time_budget, self.clock.end)
        self._steps = 0
        self._last_look[:] = -np.inf
        observation = self._observation()
        return observation, self._info(start, 0.0, self._mask.copy())

    def step(self, action):
        settings = self.settings
        if not self._time < self._deadline:
            raise RuntimeError("step() outside an episode: call reset() first")
        a = int(action)
        if not 0 <= a < self.action_space.n:
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        invalid = not self._mask[a]
        place = self._node if invalid else a
        travel = float(self.places.travel[self._node, place])
        arrival = self._time + travel
        found = arrival < self.clock.end and bool(self.world.people([place], [arrival])[0] > 0)
        duration = travel + settings.look_seconds
        reward = -settings.reward_scale * duration
        if invalid:
            reward -= settings.invalid_action_penalty
        self._node = place
        self._last_look[place] = arrival
        self._time += duration
        self._steps += 1
        truncated = not found and (
            self._time >= self._deadline or self._steps >= settings.max_steps
        )
        observation = self._observation()
        info = self._info(self._time, duration, self._mask.copy())
        info["found"] = found
        return observation, reward, found, truncated, info

    def _observation(self) -> dict:
        t = self._time
        cell = min(self.clock.cell(t), self.clock.count - 1)
        b = self.forecast.grid.index(t, clip=True)
        self._mask = self.places.mask[self._node]
        since = np.minimum((t - self._last_look) / self.settings.time_budget, 1.0)
        return {
            "node": self._node,
            "time": self.clock.features[cell].copy(),
            "presence": self.places.people_obs[b].copy(),
            "travel": self._travel_obs[self._node].copy(),
            "since_visit": since.astype(np.float32),
            "action_mask": self._mask.copy(),
        }

    def _render_scene(self) -> dict:
        t = min(self._time, np.nextafter(self.clock.end, -np.inf))
        b = self.forecast.grid.index(t, clip=True)
        return {
            "node_values": self.forecast.people[:, b],
            "robot": self._node,
            "title": f"{self.world.name}  {utc_label(t)}\n{self.forecast.model}",
        }
