"""Loaders of the recorded long-term datasets, one per file format.

Every loader takes a file or directory path given by the user; `data_dir()` finds the root
of the shared datasets (`data_root()`: where it is looked for). Missing data raises
DataNotFoundError (a FileNotFoundError), malformed data DataFormatError (a ValueError)
whose message starts with `<path>:<line>:`.
"""

from chronoenv.data.edges import EdgeAttempts, EdgeLogs, load_edge_logs
from chronoenv.data.errors import DataFormatError, DataNotFoundError
from chronoenv.data.fetch import ChecksumError, DownloadError, fetch, verify
from chronoenv.data.pedestrians import Detections, load_pedestrians
from chronoenv.data.presence import Presence, load_brayford, load_minute_presence
from chronoenv.data.registry import REGISTRY, get_dataset
from chronoenv.data.root import data_dir, data_root
from chronoenv.data.series import Series, Split, load_split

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
    "data_dir",
    "data_root",
    "fetch",
    "get_dataset",
    "load_brayford",
    "load_edge_logs",
    "load_minute_presence",
    "load_pedestrians",
    "load_split",
    "verify",
]
