"""Loaders of the recorded long-term datasets, one per file format.

Every loader takes a file or directory path given by the user; `data_dir()` finds the root
of the shared datasets (`data_root()`: where it is looked for). Missing data raises
DataNotFoundError (a FileNotFoundError), malformed data DataFormatError (a ValueError)
whose message starts with `<path>:<line>:`.

A world folder (`world_folder`: world.toml, nodes.csv, edges.csv, traversals.csv,
people.csv) is read by `load_world` and written by `write_world_folder` / `export_world`;
its errors are WorldFolderError (a DataFormatError) naming file, line and column.
"""

import importlib
from typing import TYPE_CHECKING

from chronoenv.data.edges import EdgeAttempts, EdgeLogs, load_edge_logs
from chronoenv.data.errors import DataFormatError, DataNotFoundError
from chronoenv.data.fetch import ChecksumError, DownloadError, fetch, verify
from chronoenv.data.pedestrians import Detections, load_pedestrians
from chronoenv.data.presence import Presence, load_brayford, load_minute_presence
from chronoenv.data.registry import REGISTRY, get_dataset
from chronoenv.data.root import data_dir, data_root
from chronoenv.data.series import Series, Split, load_split

if TYPE_CHECKING:
    from chronoenv.data.world_csv import WorldFolderError
    from chronoenv.data.world_folder import (
        WorldFolder,
        WorldFolderWarning,
        WorldParts,
        edge_id,
        load_world,
        read_world_folder,
        world_fingerprint,
    )
    from chronoenv.data.world_write import export_world, write_world_folder

# The world-folder names are loaded on first use: they need the World (and so predictors
# and scikit-learn, about a second), which `chronoenv fetch` must not pay for.
_WORLD_MODULES = {
    "WorldFolderError": "world_csv",
    **dict.fromkeys(
        (
            "WorldFolder",
            "WorldFolderWarning",
            "WorldParts",
            "edge_id",
            "load_world",
            "read_world_folder",
            "world_fingerprint",
        ),
        "world_folder",
    ),
    "export_world": "world_write",
    "write_world_folder": "world_write",
}


def __getattr__(name: str):
    if name in _WORLD_MODULES:
        return getattr(importlib.import_module(f"chronoenv.data.{_WORLD_MODULES[name]}"), name)
    raise AttributeError(f"module 'chronoenv.data' has no attribute {name!r}")


__all__ = [
    "REGISTRY",
    "ChecksumError",
    "DataFormatError",
    "DataNotFoundError",
    "Detections",
    "DownloadError",
    "EdgeAttempts",
    "EdgeLogs",
    "Presence",
    "Series",
    "Split",
    "WorldFolder",
    "WorldFolderError",
    "WorldFolderWarning",
    "WorldParts",
    "data_dir",
    "data_root",
    "edge_id",
    "export_world",
    "fetch",
    "get_dataset",
    "load_brayford",
    "load_edge_logs",
    "load_minute_presence",
    "load_pedestrians",
    "load_split",
    "load_world",
    "read_world_folder",
    "verify",
    "world_fingerprint",
    "write_world_folder",
]
