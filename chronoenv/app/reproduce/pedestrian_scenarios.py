"""People at a corridor T-junction (Vintr et al.): predicted vs detected counts per cell.

Day 1 of `lincoln_pedestrians` is learned, day 2 tested, over the hours both days recorded
(their common time of day, rounded inwards to whole 30 minutes). Detections are counted in
cells of 5, 10 and 20 cm and 5, 10 and 30 min; a test "file" is one such grid, and its error
is the MSE between predicted and detected counts over all cells, reported as the reduction
relative to Mean. The binary_error column is the share of cells whose occupancy
(count > 0) differs from the prediction's (p > 0.5). The paper's original code scored only
the cells with detections in the test grid: that error is in mse_detected.csv (same
columns) and reported as its own table. On every cell, a few static false detections (one
cell: 2 detections on day 1, 2,660 on day 2) carry most of the squared error of every model.

- Mean, Hist_n: per cell, the training mean count per time cell (over the day, or per n-th
  of the day).
- WeekHist_0: per cell, the training mean per 5 minutes of the week. With one training day
  the test day's weekday holds no data, so WeekHist predicts each cell's mean (as Mean)
  whatever its smoothing: it is scored once, unsmoothed.
- FreMEn_m: per cell on its counts per time cell, then rescaled so that the cell's predicted
  and observed training totals agree (the reference's rule); cells never visited predict 0.
- HyT-EM_k: the intensity model (`HyperTimeEM(value_type="count")`) over
  (x, y, 10 cos, 10 sin) with the period 86400 alone, as the paper's original code used it:
  the period search would add sub-daily periods fitted on one 8-hour window, which do not
  carry over to another day (measured: for k >= 2 almost no people predicted on day 2), so
  one training day supports no period search (max_periods=1). Fitted once on the training
  counts of the coarsest grid and evaluated at every grid's cell centres, scaled by the
  ratio of cell volumes. The reference also seeded 604800; with a single training day that
  circle is known on a seventh of its length only, and day 2 falls outside it: the density
  there is ~0 (measured: predictions of ~0 everywhere), so it is not seeded here.
- HyT-EM+static_k: the two-part intensity of `chronoenv.app.reproduce.static_detections`, from
  HyT-EM_k: its dynamic part (HyT-EM_k's settings) fitted on the counts less the bursts a
  Poisson test against HyT-EM_k flags, plus a time-constant mixture of k Gaussians over
  space fitted on those bursts' excess. Scored whenever HyT-EM is.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from chronoenv.app.reproduce.grid import (
    FREMEN_ORDERS,
    HIST_BINS,
    HYT_EM_COMPONENTS,
    SEED,
    resolve_models,
)
from chronoenv.app.reproduce.scenario_report import (
    SCORES_FILE,
    VALIDATION_FILE,
    VALIDATION_FRACTION,
    ReproduceRun,
    ScenarioResult,
    summarise,
)
from chronoenv.app.reproduce.scores_csv import ScoreWriter, read_scores_csv
from chronoenv.app.reproduce.static_detections import fit_two_part
from chronoenv.data import Detections, load_pedestrians
from predictors import Hist, HyperTimeEM, Mean, WeekHist
from predictors.evaluation import Score, best_parameters
from predictors.fremen import fit_per_series, predict_per_series
from predictors.hist import BinnedMean
from predictors.spectrum import DAY

CELL_SIZES = (0.05, 0.10, 0.20)  # metres
TIME_STEPS = (300.0, 600.0, 1800.0)  # seconds
GRIDS = tuple((cell, step) for cell in CELL_SIZES for step in TIME_STEPS)
WEEK_BINS = 2016
NAME = "lincoln_pedestrians"
DETECTED = " (cells with detections)"
TWO_PART = "HyT-EM+static"


@dataclass(frozen=True)
class CountGrid:
    """Detections counted per (time cell, space cell) over one day's window."""

    times: np.ndarray  # (T,) time-cell centres
    centres: np.ndarray  # (C, 2) space-cell centres
    counts: np.ndarray  # (T, C)
    cell: float
    step: float

    @property
    def volume(self) -> float:
        return self.cell * self.cell * self.step

    def samples(self) -> np.ndarray:
        """(time, x, y) of every (time cell, space cell), in the order of counts.ravel()."""
        return np.column_stack(
            [
                np.repeat(self.times, self.centres.shape[0]),
                np.tile(self.centres, (self.times.shape[0], 1)),
            ]
        )


def space_shape(d: Detections, cell: float) -> tuple[int, int]:
    """(rows, columns) of the grid of `cell`-metre squares over the recorded area."""
    nx = math.ceil((d.x_range[1] - d.x_range[0]) / cell - 1e-9)
    ny = math.ceil((d.y_range[1] - d.y_range[0]) / cell - 1e-9)
    return ny, nx


def space_cells(d: Detections, positions: np.ndarray, cell: float) -> np.ndarray:
    """The cell of `space_shape(d, cell)` holding each position (n, 2), as a row-major index."""
    ny, nx = space_shape(d, cell)
    ix = np.minimum(((positions[:, 0] - d.x_range[0]) / cell).astype(np.int64), nx - 1)
    iy = np.minimum(((positions[:, 1] - d.y_range[0]) / cell).astype(np.int64), ny - 1)
    return iy * nx + ix


def count_grid(d: Detections, window: tuple[float, float], cell: float, step: float) -> CountGrid:
    """Counts of the detections inside [window) on a grid of `cell` metres x `step` s."""
    ny, nx = space_shape(d, cell)
    nt = round((window[1] - window[0]) / step)
    inside = (d.times >= window[0]) & (d.times < window[0] + nt * step)
    it = ((d.times[inside] - window[0]) // step).astype(np.int64)
    cells = space_cells(d, d.positions[inside], cell)
    flat = np.bincount(it * (nx * ny) + cells, minlength=nt * nx * ny)
    cx, cy = np.meshgrid(
        d.x_range[0] + cell * (np.arange(nx) + 0.5), d.y_range[0] + cell * (np.arange(ny) + 0.5)
    )
    return CountGrid(
        times=window[0] + step * (np.arange(nt) + 0.5),
        centres=np.column_stack([cx.ravel(), cy.ravel()]),
        counts=flat.reshape(nt, nx * ny).astype(np.float64),
        cell=cell,
        step=step,
    )


def recording_windows(d: Detections) -> tuple[tuple[float, float], tuple[float, float]]:
    """[start, end) of day 1 and day 2 over the time of day both recorded, in 30-min steps."""
    day = ((d.times - d.time_range[0]) // DAY).astype(np.int64)
    if not ((day == 0).any() and (day == 1).any()):
        raise ValueError("the pedestrian detections must span two days (learn day 1, test day 2)")
    of_day = d.times - d.time_range[0] - day * DAY
    start = max(of_day[day == 0].min(), of_day[day == 1].min())
    end = min(of_day[day == 0].max(), of_day[day == 1].max())
    start, end = math.ceil(start / 1800) * 1800, math.floor(end / 1800) * 1800
    origin = d.time_range[0]
    return (origin + start, origin + end), (origin + DAY + start, origin + DAY + end)


def _per_cell(model: Mean | BinnedMean, train: CountGrid, test: CountGrid) -> np.ndarray:
    """Per cell, `model` (Mean, Hist or an unsmoothed WeekHist, with value_type="count")
    fitted on the cell's training counts, at the test times.

    Each of these predicts at a time the mean of some of the training values: those of its
    bin, or all of them for a bin the training window never saw. Fitted on each unit vector
    over the training times, `model` shows which: the training times of a non-zero
    prediction. Every cell's predictions are then the sum of its counts at those times over
    their number, one product for all cells, and for integer counts exactly the model's
    own means (the sums are exact, the division is the model's).
    """
    units = np.eye(train.times.size)
    averaged = np.column_stack([model.fit(train.times, u).predict(test.times) for u in units]) > 0
    return (averaged @ train.counts) / averaged.sum(axis=1, keepdims=True)


def _fremen(train: CountGrid, test: CountGrid, order: int) -> np.ndarray:
    visited = train.counts.sum(axis=0) > 0
    out = np.zeros_like(test.counts)
    model = fit_per_series(train.times, train.counts[:, visited], order)
    fitted = np.maximum(predict_per_series(train.times, *model), 0.0)
    predicted = np.maximum(predict_per_series(test.times, *model), 0.0)
    totals = fitted.sum(axis=0)
    scale = np.divide(
        train.counts[:, visited].sum(axis=0), totals, out=np.ones_like(totals), where=totals > 0
    )
    out[:, visited] = predicted * scale
    return out


def hypertime_model(k: int) -> HyperTimeEM:
    """The scenario's unfitted HyT-EM with `k` components: counts over space x one daily
    period."""
    return HyperTimeEM(
        n_components=k, value_type="count", initial_periods=[DAY], max_periods=1, random_state=SEED
    )


def hypertime_counts(model: HyperTimeEM, volume: float, test: CountGrid) -> np.ndarray:
    """The counts per cell of `test` of an intensity HyT-EM fitted on cells of `volume`."""
    return model.predict_grid(test.times, test.centres) * (test.volume / volume)


def two_part_counts(
    dynamic: HyperTimeEM, static: HyperTimeEM, volume: float, test: CountGrid
) -> np.ndarray:
    """The two-part intensity's counts: its dynamic part plus its time-constant part."""
    return hypertime_counts(dynamic, volume, test) + hypertime_counts(static, volume, test)


def _scores(model: str, parameter, file: str, predicted, truth) -> tuple[Score, Score]:
    """The Score over all cells, and over the cells with detections (the paper's code)."""
    out = []
    for cells in (np.ones(truth.shape, dtype=bool), truth > 0):
        p, s = predicted[cells], truth[cells]
        mse = float(np.mean((p - s) ** 2)) if s.size else 0.0
        occupancy = float(np.mean((p > 0.5) != (s > 0))) if s.size else 0.0
        out.append(Score(model, parameter, file, mse, occupancy))
    return out[0], out[1]


def run_pedestrians(run: ReproduceRun) -> list[ScenarioResult]:
    """Score the models on day 2 (OUT/pedestrians/mse.csv, and mse_detected.csv over the
    cells with detections); with `protocol="held-out"` also choose each model's parameter on
    the last fifth of day 1's window, the models fitted on the rest (rows in validation.csv
    and validation_detected.csv), for either error."""
    data, models, progress, log, protocol = (
        run.data,
        run.models,
        run.progress,
        run.log,
        run.protocol,
    )
    out = run.out
    chosen = resolve_models(models)
    detections = load_pedestrians(data / NAME)
    learn, act = recording_windows(detections)
    out = out / "pedestrians"
    out.mkdir(parents=True, exist_ok=True)
    files = {f"{round(c * 100)}cm_{round(s / 60)}min": (c, s) for c, s in GRIDS}

    candidates, hyt_models, two_part, volume = _candidates(chosen, detections, learn, progress)
    path = out / SCORES_FILE
    _score_windows(path, candidates, detections, (learn, act), files, progress)
    scores = {NAME: read_scores_csv(path), NAME + DETECTED: read_scores_csv(detected_path(path))}
    result = summarise(NAME, scores[NAME], candidates, set(files), out)
    figures = []
    if "Mean" in result.best:  # the reduction is relative to Mean
        figures.append(plot_reduction(result, files, out / f"{NAME}_reduction.png"))
    if hyt_models:
        best_k = result.best["HyT-EM"]
        figures.append(
            plot_density(detections, act, hyt_models[best_k], volume, out / f"{NAME}_density.png")
        )
    if two_part:
        static = two_part[result.best[TWO_PART]][1]
        figures.append(
            plot_static(detections, (learn, act), static, volume, out / f"{NAME}_static.png")
        )
    log(f"pedestrians: learn {_hours(learn)}, test {_hours(act)}")
    results = [
        ScenarioResult(
            result.name, result.scores, result.best, result.graph, [*result.figures, *figures]
        ),
        summarise(NAME + DETECTED, scores[NAME + DETECTED], candidates, set(files), out),
    ]
    if protocol == "held-out":
        fit_part, validation = validation_windows(learn)
        held_out, _, _, _ = _candidates(chosen, detections, fit_part, progress)
        validation_path = out / VALIDATION_FILE
        _score_windows(
            validation_path, held_out, detections, (fit_part, validation), files, progress
        )
        for name, validation_scores in (
            (NAME, validation_path),
            (NAME + DETECTED, detected_path(validation_path)),
        ):
            choice = best_parameters(read_scores_csv(validation_scores))
            results.append(
                summarise(f"{name} (held-out)", scores[name], candidates, set(files), out, choice)
            )
    return results


def validation_windows(learn: tuple[float, float]) -> tuple[tuple, tuple]:
    """Day 1's window cut into its first 80 % and the rest, on whole 30 minutes."""
    step = max(TIME_STEPS)
    cut = learn[0] + step * round((1 - VALIDATION_FRACTION) * (learn[1] - learn[0]) / step)
    if not learn[0] < cut < learn[1]:
        raise ValueError(f"the training window {_hours(learn)} is too short to hold out a block")
    return (learn[0], cut), (cut, learn[1])


def _candidates(chosen, detections: Detections, learn, progress: bool):
    """(model, parameter, predict(train grid, test grid)) of every chosen model learned on
    the window `learn`, the fitted HyT-EM models and two-part intensities by k, and their
    cell volume."""
    hyt_models = {}
    two_part: dict[int, tuple[HyperTimeEM, HyperTimeEM]] = {}
    volume = 0.0
    if "HyT-EM" in chosen:
        coarse = count_grid(detections, learn, max(CELL_SIZES), max(TIME_STEPS))
        X = coarse.samples()
        for k in tqdm(HYT_EM_COMPONENTS, desc="HyT-EM fits", disable=not progress):
            hyt_models[k] = hypertime_model(k).fit(X, coarse.counts.ravel())
            two_part[k] = fit_two_part(hyt_models[k], X, coarse.counts.ravel())
        volume = coarse.volume

    baselines: list[tuple[str, Any, Mean | BinnedMean]] = []
    if "Mean" in chosen:
        baselines.append(("Mean", None, Mean(value_type="count")))
    if "Hist" in chosen:
        baselines += [("Hist", n, Hist(n, value_type="count")) for n in HIST_BINS]
    if "WeekHist" in chosen:
        baselines.append(("WeekHist", 0, WeekHist(WEEK_BINS, value_type="count")))
    candidates: list[tuple[str, Any, Callable[..., np.ndarray]]] = [
        (name, parameter, lambda tr, te, m=model: _per_cell(m, tr, te))
        for name, parameter, model in baselines
    ]
    if "FreMEn" in chosen:
        candidates += [("FreMEn", m, lambda tr, te, m=m: _fremen(tr, te, m)) for m in FREMEN_ORDERS]
    candidates += [
        ("HyT-EM", k, lambda tr, te, k=k: hypertime_counts(hyt_models[k], volume, te))
        for k in hyt_models
    ]
    candidates += [
        (
            TWO_PART,
            k,
            lambda tr, te, k=k: two_part_counts(*two_part[k], volume, te),
        )
        for k in two_part
    ]
    return candidates, hyt_models, two_part, volume


def _score_windows(path: Path, candidates, detections, windows, files, progress: bool) -> None:
    """Score every candidate not yet in `path` on every grid, learning on windows[0] and
    testing on windows[1]; the error over the cells with detections goes beside it
    (`detected_path`)."""
    done = set()
    if path.exists() and detected_path(path).exists():
        done = {(s.model, s.parameter, s.file) for s in read_scores_csv(path)}
        done &= {(s.model, s.parameter, s.file) for s in read_scores_csv(detected_path(path))}
    with ScoreWriter(path) as writer, ScoreWriter(detected_path(path)) as on_detected:
        for file, (cell, step) in tqdm(files.items(), desc="grids", disable=not progress):
            todo = [c for c in candidates if (c[0], c[1], file) not in done]
            if not todo:
                continue
            train = count_grid(detections, windows[0], cell, step)
            test = count_grid(detections, windows[1], cell, step)
            for model, parameter, predict in todo:
                every, detected = _scores(model, parameter, file, predict(train, test), test.counts)
                writer.write(every)
                on_detected.write(detected)


def detected_path(path: Path) -> Path:
    """Where the scores over the cells with detections go beside `path`."""
    return path.with_name(f"{path.stem}_detected{path.suffix}")


def plot_reduction(result: ScenarioResult, files: dict, path: Path) -> Path:
    """Error reduction relative to Mean per cell size, one panel per time step."""
    from matplotlib.figure import Figure

    mse = {(s.label, s.file): s.mse for s in result.scores}
    labels = [result.best_label(m) for m in result.best if m != "Mean"]
    figure = Figure(figsize=(4 * len(TIME_STEPS), 3.6))
    for i, step in enumerate(TIME_STEPS):
        axes = figure.add_subplot(1, len(TIME_STEPS), i + 1)
        names = [name for name, (_, s) in files.items() if s == step]
        for label in labels:
            reduction = [100 * (1 - mse[(label, f)] / mse[("Mean", f)]) for f in names]
            axes.plot([100 * files[f][0] for f in names], reduction, marker="o", label=label)
        axes.set_title(f"{step / 60:.0f}-minute cells")
        axes.set_xlabel("cell size (cm)")
        axes.set_ylabel("MSE reduction vs Mean (%)")
        axes.axhline(0, color="grey", lw=0.8)
    axes.legend(fontsize="small")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    return path


def plot_density(d: Detections, window, model: HyperTimeEM, volume: float, path: Path) -> Path:
    """Predicted people density (HyT-EM) and detections at three times of the test day."""
    from matplotlib.figure import Figure

    cell, step = 0.2, 1800.0
    test = count_grid(d, window, cell, step)
    picks = np.linspace(0, test.times.shape[0] - 1, 3).round().astype(int)
    shape = space_shape(d, cell)
    extent = (*d.x_range, *d.y_range)
    predicted = hypertime_counts(model, volume, test)
    figure = Figure(figsize=(12, 7.5))
    for j, b in enumerate(picks):
        hour = (test.times[b] % DAY) / 3600
        for row, (values, what) in enumerate(
            [(predicted[b], "predicted"), (test.counts[b], "detected")]
        ):
            axes = figure.add_subplot(2, 3, 3 * row + j + 1)
            image = axes.imshow(values.reshape(shape), origin="lower", extent=extent, cmap="magma")
            axes.set_title(f"{what}, {int(hour):02d}:{round(60 * (hour % 1)):02d} UTC")
            figure.colorbar(image, ax=axes, shrink=0.8, label="people per 20 cm cell, 30 min")
    figure.suptitle(f"People at the T-junction, test day (HyT-EM_{model.n_components})")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    return path


def plot_static(d: Detections, windows, static: HyperTimeEM, volume: float, path: Path) -> Path:
    """The two-part intensity's time-constant part beside the detections of both days."""
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    cell, step = 0.2, 1800.0
    days = [count_grid(d, window, cell, step) for window in windows]
    shape = space_shape(d, cell)
    static_counts = hypertime_counts(static, volume, days[0])
    panels = [
        (static_counts[0], "static part, per half hour"),
        *(
            (day.counts.mean(axis=0), f"{what}, per half hour")
            for day, what in zip(days, ("day 1 (learned)", "day 2 (tested)"), strict=True)
        ),
    ]
    top = max(values.max() for values, _ in panels)
    figure = Figure(figsize=(13, 4.2))
    for j, (values, what) in enumerate(panels):
        axes = figure.add_subplot(1, 3, j + 1)
        image = axes.imshow(
            np.maximum(values, 1e-3).reshape(shape),
            origin="lower",
            extent=(*d.x_range, *d.y_range),
            cmap="magma",
            norm=LogNorm(1e-3, top),
        )
        axes.set_title(what)
        axes.set_xlabel("x (m)")
        axes.set_ylabel("y (m)")
        figure.colorbar(image, ax=axes, shrink=0.8, label="detections per 20 cm cell")
    figure.suptitle(
        f"{TWO_PART}_{static.n_components}: its time-constant part holds "
        f"{static_counts.sum():,.0f} of day 1's {days[0].counts.sum():,.0f} detections\n"
        "(the counts the Poisson test flagged); the mean detections per half hour beside it"
    )
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    return path


def _hours(window: tuple[float, float]) -> str:
    start, end = ((t % DAY) / 3600 for t in window)
    return f"{start:05.2f}-{end:05.2f} h UTC"
