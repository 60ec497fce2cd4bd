"""Train stable-baselines3 / sb3-contrib agents on the registered chronoenv envs, save and
load them with their training record.

The agent sees what the configured predictor forecasts (the env config's "predictor"
entry, any `chronoenv.core.models` spec); the world's truth scores it. Training runs `n_envs`
copies (`planners.rl.vec_env.make_training_env`: the env's native vector env in one process
where it has one, else SB3's DummyVecEnv), monitored so that episode
returns and success rates reach the TensorBoard logs.
"""

from __future__ import annotations

import inspect
import io
import os
import zipfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from chronoenv.core.models import make_predictor
from chronoenv.envs import ENV_IDS  # importing it registers the ids
from chronoenv.utils.atomic import committed_together, open_regular, write_text
from chronoenv.utils.checks import integer, is_integer, is_number
from planners.rl.agent import RLAgent, acts_deterministically
from planners.rl.algorithms import DQN, algorithm_class, check_action_space, check_policy_size
from planners.rl.flat import policy_name
from planners.rl.record import (
    TrainingRecord,
    model_file,
    read_record,
    saved_agent,
    sidecar_file,
)
from predictors.base import zip_member_problem

# Small policy networks train about 4x faster on one torch thread than on two threads that
# compete with the env for the cores (measured on 2 cores with PPO on PersonSearch).
DEFAULT_TORCH_THREADS = 1
_SET_BY_TRAINING = ("policy", "env", "seed", "device", "tensorboard_log")
# Arguments that size a round of training: below 1 SB3 fails only once training runs.
_ROUND_SIZES = ("n_steps", "batch_size", "n_epochs", "buffer_size")
# The member of SB3's archive that holds the policy's state dict, and the most it may
# inflate to (a policy of MultiInputPolicy's size is well under 1 MB).
POLICY_MEMBER = "policy.pth"
POLICY_BYTES_MAX = 256 * 2**20


def training_config(env_id: str, env_config: Mapping | None = None, predictor="fremen") -> dict:
    """The config an agent of `env_id` trains on: `env_config` with `predictor` as its
    "predictor" entry.

    Raises ValueError for an id that is not a chronoenv env, a config that is not a dict,
    a config that sets "predictor" itself (the `predictor` argument does), or a predictor
    spec `chronoenv.core.models.make_predictor` rejects. The rest of the config is checked when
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
    flatten: bool = True,
):
    """Train an agent of `algo` ("ppo", "dqn" or "maskable_ppo") on `env_id` for
    `timesteps` env steps; the trained SB3 model.

    Parameters
    ----------
    env_id : str
        A chronoenv env id (`chronoenv.envs.ENV_IDS`).
    predictor : str, dict or estimator
        What the agent's observations forecast, a `chronoenv.core.models` spec ("fremen",
        {"name": "hist", "bins": 24}, "static", ...): the config's "predictor".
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
        Called during `learn` after the progress bar, e.g. `EvaluationCurve`.
    flatten : bool
        Train on the flattened Dict observations with `MlpPolicy` (`planners.rl.flat`: the
        same network as `MultiInputPolicy` on the Dict, fed faster), else on the Dict; the
        record tells `load_agent` which.

    Raises
    ------
    ValueError
        Unknown algo or env id, an action space the algo cannot act in, a bad config,
        timesteps, seed, n_envs or algo_kwargs (naming it).
    ImportError
        Without stable-baselines3 and sb3-contrib (the extra `rl`).
    """
    cls = algorithm_class(algo)  # first: a clear ImportError without the extra `rl`
    from planners.rl.vec_env import make_training_env

    asked = TrainingRecord(
        env_id=env_id,
        algo=algo,
        predictor=predictor,
        env_config=training_config(env_id, env_config, predictor),
        timesteps=integer(timesteps, "timesteps", 1),
        seed=integer(seed, "seed", 0),
        n_envs=integer(n_envs, "n_envs", 1),
        algo_kwargs=_algo_kwargs(cls, algo_kwargs),
        flatten=bool(flatten),
    )
    env = make_training_env(env_id, asked.env_config, asked.n_envs, asked.seed, asked.flatten)
    check_action_space(algo, env.action_space)
    with limited_torch_threads(torch_threads):
        model = _trained(cls, env, asked, log_dir, progress, callbacks)
    if save_path is not None:
        save_agent(model, save_path, replace(asked, timesteps=int(model.num_timesteps)))
    return model


def _trained(
    cls: type,
    env: Any,
    asked: TrainingRecord,
    log_dir: str | os.PathLike | None,
    progress: bool,
    callbacks: Sequence,
) -> Any:
    """A model of `cls` built on `env` as `asked` says and trained for its timesteps, under
    a progress bar (with `progress`) and `callbacks`, logging to TensorBoard in `log_dir`."""
    from planners.rl.progress import TqdmProgress

    model = build_model(
        cls,
        "algo_kwargs",
        policy_name(env.observation_space),
        env,
        seed=asked.seed,
        device="cpu",
        tensorboard_log=None if log_dir is None else os.fspath(log_dir),
        **asked.algo_kwargs,
    )
    bar = [TqdmProgress(f"{asked.algo} on {asked.env_id}")] if progress else []
    model.learn(asked.timesteps, callback=[*bar, *callbacks], tb_log_name=asked.algo)
    return model


def save_agent(model: Any, path: str | os.PathLike, record: TrainingRecord) -> tuple[Path, Path]:
    """Save `model` as `<path>.zip` (SB3's format) and `record` as its JSON sidecar
    `<path>.json`; the two paths. Parent folders are created; the two files are committed
    together (`chronoenv.utils.atomic.committed_together`: an interrupted save leaves the
    previous agent and its record whole, never the new model beside the old record).

    ValueError, before anything is written, when `record` cannot be JSON (a World object or
    an estimator in it) or names another algorithm than `model`'s.
    """
    text = record.to_json()
    kind: type = type(model)
    if kind is not algorithm_class(record.algo):
        raise ValueError(
            f"record.algo is {record.algo!r} but the model is a {type(model).__name__}"
        )
    archive, sidecar = model_file(path), sidecar_file(path)
    with committed_together(archive.parent) as staging:
        model.save(staging / archive.name)
        write_text(staging / sidecar.name, text + "\n")
    return archive, sidecar


@dataclass(frozen=True)
class LoadedAgent:
    """A saved agent: the `RLAgent` and how it was trained. Evaluate it with
    `evaluate_agent(loaded.agent, loaded.record.env_id, loaded.record.env_config, seeds)`."""

    agent: RLAgent
    record: TrainingRecord


def load_agent(path: str | os.PathLike, deterministic: bool | None = None) -> LoadedAgent:
    """The agent saved at `path` (`<path>.zip` and `<path>.json`, with or without ".zip",
    or given by its ".json" or by the --out directory of `chronoenv train`),
    acting deterministically or by sampling its policy (`RLAgent`, seeded by the record's
    seed as `chronoenv train` evaluates it; None: as `planners.rl.agent.samples_by_default`
    says for its env).

    Nothing in the archive is unpickled: SB3's own `load` would unpickle (cloudpickle) the
    entries of its "data" member, so a crafted file could run code. Here the model is
    rebuilt from the JSON sidecar (algorithm, its arguments, the env and so its spaces) and
    only the policy's weights are read from the archive, with
    `torch.load(weights_only=True)`, which accepts tensors and plain containers only.

    FileNotFoundError when either file is missing; ValueError for a broken sidecar, or an
    archive that is not a zip, has no (or an oversized) "policy.pth", holds anything but
    tensors there, non-finite weights, an encrypted member, a net_arch over
    `MAX_POLICY_WEIGHTS` (checked before the policy is built) or weights that do not fit the
    policy the record describes.
    """
    path = saved_agent(path)
    record = read_record(path)
    archive = model_file(path)
    if not archive.exists():  # a FIFO or device in its place: policy_weights refuses it
        raise FileNotFoundError(f"no saved model {archive} beside its record {sidecar_file(path)}")
    weights = policy_weights(archive)
    model, observation_space = _untrained_model(record, sidecar_file(path))
    try:
        model.policy.load_state_dict(weights, strict=True)
    except (RuntimeError, TypeError, ValueError) as err:
        raise ValueError(
            f"{archive}: its policy weights do not fit the {record.algo} policy of "
            f"{sidecar_file(path)}: {str(err).splitlines()[0]}"
        ) from err
    flatten_from = observation_space if record.flatten else None
    deterministic = acts_deterministically(record.env_id, deterministic)
    return LoadedAgent(RLAgent(model, deterministic, flatten_from, record.seed), record)


def policy_weights(archive: str | os.PathLike) -> dict:
    """The policy's state dict in the SB3 archive `archive` (its "policy.pth" member), read
    with `torch.load(weights_only=True)`; the other members are not read.

    ValueError naming the archive when it is not a regular file (`UnsafeFileError`: a FIFO
    would hang the read), not a zip, lacks the member, the member is
    larger than POLICY_BYTES_MAX (uncompressed, so a zip bomb is refused before it is
    inflated), or it holds anything but a dict of tensors.
    """
    import torch

    try:
        with open_regular(archive, "rb") as file, zipfile.ZipFile(file) as members:
            try:
                info = members.getinfo(POLICY_MEMBER)
            except KeyError:
                raise ValueError(f"{archive}: no {POLICY_MEMBER!r} in the archive") from None
            problem = zip_member_problem(info)
            if problem:
                raise ValueError(f"{archive}: {problem}")
            if info.file_size > POLICY_BYTES_MAX:
                raise ValueError(
                    f"{archive}: {POLICY_MEMBER} is {info.file_size} bytes uncompressed, over "
                    f"the cap of {POLICY_BYTES_MAX}"
                )
            with members.open(info) as member:
                data = member.read(POLICY_BYTES_MAX + 1)
    # RuntimeError: zipfile's refusal of an encrypted or unsupported member
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, RuntimeError) as err:
        raise ValueError(f"{archive}: not a readable agent archive (zip): {err}") from err
    if len(data) > POLICY_BYTES_MAX:  # the header lied about the size
        raise ValueError(f"{archive}: {POLICY_MEMBER} is over the cap of {POLICY_BYTES_MAX}")
    try:
        weights = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises UnpicklingError, RuntimeError, EOFError, ...
        raise ValueError(
            f"{archive}: {POLICY_MEMBER} is not a file of weights (tensors only): "
            f"{str(err).splitlines()[0] if str(err) else type(err).__name__}"
        ) from err
    if not isinstance(weights, Mapping) or not all(
        isinstance(key, str) and isinstance(value, torch.Tensor) for key, value in weights.items()
    ):
        raise ValueError(f"{archive}: {POLICY_MEMBER} is not a state dict of named tensors")
    for name, tensor in weights.items():
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            raise ValueError(f"{archive}: its weight {name!r} holds non-finite values")
    return dict(weights)


def _untrained_model(record: TrainingRecord, source: Path) -> tuple[Any, Any]:
    """A fresh model of the record's algorithm, arguments and env spaces (the weights are
    loaded into it), and the env's own observation space. DQN's replay buffer, not saved
    and not needed to act, gets one slot instead of its training size; its exploration
    rate is the one its training ended with."""
    import gymnasium as gym
    from gymnasium.wrappers import FlattenObservation
    from stable_baselines3.common.vec_env import DummyVecEnv

    if record.env_id not in ENV_IDS:  # gym.make would import the module a "mod:Env" id names
        raise ValueError(f"unknown env id {record.env_id!r}; the chronoenv envs: {list(ENV_IDS)}")
    cls = algorithm_class(record.algo)
    kwargs = dict(record.algo_kwargs)
    if record.algo == DQN:
        kwargs["buffer_size"] = 1
    single = gym.make(record.env_id, config=record.env_config)
    observation_space = single.observation_space
    env = DummyVecEnv([lambda: FlattenObservation(single) if record.flatten else single])
    try:
        check_policy_size(kwargs, observation_space, str(source))
        model = build_model(
            cls,
            "the training record's algo_kwargs",
            policy_name(env.observation_space),
            env,
            seed=record.seed,
            device="cpu",
            **_algo_kwargs(cls, kwargs),
        )
    finally:
        env.close()
    if record.algo == DQN:
        model.exploration_rate = model.exploration_schedule(0.0)
    return model, observation_space


@contextmanager
def limited_torch_threads(threads: int | None) -> Iterator[None]:
    """torch on `threads` threads inside the block, its setting before restored after
    (None: torch's setting unchanged)."""
    if threads is None:
        yield
        return
    import torch

    threads = integer(threads, "torch_threads", 1)
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def build_model(cls: type, what: str, *args, **kwargs) -> Any:
    """`cls(*args, **kwargs)`, an SB3 algorithm; ValueError naming `what` (where the
    arguments came from) when the constructor refuses them."""
    try:
        return cls(*args, **kwargs)
    except (TypeError, KeyError, ValueError, AssertionError) as err:  # SB3 asserts some
        raise ValueError(f"{what} do not build a {cls.__name__}: {err}") from err


def _algo_kwargs(cls: type, algo_kwargs: Mapping | None) -> dict:
    """`algo_kwargs` as a dict, checked against the constructor of `cls`."""
    if algo_kwargs is None:
        return {}
    if not isinstance(algo_kwargs, Mapping):
        raise ValueError(f"algo_kwargs must be a dict, got {type(algo_kwargs).__name__}")
    for key in algo_kwargs:
        if key in _SET_BY_TRAINING:
            raise ValueError(f"algo_kwargs[{key!r}] is set by train_agent; give it there")
    parameters = inspect.signature(cls).parameters
    known = set(parameters) - set(_SET_BY_TRAINING)
    unknown = sorted(set(algo_kwargs) - known, key=str)
    if unknown:
        raise ValueError(
            f"algo_kwargs: {cls.__name__} has no argument {unknown[0]!r}; its arguments: "
            f"{sorted(known)}"
        )
    for key, value in algo_kwargs.items():
        _check_algo_value(f"algo_kwargs[{key!r}]", value, parameters[key].annotation)
        if key in _ROUND_SIZES and is_integer(value) and value < 1:
            raise ValueError(f"algo_kwargs[{key!r}] must be at least 1, got {value}")
    return dict(algo_kwargs)


def _check_algo_value(name: str, value: Any, annotation: Any) -> None:
    """ValueError for a value SB3 would take and fail on in the middle of training: not
    an int, a number (or a schedule) or a bool where the constructor's annotation says so.
    Other arguments are left to the constructor (`build_model`)."""
    if annotation in _VALUE_KINDS:
        what, fits = _VALUE_KINDS[annotation]
        if not fits(value):
            raise ValueError(f"{name} must be {what}, got {value!r}")


# The annotations of SB3's constructors `_check_algo_value` reads, with what they take.
_VALUE_KINDS: dict[Any, tuple[str, Callable[[Any], bool]]] = {
    int: ("an integer", lambda value: is_integer(value)),
    float: ("a number", is_number),
    float | Callable[[float], float]: (
        "a number or a schedule",
        lambda value: is_number(value) or callable(value),
    ),
    bool: ("true or false", lambda value: isinstance(value, bool)),
}
