"""Train stable-baselines3 / sb3-contrib agents on the registered chronoenv envs, save and
load them with their training record.

The agent sees what the configured predictor forecasts (the env config's "predictor"
entry, any `chronoenv.models` spec); the world's truth scores it. Training runs `n_envs`
copies (`planners.rl.vec_env.make_training_env`: the env's native vector env in one process
where it has one, else SB3's DummyVecEnv / SubprocVecEnv), monitored so that episode
returns and success rates reach the TensorBoard logs.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chronoenv.envs import ENV_IDS  # importing it registers the ids
from chronoenv.models import make_predictor
from planners.rl.agent import RLAgent
from planners.rl.algorithms import POLICY, algorithm_class, check_action_space
from planners.rl.record import TrainingRecord, model_file, read_record, sidecar_file

# Small policy networks train about 4x faster on one torch thread than on two threads that
# compete with the env for the cores (measured on 2 cores with PPO on PersonSearch).
DEFAULT_TORCH_THREADS = 1
_SET_BY_TRAINING = ("policy", "env", "seed", "device", "tensorboard_log")


def training_config(env_id: str, env_config: Mapping | None = None, predictor="fremen") -> dict:
    """The config an agent of `env_id` trains on: `env_config` with `predictor` as its
    "predictor" entry.

    Raises ValueError for an id that is not a chronoenv env, a config that is not a dict,
    a config that sets "predictor" itself (the `predictor` argument does), or a predictor
    spec `chronoenv.models.make_predictor` rejects. The rest of the config is checked when
    the env is made.
    """
    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env id {env_id!r}; the chronoenv envs: {list(ENV_IDS)}")
    if env_config is None:
        env_config = {}
    if not isinstance(env_config, Mapping):
        raise ValueError(f"env_config must be a dict, got {type(env_config).__name__}")
    if "predictor" in env_config:
        raise ValueError(
            f"env_config sets 'predictor' ({env_config['predictor']!r}): give it as the "
            "predictor argument instead"
        )
    make_predictor(predictor)
    return {**env_config, "predictor": predictor}


def train_agent(
    env_id: str,
    algo: str = "ppo",
    timesteps: int = 10_000,
    predictor="fremen",
    env_config: Mapping | None = None,
    seed: int = 0,
    n_envs: int = 1,
    log_dir: str | os.PathLike | None = None,
    progress: bool = True,
    save_path: str | os.PathLike | None = None,
    algo_kwargs: Mapping[str, Any] | None = None,
    torch_threads: int | None = DEFAULT_TORCH_THREADS,
    callbacks: Sequence = (),
):
    """Train an agent of `algo` ("ppo", "dqn" or "maskable_ppo") with `MultiInputPolicy` on
    `env_id` for `timesteps` env steps; the trained SB3 model.

    Parameters
    ----------
    env_id : str
        A chronoenv env id (`chronoenv.envs.ENV_IDS`).
    predictor : str, dict or estimator
        What the agent's observations forecast, a `chronoenv.models` spec ("fremen",
        {"name": "hist", "bins": 24}, "none", "oracle", ...); becomes the env config's
        "predictor" entry (see `training_config`).
    env_config : dict, optional
        The rest of the env config (world, world_options, task keys).
    seed : int
        Seeds the algorithm and the first reset of the i-th env (seed + i).
    n_envs : int
        Envs stepped together (PPO's `n_steps` are per env).
    log_dir : path, optional
        TensorBoard logs (SB3's `tensorboard_log`), one run `<algo>_<k>` per call.
    progress : bool
        A tqdm bar over the timesteps on stderr.
    save_path : path, optional
        Saves the agent there (`save_agent`): `<save_path>.zip` and its JSON sidecar.
    algo_kwargs : dict, optional
        Further arguments of the algorithm's constructor (e.g. {"n_steps": 512}).
    torch_threads : int or None
        torch threads while training (restored after); None leaves torch's setting.
    callbacks : sequence of SB3 callbacks
        Called during `learn` (after the progress bar), e.g. `EvaluationCurve`.

    Raises
    ------
    ValueError
        Unknown algo or env id, an action space the algo cannot act in, a bad config,
        timesteps, seed, n_envs or algo_kwargs (naming it).
    ImportError
        stable-baselines3 or sb3-contrib are not installed (the extra `rl`).
    """
    cls = algorithm_class(algo)  # first: a clear ImportError without the extra `rl`
    from planners.rl.progress import TqdmProgress
    from planners.rl.vec_env import make_training_env

    config = training_config(env_id, env_config, predictor)
    timesteps = _count(timesteps, "timesteps", 1)
    seed = _count(seed, "seed", 0)
    n_envs = _count(n_envs, "n_envs", 1)
    kwargs = _algo_kwargs(cls, algo_kwargs)
    env = make_training_env(env_id, config, n_envs, seed)
    check_action_space(algo, env.action_space)
    with limited_torch_threads(torch_threads):
        model = cls(
            POLICY,
            env,
            seed=seed,
            device="cpu",
            tensorboard_log=None if log_dir is None else os.fspath(log_dir),
            **kwargs,
        )
        bar = [TqdmProgress(f"{algo} on {env_id}")] if progress else []
        model.learn(timesteps, callback=[*bar, *callbacks], tb_log_name=algo)
    if save_path is not None:
        record = TrainingRecord(
            env_id=env_id,
            algo=algo,
            predictor=predictor,
            env_config=config,
            timesteps=int(model.num_timesteps),
            seed=seed,
            n_envs=n_envs,
            algo_kwargs=kwargs,
        )
        save_agent(model, save_path, record)
    return model


def save_agent(model, path: str | os.PathLike, record: TrainingRecord) -> tuple[Path, Path]:
    """Save `model` as `<path>.zip` (SB3's format) and `record` as its JSON sidecar
    `<path>.json`; the two paths. Parent folders are created.

    ValueError, before anything is written, when `record` cannot be JSON (a World object or
    an estimator in it) or names another algorithm than `model`'s.
    """
    text = record.to_json()
    if type(model) is not algorithm_class(record.algo):
        raise ValueError(
            f"record.algo is {record.algo!r} but the model is a {type(model).__name__}"
        )
    archive, sidecar = model_file(path), sidecar_file(path)
    archive.parent.mkdir(parents=True, exist_ok=True)
    model.save(archive)
    sidecar.write_text(text + "\n", encoding="utf-8")
    return archive, sidecar


@dataclass(frozen=True)
class LoadedAgent:
    """A saved agent: the `RLAgent` and how it was trained. Evaluate it with
    `evaluate_agent(loaded.agent, loaded.record.env_id, loaded.record.env_config, seeds)`."""

    agent: RLAgent
    record: TrainingRecord


def load_agent(path: str | os.PathLike, deterministic: bool = True) -> LoadedAgent:
    """The agent saved at `path` (`<path>.zip` and `<path>.json`, with or without ".zip").

    FileNotFoundError when either file is missing; ValueError for a broken sidecar.
    """
    record = read_record(path)
    archive = model_file(path)
    if not archive.is_file():
        raise FileNotFoundError(f"no saved model {archive} beside its record {sidecar_file(path)}")
    model = algorithm_class(record.algo).load(archive, device="cpu")
    return LoadedAgent(RLAgent(model, deterministic=deterministic), record)


@contextmanager
def limited_torch_threads(threads: int | None) -> Iterator[None]:
    """torch on `threads` threads inside the block, its setting before restored after
    (None: torch's setting unchanged)."""
    if threads is None:
        yield
        return
    import torch

    threads = _count(threads, "torch_threads", 1)
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _algo_kwargs(cls: type, algo_kwargs: Mapping | None) -> dict:
    """`algo_kwargs` as a dict, checked against the constructor of `cls`."""
    if algo_kwargs is None:
        return {}
    if not isinstance(algo_kwargs, Mapping):
        raise ValueError(f"algo_kwargs must be a dict, got {type(algo_kwargs).__name__}")
    for key in algo_kwargs:
        if key in _SET_BY_TRAINING:
            raise ValueError(f"algo_kwargs[{key!r}] is set by train_agent; give it there")
    known = set(inspect.signature(cls).parameters) - set(_SET_BY_TRAINING)
    unknown = sorted(set(algo_kwargs) - known, key=str)
    if unknown:
        raise ValueError(
            f"algo_kwargs: {cls.__name__} has no argument {unknown[0]!r}; its arguments: "
            f"{sorted(known)}"
        )
    return dict(algo_kwargs)


def _count(value, name: str, minimum: int) -> int:
    """`value` as an int >= `minimum`, else ValueError naming `name`."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)
