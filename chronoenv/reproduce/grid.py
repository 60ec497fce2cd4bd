"""The paper's parameter grid of every model: Hist over 1, 4, 12 and 24 bins a day, FreMEn
of order 1-5, HyT-EM with 1-5 components; every other estimator of `predictors.ESTIMATORS`
(Mean, HyT-KM, a new model) is one candidate with its default parameters."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from predictors import ESTIMATORS, FreMEn, Hist, HyperTimeEM

Candidate = tuple[str, Any, Any]

MODEL_NAMES = tuple(cls.label for cls in ESTIMATORS)
_ALIASES = {name.lower(): name for name in MODEL_NAMES}


def resolve_models(models: Iterable[str] | None) -> list[str]:
    """Canonical model names from user input like "fremen,hyt-em" (case-insensitive)."""
    if models is None:
        return list(MODEL_NAMES)
    out = []
    for name in models:
        key = name.strip().lower()
        if key not in _ALIASES:
            raise ValueError(f"unknown model {name!r}; choose from {', '.join(MODEL_NAMES)}")
        out.append(_ALIASES[key])
    return out


# The parameter searched and its values, per model the paper grid searches.
_SEARCHED: dict[type, tuple[str, tuple[int, ...]]] = {
    Hist: ("bins", (1, 4, 12, 24)),
    FreMEn: ("order", (1, 2, 3, 4, 5)),
    HyperTimeEM: ("n_components", (1, 2, 3, 4, 5)),
}
# Fixed parameters of a model's candidates: HyT-EM keeps the lowest training error of three
# fits per round.
_FIXED: dict[type, dict[str, Any]] = {HyperTimeEM: {"n_init": 3}}


def candidate_grid(value_type: str, models: Iterable[str] | None = None) -> list[Candidate]:
    """(model label, parameter, unfitted estimator) for every point of the paper's grid."""
    chosen = set(resolve_models(models))
    grid: list[Candidate] = []
    for cls in ESTIMATORS:
        if cls.label not in chosen:
            continue
        fixed = {"value_type": value_type, **_FIXED.get(cls, {})}
        if cls in _SEARCHED:
            key, values = _SEARCHED[cls]
            grid += [(cls.label, v, cls(**fixed, **{key: v})) for v in values]
        else:
            grid.append((cls.label, None, cls(**fixed)))
    return grid
