"""The worlds a config may name, and what is built once per world and process.

A world is named once, in `WORLDS` (name -> builder); `resolve_world` turns a config's
world (a name and its builder's options, a world folder's path, or a `World` object) into a
World, cached per process. A value that is not a name of `WORLDS` and is a directory holding
world.toml is a world folder (`chronoenv.data.world_folder`), cached by its content: its
options are `load_world`'s (`split`, `window`) and `fingerprint`, the content it must have.
Tables derived from a world (forecasts, views, planners, env layouts) are kept with it by
`derived`, as long as the world lives, so many envs or trials share one copy.
The caches do not see later changes of a world: bind doors (`World.bind_door`) first.
"""

from __future__ import annotations

import os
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
from chronoenv.data.world_folder import (
    FOLDER_FILES,
    WORLD_FILE,
    read_world_folder,
    world_fingerprint,
    world_of,
)

__all__ = [
    "SYNTHETIC",
    "WORLDS",
    "WORLD_NAMES",
    "WorldBuilder",
    "derived",
    "folder_fingerprint",
    "folder_of",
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
_fingerprints: dict[Hashable, str] = {}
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
    if isinstance(spec, str) and spec not in WORLDS and (folder := folder_of(spec)) is not None:
        return _folder_world(folder, dict(options or {}))
    if not isinstance(spec, str) or spec not in WORLDS:
        raise ValueError(_unknown_world(spec))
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


def folder_of(spec: str) -> Path | None:
    """The world folder (absolute) that a config's world `spec` names, or None when `spec`
    is a name of `WORLDS` or no directory holding world.toml."""
    if spec in WORLDS or not spec.strip():
        return None
    path = Path(spec).expanduser()
    return path.resolve() if (path / WORLD_FILE).is_file() else None


def _unknown_world(spec: object) -> str:
    if isinstance(spec, str) and Path(spec).expanduser().is_dir():
        return f"world {spec!r} is a directory without {WORLD_FILE}: not a world folder"
    return (
        f"world must be a World, one of {list(WORLD_NAMES)} or a world folder (a directory "
        f"holding {WORLD_FILE}), got {spec!r}"
    )


def _folder_world(folder: Path, options: dict[str, Any]) -> World:
    """The World of `folder`, built once per content and options. With an expected
    `fingerprint` option, a folder whose content has changed since is refused: a sweep
    keys on what it read (and a worker that has the world already reads nothing)."""
    expected = options.pop("fingerprint", None)
    rest = repr(sorted(options.items()))
    if expected is not None and ("folder", str(folder), expected, rest) in _worlds:
        return _worlds["folder", str(folder), expected, rest]
    read = None
    if _stat_key(folder) not in _fingerprints:  # read once: the fingerprint and the world
        read = read_world_folder(folder)
        _fingerprints[_stat_key(folder)] = read.fingerprint
    content = folder_fingerprint(folder)
    if expected is not None and content != expected:
        raise ValueError(
            f"world folder {folder} changed after this run read it (sha256 {expected[:12]}..., "
            f"now {content[:12]}...): rerun to use its new content"
        )
    key = ("folder", str(folder), content, rest)
    if key not in _worlds:
        try:
            _worlds[key] = world_of(read or read_world_folder(folder), **options)
        except TypeError as err:
            raise ValueError(
                f"world_options {options!r} do not fit world folder {folder}: {err}"
            ) from err
    return _worlds[key]


def folder_fingerprint(folder: Path) -> str:
    """`world_fingerprint(folder)`, read again only when a file's size or modification time
    has changed: the fingerprint parses every row, seconds for a large log."""
    key = _stat_key(folder)
    if key not in _fingerprints:
        _fingerprints[key] = world_fingerprint(folder)
    return _fingerprints[key]


def _stat_key(folder: Path) -> tuple:
    """The folder and the size and modification time of each file the world reads."""
    stats = tuple(
        (name, stat.st_size, stat.st_mtime_ns) if (stat := _stat(folder / name)) else (name,)
        for name in FOLDER_FILES
    )
    return (str(folder), stats)


def _stat(path: Path) -> os.stat_result | None:
    try:
        return path.stat()
    except FileNotFoundError:
        return None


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
