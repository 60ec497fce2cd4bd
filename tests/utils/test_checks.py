"""The shared scalar checks: what they accept, what they return, how they fail."""

from __future__ import annotations

import numpy as np
import pytest

from chronoenv.utils.checks import (
    finite_number,
    integer,
    is_integer,
    is_number,
    non_negative_number,
    positive_int,
    positive_number,
)


def test_integers_and_numbers_exclude_bools_and_strings():
    assert is_integer(3) and is_integer(np.int8(3)) and not is_integer(True)
    assert not is_integer(3.0) and not is_integer("3")
    assert is_number(2.5) and is_number(np.float32(2.5)) and is_number(4)
    assert not is_number(False) and not is_number("2.5") and not is_number(None)


def test_checked_values_come_back_as_python_scalars():
    assert integer(np.int64(-2), "k") == -2 and type(integer(np.int64(-2), "k")) is int
    assert positive_int(np.uint8(7), "n") == 7
    assert positive_number(np.float32(0.5), "x") == 0.5
    assert type(non_negative_number(0, "x")) is float
    assert finite_number(-1e300, "x") == -1e300


@pytest.mark.parametrize(
    ("check", "value", "message"),
    [
        (lambda v: integer(v, "k"), 1.0, "k must be an integer, got 1.0"),
        (lambda v: integer(v, "k", 2), 1, "k must be an integer >= 2, got 1"),
        (lambda v: positive_int(v, "n"), 0, "n must be a positive integer, got 0"),
        (lambda v: positive_int(v, "n"), True, "n must be a positive integer, got True"),
        (lambda v: positive_number(v, "x"), 0.0, "x must be a positive number, got 0.0"),
        (lambda v: positive_number(v, "x"), float("inf"), "x must be a positive number"),
        (lambda v: non_negative_number(v, "x"), -1e-9, "x must be a number >= 0"),
        (lambda v: non_negative_number(v, "x"), float("nan"), "x must be a number >= 0"),
        (lambda v: finite_number(v, "x"), "1", "x must be a finite number, got '1'"),
    ],
)
def test_bad_values_raise_naming_the_argument(check, value, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        check(value)
