"""The base of the tasks that send a robot from place to place (nodes) by expected travel
times: it owns `reset` and `step`, a task fills the hooks (MiniGrid's pattern).

Each step the robot picks a node; a node no path leads to is invalid (the robot stays and
pays `invalid_action_penalty`). The base checks the action against the action space, moves
the robot, asks the task what the visit brought (`_visit`), and ends the episode as the
task says, with `info["is_success"]` at its end. A step after the end raises `ResetNeeded`.

Sizes are capped when the env is made, before its forecast and tables are built
(`check_place_sizes`): at most MAX_PLACES nodes (the travel table is nodes x nodes) and at
most MAX_PLACE_CELLS nodes x forecast bins (the people tables, one float per cell).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, ClassVar, NamedTuple

import networkx as nx
import numpy as np
from gymnasium import spaces

from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import World
from chronoenv.data.worlds import derived, derived_for
from chronoenv.envs import common
from chronoenv.envs.common import ChronoEnv
from chronoenv.utils.checks import positive_number

START_OPTIONS = ("start_time", "start_node")
MAX_PLACES = 4096  # a travel table of 128 MiB
MAX_PLACE_CELLS = 2**26  # people tables of 512 MiB (float64) and 256 MiB (float32)

__all__ = [
    "MAX_PLACES",
    "MAX_PLACE_CELLS",
    "PlaceEnv",
    "PlaceTables",
    "Visit",
    "check_place_sizes",
    "expected_travel_times",
    "place_start_nodes",
    "scalar_bin",
]


def check_place_sizes(world: World, forecast_step: float) -> None:
    """ValueError when the place tables of `world` with forecast bins of `forecast_step`
    seconds would be over the caps (MAX_PLACES nodes, MAX_PLACE_CELLS nodes x bins)."""
    n_nodes = len(world.nodes)
    if n_nodes > MAX_PLACES:
        raise ValueError(
            f"world {world.name!r} has {n_nodes} places, over the cap of {MAX_PLACES} for the "
            "place tasks (their travel table is places x places)"
        )
    start, end = world.act_span
    bins = (end - start) / forecast_step  # a float: no overflow for a tiny step
    if n_nodes * bins > MAX_PLACE_CELLS:
        raise ValueError(
            f"config['forecast_step'] {forecast_step:g} s gives world {world.name!r} "
            f"{n_nodes} places x {math.ceil(bins)} bins, over the cap of {MAX_PLACE_CELLS} "
            "cells of a place table: use a larger forecast_step"
        )


def expected_travel_times(world: World) -> np.ndarray:
    """(n_nodes, n_nodes) seconds of the fastest path between nodes (inf where none).

    Each edge weighs its truth's expected attempt duration (`World.expected_traversal`)
    averaged over the act part's whole hours: the static travel time of tasks that move
    between places without modelling every attempt. Read-only; computed once per world.
    """

    def build() -> np.ndarray:
        start, end = world.act_span
        hours = np.arange(start, end, 3600.0)
        edges = np.arange(len(world.edges))
        _, duration = world.expected_traversal(edges[:, None], hours[None, :])
        graph = nx.DiGraph()
        graph.add_nodes_from(range(len(world.nodes)))
        for (u, v), seconds in zip(world.edges, duration.mean(axis=1), strict=True):
            graph.add_edge(world.node_index[u], world.node_index[v], seconds=float(seconds))
        matrix = nx.floyd_warshall_numpy(graph, nodelist=range(len(world.nodes)), weight="seconds")
        return common.readonly(np.asarray(matrix, dtype=np.float64))

    return derived(world, "travel times", build)


def scalar_bin(grid: TimeGrid, t: float, clip: bool) -> int:
    """`grid.index(t, clip)` of a finite float `t` (a step's one query) without its
    argument checks; outside the grid without `clip`, its ValueError."""
    b = math.floor((t - grid.start) / grid.step)
    if 0 <= b < grid.count:
        return b
    if clip:
        return 0 if b < 0 else grid.count - 1
    return grid.index(t)


def place_start_nodes(world: World, field: str | None) -> np.ndarray:
    """The nodes a place task's episodes start at, read-only: those `world.task_nodes`
    allows for `field` ("start_node", "terminal_nodes"), or every node (also for None)."""
    allowed = None if field is None else world.task_node_indices(field)
    if allowed is None:
        allowed = np.arange(len(world.nodes), dtype=np.int64)
    return common.readonly(allowed)


@dataclass(frozen=True, eq=False)
class PlaceTables:
    """The tables of tasks that move between places (nodes) by expected travel times.

    `travel[m, n]`: seconds from node m to n (`expected_travel_times`, inf where no path);
    `mask[m]`: the nodes reachable from m (itself included), int8; `people[n, b]`: the
    forecast's people table (n_nodes, n_bins); `people_obs[b]`: the
    forecast people per node in bin b divided by `people_scale`, the forecast's largest
    value, so in [0, 1] (float32). Read-only.
    """

    forecast: Forecast
    people: np.ndarray  # (n_nodes, n_bins) float64
    travel: np.ndarray  # (n_nodes, n_nodes) float64
    mask: np.ndarray  # (n_nodes, n_nodes) int8
    people_obs: np.ndarray  # (n_bins, n_nodes) float32
    people_scale: float

    @classmethod
    def of(cls, world: World, forecast: Forecast) -> PlaceTables:
        if forecast.people is None:
            raise ValueError(f"world {world.name!r} has no people process for this task")
        people = forecast.people

        return derived_for(
            world, "place tables", forecast, lambda: cls._build(world, forecast, people)
        )

    @classmethod
    def _build(cls, world: World, forecast: Forecast, people: np.ndarray) -> PlaceTables:
        travel = expected_travel_times(world)
        scale = float(people.max()) or 1.0
        people_obs = (people.T / scale).astype(np.float32)
        mask = np.isfinite(travel).astype(np.int8)
        return cls(
            forecast, people, travel, common.readonly(mask), common.readonly(people_obs), scale
        )

    def only_to(self, places: np.ndarray) -> PlaceTables:
        """These tables with every node but `places` (indices) out of reach: inf travel and
        no mask to them (the places a task may go to)."""
        closed = np.ones(self.travel.shape[0], dtype=bool)
        closed[places] = False
        travel = np.where(closed[None, :], np.inf, self.travel)
        mask = np.isfinite(travel).astype(np.int8)
        return replace(self, travel=common.readonly(travel), mask=common.readonly(mask))

    def travel_obs(self, scale: float) -> np.ndarray:
        """travel / scale clipped to [0, 1] (1 where there is no path), float32, read-only."""
        return common.readonly(np.minimum(self.travel / scale, 1.0).astype(np.float32))


class Visit(NamedTuple):
    """What a step's visit brought: its reward (before the invalid-action penalty), its
    simulated seconds, whether it ends the episode (terminated: the task is done;
    truncated: a limit), and the task's further info entries (a tuple: built every step)."""

    reward: float
    duration: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]


class PlaceEnv(ChronoEnv):
    """A task of moving between places: the base of InfoTerminal and PersonSearch.

    The observation is a flat `Dict` of "node" (`Discrete(n_nodes)`), "time" (cos/sin of
    the local time of day and of week at `sim_time`'s clock cell), the task's entries
    (`_task_spaces`, each a 1-D float32 `Box`) and "action_mask" (`MultiBinary(n_nodes)`).
    "time" and the task's entries are views of one fresh float32 buffer per step. Reset options are
    "start_time" (checked by `_check_start`) and "start_node"; unset ones are drawn from
    `np_random`, the time uniformly among `start_times`, the node uniformly among
    `start_nodes` (every node, unless the task narrows it: `place_start_nodes`). A task sets
    `settings` (with `invalid_action_penalty`), `start_times` and `_travel_obs` in its
    `__init__` before calling `_spaces()`, and fills the hooks.
    """

    settings: Any  # the task's Settings, with `invalid_action_penalty`
    places: PlaceTables
    start_times: np.ndarray
    start_nodes: np.ndarray
    _travel_obs: np.ndarray
    _float_slices: list[tuple[str, slice]]  # by `_spaces`
    _n_floats: int  # by `_spaces`: the size of an observation's float buffer
    _reset_options: ClassVar[tuple[str, ...]] = START_OPTIONS

    def __init__(
        self, config: Mapping | None = None, render_mode: str | None = None, **config_keys: Any
    ):
        super().__init__(config, render_mode, **config_keys)
        self.places = PlaceTables.of(self.world, self.forecast)
        self.start_nodes = place_start_nodes(self.world, None)
        self._node = 0
        self._running = False
        self._mask = self.places.mask[0]

    def _task_world(self, world: World) -> World:
        """`world`, once its place tables are known to fit the caps (before the forecast
        is built)."""
        check_place_sizes(world, common.option(self.config, "forecast_step", positive_number))
        return world

    def _spaces(self) -> None:
        """Set the action and observation spaces (after the task's tables exist), and where
        each float entry lies in an observation's buffer."""
        n_nodes = len(self.world.nodes)
        self.action_space = spaces.Discrete(n_nodes)
        floats = {
            "time": spaces.Box(-1.0, 1.0, (common.TIME_FEATURES,), np.float32),
            **self._task_spaces(n_nodes),
        }
        self.observation_space = spaces.Dict(
            {"node": spaces.Discrete(n_nodes), **floats, "action_mask": spaces.MultiBinary(n_nodes)}
        )
        self._float_slices, start = [], 0
        for name, space in floats.items():
            self._float_slices.append((name, slice(start, start + space.shape[0])))
            start += space.shape[0]
        self._n_floats = start

    @property
    @abstractmethod
    def sim_time(self) -> float:
        """The current simulated time (unix s)."""

    @abstractmethod
    def _task_spaces(self, n_nodes: int) -> dict[str, spaces.Box]:
        """The task's observation entries and their spaces (1-D float32 boxes)."""

    @abstractmethod
    def _float_buffer(self) -> np.ndarray:
        """A fresh float32 buffer of the observation's float entries now, laid out as
        `_float_slices` says: "time" then the task's in the order of `_task_spaces`."""

    @abstractmethod
    def _begin(self, start_time: float) -> None:
        """Start the task's episode state at `start_time`."""

    @abstractmethod
    def _visit(self, place: int, travel: float) -> Visit:
        """Go to `place` (`travel` seconds away) and say what it brought."""

    def _check_start(self, start_time: float) -> None:
        """Raise ValueError for a "start_time" option the task cannot start at."""

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = common.reset_options(options, self._reset_options, type(self).__name__)
        u_time, u_node = self.np_random.random(2)
        if "start_time" in options:
            start = common.time_option(options["start_time"], self.clock)
            self._check_start(start)
        else:
            start = float(common.uniform_pick(self.start_times, u_time))
        if "start_node" in options:
            self._node = common.node_option(self.world, options["start_node"], "start_node")
        else:
            self._node = int(common.uniform_pick(self.start_nodes, u_node))
        self._begin(start)
        self._running = True
        observation = self._observation()
        return observation, self._info(start, 0.0, self._mask.copy())

    def step(self, action):
        if not self._running:
            raise common.ResetNeeded(
                "step() after the episode ended or before reset(): call reset()"
            )
        a = common.check_action(self.action_space, action)
        invalid = not self._mask[a]
        node = self._node
        place = node if invalid else a
        travel = float(self.places.travel[node, place])
        reward, duration, terminated, truncated, visit_info = self._visit(place, travel)
        if invalid:
            reward -= self.settings.invalid_action_penalty
        self._node = place
        self._running = not (terminated or truncated)
        observation = self._observation()
        info = self._info(self.sim_time, duration, self._mask.copy())
        info.update(visit_info)
        if not self._running:
            info["is_success"] = terminated
        return observation, reward, terminated, truncated, info

    def _observation(self) -> dict:
        self._mask = mask = self.places.mask[self._node]
        floats = self._float_buffer()
        observation: dict[str, Any] = {"node": self._node}
        for name, where in self._float_slices:
            observation[name] = floats[where]
        observation["action_mask"] = mask.copy()
        return observation
