"""TaskDay: a working day of tasks with time windows and priorities on a topological map."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from gymnasium import spaces
from numba.experimental import structref

from chronoenv.core.timegrid import DAY as DAY_SECONDS
from chronoenv.core.timegrid import HOUR, TimeWindow
from chronoenv.core.world import World
from chronoenv.envs.common import (
    TIME_FEATURES,
    ChronoEnv,
    ResetNeeded,
    check_action,
    daily_starts,
    local_label,
    node_option,
    option,
    readonly,
    reset_options,
    time_option,
    uniform_pick,
    window_option,
)
from chronoenv.envs.compiled_state import KernelHolder, StateProxy, StateType, machine_code
from chronoenv.envs.env_task import EnvTask
from chronoenv.envs.goal_times import forecast_planner
from chronoenv.envs.place_env import place_start_nodes
from chronoenv.envs.settings import step_limit
from chronoenv.envs.topo_nav import (
    CHUNK_CELLS,
    EdgeTruth,
)
from chronoenv.tasks.day import DayScheduleTask
from chronoenv.utils.checks import non_negative_number, positive_int, positive_number
from planners.belief import EdgeBelief
from planners.td_dijkstra import (
    NO_GOAL,
    TRIP_ENDED,
    TRIP_UNREACHABLE,
    CompiledGraph,
    TimeDependentPlanner,
    TripLog,
    TripTruth,
    clock_cell,
    earliest_arrivals,
    search_graph_of,
    search_scratch,
    walk_trip_on,
)

DAY_SCHEDULE = DayScheduleTask()

TASK = EnvTask.of(
    DAY_SCHEDULE,
    "chronoenv/TaskDay-v0",
    "chronoenv.envs.task_day:TaskDayEnv",
)

TASK_FIELDS = ("node", "opens", "closes", "duration", "priority")
DAY_OPTIONS = ("start_time", "start_node", "tasks")
TASK_OBSERVATIONS = ("opens", "closes", "duration", "priority", "travel", "slack")
TASK_ROWS = len(TASK_OBSERVATIONS)
OBSERVATION_KEYS = (
    "node",
    "time",
    "day_elapsed",
    *(f"task_{name}" for name in TASK_OBSERVATIONS),
    "action_mask",
)
# Attempts of one trip on the truth before the robot gives up on it (a door that never opens
# under a forecast that says it will): far more than any trip of the day needs.
MAX_TRIP_ATTEMPTS = 500
# `_day_step`'s status when the attempt log has no room for a whole trip (nothing changed:
# grow the log and call again); its other statuses are `walk_trip_on`'s.
TRIP_NEEDS_ROOM = 3
# The day's scalars in `DayState.clock` (float64): the robot's time, the day's start and
# end, the current step's start, its reward so far and the priority missed so far.
TIME, START, DAY_END, STEP_START, REWARD, MISSED = range(6)
# ... and in `DayState.counts` (int64): the robot's node, the log's filled rows, the steps
# taken, the task whose trip is under way (-1: none) and the trip's rounds left.
NODE, LOGGED, STEPS, PENDING, TRIES = range(5)


@dataclass(frozen=True)
class DaySettings:
    """TaskDay's keys, checked (see `TaskDayEnv`); defaults: `TASK`'s settings and the fields'
    defaults. Times in the config are hours and minutes; the properties give seconds.

    Attributes
    ----------
    n_tasks : int
    start_hour : float
        Hour of the world's local day the working day starts.
    day_hours : float
        Length of the working day.
    window_hours : (float, float)
        Range of the tasks' window lengths.
    task_minutes : (float, float)
        Range of the tasks' durations.
    max_priority : int
        Priorities are drawn from 1..max_priority.
    start_days : str
        "weekdays" or "all": the days a working day may fall on.
    wait_seconds : float
        Seconds the wait action (and an invalid action) takes.
    max_steps : int
        Steps a day may last, at most `chronoenv.envs.settings.MAX_STEPS`.
    invalid_action_penalty : float
    """

    n_tasks: int
    start_hour: float
    day_hours: float
    window_hours: tuple[float, float]
    task_minutes: tuple[float, float]
    max_priority: int
    start_days: str
    wait_seconds: float
    max_steps: int
    invalid_action_penalty: float = 1.0

    @classmethod
    def from_config(cls, config: Mapping) -> DaySettings:
        start_hour = option(config, "start_hour", non_negative_number)
        day_hours = option(config, "day_hours", positive_number)
        if start_hour + day_hours > DAY_SECONDS / HOUR:
            raise ValueError(
                f"config['start_hour'] {start_hour} + config['day_hours'] must end by midnight"
            )
        window = _range(config, "window_hours")
        if window[1] > day_hours:
            raise ValueError("config['window_hours'] must lie within the day (day_hours)")
        window_option(config, None, "start_days")  # checks the days
        return cls(
            n_tasks=option(config, "n_tasks", positive_int),
            start_hour=start_hour,
            day_hours=day_hours,
            window_hours=window,
            task_minutes=_range(config, "task_minutes"),
            max_priority=option(config, "max_priority", positive_int),
            start_days=config["start_days"],
            wait_seconds=option(config, "wait_seconds", positive_number),
            invalid_action_penalty=option(config, "invalid_action_penalty", non_negative_number),
            max_steps=option(config, "max_steps", step_limit),
        )

    @property
    def day_seconds(self) -> float:
        return self.day_hours * HOUR

    @property
    def window_seconds(self) -> tuple[float, float]:
        return self.window_hours[0] * HOUR, self.window_hours[1] * HOUR

    @property
    def task_seconds(self) -> tuple[float, float]:
        return self.task_minutes[0] * 60.0, self.task_minutes[1] * 60.0

    @property
    def start_window(self) -> TimeWindow:
        return TimeWindow.of(None, self.start_days)


def _range(config: Mapping, key: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in config[key])
    except (TypeError, ValueError):
        raise ValueError(f"config[{key!r}] must be (low, high), got {config[key]!r}") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low <= high):
        raise ValueError(f"config[{key!r}] must satisfy 0 < low <= high, got {config[key]!r}")
    return low, high


@dataclass(frozen=True)
class DayTasks:
    """The tasks of one day as arrays (see `TaskDayEnv`'s "tasks" reset option)."""

    node: np.ndarray  # int64 node indices
    opens: np.ndarray
    closes: np.ndarray
    duration: np.ndarray
    priority: np.ndarray

    @classmethod
    def given(cls, world: World, tasks, n_tasks: int) -> DayTasks:
        """The tasks of a reset option: a sequence of n_tasks dicts with TASK_FIELDS."""
        if not isinstance(tasks, Sequence) or len(tasks) != n_tasks:
            raise ValueError(f"options['tasks'] must be a list of {n_tasks} task dicts")
        columns: dict[str, list] = {field: [] for field in TASK_FIELDS}
        for i, task in enumerate(tasks):
            if not isinstance(task, Mapping) or set(task) != set(TASK_FIELDS):
                raise ValueError(f"options['tasks'][{i}] must be a dict with keys {TASK_FIELDS}")
            columns["node"].append(node_option(world, task["node"], f"tasks[{i}].node"))
            for field in TASK_FIELDS[1:]:
                value = task[field]
                if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                    raise ValueError(f"options['tasks'][{i}][{field!r}] must be a number")
                if not math.isfinite(value):
                    raise ValueError(f"options['tasks'][{i}][{field!r}] must be finite")
                columns[field].append(float(value))
            if not (columns["closes"][-1] >= columns["opens"][-1] and columns["duration"][-1] >= 0):
                raise ValueError(f"options['tasks'][{i}]: closes before opens, or duration < 0")
            if columns["priority"][-1] <= 0:
                raise ValueError(f"options['tasks'][{i}]['priority'] must be positive")
        return cls(np.array(columns["node"], dtype=np.int64), *(
            np.array(columns[f]) for f in TASK_FIELDS[1:]
        ))  # fmt: skip

    @classmethod
    def drawn(cls, settings: DaySettings, nodes: np.ndarray, start: float, rng) -> DayTasks:
        """Tasks at nodes drawn uniformly from `nodes` (indices), windows of uniform length
        placed uniformly in the day, uniform durations and integer priorities
        1..max_priority, listed by the opening of their windows (as a day's plan reads; an
        agent then finds the next task due at a low index instead of searching all of
        them)."""
        k = settings.n_tasks
        tasks = cls(np.empty(k, np.int64), *np.empty((4, k)))
        draw_day(settings, nodes, start, rng, tasks.columns())
        return tasks

    def columns(self) -> tuple[np.ndarray, ...]:
        """The arrays in TASK_FIELDS order."""
        return self.node, self.opens, self.closes, self.duration, self.priority

    def as_dicts(self) -> list[dict]:
        """One dict per task with TASK_FIELDS."""
        return task_dicts(self.columns())


def draw_day(
    settings: DaySettings,
    nodes: np.ndarray,
    start: float,
    rng,
    out: tuple[np.ndarray, ...],
    sort: Callable | None = None,
) -> None:
    """`DayTasks.drawn`'s tasks written into `out` (arrays in TASK_FIELDS order) by `sort`:
    `_sorted_day` (None) or its machine code for these arrays' types."""
    k = settings.n_tasks
    # rng.uniform(low, high, k) is low + (high - low) * rng.random(k), value for value, so
    # one call draws the lengths' and the placements' uniforms (uniform(0, 1) is random).
    uniforms = rng.random(2 * k)
    picks = rng.integers(0, nodes.size, k)
    duration = rng.uniform(*settings.task_seconds, k)
    priority = rng.integers(1, settings.max_priority + 1, k)
    shortest, longest = settings.window_seconds
    (sort or _sorted_day)(
        (nodes, uniforms, picks, duration, priority),
        (start, shortest, longest, settings.day_seconds),
        out,
    )


def task_dicts(columns: tuple[np.ndarray, ...]) -> list[dict]:
    """One dict per task of `columns` (TASK_FIELDS order; a dict literal: no dict(zip())
    per task)."""
    rows = zip(*(column.tolist() for column in columns), strict=True)
    return [
        {"node": node, "opens": opens, "closes": closes, "duration": length, "priority": p}
        for node, opens, closes, length, p in rows
    ]


def day_nodes(world: World) -> tuple[np.ndarray, np.ndarray]:
    """(start nodes, task nodes) of a day on `world`, read-only: the world's start node, or
    every node with an edge to another; its goal nodes, or every node."""
    starts = world.task_node_indices("start_node")
    if starts is None:
        sources = {world.node_index[u] for u, v in world.edges if u != v}
        starts = np.array(sorted(sources), dtype=np.int64)
    return readonly(starts), place_start_nodes(world, "goal_nodes")


class TaskDayEnv(KernelHolder, ChronoEnv):
    """Do as much of a day's prioritised, time-windowed tasks as the map's truth allows.

    ## Description
    A working day starts at `start_hour` on a day of the act part with the robot at a node
    and `n_tasks` tasks, each at a node with a window [opens, closes], a duration and a
    priority. Each step the agent picks the next task (or waits). The robot then travels
    to the task's node on the world's truth: it follows the route the time-dependent
    planner plans on the agent's forecast, replanned after every edge attempt, waiting
    where the plan waits; attempts succeed or fail as the truth says (`EdgeTruth`, as in
    TopoNav). There it waits for the window to open and does the task if it can finish
    by the close; else the task is missed. Either way the task is then closed. This is
    the day-schedule task of `chronoenv compare` as an env; `planners.schedule_day` on
    the agent's forecast is its planner baseline.

    ## Action Space
    `Discrete(n_tasks + 1)`: action k < n_tasks does task k; action n_tasks waits
    `wait_seconds`. A task is valid while it is open and can still be done by the
    forecast (planned arrival, then the window, then the duration, before the close);
    an invalid action waits and pays `invalid_action_penalty`. `action_masks()` and
    `info["action_mask"]` mark the valid ones.

    ## Observation Space
    A flat `Dict`, per-task entries in task order, all in [0, 1] and 0 for closed tasks:
    - "node": `Discrete(n_nodes)`; "time": `Box(-1, 1, (4,))` (local time of day and week);
    - "day_elapsed": `Box(0, 1, (1,))`, the fraction of the day gone;
    - "task_opens", "task_closes": `Box(0, 1, (n_tasks,))`, seconds from now until the
      window opens / closes over the day's length (0 once past);
    - "task_duration": duration over the day; "task_priority": priority / max_priority;
    - "task_travel": the forecast travel seconds to the task's node over the day;
    - "task_slack": seconds to spare by the forecast (close - planned finish) over the
      day (0 when not feasible);
    - "action_mask": `MultiBinary(n_tasks + 1)`.

    ## Rewards
    The priority of a task done in its window, minus the step's seconds over the day's
    length, minus `invalid_action_penalty` for an invalid action. The return is thus the
    total priority minus the task cost (missed priority + the fraction of the day used).

    ## Starting State
    `reset(seed, options)` with options "start_time" (unix s inside the act part),
    "start_node" and "tasks" (n_tasks dicts with "node", "opens", "closes", "duration",
    "priority"). Unset ones are drawn from `np_random`: the day among the act part's
    days (weekdays by default, `start_days`) whose working day fits, the start node among
    nodes that reach another (`start_nodes`), the tasks by `DayTasks.drawn` at nodes of
    `goal_nodes` (listed by the opening of their windows; given tasks keep their order, so
    list them so for an agent trained on drawn days). A world's `task_nodes` (a world
    folder's `[tasks]`) set `start_nodes` to its start node and `goal_nodes` to its goals.

    ## Episode End
    Terminated when no task is valid any more (all done or out of reach by the forecast)
    or the day is over. Truncated after `max_steps` steps. The last info holds
    "is_success" (every task done), "missed_priority", "day_fraction" and "attempts" (the
    day's edge attempts: (edge, start time, seconds, success)).

    ## Task Cost
    The priority of the day's tasks not done in their windows plus the fraction of the
    working day used (`missed_priority`; one missed unit of priority weighs more than the
    whole day's time, as in `chronoenv compare`'s "schedule" task). Working days start at
    08:00 local time on weekdays and last 10 h.

    ## Arguments
    `gymnasium.make("chronoenv/TaskDay-v0", config={...})` with the base keys of
    `ChronoEnv` and the keys of `DaySettings`; `TaskDayEnv.default_config()` gives every
    default. The task's keys and their defaults are `TASK.settings`, the ones
    `chronoenv compare` runs its "schedule" task with (by default 8 tasks in a working day
    08:00-18:00 local time on a weekday).
    Config keys may also be keyword arguments, merged over `config` (a key given both
    ways is a ValueError): `gymnasium.make("chronoenv/TaskDay-v0", world="PATH",
    predictor="hist")`.

    `info` holds "sim_time", "duration" (seconds of the step, 0 at reset), "action_mask",
    "tasks" (the day's tasks as dicts) and "open_tasks" (bool per task: not yet closed).

    The task (rules, episodes, cost, planner agent) is `chronoenv.tasks.day`'s
    `DayScheduleTask`; `use_planner` sets the planner the robot's routes follow.

    ## Version History
    - v0: initial version; `info["attempts"]` at the end and `use_planner` added (the
      rules are unchanged).
    - v0, later: "time" reads the world's local clock (before: UTC time, which differed in
      world folders of other zones; the catalog's worlds are UTC).
    """

    task = TASK
    settings_class = DaySettings
    kernel_attributes = ("_state", "_day_step", "_day_observe", "_sorted_day")

    def __init__(
        self, config: Mapping | None = None, render_mode: str | None = None, **config_keys: Any
    ):
        super().__init__(config, render_mode, **config_keys)
        self.settings = DaySettings.from_config(self.config)
        self.start_nodes, self.goal_nodes = day_nodes(self.world)
        self.planner = self._own_planner = forecast_planner(self.world, self.forecast)
        settings = self.settings
        self.day_starts = daily_starts(
            self.world,
            self.clock,
            settings.start_hour,
            settings.day_seconds,
            settings.start_window,
            "working day",
        )
        k, n_nodes = self.settings.n_tasks, len(self.world.nodes)
        self.action_space = spaces.Discrete(k + 1)
        unit = spaces.Box(0.0, 1.0, (k,), np.float32)
        self.observation_space = spaces.Dict(
            {
                "node": spaces.Discrete(n_nodes),
                "time": spaces.Box(-1.0, 1.0, (TIME_FEATURES,), np.float32),
                "day_elapsed": spaces.Box(0.0, 1.0, (1,), np.float32),
                **{key: unit for key in OBSERVATION_KEYS[3:-1]},
                "action_mask": spaces.MultiBinary(k + 1),
            }
        )
        self.truth = EdgeTruth(self.world, self.clock, 1, self.settings.wait_seconds)
        # The day's attempts, `walk_trip_on`'s log, doubled when it has no room for a whole trip
        # (kept across days, so it grows a few times in an env's life).
        self._log = _trip_log(MAX_TRIP_ATTEMPTS)
        # The kernels' day's tasks (TASK_FIELDS), refilled at every reset; `tasks` copies
        # them when first asked in a day.
        self._task_columns = (np.zeros(k, np.int64), *np.zeros((4, k)))
        self._day_tasks: DayTasks | None = None
        self._open = np.zeros(k, dtype=bool)
        self._clock = np.zeros(MISSED + 1)
        self._counts = np.zeros(TRIES + 1, np.int64)
        self._counts[PENDING] = -1
        self._done = True
        self._mask = np.zeros(k + 1, dtype=np.int8)
        self._n_actions = k + 1
        self._value_parts, self._flag_parts = _value_parts(k), _flag_parts(k)
        # The buffers `_day_observe` writes, copied into each observation, and where it
        # writes its parts in them.
        self._values = np.zeros(max(part.stop for _, part in self._value_parts), np.float32)
        self._flags = np.zeros(max(part.stop for _, part in self._flag_parts), np.int8)
        self._offsets = (
            *(part.start for _, part in self._value_parts[:2]),
            *(part.start for _, part in self._flag_parts[1:]),
        )
        self._new_state()

    def _new_state(self) -> None:
        # The robot's truth as views of `self.truth`, taken here so that a copy of the env
        # (whose unpickled arrays are its own) reads and fills the arrays it holds.
        truth, clock, settings = self.truth, self.clock, self.settings
        trip_truth = (
            truth.success[0],
            truth.duration[0],
            truth.filled[0],
            clock.origin,
            clock.step,
            CHUNK_CELLS,
        )
        rules = (
            settings.day_seconds,
            settings.wait_seconds,
            settings.invalid_action_penalty,
            float(settings.max_priority),
            settings.max_steps,
        )
        self._state = state = _new_day_state(
            self.planner.compiled_values,
            trip_truth,
            tuple(self._log),
            (self._task_columns, self._open, self._mask, self.clock.features),
            (self._clock, self._counts, rules, self._offsets, self._values, self._flags),
        )
        self._day_step = machine_code(_day_step, state, 0)
        self._day_observe = machine_code(_day_observe, state)
        # `draw_day`'s sort for the types of its draws (numpy's int64 and float64 arrays).
        k = settings.n_tasks
        picks, priority = np.zeros((2, k), np.int64)
        draws = (self.goal_nodes, np.zeros(2 * k), picks, np.zeros(k), priority)
        self._sorted_day = machine_code(_sorted_day, draws, (0.0,) * 4, self._task_columns)

    @property
    def _node(self) -> int:
        return int(self._counts[NODE])

    @property
    def _time(self) -> float:
        return float(self._clock[TIME])

    @property
    def _start(self) -> float:
        return float(self._clock[START])

    @property
    def _day_end(self) -> float:
        return float(self._clock[DAY_END])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = reset_options(options, DAY_OPTIONS, type(self).__name__)
        if seed is not None:
            self.truth.forget(0)
        u_day, u_node = self.np_random.random(2)
        if "start_time" in options:
            start = time_option(options["start_time"], self.clock)
        else:
            start = float(uniform_pick(self.day_starts, u_day))
        if "start_node" in options:
            node = node_option(self.world, options["start_node"], "start_node")
        else:
            node = int(uniform_pick(self.start_nodes, u_node))
        given = None
        if "tasks" in options:
            given = DayTasks.given(self.world, options["tasks"], self.settings.n_tasks)
        # Drawn even when given, so the truth's later draws from np_random do not depend on
        # the options: a drawn day given back as options replays the same day.
        columns = self._task_columns
        draw_day(self.settings, self.goal_nodes, start, self.np_random, columns, self._sorted_day)
        if given is not None:
            for column, values in zip(columns, given.columns(), strict=True):
                column[:] = values
        self._day_tasks = given
        self._task_dicts = task_dicts(columns)  # the info's "tasks", fixed for the day
        clock, counts = self._clock, self._counts
        clock[TIME] = clock[START] = start
        clock[DAY_END] = self.clock.deadline(start, self.settings.day_seconds)
        clock[MISSED] = 0.0
        counts[NODE], counts[LOGGED], counts[STEPS], counts[PENDING] = node, 0, 0, -1
        self._open[:] = True
        self._done = False
        if self.planner.belief is not None:
            self.planner.belief.forget()
            self.planner.priced_values(start)  # the belief's tables brought to now, in place
        self._day_observe(self._state)
        return self._observation_and_info(start, node, 0.0)

    def step(self, action):
        if self._done:
            raise ResetNeeded("step() outside an episode: call reset() first")
        a = action
        if type(a) is not int or not 0 <= a < self._n_actions:  # the check's quick case
            a = check_action(self.action_space, action)
        belief = self.planner.belief
        if belief is None:
            status, chunk, reward, duration, t, node, terminated, truncated = self._day_step(
                self._state, a
            )
            if status != TRIP_ENDED:
                reward, duration, t, node, terminated, truncated = self._step_resumed(
                    a, status, chunk
                )
        else:
            reward, duration, t, node, terminated, truncated = self._step_observed(a, belief)
        observation, info = self._observation_and_info(t, node, duration)
        if terminated or truncated:
            self._end_day(t, info)
        return observation, reward, terminated, truncated, info

    def _end_day(self, t: float, info: dict) -> None:
        """Close the day at `t`: the open tasks missed, the last info's entries added."""
        self._done = True
        *_, priority = self._task_columns
        self._clock[MISSED] += float(priority[self._open].sum())
        info["missed_priority"] = self.missed_priority
        info["day_fraction"] = (t - self._start) / self.settings.day_seconds
        info["is_success"] = self.missed_priority == 0
        logged = self._counts[LOGGED]
        columns = (column[:logged].tolist() for column in self._log)
        info["attempts"] = list(zip(*columns, strict=True))

    def use_planner(self, planner: TimeDependentPlanner | None) -> None:
        """Plan the robot's routes, the observation's travel times and the mask with
        `planner` from the next step on (None: the configured predictor's planner). With an
        `EdgeBelief` the planner's belief is revised after every attempt and forgotten at
        every reset. `chronoenv compare` sets its row's planner so."""
        if planner is not None and not isinstance(planner, TimeDependentPlanner):
            raise ValueError(f"planner must be a TimeDependentPlanner or None, got {planner!r}")
        self.planner = self._own_planner if planner is None else planner
        self._new_state()

    @property
    def tasks(self) -> DayTasks:
        """The day's tasks (their own arrays: the next reset leaves them as they are)."""
        if self._day_tasks is None:
            self._day_tasks = DayTasks(*(column.copy() for column in self._task_columns))
        return self._day_tasks

    @property
    def missed_priority(self) -> float:
        """The priority of the day's tasks missed so far (all not done, once it ended)."""
        return float(self._clock[MISSED])

    def _step_resumed(self, a: int, status: int, chunk: int) -> list:
        """The rest of a step of action `a` that `_day_step` left unfinished with `status`:
        the truth chunk it asks for drawn (or the log grown) before each call again. Returns
        (reward, duration, time, node, terminated, truncated)."""
        filled = -1
        while True:
            if status == TRIP_NEEDS_ROOM:
                self._make_log_room()
            else:
                self._draw_chunk(status, chunk, filled, int(self._task_columns[0][a]))
                filled = chunk
            status, chunk, *outcome = self._day_step(self._state, a)
            if status == TRIP_ENDED:
                return outcome

    def _step_observed(self, a: int, belief: EdgeBelief) -> tuple:
        """A step of action `a` for a planner with `belief`: `_day_step`'s parts with the
        trip one round at a time (`_travel_observed`) and the belief priced at the robot's
        time before the observation (`_day_close`)."""
        self._make_log_room()
        target = _day_act(self._state, a)
        if target >= 0:
            self._travel_observed(target, belief)
            _day_finish(self._state)
        self.planner.priced_values(self._time)  # the belief's tables brought to now, in place
        return _day_close(self._state)

    def _make_log_room(self) -> None:
        """Double the attempt log if it has no room for a whole trip more."""
        logged = int(self._counts[LOGGED])
        if _log_is_short(logged, self._log.edge.shape[0]):
            self._log = _trip_log(2 * self._log.edge.shape[0], self._log, logged)
            self._new_state()

    def _draw_chunk(self, status: int, chunk: int, filled: int, target: int) -> None:
        """Draw the truth chunk a trip kernel asked for (TRIP_NEEDS_CHUNK); ValueError if
        it found `target` out of reach (TRIP_UNREACHABLE)."""
        if status == TRIP_UNREACHABLE:
            self._counts[PENDING] = -1  # no trip under way: the next step starts afresh
            nodes = self.world.nodes
            raise ValueError(f"node {nodes[target]!r} is not reachable from {nodes[self._node]!r}")
        if chunk == filled:
            raise RuntimeError(
                f"the trip kernel asks again for truth chunk {chunk} after it was filled:"
                " its state does not read the env's truth arrays"
            )
        self.truth.fill(0, chunk, self.np_random)

    def _travel_observed(self, target: int, belief: EdgeBelief) -> None:
        """Drive to `target` on the truth by the planner's routes one round at a time
        (`_day_travel`), re-pricing the planner's belief before each round and telling it
        every attempt after."""
        log, counts = self._log, self._counts
        for _ in range(MAX_TRIP_ATTEMPTS):
            if self._node == target or not self._time < self._day_end:
                break
            self.planner.priced_values(self._time)  # the belief's tables brought to now
            logged, filled = int(counts[LOGGED]), -1
            while True:
                status, chunk = _day_travel(self._state, target, 1)
                if status == TRIP_ENDED:
                    break
                self._draw_chunk(status, chunk, filled, target)
                filled = chunk
            for row in range(logged, int(counts[LOGGED])):
                belief.observe(int(log.edge[row]), float(log.start[row]), bool(log.success[row]))

    def _observation_and_info(self, t: float, node: int, duration: float) -> tuple[dict, dict]:
        """The observation and info at `node` at `t`, their arrays views of copies of the
        two buffers `_day_observe` last filled."""
        values, flags = self._values.copy(), self._flags.copy()
        observation: dict[str, Any] = {"node": node}
        for key, part in self._value_parts:  # slices of one buffer: views, no copies
            observation[key] = values[part]
        (_, shown_mask), (_, info_mask), (_, open_tasks) = self._flag_parts
        observation["action_mask"] = flags[shown_mask]
        info = self._info(t, duration, flags[info_mask])
        info["tasks"] = self._task_dicts
        info["open_tasks"] = flags[open_tasks].view(np.bool_)
        return observation, info

    def _render_scene(self) -> dict:
        open_nodes = self.tasks.node[self._open]
        values = np.zeros(len(self.world.nodes))
        np.add.at(values, open_nodes, self.tasks.priority[self._open])
        t = min(self._time, np.nextafter(self.clock.end, -np.inf))
        next_goal = int(open_nodes[0]) if open_nodes.size else None
        return {
            "node_values": values,
            "robot": self._node,
            "goal": next_goal,
            "title": (
                f"{self.world.name}  {local_label(t, self.world.timezone)}\n"
                f"{int(self._open.sum())} tasks open"
            ),
        }


@numba.njit(cache=True)
def _clip_unit(x: float) -> float:
    """`np.clip(x, 0.0, 1.0)` for one value, with numpy's comparisons (so -0.0 gives 0.0)."""
    low = x if x > 0.0 else 0.0
    return low if low < 1.0 else 1.0


@numba.njit(cache=True)
def _sorted_day(draws, day, out):
    """`DayTasks.drawn`'s tasks from its draws (task nodes, the 2k uniforms, node picks,
    durations, integer priorities) and `day` (start, shortest and longest window, day
    seconds), written into `out` (TASK_FIELDS) sorted stably by opening."""
    nodes, uniforms, picks, duration, priority = draws
    start, shortest, longest, day_seconds = day
    k = picks.shape[0]
    length = shortest + (longest - shortest) * uniforms[:k]
    opens = start + uniforms[k:] * (day_seconds - length)
    order = np.arange(k)
    for i in range(1, k):  # insertion sort: stable, and cheap for a day's few tasks
        moved, j = order[i], i
        while j > 0 and opens[order[j - 1]] > opens[moved]:
            order[j] = order[j - 1]
            j -= 1
        order[j] = moved
    node_out, opens_out, closes_out, duration_out, priority_out = out
    for i in range(k):
        task = order[i]
        node_out[i] = nodes[picks[task]]
        opens_out[i] = opens[task]
        closes_out[i] = opens[task] + length[task]
        duration_out[i] = duration[task]
        priority_out[i] = priority[task]


def _trip_log(rows: int, kept: TripLog | None = None, n_kept: int = 0) -> TripLog:
    """Room for `rows` attempts, the first `n_kept` rows of `kept` copied in."""
    log = TripLog(*(np.empty(rows, dtype) for dtype in (np.int64, float, float, bool)))
    if kept is not None:
        for column, old in zip(log, kept, strict=True):
            column[:n_kept] = old[:n_kept]
    return log


def _value_parts(n_tasks: int) -> tuple[tuple[str, slice], ...]:
    """(key, slice of the values) of the observation's float entries, in OBSERVATION_KEYS'
    order: the time features, the day elapsed, then the task rows. In the buffer the task
    rows come first (row r at r n_tasks), then the time features, then the day elapsed."""
    time = slice(TASK_ROWS * n_tasks, TASK_ROWS * n_tasks + TIME_FEATURES)
    rows = (slice(row * n_tasks, (row + 1) * n_tasks) for row in range(TASK_ROWS))
    parts = (time, slice(time.stop, time.stop + 1), *rows)
    return tuple(zip(OBSERVATION_KEYS[1:-1], parts, strict=True))


def _flag_parts(n_tasks: int) -> tuple[tuple[str, slice], ...]:
    """(entry, slice of the int8 flags) of one step, in the buffer's order: the
    observation's action mask, the info's action mask, the info's open tasks."""
    mask = n_tasks + 1
    parts = (slice(0, mask), slice(mask, 2 * mask), slice(2 * mask, 2 * mask + n_tasks))
    return tuple(zip(("action_mask", "info action_mask", "open_tasks"), parts, strict=True))


@structref.register
class DayStateType(StateType):
    """The numba type of a `DayState`."""


class DayState(StateProxy):
    """What TaskDay's kernels read and write, behind one reference: the planner's graph
    (`CompiledGraph`), the robot's truth (`TripTruth`), the day's attempt log (`TripLog`),
    a search scratch, the day's task columns (TASK_FIELDS), the open tasks, the env's mask,
    the clock's time features per cell, the day's scalars ("clock": TIME...MISSED,
    "counts": NODE...TRIES), the rules (day seconds, wait seconds, invalid action
    penalty, max priority, max steps), the buffers' offsets (`_day_observe`) and the
    observation's buffers (see `chronoenv.envs.compiled_state`)."""


structref.define_proxy(
    DayState,
    DayStateType,
    [
        "graph",
        "truth",
        "log",
        "scratch",
        "tasks",
        "open_",
        "mask",
        "features",
        "clock",
        "counts",
        "rules",
        "offsets",
        "values",
        "flags",
    ],
)


@numba.njit(cache=True)
def _new_day_state(graph_values, truth_values, log_values, day_values, step_values):
    graph = CompiledGraph(*graph_values)
    truth, log = TripTruth(*truth_values), TripLog(*log_values)
    tasks, open_, mask, features = day_values
    clock, counts, rules, offsets, values, flags = step_values
    scratch = search_scratch(graph)
    return DayState(
        graph, truth, log, scratch, tasks, open_, mask, features,
        clock, counts, rules, offsets, values, flags,
    )  # fmt: skip


@numba.njit(cache=True)
def _log_is_short(logged, rows):
    """Whether a log of `rows` rows, `logged` of them filled, lacks room for a whole trip."""
    return logged + MAX_TRIP_ATTEMPTS > rows


@numba.njit(cache=True)
def _day_step(state, a):
    """One step of action `a` (checked) from the state's scalars, its observation written
    to the state's buffers: (status, chunk, reward, duration, time, node, terminated,
    truncated). A status other than TRIP_ENDED (`walk_trip_on`'s, or TRIP_NEEDS_ROOM)
    leaves the step unfinished: draw the chunk (or grow the log) and call again with `a`;
    the trip goes on where it stopped."""
    counts = state.counts
    if counts[PENDING] < 0:
        is_trip = a < state.open_.shape[0] and state.mask[a]
        if is_trip and _log_is_short(counts[LOGGED], state.log.edge.shape[0]):
            return TRIP_NEEDS_ROOM, -1, 0.0, 0.0, 0.0, 0, False, False
        _day_act(state, a)
    if counts[PENDING] >= 0:
        status, chunk = _day_travel(state, state.tasks[0][counts[PENDING]], counts[TRIES])
        if status != TRIP_ENDED:
            if status == TRIP_UNREACHABLE:
                counts[PENDING] = -1
            return status, chunk, 0.0, 0.0, 0.0, 0, False, False
    _day_finish(state)
    reward, duration, t, node, terminated, truncated = _day_close(state)
    return TRIP_ENDED, -1, reward, duration, t, node, terminated, truncated


@numba.njit(cache=True)
def _day_act(state, a):
    """The start of a step of action `a` (checked): the wait action (or an invalid one)
    waits its seconds; a valid task is closed and its trip set under way (the state's
    PENDING and TRIES). Returns the task's node, or -1 for a wait."""
    clock, counts = state.clock, state.counts
    _, wait_seconds, penalty, _, _ = state.rules
    clock[STEP_START] = t0 = clock[TIME]
    reward = 0.0
    k = state.open_.shape[0]
    if a == k or not state.mask[a]:
        clock[TIME] = min(t0 + wait_seconds, clock[DAY_END])
        if a != k:
            reward -= penalty
        clock[REWARD] = reward
        return -1
    state.open_[a] = False
    clock[REWARD] = reward
    counts[PENDING], counts[TRIES] = a, MAX_TRIP_ATTEMPTS
    return state.tasks[0][a]


@numba.njit(cache=True)
def _day_finish(state):
    """The end of the trip `_day_act` set under way, if any: its task done if the robot
    reached its node and can finish it in its window and the day, else missed."""
    clock, counts = state.clock, state.counts
    a = counts[PENDING]
    if a < 0:
        return
    task_node, opens, closes, duration, priority = state.tasks
    counts[PENDING] = -1
    begin = max(clock[TIME], opens[a])
    if counts[NODE] == task_node[a] and begin + duration[a] <= min(closes[a], clock[DAY_END]):
        clock[TIME] = begin + duration[a]
        clock[REWARD] += priority[a]
    else:
        clock[MISSED] += priority[a]


@numba.njit(cache=True)
def _day_close(state):
    """The step's reward, the observation (`_day_observe`) and the end checks, after
    `_day_finish`: (reward, duration, time, node, terminated, truncated)."""
    clock, counts = state.clock, state.counts
    day_seconds, _, _, _, max_steps = state.rules
    t = clock[TIME]
    step_seconds = t - clock[STEP_START]
    reward = clock[REWARD] - step_seconds / day_seconds
    counts[STEPS] += 1
    any_valid = _day_observe(state)
    terminated = not any_valid or t >= clock[DAY_END]
    truncated = not terminated and counts[STEPS] >= max_steps
    return reward, step_seconds, t, counts[NODE], terminated, truncated


@numba.njit(cache=True)
def _day_travel(state, goal, tries):
    """`walk_trip_on` from the state's node and time to `goal` for at most `tries` rounds,
    logging from the state's LOGGED row on; the state's scalars updated. Returns (status,
    chunk)."""
    clock, counts = state.clock, state.counts
    status, node, now, tries, logged, chunk = walk_trip_on(
        state.graph,
        state.truth,
        state.log,
        state.scratch,
        counts[NODE],
        clock[TIME],
        goal,
        clock[DAY_END],
        tries,
        counts[LOGGED],
    )
    counts[NODE], counts[TRIES], counts[LOGGED] = node, tries, logged
    clock[TIME] = now
    return status, chunk


@numba.njit(cache=True)
def _day_observe(state):
    """Fill the state's `values` (`_value_parts`: the task rows, the time features of
    now's cell and the day elapsed) and `flags` (`_flag_parts`: the mask twice and the
    open tasks) for the robot at the state's node and time; the state's mask too. The
    state's `offsets` are the starts of the time features, the day elapsed, the info's
    mask and the open tasks in the buffers.
    From the planner's earliest arrivals at the tasks' nodes: a task is valid while open
    and its planned finish (arrival, then opening, then duration) is by its close and the
    day's end; the observation's values as `TaskDayEnv` documents them, 0 for closed tasks.
    Returns whether a task is valid."""
    graph, scratch, open_, mask = state.graph, state.scratch, state.open_, state.mask
    values, flags, clock = state.values, state.flags, state.clock
    node, now, start, day_end = state.counts[NODE], clock[TIME], clock[START], clock[DAY_END]
    earliest_arrivals(search_graph_of(graph), node, now, NO_GOAL, scratch)
    day, _, _, max_priority, _ = state.rules
    time_at, elapsed_at, info_mask_at, open_at = state.offsets
    task_node, opens, closes, duration, priority = state.tasks
    k = open_.shape[0]
    any_valid = False
    for i in range(k):
        arrival = scratch.arrival[task_node[i]]
        finish = max(arrival, opens[i]) + duration[i]
        feasible = open_[i] and finish <= min(closes[i], day_end)
        mask[i] = feasible
        any_valid = any_valid or feasible
        shown = 1.0 if open_[i] else 0.0
        travel = arrival - now if math.isfinite(arrival) else day
        slack = closes[i] - finish if feasible else 0.0
        values[i] = shown * _clip_unit((opens[i] - now) / day)  # the rows of TASK_OBSERVATIONS
        values[k + i] = shown * _clip_unit((closes[i] - now) / day)
        values[2 * k + i] = shown * min(duration[i] / day, 1.0)
        values[3 * k + i] = shown * min(priority[i] / max_priority, 1.0)
        values[4 * k + i] = shown * _clip_unit(travel / day)
        values[5 * k + i] = shown * _clip_unit(slack / day)
        flags[open_at + i] = open_[i]
    mask[k] = 1
    flags[: k + 1] = mask
    flags[info_mask_at : info_mask_at + k + 1] = mask
    features = state.features
    cell = clock_cell(state.truth.origin, state.truth.step, features.shape[0] - 1, now)
    values[time_at : time_at + features.shape[1]] = features[cell]
    values[elapsed_at] = min((now - start) / day, 1.0)
    return any_valid
