"""Hostile agent files: `load_agent` never unpickles, so a crafted archive cannot run code;
every damaged archive or sidecar gives a ValueError naming the file."""

from __future__ import annotations

import base64
import json
import pickle
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from chronoenv.envs import ENV_IDS
from planners.rl import load_agent, train_agent
from planners.rl import train as train_module

NAV = ENV_IDS[0]
SMALL_OFFICE = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}}
TINY_PPO = {"n_steps": 64, "batch_size": 32, "n_epochs": 1}


class CreatesFile:
    """Unpickling it opens (so creates) `path`: the payload a crafted archive carries."""

    def __init__(self, path: Path):
        self.path = str(path)

    def __reduce__(self):
        return open, (self.path, "w")


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    """A genuine PPO agent (64 steps on the small office) saved as agent.zip + agent.json."""
    path = tmp_path_factory.mktemp("agent") / "agent"
    train_agent(
        NAV, "ppo", 64, "hist", SMALL_OFFICE, progress=False, save_path=path, algo_kwargs=TINY_PPO
    )
    return path


def copy_agent(saved: Path, folder: Path, replace: dict[str, bytes]) -> Path:
    """The saved agent copied into `folder` with the archive members of `replace` swapped."""
    target = folder / "agent"
    with (
        zipfile.ZipFile(saved.with_suffix(".zip")) as source,
        zipfile.ZipFile(target.with_suffix(".zip"), "w") as sink,
    ):
        for info in source.infolist():
            sink.writestr(info.filename, replace.get(info.filename, source.read(info)))
    target.with_suffix(".json").write_bytes(saved.with_suffix(".json").read_bytes())
    return target


def serialized(payload: object) -> dict:
    """An SB3 "data" entry that SB3's loader unpickles (cloudpickle, base64)."""
    return {
        ":type:": "<class 'object'>",
        ":serialized:": base64.b64encode(pickle.dumps(payload)).decode(),
    }


def test_a_crafted_data_member_is_never_unpickled(saved, tmp_path):
    from stable_baselines3 import PPO

    marker = tmp_path / "pwned"
    with zipfile.ZipFile(saved.with_suffix(".zip")) as archive:
        data = json.loads(archive.read("data"))
    data["hostile"] = serialized(CreatesFile(marker))
    crafted = copy_agent(saved, tmp_path, {"data": json.dumps(data).encode()})
    # The archive is a real attack: SB3's own loader runs the payload ...
    PPO.load(crafted.with_suffix(".zip"), device="cpu")
    assert marker.exists()
    marker.unlink()
    # ... load_agent reads only the weights: the agent loads and nothing ran.
    loaded = load_agent(crafted)
    assert not marker.exists()
    assert loaded.record.algo == "ppo"


def test_a_pickle_in_place_of_the_weights_is_refused_without_running(saved, tmp_path):
    marker = tmp_path / "pwned"
    crafted = copy_agent(
        saved, tmp_path, {"policy.pth": pickle.dumps(CreatesFile(marker), protocol=2)}
    )
    with pytest.raises(ValueError, match=r"agent\.zip: policy\.pth is not a file of weights"):
        load_agent(crafted)
    assert not marker.exists()


def test_a_torch_file_of_objects_is_refused_without_running(saved, tmp_path):
    import io

    import torch

    marker = tmp_path / "pwned"
    buffer = io.BytesIO()
    torch.save({"weight": CreatesFile(marker)}, buffer)
    crafted = copy_agent(saved, tmp_path, {"policy.pth": buffer.getvalue()})
    with pytest.raises(ValueError, match="is not a file of weights"):
        load_agent(crafted)
    assert not marker.exists()


def test_damaged_archives_raise_value_errors_naming_the_file(saved, tmp_path):
    not_zip = copy_agent(saved, tmp_path, {})
    not_zip.with_suffix(".zip").write_bytes(b"PK\x03\x04 but not a zip")
    with pytest.raises(ValueError, match=r"agent\.zip: not a readable agent archive"):
        load_agent(not_zip)

    with zipfile.ZipFile(not_zip.with_suffix(".zip"), "w") as archive:
        archive.writestr("data", "{}")
    with pytest.raises(ValueError, match=r"agent\.zip: no 'policy\.pth' in the archive"):
        load_agent(not_zip)


def test_an_inflating_member_is_refused_by_its_size(saved, tmp_path, monkeypatch):
    monkeypatch.setattr(train_module, "POLICY_BYTES_MAX", 1000)
    with pytest.raises(ValueError, match="over the cap of 1000"):
        load_agent(saved)


def test_weights_of_another_policy_do_not_load(saved, tmp_path):
    import io

    import torch

    buffer = io.BytesIO()
    torch.save({"not_a_layer.weight": torch.zeros(3)}, buffer)
    crafted = copy_agent(saved, tmp_path, {"policy.pth": buffer.getvalue()})
    with pytest.raises(ValueError, match="do not fit the ppo policy"):
        load_agent(crafted)


def test_a_sidecar_naming_a_module_as_env_id_is_refused(saved, tmp_path):
    crafted = copy_agent(saved, tmp_path, {})
    sidecar = crafted.with_suffix(".json")
    record = json.loads(sidecar.read_text())
    record["env_id"] = "os:system"  # gym.make would import the module before the id
    sidecar.write_text(json.dumps(record))
    with pytest.raises(ValueError, match="unknown env id 'os:system'"):
        load_agent(crafted)


def test_an_interrupted_save_leaves_the_previous_agent(saved, tmp_path, monkeypatch):
    from planners.rl import read_record, save_agent
    from planners.rl.train import _untrained_model

    target = copy_agent(saved, tmp_path, {})
    before = target.with_suffix(".zip").read_bytes()
    model, _ = _untrained_model(read_record(target), target.with_suffix(".json"))

    def crash(path, *args, **kwargs):
        Path(path).write_bytes(b"half")
        raise KeyboardInterrupt

    monkeypatch.setattr(model, "save", crash)
    with pytest.raises(KeyboardInterrupt):
        save_agent(model, target, read_record(target))
    assert target.with_suffix(".zip").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["agent.json", "agent.zip"]


def edit_sidecar(saved: Path, folder: Path, text: str | bytes) -> Path:
    crafted = copy_agent(saved, folder, {})
    sidecar = crafted.with_suffix(".json")
    if isinstance(text, str):
        sidecar.write_text(text)
    else:
        sidecar.write_bytes(text)
    return crafted


def test_a_sidecar_nested_too_deep_is_a_value_error(saved, tmp_path):
    crafted = edit_sidecar(saved, tmp_path, "[" * 100_000 + "]" * 100_000)
    with pytest.raises(ValueError, match=r"agent\.json: not a training record: JSON nested"):
        load_agent(crafted)


def test_an_oversized_or_binary_sidecar_is_refused(saved, tmp_path):
    crafted = edit_sidecar(saved, tmp_path, " " * (2 << 20))
    with pytest.raises(ValueError, match=r"agent\.json: 2097152 bytes, over the 1048576"):
        load_agent(crafted)
    crafted = edit_sidecar(saved, tmp_path, b'{"env_id": "\xff\xfe"}')
    with pytest.raises(ValueError, match=r"agent\.json: not UTF-8 text"):
        load_agent(crafted)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("algo_kwargs", [1, 2]),
        ("env_config", "world"),
        ("timesteps", 1.5),
        ("seed", True),
        ("env_id", 7),
        ("flatten", 1),
        ("n_envs", False),
    ],
)
def test_sidecar_values_of_the_wrong_type_are_named(saved, tmp_path, key, value):
    record = json.loads(saved.with_suffix(".json").read_text())
    record[key] = value
    crafted = edit_sidecar(saved, tmp_path, json.dumps(record))
    with pytest.raises(ValueError, match=rf"training record key '{key}' must be a JSON"):
        load_agent(crafted)


def test_algorithm_arguments_that_do_not_build_the_model_are_a_value_error(saved, tmp_path):
    record = json.loads(saved.with_suffix(".json").read_text())
    record["algo_kwargs"]["policy_kwargs"] = {"no_such_layer_option": 3}
    crafted = edit_sidecar(saved, tmp_path, json.dumps(record))
    with pytest.raises(ValueError, match="algo_kwargs do not build a PPO"):
        load_agent(crafted)


def test_a_sidecar_asking_for_a_huge_world_is_refused_before_allocating(saved, tmp_path):
    record = json.loads(saved.with_suffix(".json").read_text())
    record["env_config"]["world_options"]["weeks"] = 10**6
    crafted = edit_sidecar(saved, tmp_path, json.dumps(record))
    with pytest.raises(ValueError, match="over the cap"):
        load_agent(crafted)
