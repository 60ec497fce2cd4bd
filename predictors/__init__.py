"""Temporal models of the warped-hypertime paper as scikit-learn estimators."""

from predictors.base import ModelFileError, TemporalModel, load
from predictors.fremen import FreMEn
from predictors.hist import Hist
from predictors.hyt_em import HyperTimeEM
from predictors.hyt_km import HyperTimeKM
from predictors.mean import Mean
from predictors.spectrum import Spectrum, fremen_periods, frequency_grid_periods, spectrum
from predictors.week_hist import WeekHist

# Every estimator, once: chronoenv's model names, reproduce's grid and the tests derive from it.
ESTIMATORS: tuple[type[TemporalModel], ...] = (
    Mean,
    Hist,
    WeekHist,
    FreMEn,
    HyperTimeEM,
    HyperTimeKM,
)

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
