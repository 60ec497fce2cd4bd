"""Reading the recorded files: `read_headed_table` (np.loadtxt on a well-formed file) against
the project's own vectorised scan (`scan_parse`, which runs to name the bad line of a broken
file), on the largest door file and the pedestrians file; and reading / loading the exported
synthetic world folder (89k attempts, 514k people rows; the per-cell reader it replaced took
11.6 s to read and 16.3 s to load it, measured before the change)."""

from __future__ import annotations

import tempfile
from functools import partial
from pathlib import Path

from benchmarks._timing import best_time
from chronoenv.data import data_dir, export_world, load_world, read_world_folder
from chronoenv.data._parse import read_headed_table, scan_parse
from chronoenv.data.pedestrians import _FIELDS, _HEADER
from chronoenv.utils.markdown import markdown_table

# label: (file under the datasets root, its header lines' fields, its rows' fields)
FILES = {
    "greg door training_data.txt": ("greg_door_2016_min/training_data.txt", (), ("t", "state")),
    "pedestrians two_days.txt": ("lincoln_pedestrians/two_days.txt", _HEADER, _FIELDS),
}


def run() -> str:
    root = data_dir()
    rows: list[list[object]] = []
    for label, (name, header, fields) in FILES.items():
        path = root / name
        data = path.read_bytes()
        loadtxt = best_time(partial(read_headed_table, path, header, fields), repeat=5)
        scan = best_time(partial(scan_parse, path, data, header, fields), repeat=5)
        rows.append(
            [
                label,
                f"{len(data) / 1e6:.2f}",
                f"{loadtxt * 1e3:.1f}",
                f"{scan * 1e3:.1f}",
                f"{scan / loadtxt:.2f}",
            ]
        )
    table = markdown_table(["file", "MB", "loadtxt ms", "scan ms", "scan / loadtxt"], rows)
    return f"## Reading recorded files\n\n{table}\n\n{world_folder_times()}"


def world_folder_times() -> str:
    """read_world_folder and load_world of `export_world("synthetic")`, best of 3."""
    with tempfile.TemporaryDirectory() as scratch:
        folder = export_world("synthetic", Path(scratch) / "synthetic")
        size = sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
        read = best_time(partial(read_world_folder, folder), repeat=3)
        load = best_time(partial(load_world, folder), repeat=3)
    table = markdown_table(
        ["folder", "MB", "read s", "load s"],
        [["export_world('synthetic')", f"{size / 1e6:.1f}", f"{read:.2f}", f"{load:.2f}"]],
    )
    return f"## Reading a world folder\n\n{table}"
