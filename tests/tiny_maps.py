"""A hand-made three-node map shared by the world and forecast tests."""

import networkx as nx


def tiny_graph() -> nx.DiGraph:
    """A (0, 0) <-> B (3, 0) -> C (3, 4), with lengths in metres."""
    graph = nx.DiGraph()
    for name, pos in (("A", (0, 0)), ("B", (3, 0)), ("C", (3, 4))):
        graph.add_node(name, pos=pos)
    graph.add_edge("A", "B", length=3.0)
    graph.add_edge("B", "A", length=3.0)
    graph.add_edge("B", "C", length=4.0)
    return graph
