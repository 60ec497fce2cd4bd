"""What every temporal model shares: the estimator contract, value types and persistence."""

from __future__ import annotations

import functools
import importlib
import io
import json
import os
import pkgutil
import warnings
import zipfile
import zlib
from pathlib import Path
from typing import IO, Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import Tags
from sklearn.utils._param_validation import InvalidParameterError
from sklearn.utils.metaestimators import available_if
from sklearn.utils.validation import check_is_fitted

from predictors._validation import check_time_only, validate_X, validate_Xy
from predictors.safe_files import UnsafeFileError, atomic_write, open_regular

FORMAT = "chronoenv-predictor"
FORMAT_VERSION = 1
_HEADER_KEY = "__header__"
# A saved model holds a few arrays of at most ~1e5 floats; more unpacked content is refused
# before it is read (a zip bomb of 1 MB would unpack to ~1 GB).
MAX_CONTENT_BYTES = 64 * 2**20
# The dtype of a fitted array unless its class declares another in `_fitted_dtypes`.
_DEFAULT_DTYPE = np.dtype(np.float64)
# JSON integers of a header beyond int64 are refused: no model parameter or count is as large.
_MAX_HEADER_INTEGER = 2**63 - 1
# Floats a model may touch to predict one time (`_work_per_time`): the probe of `load`
# allocates that many per probe time, so the bound keeps it near 130 MB whatever the file says.
MAX_WORK_PER_TIME = 2**14
_FITTED_VALUE_TYPES = ("binary", "continuous", "count")
# Position columns a loaded model may declare (positions are points in 2-3 dimensions); it
# bounds the probe `load` predicts at.
_MAX_POSITIONS = 1024
# Times at which `load` tries a model: two weeks of 20 min steps from 2016-03-01 00:00 UTC.
_PROBE_TIMES = 1456790400.0 + 1200.0 * np.arange(1008)

# Clipping of binary predictions, as the reference implementations clip them.
BASELINE_CLIP = (0.001, 0.999)
FREMEN_CLIP = (0.01, 0.99)

# Every subclass by class name (what a saved file names), and the estimators by spec name.
_REGISTRY: dict[str, type[TemporalModel]] = {}
_ESTIMATORS: dict[str, type[TemporalModel]] = {}


class ModelFileError(ValueError):
    """A file that `load` cannot read as a saved predictor: damaged, edited or foreign."""

    def __init__(self, path: Path, reason: str):
        super().__init__(f"{path} is not a readable saved chronoenv predictor: {reason}")
        self.path = path


def _fitted_binary(model: TemporalModel) -> bool:
    """Whether `model` was fitted on binary states (probabilities make sense)."""
    check_is_fitted(model)
    return bool(model.value_type_ == "binary")


class TemporalModel(RegressorMixin, BaseEstimator):
    """Base of all predictors: X's column 0 is unix time (s), further columns a position.

    Subclasses list their fitted attributes in `_fitted_attributes` (names ending in `_`,
    numpy arrays or JSON scalars) so that `save` / `load` can store them without pickle,
    their parameters' valid values in `_parameter_constraints` (scikit-learn's), and set
    `takes_positions` when X may carry position columns after the time.

    A class that declares `name` in its own body is an estimator users can choose: it
    declares `label` and `table_rank` beside it, and `estimators()` lists it; a subclass
    that inherits its name (a test double, say) is not listed.
    """

    name: ClassVar[str]  # the spec name chronoenv accepts, e.g. "fremen"
    label: ClassVar[str]  # the name tables and figures show, e.g. "FreMEn"
    table_rank: ClassVar[int]  # where tables and figures list the model: ascending
    takes_positions: ClassVar[bool] = False  # False: X is the time column alone
    _fitted_attributes: ClassVar[tuple[str, ...]] = ()
    # The dtype of each fitted array that is not float64 (e.g. integer counts).
    _fitted_dtypes: ClassVar[dict[str, np.dtype]] = {}
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {}

    value_type_: str
    n_positions_: int
    n_features_in_: int

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _REGISTRY[cls.__name__] = cls
        if "name" in vars(cls):
            _declare_estimator(cls)

    def __sklearn_tags__(self) -> Tags:
        tags = super().__sklearn_tags__()
        # A time-only model takes a vector of times (or one column of them).
        tags.input_tags.one_d_array = not self.takes_positions
        # Column 0 is read as a time on circles of days and weeks: generic regression data,
        # whose features are not times, is not what these models are for.
        tags.regressor_tags.poor_score = True
        tags.non_deterministic = getattr(self, "random_state", 0) is None
        return tags

    @available_if(_fitted_binary)
    def predict_proba(self, X: Any) -> np.ndarray:
        """[P(state = 0), P(state = 1)] per sample, shape (n, 2); binary data only."""
        p = self.predict(X)
        return np.column_stack([1.0 - p, p])

    @available_if(_fitted_binary)
    def decision_function(self, X: Any) -> np.ndarray:
        """P(state = 1) per sample, shape (n,): the score ROC curves rank by (binary only)."""
        return self.predict(X)

    def _validate_fit_data(
        self, X: Any, y: Any, *, reset: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Checked (times, positions, values) of a training set, after the parameters.

        `reset=False` (a later `partial_fit`) requires X's columns to match the first call.
        """
        self._validate_params()
        times, positions, values = validate_Xy(self, X, y, reset=reset)
        if not self.takes_positions:
            check_time_only(positions, type(self).__name__)
        return times, positions, values

    def _check_fitted_shapes(self) -> None:
        """Raise ValueError if fitted arrays disagree in shape (a loaded model is checked);
        a subclass whose arrays must agree overrides it."""

    def _work_per_time(self) -> int:
        """How many floats predicting one time touches: here every element of the fitted
        arrays; a model that reads only a few of them (a bin, its components) says so."""
        return sum(
            int(np.size(getattr(self, name)))
            for name in self._fitted_attributes
            if isinstance(getattr(self, name), np.ndarray)
        )

    def _check_predict_X(self, X: Any) -> tuple[np.ndarray, np.ndarray]:
        check_is_fitted(self)
        return validate_X(self, X, reset=False)

    def _binary_distribution(self, X: Any, grid: np.ndarray) -> np.ndarray:
        """`predict_distribution` of a model of binary states: [1 - p, p] per sample, for
        `grid` = [0, 1] only."""
        if not np.array_equal(grid, [0.0, 1.0]):
            raise ValueError(f"grid must be [0, 1] for binary states, got {grid.tolist()}")
        p = self.predict(X)
        return np.column_stack([1.0 - p, p])

    def save(self, path: str | Path) -> Path:
        """Write the fitted model to `path` (.npz): arrays plus a versioned JSON header.

        The file is written beside `path` and renamed over it once complete, so an
        interrupted save leaves any previous model at `path` intact.
        """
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
        with atomic_write(path, "wb") as f:
            np.savez(f, allow_pickle=False, **arrays)
        return path


def _declare_estimator(cls: type[TemporalModel]) -> None:
    """Add `cls` to the estimators; TypeError if its declaration is incomplete or taken."""
    for attribute, kind in (("name", str), ("label", str), ("table_rank", int)):
        if not isinstance(vars(cls).get(attribute), kind):
            raise TypeError(
                f"{cls.__qualname__} declares a name, so it must declare {attribute!r} "
                f"({kind.__name__}) in its own body too"
            )
    for other in _ESTIMATORS.values():
        if (other.__module__, other.__qualname__) == (cls.__module__, cls.__qualname__):
            continue  # the same class again: its module was imported once more
        for attribute in ("name", "label"):
            if getattr(other, attribute) == getattr(cls, attribute):
                raise TypeError(
                    f"{cls.__qualname__}'s {attribute} {getattr(cls, attribute)!r} is "
                    f"{other.__qualname__}'s"
                )
    _ESTIMATORS[cls.name] = cls


def estimators() -> tuple[type[TemporalModel], ...]:
    """Every estimator declared so far (see `TemporalModel`), by `table_rank`, then label."""
    return tuple(sorted(_ESTIMATORS.values(), key=lambda cls: (cls.table_rank, cls.label)))


def package_estimators() -> tuple[type[TemporalModel], ...]:
    """The estimators this package declares (`predictors.ESTIMATORS`), each of its modules
    imported first; not those declared elsewhere (by a user's or a test's subclass)."""
    _import_every_module()
    return tuple(cls for cls in estimators() if cls.__module__.startswith(f"{__package__}."))


@functools.cache
def _import_every_module() -> None:
    """Import each module of this package, so that each of its models is registered (once
    per process: `load` calls it for every file)."""
    for module in pkgutil.iter_modules([os.fspath(Path(__file__).parent)]):
        importlib.import_module(f"{__package__}.{module.name}")


def load(path: str | Path) -> TemporalModel:
    """Read a model written by `TemporalModel.save`.

    Nothing in the file is executed (no pickle). A damaged, edited, truncated or foreign
    file raises `ModelFileError` (a ValueError) naming the path and the reason, as does a
    FIFO or device in its place (checked on the opened file, before any read); a missing
    one, or a folder, FileNotFoundError.
    """
    _import_every_module()  # the file may hold a model whose module is not imported yet
    path = Path(path)
    try:
        if path.is_dir():
            raise FileNotFoundError
        opened = open_regular(path, "rb")
    except FileNotFoundError:
        raise FileNotFoundError(f"no saved model at {path}") from None
    except UnsafeFileError as err:  # a FIFO would hang the read, /dev/zero never end it
        raise ModelFileError(path, str(err).removeprefix(f"{path} ")) from None
    with opened as f:
        if os.fstat(f.fileno()).st_size > MAX_CONTENT_BYTES:
            raise ModelFileError(path, f"it is larger than the {_MIB} MiB a saved predictor may be")
        arrays = _read_arrays(path, f)
    header = _read_header(path, arrays.pop(_HEADER_KEY, None))
    return _restore(path, header, arrays)


def clip_binary(p: np.ndarray, value_type: str, bounds: tuple[float, float]) -> np.ndarray:
    """Clip to `bounds` for binary states, to >= 0 for counts, nothing for continuous."""
    if value_type == "binary":
        return np.clip(p, *bounds)
    if value_type == "count":
        return np.maximum(p, 0.0)
    return p


_MIB = MAX_CONTENT_BYTES // 2**20
# What a damaged zip or .npy member can raise while being parsed (NotImplementedError: an
# unknown compression method; RecursionError: a deeply nested .npy header; RuntimeError:
# zipfile's refusal of an encrypted member).
_PARSE_ERRORS = (
    zipfile.BadZipFile,
    zlib.error,
    EOFError,
    OSError,
    ValueError,
    TypeError,
    KeyError,
    IndexError,
    OverflowError,
    SyntaxError,
    RecursionError,
    NotImplementedError,
    MemoryError,
    RuntimeError,
)


def read_npz(file: IO[bytes] | str | Path, max_bytes: int) -> dict[str, np.ndarray]:
    """The arrays of an .npz archive, read without pickle; ValueError with the reason when
    it is not one: a damaged zip or member, an encrypted or oversized member (the unpacked
    total is capped at `max_bytes` before anything is inflated), a duplicate name.

    Shared by every reader of saved arrays (models, forecast caches), which check the
    arrays' dtypes and shapes for what they hold.
    """
    try:
        with zipfile.ZipFile(file) as archive:
            members = archive.infolist()
            for member in members:
                problem = zip_member_problem(member)
                if problem:
                    raise _Refused(problem)
            unpacked = sum(member.file_size for member in members)
            if unpacked > max_bytes:
                raise _Refused(
                    f"its content would unpack to {unpacked} bytes, above the "
                    f"{max_bytes // 2**20} MiB allowed"
                )
            return {
                member.filename.removesuffix(".npy"): _read_member(archive, member)
                for member in _unique(members)
            }
    except _Refused:
        raise
    except _PARSE_ERRORS as err:
        raise ValueError(f"{type(err).__name__}: {err}") from err


class _Refused(ValueError):
    """An archive `read_npz` refuses for a reason of its own (not a parse error)."""


def zip_member_problem(member: zipfile.ZipInfo) -> str | None:
    """Why the zip member `member` may not be read (encrypted), or None."""
    if member.flag_bits & 0x1:  # bit 0 of the general purpose flags: encrypted
        return f"its member {member.filename!r} is encrypted"
    return None


def _unique(members: list[zipfile.ZipInfo]) -> list[zipfile.ZipInfo]:
    """`members`, each an .npy of its own name; ValueError for anything else."""
    seen: set[str] = set()
    for member in members:
        key = member.filename.removesuffix(".npy")
        if key == member.filename or key in seen:
            raise _Refused(f"unexpected member {member.filename!r}")
        seen.add(key)
    return members


def _read_member(archive: zipfile.ZipFile, member: zipfile.ZipInfo) -> np.ndarray:
    # Unpacking stops at the declared size (capped by the caller), whatever the data holds;
    # data longer than declared, or altered, fails its CRC check.
    with archive.open(member) as stream:
        raw = stream.read(member.file_size)
    return np.lib.format.read_array(io.BytesIO(raw), allow_pickle=False)


def _read_arrays(path: Path, file: IO[bytes]) -> dict[str, np.ndarray]:
    """The arrays of a saved model (`read_npz`), as ModelFileError naming `path`."""
    try:
        return read_npz(file, MAX_CONTENT_BYTES)
    except ValueError as err:
        raise ModelFileError(path, str(err)) from err


def _read_header(path: Path, raw: np.ndarray | None) -> dict[str, Any]:
    if raw is None:
        raise ModelFileError(path, "it has no header")
    try:
        # ValueError: besides bad JSON, an integer of more digits than Python converts.
        header = json.loads(raw.tobytes().decode(), parse_int=_header_integer)
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        raise ModelFileError(path, f"its header is corrupt: {type(err).__name__}: {err}") from err
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ModelFileError(path, f"its header does not declare the format {FORMAT!r}")
    if header.get("version") != FORMAT_VERSION:
        raise ModelFileError(
            path,
            f"it was saved in format version {header.get('version')!r}; this chronoenv reads "
            f"version {FORMAT_VERSION}",
        )
    for key in ("class", "params", "scalars"):
        if key not in header:
            raise ModelFileError(path, f"its header lacks {key!r}")
    for key in ("params", "scalars"):
        if not isinstance(header[key], dict):
            raise ModelFileError(path, f"its header's {key!r} is not a mapping")
    return header


def _header_integer(text: str) -> int:
    """A JSON integer of a header; ValueError beyond int64 (checked before converting)."""
    if len(text.lstrip("-")) > 19 or abs(value := int(text)) > _MAX_HEADER_INTEGER:
        raise ValueError(f"the integer {text[:20]}... is beyond int64")
    return value


def _restore(path: Path, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> TemporalModel:
    """The model the header and arrays describe, checked by predicting with it."""
    name = header["class"]
    cls = _REGISTRY.get(name) if isinstance(name, str) else None
    if cls is None:
        raise ModelFileError(path, f"it holds an unknown model class {name!r}")
    unknown = set(header["params"]) - set(cls._get_param_names())
    if unknown:
        raise ModelFileError(path, f"{name} has no parameters {sorted(unknown)}")
    model = cls(**header["params"])
    try:
        model._validate_params()
    except InvalidParameterError as err:
        raise ModelFileError(path, str(err)) from err
    stored = {**header["scalars"], **arrays}
    missing = set(cls._fitted_attributes) - set(stored)
    if missing:
        raise ModelFileError(path, f"it lacks the fitted attributes {sorted(missing)}")
    for key in cls._fitted_attributes:
        setattr(model, key, _stored_value(path, key, stored[key], cls._fitted_dtypes))
    if model.value_type_ not in _FITTED_VALUE_TYPES:
        raise ModelFileError(path, f"value_type_ is {model.value_type_!r}")
    n_positions = model.n_positions_
    most = _MAX_POSITIONS if cls.takes_positions else 0
    if not isinstance(n_positions, int) or not 0 <= n_positions <= most:
        raise ModelFileError(path, f"n_positions_ is {n_positions!r}, not in [0, {most}]")
    model.n_features_in_ = 1 + n_positions
    try:
        model._check_fitted_shapes()
    except ValueError as err:
        raise ModelFileError(path, str(err)) from err
    work = model._work_per_time()
    if work > MAX_WORK_PER_TIME:
        raise ModelFileError(
            path,
            f"predicting one time would take {work} floats (its components x bins), above "
            f"the {MAX_WORK_PER_TIME} a predictor may need",
        )
    _check_predicts(path, model)
    return model


def _stored_value(path: Path, key: str, value: object, dtypes: dict[str, np.dtype]) -> object:
    """`value` as the fitted attribute `key`: an array of its declared dtype (`dtypes`,
    else float64; finite if floating), or a JSON scalar (finite if a float)."""
    if isinstance(value, np.ndarray):
        dtype = dtypes.get(key, _DEFAULT_DTYPE)
        if value.dtype.kind != dtype.kind:
            raise ModelFileError(path, f"{key} holds {value.dtype} values, not {dtype}")
        value = value.astype(dtype, copy=False)
        if dtype.kind in "fc" and not np.isfinite(value).all():
            raise ModelFileError(path, f"{key} holds non-finite values")
        return value
    if isinstance(value, float) and not np.isfinite(value):
        raise ModelFileError(path, f"{key} holds {value!r}")
    if value is None or isinstance(value, str | int | float):
        return value
    raise ModelFileError(path, f"{key} holds {type(value).__name__} {value!r:.80}")


def _check_predicts(path: Path, model: TemporalModel) -> None:
    """Predict at `_PROBE_TIMES` (at position 0): an edited model that fails is refused."""
    probe = np.zeros((_PROBE_TIMES.shape[0], model.n_features_in_))
    probe[:, 0] = _PROBE_TIMES
    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p = np.asarray(model.predict(probe))
    # An edited model can fail inside predict in any way: each is a damaged file.
    except Exception as err:
        raise ModelFileError(path, f"it cannot predict: {type(err).__name__}: {err}") from err
    if p.shape != _PROBE_TIMES.shape or not np.isfinite(p).all():
        raise ModelFileError(path, "its predictions are not finite numbers, one per time")


def _jsonable(params: dict[str, Any]) -> dict[str, Any]:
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
