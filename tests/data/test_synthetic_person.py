"""The generated person of person search on a world without recorded people."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from chronoenv.core.processes import NominalTraversal
from chronoenv.core.timegrid import DAY, HOUR, seconds_of_week
from chronoenv.core.world import World
from chronoenv.data.synthetic import default_world, synthetic_world
from chronoenv.data.synthetic_person import synthetic_person_presence, synthetic_person_world


def test_synthetic_person_is_in_one_place_at_a_time_on_weekdays_only():
    office = synthetic_world(n_rooms=4, weeks=2, learn_weeks=1)
    world = synthetic_person_world(office, seed=3)
    presence = world.people_table.values
    assert presence.shape == (len(office.nodes), office.clock.count)
    assert set(np.unique(presence)) == {0.0, 1.0}
    assert presence.sum(axis=0).max() == 1.0
    week_seconds = seconds_of_week(office.clock.times)
    weekend = week_seconds >= 5 * DAY
    night = (week_seconds % DAY < 7.5 * HOUR) | (week_seconds % DAY >= 18.5 * HOUR)
    assert presence[:, weekend | night].sum() == 0
    working = ~weekend & ((week_seconds % DAY >= 9.5 * HOUR) & (week_seconds % DAY < 16.5 * HOUR))
    assert presence[:, working].sum(axis=0).min() == 1.0  # always somewhere in core hours
    assert world.graph is office.graph and world.traversal is office.traversal
    again = synthetic_person_world(synthetic_world(n_rooms=4, weeks=2, learn_weeks=1), seed=3)
    np.testing.assert_array_equal(again.people_table.values, presence)
    other = synthetic_person_world(office, seed=4)
    assert not np.array_equal(other.people_table.values, presence)


def test_the_person_keeps_a_weekly_routine():
    world = default_world()
    presence = synthetic_person_presence(world, seed=5)
    np.testing.assert_array_equal(presence, synthetic_person_presence(world, seed=5))
    assert presence.shape == (len(world.nodes), world.clock.count)
    assert presence.sum(axis=0).max() == 1.0
    week_seconds = seconds_of_week(world.clock.times)
    hour, day = (week_seconds % DAY) / HOUR, week_seconds // DAY
    assert presence[:, day >= 5].sum() == 0 and presence[:, hour < 7.5].sum() == 0

    def share(node, when):
        return presence[world.node_index[node], when].mean()

    assert share("Meeting", (day == 0) & (hour >= 9) & (hour < 10)) > 0.6
    assert share("Meeting", (day == 1) & (hour >= 9) & (hour < 10)) < 0.2
    assert share("Kitchen", (day < 5) & (hour >= 12.3) & (hour < 12.5)) > 0.6
    # Tuesday and Thursday afternoons in a lab that is not their home: weekly, not daily.
    tuesday = (day == 1) & (hour >= 14) & (hour < 15.5)
    monday = (day == 0) & (hour >= 16) & (hour < 16.9)
    lab = int(np.argmax(presence[:, tuesday].sum(axis=1)))
    home = int(np.argmax(presence[:, monday].sum(axis=1)))
    assert lab != home and world.graph.nodes[world.nodes[lab]]["kind"] == "lab"
    assert presence[lab, tuesday].mean() > 0.6 > 0.2 > presence[lab, monday].mean()
    with pytest.raises(ValueError, match="synthetic building"):
        synthetic_person_presence(_tiny_world(), 0)


def _tiny_world():
    graph = nx.DiGraph()
    graph.add_node("A", pos=(0.0, 0.0))
    graph.add_node("B", pos=(1.0, 0.0))
    graph.add_edge("A", "B", length=1.0)
    return World(graph, (0.0, 7200.0), 3600.0, NominalTraversal([2.0]))
