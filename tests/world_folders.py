"""Small world folders written by the tests: a triangle office with awkward node names."""

from __future__ import annotations

from pathlib import Path

WORLD_TOML = 'format = 1\nname = "triangle"\ntimezone = "Europe/London"\n'
# A 3-4-5 triangle: lengths from positions are 3, 4 and 5 m.
NODES_CSV = "node,x,y\nLab 1,0,0\nmain_hall,3,0\nRoom.2,3,4\n"
EDGES_CSV = "from,to\nLab 1,main_hall\nmain_hall,Room.2\nRoom.2,Lab 1\n"
# 2024-01-01 08:00 UTC = 1704096000.
TRAVERSALS_CSV = (
    "start,from,to,duration_s,success\n"
    "1704096000,Lab 1,main_hall,6.5,1\n"
    "2024-01-01T09:00:00+01:00,main_hall,Lab 1,60,0\n"
    "1704099600,main_hall,Room.2,8.25,true\n"
    "1704103200,Room.2,Lab 1,10,false\n"
)
PEOPLE_CSV = "time,node,count\n1704096000,Lab 1,2\n1704096060,Lab 1,0\n1704096000,Room.2,1\n"

FILES = {
    "world.toml": WORLD_TOML,
    "nodes.csv": NODES_CSV,
    "edges.csv": EDGES_CSV,
    "traversals.csv": TRAVERSALS_CSV,
}


def write_folder(root: Path, **replaced: str | None) -> Path:
    """The triangle folder under `root`, with files replaced by keyword (`people_csv=...`;
    None removes a file)."""
    folder = root / "world"
    folder.mkdir(exist_ok=True)
    files = dict(FILES)
    for key, text in replaced.items():
        files[key.replace("_", ".")] = text
    for name, text in files.items():
        if text is not None:
            (folder / name).write_text(text, encoding="utf-8")
    return folder
