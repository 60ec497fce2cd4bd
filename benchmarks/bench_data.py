"""Reading the recorded files: `read_headed_table` (np.loadtxt on a well-formed file) against
the project's own vectorised scan (`scan_parse`, which runs to name the bad line of a broken
file), on the largest door file and the pedestrians file."""

from __future__ import annotations

from functools import partial

from benchmarks._timing import best_time
from chronoenv.data import data_dir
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
    return f"## Reading recorded files\n\n{table}"
