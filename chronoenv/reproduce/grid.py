"""The parameter grid of every model: the paper's (section 4 of its protocol) plus WeekHist."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from predictors import ESTIMATORS, FreMEn, Hist, HyperTimeEM, HyperTimeKM, Mean, WeekHist

Candidate = tuple[str, Any, Any]

SEED = 0  # every random model of the grid is seeded explicitly: reruns give the same rows
HIST_BINS = (1, 4, 12, 24)
FREMEN_ORDERS = (1, 2, 3, 4, 5)
HYT_EM_COMPONENTS = (1, 2, 3, 4, 5)
WEEK_HIST_SMOOTHING = (0, 1, 3, 6, 12)  # half-widths in 5-minute bins: none to +-1 h

# Per estimator, its (parameter, estimator) pairs for a value type and a sampling step.
_GRIDS: dict[type, Callable[[str, float], list[tuple[Any, Any]]]] = {
    Mean: lambda vt, step: [(None, Mean(value_type=vt))],
    Hist: lambda vt, step: [(n, Hist(bins=n, value_type=vt)) for n in HIST_BINS],
    WeekHist: lambda vt, step: [
        (h, WeekHist(smoothing=h, value_type=vt)) for h in WEEK_HIST_SMOOTHING
    ],
    FreMEn: lambda vt, step: [(m, FreMEn(order=m, value_type=vt)) for m in FREMEN_ORDERS],
    # Three fits per round, the lowest training error kept (HyperTimeEM's docstring).
    HyperTimeEM: lambda vt, step: [
        (k, HyperTimeEM(n_components=k, value_type=vt, n_init=3, random_state=SEED))
        for k in HYT_EM_COMPONENTS
    ],
    HyperTimeKM: lambda vt, step: [
        (None, HyperTimeKM(value_type=vt, time_step=step, random_state=SEED))
    ],
}
_BY_LABEL = {cls.label: cls for cls in ESTIMATORS}
MODEL_NAMES = tuple(_BY_LABEL)
_ALIASES = {name.lower(): name for name in MODEL_NAMES} | {c.name: c.label for c in ESTIMATORS}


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


def candidate_grid(
    value_type: str, models: Iterable[str] | None = None, time_step: float = 60.0
) -> list[Candidate]:
    """(model name, parameter, unfitted estimator) for every point of the grid.

    `time_step` is the sampling interval of the data (HyT-KM's time cells).
    """
    grid: list[Candidate] = []
    for label in resolve_models(models):
        pairs = _GRIDS[_BY_LABEL[label]](value_type, time_step)
        grid += [(label, parameter, estimator) for parameter, estimator in pairs]
    return grid
