"""Test helpers for results that must match exactly and blocks that must not hang."""

from __future__ import annotations

import copy
import pickle
import signal
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

# Two ways a user copies an env: both must give an env that steps as the original.
COPIES = {"pickle": lambda env: pickle.loads(pickle.dumps(env)), "deepcopy": copy.deepcopy}


@contextmanager
def no_hang(seconds: int = 10) -> Iterator[None]:
    """Fail the test (instead of hanging it) if the block takes longer than `seconds`. An
    alarm signal: it stops Python code, not a compiled kernel that never returns."""

    def give_up(*_):
        raise TimeoutError(f"hung for {seconds} s")

    previous = signal.signal(signal.SIGALRM, give_up)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def assert_same_results(got: list, expected: list) -> None:
    """Step or reset results (tuples of observations, rewards, flags, infos) equal one by
    one: dicts key by key as exact arrays, everything else with ==."""
    assert len(got) == len(expected)
    for mine, theirs in zip(got, expected, strict=True):
        for part, want in zip(mine, theirs, strict=True):
            if isinstance(want, dict):
                assert part.keys() == want.keys()
                for key, value in want.items():
                    np.testing.assert_array_equal(part[key], value, err_msg=key)
            else:
                assert part == want
