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

from planners.rl.algorithms import check_algorithm

MODEL_SUFFIX, SIDECAR_SUFFIX = ".zip", ".json"


@dataclass(frozen=True)
class TrainingRecord:
    """How an agent was trained: `env_config` is the whole config its env was made with
    (`gymnasium.make(env_id, config=env_config)`), `predictor` that config's predictor
    entry, `timesteps` the environment steps it was trained for (all envs together), and
    `algo_kwargs` the extra arguments of the algorithm's constructor."""

    env_id: str
    algo: str
    predictor: Any
    env_config: dict
    timesteps: int
    seed: int
    n_envs: int = 1
    algo_kwargs: dict = field(default_factory=dict)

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
        """The record in `text`; ValueError naming `source` for bad JSON or a missing key."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise ValueError(f"{source}:{err.lineno}: not JSON: {err.msg}") from err
        if not isinstance(data, Mapping):
            raise ValueError(f"{source}: a training record must be a JSON object")
        keys = {f.name for f in fields(cls)}
        for f in fields(cls):
            if f.default is MISSING and f.default_factory is MISSING and f.name not in data:
                raise ValueError(f"{source}: training record without the key {f.name!r}")
        unknown = sorted(set(data) - keys)
        if unknown:
            raise ValueError(f"{source}: unknown training record key {unknown[0]!r}")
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


def sidecar_file(path: str | os.PathLike) -> Path:
    """The JSON sidecar beside the agent saved at `path`: `agent.zip` -> `agent.json`."""
    return model_file(path).with_suffix(SIDECAR_SUFFIX)


def read_record(path: str | os.PathLike) -> TrainingRecord:
    """The record in the sidecar of the agent at `path`; FileNotFoundError if it has none."""
    source = sidecar_file(path)
    if not source.is_file():
        raise FileNotFoundError(f"no training record {source} beside the agent {path}")
    return TrainingRecord.from_json(source.read_text(encoding="utf-8"), str(source))


def _json_scalar(value):
    """JSON stand-ins of paths and numpy scalars; TypeError for anything else."""
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, np.integer | np.floating | np.bool_):
        return value.item()
    raise TypeError(f"{type(value).__name__} {value!r} is not JSON")
