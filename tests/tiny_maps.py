"""A hand-made three-node map shared by the world, forecast and env tests."""

import networkx as nx
import numpy as np

from chronoenv.core.processes import GriddedTraversal
from chronoenv.core.timegrid import DAY, MONDAY_ORIGIN, TimeGrid
from chronoenv.core.world import World

SPLIT = MONDAY_ORIGIN + DAY  # `tiny_map_world`: learn part Monday, act part Tuesday
MAP_SECONDS = {("A", "B"): 30.0, ("B", "A"): 30.0, ("B", "C"): 40.0}
BLOCKED_MINUTES = 60  # A -> B fails in the first hour of the act part


def tiny_graph() -> nx.DiGraph:
    """A (0, 0) <-> B (3, 0) -> C (3, 4), with lengths in metres."""
    graph = nx.DiGraph()
    for name, pos in (("A", (0, 0)), ("B", (3, 0)), ("C", (3, 4))):
        graph.add_node(name, pos=pos)
    graph.add_edge("A", "B", length=3.0)
    graph.add_edge("B", "A", length=3.0)
    graph.add_edge("B", "C", length=4.0)
    return graph


def tiny_map_world() -> World:
    """`tiny_graph` over two days of one-minute cells, no recorded attempts: every attempt
    takes exactly MAP_SECONDS and succeeds, except A -> B, which always fails in the act
    part's first BLOCKED_MINUTES."""
    graph = tiny_graph()
    clock = TimeGrid(MONDAY_ORIGIN, 60.0, 2 * 1440)
    edges = list(graph.edges)
    success = np.ones((len(edges), clock.count))
    success[edges.index(("A", "B")), 1440 : 1440 + BLOCKED_MINUTES] = 0.0
    duration = np.array([[MAP_SECONDS[e]] * clock.count for e in edges])
    no_attempts = (np.empty(0, np.int64), np.empty(0), np.empty(0), np.empty(0, bool))
    traversal = GriddedTraversal(clock, success, duration, no_attempts, duration_noise=0.0)
    return World(graph, (clock.start, clock.end), SPLIT, traversal, name="tiny map")
