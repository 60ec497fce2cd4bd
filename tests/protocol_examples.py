"""Hand-made scores of the protocol, shared by the tests of the protocol and of its files."""

from __future__ import annotations

import math

from predictors.evaluation import Score


def score(model, parameter, file, error, binary=0.0):
    return Score(model=model, parameter=parameter, file=file, mse=error, binary_error=binary)


def t_cdf_2_dof(t: float) -> float:
    """The CDF of Student's t with 2 degrees of freedom (closed form)."""
    return 0.5 + t / (2 * math.sqrt(2 + t * t))


SCORES = [
    score("FreMEn", 1, "w0", 0.30, 0.2),
    score("FreMEn", 1, "w1", 0.30, 0.2),
    score("FreMEn", 2, "w0", 0.10, 0.4),
    score("FreMEn", 2, "w1", 0.20, 0.4),  # sum 0.30: best by MSE
    score("FreMEn", 3, "w0", 0.20, 0.1),
    score("FreMEn", 3, "w1", 0.10, 0.1),  # sum 0.30 too: the tie goes to order 2
    score("Mean", None, "w0", 0.50, 0.5),
    score("Mean", None, "w1", 0.40, 0.5),
    score("Hist", 4, "w1", 0.35, 0.3),  # files in another order: w1 first
    score("Hist", 4, "w0", 0.25, 0.3),
]
