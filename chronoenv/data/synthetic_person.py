"""A generated person on a world's map: the people process of person search on a world
without recorded people."""

from __future__ import annotations

import numpy as np

from chronoenv.processes import GridTable
from chronoenv.timegrid import DAY, HOUR, seconds_of_week
from chronoenv.world import World

__all__ = ["synthetic_person_world"]

MEETINGS_PER_DAY = 2


def synthetic_person_world(world: World, seed: int = 0) -> World:
    """`world` with its people process replaced by one generated person's place per cell.

    The person (drawn from `np.random.default_rng(seed)`) has a home place and a lunch place
    among the world's nodes. On weekdays they arrive between 07:30 and 09:30 UTC and leave
    between 16:30 and 18:30, stay at home, go to lunch between 11:45 and 13:00 for 30-60 min,
    and join up to two meetings (each with probability 0.6, starting 09:30-16:00, 30-90
    min) at random places; nights and weekends they are out of the map (presence 0
    everywhere). The map, traversal and doors are `world`'s; people are 0/1 per node on the
    world's clock. The same (world, seed) gives the same person.
    """
    if len(world.nodes) < 2:
        raise ValueError(f"world {world.name!r} needs two nodes for a home and a lunch place")
    rng = np.random.default_rng(seed)
    n_nodes = len(world.nodes)
    home, lunch_place = rng.choice(n_nodes, 2, replace=False)
    times = world.clock.times
    week_seconds = seconds_of_week(times)
    weekday = week_seconds // DAY < 5
    hour = (week_seconds % DAY) / HOUR
    day = ((times - times[0]) // DAY).astype(np.int64)
    n_days = int(day[-1]) + 1
    arrive, leave = rng.uniform(7.5, 9.5, n_days)[day], rng.uniform(16.5, 18.5, n_days)[day]
    lunch = rng.uniform(11.75, 13.0, n_days)[day]
    lunch_end = lunch + rng.uniform(0.5, 1.0, n_days)[day]
    place = np.full(times.shape, -1)
    at_work = weekday & (hour >= arrive) & (hour < leave)
    place[at_work] = home
    meeting_start = rng.uniform(9.5, 16.0, (MEETINGS_PER_DAY, n_days))[:, day]
    meeting_end = meeting_start + rng.uniform(0.5, 1.5, (MEETINGS_PER_DAY, n_days))[:, day]
    meeting_place = rng.integers(0, n_nodes, (MEETINGS_PER_DAY, n_days))[:, day]
    held = (rng.random((MEETINGS_PER_DAY, n_days)) < 0.6)[:, day]
    in_meeting = held & at_work & (hour >= meeting_start) & (hour < meeting_end)
    for meeting in range(MEETINGS_PER_DAY):
        place[in_meeting[meeting]] = meeting_place[meeting, in_meeting[meeting]]
    place[at_work & (hour >= lunch) & (hour < lunch_end)] = lunch_place
    presence = np.zeros((n_nodes, times.shape[0]))
    present = np.flatnonzero(place >= 0)
    presence[place[present], present] = 1.0
    return World(
        world.graph,
        world.span,
        world.split_time,
        world.traversal,
        people=GridTable(world.clock, presence),
        doors=world.doors,
        name=f"{world.name} + person(seed={seed})",
        nominal_speed=world.nominal_speed,
        resolution=world.clock.step,
    )
