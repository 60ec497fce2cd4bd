"""Planners that act on forecasts: time-dependent routes with waits and retries, the oracle on
the truth, the static baseline, info-terminal placement, person search, a day scheduler, and
agent adapters that run any of them inside the chronoenv envs."""

from planners.agents import (
    NavigationAgent,
    PlaceAgent,
    RouteFollower,
    SearchAgent,
    ShiftAgent,
    TerminalAgent,
    current_node,
)
from planners.belief import EdgeBelief
from planners.edge_costs import (
    RetryCost,
    expected_retry_time,
    retry_time_cvar,
    retry_time_quantile,
)
from planners.graph_arrays import GraphArrays
from planners.oracle import oracle_planner, truth_forecast, truth_grid
from planners.placement import (
    GreedyPlacement,
    PlacementPolicy,
    RandomPlacement,
    RoulettePlacement,
    ShiftPlanner,
    oracle_placement,
    slot_means,
    static_best_placement,
    travel_matrix,
)
from planners.schedule import (
    Schedule,
    TimedTask,
    exact_schedule,
    heuristic_schedule,
    schedule_day,
)
from planners.search_order import (
    SearchPlan,
    SearchPolicy,
    oracle_search_policy,
    retime_search,
    static_search_policy,
)
from planners.static import static_forecast, static_planner
from planners.td_dijkstra import Leg, Route, TimeDependentPlanner

__all__ = [
    "EdgeBelief",
    "GraphArrays",
    "GreedyPlacement",
    "Leg",
    "NavigationAgent",
    "PlaceAgent",
    "PlacementPolicy",
    "RandomPlacement",
    "RetryCost",
    "RoulettePlacement",
    "Route",
    "RouteFollower",
    "Schedule",
    "SearchAgent",
    "SearchPlan",
    "SearchPolicy",
    "ShiftAgent",
    "ShiftPlanner",
    "TerminalAgent",
    "TimeDependentPlanner",
    "TimedTask",
    "current_node",
    "exact_schedule",
    "expected_retry_time",
    "heuristic_schedule",
    "oracle_placement",
    "oracle_planner",
    "oracle_search_policy",
    "retime_search",
    "retry_time_cvar",
    "retry_time_quantile",
    "schedule_day",
    "slot_means",
    "static_best_placement",
    "static_forecast",
    "static_planner",
    "static_search_policy",
    "travel_matrix",
    "truth_forecast",
    "truth_grid",
]
