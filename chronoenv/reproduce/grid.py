"""The paper's parameter grid of every model (REFERENCE.md section 4)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from predictors import FreMEn, Hist, HyperTimeEM, HyperTimeKM, Mean

Candidate = tuple[str, Any, Any]

MODEL_NAMES = ("Mean", "Hist", "FreMEn", "HyT-EM", "HyT-KM")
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


def candidate_grid(value_type: str, models: Iterable[str] | None = None) -> list[Candidate]:
    """(model name, parameter, unfitted estimator) for every point of the paper's grid."""
    chosen = resolve_models(models)
    grid: list[Candidate] = []
    if "Mean" in chosen:
        grid.append(("Mean", None, Mean(value_type=value_type)))
    if "Hist" in chosen:
        grid += [("Hist", n, Hist(bins=n, value_type=value_type)) for n in (1, 4, 12, 24)]
    if "FreMEn" in chosen:
        grid += [("FreMEn", m, FreMEn(order=m, value_type=value_type)) for m in range(1, 6)]
    if "HyT-EM" in chosen:
        # Three fits per round, the lowest training error kept (HyperTimeEM's docstring).
        grid += [
            ("HyT-EM", k, HyperTimeEM(n_components=k, value_type=value_type, n_init=3))
            for k in range(1, 6)
        ]
    if "HyT-KM" in chosen:
        grid.append(("HyT-KM", None, HyperTimeKM(value_type=value_type)))
    return grid
