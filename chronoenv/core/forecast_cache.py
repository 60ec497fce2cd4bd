"""Forecast tables cached on disk, so a model is fitted once per (world data, model, grid)
and not again in every process (each SubprocVecEnv worker, each `gym.make` in a new shell).

A file is keyed by a SHA-256 of
- the world's data fingerprint (`world_fingerprint`): its map (nodes, edges, lengths,
  nominal speed), its act part and split, and every learn-part sample a forecast is fitted
  on (edge attempts, people counts) with how many each element has;
- the predictor (`chronoenv.core.models.predictor_key`: the class and every parameter);
- the grid (start, step, count), `CACHE_VERSION` (the file format) and a digest of the code
  that makes a forecast from the data (`FORECAST_MODULES`: `chronoenv.core`'s forecast,
  models and timegrid, and the modules of `predictors` the estimators import), so that a
  changed model is refitted, never served from an older version's file, while an edit of
  an unrelated module keeps the cache.

Files are `.npz` written atomically (`chronoenv.utils.atomic`) and read with
`allow_pickle=False`: a cache file can hold arrays and strings, never code. A file that
does not load or does not fit its key is rebuilt (with a `CacheEntryWarning` when it
is damaged). The cache lives in the "forecasts"
folder of chronoenv's cache folder (`chronoenv.utils.cache_root`: CHRONOENV_CACHE, default
~/.cache/chronoenv); CHRONOENV_CACHE=off turns it off. The static ("static") and
"oracle" forecasts are not cached: they are built from the world in well under a second.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import warnings
import weakref
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from chronoenv.core.forecast import ORACLE, Forecast, build_forecast
from chronoenv.core.models import local_predictor, predictor_key
from chronoenv.core.timegrid import TimeGrid
from chronoenv.core.world import World
from chronoenv.utils.atomic import atomic_path, open_regular
from chronoenv.utils.cache_root import cache_root
from predictors.base import read_npz

CACHE_VERSION = 1
# The most a cache entry may unpack to (its tables: elements x bins float64 each), checked
# before anything is inflated: 2 GiB holds three tables of 2,000 elements over a year of
# 15-minute bins.
MAX_ENTRY_BYTES = 2 * 2**30
_TABLES = ("success", "duration", "people")
_fingerprints: weakref.WeakKeyDictionary[World, str] = weakref.WeakKeyDictionary()


def cache_directory() -> Path | None:
    """Where forecasts are cached (None: caching is off)."""
    root = cache_root()
    return None if root is None else root / "forecasts"


def world_fingerprint(world: World) -> str:
    """SHA-256 (hex) of what a forecast of `world` is built from: the map, the act part and
    split, the edge lengths and nominal speed (the duration prior), and every learn-part edge
    attempt and people count with the size of each element's arrays (hashed once per world)."""
    if world not in _fingerprints:
        _fingerprints[world] = _hash_world(world)
    return _fingerprints[world]


def _hash_world(world: World) -> str:
    digest = hashlib.sha256()
    digest.update(repr((world.name, list(world.nodes), list(world.edges))).encode())
    digest.update(repr((world.act_span, world.split_time)).encode())
    lengths = [world.length(e) for e in range(len(world.edges))]
    digest.update(repr((lengths, world.nominal_speed, world.has_people)).encode())
    _update_with_samples(digest, [world.edge_samples(e) for e in range(len(world.edges))])
    if world.has_people:
        _update_with_samples(digest, [world.people_samples(n) for n in range(len(world.nodes))])
    return digest.hexdigest()


def _update_with_samples(digest: hashlib._Hash, samples: Sequence[tuple[np.ndarray, ...]]) -> None:
    """Hash the size of every array of every element's samples (int64, element by element),
    then all the arrays one after another as float64: the sizes tell apart two worlds whose
    samples differ only in how they split between elements."""
    sizes = np.array([[array.size for array in arrays] for arrays in samples], dtype=np.int64)
    digest.update(sizes.tobytes())
    digest.update(np.concatenate([a for arrays in samples for a in arrays], dtype=np.float64).data)


# The modules whose code makes a forecast's numbers from a world's data: `chronoenv.core`'s
# forecast, models (the predictor on the world's clock) and timegrid (the bins), and every
# module of `predictors` the estimators import (tests/core/test_forecast_cache.py checks the
# list against their import graph). Not the file safety of saved models (safe_files), the
# thread limits (_threads), the evaluation protocol, the package's lazy names (__init__) or
# the world's code (its data are hashed, by `world_fingerprint`).
FORECAST_MODULES = (
    "chronoenv.core.forecast",
    "chronoenv.core.models",
    "chronoenv.core.timegrid",
    "predictors._gmm",
    "predictors._hypertime_clusters",
    "predictors._local_time",
    "predictors._validation",
    "predictors.base",
    "predictors.fremen",
    "predictors.hist",
    "predictors.hypertime",
    "predictors.hyt_em",
    "predictors.hyt_km",
    "predictors.mean",
    "predictors.spectrum",
    "predictors.week_hist",
)


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 of the source of every module that makes a forecast's numbers
    (`FORECAST_MODULES`), found without importing them."""
    digest = hashlib.sha256()
    for name in FORECAST_MODULES:
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            raise ImportError(f"FORECAST_MODULES names {name!r}, which is not a module file")
        source = Path(spec.origin)
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    return digest.hexdigest()


def cache_key(world: World, predictor, grid: TimeGrid) -> str:
    """The file name stem of a forecast of `world` by `predictor` over `grid` (the predictor
    in the world's time zone: `local_predictor`)."""
    return _key(world, local_predictor(predictor, world.timezone), grid)


def _key(world: World, model, grid: TimeGrid) -> str:
    """`cache_key` of a predictor already in the world's time zone."""
    parts = (CACHE_VERSION, code_fingerprint(), world_fingerprint(world), predictor_key(model))
    text = repr((*parts, *grid_key(grid)))
    return hashlib.sha256(text.encode()).hexdigest()


def cached_forecast(world: World, predictor, grid: TimeGrid) -> Forecast:
    """`build_forecast(world, local_predictor(predictor, world.timezone), grid)`, read from
    the cache when a file of the same key is there, else built and written to it."""
    model = local_predictor(predictor, world.timezone)
    directory = cache_directory()
    if directory is None or model is None or (isinstance(model, str) and model == ORACLE):
        return build_forecast(world, model, grid)
    path = directory / f"{_key(world, model, grid)}.npz"
    forecast = read_forecast(path, grid)
    if forecast is not None and not _fits_world(path, forecast, world):
        forecast = None
    if forecast is None:
        forecast = build_forecast(world, model, grid)
        write_forecast(path, forecast)
    return forecast


def read_forecast(path: Path, grid: TimeGrid) -> Forecast | None:
    """The forecast in the cache file `path` over `grid`; None if it is missing or holds
    another grid, and None with a `CacheEntryWarning` if it is not a valid forecast file
    (`forecast_from_file`)."""
    arrays = cache_arrays(path)
    if arrays is None:
        return None
    stored = arrays.get("grid")
    if stored is not None and stored.shape == (3,) and tuple(stored) != grid_key(grid):
        return None
    return forecast_from_file(path, arrays)


class CacheEntryWarning(UserWarning):
    """A cache entry did not load as a valid forecast: it is computed again."""


def cache_arrays(path: Path) -> dict[str, np.ndarray] | None:
    """The arrays of the cache file `path` (`predictors.base.read_npz`: no pickle, no
    encrypted or oversized member); None if there is no file, None with a
    `CacheEntryWarning` naming it if it does not load."""
    if not path.exists():
        return None
    try:
        # Opened without blocking and checked on the descriptor: a FIFO there would hang.
        with open_regular(path) as file:
            return read_npz(file, MAX_ENTRY_BYTES)
    except (OSError, ValueError) as err:
        _discard(path, str(err))
        return None


def forecast_from_file(path: Path, arrays: Mapping[str, np.ndarray]) -> Forecast | None:
    """The Forecast the arrays of the cache file `path` hold ("grid": start, step and bin
    count; tables of real floats, one column per bin; "model": its name), None with a
    `CacheEntryWarning` naming the file when they are not one."""
    try:
        return _forecast(arrays)
    except (KeyError, ValueError) as err:
        _discard(path, str(err))
        return None


def grid_key(grid: TimeGrid) -> tuple[float, float, float]:
    """How a grid is stored in a cache file (its "grid" array)."""
    return (grid.start, grid.step, grid.count)


def _forecast(arrays: Mapping[str, np.ndarray]) -> Forecast:
    stored = _real(arrays, "grid")
    if stored.shape != (3,) or not float(stored[2]).is_integer():
        raise ValueError(f"its grid is {stored.tolist()!r:.80}, not (start, step, bins)")
    grid = TimeGrid(float(stored[0]), float(stored[1]), int(stored[2]))
    model = arrays["model"]
    if model.dtype.kind != "U" or model.shape != ():
        raise ValueError(f"its model is a {model.dtype} array, not a name")
    people = _real(arrays, "people") if _has_people(arrays) else None
    return Forecast(grid, _real(arrays, "success"), _real(arrays, "duration"), people, str(model))


def _has_people(arrays: Mapping[str, np.ndarray]) -> bool:
    """Whether the file holds a people table: "people", unless a 0-d boolean "has_people"
    (compare's forecast files) says False."""
    flag = arrays.get("has_people")
    if flag is not None and (flag.dtype.kind != "b" or flag.shape != ()):
        raise ValueError(f"its has_people is a {flag.dtype} array of shape {flag.shape}")
    return "people" in arrays and (flag is None or bool(flag))


def _real(arrays: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    """`arrays[name]` as float64; ValueError unless it holds real floating numbers."""
    array = arrays[name]
    if array.dtype.kind != "f":
        raise ValueError(f"its {name} holds {array.dtype} values, not real numbers")
    return array.astype(np.float64, copy=False)


def _fits_world(path: Path, forecast: Forecast, world: World) -> bool:
    """Whether `forecast` has a row per edge (and per node) of `world`; False with a
    `CacheEntryWarning` naming `path` otherwise."""
    rows = {"success": (forecast.success, len(world.edges))}
    if forecast.people is not None:
        rows["people"] = (forecast.people, len(world.nodes))
    for name, (table, expected) in rows.items():
        if table.shape[0] != expected:
            _discard(path, f"its {name} has {table.shape[0]} rows, the world {expected}")
            return False
    return True


def _discard(path: Path, reason: str) -> None:
    warnings.warn(
        f"{path}: not a valid forecast cache entry ({reason}); it is computed again",
        CacheEntryWarning,
        stacklevel=3,
    )


def write_forecast(path: Path, forecast: Forecast) -> None:
    """Write `forecast` to `path` atomically (`chronoenv.utils.atomic`)."""
    grid = forecast.grid
    arrays = {
        name: getattr(forecast, name) for name in _TABLES if getattr(forecast, name) is not None
    }
    with atomic_path(path) as temporary:
        np.savez(
            temporary,
            grid=np.array(grid_key(grid), dtype=np.float64),
            model=np.array(forecast.model),
            **arrays,
        )
