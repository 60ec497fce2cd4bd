"""A generated person in the built-in building: the people process of person search on the
synthetic world.

The person keeps a weekly routine with daily jitter, so that a model of the week can tell
where they are and a model of the day alone, or of no time at all, cannot. On weekdays they
arrive 7:30-9:00 (five minutes in the `Entrance`) and leave 17:00-18:30, and are in their
home room (an office or lab of `chronoenv.data.synthetic`) unless:
- every day: coffee in the `Kitchen` at about 10:30 (15-20 min) and lunch there from about
  12:00 (35-55 min); an afternoon coffee there at about 15:00 (15 min) on Monday, Wednesday
  and Thursday;
- Monday: the all-hands in the `Meeting` room 9:00-10:00, then a lab of their experiments
  14:00-15:00;
- Tuesday: that lab 10:45-11:45 and 13:30-16:30;
- Wednesday: the `Meeting` room 14:00-15:00, then a colleague's room 15:30-16:45;
- Thursday: the lab 13:30-16:30;
- Friday: the colleague's room 9:30-11:00 and 14:30-16:00;
- three days in twenty, an errand of 20-45 min to a random place between 10:00 and 16:00.
Nights and weekends they are away (on no node). Later lines of this list win over earlier
ones where they overlap; the errand wins over all.
"""

from __future__ import annotations

import numpy as np

from chronoenv.core.processes import GridTable
from chronoenv.core.timegrid import DAY
from chronoenv.core.world import World
from chronoenv.data.synthetic import (
    ENTRANCE,
    KITCHEN,
    MEETING,
    day_and_hour,
    meeting_times,
    within,
)

__all__ = ["synthetic_person_presence", "synthetic_person_world"]

ERRAND_CHANCE = 0.15


def synthetic_person_world(world: World, seed: int = 0) -> World:
    """`world` (a `synthetic_world` building) with its people process replaced by the
    person of `synthetic_person_presence(world, seed)`: presence 0/1 per node on the world's
    clock. The map, traversal and doors are `world`'s."""
    return World(
        world.graph,
        world.span,
        world.split_time,
        world.traversal,
        people=GridTable(world.clock, synthetic_person_presence(world, seed)),
        doors=world.doors,
        name=f"{world.name} + person(seed={seed})",
        nominal_speed=world.nominal_speed,
        timezone=world.timezone,
        resolution=world.clock.step,
        task_nodes=world.task_nodes,
    )


def synthetic_person_presence(world: World, seed: int = 0) -> np.ndarray:
    """Where the person (drawn from `np.random.default_rng(seed)`, see the module doc) is:
    1 at their node, (n_nodes, world.clock.count). The same (world, seed), the same person.

    Raises ValueError for a world that is not a `synthetic_world` building (two rooms, the
    entrance, the kitchen and the meeting room are needed)."""
    kinds = dict(world.graph.nodes(data="kind"))
    index = world.node_index
    rooms = [n for n in world.nodes if kinds.get(n) in ("lab", "office")]
    if len(rooms) < 2 or any(name not in index for name in (ENTRANCE, KITCHEN, MEETING)):
        raise ValueError(
            f"world {world.name!r} is not a synthetic building (two rooms, {ENTRANCE}, "
            f"{KITCHEN} and {MEETING} are needed)"
        )
    rng = np.random.default_rng(seed)
    home = rooms[rng.integers(len(rooms))]
    others = [n for n in rooms if n != home]
    labs = [n for n in others if kinds[n] == "lab"] or others
    lab, colleague = labs[rng.integers(len(labs))], others[rng.integers(len(others))]
    times = world.clock.times
    weekday, hour = day_and_hour(times, world.timezone)
    day = ((times - times[0]) // DAY).astype(np.int64)
    n_days = int(day[-1]) + 1

    def daily(low: float, high: float) -> np.ndarray:
        return rng.uniform(low, high, n_days)[day]

    def between(start: np.ndarray, length: np.ndarray | float) -> np.ndarray:
        return (hour >= start) & (hour < start + length)

    arrive, leave = daily(7.5, 9.0), daily(17.0, 18.5)
    coffee, coffee_length = daily(10.4, 10.6), daily(0.25, 1 / 3)
    lunch, lunch_length = daily(11.9, 12.2), daily(35 / 60, 55 / 60)
    afternoon = daily(14.95, 15.1)
    errand = (rng.random(n_days) < ERRAND_CHANCE)[day]
    errand_start, errand_length = daily(10.0, 15.25), daily(1 / 3, 0.75)
    errand_place = rng.integers(0, len(world.nodes), n_days)[day]
    monday, tuesday, wednesday, thursday, friday = (weekday == d for d in range(5))
    meetings = meeting_times(weekday, hour)
    routine = [
        (hour < arrive + 5 / 60, ENTRANCE),
        (monday & within(hour, 14.0, 15.0), lab),
        (tuesday & (within(hour, 10.75, 11.75) | within(hour, 13.5, 16.5)), lab),
        (thursday & within(hour, 13.5, 16.5), lab),
        (wednesday & within(hour, 15.5, 16.75), colleague),
        (friday & (within(hour, 9.5, 11.0) | within(hour, 14.5, 16.0)), colleague),
        (between(coffee, coffee_length) | between(lunch, lunch_length), KITCHEN),
        ((monday | wednesday | thursday) & between(afternoon, 0.25), KITCHEN),
        (meetings["all hands"] | meetings["wednesday"], MEETING),
    ]
    at_work = (weekday < 5) & (hour >= arrive) & (hour < leave)
    place = np.where(at_work, index[home], -1)
    for when, node in routine:
        place[at_work & when] = index[node]
    away = at_work & errand & between(errand_start, errand_length)
    place[away] = errand_place[away]
    presence = np.zeros((len(world.nodes), times.shape[0]))
    present = np.flatnonzero(place >= 0)
    presence[place[present], present] = 1.0
    return presence
