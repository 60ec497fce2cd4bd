"""Where the recorded datasets live: a given path, CHRONOENV_DATA, or beside the checkout."""

from __future__ import annotations

import os
from pathlib import Path

from chronoenv.data._files import PathLike
from chronoenv.data.errors import DataNotFoundError

ENV_VAR = "CHRONOENV_DATA"

# <checkout>/../shared/datasets, where tests and CI keep the recorded data; resolved from this
# file so that it does not depend on the working directory.
CHECKOUT_DATA = Path(__file__).resolve().parents[3] / "shared" / "datasets"


def data_root(path: PathLike | None = None) -> Path:
    """Where the recorded datasets are looked for (the directory may not exist): `path`
    when given; else the directory in the environment variable CHRONOENV_DATA when it is
    set; else `../shared/datasets` beside the source checkout."""
    return _candidate(path)[0]


def data_dir(path: PathLike | None = None) -> Path:
    """The root directory of the recorded datasets: `data_root(path)`, which must exist.

    A path that was asked for is never silently replaced by another: when the chosen one is
    not a directory, DataNotFoundError names it and says where it came from.
    """
    candidate, source = _candidate(path)
    if not candidate.is_dir():
        raise DataNotFoundError(
            f"no recorded-data directory: tried {candidate} ({source}); pass a path (--data "
            f"on the command line) or set {ENV_VAR}"
        )
    return candidate


def _candidate(path: PathLike | None) -> tuple[Path, str]:
    if path is not None:
        return Path(path).expanduser(), "the path given"
    if os.environ.get(ENV_VAR):
        return Path(os.environ[ENV_VAR]).expanduser(), f"from {ENV_VAR}"
    return CHECKOUT_DATA, f"the default beside the source checkout, as {ENV_VAR} is not set"
