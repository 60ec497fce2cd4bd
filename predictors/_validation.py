"""Input checks shared by every model: clear errors that name the argument, never NaN."""

from __future__ import annotations

import datetime
import warnings
from typing import Any

import numpy as np
from scipy import sparse
from sklearn.exceptions import DataConversionWarning
from sklearn.utils._param_validation import StrOptions
from sklearn.utils.validation import validate_data

VALUE_TYPES = ("auto", "binary", "continuous", "count")
# The `_parameter_constraints` entry of a `value_type` parameter.
VALUE_TYPE_OPTIONS = [StrOptions(set(VALUE_TYPES))]

# Beyond 2**53 s a float64 no longer resolves whole seconds (and the day bins overflow int64).
MAX_ABS_TIME = 2.0**53
# Squares of larger values (training errors, variances) overflow float64 once summed.
MAX_ABS_VALUE = 1e150

# A period spans at least this many float64 steps of the times it is evaluated at, so that
# its phase is resolved to 1/16 of a cycle.
MIN_STEPS_PER_PERIOD = 16

_MINIMA = {"ensure_min_samples": 1, "ensure_min_features": 1}
_EPOCH = np.datetime64(0, "s")
_SECOND = np.timedelta64(1, "s")


def check_array_1d(values: Any, name: str) -> np.ndarray:
    """A finite float64 vector; raise ValueError naming `name` otherwise."""
    arr = real_array(values, name)
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr[:, 0]
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got an array of shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} is empty")
    _check_finite(arr, name)
    return arr


def validate_X(estimator: Any, X: Any, *, reset: bool) -> tuple[np.ndarray, np.ndarray]:
    """Split X into (times, positions) through scikit-learn's `validate_data`.

    X may be of shape (n,) (times only) or (n, 1 + d): column 0 the time in unix seconds
    (or numpy datetime64 of any unit, converted), then d position columns. `reset` sets
    `estimator.n_features_in_` (fit), otherwise X must match it (predict). Sparse, complex
    and non-numeric input is refused; so are non-finite values, naming their index.
    """
    arr = as_unix_seconds(_as_2d(X))
    if not reset and not sparse.issparse(arr):
        if arr.dtype.kind == "f":  # NaN is the first thing to report
            _check_finite(arr, "X")
        _check_n_features(estimator, arr, X)
    checked = validate_data(
        estimator, arr, reset=reset, dtype=np.float64, ensure_all_finite=False, **_MINIMA
    )
    return _split_times(checked)


def validate_Xy(
    estimator: Any, X: Any, y: Any, *, reset: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, positions, values) of a training set, checked as by `validate_X`; y must be
    a finite vector (an (n, 1) column is read as one, with a DataConversionWarning)."""
    if y is None:
        raise ValueError(
            f"{type(estimator).__name__} requires y to be passed, but the target y is None"
        )
    arr = as_unix_seconds(_as_2d(X))
    values = real_array(y, "y")
    if values.ndim == 2 and values.shape[1] == 1:
        warnings.warn(
            "A column-vector y was passed when a 1d array was expected; it is read as a "
            "vector of shape (n,)",
            DataConversionWarning,
            stacklevel=3,
        )
        values = values[:, 0]
    if values.ndim != 1:
        raise ValueError(f"y must be 1-D, got an array of shape {values.shape}")
    if not sparse.issparse(arr):
        _check_lengths(np.shape(arr)[0], values.shape[0])
    _check_finite(values, "y")
    _check_magnitude(values, "y")
    checked, values = validate_data(
        estimator,
        arr,
        values,
        reset=reset,
        dtype=np.float64,
        ensure_all_finite=False,
        y_numeric=True,
        **_MINIMA,
    )
    times, positions = _split_times(checked)
    return times, positions, np.asarray(values, dtype=np.float64)


def as_unix_seconds(X: Any) -> Any:
    """X with datetime64 times (any unit) as float unix seconds, text as numbers (a
    ValueError naming X when it is not); other input unchanged.

    Python datetime objects are refused rather than guessed at: a naive one has no time
    zone and an aware one may not be UTC.
    """
    if sparse.issparse(X):
        return X
    arr = np.asarray(X)
    if arr.dtype.kind == "M":
        if arr.ndim == 2 and arr.shape[1] != 1:
            raise TypeError(
                f"X is a datetime64 array with {arr.shape[1]} columns: only the time can be a "
                "datetime; pass times (column 0) and positions as numbers, times in unix seconds"
            )
        missing = np.isnat(arr)
        if missing.any():
            index = int(np.argwhere(missing)[0][0])
            raise ValueError(f"X holds a missing time (NaT) at index {index}")
        return _seconds(arr)
    if arr.dtype.kind == "m":
        raise TypeError(
            "X holds timedelta64 values; column 0 must be a time: unix seconds or datetime64"
        )
    if arr.dtype.kind in "US":
        try:
            return arr.astype(np.float64)
        except ValueError as err:
            raise ValueError(
                f"X must hold numbers, times in unix seconds (or numpy datetime64): {err}; "
                "convert dates in text with np.asarray(dates, dtype='datetime64[s]')"
            ) from err
    if arr.dtype.kind == "O" and any(isinstance(v, datetime.date) for v in arr.flat):
        raise TypeError(
            "X holds Python datetime objects; pass numpy datetime64 times (UTC) or unix "
            "seconds (time zones are not guessed)"
        )
    return arr


def check_time_only(positions: np.ndarray, model: str) -> None:
    if positions.shape[1]:
        raise ValueError(
            f"{model} models time only, but X has {positions.shape[1]} position column(s); "
            "fit one model per place (or use a hypertime model, which is spatial)"
        )


def check_periods(periods: Any, name: str = "periods") -> np.ndarray:
    arr = check_array_1d(periods, name)
    if np.any(arr <= 0):
        bad = arr[arr <= 0][0]
        raise ValueError(f"{name} must be positive (seconds), got {bad!r}")
    return arr


def check_periods_resolved(periods: np.ndarray, times: np.ndarray, name: str = "periods") -> None:
    """ValueError naming `name` when a period is below the time resolution of `times`:
    shorter than MIN_STEPS_PER_PERIOD float64 steps at the largest |time|, where its phase
    2 pi t / T is no longer resolved (a period of 5e-324 s gives NaN, not a model)."""
    shortest = MIN_STEPS_PER_PERIOD * float(np.spacing(np.abs(times).max()))
    too_short = periods < shortest
    if too_short.any():
        raise ValueError(
            f"{name} holds {float(periods[too_short][0])!r} s, below the time resolution of the "
            f"training times: a period must be at least {shortest:.3g} s there"
        )


def resolve_value_type(value_type: str, values: np.ndarray) -> str:
    """'binary', 'continuous' or 'count' for training values; 'auto' infers it.

    `value_type` is one of VALUE_TYPES (the estimators' parameter constraints check it).
    """
    is_binary = bool(np.all((values == 0) | (values == 1)))
    if value_type == "auto":
        return "binary" if is_binary else "continuous"
    if value_type == "binary" and not is_binary:
        raise ValueError("value_type='binary' but y holds values other than 0 and 1")
    if value_type == "count" and np.any(values < 0):
        raise ValueError("value_type='count' but y holds negative values")
    return value_type


def _as_2d(X: Any) -> Any:
    """A 1-D X (times only) as one column; X of another rank refused."""
    if sparse.issparse(X):
        return X
    try:
        arr = np.asarray(X)
    except ValueError as err:  # ragged nested sequences
        raise ValueError(f"X is not a rectangular array: {err}") from err
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(
            f"X must have shape (n,) or (n, 1 + d) with column 0 the time, got shape {arr.shape}"
        )
    if arr.shape[0] == 0:
        raise ValueError(
            f"X is empty: 0 sample(s) (shape={arr.shape}) while a minimum of 1 is required"
        )
    if arr.shape[1] == 0:
        raise ValueError(
            f"X has 0 feature(s) (shape={arr.shape}) while a minimum of 1 is required: "
            "column 0 must be the time in unix seconds"
        )
    return arr


def real_array(values: Any, name: str) -> np.ndarray:
    """float64 from a real array; complex, text and object input refused naming `name`.

    datetime64 values become unix seconds and timedelta64 values seconds (NaT: NaN).
    """
    arr = np.asarray(values)
    if arr.dtype.kind in "Mm":
        return _seconds(arr)
    if arr.dtype.kind == "c":
        raise ValueError(f"{name} holds complex numbers; Complex data not supported")
    try:
        return arr.astype(np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must hold numbers: {err}") from err


def _seconds(arr: np.ndarray) -> np.ndarray:
    """Unix seconds of datetime64, seconds of timedelta64, of any unit."""
    return (arr - _EPOCH) / _SECOND if arr.dtype.kind == "M" else arr / _SECOND


def _split_times(arr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    _check_finite(arr, "X")
    times, positions = arr[:, 0], arr[:, 1:]
    too_far = np.abs(times) > MAX_ABS_TIME
    if too_far.any():
        index = int(np.argmax(too_far))
        raise ValueError(
            f"X's time (column 0) at index {index} is {float(times[index])!r} s; times must lie "
            f"within +-2**53 s of 1970, where float64 still resolves whole seconds"
        )
    _check_magnitude(positions, "X's positions")
    return times, positions


def _check_n_features(estimator: Any, arr: np.ndarray, X: Any) -> None:
    """ValueError unless `arr`, the 2-D form of `X`, has the fitted number of columns."""
    expected = getattr(estimator, "n_features_in_", None)
    if expected is None or arr.shape[1] == expected:
        return
    message = (
        f"X has {arr.shape[1]} features, but {type(estimator).__name__} is expecting "
        f"{expected} features as input: the time, then {expected - 1} position column(s)"
    )
    if np.ndim(X) == 1:  # only on failure: a second conversion of a list X
        message += f"; a 1-D X holds times only. Reshape your data to shape (n, {expected})"
    raise ValueError(message)


def _check_lengths(n_X: int, n_y: int) -> None:
    if n_X != n_y:
        raise ValueError(f"X and y have different lengths: X has {n_X} samples, y has {n_y}")


def _check_magnitude(arr: np.ndarray, name: str) -> None:
    if arr.size and np.abs(arr).max() > MAX_ABS_VALUE:
        raise ValueError(
            f"{name} holds {float(arr.flat[np.argmax(np.abs(arr))])!r}; values must lie within "
            f"+-{MAX_ABS_VALUE:g} so that their squares stay finite"
        )


def _check_finite(arr: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        index = np.argwhere(bad)[0]
        where = index[0] if arr.ndim == 1 else tuple(int(i) for i in index)
        value = arr[tuple(index)]
        shown = "NaN" if np.isnan(value) else str(value)  # the spelling sklearn's checks expect
        raise ValueError(f"{name} holds a non-finite value ({shown}) at index {where}")
