"""Where to put an info terminal: policies over the people forecast.

A policy chooses, for each decision time t, a node among `candidates` (default: every node)
for the slot [t, t + window); the terminal is worth the people who pass it there. Every
policy's `choose(times)` is vectorised over decision times.

- `GreedyPlacement`: the candidate with the most predicted people in the slot.
- `RoulettePlacement`: the STRANDS exploration-exploitation draw (Krajnik et al., FreMEn,
  T-RO 2017): candidate i is drawn with probability proportional to
  r H(p_i) + (1 - r) p_i, with p_i the predicted probability that someone is there and H its
  binary entropy in bits (both in [0, 1]); r = 0.5 by default.
- `RandomPlacement`: uniform over the candidates.
- `static_best_placement`: the candidate with the most people on average over the learn part.
- `oracle_placement`: greedy on the act-part truth: the most people any policy meets.
- `ShiftPlanner`: a whole shift of slots at once, travel time and cost included (dynamic
  programming): on the truth, the best sequence of places of the InfoTerminal task.

A policy is scored by `slot_means(truth_forecast(world), chosen, times, window)`: the people
it meets on the truth.

The people table of a world may hold counts or presence (0/1). For counts, the probability
that someone is at a node with a predicted mean count m is 1 - exp(-m) (Poisson); for
presence the forecast mean is that probability itself (`counts=False`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from chronoenv.core.forecast import Forecast
from chronoenv.core.world import World, check_indices
from chronoenv.utils.checks import non_negative_number, positive_int, positive_number
from planners.oracle import truth_forecast
from planners.static import static_forecast
from planners.td_dijkstra import TimeDependentPlanner


@runtime_checkable
class PlacementPolicy(Protocol):
    """A placement policy: `choose(times)` is the chosen node index per decision time (an
    int for a scalar time), as `GreedyPlacement`, `RoulettePlacement`, `RandomPlacement`."""

    def choose(self, times: ArrayLike) -> int | np.ndarray: ...


def slot_means(forecast: Forecast, nodes, times, window: float = 0.0) -> np.ndarray:
    """Mean predicted people at `nodes` over the slots [t, t + window) from `times`.

    `nodes` and `times` broadcast together (use nodes[:, None] and times[None, :] for every
    pair). Each forecast bin weighs by its overlap with the slot; `window` 0 takes the bin
    holding t. Times outside the forecast's grid take its first or last bin.
    """
    n, t = np.broadcast_arrays(
        np.asarray(nodes, dtype=np.int64), np.asarray(times, dtype=np.float64)
    )
    if not np.isfinite(t).all():
        raise ValueError("times must be finite")
    if not (np.isfinite(window) and window >= 0):
        raise ValueError(f"window must be a non-negative number of seconds, got {window!r}")
    if window == 0:
        return people_table(forecast)[n, forecast.grid.index(t, clip=True)]
    return (people_integral(forecast, n, t + window) - people_integral(forecast, n, t)) / window


def people_integral(forecast: Forecast, nodes, x) -> np.ndarray:
    """Person-seconds at `nodes` from the grid's start to times `x` (broadcast together):
    the integral of the forecast's step function, extended by its first bin before the grid
    (negative there) and its last bin after it.
    """
    people = people_table(forecast)
    grid = forecast.grid
    n, x = np.broadcast_arrays(np.asarray(nodes, dtype=np.int64), np.asarray(x, dtype=np.float64))
    cumulative = grid.step * np.concatenate(
        [np.zeros((people.shape[0], 1)), np.cumsum(people, 1)], 1
    )
    offset = np.clip(x - grid.start, 0, grid.step * grid.count)
    b = np.minimum((offset // grid.step).astype(np.int64), grid.count - 1)
    inside = cumulative[n, b] + people[n, b] * (offset - b * grid.step)
    before = people[n, 0] * np.minimum(x - grid.start, 0)
    after = people[n, -1] * np.maximum(x - grid.end, 0)
    return inside + before + after


def people_table(forecast: Forecast) -> np.ndarray:
    """The forecast's people table, or ValueError for a forecast without one."""
    if not isinstance(forecast, Forecast):
        raise ValueError(f"forecast must be a chronoenv Forecast, got {type(forecast).__name__}")
    if forecast.people is None:
        raise ValueError(f"forecast {forecast.model!r} has no people table")
    return forecast.people


def presence_probability(people: np.ndarray, counts: bool = True) -> np.ndarray:
    """P(someone is there) from predicted people: 1 - exp(-m) for counts, else m in [0, 1]."""
    people = np.asarray(people, dtype=np.float64)
    return -np.expm1(-np.maximum(people, 0.0)) if counts else np.clip(people, 0.0, 1.0)


def binary_entropy(p: np.ndarray) -> np.ndarray:
    """H(p) in bits, 0 at p = 0 and p = 1."""
    p = np.clip(np.asarray(p, dtype=np.float64), 0.0, 1.0)
    inner = (p > 0) & (p < 1)
    safe = np.where(inner, p, 0.5)
    h = -(safe * np.log2(safe) + (1 - safe) * np.log2(1 - safe))
    return np.where(inner, h, 0.0)


def _candidates(candidates: Sequence | None, n_nodes: int) -> np.ndarray:
    if candidates is None:
        return np.arange(n_nodes)
    chosen = np.asarray(list(candidates))
    if chosen.ndim != 1 or chosen.size == 0:
        raise ValueError("candidates must be a non-empty sequence of node indices")
    return check_indices(chosen, n_nodes, "candidates").astype(np.int64)


def _row(times) -> np.ndarray:
    return np.atleast_1d(np.asarray(times, dtype=np.float64))[None, :]


def _as_output(nodes: np.ndarray, times: ArrayLike) -> int | np.ndarray:
    return int(nodes[0]) if np.ndim(times) == 0 else nodes


class GreedyPlacement:
    """The candidate with the most predicted people in each slot (ties: the first).

    Parameters
    ----------
    forecast : Forecast
        Must have a people table.
    candidates : sequence of node indices, optional
    window : float
        Slot length in seconds (0: the forecast bin holding t).
    """

    def __init__(self, forecast: Forecast, candidates: Sequence | None = None, window=0.0):
        self.forecast = forecast
        self.candidates = _candidates(candidates, people_table(forecast).shape[0])
        self.window = float(window)

    def choose(self, times: ArrayLike) -> int | np.ndarray:
        """The chosen node index per time (an int for a scalar time)."""
        people = slot_means(self.forecast, self.candidates[:, None], _row(times), self.window)
        return _as_output(self.candidates[np.argmax(people, axis=0)], times)


class RoulettePlacement:
    """STRANDS roulette: draw candidates with weight r H(p) + (1 - r) p (see the module doc).

    Parameters
    ----------
    forecast : Forecast
    rng : numpy.random.Generator
        The source of the draws (one uniform per decision time).
    exploration : float
        r in [0, 1]: 0 draws by presence probability alone, 1 by uncertainty alone.
    candidates : sequence of node indices, optional
    counts : bool
        Whether the people table holds counts (True) or presence probabilities.
    window : float
        Slot length in seconds (0: the forecast bin holding t).
    """

    def __init__(
        self,
        forecast: Forecast,
        rng: np.random.Generator,
        exploration: float = 0.5,
        candidates: Sequence | None = None,
        counts: bool = True,
        window: float = 0.0,
    ):
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if not 0 <= exploration <= 1:
            raise ValueError(f"exploration must be in [0, 1], got {exploration!r}")
        self.forecast = forecast
        self.rng = rng
        self.exploration = float(exploration)
        self.candidates = _candidates(candidates, people_table(forecast).shape[0])
        self.counts = counts
        self.window = float(window)

    def weights(self, times) -> np.ndarray:
        """(len(candidates), len(times)) draw probabilities (columns sum to 1)."""
        people = slot_means(self.forecast, self.candidates[:, None], _row(times), self.window)
        p = presence_probability(people, self.counts)
        r = self.exploration
        weight = r * binary_entropy(p) + (1 - r) * p
        total = weight.sum(axis=0, keepdims=True)
        uniform = np.full_like(weight, 1.0 / weight.shape[0])
        return np.where(total > 0, weight / np.where(total > 0, total, 1.0), uniform)

    def choose(self, times: ArrayLike) -> int | np.ndarray:
        """A drawn node index per time (an int for a scalar time)."""
        cumulative = np.cumsum(self.weights(times), axis=0)
        u = self.rng.random(int(cumulative.shape[1]))
        picked = (cumulative < u[None, :] * cumulative[-1]).sum(axis=0)
        return _as_output(self.candidates[np.minimum(picked, cumulative.shape[0] - 1)], times)


class RandomPlacement:
    """A uniformly drawn candidate per decision time."""

    def __init__(self, candidates: Sequence[int], rng: np.random.Generator):
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.candidates = np.asarray(candidates, dtype=np.int64)
        if self.candidates.ndim != 1 or self.candidates.size == 0:
            raise ValueError("candidates must be a non-empty sequence of node indices")
        self.rng = rng

    def choose(self, times: ArrayLike) -> int | np.ndarray:
        n = np.atleast_1d(np.asarray(times, dtype=np.float64)).shape[0]
        return _as_output(self.candidates[self.rng.integers(0, self.candidates.size, n)], times)


class ShiftPlanner:
    """The best places for a shift of slots, travel included (dynamic programming).

    At the start of slot k (time t_k) the terminal leaves its place u for v, taking
    `travel[u, v]` seconds, and serves the people at v for the rest of the slot. The slot is
    worth (person-seconds at v over [t_k + travel, t_k + slot)) / slot minus
    `travel_cost_per_second` * travel: the InfoTerminal env's reward, with the forecast's
    people. `plan` maximises the shift's sum over every sequence of places (Viterbi over
    slots x places); on the truth it is the best a robot that knew the future could do.

    Parameters
    ----------
    forecast : Forecast
        The people believed (a people table is required).
    travel : ndarray, shape (n_nodes, n_nodes)
        Seconds from node to node (inf where there is no path), e.g. a planner's
        `travel_matrix` or the env's travel table.
    slot_seconds : float
    travel_cost_per_second : float
    """

    def __init__(
        self,
        forecast: Forecast,
        travel: np.ndarray,
        slot_seconds: float,
        travel_cost_per_second: float = 0.0,
    ):
        n = people_table(forecast).shape[0]
        travel = np.asarray(travel, dtype=np.float64)
        if travel.shape != (n, n):
            raise ValueError(f"travel must have shape ({n}, {n}), got {travel.shape}")
        if np.isnan(travel).any() or (travel < 0).any():
            raise ValueError("travel must hold non-negative seconds (inf for no path)")
        positive_number(slot_seconds, "slot_seconds")
        non_negative_number(travel_cost_per_second, "travel_cost_per_second")
        self.forecast = forecast
        self.travel = travel
        self.slot_seconds = float(slot_seconds)
        self.travel_cost = float(travel_cost_per_second)

    def slot_values(self, slot_start: float) -> np.ndarray:
        """(n_nodes, n_nodes): the slot's worth of going from u (row) to v (column);
        -inf where v cannot be reached.
        """
        slot = self.slot_seconds
        reachable = np.isfinite(self.travel)
        arrival = slot_start + np.minimum(np.where(reachable, self.travel, slot), slot)
        v = np.arange(self.travel.shape[0])[None, :]
        served = people_integral(self.forecast, v, slot_start + slot)
        served = (served - people_integral(self.forecast, v, arrival)) / slot
        value = served - self.travel_cost * np.where(reachable, self.travel, 0.0)
        return np.where(reachable, value, -np.inf)

    def plan(self, start_node: int, shift_start: float, n_slots: int) -> np.ndarray:
        """The place of each of `n_slots` slots from `shift_start`, starting at `start_node`."""
        n = self.travel.shape[0]
        positive_int(n_slots, "n_slots")
        if not 0 <= start_node < n:
            raise ValueError(f"start_node must be a node index in 0..{n - 1}, got {start_node!r}")
        best = np.full(n, -np.inf)
        best[start_node] = 0.0
        came_from = np.empty((n_slots, n), dtype=np.int64)
        for k in range(n_slots):
            total = best[:, None] + self.slot_values(shift_start + k * self.slot_seconds)
            came_from[k] = np.argmax(total, axis=0)
            best = total[came_from[k], np.arange(n)]
        places = np.empty(n_slots, dtype=np.int64)
        places[-1] = int(np.argmax(best))
        for k in range(n_slots - 1, 0, -1):
            places[k - 1] = came_from[k, places[k]]
        return places


def travel_matrix(planner: TimeDependentPlanner, t: float) -> np.ndarray:
    """(n_nodes, n_nodes) planned seconds from every node to every node leaving at t."""
    n = planner.arrays.n_nodes
    return np.stack([planner.arrival_times(u, t) for u in range(n)]) - float(t)


def static_best_placement(world: World, candidates: Sequence | None = None) -> GreedyPlacement:
    """Always the candidate with the most learn-part people on average."""
    forecast = static_forecast(world)
    return GreedyPlacement(forecast, _world_candidates(world, candidates))


def oracle_placement(
    world: World, candidates: Sequence | None = None, window: float = 0.0
) -> GreedyPlacement:
    """Greedy on the act-part truth (world-clock bins): no policy finds more people."""
    return GreedyPlacement(truth_forecast(world), _world_candidates(world, candidates), window)


def _world_candidates(world: World, candidates: Sequence | None) -> list[int] | None:
    return None if candidates is None else [world.index_of_node(c) for c in candidates]
