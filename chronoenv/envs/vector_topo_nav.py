"""TopoNav for N robots at once, stepped with numpy: the native vector env of the id."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from chronoenv.envs.base import reset_options
from chronoenv.envs.goal_times import GoalTimes, goal_observations, stay_observation
from chronoenv.envs.topo_nav import (
    CHUNK_CELLS,
    INVALID_ACTION,
    MOVED,
    OUTCOMES,
    RESET,
    START_OPTIONS,
    EdgeTruth,
    TopoNavEnv,
    episode_deadline,
    episode_start,
)

OUTCOME_NAMES = np.array(OUTCOMES)


class VectorTopoNavEnv(VectorEnv):
    """`num_envs` TopoNav robots on one world, stepped together with numpy.

    `gymnasium.make_vec("chronoenv/TopoNav-v0", num_envs=N, config={...})` returns it (the
    id's `vector_entry_point`). Every robot is exactly a `TopoNavEnv` with the same config
    (see its docstring for spaces, rewards and episode ends): robot i reset with seed s + i
    (`reset(seed=s)`) and given the same actions follows the same trajectory, observation for
    observation, as a `TopoNavEnv` reset with seed s + i, because each robot has its own
    generator, drawn from in the same order (three uniforms per episode start, a day of
    truth cells when an attempt first needs it).

    Autoreset: NEXT_STEP (Gymnasium 1.x's default, as in its SyncVectorEnv). The step that
    ends a robot's episode returns its final observation; the next step resets it, ignores
    its action, and returns the new episode's first observation with reward 0, terminated
    and truncated False and info["outcome"] "reset".

    `reset(seed, options)`: `seed` an int (robot i gets seed + i), a list of N seeds or
    None; `options` the start options of `TopoNavEnv` ("start_time", "start_node", "goal")
    applied to every robot reset, and "reset_mask" (bool array of shape (N,)) to reset only
    some robots. Infos hold arrays of N values with Gymnasium's "_key" masks: "sim_time",
    "duration", "action_mask", "outcome". No rendering.
    """

    # gymnasium's VectorEnv declares `metadata` an instance attribute, so no ClassVar here
    metadata: dict[str, Any] = {  # noqa: RUF012
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(
        self, num_envs: int = 1, config: Mapping | None = None, render_mode: str | None = None
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(f"VectorTopoNavEnv does not render, got render_mode={render_mode!r}")
        # One single env holds the shared configuration, world, forecast and tables.
        self._template = TopoNavEnv(config)
        self.config = self._template.config
        self.world, self.forecast = self._template.world, self._template.forecast
        self.clock, self.layout = self._template.clock, self._template.layout
        self.settings = self._template.settings
        self.num_envs = num_envs
        self.render_mode = None
        self.single_action_space = self._template.action_space
        self.single_observation_space = self._template.observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.truth = EdgeTruth(self.world, self.clock, num_envs, self.settings.wait_seconds)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._robots = np.arange(num_envs)
        # Flat views and per-(node, action) tables: one `take` per look-up in `step`.
        layout = self.layout
        self._n_actions = layout.n_actions
        self._n_bins = self.forecast.grid.count
        self._column = layout.column.ravel()
        self._stay_outcome = layout.stay_outcome.ravel()
        self._penalty = (layout.stay_outcome == INVALID_ACTION).ravel() * (
            self.settings.invalid_action_penalty
        )
        self._success = self.truth.success.reshape(-1)
        self._duration = self.truth.duration.reshape(-1)
        self._filled = self.truth.filled.reshape(-1)
        self._n_columns = layout.n_edges + 1
        self._truth_base = self._robots * (self.clock.count * self._n_columns)
        self._chunk_base = self._robots * self.truth.filled.shape[1]
        self._edge_target = layout.edge_target
        self._success_obs = layout.success_obs.reshape(-1, layout.max_degree)
        self._duration_obs = layout.duration_obs.reshape(-1, layout.max_degree)
        self._node = np.zeros(num_envs, dtype=np.int64)
        self._goal = np.zeros(num_envs, dtype=np.int64)
        self._time = np.zeros(num_envs)
        self._moved_at = np.zeros(num_envs)
        self._deadline = np.zeros(num_envs)
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._done = np.zeros(num_envs, dtype=bool)
        self._potential = np.zeros(num_envs)
        self.goal_times = GoalTimes(
            self._template.goal_times.planner, num_envs, self._n_actions, self.settings.wait_seconds
        )
        self._started = False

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
            robots = self._robots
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
        self._reset_robots(robots, seeds, options)
        self._started = True
        included = np.zeros(self.num_envs, dtype=bool)
        included[robots] = True
        outcome = np.full(self.num_envs, RESET)
        observation = self._observation()
        self._potential[robots] = self._goal_potential()[robots]
        return observation, self._infos(np.zeros(self.num_envs), outcome, included)

    def step(self, actions):
        if not self._started:
            raise RuntimeError("step() before reset(): call reset() first")
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or actions.dtype.kind not in "iu":
            raise ValueError(
                f"actions must be {self.num_envs} integers, got {actions.dtype} {actions.shape}"
            )
        if actions.min() < 0 or actions.max() >= self._n_actions:
            raise ValueError(f"actions {actions} are not all in {self.single_action_space}")
        resetting = np.flatnonzero(self._done)
        if resetting.size:
            self._reset_robots(resetting, [None] * self.num_envs, {})
        clock = self.clock
        cell = ((self._time - clock.origin) // clock.step).astype(np.int64)
        chunk = cell // CHUNK_CELLS
        filled = self._filled.take(self._chunk_base + chunk)
        if not filled.all():
            filled[resetting] = True  # a robot being reset draws nothing in this step
            for robot in np.flatnonzero(~filled):
                self.truth.fill(robot, chunk[robot], self._rngs[robot])
        slot = self._node * self._n_actions + actions
        column = self._column.take(slot)
        at = self._truth_base + cell * self._n_columns + column
        moved = self._success.take(at)
        duration = self._duration.take(at)
        reward = -self.settings.reward_scale * duration - self._penalty.take(slot)
        outcome = self._stay_outcome.take(slot)
        outcome[moved] = MOVED
        if resetting.size:
            moved[resetting] = False
            duration[resetting] = reward[resetting] = 0.0
            outcome[resetting] = RESET
        self._node = np.where(moved, self._edge_target.take(column), self._node)
        self._time += duration
        self._moved_at = np.where(moved, self._time, self._moved_at)
        self._steps += 1
        self._steps[resetting] = 0
        terminated = self._node == self._goal  # never at a reset: goals differ from starts
        truncated = (self._time >= self._deadline) | (self._steps >= self.settings.max_steps)
        truncated &= ~terminated
        truncated[resetting] = False
        self._done = terminated | truncated
        observation = self._observation()
        if self.settings.goal_shaping:
            potential = self._goal_potential()
            shaping = self.settings.goal_shaping * (potential - self._potential)
            shaping[resetting] = 0.0
            reward += shaping
            self._potential = potential
        infos = self._infos(duration, outcome, np.ones(self.num_envs, dtype=bool))
        infos["is_success"], infos["_is_success"] = terminated.copy(), self._done.copy()
        return observation, reward, terminated, truncated, infos

    def _goal_potential(self) -> np.ndarray:
        """Each robot's `TopoNavEnv._goal_potential`."""
        seconds = np.minimum(self.goal_times.node_seconds, self.settings.time_budget)
        return -self.settings.reward_scale * seconds

    def _seeds(self, seed) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, int) and not isinstance(seed, bool):
            return [seed + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed must be an int or {self.num_envs} seeds, got {len(seeds)}")
        return seeds

    def _reset_robots(self, robots: np.ndarray, seeds: list, options: dict) -> None:
        for robot in robots:
            seed = seeds[robot]
            if seed is not None:
                self._rngs[robot], _ = seeding.np_random(seed)
                self.truth.forget(robot)
            elif self._rngs[robot] is None:
                self._rngs[robot], _ = seeding.np_random()
            start_time, start, goal = episode_start(
                self.world,
                self.layout,
                self.clock,
                self.settings.time_budget,
                self._rngs[robot].random(3),
                options,
                self._template._allowed_starts,
            )
            self._time[robot] = self._moved_at[robot] = start_time
            self._deadline[robot] = episode_deadline(start_time, self.clock, self.settings)
            self._node[robot], self._goal[robot] = start, goal
        self._steps[robots] = 0
        self._done[robots] = False

    def _observation(self) -> dict:
        clock, node = self.clock, self._node
        cell = ((self._time - clock.origin) // clock.step).astype(np.int64)
        np.minimum(cell, clock.count - 1, out=cell)
        at = node * self._n_bins + self.layout.bin_of_cell.take(cell)
        mask = self.layout.mask.take(node, axis=0)
        goals = self.goal_times
        goals.fill(node, self._time, self._goal)
        goal_time, action_goal_time, action_delay = goal_observations(
            goals.node_seconds, goals.action_seconds, mask, self.settings.time_budget
        )
        return {
            "node": node.copy(),
            "goal": self._goal.copy(),
            "time": clock.features.take(cell, axis=0),
            "edge_success": self._success_obs.take(at, axis=0),
            "edge_duration": self._duration_obs.take(at, axis=0),
            "goal_time": goal_time,
            "action_goal_time": action_goal_time,
            "action_delay": action_delay,
            "stay": stay_observation(self._time - self._moved_at),
            "action_mask": mask,
        }

    def _infos(self, duration: np.ndarray, outcome: np.ndarray, included: np.ndarray) -> dict:
        values = {
            "sim_time": self._time.copy(),
            "duration": duration,
            "action_mask": self.layout.mask.take(self._node, axis=0),
            "outcome": OUTCOME_NAMES.take(outcome),
        }
        infos = {}
        for key, value in values.items():
            infos[key] = value
            infos[f"_{key}"] = included.copy()
        return infos
