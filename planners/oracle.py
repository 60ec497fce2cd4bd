"""The oracle: the best a robot that knew the act-part truth could plan.

The truth table is `build_forecast(world, "oracle", grid)`: the world's expected traversal
(success probability, mean duration; `World.expected_traversal`) and people, on the world's
clock (one-minute bins by default) over the act part. A `TimeDependentPlanner` on that table
is a search over the time-expanded graph (node, time) with free waits, with exact continuous
arrival times: it finds the earliest expected arrival over every route and every waiting
plan, so no planner's route, followed on the truth (`TimeDependentPlanner.retime`), arrives
earlier.
"""

from __future__ import annotations

from chronoenv.core.forecast import ORACLE, Forecast, build_forecast
from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import World
from planners.edge_costs import RetryCost
from planners.td_dijkstra import TimeDependentPlanner


def truth_grid(world: World, step: float | None = None) -> TimeGrid:
    """Whole bins of `step` seconds (default: the world's clock step) over the act part."""
    step = world.clock.step if step is None else float(step)
    start, end = world.act_span
    if not 0 < step <= end - start:
        raise ValueError(f"step must be in (0, {end - start}] seconds (the act part), got {step}")
    return TimeGrid(start, step, int((end - start) // step))


def truth_forecast(world: World, step: float | None = None) -> Forecast:
    """The act-part truth of `world` as a Forecast on `truth_grid(world, step)`."""
    return build_forecast(world, ORACLE, truth_grid(world, step))


def oracle_planner(
    world: World, step: float | None = None, cost: RetryCost | None = None
) -> TimeDependentPlanner:
    """A planner on the truth: the lower bound of every planner's expected travel time."""
    return TimeDependentPlanner(world, truth_forecast(world, step), cost, name=ORACLE)
