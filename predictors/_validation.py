"""Input checks shared by every model: clear errors that name the argument, never NaN."""

from __future__ import annotations

import numpy as np

VALUE_TYPES = ("auto", "binary", "continuous", "count")


def check_array_1d(values, name: str) -> np.ndarray:
    """A finite float64 vector; raise ValueError naming `name` otherwise."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr[:, 0]
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got an array of shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} is empty")
    _check_finite(arr, name)
    return arr


def check_X(X, n_positions: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Split X into (times, positions); times are column 0 in unix seconds.

    X may be of shape (n,) (times only) or (n, 1 + d). `positions` has shape (n, d).
    When `n_positions` is given, d must equal it.
    """
    arr = np.asarray(X, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(
            f"X must have shape (n,) or (n, 1 + d) with column 0 the time, got shape {arr.shape}"
        )
    if arr.shape[0] == 0:
        raise ValueError("X is empty: no samples")
    if arr.shape[1] == 0:
        raise ValueError("X has no columns: column 0 must be the time in unix seconds")
    _check_finite(arr, "X")
    times, positions = arr[:, 0], arr[:, 1:]
    if n_positions is not None and positions.shape[1] != n_positions:
        raise ValueError(
            f"X has {positions.shape[1]} position column(s) but the model was fitted with "
            f"{n_positions}"
        )
    return times, positions


def check_Xy(X, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, positions, values) from a training set, checked for shape and finiteness."""
    times, positions = check_X(X)
    values = check_array_1d(y, "y")
    if values.shape[0] != times.shape[0]:
        raise ValueError(
            f"X and y have different lengths: X has {times.shape[0]} samples, y has "
            f"{values.shape[0]}"
        )
    return times, positions, values


def check_time_only(positions: np.ndarray, model: str) -> None:
    if positions.shape[1]:
        raise ValueError(
            f"{model} models time only, but X has {positions.shape[1]} position column(s); "
            "fit one model per place (or use a hypertime model, which is spatial)"
        )


def check_periods(periods, name: str = "periods") -> np.ndarray:
    arr = check_array_1d(periods, name)
    if np.any(arr <= 0):
        bad = arr[arr <= 0][0]
        raise ValueError(f"{name} must be positive (seconds), got {bad!r}")
    return arr


def resolve_value_type(value_type: str, values: np.ndarray) -> str:
    """'binary', 'continuous' or 'count' for training values; 'auto' infers it."""
    if value_type not in VALUE_TYPES:
        raise ValueError(f"value_type must be one of {VALUE_TYPES}, got {value_type!r}")
    is_binary = bool(np.all((values == 0) | (values == 1)))
    if value_type == "auto":
        return "binary" if is_binary else "continuous"
    if value_type == "binary" and not is_binary:
        raise ValueError("value_type='binary' but y holds values other than 0 and 1")
    if value_type == "count" and np.any(values < 0):
        raise ValueError("value_type='count' but y holds negative values")
    return value_type


def _check_finite(arr: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        index = np.argwhere(bad)[0]
        where = index[0] if arr.ndim == 1 else tuple(int(i) for i in index)
        raise ValueError(f"{name} holds a non-finite value ({arr[tuple(index)]}) at index {where}")
