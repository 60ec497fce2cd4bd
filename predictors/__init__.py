"""Temporal models of the warped-hypertime paper as scikit-learn estimators.

`ESTIMATORS` holds every estimator of the package: reading it imports each of its modules,
and each class that declares a `name` (see `TemporalModel`) is one, in `table_rank` order.
A new model is its module here and its test; chronoenv's model specs, the reproduce grid,
`chronoenv compare` and the tests read it from `ESTIMATORS`.

The names below are imported on first use (PEP 562), so that importing one submodule (say
`predictors.safe_files`) does not import scikit-learn and every model with it.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from predictors.base import ModelFileError, TemporalModel, load
    from predictors.fremen import FreMEn
    from predictors.hist import Hist
    from predictors.hyt_em import HyperTimeEM
    from predictors.hyt_km import HyperTimeKM
    from predictors.mean import Mean
    from predictors.spectrum import Spectrum, fremen_periods, frequency_grid_periods, spectrum
    from predictors.week_hist import WeekHist

    ESTIMATORS: tuple[type[TemporalModel], ...]

# Each public name and the module that defines it.
_MODULE_OF = {
    "FreMEn": "fremen",
    "Hist": "hist",
    "HyperTimeEM": "hyt_em",
    "HyperTimeKM": "hyt_km",
    "Mean": "mean",
    "ModelFileError": "base",
    "Spectrum": "spectrum",
    "TemporalModel": "base",
    "WeekHist": "week_hist",
    "fremen_periods": "spectrum",
    "frequency_grid_periods": "spectrum",
    "load": "base",
    "spectrum": "spectrum",
}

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


if not TYPE_CHECKING:  # mypy reads the names above; a module __getattr__ would make all Any

    def __getattr__(name: str) -> Any:
        if name == "ESTIMATORS":
            value: Any = importlib.import_module(f"{__name__}.base").package_estimators()
        elif name in _MODULE_OF:
            value = getattr(importlib.import_module(f"{__name__}.{_MODULE_OF[name]}"), name)
        else:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


class _Package(types.ModuleType):
    """This package, whose `spectrum` stays the function: importing the submodule of that
    name binds it here (the import system's setattr), which would hide the function."""

    @property
    def spectrum(self) -> Any:
        return importlib.import_module(f"{__name__}.spectrum").spectrum

    @spectrum.setter
    def spectrum(self, submodule: types.ModuleType) -> None:
        pass


sys.modules[__name__].__class__ = _Package
