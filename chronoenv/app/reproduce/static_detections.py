"""Static detections of a people counter: counts a Poisson intensity cannot explain.

A lidar's people detector reports a thing that stands still (an object taken for a person,
or a person waiting) about once a second for as long as it stays, all in one spot. People
walking through a 20 cm cell leave one or two detections there; on the pedestrian recording
44 % (day 1) and 55 % (day 2) of the detections fall in (20 cm, 1 min) cells holding ten or
more. Such blocks carry most of the squared error of every model, and no smooth intensity
over space x hypertime can place them.

The treatment here is a two-part intensity: a count in a grid cell is the sum of a dynamic
part (HyT-EM over space x daily hypertime) and a static part that does not depend on time
(a mixture over space alone). A cell's count is split by a Poisson test against the dynamic
model fitted to all counts: where the upper tail P(N >= count) under the fitted rate is
below `ALPHA` / (number of cells), a Bonferroni bound so that a Poisson count alone is
flagged with probability at most ALPHA over the whole grid, the excess count - rate is
static, the rest dynamic. Each part is then fitted to its own counts, so a burst of
detections at the end of the training day can no longer pull a Gaussian of the dynamic
part to that time and place, and the static part spreads the bursts' detections evenly over
the day (their expectation when their timing is unknown). The test flags whatever the
dynamic mixture cannot explain: besides the bursts, the busiest cells of the corridors,
which are narrower than k Gaussians can follow; the static part holds those too, as a
time-constant map.

A constant per cell (each cell's own flagged excess spread over the day) does not carry
over to another day: the bursts' cells of one day are mostly not those of the next. The
static part is therefore smooth over space, a mixture fitted like the dynamic one.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import poisson
from sklearn.base import clone

from predictors import HyperTimeEM

ALPHA = 0.05


def static_excess(counts: np.ndarray, rates: np.ndarray, alpha: float = ALPHA) -> np.ndarray:
    """The static part of `counts`: count - rate where the Poisson law of `rates` makes the
    count implausible (upper tail below alpha / counts.size), 0 elsewhere.

    Parameters
    ----------
    counts : ndarray
        Non-negative counts, one per grid cell (any shape).
    rates : ndarray
        The expected count of each cell under the dynamic model, same shape.
    alpha : float
        The probability, over the whole grid, of flagging a count drawn from `rates`.

    Returns
    -------
    ndarray
        The excess of each flagged cell over its rate, 0 in the others; same shape.
    """
    counts = np.asarray(counts, dtype=np.float64)
    rates = np.asarray(rates, dtype=np.float64)
    if counts.shape != rates.shape:
        raise ValueError(
            f"counts and rates must have the same shape, got {counts.shape} and {rates.shape}"
        )
    if not (np.isfinite(counts).all() and (counts >= 0).all()):
        raise ValueError("counts must be finite and non-negative")
    if not (np.isfinite(rates).all() and (rates >= 0).all()):
        raise ValueError("rates must be finite and non-negative")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must lie in (0, 1), got {alpha!r}")
    tail = poisson.sf(counts - 1, rates)  # P(N >= count)
    flagged = tail < alpha / max(counts.size, 1)
    return np.where(flagged, counts - rates, 0.0)


def fit_two_part(
    model: HyperTimeEM, X: np.ndarray, y: np.ndarray
) -> tuple[HyperTimeEM, HyperTimeEM]:
    """The two-part intensity of the counts `y` of a grid's cells at `X`, from `model`
    (an intensity HyT-EM already fitted on X, y).

    Returns
    -------
    dynamic, static : HyperTimeEM
        Copies of `model`'s settings, the dynamic one fitted on y less its static excess
        (`static_excess` against `model`'s rates), the static one (no periods: a mixture over
        space alone) on the excess. The two-part prediction is the sum of theirs.
    """
    excess = static_excess(y, model.predict(X))
    dynamic = clone(model).fit(X, y - excess)
    static = clone(model).set_params(max_periods=0, initial_periods=None).fit(X, excess)
    return dynamic, static
