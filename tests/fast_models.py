"""One small, fast instance of every estimator in predictors.ESTIMATORS, for the tests."""

from __future__ import annotations

import predictors
from predictors import TemporalModel

# Parameters that keep a fit under a second; estimators not listed use their defaults.
FAST_PARAMS: dict[str, dict[str, object]] = {
    "Hist": {"bins": 12},
    "WeekHist": {"bins": 168},
    "FreMEn": {"order": 3},
    "HyperTimeEM": {"n_components": 2, "max_periods": 2},
    "HyperTimeKM": {"max_periods": 1, "search_restarts": 1, "final_restarts": 1, "random_state": 0},
}


def fast_models() -> list[TemporalModel]:
    """A fresh instance of each estimator, in ESTIMATORS order."""
    return [cls(**FAST_PARAMS.get(cls.__name__, {})) for cls in predictors.ESTIMATORS]


def model_id(model: TemporalModel) -> str:
    return type(model).__name__
