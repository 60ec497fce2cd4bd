"""Person search: the order in which a robot visits places to find someone.

The model: at the start time t0 the person is at one of the `places` and stays there during
the search; the robot finds them on arriving there. With q_v the probability that the person
is at v (the forecast's people at t0, normalised over the places: the person is drawn from
the predicted occupants; uniform when nobody is predicted) and T_k the arrival time at the
k-th visited place, the expected time to find is sum_k q_(v_k) (T_k - t0).

`SearchPolicy` builds the order greedily: from where the robot is, it goes next to the
unvisited place with the highest q_v / (travel time there), travel times from its planner
(time-dependent, waits included). With the static forecast and planner it is the order of a
robot without a temporal model; with the truth (`oracle_search_policy`) the person's place is
certain and the robot goes straight there: no order finds them sooner. Orders are compared
on the truth by `retime_search` (each hop the truth's fastest) and `SearchPlan.time_to_find`.

The task is meant for worlds of one person (presence 0/1 at one place at a time, as in the
activity recordings). On a world of counts, q_v weighs places by their predicted occupants,
and the time to find is the arrival at the first visited place where anyone is.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from chronoenv.core.forecast import Forecast
from chronoenv.core.world import World
from planners.oracle import oracle_planner, truth_forecast
from planners.placement import people_table
from planners.static import static_forecast, static_planner
from planners.td_dijkstra import TimeDependentPlanner


def presence_distribution(forecast: Forecast, places: Sequence[int], t: float) -> np.ndarray:
    """q over `places` at time t: predicted people normalised to sum 1 (uniform if all 0)."""
    people = np.maximum(people_table(forecast)[places, forecast.grid.index(t, clip=True)], 0.0)
    total = people.sum()
    return people / total if total > 0 else np.full(len(places), 1.0 / len(places))


def expected_time_to_find(arrivals, probabilities, start_time: float) -> float:
    """sum_k q_k (T_k - t0) over visits in order, q_k the probability of the k-th place."""
    arrivals = np.asarray(arrivals, dtype=np.float64)
    probabilities = np.asarray(probabilities, dtype=np.float64)
    if arrivals.shape != probabilities.shape:
        raise ValueError(
            f"arrivals {arrivals.shape} and probabilities {probabilities.shape} must match"
        )
    return float(probabilities @ (arrivals - start_time))


@dataclass(frozen=True)
class SearchPlan:
    """Visit `places` (node indices) in order from `start` at `start_time`, arriving at
    `arrivals` (planned by the planner that built or retimed the plan).
    """

    start: int
    start_time: float
    places: tuple[int, ...]
    arrivals: tuple[float, ...]

    def expected_time_to_find(self, forecast: Forecast) -> float:
        """The expected time to find under `forecast`'s presence at the start time."""
        q = presence_distribution(forecast, list(self.places), self.start_time)
        return expected_time_to_find(self.arrivals, q, self.start_time)

    def time_to_find(self, truth: Forecast) -> float:
        """Seconds until the first visited place where `truth` has someone at the start time
        (inf if nobody is at any place).
        """
        people = people_table(truth)[list(self.places), truth.grid.index(self.start_time)]
        found = np.flatnonzero(people > 0)
        return self.arrivals[found[0]] - self.start_time if found.size else float("inf")


class SearchPolicy:
    """Greedy presence-per-travel-time order (see the module doc).

    Parameters
    ----------
    planner : TimeDependentPlanner
        The travel times the policy believes.
    forecast : Forecast
        The people forecast the policy believes (a people table is required).
    """

    def __init__(self, planner: TimeDependentPlanner, forecast: Forecast, name: str | None = None):
        people_table(forecast)
        self.planner = planner
        self.forecast = forecast
        self.name = forecast.model if name is None else name

    def plan(self, start: Hashable, start_time: float, places: Sequence[Hashable]) -> SearchPlan:
        """The visiting order of `places` from `start` at `start_time`."""
        index_of = self.planner.arrays.index_of_node
        s = index_of(start)
        remaining = list(dict.fromkeys(index_of(p) for p in places))
        if not remaining:
            raise ValueError("places is empty: there is nowhere to search")
        weight = presence_distribution(self.forecast, remaining, start_time)
        order, arrivals = [], []
        node, t = s, float(start_time)
        while remaining:
            arrival = self.planner.arrival_times(node, t)[remaining]
            if not np.isfinite(arrival).all():
                lost = remaining[int(np.flatnonzero(~np.isfinite(arrival))[0])]
                raise ValueError(f"place {self.planner.arrays.nodes[lost]!r} is not reachable")
            travel = arrival - t
            ratio = np.where(travel > 0, weight / np.where(travel > 0, travel, 1.0), np.inf)
            best = int(np.lexsort((travel, -ratio))[0])
            node, t = remaining.pop(best), float(arrival[best])
            weight = np.delete(weight, best)
            order.append(node)
            arrivals.append(t)
        return SearchPlan(s, float(start_time), tuple(order), tuple(arrivals))


def retime_search(plan: SearchPlan, planner: TimeDependentPlanner) -> SearchPlan:
    """`plan`'s order with arrivals from `planner` (each hop its fastest route)."""
    arrivals, node, t = [], plan.start, plan.start_time
    for place in plan.places:
        t = t + planner.travel_time(node, place, t)
        arrivals.append(t)
        node = place
    return SearchPlan(plan.start, plan.start_time, plan.places, tuple(arrivals))


def static_search_policy(world: World) -> SearchPolicy:
    """Learn-part mean people and static travel times: a robot without a temporal model."""
    return SearchPolicy(static_planner(world), static_forecast(world))


def oracle_search_policy(world: World) -> SearchPolicy:
    """The truth's travel times and whether anyone is at each place: first to the nearest
    place where someone is.
    """
    truth = truth_forecast(world)
    someone = replace(truth, people=(people_table(truth) > 0).astype(np.float64))
    return SearchPolicy(oracle_planner(world), someone, name="oracle")
