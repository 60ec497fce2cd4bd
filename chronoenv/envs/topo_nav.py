"""TopoNav: reach a goal node of a topological map whose edges change with the time of day."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import networkx as nx
import numba
import numpy as np
from gymnasium import spaces
from numba.experimental import structref

from chronoenv.core.forecast import ORACLE, Forecast
from chronoenv.core.world import World
from chronoenv.data.worlds import derived_for
from chronoenv.envs.common import (
    TIME_FEATURES,
    ActClock,
    ChronoEnv,
    ResetNeeded,
    check_action,
    fitting_starts,
    local_label,
    node_option,
    option,
    readonly,
    reset_options,
    shading_label,
    time_option,
    uniform_pick,
)
from chronoenv.envs.compiled_state import KernelHolder, StateProxy, StateType, machine_code
from chronoenv.envs.env_task import EnvTask
from chronoenv.envs.goal_times import (
    FLOAT_PARTS,
    CellTables,
    GoalTimes,
    forecast_planner,
    goal_potential,
    observe_floats,
)
from chronoenv.envs.settings import EpisodeSettings
from chronoenv.tasks.navigation import NavigationTask
from chronoenv.utils.checks import non_negative_number, positive_number
from planners.td_dijkstra import clock_cell

NAVIGATION = NavigationTask()

TASK = EnvTask.of(
    NAVIGATION,
    "chronoenv/TopoNav-v0",
    "chronoenv.envs.topo_nav:TopoNavEnv",
    "chronoenv.envs.vector_topo_nav:VectorTopoNavEnv",
)

WAIT = -1  # slot_edge entry of the wait action
INVALID = -2  # slot_edge entry of a slot beyond the node's out-degree
CHUNK_CELLS = 1440  # truth cells drawn at once: a day of world-clock minutes
START_OPTIONS = ("start_time", "start_node", "goal")
OUTCOMES = ("moved", "failed", "waited", "invalid", "reset")
MOVED, FAILED, WAITED, INVALID_ACTION, RESET = range(len(OUTCOMES))
NOT_DRAWN = -1  # `_step_robot`'s outcome when the truth of the robot's cell is not drawn yet


@dataclass(frozen=True, eq=False)
class TopoNavLayout:
    """The fixed arrays of TopoNav on a world, forecast and clock (shared by their envs).

    Action a at node n takes edge `slot_edge[n, a]`: the a-th outgoing edge of n in the
    world's edge order; the last action waits (WAIT); slots beyond n's out-degree are
    INVALID. `column[n, a]` is the action's column in the truth tables (`EdgeTruth`): the
    edge, or n_edges (stay in place) for waiting and invalid actions; `stay_outcome[n, a]`
    the outcome code when the robot does not move (FAILED, WAITED or INVALID_ACTION).
    `success_obs[n, b]` and `duration_obs[n, b]` are the forecast of bin b for n's slots
    (0 beyond the degree), durations divided by `duration_scale` (the forecast's largest
    duration) into [0, 1]; `bin_of_cell[c]` is the forecast bin of clock cell c. All arrays
    are read-only.
    """

    forecast: Forecast
    n_nodes: int
    n_edges: int
    max_degree: int
    slot_edge: np.ndarray  # (n_nodes, n_actions) int64
    column: np.ndarray  # (n_nodes, n_actions) int64
    stay_outcome: np.ndarray  # (n_nodes, n_actions) int64
    mask: np.ndarray  # (n_nodes, n_actions) int8
    edge_target: np.ndarray  # (n_edges + 1,) int64; the stay column's entry is unused (0)
    reachable: tuple[np.ndarray, ...]  # per node: the other nodes a path leads to
    goals: tuple[np.ndarray, ...]  # per node: the reachable nodes goals are drawn from
    start_nodes: np.ndarray  # the nodes starts are drawn from: those with a goal to draw
    bin_of_cell: np.ndarray  # (clock.count,) int64
    success_obs: np.ndarray  # (n_nodes, n_bins, max_degree) float32
    duration_obs: np.ndarray  # (n_nodes, n_bins, max_degree) float32
    duration_scale: float

    @property
    def n_actions(self) -> int:
        return self.max_degree + 1

    @classmethod
    def of(cls, world: World, forecast: Forecast, clock: ActClock) -> TopoNavLayout:
        return derived_for(
            world, "topo nav layout", forecast, lambda: cls._build(world, forecast, clock)
        )

    @classmethod
    def _build(cls, world: World, forecast: Forecast, clock: ActClock) -> TopoNavLayout:
        n_nodes, n_edges = len(world.nodes), len(world.edges)
        source = np.array([world.node_index[u] for u, _ in world.edges])
        target = np.array([world.node_index[v] for _, v in world.edges])
        degree = np.bincount(source, minlength=n_nodes)
        max_degree = int(degree.max())
        # Edges sorted by source (stable: the world's order within a node) fill the slots.
        order = np.argsort(source, kind="stable")
        rank = np.arange(n_edges) - np.repeat(np.cumsum(degree) - degree, degree)
        slot_edge = np.full((n_nodes, max_degree + 1), INVALID, dtype=np.int64)
        slot_edge[source[order], rank] = order
        slot_edge[:, max_degree] = WAIT
        moves = slot_edge >= 0
        stay_outcome = np.select(
            [moves, slot_edge == WAIT], [FAILED, WAITED], INVALID_ACTION
        ).astype(np.int64)
        scale = float(forecast.duration.max()) or 1.0
        edges = slot_edge[:, :max_degree]
        has = edges >= 0
        success_obs = np.zeros((n_nodes, forecast.grid.count, max_degree), dtype=np.float32)
        duration_obs = np.zeros_like(success_obs)
        success_obs.transpose(0, 2, 1)[has] = forecast.success[edges[has]]
        duration_obs.transpose(0, 2, 1)[has] = forecast.duration[edges[has]] / scale
        graph = nx.DiGraph()
        graph.add_nodes_from(range(n_nodes))
        graph.add_edges_from(zip(source.tolist(), target.tolist(), strict=True))
        reachable = [np.array(sorted(nx.descendants(graph, n)), dtype=np.int64) for n in graph]
        goals, start_nodes = task_goals(world, reachable)
        return cls(
            forecast=forecast,
            n_nodes=n_nodes,
            n_edges=n_edges,
            max_degree=max_degree,
            slot_edge=readonly(slot_edge),
            column=readonly(np.where(moves, slot_edge, n_edges)),
            stay_outcome=readonly(stay_outcome),
            mask=readonly((slot_edge != INVALID).astype(np.int8)),
            edge_target=readonly(np.append(target, 0)),
            reachable=tuple(readonly(r) for r in reachable),
            goals=tuple(readonly(g) for g in goals),
            start_nodes=readonly(start_nodes),
            bin_of_cell=readonly(forecast.grid.index(clock.times, clip=True)),
            success_obs=readonly(success_obs),
            duration_obs=readonly(duration_obs),
            duration_scale=scale,
        )

    def cell_tables(self, clock: ActClock) -> CellTables:
        """The tables an observation reads for its clock cell and node."""
        return CellTables(
            clock.origin,
            clock.step,
            clock.features,
            self.bin_of_cell,
            self.success_obs,
            self.duration_obs,
        )

    def observation_space(self) -> spaces.Dict:
        """The flat Dict space of one robot's observation."""
        return spaces.Dict(
            {
                "node": spaces.Discrete(self.n_nodes),
                "goal": spaces.Discrete(self.n_nodes),
                "time": spaces.Box(-1.0, 1.0, (TIME_FEATURES,), np.float32),
                "edge_success": spaces.Box(0.0, 1.0, (self.max_degree,), np.float32),
                "edge_duration": spaces.Box(0.0, 1.0, (self.max_degree,), np.float32),
                "goal_time": spaces.Box(0.0, 1.0, (1,), np.float32),
                "action_goal_time": spaces.Box(0.0, 1.0, (self.n_actions,), np.float32),
                "action_delay": spaces.Box(0.0, 1.0, (self.n_actions,), np.float32),
                "stay": spaces.Box(0.0, 1.0, (1,), np.float32),
                "action_mask": spaces.MultiBinary(self.n_actions),
            }
        )


class EdgeTruth:
    """Realised act-part truth of edge attempts, one realisation per robot.

    For every world-clock cell of the act part and every edge, the (success, duration) that
    `World.traverse` answers for an attempt in that cell (asked at `ActClock.times`), drawn
    from the robot's rng a day of cells (CHUNK_CELLS) at a time, when a step first needs
    it. Look-ups are then O(1) array reads. An attempt in a cell is answered by the cell's
    draw: the state of an edge holds for a clock cell (a minute), and repeated attempts in
    one cell share it. A last column (index n_edges) answers "stay": no move, taking
    `wait_seconds`. `forget` drops a robot's draws (on a reset with a seed).
    """

    def __init__(self, world: World, clock: ActClock, n_robots: int, wait_seconds: float):
        self.world = world
        self.clock = clock
        self.wait_seconds = wait_seconds
        n_chunks = -(-clock.count // CHUNK_CELLS)
        self.filled = np.zeros((n_robots, n_chunks), dtype=bool)
        self._edges = np.arange(len(world.edges))[None, :]
        self._allocate((n_robots, clock.count, len(world.edges) + 1))

    def _allocate(self, shape: tuple[int, int, int]) -> None:
        # np.zeros maps pages lazily: memory grows with the cells a robot has visited.
        self.success = np.zeros(shape, dtype=bool)
        self.duration = np.zeros(shape)

    def forget(self, robot: int) -> None:
        self.filled[robot] = False

    def fill(self, robot: int, chunk: int, rng: np.random.Generator) -> None:
        """Draw the robot's truth for the cells of `chunk` from `rng`."""
        cells = slice(chunk * CHUNK_CELLS, min((chunk + 1) * CHUNK_CELLS, self.clock.count))
        self._keep(robot, cells, *self._draw(cells, rng))
        self.filled[robot, chunk] = True

    def _draw(self, cells: slice, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """The (success, duration) of every edge in `cells`, drawn from `rng`, checked."""
        times = self.clock.times[cells, None]
        success, duration = self.world.traverse(self._edges, times, rng)
        bad = ~(np.isfinite(duration) & (duration >= 0))
        if bad.any():
            cell, edge = np.argwhere(bad)[0]
            raise ValueError(
                f"world {self.world.name!r}: an attempt of edge {self.world.edges[edge]} at "
                f"{local_label(float(times[cell, 0]), self.world.timezone)} lasts "
                f"{duration[cell, edge]} s; attempt durations must be finite and >= 0"
            )
        return success, duration

    def _keep(self, robot: int, cells: slice, success: np.ndarray, duration: np.ndarray) -> None:
        self.success[robot, cells, :-1] = success
        self.duration[robot, cells, :-1] = duration
        self.duration[robot, cells, -1] = self.wait_seconds


class SignedEdgeTruth(EdgeTruth):
    """`EdgeTruth` keeping each attempt in one float64 of `signed` (no `success` and
    `duration`): its duration, negated where the attempt fails (durations are >= 0, so a
    failed attempt of 0 s is -0.0, a successful one +0.0): `abs` gives the duration and the
    sign bit the failure, exactly. One load per attempt instead of two, for tables of
    robots x cells that no cache holds (the vector env's)."""

    def _allocate(self, shape: tuple[int, int, int]) -> None:
        self.signed = np.zeros(shape)

    def _keep(self, robot: int, cells: slice, success: np.ndarray, duration: np.ndarray) -> None:
        magnitude = duration + 0.0  # a drawn -0.0 passes the >= 0 check: signed as +0.0
        self.signed[robot, cells, :-1] = np.where(success, magnitude, -magnitude)
        self.signed[robot, cells, -1] = -self.wait_seconds  # staying never moves


@dataclass(frozen=True, kw_only=True)
class TopoNavSettings(EpisodeSettings):
    """TopoNav's keys, checked (see `TopoNavEnv`): those of `EpisodeSettings` and its own;
    defaults: `TASK`'s settings and the fields' defaults.

    Attributes
    ----------
    wait_seconds : float
        Seconds the wait action (and an invalid action) takes.
    render_edges : str
        "forecast" or "truth": what colours the edges in `render()`.
    goal_shaping : float
        Weight of the potential-based goal shaping (0: none).
    """

    wait_seconds: float
    render_edges: str = "forecast"
    goal_shaping: float = 1.0

    @classmethod
    def from_config(cls, config: Mapping) -> TopoNavSettings:
        render_edges = config["render_edges"]
        if render_edges not in ("forecast", "truth"):
            raise ValueError(
                f"config['render_edges'] must be 'forecast' or 'truth', got {render_edges!r}"
            )
        return cls(
            **cls.episode_fields(config),
            wait_seconds=option(config, "wait_seconds", positive_number),
            render_edges=render_edges,
            goal_shaping=option(config, "goal_shaping", non_negative_number),
        )


def task_goals(world: World, reachable: list[np.ndarray]) -> tuple[list[np.ndarray], np.ndarray]:
    """(goals per node, start nodes) on `world` as its `task_nodes` allow: a node's goals
    are the nodes it reaches among the allowed goal nodes; starts are the allowed start
    node or, without one, every node that has a goal. ValueError when no start has one."""
    allowed_goals = world.task_node_indices("goal_nodes")
    goals = (
        reachable
        if allowed_goals is None
        else [np.intersect1d(r, allowed_goals) for r in reachable]
    )
    with_goal = np.flatnonzero([g.size > 0 for g in goals])
    start = world.task_node_indices("start_node")
    if start is None:
        return goals, with_goal
    if goals[int(start[0])].size == 0:
        raise ValueError(
            f"the start node {world.nodes[int(start[0])]!r} of world {world.name!r} reaches no "
            "goal node (world.toml [tasks])"
        )
    return goals, start


def start_times(clock: ActClock, settings: TopoNavSettings) -> np.ndarray | None:
    """The clock's cell times an episode may start at in the start window (None: any time).

    Doors of the synthetic office are closed at night: starts drawn over the whole day
    leave most goals unreachable, so tasks of the working day draw within its hours.
    """
    window = settings.start_window
    if window.always:
        return None
    allowed = fitting_starts(clock.times, clock, window, settings.time_budget)
    if not allowed.any():
        raise ValueError(
            f"no act-part time within config['start_hours'] and config['start_days'] "
            f"({window}) leaves the time budget"
        )
    return clock.times[allowed]


def episode_start(
    world: World,
    layout: TopoNavLayout,
    clock: ActClock,
    time_budget: float,
    uniforms: np.ndarray,
    options: Mapping,
    allowed_starts: np.ndarray | None = None,
) -> tuple[float, int, int]:
    """(start time, start node, goal) of an episode from three uniforms and the options.

    Unset options are drawn: the start time uniformly in the act part leaving `time_budget`
    seconds (or uniformly among `allowed_starts`, see `start_times`), the start node
    uniformly among `layout.start_nodes`, the goal uniformly among `layout.goals` of the
    start (the world's `task_nodes` restrict both). Given ones are checked: ValueError for
    a time outside the act part, an unknown node, or a goal the start cannot reach.
    """
    u_time, u_start, u_goal = uniforms
    if "start_time" in options:
        start_time = time_option(options["start_time"], clock)
    elif allowed_starts is not None:
        start_time = float(uniform_pick(allowed_starts, u_time))
    else:
        start_time = clock.start + float(u_time) * (clock.end - time_budget - clock.start)
    if "start_node" in options:
        start = node_option(world, options["start_node"], "start_node")
    else:
        start = int(uniform_pick(layout.start_nodes, u_start))
    reachable = layout.reachable[start]
    if "goal" in options:
        goal = node_option(world, options["goal"], "goal")
        if goal == start:
            raise ValueError(f"options['goal'] {world.nodes[goal]!r} is the start node")
        if goal not in reachable:
            raise ValueError(
                f"options['goal'] {world.nodes[goal]!r} cannot be reached from the start node "
                f"{world.nodes[start]!r}"
            )
    else:
        goals = layout.goals[start]
        if goals.size == 0:
            raise ValueError(
                f"no goal node can be reached from the start node {world.nodes[start]!r}"
            )
        goal = int(uniform_pick(goals, u_goal))
    return start_time, start, goal


def check_topo_nav(world: World, clock: ActClock, settings: TopoNavSettings) -> None:
    """Construction-time checks of a TopoNav world: room for an episode, a goal to reach."""
    if clock.end - clock.start <= settings.time_budget:
        raise ValueError(
            f"config['time_budget'] {settings.time_budget} s does not fit in the act part of "
            f"world {world.name!r} ({clock.end - clock.start} s)"
        )
    if not any(nx.descendants(world.graph, n) for n in world.nodes):
        raise ValueError(f"world {world.name!r} has no node from which another can be reached")


class RobotState(NamedTuple):
    """A single TopoNav robot's episode, as one-element arrays compiled steps write."""

    time: np.ndarray  # float64
    moved_at: np.ndarray  # float64, when the robot last moved (or the episode began)
    deadline: np.ndarray  # float64
    potential: np.ndarray  # float64, the goal potential of the last observation
    node: np.ndarray  # int64
    goal: np.ndarray  # int64
    steps: np.ndarray  # int64


class StepTables(NamedTuple):
    """What `_step_robot` reads: the layout's action tables, the robot's truth (its
    `EdgeTruth` rows, drawn in place) and the settings."""

    column: np.ndarray
    stay_outcome: np.ndarray
    edge_target: np.ndarray
    success: np.ndarray
    duration: np.ndarray
    filled: np.ndarray
    origin: float
    step: float
    reward_scale: float
    invalid_action_penalty: float
    goal_shaping: float
    time_budget: float
    max_steps: int

    @classmethod
    def of(
        cls, layout: TopoNavLayout, truth: EdgeTruth, clock: ActClock, settings: TopoNavSettings
    ) -> StepTables:
        return cls(
            layout.column,
            layout.stay_outcome,
            layout.edge_target,
            truth.success[0],
            truth.duration[0],
            truth.filled[0],
            clock.origin,
            clock.step,
            float(settings.reward_scale),
            float(settings.invalid_action_penalty),
            float(settings.goal_shaping),
            float(settings.time_budget),
            int(settings.max_steps),
        )


@structref.register
class RobotNavStateType(StateType):
    """The numba type of a `RobotNavState`."""


class RobotNavState(StateProxy):
    """What a single TopoNav step reads and writes, behind one reference (see `GoalState`):
    the goal state of its observations, its `StepTables` and its `RobotState`."""


structref.define_proxy(RobotNavState, RobotNavStateType, ["goal", "tables", "robot"])


@numba.njit(cache=True)
def _new_nav_state(goal_state, table_values, robot_values):
    return RobotNavState(goal_state, StepTables(*table_values), RobotState(*robot_values))


@numba.njit(cache=True)
def _step_robot(state, a):
    """One step of action `a` (checked): (outcome, reward, time, duration, node,
    terminated, truncated), the observation written to the goal state's buffer; outcome
    NOT_DRAWN (nothing changed) when the truth of the robot's cell is not drawn yet."""
    tables, robot = state.tables, state.robot
    t = robot.time[0]
    cell = clock_cell(tables.origin, tables.step, tables.duration.shape[0] - 1, t)
    if not tables.filled[cell // CHUNK_CELLS]:
        return NOT_DRAWN, 0.0, t, 0.0, robot.node[0], False, False
    node = robot.node[0]
    column = tables.column[node, a]
    duration = tables.duration[cell, column]
    reward = -tables.reward_scale * duration
    if tables.success[cell, column]:
        robot.node[0] = node = tables.edge_target[column]
        robot.moved_at[0] = t + duration
        outcome = MOVED
    else:
        outcome = tables.stay_outcome[node, a]
        if outcome == INVALID_ACTION:
            reward -= tables.invalid_action_penalty
    t += duration
    robot.time[0] = t
    robot.steps[0] += 1
    terminated = node == robot.goal[0]
    truncated = not terminated and (t >= robot.deadline[0] or robot.steps[0] >= tables.max_steps)
    potential = _observe_robot(state)
    if tables.goal_shaping != 0.0:
        reward += tables.goal_shaping * (potential - robot.potential[0])
        robot.potential[0] = potential
    return outcome, reward, t, duration, node, terminated, truncated


@numba.njit(cache=True)
def _observe_robot(state):
    """Write the robot's float observation (`observe_floats`); return its goal potential:
    minus the scaled forecast time-to-goal, capped at the budget (0 at the goal)."""
    robot, tables = state.robot, state.tables
    t = robot.time[0]
    node, goal, stay = robot.node[0], robot.goal[0], t - robot.moved_at[0]
    seconds = observe_floats(state.goal, node, t, goal, stay)
    return goal_potential(seconds, tables.reward_scale, tables.time_budget)


class TopoNavEnv(KernelHolder, ChronoEnv):
    """Navigate a topological map to a goal node while doors and crowds change the edges.

    ## Description
    A robot stands on a node of the world's map at a time of its act part. Each step it
    tries one outgoing edge or waits. Whether an attempt succeeds and how long it takes is
    the world's truth at that moment (`World.traverse`, realised per clock cell: see
    `EdgeTruth`); a failed attempt (closed door, crowd) costs its duration and leaves the
    robot where it was. The robot sees the forecast of the configured predictor for its
    outgoing edges, never the truth (unless the predictor is "oracle").

    ## Action Space
    `Discrete(max_out_degree + 1)`: action k < max_out_degree tries the k-th outgoing edge
    of the current node (the world's edge order); the last action waits `wait_seconds`.
    An action beyond the node's out-degree is invalid: the robot stays and waits
    `wait_seconds`, and pays `invalid_action_penalty`. `info["action_mask"]` and
    `action_masks()` mark the valid actions.

    ## Observation Space
    A flat `Dict` (SB3's `MultiInputPolicy` takes it):
    - "node", "goal": `Discrete(n_nodes)`, indices into `world.nodes`;
    - "time": `Box(-1, 1, (4,))`, cos/sin of the local time of day and of week (per clock cell);
    - "edge_success": `Box(0, 1, (max_out_degree,))`, the forecast success probability of
      each outgoing slot in the forecast bin of the current clock cell (0 beyond the
      degree);
    - "edge_duration": `Box(0, 1, (max_out_degree,))`, the forecast attempt duration of
      each slot divided by the forecast's largest duration (`layout.duration_scale`);
    - "goal_time": `Box(0, 1, (1,))`, the forecast time-to-goal from here now: the
      time-dependent planner's (`planners.TimeDependentPlanner`, expected time with
      retries, on the agent's forecast, never the truth) earliest arrival at the goal
      minus the time, divided by `time_budget` (1 at or beyond it);
    - "action_goal_time": `Box(0, 1, (max_out_degree + 1,))`, the same through each
      action: leave now by the slot's edge (arriving after its planned cost) then the
      planner's earliest arrival from its end; for the wait action, the planner's arrival
      after waiting `wait_seconds`; divided by `time_budget`, 1 for invalid actions;
    - "action_delay": `Box(0, 1, (max_out_degree + 1,))`, each action's planned seconds e
      beyond the node's ("action_goal_time" - "goal_time" in seconds, >= 0: 0 for what
      the planner does now) as e / (e + 30 s), so 1/2 at 30 s (1 for invalid actions);
    - "stay": `Box(0, 1, (1,))`, the seconds s since the robot last moved (reached its node
      or began the episode) as s / (s + 30 s): 0 on arrival, 1/4 after a 10 s wait, 2/3
      after a failed 60 s attempt. The rest of the observation hardly changes while the
      robot waits or retries in place, so without it a deterministic policy that waits (or
      retries a closed door) once does so until the budget ends;
    - "action_mask": `MultiBinary(max_out_degree + 1)`, 1 for valid actions.
    Every call returns fresh arrays, as Gymnasium requires: the float ones view one buffer
    allocated for the call, the mask is a copy.
    The goal seconds are read from the goal's profile (computed on the first episode
    towards it), equal to the planner's searches to 1e-6 s. A profile is kept to
    `goal_times.MAX_PROFILE_PIECES` (2M) pieces: on a large map whose forecast changes every
    bin (2,000 nodes and FreMEn: 88.6M), the goal's seconds are the searches themselves,
    1 + degree + 1 a step (a slower step, no precomputation). The built-in worlds stay far
    below it (the largest, witham, 184k).
    `env.unwrapped.layout` (`TopoNavLayout`) holds the slot -> edge table (`slot_edge`) and
    the per-node tables these observations come from.

    ## Rewards
    `-reward_scale * seconds` the step took (default scale 1/60: minus elapsed minutes),
    minus `invalid_action_penalty` for an invalid action, plus the potential-based shaping
    `goal_shaping * (phi(s') - phi(s))` with `phi(s) = -reward_scale * min(T(s),
    time_budget)` and T(s) the forecast time-to-goal ("goal_time" in seconds; 0 at the
    goal). Over an episode the shaping sums to `goal_shaping * (phi(end) - phi(start))`:
    every route that reaches the goal from a start gains the same `goal_shaping *
    reward_scale * T(start)`, so shaping (Ng et al., 1999) never changes which policy is
    optimal; it only tells the agent at every step how much closer the plan says it got.
    `goal_shaping` 0 turns it off.

    ## Starting State
    `reset(seed, options)` with options "start_time" (unix s inside the act part),
    "start_node" and "goal" (names or indices). Unset ones are drawn from `np_random`:
    the time uniformly among the act part's clock cells in the start window
    ("start_hours" on "start_days"; by default weekdays 08:00-18:00 local time) that leave
    `time_budget` (with "start_hours" None and "start_days" "all": uniformly in the act
    part leaving `time_budget`), the start among nodes that reach another node, the goal
    among the nodes the start reaches.

    ## Episode End
    Terminated when the robot reaches the goal. Truncated when `time_budget` seconds have
    passed since the start, when the act part ends, or after `max_steps` steps. The last
    step's info holds "is_success" (True when terminated). A step after the end (or before
    the first reset) raises `chronoenv.envs.common.ResetNeeded` (Gymnasium's `ResetNeeded`).

    ## Task Cost
    Seconds from the start to the goal; the whole `time_budget` when the episode ends
    without reaching it (budget, the act part's end, `max_steps`). Episodes start on
    weekdays between 08:00 and 18:00 local time, when the synthetic office's doors are open.

    ## Arguments
    `gymnasium.make("chronoenv/TopoNav-v0", config={...}, render_mode="rgb_array")`, with
    the base keys of `ChronoEnv` and the keys of `TopoNavSettings`;
    `TopoNavEnv.default_config()` gives every default. The task's keys and their defaults
    (budget, waits, steps, start window) are `TASK.settings`, the ones `chronoenv compare`
    runs its "nav" task with (by default two-hour episodes that start on weekdays
    08:00-18:00 local time, waits of 10 s).
    "goal_shaping" (default 1.0, >= 0) weighs the potential-based shaping (0: none).
    Config keys may also be keyword arguments, merged over `config` (a key given both
    ways is a ValueError): `gymnasium.make("chronoenv/TopoNav-v0", world="PATH",
    predictor="hist")`.

    `info` holds "sim_time" (unix s), "duration" (seconds of the last step, 0 at reset),
    "action_mask" and "outcome" ("moved", "failed", "waited", "invalid"; "reset").

    ## Version History
    - v0: the defaults are those of the compare task "nav" (before: a 3600 s budget, 60 s
      waits, 1000 steps and starts at any hour of any day); the goal-aware observations
      ("goal_time", "action_goal_time", "action_delay", "stay"), goal shaping and
      "is_success".
    - v0, later: "time" reads the world's local clock (before: UTC time, which differed in
      world folders of other zones; the catalog's worlds are UTC).
    """

    kernel_attributes = ("_nav", "_step_robot", "_observe_robot")
    task = TASK
    settings_class = TopoNavSettings

    def __init__(
        self, config: Mapping | None = None, render_mode: str | None = None, **config_keys: Any
    ):
        super().__init__(config, render_mode, **config_keys)
        self.settings = TopoNavSettings.from_config(self.config)
        check_topo_nav(self.world, self.clock, self.settings)
        self.layout = TopoNavLayout.of(self.world, self.forecast, self.clock)
        self.action_space = spaces.Discrete(self.layout.n_actions)
        self.observation_space = self.layout.observation_space()
        self.truth = EdgeTruth(self.world, self.clock, 1, self.settings.wait_seconds)
        self._allowed_starts = start_times(self.clock, self.settings)
        planner = forecast_planner(self.world, self.forecast)
        self.goal_times = GoalTimes(
            planner,
            self.layout.mask,
            self.settings.wait_seconds,
            self.settings.time_budget,
            self.layout.cell_tables(self.clock),
        )
        self._parts = tuple(self.goal_times.slices[part] for part in FLOAT_PARTS)
        self._robot = RobotState(*(np.zeros(1) for _ in range(4)), *np.zeros((3, 1), np.int64))
        self._node = self._goal = 0
        self._done = True  # no episode before the first reset
        self._masks = list(self.layout.mask)
        self._n_actions = self.layout.n_actions
        self._mask = self._masks[0]
        self._new_state()

    def _new_state(self) -> None:
        tables = StepTables.of(self.layout, self.truth, self.clock, self.settings)
        goal_state = self.goal_times.state_for(self._goal)
        self._nav = _new_nav_state(goal_state, tuple(tables), tuple(self._robot))
        self._step_robot = machine_code(_step_robot, self._nav, 0)
        self._observe_robot = machine_code(_observe_robot, self._nav)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = reset_options(options, START_OPTIONS, type(self).__name__)
        if seed is not None:
            self.truth.forget(0)
        start_time, self._node, self._goal = episode_start(
            self.world,
            self.layout,
            self.clock,
            self.settings.time_budget,
            self.np_random.random(3),
            options,
            self._allowed_starts,
        )
        self.goal_times.state_for(self._goal)  # the state `self._nav` holds
        robot = self._robot
        robot.time[0] = robot.moved_at[0] = start_time
        robot.deadline[0] = deadline = self.clock.deadline(start_time, self.settings.time_budget)
        robot.node[0], robot.goal[0], robot.steps[0] = self._node, self._goal, 0
        self._done = not start_time < deadline
        robot.potential[0] = self._observe_robot(self._nav)
        observation = self._observation()
        info = self._info(start_time, 0.0, self._mask.copy())
        info["outcome"] = OUTCOMES[RESET]
        return observation, info

    def step(self, action):
        if self._done:
            raise ResetNeeded("step() outside an episode: call reset() first")
        a = action
        if type(a) is not int or not 0 <= a < self._n_actions:  # the check's quick case
            a = check_action(self.action_space, action)
        outcome, reward, t, duration, node, terminated, truncated = self._step_robot(self._nav, a)
        if outcome == NOT_DRAWN:
            cell = self.clock.cell(float(self._robot.time[0]))
            self.truth.fill(0, cell // CHUNK_CELLS, self.np_random)
            outcome, reward, t, duration, node, terminated, truncated = self._step_robot(
                self._nav, a
            )
        self._node = node
        observation = self._observation()
        info = {
            "sim_time": t,
            "duration": duration,
            "action_mask": self._mask.copy(),
            "outcome": OUTCOMES[outcome],
        }
        if terminated or truncated:
            self._done = True
            info["is_success"] = terminated
        return observation, reward, terminated, truncated, info

    def _observation(self) -> dict:
        """The observation `_step_robot` or `_observe_robot` last wrote. Its float arrays
        view one fresh buffer (`GoalTimes.buffer`'s copy), so they are the caller's to keep."""
        self._mask = mask = self._masks[self._node]
        floats = self.goal_times.buffer.copy()
        time_features, success, duration, goal_time, action_goal_time, delay, stay = self._parts
        return {
            "node": self._node,
            "goal": self._goal,
            "time": floats[time_features],
            "edge_success": floats[success],
            "edge_duration": floats[duration],
            "goal_time": floats[goal_time],
            "action_goal_time": floats[action_goal_time],
            "action_delay": floats[delay],
            "stay": floats[stay],
            "action_mask": mask.copy(),
        }

    def _render_scene(self) -> dict:
        t = min(float(self._robot.time[0]), np.nextafter(self.clock.end, -np.inf))
        edges = np.arange(len(self.world.edges))
        if self.settings.render_edges == "truth":
            values, _ = self.world.expected_traversal(edges, np.full(edges.shape, t))
            shown = ORACLE
        else:
            values, _ = self.forecast.edges_at(edges, t, clip=True)
            shown = self.forecast.model
        return {
            "edge_values": values,
            "robot": self._node,
            "goal": self._goal,
            "title": (
                f"{self.world.name}  {local_label(t, self.world.timezone)}\n"
                f"{shading_label('edges', shown)}"
            ),
        }
