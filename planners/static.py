"""The static planner: what a robot without a temporal model does.

Every edge costs its learn-part mean attempt duration over its learn-part success rate (the
expected time with retries, `planners.edge_costs`), the same at every time: Dijkstra on those
weights. Edges without learn-part attempts take the priors of `chronoenv.core.forecast`.
"""

from __future__ import annotations

from chronoenv.core.forecast import STATIC, Forecast, build_forecast
from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import World
from planners.edge_costs import RetryCost
from planners.td_dijkstra import TimeDependentPlanner


def static_forecast(world: World) -> Forecast:
    """Learn-part means per edge and node, one bin over the world's span."""
    start, end = world.span
    return build_forecast(world, None, TimeGrid(start, end - start, 1))


def static_planner(world: World, cost: RetryCost | None = None) -> TimeDependentPlanner:
    """A planner on `static_forecast(world)`: the same costs at every time."""
    return TimeDependentPlanner(world, static_forecast(world), cost, name=STATIC)
