"""Predictor specs -> estimators: the names envs, planners and experiments accept.

A spec is a name with parameters (`make_predictor("fremen", order=2)`), the same as a dict
(`{"name": "fremen", "order": 2}`), or an estimator with `fit` / `predict` (cloned). Two
names are not predictors but the two ends of what an agent may believe: "static" (or None),
the static forecast of per-element learn-part means, and "oracle", the truth of the act part.
`make_predictor` returns what `chronoenv.core.forecast.build_forecast` takes for them: None and
"oracle". "none", the static model's earlier spelling, is still read as "static" (env
configs, saved agents and `trials.jsonl` lines that hold it keep working).

A model that takes a `timezone` (Hist, WeekHist) follows the clock of the world it is fitted
for: `local_predictor` gives it the world's time zone unless its spec names one.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping

import numpy as np
from sklearn.base import clone

from chronoenv.core.forecast import ORACLE, STATIC
from predictors import ESTIMATORS

LEGACY_NAMES = {"none": STATIC}

__all__ = [
    "LEGACY_NAMES",
    "ORACLE",
    "PREDICTOR_NAMES",
    "STATIC",
    "canonical_name",
    "local_predictor",
    "make_predictor",
    "predictor_key",
]


_CLASSES: dict[str, type] = {cls.name: cls for cls in ESTIMATORS}
PREDICTOR_NAMES = (STATIC, ORACLE, *_CLASSES)


def canonical_name(name: str) -> str:
    """A predictor name as `PREDICTOR_NAMES` spells it: lower case, "-" for "_", and the
    static model's earlier spelling "none" as "static"."""
    canonical = name.strip().lower().replace("_", "-")
    return LEGACY_NAMES.get(canonical, canonical)


def make_predictor(spec=STATIC, **params):
    """The estimator (unfitted) a spec names; None for "static", "oracle" for "oracle".

    Parameters
    ----------
    spec : str, dict, estimator or None
        A name in `PREDICTOR_NAMES` (case and "_" / "-" do not matter), a dict with key
        "name" and the parameters, or an estimator with fit/predict (returned as a clone).
    **params
        Parameters of the estimator class, e.g. `order=2` for FreMEn; merged over a dict's.

    Raises
    ------
    ValueError
        An unknown name, a parameter the estimator does not have, or parameters given to
        "static", "oracle" or an estimator object.
    """
    if spec is not None and not isinstance(spec, str | Mapping):
        if not (hasattr(spec, "fit") and hasattr(spec, "predict")):
            raise ValueError(
                f"predictor must be a name, a dict with 'name', or an estimator with fit and "
                f"predict; got {spec!r}"
            )
        if params:
            raise ValueError(f"parameters {sorted(params)} given with an estimator object")
        return clone(spec)
    name, params = _name_and_params(spec, params)
    if name in (STATIC, ORACLE):
        if params:
            raise ValueError(f"predictor {name!r} takes no parameters, got {sorted(params)}")
        return None if name == STATIC else ORACLE
    cls = _CLASSES[name]
    known = cls._get_param_names()
    unknown = sorted(set(params) - set(known))
    if unknown:
        raise ValueError(
            f"predictor {name!r} has no parameter {unknown[0]!r}; its parameters are {known}"
        )
    return cls(**params)


def local_predictor(spec, timezone: str):
    """`make_predictor(spec)` in a world of time zone `timezone` (an IANA name): an estimator
    with a `timezone` parameter that the spec (a name or dict) leaves out gets `timezone`.
    An estimator object keeps its own."""
    model = make_predictor(spec)
    from_spec = isinstance(spec, str) or (isinstance(spec, Mapping) and "timezone" not in spec)
    if from_spec and "timezone" in getattr(model, "_get_param_names", list)():
        model.set_params(timezone=timezone)
    return model


def predictor_key(spec=STATIC, **params) -> Hashable:
    """A hashable key of the predictor a spec makes, equal for equal predictors.

    "static", "oracle", or (class name, sorted (parameter, value) pairs) with every parameter,
    arrays compared by content: a cache key for forecasts.
    """
    model = make_predictor(spec, **params)
    if model is None or isinstance(model, str):
        return STATIC if model is None else model
    items = sorted(model.get_params(deep=False).items())
    return type(model).__qualname__, tuple((key, _frozen(value)) for key, value in items)


def _frozen(value) -> Hashable:
    """A hashable stand-in of a parameter value, equal for equal values."""
    if isinstance(value, np.ndarray):
        return "ndarray", value.dtype.str, value.shape, value.tobytes()
    if isinstance(value, list | tuple):
        return type(value).__name__, tuple(_frozen(v) for v in value)
    if isinstance(value, Mapping):
        return "mapping", tuple(sorted((k, _frozen(v)) for k, v in value.items()))
    try:
        hash(value)
    except TypeError:
        return "repr", repr(value)
    return value


def _name_and_params(spec, params: dict) -> tuple[str, dict]:
    if spec is None:
        name, merged = STATIC, dict(params)
    elif isinstance(spec, Mapping):
        if "name" not in spec:
            raise ValueError(f"a predictor dict needs the key 'name', got keys {sorted(spec)}")
        merged = {key: value for key, value in spec.items() if key != "name"}
        merged.update(params)
        name = spec["name"]
    else:
        name, merged = spec, dict(params)
    if not isinstance(name, str):
        raise ValueError(f"predictor name must be a string, got {name!r}")
    canonical = canonical_name(name)
    if canonical not in PREDICTOR_NAMES:
        raise ValueError(f"unknown predictor {name!r}; known: {list(PREDICTOR_NAMES)}")
    return canonical, merged
