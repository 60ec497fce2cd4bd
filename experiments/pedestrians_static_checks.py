"""Checks of the pedestrians' static part outside the scenario: a smooth static part
against a constant per cell, on day 2 and on splits of day 1 alone.

    python experiments/pedestrians_static_checks.py [DATA]

DATA is the datasets root (default $CHRONOENV_DATA, else ../shared/datasets beside the
checkout). For each split (learn window -> scored
window) and k = 1..5, the sum over the scenario's 9 grids of the MSE over every cell of:
HyT-EM_k; HyT-EM+static_k (the scenario's two-part intensity); and HyT-EM_k plus a constant
per cell (the detections the Poisson test flagged, each cell's own share spread evenly over
the learn window). The splits: day 1 -> day 2 (the scenario), the first 80 % of day 1 ->
the rest (the held-out protocol's validation block), and each half of day 1 -> the other.
"""

from __future__ import annotations

import sys

import numpy as np
from tqdm import tqdm

from chronoenv.app.reproduce.grid import HYT_EM_COMPONENTS
from chronoenv.app.reproduce.pedestrian_scenarios import (
    CELL_SIZES,
    GRIDS,
    NAME,
    TIME_STEPS,
    CountGrid,
    count_grid,
    hypertime_counts,
    hypertime_model,
    recording_windows,
    space_cells,
    two_part_counts,
    validation_windows,
)
from chronoenv.app.reproduce.static_detections import fit_two_part, static_excess
from chronoenv.data import Detections, data_dir, load_pedestrians
from chronoenv.utils.markdown import markdown_table


def splits(d: Detections) -> dict[str, tuple[tuple[float, float], tuple[float, float]]]:
    learn, act = recording_windows(d)
    step = max(TIME_STEPS)
    middle = learn[0] + step * round((learn[1] - learn[0]) / (2 * step))
    return {
        "day 1 -> day 2": (learn, act),
        "day 1's first 80 % -> the rest": validation_windows(learn),
        "first half -> second half": ((learn[0], middle), (middle, learn[1])),
        "second half -> first half": ((middle, learn[1]), (learn[0], middle)),
    }


def cell_constant(
    d: Detections, learn: tuple[float, float], share: np.ndarray, grid: CountGrid
) -> np.ndarray:
    """Per cell of `grid`, the flagged detections of `learn` per time cell: each detection
    weighted by the flagged share of its (20 cm, 30 min) block, `share`."""
    coarse, step = max(CELL_SIZES), max(TIME_STEPS)
    inside = (d.times >= learn[0]) & (d.times < learn[1])
    times, positions = d.times[inside], d.positions[inside]

    block = space_cells(d, positions, coarse)
    weights = share[((times - learn[0]) // step).astype(np.int64), block]
    fine = space_cells(d, positions, grid.cell)
    n_times = round((learn[1] - learn[0]) / grid.step)
    return np.bincount(fine, weights=weights, minlength=grid.centres.shape[0]) / n_times


def check(d: Detections, learn, scored, k: int) -> tuple[float, float, float]:
    coarse = count_grid(d, learn, max(CELL_SIZES), max(TIME_STEPS))
    X = coarse.samples()
    model = hypertime_model(k).fit(X, coarse.counts.ravel())
    dynamic, static = fit_two_part(model, X, coarse.counts.ravel())
    excess = static_excess(coarse.counts, model.predict_grid(coarse.times, coarse.centres))
    share = np.divide(excess, coarse.counts, out=np.zeros_like(excess), where=coarse.counts > 0)
    sums = np.zeros(3)
    for cell, step in GRIDS:
        test = count_grid(d, scored, cell, step)
        alone = hypertime_counts(model, coarse.volume, test)
        for i, predicted in enumerate(
            [
                alone,
                two_part_counts(dynamic, static, coarse.volume, test),
                alone + cell_constant(d, learn, share, test),
            ]
        ):
            sums[i] += np.mean((predicted - test.counts) ** 2)
    return float(sums[0]), float(sums[1]), float(sums[2])


def main(argv: list[str]) -> int:
    if len(argv) > 1:
        sys.exit("usage: python experiments/pedestrians_static_checks.py [DATA]")
    try:
        d = load_pedestrians(data_dir(argv[0] if argv else None) / NAME)
    except (OSError, ValueError) as err:  # DataNotFoundError included
        sys.exit(f"pedestrians_static_checks.py: {err}")
    rows = []
    jobs = [(name, w, k) for name, w in splits(d).items() for k in HYT_EM_COMPONENTS]
    for name, (learn, scored), k in tqdm(jobs, desc="checks"):
        alone, two_part, constant = check(d, learn, scored, k)
        rows.append([name, str(k), f"{alone:.4f}", f"{two_part:.4f}", f"{constant:.4f}"])
    header = ["split", "k", "HyT-EM_k", "HyT-EM+static_k", "HyT-EM_k + constant per cell"]
    print(markdown_table(header, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
