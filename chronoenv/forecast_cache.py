"""Forecast tables cached on disk, so a model is fitted once per (world data, model, grid)
and not again in every process (each SubprocVecEnv worker, each `gym.make` in a new shell).

A file is keyed by a SHA-256 of
- the world's data fingerprint (`world_fingerprint`): its map (nodes, edges, lengths), its
  act part and split, and every learn-part sample a forecast is fitted on (edge attempts,
  people counts);
- the predictor (`chronoenv.models.predictor_key`: the class and every parameter);
- the grid (start, step, count), `CACHE_VERSION` (the file format) and a digest of the code
  that makes a forecast (every module of `predictors` and `chronoenv.forecast`), so that a
  changed model is refitted, never served from an older version's file.

Files are `.npz` written atomically (`chronoenv.atomic`) and read with
`allow_pickle=False`: a cache file can hold arrays and strings, never code. A file that
does not load or does not fit its key is rebuilt (with a warning when it is not a regular
file). The cache lives in the "forecasts"
folder of chronoenv's cache folder (`chronoenv.cache_root`: CHRONOENV_CACHE, default
~/.cache/chronoenv); CHRONOENV_CACHE=off turns it off. The static ("static") and
"oracle" forecasts are not cached: they are built from the world in well under a second.
"""

from __future__ import annotations

import functools
import hashlib
import warnings
import weakref
from collections.abc import Iterable
from pathlib import Path

import numpy as np

import predictors
from chronoenv import forecast as forecast_module
from chronoenv.atomic import UnsafeFileError, atomic_path, open_regular
from chronoenv.cache_root import cache_root
from chronoenv.forecast import ORACLE, Forecast, build_forecast
from chronoenv.models import make_predictor, predictor_key
from chronoenv.timegrid import TimeGrid
from chronoenv.world import World

CACHE_VERSION = 1
_TABLES = ("success", "duration", "people")
_fingerprints: weakref.WeakKeyDictionary[World, str] = weakref.WeakKeyDictionary()


def cache_directory() -> Path | None:
    """Where forecasts are cached (None: caching is off)."""
    root = cache_root()
    return None if root is None else root / "forecasts"


def world_fingerprint(world: World) -> str:
    """SHA-256 (hex) of what a forecast of `world` is built from: the map, the act part and
    split, and every learn-part edge attempt and people count (hashed once per world)."""
    if world not in _fingerprints:
        _fingerprints[world] = _hash_world(world)
    return _fingerprints[world]


def _hash_world(world: World) -> str:
    digest = hashlib.sha256()
    digest.update(repr((world.name, list(world.nodes), list(world.edges))).encode())
    digest.update(repr((world.act_span, world.split_time)).encode())
    digest.update(repr([world.length(e) for e in range(len(world.edges))]).encode())
    digest.update(_as_floats(world.edge_samples(e) for e in range(len(world.edges))).data)
    if world.has_people:
        digest.update(_as_floats(world.people_samples(n) for n in range(len(world.nodes))).data)
    return digest.hexdigest()


def _as_floats(samples: Iterable[tuple[np.ndarray, ...]]) -> np.ndarray:
    """Every array of every element's samples, one after another, as one float64 array:
    hashed in one update, the same bytes as one update per array."""
    return np.concatenate([a for arrays in samples for a in arrays], dtype=np.float64)


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 of the source of every module that makes a forecast's numbers."""
    digest = hashlib.sha256()
    sources = [
        *sorted(Path(predictors.__file__).parent.glob("*.py")),
        Path(forecast_module.__file__),
    ]
    for source in sources:
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    return digest.hexdigest()


def cache_key(world: World, predictor, grid: TimeGrid) -> str:
    """The file name stem of a forecast of `world` by `predictor` over `grid`."""
    parts = (
        CACHE_VERSION,
        code_fingerprint(),
        world_fingerprint(world),
        predictor_key(predictor),
        grid.start,
    )
    text = repr((*parts, grid.step, grid.count))
    return hashlib.sha256(text.encode()).hexdigest()


def cached_forecast(world: World, predictor, grid: TimeGrid) -> Forecast:
    """`build_forecast(world, make_predictor(predictor), grid)`, read from the cache when a
    file of the same key is there, else built and written to it."""
    model = make_predictor(predictor)
    directory = cache_directory()
    if directory is None or model is None or (isinstance(model, str) and model == ORACLE):
        return build_forecast(world, model, grid)
    path = directory / f"{cache_key(world, predictor, grid)}.npz"
    forecast = read_forecast(path, grid)
    if forecast is None:
        forecast = build_forecast(world, model, grid)
        write_forecast(path, forecast)
    return forecast


class CacheFileWarning(UserWarning):
    """A forecast cache entry was not a regular file; the forecast is built again."""


def read_forecast(path: Path, grid: TimeGrid) -> Forecast | None:
    """The forecast in the cache file `path` over `grid`; None if it is missing, does not
    load without pickle, or does not fit the grid, and with a CacheFileWarning when it is
    not a regular file (a FIFO there would hang the read: it is opened without blocking)."""
    try:
        with open_regular(path) as file, np.load(file, allow_pickle=False) as data:
            stored = data["grid"]
            if stored.shape != (3,) or tuple(stored) != (grid.start, grid.step, grid.count):
                return None
            people = data["people"] if "people" in data.files else None
            return Forecast(grid, data["success"], data["duration"], people, str(data["model"]))
    except UnsafeFileError as err:
        warnings.warn(f"{err}: building the forecast again", CacheFileWarning, stacklevel=2)
        return None
    except (OSError, ValueError, KeyError):
        return None


def write_forecast(path: Path, forecast: Forecast) -> None:
    """Write `forecast` to `path` atomically (`chronoenv.atomic`)."""
    grid = forecast.grid
    arrays = {
        name: getattr(forecast, name) for name in _TABLES if getattr(forecast, name) is not None
    }
    with atomic_path(path) as temporary:
        np.savez(
            temporary,
            grid=np.array([grid.start, grid.step, grid.count], dtype=np.float64),
            model=np.array(forecast.model),
            **arrays,
        )
