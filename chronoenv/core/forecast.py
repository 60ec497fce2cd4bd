"""Forecasts: what an agent believes about a world, as element x time-bin tables.

`build_forecast` fits one clone of a predictor per element and quantity on the world's learn
part and predicts at the centres of a `TimeGrid`'s bins. Envs and planners read the tables
in O(1) per (element, time).

Rules per element (edge or node):
- no learn-part samples: a prior. Success: the pooled learn-part success rate of all edges
  (1 when no edge has any). Duration: the edge's length / the world's nominal speed, else
  the pooled median learn-part duration. People: the pooled learn-part mean of all nodes
  (0 when there is none).
- fewer than `min_samples` samples: the element's learn-part mean (a temporal model of a
  handful of samples is noise, and some models cannot fit so few).
- otherwise the model. Predictions are clipped to what the quantity can be: success to
  [0, 1], durations and people to the range of the element's learn-part values (people from 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sklearn
from sklearn.base import clone

from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import World, check_indices
from chronoenv.utils.checks import is_integer, positive_int

STATIC = "static"
ORACLE = "oracle"
# Fewest samples an element needs for a temporal model; fewer take their mean.
MIN_SAMPLES = 10


@dataclass(frozen=True)
class Forecast:
    """Predicted tables over `grid`: per edge `success` probability and attempt `duration`
    (seconds), shape (n_edges, grid.count); per node `people`, (n_nodes, grid.count) or
    None for a world without a people process. `model` names what produced them.
    """

    grid: TimeGrid
    success: np.ndarray
    duration: np.ndarray
    people: np.ndarray | None
    model: str

    def __post_init__(self):
        bins = self.grid.count
        for name in ("success", "duration", "people"):
            table = getattr(self, name)
            if table is None and name == "people":
                continue
            table = np.asarray(table, dtype=np.float64)
            if table.ndim != 2 or table.shape[1] != bins:
                raise ValueError(f"{name} must have shape (elements, {bins}), got {table.shape}")
            if not np.isfinite(table).all():
                raise ValueError(f"{name} holds a non-finite value")
            object.__setattr__(self, name, table)
        if self.success.shape != self.duration.shape:
            raise ValueError(
                f"success {self.success.shape} and duration {self.duration.shape} differ"
            )

    def edge_at(self, e: int, t: float, clip: bool = False) -> tuple[float, float]:
        """(success probability, duration) of edge index e at time t."""
        _check_index(e, self.success.shape[0], "e")
        b = self.grid.index(t, clip=clip)
        return float(self.success[e, b]), float(self.duration[e, b])

    def edges_at(self, edges, times, clip: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised `edge_at` over broadcast arrays of edge indices and times."""
        e, b = np.broadcast_arrays(
            check_indices(edges, self.success.shape[0], "edges"),
            self.grid.index(np.asarray(times, dtype=np.float64), clip),
        )
        return self.success[e, b], self.duration[e, b]

    def people_at(self, n: int, t: float, clip: bool = False) -> float:
        """Predicted people at node index n at time t."""
        people = self._people()
        _check_index(n, people.shape[0], "n")
        return float(people[n, self.grid.index(t, clip=clip)])

    def people_at_nodes(self, nodes, times, clip: bool = False) -> np.ndarray:
        """Vectorised `people_at` over broadcast arrays of node indices and times."""
        people = self._people()
        n, b = np.broadcast_arrays(
            check_indices(nodes, people.shape[0], "nodes"),
            self.grid.index(np.asarray(times, dtype=np.float64), clip),
        )
        return people[n, b]

    def _people(self) -> np.ndarray:
        if self.people is None:
            raise ValueError(f"forecast {self.model!r} has no people table")
        return self.people


def build_forecast(world: World, model, grid: TimeGrid, min_samples: int = MIN_SAMPLES) -> Forecast:
    """Forecast tables of `world` over `grid` from `model`.

    `model`: an unfitted scikit-learn-style predictor (fit(X, y), predict(X), X's column 0
    the unix time), cloned per element and quantity and fitted on the learn part; None or
    "static" for the static forecast (per-element learn-part means); "oracle" for the truth
    (`World.expected_traversal` and `World.people`) averaged over each bin's act-part
    minutes (the world's clock), for envs that show the oracle and for oracle planners.
    """
    if not isinstance(grid, TimeGrid):
        raise ValueError(f"grid must be a TimeGrid, got {type(grid).__name__}")
    positive_int(min_samples, "min_samples")
    if isinstance(model, str) and model == ORACLE:
        return _oracle(world, grid)
    if model is None or (isinstance(model, str) and model == STATIC):
        fit, name = None, STATIC
    elif isinstance(model, str) or not (hasattr(model, "fit") and hasattr(model, "predict")):
        raise ValueError(
            f"model must be a predictor with fit/predict, None, {STATIC!r} or {ORACLE!r}; "
            f"got {model!r}"
        )
    else:
        with sklearn.config_context(print_changed_only=False):
            name = " ".join(repr(model).split())  # sklearn wraps long reprs
        fit = model
    edge_samples = [world.edge_samples(e) for e in range(len(world.edges))]
    success_prior = _pooled(np.mean, [s for _, _, s in edge_samples], 1.0)
    duration_prior_median = _pooled(np.median, [d for _, d, _ in edge_samples], None)
    success = np.empty((len(world.edges), grid.count))
    duration = np.empty_like(success)
    for e, (times, durations, succeeded) in enumerate(edge_samples):
        success[e] = _predict(fit, times, succeeded, grid, success_prior, min_samples, (0, 1))
        prior = duration_prior(
            world.length(e), world.nominal_speed, duration_prior_median, repr(world.edges[e])
        )
        bounds = (durations.min(), durations.max()) if durations.size else (prior, prior)
        duration[e] = _predict(fit, times, durations, grid, prior, min_samples, bounds)
    people = None
    if world.has_people:
        node_samples = [world.people_samples(n) for n in range(len(world.nodes))]
        people_prior = _pooled(np.mean, [v for _, v in node_samples], 0.0)
        people = np.empty((len(world.nodes), grid.count))
        for n, (times, values) in enumerate(node_samples):
            bounds = (0.0, values.max() if values.size else people_prior)
            people[n] = _predict(fit, times, values, grid, people_prior, min_samples, bounds)
    return Forecast(grid, success, duration, people, name)


def _predict(model, times, values, grid, prior, min_samples, bounds) -> np.ndarray:
    return predict_element(model, times, values, grid.centres, prior, bounds, min_samples)[0]


def predict_element(
    model, times, values, at: np.ndarray, prior: float, bounds, min_samples: int = MIN_SAMPLES
):
    """One element's predictions at the times `at` by the module's rules (`prior` without
    samples, their mean with fewer than `min_samples` or no `model`, else a clone of `model`
    fitted on (times, values), clipped to `bounds`) and that fitted clone, or None."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return np.full(at.size, prior), None
    if model is None or values.size < min_samples:
        return np.full(at.size, values.mean()), None
    fitted = clone(model).fit(times[:, None], values)
    return np.clip(fitted.predict(at[:, None]), *bounds), fitted


def _pooled(statistic, arrays: list[np.ndarray], default: float | None) -> float | None:
    pooled = np.concatenate([np.asarray(a, dtype=np.float64) for a in arrays])
    return float(statistic(pooled)) if pooled.size else default


def duration_prior(length: float | None, speed: float, pooled_median: float | None, edge: str):
    """The duration of an edge without samples of its own: its `length` at `speed`, else the
    median the caller pooled over the other edges; ValueError naming `edge` without either."""
    if length is not None:
        return length / speed
    if pooled_median is None:
        raise ValueError(
            f"edge {edge} has no length and no edge a duration to pool: no duration to forecast"
        )
    return pooled_median


def _oracle(world: World, grid: TimeGrid) -> Forecast:
    """The truth averaged over the world-clock minutes of each bin inside the act part."""
    per_bin = max(1, round(grid.step / world.clock.step))
    offsets = (np.arange(per_bin) + 0.5) * (grid.step / per_bin)
    times = (grid.times[:, None] + offsets[None, :]).ravel()
    bins = np.repeat(np.arange(grid.count), per_bin)
    start, end = world.act_span
    inside = (times >= start) & (times < end)
    counts = np.bincount(bins[inside], minlength=grid.count)
    if (counts == 0).any():
        empty = int(np.flatnonzero(counts == 0)[0])
        raise ValueError(
            f"grid bin {empty} [{grid.times[empty]}, {grid.times[empty] + grid.step}) lies "
            f"outside the act part [{start}, {end}) of world {world.name!r}: no truth to average"
        )
    times, bins = times[inside], bins[inside]

    def bin_means(values: np.ndarray) -> np.ndarray:
        sums = np.stack([np.bincount(bins, row, minlength=grid.count) for row in values])
        return sums / counts

    edges = np.arange(len(world.edges))[:, None]
    p_success, duration = world.expected_traversal(edges, times[None, :])
    people = None
    if world.has_people:
        people = bin_means(world.people(np.arange(len(world.nodes))[:, None], times[None, :]))
    return Forecast(grid, bin_means(p_success), bin_means(duration), people, ORACLE)


def _check_index(i, count: int, name: str) -> None:
    if not is_integer(i) or not 0 <= i < count:
        raise ValueError(f"{name} must be an index in 0..{count - 1}, got {i!r}")
