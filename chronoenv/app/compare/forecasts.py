"""What each row of a comparison believes, built once per process, and how wrong it is.

A task reads one part of a forecast: navigation and scheduling the edge tables (success
probability, attempt duration), the info terminal and person search the people table. A
model is therefore fitted only on the part its task reads, through a *view* of the world
that keeps that process alone (`part_view`); `chronoenv.core.forecast.build_forecast` does the
fitting. Views, forecasts and truth tables are cached on their world object
(`chronoenv.data.worlds.derived`), and worlds are cached per process by spec
(`chronoenv.data.worlds.resolve_world`), so nothing is rebuilt per episode or per trial.

Prediction error is measured against the truth averaged over the same bins (the "oracle"
forecast of `build_forecast` on the model's grid), over the bins whose centre lies in the
task's time window (the hours the episodes run in) and over the whole act part:
- edges: `success_mse` (the primary error), `success_binary_error` (thresholded at 0.5) and
  `duration_rmse` (seconds);
- people: `people_mse` (primary), `people_binary_error` (someone there or not, at 0.5).
Beside these uniform averages, `used_error` measures the primary error where the task
looked (`used_cells`: the cells of the attempts the episodes made, or of the places over the
episodes' spans, weighted by visits): "success_mse_used" and "people_mse_used".
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from chronoenv.app.compare.specs import WorldSpec, canonical_json
from chronoenv.core.forecast import ORACLE, Forecast, build_forecast
from chronoenv.core.models import local_predictor
from chronoenv.core.processes import NominalTraversal
from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import World
from chronoenv.data.worlds import derived, resolve_world
from chronoenv.tasks.definition import EpisodeResult

PARTS = ("edges", "people")
PRIMARY_ERROR = {"edges": "success_mse", "people": "people_mse"}

__all__ = [
    "PARTS",
    "PRIMARY_ERROR",
    "act_grid",
    "make_estimator",
    "model_forecast",
    "part_truth",
    "part_view",
    "prediction_error",
    "world_of",
]


def world_of(spec: WorldSpec) -> World:
    """The world a spec names (cached per process)."""
    return resolve_world(spec.name, spec.data_dir, spec.world_options)


def act_grid(world: World, step: float) -> TimeGrid:
    """Bins of `step` seconds covering the act part: the grid of every model forecast."""
    return TimeGrid.covering(*world.act_span, step)


def part_view(world: World, part: str) -> World:
    """`world` with only the process `part` reads: "edges" (traversal and doors, no people)
    or "people" (people, and edges that always succeed in length / nominal speed)."""
    _check_part(part)
    if part == "edges" and world.people_table is None:
        return world

    def build() -> World:
        graph = world.graph
        if part == "edges":
            traversal, people, doors = world.traversal, None, world.doors
        else:
            if world.people_table is None:
                raise ValueError(f"world {world.name!r} has no people process")
            # Placeholder lengths and durations: a people forecast's edge tables are never
            # read (an edge of unknown length gets one second's worth).
            graph = world.graph.copy()
            for _, _, data in graph.edges(data=True):
                if data.get("length") is None:
                    data["length"] = world.nominal_speed
            seconds = [length / world.nominal_speed for _, _, length in graph.edges(data="length")]
            traversal, people, doors = NominalTraversal(seconds), world.people_table, None
        return World(
            graph,
            world.span,
            world.split_time,
            traversal,
            people=people,
            doors=doors,
            name=f"{world.name} [{part}]",
            nominal_speed=world.nominal_speed,
            timezone=world.timezone,
            resolution=world.clock.step,
        )

    return derived(world, ("compare view", part), build)


def make_estimator(model: Mapping, timezone: str):
    """The unfitted estimator of a model spec (None for "static", "oracle" for "oracle") in
    a world of time zone `timezone` (`local_predictor`).

    An estimator whose `random_state` is None gets 0, so that a trial is reproducible.
    """
    estimator = local_predictor(dict(model), timezone)
    if estimator is None or isinstance(estimator, str):
        return estimator
    if "random_state" in estimator.get_params() and estimator.random_state is None:
        estimator.set_params(random_state=0)
    return estimator


def model_forecast(world: World, part: str, model: Mapping, step: float) -> Forecast:
    """The forecast of `model` (a spec; "static" gives per-element learn-part means) for
    `part` of `world` on `act_grid(world, step)`; built once per process."""
    view = part_view(world, part)
    key = ("compare forecast", canonical_json(dict(model)), float(step))
    return derived(
        view,
        key,
        lambda: build_forecast(view, make_estimator(model, view.timezone), act_grid(view, step)),
    )


def part_truth(world: World, part: str, grid: TimeGrid) -> Forecast:
    """The truth of `part` averaged over the bins of `grid` (the oracle forecast); cached."""
    view = part_view(world, part)
    return derived(view, ("compare truth", grid), lambda: build_forecast(view, ORACLE, grid))


def prediction_error(
    world: World,
    part: str,
    forecast: Forecast,
    in_window: Callable[[np.ndarray], np.ndarray],
) -> dict[str, float]:
    """The errors of `forecast` (for `part`) against the truth on its grid: each metric of the
    module doc over the task window's bins, and with suffix "_all" over every bin.

    `in_window(times)` marks the times inside the task's window; a window without a bin of
    the grid raises ValueError.
    """
    grid = forecast.grid
    truth = part_truth(world, part, grid)
    window = np.asarray(in_window(grid.centres), dtype=bool)
    if not window.any():
        raise ValueError("the task's time window holds no bin of the forecast grid")
    if part == "edges":
        pairs = {"success": (forecast.success, truth.success)}
        durations = (forecast.duration, truth.duration)
    else:
        if forecast.people is None or truth.people is None:
            raise ValueError(
                f"part 'people' needs people tables; {forecast.model!r} or the truth has none"
            )
        pairs = {"people": (forecast.people, truth.people)}
        durations = None
    errors: dict[str, float] = {}
    for suffix, bins in (("", window), ("_all", slice(None))):
        for name, (predicted, actual) in pairs.items():
            p, a = predicted[:, bins], actual[:, bins]
            errors[f"{name}_mse{suffix}"] = float(np.mean((p - a) ** 2))
            errors[f"{name}_binary_error{suffix}"] = float(np.mean((p > 0.5) != (a > 0.5)))
        if durations is not None:
            d, a = durations[0][:, bins], durations[1][:, bins]
            errors[f"duration_rmse{suffix}"] = float(np.sqrt(np.mean((d - a) ** 2)))
    return errors


def used_cells(
    part: str, grid: TimeGrid, n_rows: int, results: Sequence[EpisodeResult]
) -> np.ndarray:
    """How often the episodes looked at each (row, bin) cell of `grid`, (n_rows, grid.count):
    for edges, one count per attempt at the edge and the bin of its start; for people, one
    count per episode at every node and every bin its span touches (a place task weighs
    every place at every moment)."""
    _check_part(part)
    counts = np.zeros((n_rows, grid.count))
    if part == "edges":
        attempts = [attempt[:2] for result in results for attempt in result.attempts]
        if attempts:
            edges, starts = np.array(attempts).T
            np.add.at(counts, (edges.astype(np.int64), grid.index(starts, clip=True)), 1)
        return counts
    for result in results:
        if result.span is not None:
            first, last = (grid.index(t, clip=True) for t in result.span)
            counts[:, first : last + 1] += 1
    return counts


def used_error(world: World, part: str, forecast: Forecast, counts: np.ndarray) -> dict[str, float]:
    """The primary error of `forecast` where the task looked: the mean of the squared error
    against the truth over the cells of `counts`, each weighted by its count (the "_used"
    metric; no entry when `counts` is all 0)."""
    total = counts.sum()
    if total == 0:
        return {}
    truth = part_truth(world, part, forecast.grid)
    name = "success" if part == "edges" else "people"
    predicted = forecast.success if part == "edges" else forecast.people
    actual = truth.success if part == "edges" else truth.people
    if predicted is None or actual is None:
        raise ValueError(f"forecast {forecast.model!r} has no {name} table")
    squared = (predicted - actual) ** 2
    return {f"{name}_mse_used": float((squared * counts).sum() / total)}


def _check_part(part: str) -> None:
    if part not in PARTS:
        raise ValueError(f"part must be one of {PARTS}, got {part!r}")
