"""Importers of other robotics formats into world folders (`chronoenv.data.world_folder`):
STRANDS topological maps and navigation statistics, Open-RMF nav graphs."""

from chronoenv.data.importers.rmf import import_rmf
from chronoenv.data.importers.strands import import_strands

__all__ = ["import_rmf", "import_strands"]
