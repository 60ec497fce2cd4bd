"""The generated person of person search on a world without recorded people."""

from __future__ import annotations

import numpy as np

from chronoenv.data.synthetic import synthetic_world
from chronoenv.data.synthetic_person import synthetic_person_world
from chronoenv.timegrid import DAY, HOUR, seconds_of_week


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
