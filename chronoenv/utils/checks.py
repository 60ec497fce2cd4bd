"""Checks of scalar arguments, shared by chronoenv and planners: each returns the value as an
int or float, or raises ValueError naming the argument (bools are not numbers here)."""

from __future__ import annotations

import math
from typing import Any, TypeGuard

import numpy as np

__all__ = [
    "finite_number",
    "integer",
    "is_integer",
    "is_number",
    "non_negative_number",
    "positive_int",
    "positive_number",
]


def is_integer(value: Any) -> TypeGuard[int | np.integer]:
    """True for a Python or numpy integer that is not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    """True for a Python or numpy integer or float that is not a bool."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


def integer(value: Any, name: str, minimum: int | None = None) -> int:
    """`value` as an int (>= `minimum` if given), else ValueError naming `name`."""
    if not is_integer(value) or (minimum is not None and value < minimum):
        if minimum is None:
            wanted = "an integer"
        elif minimum == 1:
            wanted = "a positive integer"
        else:
            wanted = f"an integer >= {minimum}"
        raise ValueError(f"{name} must be {wanted}, got {value!r}")
    return int(value)


def positive_int(value: Any, name: str) -> int:
    """`value` as an int >= 1, else ValueError naming `name`."""
    return integer(value, name, 1)


def finite_number(value: Any, name: str) -> float:
    """`value` as a finite float, else ValueError naming `name`."""
    if not (is_number(value) and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def positive_number(value: Any, name: str) -> float:
    """`value` as a finite float > 0, else ValueError naming `name`."""
    if not (is_number(value) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def non_negative_number(value: Any, name: str) -> float:
    """`value` as a finite float >= 0, else ValueError naming `name`."""
    if not (is_number(value) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a number >= 0, got {value!r}")
    return float(value)
