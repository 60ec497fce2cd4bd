"""Temporal models of the warped-hypertime paper as scikit-learn estimators.

`ESTIMATORS` holds every estimator of the package: importing it imports each of its modules,
and each class that declares a `name` (see `TemporalModel`) is one, in `table_rank` order.
A new model is its module here and its test; chronoenv's model specs, the reproduce grid,
`chronoenv compare` and the tests read it from `ESTIMATORS`.
"""

import importlib
import pkgutil

from predictors.base import ModelFileError, TemporalModel, estimators, load
from predictors.fremen import FreMEn
from predictors.hist import Hist
from predictors.hyt_em import HyperTimeEM
from predictors.hyt_km import HyperTimeKM
from predictors.mean import Mean
from predictors.spectrum import Spectrum, fremen_periods, frequency_grid_periods, spectrum
from predictors.week_hist import WeekHist

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")

ESTIMATORS: tuple[type[TemporalModel], ...] = estimators()

__all__ = [
    "ESTIMATORS",
    "FreMEn",
    "Hist",
    "HyperTimeEM",
    "HyperTimeKM",
    "Mean",
    "ModelFileError",
    "Spectrum",
    "TemporalModel",
    "WeekHist",
    "fremen_periods",
    "frequency_grid_periods",
    "load",
    "spectrum",
]
