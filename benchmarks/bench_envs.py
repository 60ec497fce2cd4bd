"""Steps per second of the envs: each registered env against CartPole, the native vector env
against Gymnasium's SyncVectorEnv of the same TopoNav and against its CartPoleVectorEnv, an
SB3 VecEnv step and SB3 PPO training on TopoNav and CartPole, and TaskDay's steps and
MaskablePPO training in one process against one process per env."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

from chronoenv.envs import ENV_IDS  # (importing chronoenv registers the ids)
from chronoenv.utils.markdown import markdown_table

TOPO_NAV = "chronoenv/TopoNav-v0"
FORECAST = {"predictor": {"name": "fremen", "order": 2}}
SINGLE_STEPS = 100_000
VECTOR_ENVS = 64
VECTOR_STEPS = {"sync": 300, "vector_entry_point": 3_000}  # steps of all N robots at once
VECTOR_CARTPOLE_STEPS = {16: 2_000, 64: 1_000, 256: 400}  # N robots: steps per run
REPEAT = 3
VEC_STEPS = 3_000  # SB3 VecEnv steps (of all envs at once) per run
PPO_ENVS = (8, 32)  # SB3 steps N envs at once: Dummy- steps them one by one, native at once
PPO_STEPS = 16_384  # whole rollouts of N envs x 256 steps, each followed by its update
PPO_ROUNDS = 7  # each round runs every model once; ratios are taken within a round
PPO_SETTINGS: dict[str, Any] = {"n_steps": 256, "batch_size": 256, "n_epochs": 4}
TASK_DAY = "chronoenv/TaskDay-v0"
DAY_STEPS = 5_000  # one decision each: a trip and a task, or a wait
DAY_ENVS = 4
DAY_PPO_STEPS = 8_192  # 8 rollouts of 4 envs x 256 steps
VALID_STEPS = 20_000  # steps per env and round of `valid_action_table`
VALID_ROUNDS = 5


def actions_of(space: gym.Space) -> int:
    """The number of actions of a Discrete space (both benchmarked envs have one)."""
    if not isinstance(space, gym.spaces.Discrete):
        raise ValueError(f"the benchmark needs a Discrete action space, got {space}")
    return int(space.n)


def interleaved_rounds(runs: Mapping[str, Callable[[], Any]], rounds: int) -> dict[str, list]:
    """Each run's values over `rounds` rounds, every round calling each run once in turn,
    so values of one round met the same state of the machine."""
    values: dict[str, list] = {name: [] for name in runs}
    for _ in range(rounds):
        for name, run in runs.items():
            values[name].append(run())
    return values


def interleaved_best(
    runs: Mapping[str, Callable[[], float]], better: Callable[..., float] = max
) -> dict[str, float]:
    """The `better` (max for rates, min for times) of REPEAT interleaved calls of each run
    (`interleaved_rounds`), so that a busy moment of the machine hits every run alike."""
    return {name: better(values) for name, values in interleaved_rounds(runs, REPEAT).items()}


def single_env_rate(env: gym.Env, actions: list[int]) -> float:
    """Steps per second of `env` under the given actions, resetting at every episode end."""
    step, reset = env.step, env.reset
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = step(action)
        if terminated or truncated:
            reset()
    return len(actions) / (time.perf_counter() - start)


def stepping_seconds(env, actions: np.ndarray) -> float:
    """Seconds of `env.step(row)` for every row of `actions` (all of a vector env's robots
    at once; its autoreset does the resets)."""
    step = env.step
    start = time.perf_counter()
    for row in actions:
        step(row)
    return time.perf_counter() - start


def vector_env_rate(env: gym.vector.VectorEnv, actions: np.ndarray) -> float:
    """Robot steps per second of a vector env (autoreset does the resets)."""
    return actions.size / stepping_seconds(env, actions)


class ValidActionRun:
    """Steps of one env under uniformly random valid actions, resuming where the last run
    stopped: the valid actions of an `info["action_mask"]` (all actions without one) are
    listed once per mask seen, so picking one costs a dict look-up."""

    def __init__(self, env: gym.Env, steps: int, seed: int = 0):
        self.env = env
        self.uniforms = np.random.default_rng(seed).random(steps).tolist()
        self.all_actions = list(range(actions_of(env.action_space)))
        self.valid: dict[bytes, list[int]] = {}
        _, self.info = env.reset(seed=seed)

    def rate(self) -> float:
        """Steps per second of one run of `steps` steps, resets included."""
        step, reset, info, valid = self.env.step, self.env.reset, self.info, self.valid
        start = time.perf_counter()
        for u in self.uniforms:
            mask = info.get("action_mask")
            if mask is None:
                choices = self.all_actions
            else:
                key = mask.tobytes()
                choices = valid.get(key) or valid.setdefault(key, np.flatnonzero(mask).tolist())
            _, _, terminated, truncated, info = step(choices[int(u * len(choices))])
            if terminated or truncated:
                _, info = reset()
        rate = len(self.uniforms) / (time.perf_counter() - start)
        self.info = info
        return rate


def valid_action_table() -> str:
    """Every registered env against CartPole-v1 in the same rounds, valid random actions."""
    ids = ["CartPole-v1", *ENV_IDS]
    runs = {}
    for env_id in ids:
        env = gym.make(env_id) if env_id == "CartPole-v1" else gym.make(env_id, config=FORECAST)
        runs[env_id] = ValidActionRun(env, VALID_STEPS)
        runs[env_id].rate()  # a first run: compiled kernels, drawn truth tables
    rates = {
        name: np.array(v)
        for name, v in interleaved_rounds(
            {name: run.rate for name, run in runs.items()}, VALID_ROUNDS
        ).items()
    }
    rows = []
    for env_id, values in rates.items():
        ratios = values / rates["CartPole-v1"]
        rows.append(
            [
                env_id,
                _median_range(values, ",.0f"),
                _median_range(ratios, ".2f"),
            ]
        )
    table = markdown_table(
        [
            "env (gym.make, valid random actions)",
            "steps/s: median [min, max]",
            "vs CartPole-v1: median [min, max]",
        ],
        rows,
    )
    return (
        f"{VALID_STEPS:,} steps per env and round, resets included, after a first run; "
        f"{VALID_ROUNDS} rounds, each running every env once, so a ratio compares runs of one "
        "round (the machine's busy spells hit both). chronoenv envs with the FreMEn order 2 "
        f"forecast and their checker wrappers, as `gym.make` gives them.\n\n{table}"
    )


def single_env_table() -> str:
    envs = {
        "CartPole-v1": gym.make("CartPole-v1"),
        "TopoNav-v0, FreMEn order 2 forecast": gym.make(TOPO_NAV, config=FORECAST),
    }
    rng = np.random.default_rng(0)
    actions = {
        name: rng.integers(0, actions_of(env.action_space), SINGLE_STEPS).tolist()
        for name, env in envs.items()
    }
    cold = {}
    for name, env in envs.items():
        env.reset(seed=0)
        cold[name] = single_env_rate(env, actions[name])
    best = interleaved_best(
        {name: partial(single_env_rate, env, actions[name]) for name, env in envs.items()}
    )
    cartpole = best["CartPole-v1"]
    rows = [
        [name, f"{cold[name]:,.0f}", f"{best[name]:,.0f}", f"{best[name] / cartpole:.2f}"]
        for name in envs
    ]
    table = markdown_table(
        ["env (gym.make, random actions)", "first run steps/s", "steps/s", "vs CartPole"], rows
    )
    return (
        f"{SINGLE_STEPS:,} steps per run, resets included; best of {REPEAT} runs after a "
        "first run (whose TopoNav episodes also draw the per-minute truth tables from "
        "the env's rng, one day of cells at a time).\n\n" + table
    )


def vector_env_table() -> str:
    envs, actions, cold = {}, {}, {}
    for mode, steps in VECTOR_STEPS.items():
        envs[mode] = gym.make_vec(
            TOPO_NAV, num_envs=VECTOR_ENVS, vectorization_mode=mode, config=FORECAST
        )
        actions[mode] = np.random.default_rng(0).integers(
            0, actions_of(envs[mode].single_action_space), (steps, VECTOR_ENVS)
        )
        envs[mode].reset(seed=0)
        cold[mode] = vector_env_rate(envs[mode], actions[mode])
    best = interleaved_best(
        {mode: partial(vector_env_rate, env, actions[mode]) for mode, env in envs.items()}
    )
    for env in envs.values():
        env.close()
    names = {"sync": "SyncVectorEnv", "vector_entry_point": "VectorTopoNavEnv"}
    rows = [
        [
            f"{names[mode]} (`vectorization_mode={mode!r}`)",
            f"{cold[mode]:,.0f}",
            f"{best[mode]:,.0f}",
            f"{best[mode] / best['sync']:.1f}x",
        ]
        for mode in envs
    ]
    table = markdown_table(
        ["TopoNav-v0, FreMEn forecast", "first run robot steps/s", "robot steps/s", "vs sync"],
        rows,
    )
    return (
        f"N = {VECTOR_ENVS} robots, random actions, NEXT_STEP autoreset; best of {REPEAT} "
        "interleaved runs after a first run (which also draws every robot's truth tables)."
        f"\n\n{table}"
    )


class VectorRun:
    """Runs of `steps` steps of a vector env's robots, resuming where the last run stopped,
    each robot taking a uniformly random valid action (the argmax of uniforms times its
    action mask; actions drawn beforehand for an env without `action_masks`)."""

    def __init__(self, env: gym.vector.VectorEnv, steps: int, seed: int = 0):
        self.env = env
        n_actions = actions_of(env.single_action_space)
        rng = np.random.default_rng(seed)
        self.uniforms = rng.random((steps, env.num_envs, n_actions))
        self.actions = self.uniforms.argmax(axis=2)
        env.reset(seed=seed)

    def rate(self) -> float:
        """Robot steps per second of one run."""
        step, masks = self.env.step, getattr(self.env, "action_masks", None)
        start = time.perf_counter()
        if masks is None:
            for row in self.actions:
                step(row)
        else:
            for uniforms in self.uniforms:
                step((uniforms * masks()).argmax(axis=1))
        return self.uniforms.shape[0] * self.env.num_envs / (time.perf_counter() - start)


def draw_every_truth_day(env) -> None:
    """Draw every chunk of truth a robot of a VectorTopoNavEnv has not drawn yet (what a
    long run of steps draws on the way), so that runs after it step on drawn truth only."""
    truth = env.truth
    for robot, chunk in np.argwhere(~truth.filled).tolist():
        truth.fill(robot, chunk, env.robot_rng(robot))


def _median_range(values: np.ndarray, spec: str) -> str:
    return f"{np.median(values):{spec}} [{values.min():{spec}}, {values.max():{spec}}]"


def vector_cartpole_rows(n_envs: int) -> list[list[str]]:
    """The rows of `vector_cartpole_table` for N = `n_envs`: cold runs (fresh envs, each
    round a new pair) and warmed runs (one pair, truth drawn), ratios within a round."""
    steps = VECTOR_CARTPOLE_STEPS[n_envs]

    def pair(seed: int) -> dict[str, VectorRun]:
        topo = gym.make_vec(
            TOPO_NAV, num_envs=n_envs, vectorization_mode="vector_entry_point", config=FORECAST
        )
        return {
            "cart": VectorRun(CartPoleVectorEnv(num_envs=n_envs), steps, seed),
            "topo": VectorRun(topo, steps, seed),
        }

    cold: dict[str, list[float]] = {"cart": [], "topo": []}
    for seed in range(REPEAT):
        for name, values in interleaved_rounds(
            {name: run.rate for name, run in pair(seed).items()}, 1
        ).items():
            cold[name] += values
    warmed_pair = pair(REPEAT)
    warmed_pair["topo"].rate()  # compiled kernels and the first truth days
    draw_every_truth_day(warmed_pair["topo"].env.unwrapped)
    warmed = interleaved_rounds({name: run.rate for name, run in warmed_pair.items()}, REPEAT)
    rows = []
    for label, by_env in (("cold", cold), ("warmed", warmed)):
        cart, topo = np.array(by_env["cart"]), np.array(by_env["topo"])
        rows.append(
            [
                str(n_envs),
                label,
                _median_range(cart, ",.0f"),
                _median_range(topo, ",.0f"),
                _median_range(topo / cart, ".3f"),
            ]
        )
    return rows


def vector_cartpole_table() -> str:
    """The native TopoNav vector env against Gymnasium's CartPoleVectorEnv, N robots."""
    rows = [row for n_envs in VECTOR_CARTPOLE_STEPS for row in vector_cartpole_rows(n_envs)]
    table = markdown_table(
        [
            "N",
            "TopoNav truth",
            "CartPoleVectorEnv robot steps/s",
            "VectorTopoNavEnv robot steps/s",
            "TopoNav vs CartPole",
        ],
        rows,
    )
    return (
        "`gym.make_vec(TopoNav-v0, N, vectorization_mode='vector_entry_point')` (FreMEn order "
        "2 forecast, NEXT_STEP autoreset) against Gymnasium's `CartPoleVectorEnv` of N, "
        "uniformly random valid actions, robot steps per second: median [min, max] over "
        f"{REPEAT} rounds, each running both envs in turn; ratios within a round. Cold: "
        "fresh envs from their first reset, TopoNav's robots drawing their truth days on "
        "the way. Warmed: one pair after a first run and after "
        f"every robot's truth is drawn. Steps per run: {VECTOR_CARTPOLE_STEPS}.\n\n{table}"
    )


def vec_env_step_microseconds(env, actions: np.ndarray) -> float:
    """Microseconds per `step` of an SB3 VecEnv (all its envs at once) under `actions`."""
    return stepping_seconds(env, actions) / len(actions) * 1e6


def vec_env_step_table() -> str:
    """The SB3 VecEnvs of `ppo_table`, stepped alone: what one step of N envs costs."""
    from stable_baselines3.common.env_util import make_vec_env

    from planners.rl.vec_env import make_training_env

    rows = []
    for n_envs in PPO_ENVS:
        envs = {
            "CartPole-v1 (DummyVecEnv)": make_vec_env("CartPole-v1", n_envs=n_envs, seed=0),
            "TopoNav-v0 (NativeVecEnv, flat observations)": make_training_env(
                TOPO_NAV, FORECAST, n_envs, 0
            ),
        }
        actions = {}
        for name, env in envs.items():
            env.reset()
            actions[name] = np.random.default_rng(0).integers(
                0, actions_of(env.action_space), (VEC_STEPS, n_envs)
            )
            vec_env_step_microseconds(env, actions[name])  # TopoNav draws its truth tables
        best = interleaved_best(
            {
                name: partial(vec_env_step_microseconds, env, actions[name])
                for name, env in envs.items()
            },
            min,
        )
        cartpole = best[next(iter(envs))]
        rows += [
            [name, str(n_envs), f"{us:,.1f}", f"{cartpole / us:.2f}"] for name, us in best.items()
        ]
    table = markdown_table(["SB3 VecEnv", "envs", "us per step", "speed vs CartPole"], rows)
    return (
        f"{VEC_STEPS:,} steps of all envs at once per run, random actions, resets included; "
        f"best of {REPEAT} interleaved runs after a first run.\n\n{table}"
    )


ZERO_COST_EPISODE = 64  # steps per episode of the zero-cost VecEnv's copies


def zero_cost_vec_env(like, n_envs: int):
    """An SB3 VecEnv with the spaces of `like` whose steps cost (almost) nothing: fixed
    observations, zero rewards, copy i's episodes ending every ZERO_COST_EPISODE steps
    (offset by i). PPO on it measures what the policy, the rollouts and the updates cost
    with those spaces alone: the speed no env with them can pass."""
    from stable_baselines3.common.vec_env import VecEnv

    class ZeroCostVecEnv(VecEnv):
        def __init__(self) -> None:
            self.render_mode = None
            super().__init__(n_envs, like.observation_space, like.action_space)
            self._obs = np.stack([like.observation_space.sample() for _ in range(n_envs)])
            self._steps = np.arange(n_envs)

        def reset(self):
            return self._obs.copy()

        def step_async(self, actions) -> None:
            self._steps += 1

        def step_wait(self):
            dones = self._steps % ZERO_COST_EPISODE == 0
            infos = [{"TimeLimit.truncated": False} for _ in range(n_envs)]
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = self._obs[i]
            return self._obs.copy(), np.zeros(n_envs, np.float32), dones, infos

        def close(self) -> None:
            pass

        def get_attr(self, attr_name, indices=None):
            return [getattr(self, attr_name)] * n_envs

        def set_attr(self, attr_name, value, indices=None) -> None:
            raise AttributeError(attr_name)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            raise AttributeError(method_name)

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * n_envs

    like.observation_space.seed(0)
    return ZeroCostVecEnv()


def ppo_model(env):
    """SB3 PPO with the benchmark's settings on `env`, seeded 0."""
    from stable_baselines3 import PPO

    from planners.rl.flat import policy_name

    return PPO(policy_name(env.observation_space), env, seed=0, device="cpu", **PPO_SETTINGS)


def step_timer(env):
    """`env` in an SB3 VecEnvWrapper that adds up the seconds its `step_wait` takes."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class StepTimer(VecEnvWrapper):
        seconds, steps = 0.0, 0

        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            start = time.perf_counter()
            result = self.venv.step_wait()
            self.seconds += time.perf_counter() - start
            self.steps += 1
            return result

    return StepTimer(env)


def ppo_rate(model) -> tuple[float, float]:
    """(timesteps per second, microseconds per env step) of `model` learning PPO_STEPS
    more (one torch thread), its env in a `step_timer`."""
    from planners.rl import limited_torch_threads

    timer = model.get_env()
    timer.seconds, timer.steps = 0.0, 0
    with limited_torch_threads(1):
        start = time.perf_counter()
        model.learn(PPO_STEPS, reset_num_timesteps=False)
        rate = PPO_STEPS / (time.perf_counter() - start)
    return rate, timer.seconds / timer.steps * 1e6


def ppo_table() -> str:
    from stable_baselines3.common.env_util import make_vec_env

    from planners.rl.vec_env import make_training_env

    rows = []
    for n_envs in PPO_ENVS:
        cartpole = make_vec_env("CartPole-v1", n_envs=n_envs, seed=0)
        topo_nav = make_training_env(TOPO_NAV, FORECAST, n_envs, 0)
        shapes = "; ".join(
            f"{name}: {gym.spaces.flatdim(env.observation_space)} inputs, "
            f"{actions_of(env.action_space)} actions"
            for name, env in (("TopoNav", topo_nav), ("CartPole", cartpole))
        )
        envs = {
            "CartPole-v1 (DummyVecEnv, MlpPolicy)": cartpole,
            "TopoNav-v0 (NativeVecEnv, flat observations, MlpPolicy: `chronoenv train`)": (
                topo_nav
            ),
            "TopoNav-v0 (NativeVecEnv, Dict observations, MultiInputPolicy)": (
                make_training_env(TOPO_NAV, FORECAST, n_envs, 0, flatten=False)
            ),
            "zero-cost VecEnv, CartPole-v1's spaces": zero_cost_vec_env(cartpole, n_envs),
            "zero-cost VecEnv, TopoNav-v0's flat spaces": zero_cost_vec_env(topo_nav, n_envs),
        }
        models = {name: ppo_model(step_timer(env)) for name, env in envs.items()}
        cold = {name: ppo_rate(model)[0] for name, model in models.items()}
        runs = interleaved_rounds(
            {name: partial(ppo_rate, model) for name, model in models.items()}, PPO_ROUNDS
        )
        baseline = np.array(runs[next(iter(models))])[:, 0]
        for name, values in runs.items():
            rates, env_us = np.array(values).T
            ratios = rates / baseline
            rows.append(
                [
                    name,
                    str(n_envs),
                    f"{cold[name]:,.0f}",
                    f"{np.median(rates):,.0f}",
                    _median_range(ratios, ".2f"),
                    f"{np.median(env_us):,.1f}",
                ]
            )
    table = markdown_table(
        [
            "SB3 PPO on",
            "envs",
            "first run timesteps/s",
            "timesteps/s (median)",
            "vs CartPole: median [min, max]",
            "env step in PPO, us (median)",
        ],
        rows,
    )
    return (
        f"PPO {PPO_SETTINGS}, {PPO_STEPS:,} timesteps per run (rollouts and updates), one "
        "torch thread. One model per env learns on from run to run: a first run, then "
        f"{PPO_ROUNDS} rounds, each running every model once. A ratio compares two runs of one "
        "round, so the machine's slow spells hit both. (In the first run TopoNav's robots "
        "also draw most of their per-minute truth tables, a day of cells at a time; a "
        "training run draws each robot's days once.) The zero-cost VecEnvs cost next to "
        "nothing per step: their rows are the most PPO can do with each env's spaces "
        f"({shapes}). The last column is the median time of one SB3 step of all envs "
        f"inside PPO's rollouts.\n\n{table}"
    )


def task_day_rate(env: gym.Env, steps: int, rng: np.random.Generator) -> float:
    """Steps per second of TaskDay under uniformly random valid actions, resets included."""
    _, info = env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        action = rng.choice(np.flatnonzero(info["action_mask"]))
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            _, info = env.reset()
    return steps / (time.perf_counter() - start)


def task_day_table() -> str:
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from planners.rl import limited_torch_threads
    from planners.rl.algorithms import DEFAULT_ALGO_KWARGS, MASKABLE_PPO, POLICY
    from planners.rl.vec_env import make_registered

    env = gym.make(TASK_DAY, config=FORECAST)
    rng = np.random.default_rng(0)
    env_rate = max(task_day_rate(env, DAY_STEPS, rng) for _ in range(REPEAT))
    env.close()
    make: list[Callable[[], gym.Env]] = [
        partial(make_registered, TASK_DAY, config=FORECAST)
    ] * DAY_ENVS
    vec_envs = {
        f"SubprocVecEnv ({DAY_ENVS} processes)": SubprocVecEnv(make),
        "DummyVecEnv (one process)": DummyVecEnv(make),
    }

    def maskable_ppo_rate(vec_env) -> float:
        model = MaskablePPO(
            POLICY, vec_env, seed=0, device="cpu", **DEFAULT_ALGO_KWARGS[MASKABLE_PPO]
        )
        start = time.perf_counter()
        model.learn(DAY_PPO_STEPS)
        return DAY_PPO_STEPS / (time.perf_counter() - start)

    with limited_torch_threads(1):
        best = interleaved_best(
            {name: partial(maskable_ppo_rate, vec_env) for name, vec_env in vec_envs.items()}
        )
    for vec_env in vec_envs.values():
        vec_env.close()
    rows = [["TaskDay-v0, random valid actions", f"{env_rate:,.0f}"]]
    rows += [[f"MaskablePPO on {name}", f"{rate:,.0f}"] for name, rate in best.items()]
    table = markdown_table(["TaskDay-v0, FreMEn order 2 forecast", "steps/s"], rows)
    return (
        f"{DAY_STEPS:,} env steps per run; MaskablePPO with `chronoenv train`'s settings, "
        f"{DAY_PPO_STEPS:,} timesteps per run on {DAY_ENVS} envs, one torch thread; best of "
        f"{REPEAT} runs.\n\n{table}"
    )


def run() -> str:
    return "\n\n".join(
        [
            "## Environments: single-env steps per second\n\n" + single_env_table(),
            "## Environments: every env against CartPole, valid actions\n\n" + valid_action_table(),
            "## Environments: native vector env\n\n" + vector_env_table(),
            "## Environments: native vector env against CartPoleVectorEnv\n\n"
            + vector_cartpole_table(),
            "## Environments: SB3 VecEnv steps\n\n" + vec_env_step_table(),
            "## Environments: SB3 PPO training\n\n" + ppo_table(),
            "## Environments: TaskDay steps and MaskablePPO training\n\n" + task_day_table(),
        ]
    )


if __name__ == "__main__":
    print(run())
