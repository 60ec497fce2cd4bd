"""chronoenv's cache folder, shared by the dataset downloads and the forecast cache:
CHRONOENV_CACHE when it is set, else ~/.cache/chronoenv. Downloads go to its dataset
folders, forecasts to its "forecasts" folder; CHRONOENV_CACHE=off turns the forecast cache
off (and leaves a download no folder)."""

from __future__ import annotations

import os
from pathlib import Path

ENV_VAR = "CHRONOENV_CACHE"
OFF = "off"
DEFAULT = Path("~/.cache/chronoenv")


def cache_root() -> Path | None:
    """The cache folder; None when CHRONOENV_CACHE is "off"."""
    value = os.environ.get(ENV_VAR)
    if value == OFF:
        return None
    return Path(value or DEFAULT).expanduser()
