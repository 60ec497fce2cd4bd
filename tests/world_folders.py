"""World folders written by the tests: a triangle office with awkward node names, and a
generated office of 20-30 nodes with doors on a local-time schedule and people."""

from __future__ import annotations

import csv
import json
from datetime import datetime
from pathlib import Path
from zoneinfo import ZoneInfo

import numpy as np
import yaml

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


# The generated office of `write_office`: its doors are shut outside 07:30-19:00 local time
# on weekdays, in this time zone; its log starts on Monday 2024-03-04 00:00 local (UTC).
OFFICE_TIMEZONE = "Europe/London"
OFFICE_START = 1709510400.0
DOOR_HOURS = (7.5, 19.0)


def office_door_open(local_hour: np.ndarray, weekday: np.ndarray) -> np.ndarray:
    """Whether an office door is open at these local hours and weekdays (0 = Monday)."""
    return (weekday < 5) & (local_hour >= DOOR_HOURS[0]) & (local_hour < DOOR_HOURS[1])


def write_office(
    root: Path,
    n_rooms: int = 11,
    days: int = 21,
    seed: int = 0,
    people: bool = True,
    jitter_m: float = 0.0,
) -> Path:
    """A generated office folder under `root` (`2 n_rooms` nodes): a corridor of `n_rooms`
    nodes 5 m apart, an office above each, every third office behind a door (see
    `office_door_open`) and joined to the next office; a log of one attempt every 10 minutes
    for `days` days (failures take 60 s) and, with `people`, hourly counts per node. Each
    position moves by up to `jitter_m` metres in x and y (lengths that are not round)."""
    rng = np.random.default_rng(seed)
    shifts = np.random.default_rng([seed, 1]).uniform(-jitter_m, jitter_m, (2, n_rooms, 2))
    shifts = shifts.tolist()
    nodes = {f"Corridor {k}": (5.0 * k + dx, dy) for k, (dx, dy) in enumerate(shifts[0])}
    nodes |= {f"Office_{k}": (5.0 * k + dx, 4.0 + dy) for k, (dx, dy) in enumerate(shifts[1])}
    corridors = [(f"Corridor {k}", f"Corridor {k + 1}") for k in range(n_rooms - 1)]
    corridors += [(f"Corridor {k}", f"Office_{k}") for k in range(n_rooms)]
    corridors += [(f"Office_{k}", f"Office_{k + 1}") for k in range(0, n_rooms - 1, 3)]
    doors = {(f"Corridor {k}", f"Office_{k}") for k in range(0, n_rooms, 3)}
    directed = [*corridors, *((b, a) for a, b in corridors)]
    starts = OFFICE_START + 600.0 * np.arange(days * 144) + rng.uniform(0, 300, days * 144)
    local = _local(starts)
    picks = rng.integers(0, len(directed), starts.size)
    rows = ["start,from,to,duration_s,success"]
    for t, (hour, weekday), pick in zip(starts, local, picks, strict=True):
        a, b = directed[pick]
        door = (a, b) in doors or (b, a) in doors
        shut = door and not office_door_open(np.array(hour), np.array(weekday))
        ok = not shut and rng.random() < 0.97
        busy = 1.0 + 0.8 * (12 <= hour < 14)
        length = float(np.hypot(*np.subtract(nodes[a], nodes[b])))
        duration = length / 0.5 * busy * rng.uniform(0.9, 1.2) if ok else 60.0
        rows.append(f"{t:.3f},{a},{b},{duration:.2f},{int(ok)}")
    folder = root / "office"
    folder.mkdir(parents=True, exist_ok=True)
    files = {
        "world.toml": f'format = 1\nname = "office"\ntimezone = "{OFFICE_TIMEZONE}"\n',
        "nodes.csv": "node,x,y\n" + "".join(f"{n},{x!r},{y!r}\n" for n, (x, y) in nodes.items()),
        "edges.csv": "from,to\n" + "".join(f"{a},{b}\n" for a, b in corridors),
        "traversals.csv": "\n".join(rows) + "\n",
    }
    if people:
        files["people.csv"] = _office_people(rng, list(nodes), days)
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    return folder


def _local(times: np.ndarray) -> list[tuple[float, int]]:
    zone = ZoneInfo(OFFICE_TIMEZONE)
    moments = [datetime.fromtimestamp(float(t), zone) for t in times]
    return [(m.hour + m.minute / 60, m.weekday()) for m in moments]


def _office_people(rng: np.random.Generator, nodes: list[str], days: int) -> str:
    hours = OFFICE_START + 3600.0 * np.arange(days * 24)
    rows = ["time,node,count"]
    for t, (hour, weekday) in zip(hours, _local(hours), strict=True):
        working = weekday < 5 and 8 <= hour < 18
        for i, node in enumerate(nodes):
            rate = (1.0 + (i % 4)) * working + 0.1
            rows.append(f"{t:.0f},{node},{rng.poisson(rate)}")
    return "\n".join(rows) + "\n"


# The statuses a STRANDS robot logs for an attempt that did not arrive.
STRANDS_FAILURES = ("failed", "preempted", "aborted")


def write_strands_of(folder: Path, root: Path, seed: int = 0) -> tuple[Path, Path]:
    """(map, stats): the CSV world `folder` (lengths from positions) as a STRANDS topological
    map YAML and navigation statistics in JSON lines, under `root`. Each node lists its edges
    in the World order (edges.csv order, both ways); the records are shuffled, with failures
    of varied statuses and one record from origin "none" (which the importer skips)."""
    rng = np.random.default_rng(seed)
    nodes = list(csv.DictReader((folder / "nodes.csv").open(encoding="utf-8")))
    corridors = list(csv.DictReader((folder / "edges.csv").open(encoding="utf-8")))
    successors: dict[str, list[str]] = {n["node"]: [] for n in nodes}
    for row in corridors:
        successors[row["from"]].append(row["to"])
        successors[row["to"]].append(row["from"])
    tmap = [
        {
            "meta": {"map": folder.name, "node": n["node"], "pointset": folder.name},
            "node": {
                "name": n["node"],
                "pose": {
                    "position": {"x": float(n["x"]), "y": float(n["y"]), "z": 0.0},
                    "orientation": {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0},
                },
                "edges": [
                    {"edge_id": f"{n['node']}_{to}", "node": to, "action": "move_base"}
                    for to in successors[n["node"]]
                ],
            },
        }
        for n in nodes
    ]
    records = [
        _strands_record(row, rng)
        for row in csv.DictReader((folder / "traversals.csv").open(encoding="utf-8"))
    ]
    first = records[0]
    records.append({**first, "origin": "none", "edge_id": "none_" + str(first["target"])})
    order = rng.permutation(len(records))
    tmap_path, stats_path = root / f"{folder.name}.tmap", root / f"{folder.name}_stats.jsonl"
    tmap_path.write_text(yaml.safe_dump(tmap), encoding="utf-8")
    stats_path.write_text("".join(json.dumps(records[i]) + "\n" for i in order), encoding="utf-8")
    return tmap_path, stats_path


def _strands_record(row: dict[str, str], rng: np.random.Generator) -> dict[str, object]:
    """The navigation statistics record of one traversals.csv row (unix-second starts)."""
    start, duration = float(row["start"]), float(row["duration_s"])
    finished = datetime.fromtimestamp(start + duration, ZoneInfo("UTC"))
    return {
        "origin": row["from"],
        "target": row["to"],
        "edge_id": f"{row['from']}_{row['to']}",
        "status": "success" if row["success"] == "1" else str(rng.choice(STRANDS_FAILURES)),
        "date_started": datetime.fromtimestamp(start, ZoneInfo("UTC")).isoformat(),
        "date_finished": finished.isoformat(),
        "operation_time": duration,
        "_meta": {"epoch": start, "inserted_at": finished.isoformat()},
    }
