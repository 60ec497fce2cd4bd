"""What a trained agent was trained on, kept in a JSON sidecar beside its SB3 `.zip`.

`agent.zip` (the SB3 model) goes with `agent.json`: the env id, the env config (predictor
included), the algorithm, the predictor, the timesteps trained and the seed, so that
`planners.rl.load_agent` rebuilds the agent and the env it is evaluated in.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import MISSING, asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from chronoenv.utils.atomic import open_regular
from planners.rl.algorithms import check_algorithm

MODEL_SUFFIX, SIDECAR_SUFFIX = ".zip", ".json"
AGENT_NAME = "agent"  # what `chronoenv train` saves in its --out: agent.zip, agent.json
# A sidecar is a few hundred bytes; a larger one is not read (it is not a training record).
SIDECAR_BYTES_MAX = 1 << 20
# The JSON types of the record's fields ("predictor" is any model spec).
_JSON_TYPES: dict[str, type] = {
    "env_id": str,
    "algo": str,
    "env_config": dict,
    "timesteps": int,
    "seed": int,
    "n_envs": int,
    "algo_kwargs": dict,
    "flatten": bool,
}
_JSON_NAMES = {str: "string", dict: "object", int: "integer", bool: "boolean"}


@dataclass(frozen=True)
class TrainingRecord:
    """How an agent was trained: `env_config` is the whole config its env was made with
    (`gymnasium.make(env_id, config=env_config)`), `predictor` that config's predictor
    entry, `timesteps` the environment steps it was trained for (all envs together), and
    `algo_kwargs` the extra arguments of the algorithm's constructor, `flatten` whether it
    saw the env's observations flattened (`train_agent`'s `flatten`; records from before
    the option: False)."""

    env_id: str
    algo: str
    predictor: Any
    env_config: dict
    timesteps: int
    seed: int
    n_envs: int = 1
    algo_kwargs: dict = field(default_factory=dict)
    flatten: bool = False

    def to_json(self) -> str:
        """The record as JSON; ValueError naming the first field JSON cannot hold (a World
        object or an estimator in the config, say: give them by name to save an agent)."""
        encoded = {}
        for name, value in asdict(self).items():
            try:
                encoded[name] = json.loads(json.dumps(value, default=_json_scalar))
            except (TypeError, ValueError) as err:
                raise ValueError(
                    f"{name} cannot be saved in the agent's JSON sidecar: {err}"
                ) from err
        return json.dumps(encoded, indent=2, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, source: str = "<string>") -> TrainingRecord:
        """The record in `text`; ValueError naming `source` for bad JSON (nesting too deep
        included), a missing or unknown key, or a value of the wrong JSON type."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise ValueError(f"{source}:{err.lineno}: not JSON: {err.msg}") from err
        except RecursionError:
            raise ValueError(f"{source}: not a training record: JSON nested too deep") from None
        if not isinstance(data, Mapping):
            raise ValueError(f"{source}: a training record must be a JSON object")
        keys = {f.name for f in fields(cls)}
        for f in fields(cls):
            if f.default is MISSING and f.default_factory is MISSING and f.name not in data:
                raise ValueError(f"{source}: training record without the key {f.name!r}")
        unknown = sorted(set(data) - keys)
        if unknown:
            raise ValueError(f"{source}: unknown training record key {unknown[0]!r}")
        for key, kind in _JSON_TYPES.items():
            if key not in data:  # a key with a default (the missing others raised above)
                continue
            value = data[key]
            # bool is an int in Python, not in JSON: true is no integer, 1 no boolean.
            if not isinstance(value, kind) or isinstance(value, bool) != (kind is bool):
                raise ValueError(
                    f"{source}: training record key {key!r} must be a JSON "
                    f"{_JSON_NAMES[kind]}, got {value!r:.60}"
                )
        record = cls(**data)
        try:
            check_algorithm(record.algo)
        except ValueError as err:
            raise ValueError(f"{source}: {err}") from err
        return record


def model_file(path: str | os.PathLike) -> Path:
    """The `.zip` of an agent saved at `path` (with or without the suffix)."""
    path = Path(path)
    return path if path.suffix == MODEL_SUFFIX else path.with_name(path.name + MODEL_SUFFIX)


def saved_agent(path: str | os.PathLike) -> Path:
    """Where the agent a user names is saved (the path `model_file` and `sidecar_file`
    take): `path` itself, without the ".json" of its sidecar, or, for a directory
    (`chronoenv train`'s --out), its AGENT_NAME."""
    path = Path(path)
    if path.is_dir():
        return path / AGENT_NAME
    return path.with_suffix("") if path.suffix == SIDECAR_SUFFIX else path


def sidecar_file(path: str | os.PathLike) -> Path:
    """The JSON sidecar beside the agent saved at `path`: `agent.zip` -> `agent.json`."""
    return model_file(path).with_suffix(SIDECAR_SUFFIX)


def read_record(path: str | os.PathLike) -> TrainingRecord:
    """The record in the sidecar of the agent at `path`; FileNotFoundError if it has none,
    ValueError (naming it) if it is not a regular file (`UnsafeFileError`: a FIFO, device or
    folder), over SIDECAR_BYTES_MAX, not UTF-8 or not a record.
    `path` is as `saved_agent` reads it."""
    path = saved_agent(path)
    source = sidecar_file(path)
    try:
        opened = open_regular(source, "rb")  # a FIFO or device: UnsafeFileError, a ValueError
    except FileNotFoundError:
        raise FileNotFoundError(f"no training record {source} beside the agent {path}") from None
    with opened as file:
        size = os.fstat(file.fileno()).st_size
        if size > SIDECAR_BYTES_MAX:
            raise ValueError(
                f"{source}: {size} bytes, over the {SIDECAR_BYTES_MAX} a training record may have"
            )
        data = file.read(SIDECAR_BYTES_MAX + 1)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{source}: not UTF-8 text (byte {err.start})") from err
    return TrainingRecord.from_json(text, str(source))


def _json_scalar(value):
    """JSON stand-ins of paths and numpy scalars; TypeError for anything else."""
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, np.integer | np.floating | np.bool_):
        return value.item()
    raise TypeError(f"{type(value).__name__} {value!r} is not JSON")
