"""A map as compressed-sparse-row numpy arrays: the form the compiled searches read.

Edge "slots" are the CSR positions: the outgoing edges of node u are slots
indptr[u] .. indptr[u + 1] - 1, in the graph's successor order, so the k-th slot of u is the
k-th outgoing edge of u: the env's action k at u.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from chronoenv.core.world import World
from chronoenv.utils.checks import is_integer


@dataclass(frozen=True, eq=False)
class GraphArrays:
    """CSR arrays of a directed graph.

    Attributes
    ----------
    nodes : tuple
        Node names; a node's index is its position (the graph's node order, as in `World`).
    indptr : ndarray of int64, shape (n_nodes + 1,)
        Outgoing edges of node u are the slots indptr[u] .. indptr[u + 1] - 1.
    targets : ndarray of int64, shape (n_edges,)
        The node index each slot leads to.
    sources : ndarray of int64, shape (n_edges,)
        The node index each slot leaves from.
    edge_of_slot : ndarray of int64, shape (n_edges,)
        Each slot's index in the graph's edge order (the rows of a `Forecast`).
    node_index : dict
        Node name -> index.
    """

    nodes: tuple
    indptr: np.ndarray
    targets: np.ndarray
    sources: np.ndarray
    edge_of_slot: np.ndarray
    node_index: dict = field(repr=False)

    @classmethod
    def from_graph(cls, graph: World | nx.DiGraph) -> GraphArrays:
        """The CSR arrays of a World's map or of a networkx.DiGraph."""
        if isinstance(graph, World):
            graph = graph.graph
        if not isinstance(graph, nx.DiGraph):
            raise ValueError(f"graph must be a World or a networkx.DiGraph, got {type(graph)}")
        nodes = tuple(graph.nodes)
        index = {node: i for i, node in enumerate(nodes)}
        edges = list(graph.edges)
        if not edges:
            raise ValueError("graph has no edges: there is nothing to plan over")
        ends = np.array([[index[u], index[v]] for u, v in edges], dtype=np.int64)
        # networkx lists edges grouped by source in node order already; the stable sort only
        # makes the CSR layout independent of that detail.
        order = np.argsort(ends[:, 0], kind="stable")
        counts = np.bincount(ends[:, 0], minlength=len(nodes))
        indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        return cls(nodes, indptr, ends[order, 1].copy(), ends[order, 0].copy(), order, index)

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_edges(self) -> int:
        return self.targets.shape[0]

    @property
    def out_degree(self) -> np.ndarray:
        return np.diff(self.indptr)

    def index_of_node(self, node: Hashable) -> int:
        """A node's index, given by name (or already by index)."""
        try:
            index = self.node_index.get(node)
        except TypeError:  # unhashable: not a name
            index = None
        if index is not None:
            return index
        if is_integer(node) and 0 <= node < self.n_nodes:
            return int(node)
        raise ValueError(f"unknown node {node!r}: not a node name or index of this map")
