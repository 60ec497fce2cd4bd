"""A world's map drawn with matplotlib (Agg canvas, no pyplot) into an RGB array.

Edges are coloured by a value in [0, 1] each (a success probability: red 0, green 1), such
as the forecast's or the truth's at the current time; nodes can be shaded by a value each
(people); the robot is a blue ring, the goal a gold star. Directed edges of a pair are drawn
side by side, offset to the right of their direction.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from chronoenv.core.world import World

EDGE_OFFSET = 0.015  # sideways offset of a directed edge, as a fraction of the map's size
NODE_MARGIN = 0.03  # gap between an edge's end and its node, same unit
NO_VALUE_COLOUR = (0.6, 0.6, 0.6, 1.0)
NODE_COLOURS = colormaps["Blues"]  # node shading by value (people)
EDGE_COLOURS = "RdYlGn"  # edges by success probability, red 0 to green 1


class MapRenderer:
    """Draws one world's map again and again into (height, width, 3) uint8 arrays.

    The figure is built once; `draw` only updates colours, markers and the title.
    """

    def __init__(self, world: World, width: int = 480, height: int = 360, dpi: int = 80):
        if not (isinstance(width, int) and isinstance(height, int) and width > 0 and height > 0):
            raise ValueError(f"width and height must be positive pixels, got {width}x{height}")
        self.world = world
        self.figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        axes = self.figure.add_axes((0.02, 0.02, 0.96, 0.88))
        axes.set_axis_off()
        self._positions = np.array([world.graph.nodes[n]["pos"] for n in world.nodes], float)
        self._edges = LineCollection(
            self._edge_segments(), cmap=EDGE_COLOURS, norm=Normalize(0.0, 1.0), linewidths=3
        )
        axes.add_collection(self._edges)
        x, y = self._positions.T
        self._nodes = axes.scatter(x, y, s=90, c="white", edgecolors="black", zorder=3)
        (self._robot,) = axes.plot([], [], "o", ms=16, mfc="none", mec="tab:blue", mew=3, zorder=4)
        (self._goal,) = axes.plot([], [], "*", ms=18, color="gold", mec="black", zorder=5)
        for (px, py), name in zip(self._positions, world.nodes, strict=True):
            axes.annotate(
                str(name),
                (px, py),
                xytext=(0, 8),
                textcoords="offset points",
                ha="center",
                fontsize=6,
                zorder=6,
            )
        axes.set_aspect("equal", adjustable="datalim")
        axes.autoscale_view()
        axes.margins(0.08)
        self._title = self.figure.text(0.5, 0.97, "", ha="center", va="top", fontsize=8)

    def _edge_segments(self) -> list[np.ndarray]:
        index = self.world.node_index
        ends = np.array([[index[u], index[v]] for u, v in self.world.edges])
        start, end = self._positions[ends[:, 0]], self._positions[ends[:, 1]]
        size = float(np.ptp(self._positions, axis=0).max()) or 1.0
        direction = end - start
        length = np.linalg.norm(direction, axis=1, keepdims=True)
        unit = np.divide(direction, length, out=np.zeros_like(direction), where=length > 0)
        right = np.column_stack([unit[:, 1], -unit[:, 0]])
        shift = right * EDGE_OFFSET * size
        trim = unit * NODE_MARGIN * size
        return list(np.stack([start + shift + trim, end + shift - trim], axis=1))

    def draw(
        self,
        edge_values=None,
        node_values=None,
        robot: int | None = None,
        goal: int | None = None,
        title: str = "",
    ) -> np.ndarray:
        """The map as an (height, width, 3) uint8 array.

        `edge_values`: one value in [0, 1] per edge (world order) or None (grey);
        `node_values`: one value >= 0 per node, shaded relative to the largest, or None;
        `robot`, `goal`: node indices to mark, or None.
        """
        n_edges, n_nodes = len(self.world.edges), len(self.world.nodes)
        if edge_values is None:
            self._edges.set_array(None)
            self._edges.set_color(NO_VALUE_COLOUR)
        else:
            values = _checked(edge_values, n_edges, "edge_values")
            self._edges.set_array(np.clip(values, 0.0, 1.0))
        if node_values is None:
            self._nodes.set_facecolor("white")
        else:
            values = _checked(node_values, n_nodes, "node_values")
            top = values.max()
            shade = values / top if top > 0 else np.zeros(n_nodes)
            rgba = NODE_COLOURS(0.15 + 0.85 * shade)
            # matplotlib's stubs omit the (n, 4) RGBA array set_facecolor documents and accepts
            self._nodes.set_facecolor(rgba)  # type: ignore[arg-type]
        for marker, node, name in ((self._robot, robot, "robot"), (self._goal, goal, "goal")):
            if node is None:
                marker.set_data([], [])
            elif isinstance(node, int | np.integer) and 0 <= node < n_nodes:
                marker.set_data([self._positions[node, 0]], [self._positions[node, 1]])
            else:
                raise ValueError(f"{name} must be a node index in 0..{n_nodes - 1}, got {node!r}")
        self._title.set_text(title)
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        self.figure.clear()


def render_map(world: World, **scene) -> np.ndarray:
    """One picture of `world`'s map: `MapRenderer(world).draw(**scene)`."""
    renderer = MapRenderer(world)
    try:
        return renderer.draw(**scene)
    finally:
        renderer.close()


def _checked(values, count: int, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (count,):
        raise ValueError(f"{name} must have shape ({count},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} holds a non-finite value")
    return arr
