"""The worlds a config may name, and what is built once per world and process.

A world is named once, in `WORLDS` (name -> builder); `resolve_world` turns a config's
world (a name and its builder's options, or a `World` object) into a World, cached per
process. Tables derived from a world (forecasts, views, planners, env layouts) are kept
with it by `derived`, as long as the world lives, so many envs or trials share one copy.
The caches do not see later changes of a world: bind doors (`World.bind_door`) first.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from chronoenv.core.forecast import Forecast
from chronoenv.core.forecast_cache import cached_forecast
from chronoenv.core.models import local_predictor, predictor_key
from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import World
from chronoenv.data import recorded_worlds
from chronoenv.data.synthetic import synthetic_world
from chronoenv.data.synthetic_person import synthetic_person_world

__all__ = [
    "SYNTHETIC",
    "WORLDS",
    "WORLD_NAMES",
    "WorldBuilder",
    "derived",
    "forecast_for",
    "resolve_world",
    "with_synthetic_person",
]


@dataclass(frozen=True)
class WorldBuilder:
    """How a named world is built: `build(**options)`, and for a recorded world
    `build(root=data_dir, **options)`."""

    build: Callable[..., World]
    recorded: bool


SYNTHETIC = "synthetic"
WORLDS: dict[str, WorldBuilder] = {
    SYNTHETIC: WorldBuilder(synthetic_world, recorded=False),
    # The Witham Wharf map with its recorded attempts and the office's recorded person.
    "witham": WorldBuilder(recorded_worlds.witham_office_world, recorded=True),
    "aruba": WorldBuilder(recorded_worlds.aruba_world, recorded=True),
    "witham_activity": WorldBuilder(recorded_worlds.witham_activity_world, recorded=True),
    "brayford": WorldBuilder(recorded_worlds.brayford_world, recorded=True),
    "pedestrians": WorldBuilder(recorded_worlds.pedestrians_world, recorded=True),
}
WORLD_NAMES = tuple(WORLDS)

_worlds: dict[Hashable, World] = {}
_derived: weakref.WeakKeyDictionary[World, dict[Hashable, Any]] = weakref.WeakKeyDictionary()


def resolve_world(
    spec: World | str,
    data_dir: str | Path | None = None,
    options: Mapping[str, Any] | None = None,
) -> World:
    """A World from a config: a World object as given, or a name in `WORLDS`.

    Parameters
    ----------
    spec : World or str
        The world, or its name.
    data_dir : path, optional
        The recorded datasets' root for a recorded world (None: the CHRONOENV_DATA
        directory); ignored by generated worlds.
    options : dict, optional
        Keyword arguments of the named world's builder (e.g. {"seed": 1}, {"split": 0.6}).

    Raises
    ------
    ValueError
        An unknown name, options given with a World object, or options the builder does
        not take.
    """
    if isinstance(spec, World):
        if options:
            raise ValueError("world_options apply to a named world, not to a World object")
        return spec
    if not isinstance(spec, str) or spec not in WORLDS:
        raise ValueError(f"world must be a World or one of {list(WORLD_NAMES)}, got {spec!r}")
    builder = WORLDS[spec]
    options = dict(options or {})
    root = str(data_dir) if builder.recorded and data_dir is not None else None
    key = (spec, root, repr(sorted(options.items())))
    if key not in _worlds:
        try:
            if builder.recorded:
                world = builder.build(root=root, **options)
            else:
                world = builder.build(**options)
        except TypeError as err:
            raise ValueError(f"world_options {options!r} do not fit world {spec!r}: {err}") from err
        _worlds[key] = world
    return _worlds[key]


def derived(world: World, key: Hashable, build: Callable[[], Any]) -> Any:
    """`build()` computed once per (world, key) and kept as long as the world lives."""
    table = _derived.setdefault(world, {})
    if key not in table:
        table[key] = build()
    return table[key]


def derived_for(world: World, name: str, forecast: Forecast, build: Callable[[], Any]) -> Any:
    """`build()` once per (world, name, forecast), for objects that hold their `forecast`.

    Forecasts are not hashable, so the key is the forecast's id; an entry left by a dead
    forecast whose id a new one reuses is replaced, not served.
    """
    key = (name, id(forecast))
    made = derived(world, key, build)
    if made.forecast is not forecast:
        made = _derived[world][key] = build()
    return made


def forecast_for(world: World, predictor: Any, step: float) -> Forecast:
    """The forecast of `predictor` (a `chronoenv.core.models` spec) over the act part in bins of
    `step` seconds; built once per (world, predictor, step) and process, and fitted models
    cached on disk across processes (`chronoenv.core.forecast_cache`). The predictor is
    keyed as fitted, in the world's time zone (`local_predictor`)."""
    key = ("forecast", predictor_key(local_predictor(predictor, world.timezone)), float(step))

    def build() -> Forecast:
        return cached_forecast(world, predictor, TimeGrid.covering(*world.act_span, step))

    return derived(world, key, build)


def with_synthetic_person(world: World, seed: int) -> World:
    """`chronoenv.data.synthetic_person.synthetic_person_world(world, seed)`, built once per
    (world, seed)."""
    return derived(world, ("synthetic person", seed), lambda: synthetic_person_world(world, seed))
