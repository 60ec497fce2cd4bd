"""What a trial is: plain, JSON-serialisable specs of worlds, models and trials, and their keys.

A trial is one (world, task, model, planner, seed) with its episodes. Everything a worker needs
to run it is in its `TrialSpec`, so a trial can travel to any process or machine; its `key`
(canonical JSON without the data directory, which may differ between machines) identifies it
in `trials.jsonl`.

Model specs are `chronoenv.core.models` dicts: {"name": "fremen", "order": 3}. On the command line
they are written `fremen` or `hyt-em:n_components=3:max_periods=3` (values are Python
literals), so that a comma can separate models.
Two rows are not models: "static" (the static planner) and "oracle". A spec or a
`trials.jsonl` record that spells the static model "none", as earlier versions did, is read
as "static".
"""

from __future__ import annotations

import ast
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from chronoenv.core.models import (
    LEGACY_NAMES,
    ORACLE,
    PREDICTOR_NAMES,
    STATIC,
    canonical_name,
    make_predictor,
)

BASELINES = (STATIC, ORACLE)

__all__ = [
    "BASELINES",
    "TrialSpec",
    "WorldSpec",
    "canonical_json",
    "current_record",
    "parse_model",
    "spec_label",
]


def canonical_json(value: Any) -> str:
    """`value` as compact JSON with sorted keys: equal values give equal strings."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


def parse_model(text: str) -> dict:
    """A model spec dict from `name` or `name:key=value:key=value` (values Python literals).

    Names are read as `chronoenv.core.models.canonical_name` spells them. Raises ValueError for
    an unknown name, a malformed parameter, a parameter the model does not have or a value
    it does not accept, so that a typo stops the command before any trial runs.
    """
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"a model must be a non-empty name, got {text!r}")
    name, *params = text.strip().split(":")
    name = canonical_name(name)
    if name not in PREDICTOR_NAMES:
        raise ValueError(f"unknown model {text!r}; known: {list(PREDICTOR_NAMES)}")
    spec: dict[str, Any] = {"name": name}
    for item in filter(None, (p.strip() for p in params)):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"model {text!r}: parameter {item!r} is not key=value")
        try:
            spec[key.strip()] = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError) as err:
            raise ValueError(f"model {text!r}: value {value!r} is not a Python literal") from err
    if name in BASELINES and len(spec) > 1:
        raise ValueError(f"model {name!r} takes no parameters, got {text!r}")
    if name not in BASELINES:
        try:
            make_predictor(spec)._validate_params()
        except (ValueError, TypeError) as err:
            raise ValueError(f"model {text!r}: {err}") from err
    return spec


def spec_label(spec: Mapping) -> str:
    """A short name of a model spec: "static", "oracle", "fremen", "fremen(order=3)"."""
    name = spec["name"]
    params = ",".join(f"{k}={spec[k]!r}" for k in sorted(spec) if k != "name")
    return f"{name}({params})" if params else name


@dataclass(frozen=True)
class WorldSpec:
    """A world by name ("synthetic" or a recorded one of `chronoenv.data.worlds.WORLDS`),
    its builder's options, and the datasets root for recorded worlds (None: CHRONOENV_DATA).

    A world folder is its absolute path as `name` with the sha256 of its content as
    `fingerprint` (`chronoenv.data.world_folder.world_fingerprint`): the content, not the
    path, is its identity, and a worker loads the folder itself, refusing other content.
    """

    name: str = "synthetic"
    options: Mapping[str, Any] = field(default_factory=dict)
    data_dir: str | None = None
    fingerprint: str | None = None

    @property
    def world_options(self) -> dict:
        """The options `chronoenv.data.worlds.resolve_world` (and an env's "world_options")
        takes: a folder's with the content it must have."""
        if self.fingerprint is None:
            return dict(self.options)
        return {**self.options, "fingerprint": self.fingerprint}

    def identity(self) -> dict:
        """The part of the spec that decides the world (not where its files lie)."""
        if self.fingerprint is not None:
            return {"folder": self.fingerprint, "options": dict(self.options)}
        return {"name": self.name, "options": dict(self.options)}

    def as_dict(self) -> dict:
        spec = {"name": self.name, "options": dict(self.options), "data_dir": self.data_dir}
        return spec if self.fingerprint is None else {**spec, "fingerprint": self.fingerprint}

    @classmethod
    def from_dict(cls, value: Mapping) -> WorldSpec:
        return cls(
            value["name"],
            dict(value.get("options", {})),
            value.get("data_dir"),
            value.get("fingerprint"),
        )


@dataclass(frozen=True)
class TrialSpec:
    """One trial: `episodes` episodes of `task` on `world`, drawn from `seed`, with the agent
    of `planner` believing `model`. `options` are the task's settings (see
    `chronoenv.app.compare.task_envs`); `forecast_step` the forecast's bin width in seconds.
    """

    world: WorldSpec
    task: str
    model: Mapping[str, Any]
    planner: str
    seed: int
    episodes: int
    options: Mapping[str, Any] = field(default_factory=dict)
    forecast_step: float = 900.0

    def __post_init__(self) -> None:
        name = self.model.get("name")
        if isinstance(name, str) and name in LEGACY_NAMES:
            object.__setattr__(self, "model", {**self.model, "name": LEGACY_NAMES[name]})

    @property
    def label(self) -> str:
        return spec_label(self.model)

    def as_dict(self) -> dict:
        return {
            "world": self.world.as_dict(),
            "task": self.task,
            "model": dict(self.model),
            "planner": self.planner,
            "seed": self.seed,
            "episodes": self.episodes,
            "options": dict(self.options),
            "forecast_step": self.forecast_step,
        }

    @classmethod
    def from_dict(cls, value: Mapping) -> TrialSpec:
        return cls(
            world=WorldSpec.from_dict(value["world"]),
            task=value["task"],
            model=dict(value["model"]),
            planner=value["planner"],
            seed=int(value["seed"]),
            episodes=int(value["episodes"]),
            options=dict(value.get("options", {})),
            forecast_step=float(value.get("forecast_step", 900.0)),
        )

    @property
    def key(self) -> str:
        """The trial's identity: canonical JSON of the spec without the data directory."""
        spec = self.as_dict()
        spec["world"] = self.world.identity()
        return canonical_json(spec)


def current_record(record: dict) -> dict:
    """A `trials.jsonl` record with the static model's earlier spelling ("none", in its spec
    and its key) written as today, so that a sweep written before resumes; other records
    unchanged."""
    spec = record.get("spec")
    if not isinstance(spec, dict) or not isinstance(spec.get("model"), dict):
        return record
    model = spec["model"]
    old = model.get("name")
    if not isinstance(old, str) or old not in LEGACY_NAMES:
        return record
    new = LEGACY_NAMES[old]
    key = record.get("key")
    if isinstance(key, str):  # a baseline's model is its name alone: {"name": ...}
        key = key.replace(_model_json(old), _model_json(new))
    return {**record, "key": key, "spec": {**spec, "model": {**model, "name": new}}}


def _model_json(name: str) -> str:
    """How a trial key (canonical JSON) writes a model spec that is only its name."""
    return f'"model":{canonical_json({"name": name})}'
