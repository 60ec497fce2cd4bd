"""What every temporal model shares: the estimator contract, value types and persistence."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import ClassVar

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from predictors._validation import check_X

FORMAT = "chronoenv-predictor"
FORMAT_VERSION = 1
_HEADER_KEY = "__header__"

# Clipping of binary predictions, as the reference implementations clip them.
BASELINE_CLIP = (0.001, 0.999)
FREMEN_CLIP = (0.01, 0.99)

_REGISTRY: dict[str, type[TemporalModel]] = {}


class TemporalModel(RegressorMixin, BaseEstimator):
    """Base of all predictors: X's column 0 is unix time (s), further columns a position.

    Subclasses list their fitted attributes in `_fitted_attributes` (names ending in `_`,
    numpy arrays or JSON scalars) so that `save` / `load` can store them without pickle.
    """

    name: ClassVar[str]  # the spec name chronoenv accepts, e.g. "fremen"
    label: ClassVar[str]  # the name tables and figures show, e.g. "FreMEn"
    _fitted_attributes: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _REGISTRY[cls.__name__] = cls

    def predict_proba(self, X) -> np.ndarray:
        """[P(state = 0), P(state = 1)] per sample, shape (n, 2); binary data only."""
        check_is_fitted(self)
        if self.value_type_ != "binary":
            raise ValueError(
                f"predict_proba needs a model fitted on binary states; this one was fitted on "
                f"{self.value_type_} values"
            )
        p = self.predict(X)
        return np.column_stack([1.0 - p, p])

    def _check_predict_X(self, X) -> tuple[np.ndarray, np.ndarray]:
        check_is_fitted(self)
        return check_X(X, n_positions=self.n_positions_)

    def save(self, path: str | Path) -> Path:
        """Write the fitted model to `path` (.npz): arrays plus a versioned JSON header."""
        check_is_fitted(self)
        arrays: dict[str, np.ndarray] = {}
        scalars: dict[str, object] = {}
        for name in self._fitted_attributes:
            value = getattr(self, name)
            if isinstance(value, np.ndarray):
                arrays[name] = value
            else:
                scalars[name] = value.item() if isinstance(value, np.generic) else value
        header = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "class": type(self).__name__,
            "params": _jsonable(self.get_params(deep=False)),
            "scalars": scalars,
        }
        arrays[_HEADER_KEY] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz")
        with path.open("wb") as f:
            np.savez(f, **arrays)
        return path


def load(path: str | Path) -> TemporalModel:
    """Read a model written by `TemporalModel.save`; a foreign or corrupt file is an error."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no saved model at {path}")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
        raise ValueError(f"{path} is not a saved chronoenv predictor: {err}") from err
    if _HEADER_KEY not in arrays:
        raise ValueError(f"{path} is not a saved chronoenv predictor: it has no header")
    try:
        header = json.loads(arrays.pop(_HEADER_KEY).tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path} has a corrupt header: {err}") from err
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ValueError(f"{path} is not a saved chronoenv predictor (format {FORMAT!r})")
    if header.get("version") != FORMAT_VERSION:
        raise ValueError(
            f"{path} was saved in format version {header.get('version')}; this chronoenv "
            f"reads version {FORMAT_VERSION}"
        )
    cls = _REGISTRY.get(header.get("class"))
    if cls is None:
        raise ValueError(f"{path} holds an unknown model class {header.get('class')!r}")
    model = cls(**header["params"])
    stored = {**header["scalars"], **arrays}
    missing = set(cls._fitted_attributes) - set(stored)
    if missing:
        raise ValueError(f"{path} lacks the fitted attributes {sorted(missing)}")
    for name in cls._fitted_attributes:
        setattr(model, name, stored[name])
    return model


def clip_binary(p: np.ndarray, value_type: str, bounds: tuple[float, float]) -> np.ndarray:
    """Clip to `bounds` for binary states, to >= 0 for counts, nothing for continuous."""
    if value_type == "binary":
        return np.clip(p, *bounds)
    if value_type == "count":
        return np.maximum(p, 0.0)
    return p


def _jsonable(params: dict) -> dict:
    out = {}
    for key, value in params.items():
        if isinstance(value, np.ndarray):
            value = value.tolist()
        elif isinstance(value, np.generic):
            value = value.item()
        elif isinstance(value, tuple):
            value = list(value)
        out[key] = value
    return out
