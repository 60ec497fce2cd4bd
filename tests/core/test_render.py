"""The map renderer: shape, colours by value, markers and input checks."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from chronoenv.core.processes import NominalTraversal
from chronoenv.core.render import MapRenderer, render_map
from chronoenv.core.timegrid import MONDAY_ORIGIN
from chronoenv.core.world import World


def line_world() -> World:
    graph = nx.DiGraph()
    for name, x in (("A", 0.0), ("B", 10.0), ("C", 20.0)):
        graph.add_node(name, pos=(x, 0.0))
    graph.add_edge("A", "B", length=10.0)
    graph.add_edge("B", "C", length=10.0)
    span = (MONDAY_ORIGIN, MONDAY_ORIGIN + 7200.0)
    return World(graph, span, MONDAY_ORIGIN + 3600.0, NominalTraversal([20.0, 20.0]))


WORLD = line_world()


def pixel_of_edge_middle(renderer: MapRenderer, edge: int, frame: np.ndarray) -> np.ndarray:
    """The frame's colour under the middle of the drawn edge (display y runs upwards)."""
    segment = renderer._edge_segments()[edge]
    x, y = renderer.figure.axes[0].transData.transform(segment.mean(axis=0))
    return frame[frame.shape[0] - round(y), round(x)].astype(int)


def test_frame_has_the_requested_size_and_type():
    frame = MapRenderer(WORLD, width=300, height=200).draw()
    assert frame.shape == (200, 300, 3) and frame.dtype == np.uint8


def test_edges_are_green_when_likely_to_succeed_and_red_when_not():
    renderer = MapRenderer(WORLD)
    frame = renderer.draw(edge_values=[1.0, 0.0])
    red, green, _ = pixel_of_edge_middle(renderer, 0, frame)
    assert green > red + 50
    red, green, _ = pixel_of_edge_middle(renderer, 1, frame)
    assert red > green + 50
    grey = pixel_of_edge_middle(renderer, 0, renderer.draw())
    assert grey.max() - grey.min() < 10 and grey.max() < 200


def test_markers_and_node_shading_change_the_picture():
    renderer = MapRenderer(WORLD)
    plain = renderer.draw()
    assert not np.array_equal(renderer.draw(robot=0, goal=2), plain)
    assert not np.array_equal(renderer.draw(node_values=[0.0, 3.0, 1.0]), plain)
    np.testing.assert_array_equal(renderer.draw(), plain)  # nothing left over between frames


@pytest.mark.parametrize(
    ("scene", "message"),
    [
        ({"edge_values": [1.0]}, "edge_values must have shape"),
        ({"edge_values": [np.nan, 1.0]}, "non-finite"),
        ({"node_values": [1.0, 2.0]}, "node_values must have shape"),
        ({"robot": 3}, "robot must be a node index"),
        ({"goal": "A"}, "goal must be a node index"),
    ],
)
def test_bad_scenes_raise(scene, message):
    with pytest.raises(ValueError, match=message):
        render_map(WORLD, **scene)


def test_bad_size_raises():
    with pytest.raises(ValueError, match="width and height"):
        MapRenderer(WORLD, width=0)


@pytest.mark.parametrize(
    ("render_edges", "predictor", "subtitle"),
    [("truth", "hist", "\nedges: the truth"), ("forecast", "hist", "\nedges: Hist(bins=24")],
)
def test_a_topo_nav_frame_names_what_colours_its_edges(render_edges, predictor, subtitle):
    from chronoenv.envs.topo_nav import TopoNavEnv

    config = {"world": WORLD, "predictor": predictor, "render_edges": render_edges}
    env = TopoNavEnv({**config, "time_budget": 600.0, "start_hours": None, "start_days": "all"})
    env.reset(seed=0, options={"start_time": WORLD.act_span[0], "start_node": "A", "goal": "C"})
    assert subtitle in env._render_scene()["title"]
