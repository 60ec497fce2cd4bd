"""`compare --agents` checks each agent before the sweep: its world config and spaces
against the env it will act in (another seed: a line in summary.md), finite weights and a
policy size bounded from the sidecar before the policy is built."""

from __future__ import annotations

import io
import json
import shutil
import time
import tracemalloc
import zipfile

import pytest

pytest.importorskip("sb3_contrib")
import torch
from tiny_agents import tiny_agent

from chronoenv.app.compare.comparison import Comparison, run_comparison
from chronoenv.app.compare.specs import WorldSpec
from chronoenv.app.compare.store import TRIALS_FILE
from planners.rl import load_agent
from planners.rl.algorithms import MAX_POLICY_WEIGHTS
from tests.hostile.test_read_back import encrypted_flag

SMALL = {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}


def trained(folder, world_options):
    return tiny_agent(folder, world_options=world_options)


@pytest.fixture(scope="module")
def agent(tmp_path_factory):
    return trained(tmp_path_factory.mktemp("small"), SMALL)


def compare(agent_dir, out, world_options=SMALL):
    comparison = Comparison(
        world=WorldSpec("synthetic", world_options),
        tasks=["nav"],
        models=[],
        seeds=1,
        episodes=1,
        agents=[str(agent_dir)],
    )
    return run_comparison(comparison, out, n_jobs=1, progress=False, render=False, log=str)


def copy_of(agent, folder):
    target = folder / "copy"
    shutil.copytree(agent, target)
    return target


def test_an_agent_of_another_world_config_stops_compare_before_the_sweep(agent, tmp_path):
    other = {**SMALL, "n_rooms": 5}
    with pytest.raises(
        ValueError, match=rf"^--agents {agent}: trained on world_options .*'n_rooms': 4"
    ) as err:
        compare(agent, tmp_path, other)
    assert "\n" not in str(err.value)
    assert not (tmp_path / TRIALS_FILE).exists()


def test_an_agent_of_another_world_seed_is_a_line_of_summary_md(tmp_path_factory, tmp_path):
    seeded = trained(tmp_path_factory.mktemp("seed1"), {**SMALL, "seed": 1})
    result = compare(seeded, tmp_path)
    line = f"agent {seeded} was trained on world seed 1, compared on seed 0"
    assert line in result.notes
    assert line in (tmp_path / "summary.md").read_text()
    assert not any("seed" in n for n in compare(seeded, tmp_path / "b", {**SMALL, "seed": 1}).notes)


def test_an_agent_of_the_same_world_has_no_note(agent, tmp_path):
    assert not any("trained on" in n for n in compare(agent, tmp_path).notes)


def test_compare_loads_each_agent_once_for_its_check_and_its_rows(agent, tmp_path, monkeypatch):
    import planners.rl

    loads = []

    def counted(path, *args, **kwargs):
        loads.append(path)
        return load_agent(path, *args, **kwargs)

    monkeypatch.setattr(planners.rl, "load_agent", counted)
    result = compare(agent, tmp_path)
    assert loads == [agent / "agent"]
    label = f"agent(dir={agent.name!r})"  # the row's label: the spec {"name", "dir"}
    assert [row.trials for s in result.summaries for row in s.rows if row.model == label] == [1]


def with_weights(agent, folder, change):
    target = copy_of(agent, folder)
    archive = target / "agent.zip"
    with zipfile.ZipFile(archive) as source:
        members = {info.filename: source.read(info) for info in source.infolist()}
    weights = torch.load(io.BytesIO(members["policy.pth"]), weights_only=True)
    change(weights)
    buffer = io.BytesIO()
    torch.save(weights, buffer)
    members["policy.pth"] = buffer.getvalue()
    with zipfile.ZipFile(archive, "w") as sink:
        for name, data in members.items():
            sink.writestr(name, data)
    return target


def test_nan_weights_are_refused_before_the_sweep_naming_the_file(agent, tmp_path):
    def poison(weights):
        next(iter(weights.values())).view(-1)[0] = float("nan")

    target = with_weights(agent, tmp_path, poison)
    with pytest.raises(
        ValueError, match=rf"^--agents {target}: .*agent\.zip: its weight .* non-finite"
    ):
        compare(target, tmp_path / "out")
    assert not (tmp_path / "out" / TRIALS_FILE).exists()


def test_a_huge_net_arch_is_refused_before_the_policy_is_built(agent, tmp_path):
    target = copy_of(agent, tmp_path)
    sidecar = target / "agent.json"
    record = json.loads(sidecar.read_text())
    record["algo_kwargs"]["policy_kwargs"] = {"net_arch": [60_000, 60_000]}  # 14.5 GB in float32
    sidecar.write_text(json.dumps(record))
    tracemalloc.start()
    start = time.perf_counter()
    with pytest.raises(
        ValueError, match=rf"agent\.json: net_arch .* over the cap of {MAX_POLICY_WEIGHTS}"
    ):
        load_agent(target)
    assert time.perf_counter() - start < 30 and tracemalloc.get_traced_memory()[1] < 500 * 2**20
    tracemalloc.stop()
    record["algo_kwargs"]["policy_kwargs"] = {"net_arch": [64, "wide"]}
    sidecar.write_text(json.dumps(record))
    with pytest.raises(ValueError, match="is not a list of layer widths"):
        load_agent(target)


def test_the_encrypted_flag_in_an_agent_archive_is_a_value_error(agent, tmp_path):
    target = copy_of(agent, tmp_path)
    encrypted_flag(target / "agent.zip")
    with pytest.raises(ValueError, match=r"agent\.zip: .*is encrypted"):
        load_agent(target)
