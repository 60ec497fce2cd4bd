"""TopoNav for N robots at once, stepped by one compiled pass: the native vector env of the id."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numba
import numpy as np
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba.experimental import structref

from chronoenv.envs.common import ResetNeeded, reset_options
from chronoenv.envs.compiled_state import KernelHolder, StateProxy, StateType, machine_code
from chronoenv.envs.flat_space import flat_box, flat_slices
from chronoenv.envs.goal_times import (
    BUCKET_DTYPE,
    GoalPlan,
    bucket_grid,
    goal_plan_of,
    goal_potential,
    profile_goal_seconds,
    profile_of,
    robot_goal_features,
    search_bins,
    searched_goal_seconds,
    stay_feature,
)
from chronoenv.envs.topo_nav import (
    CHUNK_CELLS,
    INVALID_ACTION,
    MOVED,
    OUTCOMES,
    RESET,
    START_OPTIONS,
    SignedEdgeTruth,
    TopoNavEnv,
    episode_start,
)
from planners.td_dijkstra import SearchScratch, TimeDependentPlanner, clock_cell, search_scratch

# info["outcome"] holds codes: code c is OUTCOMES[c] (the single env's string), so
# `OUTCOME_NAMES[info["outcome"]]` decodes a batch and OUTCOME_CODES[name] encodes one.
OUTCOME_DTYPE = np.uint8
OUTCOME_NAMES = np.array(OUTCOMES)
OUTCOME_CODES = {name: OUTCOME_DTYPE(code) for code, name in enumerate(OUTCOMES)}
AUTORESET_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED)
# make_vec's arguments of the vector env that a robot's (single env's) spec leaves out
VECTOR_KWARGS = (
    "num_envs",
    "vectorization_mode",
    "vector_kwargs",
    "wrappers",
    "flatten",
    "autoreset_mode",
)
# What `_step_robots` answers instead of the number of robots whose episodes ended.
MISSING_TRUTH, BAD_ACTIONS = -1, -2
NO_ROBOTS = np.empty(0, dtype=np.int64)
NO_ROBOTS.flags.writeable = False


class NavTables(NamedTuple):
    """What the compiled step reads and never writes: the layout's per-(node, action)
    tables flattened to node * n_actions + action, the robots' truth, the clock, the
    settings, and where each observation key starts in a flat observation."""

    column: np.ndarray
    stay_outcome: np.ndarray
    penalty: np.ndarray
    edge_target: np.ndarray
    mask: np.ndarray  # (n_nodes, n_actions) int8
    truth_filled: np.ndarray  # (n_robots, truth chunks): which chunks are drawn
    truth_signed: np.ndarray  # (n_robots, clock cells, n_edges + 1), `SignedEdgeTruth`
    bin_of_cell: np.ndarray
    features: np.ndarray  # (clock cells, time features) float32
    success_obs: np.ndarray  # (n_nodes, n_bins, max_degree) float32
    duration_obs: np.ndarray
    origin: float
    step: float
    cells: int
    reward_scale: float
    time_budget: float
    max_steps: int
    goal_shaping: float
    # what an episode start without options draws from (`episode_start`): a time in the act
    # part (`first_start` to `act_end` leaving `time_budget`) or among `allowed_starts`
    # (empty: any), a start node, and a goal among `goal_nodes[goal_start[n]:goal_start[n
    # + 1]]`, the goals of start node n
    first_start: float
    act_end: float
    allowed_starts: np.ndarray
    start_nodes: np.ndarray
    goal_start: np.ndarray
    goal_nodes: np.ndarray
    at_node: int
    at_goal: int
    at_time: int
    at_edge_success: int
    at_edge_duration: int
    at_goal_time: int
    at_action_goal_time: int
    at_action_delay: int
    at_stay: int
    at_action_mask: int


class Robots(NamedTuple):
    """The robots' state, one entry per robot, changed in place by the compiled step."""

    node: np.ndarray
    goal: np.ndarray
    time: np.ndarray
    cell: np.ndarray  # the clock cell of `time`, kept by the observation passes
    moved_at: np.ndarray  # when the robot last moved (or its episode began)
    deadline: np.ndarray
    steps: np.ndarray
    done: np.ndarray
    potential: np.ndarray  # the goal-shaping potential of the robot's observation
    observation: np.ndarray  # (N, D) float32: `spaces.flatten` of each robot's last one
    action_mask: np.ndarray  # (N, n_actions) int8: its "action_mask" (its node's valid actions)
    node_seconds: np.ndarray  # (N,) the `GoalSeconds` of the last observations
    action_seconds: np.ndarray  # (N, n_actions)


class GoalProfiles:
    """The `GoalProfile`s of the goals the robots have had, joined for the compiled passes:
    `values()` is (row_of_goal, pieces, bucket, searching), goal g's bucket index
    `bucket[row]` (row = `row_of_goal[g]`, NOT_MET for a goal not met yet, SEARCH_ROW for a
    goal whose profile is over budget: its seconds are searched) as positions in the joined
    `pieces`, and whether any goal met is SEARCH_ROW.
    `add(goals)` computes the profiles of new goals and joins them in (rows and pieces
    appended after those of the goals met before, which stay where they are), answering
    whether there were any. Memory grows with the goals met: each a row of at most
    MAX_BUCKET_ENTRIES int32 (`bucket_grid`) and its pieces."""

    def __init__(self, planner: TimeDependentPlanner, n_nodes: int):
        self.planner = planner
        self._row_of_goal = np.full(n_nodes, NOT_MET, dtype=np.int64)
        graph = planner.search_graph
        n_buckets = bucket_grid(graph.step, graph.cost.shape[0], n_nodes)[1]
        # rows for goals to come are kept (doubling), so joining n goals copies O(n) rows
        self._bucket = np.zeros((1, n_nodes, n_buckets + 3), dtype=BUCKET_DTYPE)
        self._n_rows = 0
        self._values: tuple = (self._row_of_goal, np.zeros((0, 3)), self._bucket, False)

    def add(self, goals: np.ndarray) -> bool:
        new = [goal for goal in sorted(set(goals.tolist())) if self._row_of_goal[goal] == NOT_MET]
        if not new:
            return False
        profiles = [profile_of(self.planner, goal) for goal in new]
        for goal, profile in zip(new, profiles, strict=True):
            if profile.over_budget:
                self._row_of_goal[goal] = SEARCH_ROW
        new = [goal for goal in new if self._row_of_goal[goal] == NOT_MET]
        profiles = [profile for profile in profiles if not profile.over_budget]
        pieces = np.concatenate([self._values[1], *(profile.pieces for profile in profiles)])
        if pieces.shape[0] > np.iinfo(BUCKET_DTYPE).max:
            raise MemoryError(
                f"the goal profiles of {self._n_rows + len(new)} goals hold {pieces.shape[0]} "
                f"pieces, more than {BUCKET_DTYPE.__name__} positions reach"
            )
        self._reserve(self._n_rows + len(new))
        base = self._values[1].shape[0]
        for goal, profile in zip(new, profiles, strict=True):
            self._bucket[self._n_rows] = profile.bucket + base
            self._row_of_goal[goal] = self._n_rows
            self._n_rows += 1
            base += profile.pieces.shape[0]
        searching = bool(np.any(self._row_of_goal == SEARCH_ROW))
        self._values = (self._row_of_goal, pieces, self._bucket, searching)
        return True

    def _reserve(self, n_rows: int) -> None:
        if n_rows > self._bucket.shape[0]:
            rows = max(n_rows, 2 * self._bucket.shape[0])
            grown = np.zeros((rows, *self._bucket.shape[1:]), dtype=BUCKET_DTYPE)
            grown[: self._n_rows] = self._bucket[: self._n_rows]
            self._bucket = grown

    def values(self) -> tuple:
        return self._values


NOT_MET, SEARCH_ROW = -1, -2  # `GoalProfiles`' rows of goals without a joined profile


@structref.register
class NavStateType(StateType):
    """The numba type of a `NavState`."""


class NavState(StateProxy):
    """What the compiled passes read and write besides a step's actions and results, behind
    one reference (see `chronoenv.envs.compiled_state`): `tables` (NavTables), `plan`
    (GoalPlan), `profile` (`GoalProfiles.values`), `robots` (Robots), `resetting` and
    `chunks` (see `_step_robots`), `scratch` (the SearchScratch of the goals searched)."""


structref.define_proxy(
    NavState,
    NavStateType,
    ["tables", "plan", "profile", "robots", "resetting", "chunks", "scratch"],
)


@numba.njit(cache=True)
def _new_nav_state(
    table_values, plan_values, profile_values, robot_values, resetting, chunks, scratch_values
):
    tables, plan = NavTables(*table_values), goal_plan_of(plan_values)
    robots, scratch = Robots(*robot_values), SearchScratch(*scratch_values)
    return NavState(tables, plan, profile_values, robots, resetting, chunks, scratch)


class StepResult(NamedTuple):
    """What one step gives each robot, written by `_step_robots`."""

    reward: np.ndarray
    duration: np.ndarray
    outcome: np.ndarray  # OUTCOME_DTYPE codes, indices into OUTCOMES
    terminated: np.ndarray
    truncated: np.ndarray


# Caps checked before anything is allocated: the robots of one vector env, and the floats
# of one batch of their observations (num_envs x the flat observation's size; 2**27 float32
# is 512 MiB, and the env keeps a few such batches).
MAX_NUM_ENVS = 2**16
MAX_BATCH_FLOATS = 2**27


def _check_batch_size(num_envs: int, observation_size: int) -> None:
    if num_envs * observation_size > MAX_BATCH_FLOATS:
        raise ValueError(
            f"num_envs={num_envs} robots of {observation_size} observation floats each would "
            f"be {num_envs * observation_size} floats per batch, over the cap of "
            f"{MAX_BATCH_FLOATS}: use fewer robots or a smaller world"
        )


class VectorTopoNavEnv(KernelHolder, VectorEnv):
    """`num_envs` TopoNav robots on one world, stepped together with numpy.

    `gymnasium.make_vec("chronoenv/TopoNav-v0", num_envs=N, config={...})` returns it (the
    id's `vector_entry_point`; config keys may also be keyword arguments, as for
    `TopoNavEnv`). Every robot is exactly a `TopoNavEnv` with the same config
    (see its docstring for spaces, rewards and episode ends): robot i reset with seed s + i
    (`reset(seed=s)`) and given the same actions follows the same trajectory, observation for
    observation, as a `TopoNavEnv` reset with seed s + i, because each robot has its own
    generator, drawn from in the same order (three uniforms per episode start, a day of
    truth cells when an attempt first needs it).

    Autoreset (`autoreset_mode`, as Gymnasium's SyncVectorEnv takes it):

    - NEXT_STEP (the default, Gymnasium 1.x's): the step that ends a robot's episode
      returns its final observation and info["is_success"]; the next step resets it,
      ignores its action, and returns the new episode's first observation with reward 0,
      terminated and truncated False and info["outcome"] the code of "reset".
    - SAME_STEP (what SB3's VecEnvs do): the step that ends a robot's episode also resets
      it. It returns the step's reward, terminated and truncated, the new episode's first
      observation, and that reset's info; info["final_obs"] (an object array: the robot's
      final observation, None for the others) and info["final_info"] (the step's info,
      "is_success" included; 0 or None for the other robots) hold what the ended
      episode's last step gave, each with its "_final_obs" / "_final_info" mask: key for
      key, dtype for dtype what a SyncVectorEnv of single envs gives.

    - DISABLED: nothing resets by itself; the user resets ended robots with
      `reset(options={"reset_mask": terminated | truncated})`, and a step while a robot's
      episode has ended and it was not reset raises `ResetNeeded`.

    Either way robot i draws what a single env reset after every episode end draws.

    `reset(seed, options)`: `seed` an int (robot i gets seed + i), a list of N seeds or
    None; `options` the start options of `TopoNavEnv` ("start_time", "start_node", "goal")
    applied to every robot reset, and "reset_mask" (bool array of shape (N,)) to reset only
    some robots. Infos hold arrays of N values with Gymnasium's "_key" masks: "sim_time",
    "duration", "action_mask", "outcome". Unlike the single env's string, "outcome" is a
    uint8 code (OUTCOME_DTYPE), code c meaning `OUTCOMES[c]` ("moved", "failed", "waited",
    "invalid", "reset"): decode a batch with `OUTCOME_NAMES[info["outcome"]]`, encode a
    name with `OUTCOME_CODES[name]` (0, as Gymnasium fills numbers, where the mask is
    False). No rendering. A step before the first reset
    raises Gymnasium's `ResetNeeded`, as a SyncVectorEnv does. Besides Gymnasium's
    interface, `step_batch(actions)` steps a SAME_STEP env without building the info dict
    (for SB3's `planners.rl.vec_env.NativeVecEnv`) and `action_masks()` answers every
    robot's valid actions.

    `call(name, *args, **kwargs)`, `get_attr(name)`, `set_attr(name, values)` and the
    tuples `np_random` / `np_random_seed` behave as SyncVectorEnv's over each robot's
    `RobotView` (its generator and seed - from fresh entropy if never seeded, -1 once set
    by `set_attr("np_random", ...)` -, its spec, spaces and `action_masks()`, and the world,
    forecast, config and settings all robots share); an unknown name raises AttributeError.

    Sizes are capped before allocating: `num_envs` <= MAX_NUM_ENVS (65536), and
    `num_envs` x the flat observation's size <= MAX_BATCH_FLOATS (2**27); a ValueError
    names `num_envs` otherwise.

    `flatten=True` (`make_vec(..., flatten=True)`): observations are an (N, D) float32
    array whose rows are `gymnasium.spaces.flatten` of the Dict observations
    (`dict_observation_space` keeps the Dict), for SB3's `MlpPolicy`. Gymnasium's
    `FlattenObservation` gives float64 rows of the same values (every entry is a float32
    or a small integer, exact in float32): `obs.astype(np.float64)` is exactly its output.
    float32 because SB3's torch policies take float32 (so `planners.rl.vec_env` hands the
    rows over without a cast) and it halves the batch's memory. One compiled pass
    (`_step_robots`) steps every robot and writes its observation straight into such a row;
    a Dict observation's float keys are column views of one fresh copy of the rows (not
    C-contiguous), its "node", "goal" and "action_mask" fresh arrays of their own.
    """

    # gymnasium's VectorEnv declares `metadata` an instance attribute, so no ClassVar here
    metadata: dict[str, Any] = {  # noqa: RUF012
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }
    kernel_attributes = ("_state", "_step_kernel", "_observe_kernel", "_start_kernel")

    def __init__(
        self,
        num_envs: int = 1,
        config: Mapping | None = None,
        render_mode: str | None = None,
        flatten: bool = False,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **config_keys: Any,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if num_envs > MAX_NUM_ENVS:
            raise ValueError(f"num_envs is {num_envs}, over the cap of {MAX_NUM_ENVS} robots")
        if render_mode is not None:
            raise ValueError(f"VectorTopoNavEnv does not render, got render_mode={render_mode!r}")
        if not isinstance(flatten, bool):
            raise TypeError(f"flatten must be a bool, got {flatten!r}")
        if autoreset_mode not in AUTORESET_MODES + tuple(m.value for m in AUTORESET_MODES):
            raise ValueError(
                f"autoreset_mode must be one of {AUTORESET_MODES}, got {autoreset_mode!r}"
            )
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        # One single env holds the shared configuration, world, forecast and tables.
        self._template = TopoNavEnv(config, **config_keys)
        self.config = self._template.config
        self.world, self.forecast = self._template.world, self._template.forecast
        self.clock, self.layout = self._template.clock, self._template.layout
        self.settings = self._template.settings
        self.num_envs = num_envs
        self.render_mode = None
        self.flatten = flatten
        self.single_action_space = self._template.action_space
        self.dict_observation_space = self.layout.observation_space()
        flat_space = flat_box(self.dict_observation_space)
        _check_batch_size(num_envs, flat_space.shape[0])
        self.single_observation_space = flat_space if flatten else self.dict_observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.truth = SignedEdgeTruth(self.world, self.clock, num_envs, self.settings.wait_seconds)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._rng_seeds: list[int | None] = [None] * num_envs  # -1: a generator set by the user
        self._unseeded = (None,) * num_envs  # the seeds of an autoreset
        self._views = tuple(RobotView(self, robot) for robot in range(num_envs))
        self._all = np.arange(num_envs)
        self._all_included = np.ones((4, num_envs), dtype=bool)  # infos' masks (copied: faster)
        self._all_included.flags.writeable = False
        self._n_actions = self.layout.n_actions
        self._slices = flat_slices(self.dict_observation_space)
        # per key of a Dict observation: its columns of the flat rows (None: an int key)
        self._dict_columns = tuple(
            (key, self._slices[key] if space.dtype == np.float32 else None)
            for key, space in self.dict_observation_space.spaces.items()
        )
        # The kernels take plain tuples (quick to pass to numba, see
        # `planners.td_dijkstra.CompiledGraph`) and name their fields again.
        self._table_values = tuple(self._nav_tables())
        planner = self._template.goal_times.planner
        self._plan_values = GoalPlan(planner.search_graph, self.settings.wait_seconds).values()
        self._profiles = GoalProfiles(planner, self.layout.n_nodes)
        self._scratch_values = tuple(search_scratch(planner.search_graph))
        self.robots = self._new_robots(flat_space.shape[0])
        self._robot_values = tuple(self.robots)
        self._flat = self.robots.observation
        self._chunks = np.full(num_envs, -1)  # the truth chunks a step finds undrawn
        self._uniforms = np.zeros((num_envs, 3))  # each robot's draws of its episode start
        self._resetting = np.zeros(num_envs, dtype=bool)  # the robots a NEXT_STEP step resets
        self._ended = NO_ROBOTS  # the robots whose episodes the last step ended
        self._started = False
        self._new_state()

    def _new_robots(self, observation_size: int) -> Robots:
        """The robots' arrays before their first reset (every robot at node 0)."""
        n = self.num_envs
        return Robots(
            node=np.zeros(n, dtype=np.int64),
            goal=np.zeros(n, dtype=np.int64),
            time=np.zeros(n),
            cell=np.zeros(n, dtype=np.int64),
            moved_at=np.zeros(n),
            deadline=np.zeros(n),
            steps=np.zeros(n, dtype=np.int64),
            done=np.zeros(n, dtype=bool),
            potential=np.zeros(n),
            observation=np.zeros((n, observation_size), np.float32),
            action_mask=np.repeat(self.layout.mask[:1], n, axis=0),
            node_seconds=np.zeros(n),
            action_seconds=np.full((n, self._n_actions), np.inf),
        )

    def _new_state(self) -> None:
        """The `NavState` of the env's arrays (again when `_profiles` joined new goals) and
        the machine code of the kernels for it."""
        self._state = _new_nav_state(
            self._table_values,
            self._plan_values,
            self._profiles.values(),
            self._robot_values,
            self._resetting,
            self._chunks,
            self._scratch_values,
        )
        self._step_kernel = machine_code(_step_robots, self._state, self._all, self._new_result())
        self._observe_kernel = machine_code(_observe_robots, self._state, self._all)
        self._start_kernel = machine_code(_start_episodes, self._state, self._all, self._uniforms)

    def _nav_tables(self) -> NavTables:
        layout, clock, settings, at = self.layout, self.clock, self.settings, self._slices
        allowed = self._template._allowed_starts
        goal_sizes = [goals.size for goals in layout.goals]
        return NavTables(
            column=layout.column.ravel(),
            stay_outcome=layout.stay_outcome.ravel(),
            penalty=(layout.stay_outcome == INVALID_ACTION).ravel()
            * settings.invalid_action_penalty,
            edge_target=layout.edge_target,
            mask=layout.mask,
            truth_filled=self.truth.filled,
            truth_signed=self.truth.signed,
            bin_of_cell=layout.bin_of_cell,
            features=clock.features,
            success_obs=layout.success_obs,
            duration_obs=layout.duration_obs,
            origin=float(clock.origin),
            step=float(clock.step),
            cells=int(clock.count),
            reward_scale=float(settings.reward_scale),
            time_budget=float(settings.time_budget),
            max_steps=int(settings.max_steps),
            goal_shaping=float(settings.goal_shaping),
            first_start=float(clock.start),
            act_end=float(clock.end),
            allowed_starts=np.empty(0) if allowed is None else allowed,
            start_nodes=layout.start_nodes.astype(np.int64),
            goal_start=np.concatenate([[0], np.cumsum(goal_sizes)]).astype(np.int64),
            goal_nodes=np.concatenate(layout.goals).astype(np.int64),
            **{f"at_{key}": columns.start for key, columns in at.items()},
        )

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: Mapping | None = None,
    ):
        seeds = self._seeds(seed)
        super().reset(seed=seed if isinstance(seed, int) else None)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        options = reset_options(options, START_OPTIONS, type(self).__name__)
        if mask is None:
            robots = self._all
        else:
            if not self._started:
                raise ValueError("options['reset_mask'] needs a first reset of every robot")
            mask = np.asarray(mask)
            if mask.dtype != bool or mask.shape != (self.num_envs,) or not mask.any():
                raise ValueError(
                    f"options['reset_mask'] must be a bool array of shape ({self.num_envs},) "
                    f"with a True value, got {mask!r}"
                )
            robots = np.flatnonzero(mask)
        self._restart(robots, seeds, options)
        self._ended = np.flatnonzero(self.robots.done)  # robots a reset_mask left out
        self._started = True
        included = np.zeros(self.num_envs, dtype=bool)
        included[robots] = True
        outcome = np.full(self.num_envs, RESET, dtype=OUTCOME_DTYPE)
        infos = self._infos(np.zeros(self.num_envs), outcome, np.repeat(included[None], 4, 0))
        if mask is not None:  # as SyncVectorEnv: the robots left out have no info values
            infos = {key: _masked(v, included) if key[0] != "_" else v for key, v in infos.items()}
        return self._observation(), infos

    def step(self, actions):
        reward, duration, outcome, terminated, truncated = self._advance(actions)
        infos = self._infos(duration, outcome, self._all_included.copy())
        if self._ended.size:
            done = self.robots.done.copy()
            infos["is_success"], infos["_is_success"] = terminated.copy(), done
            if self.autoreset_mode == AutoresetMode.SAME_STEP:
                infos = self._same_step_infos(done, duration, outcome, infos)
        return self._observation(), reward, terminated, truncated, infos

    def step_batch(self, actions):
        """`step` without Gymnasium's info dict, for a SAME_STEP env (what
        `planners.rl.vec_env.NativeVecEnv` hands to SB3): (observations, rewards,
        terminated, truncated, ended, final_obs) where `ended` holds the robots whose
        episodes this step ended (and reset) and `final_obs` their final observations, one
        row (or one entry of each key) per ended robot."""
        if self.autoreset_mode != AutoresetMode.SAME_STEP:
            raise RuntimeError("step_batch() needs autoreset_mode AutoresetMode.SAME_STEP")
        reward, _, _, terminated, truncated = self._advance(actions)
        ended, final_obs = self._ended, self._reset_ended()
        return self._observation(), reward, terminated, truncated, ended, final_obs

    def action_masks(self) -> np.ndarray:
        """Every robot's valid actions now, (num_envs, n_actions) bool (sb3-contrib's name)."""
        return self.robots.action_mask.astype(bool)

    def robot_rng(self, robot: int) -> np.random.Generator:
        """Robot `robot`'s generator, made from fresh entropy if it has none yet (as a
        single env's `np_random`)."""
        rng = self._rngs[robot]
        if rng is None:
            rng, self._rng_seeds[robot] = seeding.np_random()
            self._rngs[robot] = rng
        return rng

    def set_robot_rng(self, robot: int, rng: np.random.Generator) -> None:
        """Give robot `robot` the generator `rng`; its seed becomes -1 (unknown), as when a
        single env's `np_random` is set."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"np_random must be a numpy Generator, got {rng!r}")
        self._rngs[robot], self._rng_seeds[robot] = rng, -1

    @property  # type: ignore[misc]
    def np_random(self) -> tuple[np.random.Generator, ...]:  # type: ignore[override]
        """The robots' generators, one per robot (SyncVectorEnv's `np_random`)."""
        return self.get_attr("np_random")

    @property
    def np_random_seed(self) -> tuple[int, ...]:  # type: ignore[override]
        """The robots' seeds, one per robot (SyncVectorEnv's `np_random_seed`): a robot
        never seeded gets one from fresh entropy, -1 after `set_attr("np_random", ...)`."""
        return self.get_attr("np_random_seed")

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """As SyncVectorEnv's `call`: per robot (its `RobotView`), attribute `name` called
        with the arguments if callable, else its value."""
        values = (view.attribute(name) for view in self._views)
        return tuple(value(*args, **kwargs) if callable(value) else value for value in values)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Attribute `name` of each robot's `RobotView`, one per robot."""
        return self.call(name)

    def set_attr(self, name: str, values: Any) -> None:
        """As SyncVectorEnv's `set_attr`: a list or tuple gives one value per robot, any
        other value goes to every robot. Only "np_random" may be set (see `RobotView`)."""
        if not isinstance(values, list | tuple):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(
                f"set_attr({name!r}, values) takes one value or {self.num_envs} values, "
                f"got {len(values)}"
            )
        for view, value in zip(self._views, values, strict=True):
            view.set(name, value)

    def _reset_ended(self) -> np.ndarray | dict:
        """SAME_STEP: reset the robots whose episodes the step ended; their final
        observations, one row (or one entry of each key) per robot."""
        ended = self._ended
        final_obs = self._observation(ended)  # fresh even when empty: a caller may write it
        if ended.size:
            self._restart(ended, self._unseeded, {})
        return final_obs

    def _advance(self, actions) -> tuple[np.ndarray, ...]:
        """Step every robot (`_step_robots`): (reward, duration, outcome, terminated,
        truncated). Draws the truth chunks the step needs first, resets the robots a
        NEXT_STEP step resets after it, and keeps in `_ended` the robots whose episodes it
        ended. A refused step changes nothing."""
        if not self._started:
            raise ResetNeeded("step() before reset(): call reset() first")
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or actions.dtype.kind not in "iu":
            raise ValueError(
                f"actions must be {self.num_envs} integers, got {actions.dtype} {actions.shape}"
            )
        # the kernel's machine code takes contiguous int64 only
        actions = np.ascontiguousarray(actions, dtype=np.int64)
        if self.autoreset_mode == AutoresetMode.DISABLED and self.robots.done.any():
            raise ResetNeeded(
                f"robots {np.flatnonzero(self.robots.done).tolist()} ended their episodes and "
                "autoreset_mode is DISABLED: reset them first, e.g. "
                "reset(options={'reset_mask': terminated | truncated})"
            )
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        resetting = self._resetting  # all False in SAME_STEP
        if next_step:
            np.copyto(resetting, self.robots.done)
        arrays = self._new_result()
        ended = self._step_kernel(self._state, actions, arrays)
        if ended == MISSING_TRUTH:  # nothing changed: draw the chunks, then step
            for robot in np.flatnonzero(self._chunks >= 0).tolist():
                self.truth.fill(robot, int(self._chunks[robot]), self.robot_rng(robot))
            ended = self._step_kernel(self._state, actions, arrays)
        if ended == BAD_ACTIONS:
            raise ValueError(f"actions {actions} are not all in {self.single_action_space}")
        if next_step and self._ended.size:  # (x.nonzero()[0] is np.flatnonzero's, 6x faster)
            self._restart(resetting.nonzero()[0], self._unseeded, {})
        self._ended = self.robots.done.nonzero()[0] if ended else NO_ROBOTS
        return StepResult(*arrays)

    def _new_result(self) -> tuple[np.ndarray, ...]:
        """Fresh arrays for a step's `StepResult`, as the plain tuple the kernel takes (one
        crosses into compiled code faster than a NamedTuple)."""
        n, empty = self.num_envs, np.empty  # (one array each: rows of one block cost more)
        return empty(n), empty(n), empty(n, OUTCOME_DTYPE), empty(n, np.bool_), empty(n, np.bool_)

    def _same_step_infos(
        self, done: np.ndarray, duration: np.ndarray, outcome: np.ndarray, infos: dict
    ) -> dict:
        """SAME_STEP: reset the robots `done` now. The step's infos become their
        "final_info" (beside their "final_obs"); the reset's infos take their places."""
        final_obs = np.full(self.num_envs, None, dtype=object)
        ended = self._ended
        final_rows = self._reset_ended()
        for k, robot in enumerate(ended.tolist()):
            final_obs[robot] = self._row(final_rows, k)
        final_info = {
            key: _masked(value, done) for key, value in infos.items() if not key.startswith("_")
        }
        final_info.update({f"_{key}": done.copy() for key in list(final_info)})
        restarted = self._infos(
            np.where(done, 0.0, duration),
            np.where(done, RESET, outcome),
            self._all_included.copy(),
        )
        restarted.update(
            final_obs=final_obs, _final_obs=done, final_info=final_info, _final_info=done.copy()
        )
        return restarted

    @staticmethod
    def _row(observation: np.ndarray | dict, robot: int) -> np.ndarray | dict:
        if isinstance(observation, np.ndarray):
            return observation[robot]
        return {key: value[robot] for key, value in observation.items()}

    def _seeds(self, seed) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, int) and not isinstance(seed, bool):
            return [seed + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed must be an int or {self.num_envs} seeds, got {len(seeds)}")
        return seeds

    def _restart(self, robots: np.ndarray, seeds: Sequence, options: dict) -> None:
        """Reset `robots` and observe them (the other robots' rows keep their observations).
        Without options (every autoreset) one compiled pass starts and observes them from
        their draws, unless a goal has no profile yet."""
        if options:
            self._reset_robots(robots, seeds, options)
            observed = False
        else:
            uniforms, rngs = self._uniforms, self._rngs
            for robot in robots.tolist():  # Python ints index faster than numpy ones
                if seeds[robot] is not None:
                    self._reseed(robot, seeding.np_random(seeds[robot]))
                rng = rngs[robot] or self.robot_rng(robot)
                rng.random(out=uniforms[robot])  # the draws of random(3)
            observed = self._start_kernel(self._state, robots, uniforms)
        if not observed:
            if self._profiles.add(self.robots.goal[robots]):
                self._new_state()
            self._observe_kernel(self._state, robots)

    def _reseed(self, robot: int, seeded: tuple[np.random.Generator, int]) -> None:
        """Give `robot` the (generator, seed) of `seeding.np_random` and forget its truth."""
        self._rngs[robot], self._rng_seeds[robot] = seeded
        self.truth.forget(robot)

    def _reset_robots(self, robots: np.ndarray, seeds: Sequence, options: dict) -> None:
        """Start `robots` on episodes from `options` (not observed). Every robot's start is
        found before any robot changes: one that raises (e.g. a goal that a robot's drawn
        start cannot reach) leaves every robot, generator and truth as it was."""
        state, clock, budget = self.robots, self.clock, self.settings.time_budget
        world, layout, allowed = self.world, self.layout, self._template._allowed_starts
        drawn, kept = [], []  # (robot, its new (generator, seed) or None, its start); rng states
        try:
            for robot in robots.tolist():
                seeded = None if seeds[robot] is None else seeding.np_random(seeds[robot])
                rng = self.robot_rng(robot) if seeded is None else seeded[0]
                if seeded is None:
                    kept.append((rng, rng.bit_generator.state))
                episode = episode_start(
                    world, layout, clock, budget, rng.random(3), options, allowed
                )
                drawn.append((robot, seeded, episode))
        except Exception:
            for rng, bit_state in kept:
                rng.bit_generator.state = bit_state
            raise
        for robot, seeded, (start_time, start, goal) in drawn:
            if seeded is not None:
                self._reseed(robot, seeded)
            state.time[robot] = state.moved_at[robot] = start_time
            state.deadline[robot] = clock.deadline(start_time, budget)
            state.node[robot], state.goal[robot] = start, goal
            state.steps[robot], state.done[robot] = 0, False

    def _observation(self, robots: np.ndarray | None = None) -> np.ndarray | dict:
        """Fresh arrays of the observations of `robots` (default: every robot), the flat
        rows or the Dict built from their slices."""
        rows = self._flat.copy() if robots is None else self._flat[robots]
        if self.flatten:
            return rows
        state = self.robots
        parts = (state.node, state.goal, state.action_mask)
        ints = [part.copy() if robots is None else part[robots] for part in parts]
        int_keys = dict(zip(("node", "goal", "action_mask"), ints, strict=True))
        # One copy of the rows, the float keys its column views (a strided copy per key
        # costs more than the whole copy).
        return {
            key: int_keys[key] if columns is None else rows[:, columns]
            for key, columns in self._dict_columns
        }

    def _infos(self, duration: np.ndarray, outcome: np.ndarray, masks: np.ndarray) -> dict:
        """The infos of a step or reset: `outcome` OUTCOME_DTYPE codes, `masks` the (4, N)
        "_key" masks of the keys in order (one array, each key a row)."""
        return {
            "sim_time": self.robots.time.copy(),
            "_sim_time": masks[0],
            "duration": duration,
            "_duration": masks[1],
            "action_mask": self.robots.action_mask.copy(),
            "_action_mask": masks[2],
            "outcome": outcome,
            "_outcome": masks[3],
        }


class RobotView:
    """Robot `robot` of a `VectorTopoNavEnv` as the single `TopoNavEnv` it steps like: what
    `call`, `get_attr` and `set_attr` reach, as a SyncVectorEnv reaches its sub-envs.

    Its own: `np_random` (settable, as on a single env), `np_random_seed`, `spec` (the
    vector env's without make_vec's vector arguments), `action_space`, `observation_space`
    and `action_masks()`. `SHARED` names are the env's single-env template's, the same
    objects for every robot; they cannot be set per robot (make an env with another config).
    """

    SHARED = (
        *("world", "forecast", "config", "settings", "layout", "clock", "goal_times"),
        *("metadata", "render_mode"),
    )
    OWN = (
        *("np_random", "np_random_seed", "spec", "action_space", "observation_space"),
        "action_masks",
    )

    def __init__(self, env: VectorTopoNavEnv, robot: int):
        self._env, self._robot = env, robot

    @property
    def np_random(self) -> np.random.Generator:
        return self._env.robot_rng(self._robot)

    @property
    def np_random_seed(self) -> int:
        self._env.robot_rng(self._robot)
        return int(self._env._rng_seeds[self._robot])  # type: ignore[arg-type]

    @property
    def spec(self) -> EnvSpec | None:
        spec = self._env.spec
        if spec is None:
            return None
        kwargs = {key: value for key, value in spec.kwargs.items() if key not in VECTOR_KWARGS}
        return dataclasses.replace(spec, kwargs=kwargs)

    @property
    def action_space(self) -> Any:
        return self._env.single_action_space

    @property
    def observation_space(self) -> Any:
        return self._env.single_observation_space

    def action_masks(self) -> np.ndarray:
        return self._env.layout.mask[self._env.robots.node[self._robot]].astype(bool)

    def attribute(self, name: str) -> Any:
        if name in self.SHARED:
            return getattr(self._env._template, name)
        if name in self.OWN:
            return getattr(self, name)
        raise AttributeError(
            f"a VectorTopoNavEnv robot has no attribute {name!r} for call/get_attr; it has "
            f"{sorted(self.SHARED + self.OWN)}"
        )

    def set(self, name: str, value: Any) -> None:
        if name != "np_random":
            self.attribute(name)  # an unknown name says so first
            raise AttributeError(
                f"set_attr cannot set {name!r} per robot: only 'np_random' is a robot's own; "
                "the others are shared by every robot (make a new env with another config)"
            )
        self._env.set_robot_rng(self._robot, value)


def _masked(value: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """`value` where `mask` holds, else what SyncVectorEnv leaves there: 0 (None in an
    object array)."""
    kept = np.full_like(value, None) if value.dtype == object else np.zeros_like(value)
    kept[mask] = value[mask]
    return kept


@numba.njit(cache=True)
def _step_robots(state, actions, result):
    """One step of every robot, exactly `TopoNavEnv.step` per robot, in place: the number
    of robots whose episodes it ended. Having changed nothing, BAD_ACTIONS when an action is
    out of range, MISSING_TRUTH when a robot's truth chunk is not drawn yet.

    `chunks[r]` is the truth chunk robot r's step reads when not drawn yet, else -1 (also
    for a robot reset in this step: it draws nothing).

    A robot `resetting` (NEXT_STEP: its episode ended in the last step) ignores its action:
    duration and reward 0, outcome RESET, neither terminated nor truncated; the caller resets
    and observes it after this pass. Every other robot: its action's truth in its clock cell
    (success and duration) moves it or not, its time advances, the step is counted; reward
    minus the scaled duration, minus the penalty of an invalid action; terminated at its
    goal, else truncated at its deadline or `max_steps`; its observation written to its row
    of `robots.observation` (and its goal seconds), and the goal shaping
    `goal_shaping * (potential - previous potential)` added to its reward.

    Robots are independent, so all of them move, then all of them are observed: each loop
    reads only arrays taken out of the state once (a field read, a view or a call increfs
    and decrefs its arrays atomically, which in a loop costs more than a robot's step).
    """
    tables, resetting = state.tables, state.resetting
    refused = _refusal(tables, state.robots.cell, resetting, state.chunks, actions)
    if refused != 0:
        return refused
    ended = _move_robots(tables, state.robots, resetting, actions, result)
    _observe_rows(state, np.flatnonzero(~resetting), result[0], tables.goal_shaping)
    return ended


@numba.njit(cache=True)
def _refusal(tables, cell, resetting, chunks, actions):
    """BAD_ACTIONS or MISSING_TRUTH (see `_step_robots`, which fills `chunks` here), else 0."""
    n_actions, filled = tables.mask.shape[1], tables.truth_filled
    missing = False
    for r in range(actions.shape[0]):
        if actions[r] < 0 or actions[r] >= n_actions:
            return BAD_ACTIONS
        chunk = cell[r] // CHUNK_CELLS
        chunks[r] = -1 if resetting[r] or filled[r, chunk] else chunk
        missing |= chunks[r] >= 0
    return MISSING_TRUTH if missing else 0


@numba.njit(cache=True)
def _move_robots(tables, robots, resetting, actions, result):
    """The moves of `_step_robots`, its observations aside: the number of episodes ended."""
    reward, duration, outcome, terminated, truncated = result
    column, stay_outcome, penalty = tables.column, tables.stay_outcome, tables.penalty
    edge_target, signed = tables.edge_target, tables.truth_signed
    node, goal, time, moved_at = robots.node, robots.goal, robots.time, robots.moved_at
    deadline, steps, done, cell = robots.deadline, robots.steps, robots.done, robots.cell
    n_actions = tables.mask.shape[1]
    reward_scale, max_steps = tables.reward_scale, tables.max_steps
    # The truth read first, in a loop of its own (into `duration` and `terminated`): its
    # loads, cache misses in tables of robots x days, overlap when no branch waits on them.
    for r in range(actions.shape[0]):
        if not resetting[r]:
            attempt = signed[r, cell[r], column[node[r] * n_actions + actions[r]]]
            duration[r], terminated[r] = abs(attempt), not np.signbit(attempt)
    ended = 0
    for r in range(actions.shape[0]):
        if resetting[r]:
            duration[r] = reward[r] = 0.0
            outcome[r] = RESET
            terminated[r] = truncated[r] = False
            continue
        slot = node[r] * n_actions + actions[r]
        seconds = duration[r]
        reward[r] = -reward_scale * seconds - penalty[slot]
        time[r] += seconds
        if terminated[r]:  # the move succeeded
            node[r] = edge_target[column[slot]]
            moved_at[r] = time[r]
            outcome[r] = MOVED
        else:
            outcome[r] = stay_outcome[slot]
        steps[r] += 1
        terminated[r] = node[r] == goal[r]
        truncated[r] = not terminated[r] and (time[r] >= deadline[r] or steps[r] >= max_steps)
        done[r] = terminated[r] or truncated[r]
        ended += done[r]
    return ended


@numba.njit(cache=True)
def _start_episodes(state, which, uniforms):
    """Start robots `which` on new episodes without options, from their three uniforms
    `uniforms[r]`, exactly as `episode_start` draws them and `_reset_robots` keeps them;
    then observe them (`_observe_robots`) and answer True, unless a robot's goal has no
    joined profile yet: then answer False, not observed."""
    tables, robots = state.tables, state.robots
    row_of_goal = state.profile[0]
    allowed, start_nodes = tables.allowed_starts, tables.start_nodes
    goal_start, goal_nodes = tables.goal_start, tables.goal_nodes
    first, end, budget = tables.first_start, tables.act_end, tables.time_budget
    node, goal, time, moved_at = robots.node, robots.goal, robots.time, robots.moved_at
    deadline, steps, done = robots.deadline, robots.steps, robots.done
    joined = True
    for r in which:
        u_time, u_start, u_goal = uniforms[r, 0], uniforms[r, 1], uniforms[r, 2]
        if allowed.shape[0] > 0:
            start_time = allowed[int(u_time * allowed.shape[0])]
        else:
            start_time = first + u_time * (end - budget - first)
        start = start_nodes[int(u_start * start_nodes.shape[0])]
        goals = goal_start[start + 1] - goal_start[start]
        node[r], goal[r] = start, goal_nodes[goal_start[start] + int(u_goal * goals)]
        time[r] = moved_at[r] = start_time
        deadline[r] = min(start_time + budget, end)
        steps[r], done[r] = 0, False
        joined &= row_of_goal[goal[r]] != NOT_MET
    if joined:
        _observe_robots(state, which)
    return joined


@numba.njit(cache=True)
def _observe_robots(state, which):
    """The observations, goal seconds and potentials of robots `which`."""
    _observe_rows(state, which, state.robots.potential, 0.0)


@numba.njit(cache=True)
def _observe_rows(state, which, reward, goal_shaping):
    """Write robot r's observation (for r in `which`) into its row of `robots.observation`
    as `spaces.flatten` lays it out (exactly `TopoNavEnv._observation`) and its goal seconds
    into `robots.node_seconds[r]` and `robots.action_seconds[r]`, its clock cell into
    `robots.cell[r]` (what the next step's truth reads take); add
    `goal_shaping * (potential - robots.potential[r])` to `reward[r]` (unless
    `goal_shaping` is 0) and keep the potential (`goal_potential`, as `TopoNavEnv` does) in
    `robots.potential[r]`."""
    tables, robots, plan = state.tables, state.robots, state.plan
    row_of_goal, pieces, bucket, searching = state.profile
    observation, action_seconds = robots.observation, robots.action_seconds
    node, goal, time, moved_at = robots.node, robots.goal, robots.time, robots.moved_at
    node_seconds, potential, cells = robots.node_seconds, robots.potential, robots.cell
    mask_rows = robots.action_mask
    mask, bin_of_cell, features = tables.mask, tables.bin_of_cell, tables.features
    success_obs, duration_obs = tables.success_obs, tables.duration_obs
    origin, step, last_cell = tables.origin, tables.step, tables.cells - 1
    budget, reward_scale, at_stay = tables.time_budget, tables.reward_scale, tables.at_stay
    at_goal = (tables.at_goal_time, tables.at_action_goal_time, tables.at_action_delay)
    # plain locals and tuples of scalars: an inlined function given a NamedTuple of arrays
    # increfs each of them per robot
    at_layout = (tables.at_node, tables.at_goal, tables.at_time, tables.at_edge_success)
    at_layout = (*at_layout, tables.at_edge_duration, tables.at_action_mask)
    graph = plan.graph
    indptr, targets, cost = graph.indptr, graph.targets, graph.cost
    bins = search_bins(indptr, cost, graph.grid_start, graph.step, plan.wait)
    if searching:  # a pass of its own: a call among the profiles' look-ups slows them
        _search_goal_seconds(state, which)
    for r in which:
        u, t = node[r], time[r]
        cell = clock_cell(origin, step, last_cell, t)
        cells[r] = cell
        _write_layout(
            at_layout,
            observation,
            r,
            u,
            goal[r],
            cell,
            bin_of_cell[cell],
            mask,
            features,
            success_obs,
            duration_obs,
            mask_rows,
        )
        row = row_of_goal[goal[r]]
        if row == SEARCH_ROW:
            seconds = node_seconds[r]  # `_search_goal_seconds`'
        else:
            seconds = profile_goal_seconds(
                indptr, targets, cost, bins, bucket, row, pieces, u, t, goal[r], action_seconds, r
            )
        node_seconds[r] = seconds
        robot_goal_features(
            observation,
            r,
            seconds,
            action_seconds,
            mask,
            u,
            budget,
            at_goal,
        )
        observation[r, at_stay] = stay_feature(t - moved_at[r])
        now = goal_potential(seconds, reward_scale, budget)
        if goal_shaping != 0.0:
            reward[r] += goal_shaping * (now - potential[r])
        potential[r] = now


@numba.njit(cache=True)
def _search_goal_seconds(state, which):
    """The goal seconds of robots `which` whose goals are over budget (`SEARCH_ROW`), by
    `searched_goal_seconds`, into `robots.node_seconds` and `robots.action_seconds`."""
    robots, plan = state.robots, state.plan
    row_of_goal = state.profile[0]
    node, goal, time = robots.node, robots.goal, robots.time
    for r in which:
        if row_of_goal[goal[r]] == SEARCH_ROW:
            robots.node_seconds[r] = searched_goal_seconds(
                plan.graph,
                state.scratch,
                plan.wait,
                node[r],
                time[r],
                goal[r],
                robots.action_seconds,
                r,
            )


@numba.njit(cache=True, inline="always")
def _write_layout(
    at_layout, observation, r, u, g, cell, b, mask, features, success_obs, duration_obs, mask_rows
):
    """Robot r's one-hot node and goal, the time features of clock cell `cell`, the edge
    forecasts of bin b and the action mask of node u, element by element into row r of
    `observation` (a row view would incref it), the mask also into `mask_rows[r]`;
    `at_layout` the columns they start at. A one-hot already at its node (the row holds
    zeros or the last observation's one-hots) is left as it is."""
    n_nodes, n_actions = mask.shape
    at_node, at_goal, at_time, at_success, at_duration, at_action_mask = at_layout
    for at, hot in ((at_node, u), (at_goal, g)):
        if observation[r, at + hot] != 1.0:
            for k in range(n_nodes):
                observation[r, at + k] = 1.0 if k == hot else 0.0
    for k in range(features.shape[1]):
        observation[r, at_time + k] = features[cell, k]
    for k in range(n_actions - 1):
        observation[r, at_success + k] = success_obs[u, b, k]
        observation[r, at_duration + k] = duration_obs[u, b, k]
    for a in range(n_actions):
        observation[r, at_action_mask + a] = mask_rows[r, a] = mask[u, a]
