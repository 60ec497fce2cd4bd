"""World folders: what load_world builds from a folder, the writer's round trips (Witham,
the synthetic world), check_world's report, the fingerprint, and the importers."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
import yaml
from world_folders import PEOPLE_CSV, write_folder

from chronoenv.data import (
    WorldFolderWarning,
    edge_id,
    export_world,
    load_world,
    read_world_folder,
    world_fingerprint,
    write_world_folder,
)
from chronoenv.data.importers import import_rmf, import_strands
from chronoenv.data.world_report import check_world


def test_the_triangle_world_has_both_directions_lengths_and_iso_times(tmp_path):
    world = load_world(write_folder(tmp_path))
    assert world.timezone == "Europe/London"
    assert world.nodes == ["Lab 1", "main_hall", "Room.2"]
    assert world.edges == [
        ("Lab 1", "main_hall"),
        ("Lab 1", "Room.2"),
        ("main_hall", "Lab 1"),
        ("main_hall", "Room.2"),
        ("Room.2", "main_hall"),
        ("Room.2", "Lab 1"),
    ]
    assert [world.length(e) for e in range(6)] == [3.0, 5.0, 3.0, 4.0, 4.0, 5.0]
    # 09:00+01:00 is 08:00 UTC, the unix time 1704096000.
    times, durations, success = world.traversal.samples(2, *world.span)
    assert times.tolist() == [1704096000.0] and durations.tolist() == [60.0]
    assert success.tolist() == [False]
    assert world.span == (1704096000.0, 1704106800.0)


def test_people_observations_hold_for_one_and_a_half_intervals(tmp_path):
    people = PEOPLE_CSV + "1704099600,Lab 1,5\n1704103200,Lab 1,1\n1704099600,Room.2,1\n"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WorldFolderWarning)
        world = load_world(write_folder(tmp_path, people_csv=people), split=0.5)
    lab = world.people_table.values[0]
    clock = world.clock.times
    # Reference by hand: 08:00 -> 2, 08:01 -> 0 (until 09:00), 09:00 -> 5, 10:00 -> 1.
    expected = np.select(
        [clock < 1704096060, clock < 1704099600, clock < 1704103200], [2.0, 0.0, 5.0], 1.0
    )
    np.testing.assert_array_equal(lab, expected)
    assert (world.people_table.values[1] == 0).all()  # main_hall never observed


def test_tasks_settings_and_defaults(tmp_path):
    toml = 'format = 1\nname = "t"\n[tasks]\nstart_node = "Room.2"\ngoal_nodes = ["Lab 1"]\n'
    parts = read_world_folder(write_folder(tmp_path, world_toml=toml)).parts
    assert parts.tasks.start_node == "Room.2" and parts.tasks.goal_nodes == ("Lab 1",)
    assert parts.tasks.terminal_nodes is None and parts.timezone == "UTC"


def test_edge_ids_and_the_check_report(tmp_path):
    assert edge_id("Lab 1", "main_hall") == "Lab 1--main_hall"
    report = check_world(write_folder(tmp_path))
    text = report.text()
    assert report.attempts == 4 and len(report.edges_without_data) == 2
    assert "3 nodes, 3 edges.csv rows = 6 directed edges" in text
    # 08:00 UTC in January is 08:00 in London; the last attempt at 10:00.
    assert "4 attempts from 2024-01-01 08:00+00:00 to 2024-01-01 10:00+00:00" in text
    assert "Lab 1--main_hall" in text and "100.0 %" in text and "edges with no data: 2" in text
    assert "people: none" in text


def test_the_fingerprint_follows_the_content_read(tmp_path):
    folder = write_folder(tmp_path)
    first = world_fingerprint(folder)
    (folder / "notes.txt").write_text("not part of the world")
    assert world_fingerprint(folder) == first
    text = (folder / "traversals.csv").read_text()
    (folder / "traversals.csv").write_text(text.replace("6.5", "6.75"))
    assert world_fingerprint(folder) != first


def test_a_written_folder_reads_back_the_same_parts(tmp_path):
    read = read_world_folder(write_folder(tmp_path, people_csv=PEOPLE_CSV))
    out = write_world_folder(read.parts, tmp_path / "copy")
    again = read_world_folder(out).parts
    assert again.nodes == read.parts.nodes and again.corridors == read.parts.corridors
    for column in ("start", "duration", "success"):
        np.testing.assert_array_equal(
            getattr(again.traversals, column), getattr(read.parts.traversals, column)
        )
    np.testing.assert_array_equal(again.people.count, read.parts.people.count)
    with pytest.raises(FileExistsError, match="copy exists"):
        write_world_folder(read.parts, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy", "world"]  # no temp left


def test_witham_exports_and_loads_back_to_the_same_world(tmp_path, datasets):
    from chronoenv.data.recorded_worlds import witham_world

    recorded = witham_world(datasets)
    loaded = load_world(export_world("witham", tmp_path / "witham", data=datasets))
    assert loaded.edges == recorded.edges and loaded.nodes == recorded.nodes
    assert [loaded.length(e) for e in range(len(loaded.edges))] == [
        recorded.length(e) for e in range(len(recorded.edges))
    ]
    assert (loaded.span, loaded.split_time) == (recorded.span, recorded.split_time)
    assert loaded.timezone == "Europe/London"
    for e in range(len(recorded.edges)):
        for a, b in zip(
            loaded.traversal.samples(e, *loaded.span),
            recorded.traversal.samples(e, *recorded.span),
            strict=True,
        ):
            np.testing.assert_array_equal(a, b)
    assert_same_traversals(loaded, recorded, *random_queries(recorded, 0, 3000)[:2])


def random_queries(world, seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(edges, times, nodes): n random act-part queries of `world`."""
    rng = np.random.default_rng(seed)
    edges = rng.integers(0, len(world.edges), n)
    times = rng.uniform(*world.act_span, n)
    return edges, times, rng.integers(0, len(world.nodes), n)


def assert_same_traversals(loaded, reference, edges, times) -> None:
    for a, b in zip(
        loaded.traverse(edges, times, np.random.default_rng(1)),
        reference.traverse(edges, times, np.random.default_rng(1)),
        strict=True,
    ):
        np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_the_synthetic_world_exports_and_loads_back_as_the_same_truth(tmp_path):
    from chronoenv.data.synthetic import default_world
    from chronoenv.data.synthetic_person import synthetic_person_presence

    built = default_world()
    loaded = load_world(export_world("synthetic", tmp_path / "synthetic"))
    assert (loaded.edges, loaded.nodes, loaded.name) == (built.edges, built.nodes, built.name)
    assert (loaded.span, loaded.split_time) == (built.span, built.split_time)
    assert [loaded.length(e) for e in range(len(loaded.edges))] == [
        built.length(e) for e in range(len(built.edges))
    ]
    for e in range(len(built.edges)):  # the learn part the models see: doors applied alike
        for a, b in zip(loaded.edge_samples(e), built.edge_samples(e), strict=True):
            np.testing.assert_array_equal(a, b)
    edges, times, nodes = random_queries(built, 4, 5000)
    assert_same_traversals(loaded, built, edges, times)
    np.testing.assert_array_equal(loaded.door_open(edges, times), built.door_open(edges, times))
    np.testing.assert_array_equal(loaded.people(nodes, times), built.people(nodes, times))
    np.testing.assert_array_equal(
        synthetic_person_presence(loaded, 3), synthetic_person_presence(built, 3)
    )
    truth = read_world_folder(tmp_path / "synthetic").parts.truth
    assert (truth.generator, truth.person) == ("synthetic", "synthetic")


def test_a_folder_without_truth_takes_the_split_of_world_toml(tmp_path):
    toml = 'format = 1\nname = "t"\nsplit = 2024-01-01T09:30:00+00:00\n'
    world = load_world(write_folder(tmp_path, world_toml=toml))
    assert world.split_time == 1704101400.0


def building_files(tmp_path):
    """One building as a STRANDS map + stats, and as a CSV folder (both written here)."""
    positions = {"Charging Point": (0.0, 0.0), "Door_1": (4.0, 0.0), "Desk.A": (4.0, 3.0)}
    links = [("Charging Point", "Door_1"), ("Door_1", "Desk.A"), ("Desk.A", "Charging Point")]
    tmap = [
        {
            "meta": {"map": "office", "node": name},
            "node": {
                "name": name,
                "pose": {"position": {"x": x, "y": y, "z": 0.0}},
                "edges": [
                    {"edge_id": f"{a}_{b}", "node": b, "action": "move_base"}
                    for a, b in [*links, *[(b, a) for a, b in links]]
                    if a == name
                ],
            },
        }
        for name, (x, y) in positions.items()
    ]
    (tmp_path / "office.tmap").write_text(yaml.safe_dump(tmap))
    rng = np.random.default_rng(3)
    rows = []
    for i in range(40):
        a, b = links[i % 3] if i % 2 else links[i % 3][::-1]
        start = 1404836638.0 + 997.0 * i
        ok = bool(rng.random() < 0.8)
        duration = float(np.round(rng.uniform(5, 60), 3))
        rows.append((start, a, b, duration, ok))
    stats = [
        {
            "origin": a,
            "target": b,
            "edge_id": f"{a}_{b}",
            "status": "success" if ok else "failed",
            "date_started": "ignored",
            "date_finished": "ignored",
            "operation_time": d,
            "_meta": {"epoch": t},
        }
        for t, a, b, d, ok in reversed(rows)
    ]
    (tmp_path / "stats.jsonl").write_text("\n".join(json.dumps(r) for r in stats) + "\n")
    csv_folder = tmp_path / "csv"
    csv_folder.mkdir()
    (csv_folder / "world.toml").write_text('format = 1\nname = "office"\n')
    (csv_folder / "nodes.csv").write_text(
        "node,x,y\n" + "".join(f"{n},{x},{y}\n" for n, (x, y) in positions.items())
    )
    (csv_folder / "edges.csv").write_text("from,to\n" + "".join(f"{a},{b}\n" for a, b in links))
    (csv_folder / "traversals.csv").write_text(
        "start,from,to,duration_s,success\n"
        + "".join(f"{t},{a},{b},{d},{int(ok)}\n" for t, a, b, d, ok in rows)
    )
    return tmp_path / "office.tmap", tmp_path / "stats.jsonl", csv_folder


def test_a_strands_map_and_stats_load_like_the_same_building_in_csv(tmp_path):
    tmap, stats, csv_folder = building_files(tmp_path)
    imported = load_world(import_strands(tmap, stats, out=tmp_path / "imported"))
    from_csv = load_world(csv_folder)
    # The same edges by name (the map lists each node's edges in its own order).
    assert sorted(imported.edges) == sorted(from_csv.edges) and imported.nodes == from_csv.nodes
    assert (imported.span, imported.split_time) == (from_csv.span, from_csv.split_time)
    in_csv = [from_csv.edge_index[edge] for edge in imported.edges]
    assert [imported.length(e) for e in range(6)] == [from_csv.length(e) for e in in_csv]
    assert math.isclose(imported.length(imported.edge_index[("Desk.A", "Charging Point")]), 5.0)
    for e, c in enumerate(in_csv):
        for a, b in zip(
            imported.traversal.samples(e, *imported.span),
            from_csv.traversal.samples(c, *from_csv.span),
            strict=True,
        ):
            np.testing.assert_array_equal(a, b)
    edges = np.arange(6).repeat(50)
    times = np.linspace(*imported.act_span, 300, endpoint=False)
    for a, b in zip(
        imported.traverse(edges, times, np.random.default_rng(2)),
        from_csv.traverse(np.array(in_csv)[edges], times, np.random.default_rng(2)),
        strict=True,
    ):
        np.testing.assert_array_equal(a, b)


def test_strands_stats_as_a_json_array_equal_json_lines(tmp_path):
    tmap, stats, _ = building_files(tmp_path)
    records = [json.loads(line) for line in stats.read_text().splitlines()]
    (tmp_path / "stats.json").write_text(json.dumps(records))
    a = read_world_folder(import_strands(tmap, stats, out=tmp_path / "a")).parts.traversals
    b = read_world_folder(import_strands(tmap, tmp_path / "stats.json", out=tmp_path / "b"))
    np.testing.assert_array_equal(a.start, b.parts.traversals.start)
    assert a.origin == b.parts.traversals.origin


def test_an_rmf_nav_graph_becomes_a_map_waiting_for_its_log(tmp_path):
    graph = {
        "building_name": "depot",
        "levels": {
            "L1": {
                "vertices": [
                    [0.0, 0.0, {"name": "dock"}],
                    [6.0, 8.0, {"name": ""}],
                    [6.0, 0.0, {}],
                ],
                "lanes": [[0, 1, {}], [1, 0, {}], [1, 2, {"bidirectional": True}], [2, 0, {}]],
            }
        },
    }
    (tmp_path / "nav.yaml").write_text(yaml.safe_dump(graph))
    folder = import_rmf(tmp_path / "nav.yaml", out=tmp_path / "depot")
    parts = read_world_folder(folder, allow_empty_log=True).parts
    assert parts.name == "depot" and list(parts.nodes) == ["dock", "L1#1", "L1#2"]
    assert parts.edges == [
        ("dock", "L1#1"),
        ("L1#1", "dock"),
        ("L1#1", "L1#2"),
        ("L1#2", "L1#1"),
        ("L1#2", "dock"),
    ]
    assert [c.oneway for c in parts.corridors] == [False, False, True]
    assert [c.length_m for c in parts.corridors] == [10.0, 8.0, 6.0]
    assert "no attempts yet" in check_world(folder).text()


def test_iso_times_parsed_as_one_array_equal_datetime_fromisoformat(tmp_path):
    from datetime import UTC, datetime, timedelta

    rng = np.random.default_rng(5)
    moments = [
        datetime(2023, 1, 1, tzinfo=UTC) + timedelta(seconds=float(s))
        for s in rng.uniform(0, 4e7, 200).round(3)
    ]
    offsets = ["Z", "+01:00", "-05:30", "+00:00", "+13:45"]
    cells = [
        m.strftime("%Y-%m-%dT%H:%M:%S.%f")[: 19 + int(rng.integers(0, 8))].rstrip(".")
        + offsets[i % 5]
        for i, m in enumerate(moments)
    ]
    cells += ["2024-01-01 09:00:00+01:00", "1704096000.5"]  # other spellings, cell by cell
    rows = "".join(f"{cell},Lab 1,main_hall,5,1\n" for cell in cells)
    folder = write_folder(tmp_path, traversals_csv="start,from,to,duration_s,success\n" + rows)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WorldFolderWarning)
        log = read_world_folder(folder).parts.traversals
    expected = [
        float(c) if c[0] != "2" else datetime.fromisoformat(c.replace("Z", "+00:00")).timestamp()
        for c in cells
    ]
    assert log.start.tolist() == sorted(expected)


def test_people_csv_rows_are_every_node_bin_by_bin_over_the_span():
    from chronoenv.data.synthetic import synthetic_world
    from chronoenv.data.world_write import parts_of_world

    world = synthetic_world(n_rooms=3, weeks=2, learn_weeks=1)
    table = world.people_table
    expected = [
        (time, str(node), table.values[n, b])
        for b, time in enumerate(table.grid.times)
        if world.span[0] <= time < world.span[1]
        for n, node in enumerate(world.nodes)
    ]
    people = parts_of_world(world).people
    assert list(zip(people.time, people.node, people.count, strict=True)) == expected


def test_the_edge_order_without_a_graph_is_networkx_order():
    import networkx as nx

    from chronoenv.data.world_folder import Corridor, map_edges, map_graph

    rng = np.random.default_rng(2)
    for _ in range(50):
        names = [f"n{i}" for i in rng.permutation(8)]
        nodes = {name: (float(i), 0.0) for i, name in enumerate(names)}
        pairs = {tuple(rng.choice(names, 2, replace=False)) for _ in range(12)}
        corridors = [Corridor(a, b, 1.0, oneway=bool(rng.random() < 0.4)) for a, b in pairs]
        graph = nx.DiGraph()  # as map_graph builds it: nodes, then each corridor's edges
        graph.add_nodes_from(nodes)
        for corridor in corridors:
            graph.add_edges_from(corridor.directed)
        assert map_edges(nodes, corridors) == list(graph.edges)
        assert map_edges(nodes, corridors) == list(map_graph(nodes, corridors).edges)


def test_a_synthetic_world_folder_reads_back_its_truth_tables_in_edge_order(tmp_path):
    from chronoenv.data.synthetic import synthetic_world
    from chronoenv.data.world_write import synthetic_parts

    world = synthetic_world(n_rooms=3, weeks=2, learn_weeks=1)
    read = read_world_folder(write_world_folder(synthetic_parts(world), tmp_path / "w"))
    assert read.parts.edges == [(str(u), str(v)) for u, v in world.edges]
    truth = read.parts.truth
    np.testing.assert_array_equal(
        truth.success_probability, world.traversal.success_probability.values
    )
    np.testing.assert_array_equal(truth.mean_duration, world.traversal.mean_duration.values)
    np.testing.assert_array_equal(truth.door_of_edge, world.doors.of_edge)
