"""The parameter grid of every model: the paper's (Hist over 1, 4, 12 and 24 bins a day,
FreMEn of order 1-5, HyT-EM with 1-5 components) plus WeekHist's smoothing; every other
estimator of `predictors.ESTIMATORS` (Mean, HyT-KM, a new model) is one candidate with its
default parameters. Every random model is seeded explicitly, so reruns give the same rows."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from predictors import ESTIMATORS, FreMEn, Hist, HyperTimeEM, HyperTimeKM, WeekHist

Candidate = tuple[str, Any, Any]

SEED = 0
HIST_BINS = (1, 4, 12, 24)
FREMEN_ORDERS = (1, 2, 3, 4, 5)
HYT_EM_COMPONENTS = (1, 2, 3, 4, 5)
WEEK_HIST_SMOOTHING = (0, 1, 3, 6, 12)  # half-widths in 5-minute bins: none to +-1 h
MODEL_NAMES = tuple(cls.label for cls in ESTIMATORS)
_ALIASES = {name.lower(): name for name in MODEL_NAMES} | {c.name: c.label for c in ESTIMATORS}


def resolve_models(models: Iterable[str] | None) -> list[str]:
    """Canonical model names from user input like "fremen,hyt-em" (case-insensitive, "_"
    as "-", as `chronoenv compare --models` reads them)."""
    if models is None:
        return list(MODEL_NAMES)
    out = []
    for name in models:
        key = name.strip().lower().replace("_", "-")
        if key not in _ALIASES:
            raise ValueError(f"unknown model {name!r}; choose from {', '.join(MODEL_NAMES)}")
        out.append(_ALIASES[key])
    return out


# The parameter searched and its values, per model the grid searches.
_SEARCHED: dict[type, tuple[str, tuple[int, ...]]] = {
    Hist: ("bins", HIST_BINS),
    FreMEn: ("order", FREMEN_ORDERS),
    HyperTimeEM: ("n_components", HYT_EM_COMPONENTS),
    WeekHist: ("smoothing", WEEK_HIST_SMOOTHING),
}
# Fixed parameters of a model's candidates, given the data's sampling step: HyT-EM keeps the
# lowest training error of three fits per round; HyT-KM's time cells are the sampling step.
_FIXED: dict[type, Callable[[float], dict[str, Any]]] = {
    HyperTimeEM: lambda step: {"n_init": 3},
    HyperTimeKM: lambda step: {"time_step": step},
}


def candidate_grid(
    value_type: str, models: Iterable[str] | None = None, time_step: float = 60.0
) -> list[Candidate]:
    """(model label, parameter, unfitted estimator) for every point of the grid.

    `time_step` is the sampling interval of the data (HyT-KM's time cells).
    """
    chosen = set(resolve_models(models))
    grid: list[Candidate] = []
    for cls in ESTIMATORS:
        if cls.label not in chosen:
            continue
        fixed = {"value_type": value_type, **_FIXED.get(cls, lambda step: {})(time_step)}
        if "random_state" in cls._get_param_names():
            fixed["random_state"] = SEED
        if cls in _SEARCHED:
            key, values = _SEARCHED[cls]
            grid += [(cls.label, v, cls(**fixed, **{key: v})) for v in values]
        else:
            grid.append((cls.label, None, cls(**fixed)))
    return grid
