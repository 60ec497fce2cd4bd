"""stable-baselines3's `VecEnv` over a native Gymnasium vector env: N robots stepped in one
process with numpy (as `gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`
gives), for PPO / MaskablePPO.

SB3 resets an env in the step that ends its episode and keeps the final observation in
`info["terminal_observation"]`: Gymnasium's SAME_STEP autoreset, which the adapter asks of
the native env (`make_vec(..., autoreset_mode=AutoresetMode.SAME_STEP)`), so it steps
exactly like SB3's `DummyVecEnv` of N single envs seeded seed + i. Each step is one call of
the native env's `step_batch`, which skips Gymnasium's info dict (SB3 reads none of it).

With `flatten`, observations reach SB3 as one float32 vector per robot
(`planners.rl.flat`): the same numbers `MultiInputPolicy` would build from the Dict, fed to
`MlpPolicy` without SB3's key-by-key buffers and tensors.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from planners.rl.flat import BatchFlattener

ACTION_MASKS = "action_masks"


class NativeVecEnv(VecEnv):
    """SB3 `VecEnv` over a chronoenv vector env with SAME_STEP autoreset (e.g.
    `chronoenv.envs.vector_topo_nav.VectorTopoNavEnv`): a Gymnasium `VectorEnv` that also
    answers `step_batch(actions)` (observations, rewards, terminated, truncated, the
    robots whose episodes ended, their final observations) and `action_masks()`.

    - `reset()` uses the seeds of `seed(s)` (robot i: s + i) and the options of
      `set_options` (one dict for every robot, or one per robot), once, as SB3's VecEnvs
      do;
    - `step_wait()` answers (obs, rewards, dones, infos) with per-robot info dicts holding
      "TimeLimit.truncated", and at an episode end "terminal_observation" and
      "is_success";
    - `env_method("action_masks")` answers each robot's valid actions (sb3-contrib's
      MaskablePPO asks for them); `get_attr` reads an attribute of the vector env, the
      same for every robot. No rendering.

    With `flatten` True, the observations (terminal ones included) are the flat float32
    vectors of `planners.rl.flat.BatchFlattener` and `observation_space` their Box.
    """

    def __init__(self, vector_env: gym.vector.VectorEnv, flatten: bool = False):
        if not isinstance(vector_env, gym.vector.VectorEnv):
            raise ValueError(f"vector_env must be a Gymnasium VectorEnv, got {vector_env!r}")
        for name in ("step_batch", "action_masks"):
            if not callable(getattr(vector_env, name, None)):
                raise ValueError(f"vector_env must be a chronoenv vector env, it has no {name}()")
        mode = vector_env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(
                "vector_env must reset in the step that ends an episode, as SB3's VecEnvs do "
                f"(autoreset_mode AutoresetMode.SAME_STEP), got {mode}"
            )
        space = vector_env.single_action_space
        if not isinstance(space, gym.spaces.Discrete):
            raise ValueError(f"NativeVecEnv needs a Discrete action space, got {space}")
        self.vector_env: Any = vector_env  # a VectorEnv with step_batch and action_masks
        self._actions: np.ndarray | None = None
        observation_space = vector_env.single_observation_space
        self._flattener = BatchFlattener(observation_space) if flatten else None
        if self._flattener is not None:
            observation_space = self._flattener.space
        super().__init__(vector_env.num_envs, observation_space, vector_env.single_action_space)

    def reset(self):
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        (options, _), *others = self._option_groups()
        obs, info = self.vector_env.reset(seed=seeds, options=options or None)
        for options, robots in others:  # reset again, with their own options
            obs, info = self.vector_env.reset(seed=seeds, options={**options, "reset_mask": robots})
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{"sim_time": float(info["sim_time"][i])} for i in range(self.num_envs)]
        return self._observations(obs)

    def _option_groups(self) -> list[tuple[dict, np.ndarray]]:
        """The robots' reset options (`set_options`: one dict, or one per robot) as
        (options, bool mask of the robots that have them), in the order of first use."""
        groups: list[tuple[dict, np.ndarray]] = []
        for robot, options in enumerate(self._options):
            robots = next((mask for known, mask in groups if known == options), None)
            if robots is None:
                robots = np.zeros(self.num_envs, dtype=bool)
                groups.append((options, robots))
            robots[robot] = True
        return groups

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs).astype(np.int64)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async(actions)")
        obs, rewards, terminated, truncated, ended, final_obs = self.vector_env.step_batch(
            self._actions
        )
        self._actions = None
        infos: list[dict[str, Any]] = [
            {"TimeLimit.truncated": cut} for cut in (truncated & ~terminated).tolist()
        ]
        if ended.size:
            final_obs = self._observations(final_obs)
            for k, i in enumerate(ended.tolist()):
                infos[i]["terminal_observation"] = self._row(final_obs, k)
                infos[i]["is_success"] = bool(terminated[i])
        return (
            self._observations(obs),
            np.asarray(rewards, dtype=np.float32),
            terminated | truncated,
            infos,
        )

    def _observations(self, obs):
        return obs if self._flattener is None else self._flattener.flatten(obs)

    @staticmethod
    def _row(obs, i: int):
        if isinstance(obs, np.ndarray):
            return obs[i]
        return {key: value[i] for key, value in obs.items()}

    def close(self) -> None:
        self.vector_env.close()

    def has_attr(self, attr_name: str) -> bool:
        return attr_name == ACTION_MASKS or hasattr(self.vector_env, attr_name)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.vector_env, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"NativeVecEnv cannot set {attr_name!r}: its robots share one vector env"
        )

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        if method_name != ACTION_MASKS:
            raise AttributeError(
                f"NativeVecEnv answers env_method({ACTION_MASKS!r}) only, not {method_name!r}"
            )
        masks = self.vector_env.action_masks()
        return [masks[i] for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]


def has_native_vector_env(env_id: str) -> bool:
    """True when `env_id` is registered with a `vector_entry_point`."""
    return gym.spec(env_id).vector_entry_point is not None


def make_registered(env_id: str, **kwargs) -> gym.Env:
    """`gymnasium.make(env_id, **kwargs)` with the chronoenv ids registered first (in a
    SubprocVecEnv worker, which starts without them)."""
    import chronoenv.envs  # noqa: F401

    return gym.make(env_id, **kwargs)


def same_step_vector_env(
    env_id: str, n_envs: int, config: dict, flatten: bool = False
) -> gym.vector.VectorEnv:
    """The native vector env of `env_id` with SAME_STEP autoreset, what `NativeVecEnv`
    takes."""
    return gym.make_vec(
        env_id,
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        config=config,
        flatten=flatten,
    )


def make_training_env(
    env_id: str, config: dict, n_envs: int, seed: int, flatten: bool = True
) -> VecEnv:
    """The SB3 VecEnv of `n_envs` copies of `env_id` an agent trains in, seeded seed + i,
    with episode returns, lengths and success rates recorded (SB3's Monitor / VecMonitor
    with info keyword "is_success": every chronoenv env ends its episodes with it).

    A `NativeVecEnv` over the id's native vector env where it has one, else a `DummyVecEnv`
    (the copies stepped one after the other in this process). The chronoenv envs step in
    well under a millisecond, so SB3's `SubprocVecEnv` (a worker process per copy) only
    adds start-up and a round trip per step. Measured on 2 shared cores with the command's
    MaskablePPO settings, 8 copies, 16,384 steps: PersonSearch 1,682 steps/s in worker
    processes (19.5 s to start them) against 3,361 in one process (0.1 s); TaskDay 1,063
    (19.5 s) against 1,880; InfoTerminal 1,377 (33.5 s) against 1,811. With `flatten`
    (the default) the Dict observations reach SB3 flat: the native vector env made with
    `flatten=True` writes them so itself, a single env is wrapped in Gymnasium's
    `FlattenObservation`.
    """
    from gymnasium.wrappers import FlattenObservation
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    if has_native_vector_env(env_id):
        vector = same_step_vector_env(env_id, n_envs, config, flatten=flatten)
        env = VecMonitor(NativeVecEnv(vector), info_keywords=("is_success",))
        env.seed(seed)
        return env
    return make_vec_env(
        partial(make_registered, env_id),
        n_envs=n_envs,
        seed=seed,
        env_kwargs={"config": config},
        vec_env_cls=DummyVecEnv,
        monitor_kwargs={"info_keywords": ("is_success",)},
        wrapper_class=FlattenObservation if flatten else None,
    )
