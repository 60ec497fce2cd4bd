"""RL agents on the registered envs: the episode runner against a hand-stepped reference, the
training record, save/load, masks, the `chronoenv train` command, bad input, and a slow run
in which a trained agent beats the random policy."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from chronoenv.app.cli import main
from chronoenv.envs import ENV_IDS, ENV_TASKS
from chronoenv.utils.locks import LOCK_FILE
from planners.agents import NavigationAgent
from planners.rl import (
    RandomAgent,
    RLAgent,
    TrainingRecord,
    evaluate_agent,
    limited_torch_threads,
    load_agent,
    read_record,
    save_agent,
    summarize,
    train_agent,
    training_config,
)
from planners.rl.algorithms import DEFAULT_ALGO_KWARGS, check_action_space
from planners.rl.baselines import INFO_TERMINAL, PERSON_SEARCH, TASK_DAY, TOPO_NAV
from planners.rl.training_report import policy_summary
from planners.td_dijkstra import TimeDependentPlanner

SMALL_OFFICE = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}}
PREDICTOR = "hist"  # fits in milliseconds
NAV, TERMINAL, SEARCH, DAY = TOPO_NAV, INFO_TERMINAL, PERSON_SEARCH, TASK_DAY
# One PPO rollout and update of 64 steps: enough to build, train and save a real model.
TINY = {
    "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1},
    "maskable_ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1},
    "dqn": {"learning_starts": 16, "batch_size": 16},
}


def small_config(**extra) -> dict:
    return {**SMALL_OFFICE, "predictor": PREDICTOR, **extra}


def nav_agent(model, **kwargs) -> RLAgent:
    """The RLAgent of a model `train_agent` trained on the small office's flat observations."""
    space = gym.make(NAV, config=small_config()).observation_space
    return RLAgent(model, flatten_from=space, **kwargs)


@pytest.fixture(scope="module")
def tiny_models():
    """A model per algorithm on the small office, trained for 64 steps."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("sb3_contrib")
    return {
        algo: train_agent(
            NAV, algo, 64, PREDICTOR, SMALL_OFFICE, seed=3, progress=False, algo_kwargs=kwargs
        )
        for algo, kwargs in TINY.items()
    }


def reference_episode(env, agent, seed):
    """A naive episode loop: (return, elapsed seconds, steps, success, masked actions,
    summed step durations, last info)."""
    obs, info = env.reset(seed=seed)
    start, total, steps, masked, durations = info["sim_time"], 0.0, 0, 0, 0.0
    while True:
        action = agent.act(obs, info)
        masked += int(info["action_mask"][action] == 0)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        durations += info["duration"]
        if terminated or truncated:
            success = info.get("is_success", terminated)
            return total, info["sim_time"] - start, steps, success, masked, durations, info


class FirstMaskedAction:
    """Takes a masked action where there is one (an invalid move), else the last valid."""

    def act(self, obs, info):
        mask = np.asarray(info["action_mask"])
        masked = np.flatnonzero(mask == 0)
        return int(masked[0]) if masked.size else int(np.flatnonzero(mask)[-1])


# The episode runner -------------------------------------------------------------------


def shift_bound_by_hand(terminal, start_time: float) -> float:
    """Per slot, the most mean people (over the slot's minutes) at any one place, summed."""
    settings, world = terminal.settings, terminal.world
    minutes = int(settings.slot_seconds // world.clock.step)
    total = 0.0
    for slot in range(settings.n_slots):
        t0 = start_time + slot * settings.slot_seconds
        times = [t0 + k * world.clock.step for k in range(minutes)]
        total += max(
            float(np.mean(world.people([node] * minutes, times)))
            for node in range(len(world.nodes))
        )
    return total


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_episodes_match_a_hand_stepped_loop(env_id):
    # Budgets under which some routes and searches fail and cost the whole budget.
    budget = {NAV: 600.0, SEARCH: 600.0}.get(env_id)
    config = small_config() if budget is None else small_config(time_budget=budget)
    seeds = range(5, 13)
    episodes = evaluate_agent(RandomAgent(11), env_id, config, seeds)
    env = gym.make(env_id, config=config)
    reference = RandomAgent(11)
    for seed, episode in zip(seeds, episodes, strict=True):
        total, elapsed, steps, success, masked, durations, info = reference_episode(
            env, reference, seed
        )
        assert episode["seed"] == seed
        assert episode["return"] == pytest.approx(total)
        assert episode["length"] == steps
        assert episode["success"] == success
        assert episode["invalid_actions"] == masked == 0
        # Elapsed time is the sum of the steps' durations.
        assert episode["elapsed"] == pytest.approx(elapsed) == pytest.approx(durations)
        if env_id == TERMINAL:
            assert episode["start_time"] in env.unwrapped.shift_starts
            bound = shift_bound_by_hand(env.unwrapped, episode["start_time"])
            assert episode["cost"] == pytest.approx(bound - total)
            assert episode["cost"] >= 0
        elif env_id == DAY:
            assert episode["cost"] == pytest.approx(info["missed_priority"] + info["day_fraction"])
        else:
            assert episode["cost"] == pytest.approx(elapsed if success else budget)
    if env_id in (NAV, SEARCH):
        assert {e["success"] for e in episodes} == {True, False}


def test_masked_actions_are_counted_and_cost_the_penalty():
    # From a room (one edge out of three slots) every step takes a masked slot: the robot
    # stays for wait_seconds (60 s = 1 minute of reward) and pays the penalty (1), until
    # the 1200 s budget truncates the episode after 20 steps.
    config = small_config(time_budget=1200.0, wait_seconds=60.0, goal_shaping=0.0)
    options = {"start_node": "Room0", "goal": "Room3"}
    (episode,) = evaluate_agent(FirstMaskedAction(), NAV, config, [0], options)
    assert episode["invalid_actions"] == episode["length"] == 20
    assert episode["return"] == pytest.approx(-20 * (1.0 + 1.0))
    assert episode["cost"] == pytest.approx(1200.0)
    assert not episode["success"]


class StartRecorder:
    """Acts as `agent` and keeps the (time, node, goal) each episode starts from."""

    def __init__(self, agent):
        self.agent, self.starts = agent, []

    def act(self, obs, info):
        if info["duration"] == 0:
            self.starts.append((info["sim_time"], int(obs["node"]), int(obs.get("goal", -1))))
        return self.agent.act(obs, info)


def daytime_options(world, n: int, seed: int = 0) -> list[dict]:
    """Weekday 10:00-15:00 starts (doors open) between two distinct random nodes."""
    rng = np.random.default_rng(seed)
    options = []
    for _ in range(n):
        start = world.split_time + rng.integers(0, 5) * 86400 + rng.uniform(10, 15) * 3600
        a, b = (world.nodes[int(i)] for i in rng.choice(len(world.nodes), 2, replace=False))
        options.append({"start_time": float(start), "start_node": a, "goal": b})
    return options


def test_a_planner_and_the_random_policy_meet_the_same_episodes():
    config = small_config(predictor="oracle")
    env = gym.make(NAV, config=config)
    world = env.unwrapped.world
    planner = NavigationAgent(TimeDependentPlanner(world, env.unwrapped.forecast))
    seeds = range(20, 28)
    options = daytime_options(world, len(seeds))
    planned, random = StartRecorder(planner), StartRecorder(RandomAgent(0))
    planned_episodes = evaluate_agent(planned, NAV, config, seeds, options)
    random_episodes = evaluate_agent(random, NAV, config, seeds, options)
    assert planned.starts == random.starts
    assert len(set(planned.starts)) == len(seeds)
    # Planning on the truth's expectation reaches every goal, much sooner than a random walk.
    assert all(e["success"] and e["invalid_actions"] == 0 for e in planned_episodes)
    planned_cost = summarize(planned_episodes)["cost"]
    assert planned_cost < 0.5 * summarize(random_episodes)["cost"]
    # The same agent seed and episode seeds give the same episodes again.
    assert evaluate_agent(RandomAgent(0), NAV, config, seeds, options) == random_episodes


def test_per_episode_options_reach_the_reset():
    config = small_config()
    world = gym.make(NAV, config=config).unwrapped.world
    start = float(world.split_time + 86400 + 10 * 3600)
    options = [
        {"start_time": start, "start_node": "Room0", "goal": "Corridor1"},
        {"start_time": start + 3600, "start_node": "Room3", "goal": "Corridor0"},
    ]
    recorder = StartRecorder(RandomAgent(0))
    evaluate_agent(recorder, NAV, config, [1, 2], options)
    expected = [
        (o["start_time"], world.node_index[o["start_node"]], world.node_index[o["goal"]])
        for o in options
    ]
    assert recorder.starts == expected
    # One dict applies to every episode.
    recorder = StartRecorder(RandomAgent(0))
    evaluate_agent(recorder, NAV, config, [1, 2], options[0])
    assert recorder.starts == [expected[0], expected[0]]


def test_summarize_averages_by_hand():
    episodes = [
        {"return": -1.0, "cost": 60.0, "length": 1, "success": True, "elapsed": 60.0,
         "invalid_actions": 0},
        {"return": -3.0, "cost": 600.0, "length": 4, "success": False, "elapsed": 180.0,
         "invalid_actions": 2},
    ]  # fmt: skip
    assert summarize(episodes) == {
        "episodes": 2,
        "return": -2.0,
        "cost": 330.0,
        "length": 2.5,
        "success": 0.5,
        "elapsed": 120.0,
        "invalid_actions": 1.0,
    }


def test_bad_evaluation_input_raises():
    config = small_config()
    with pytest.raises(ValueError, match="unknown env id"):
        evaluate_agent(RandomAgent(), "CartPole-v1", config, [0])
    with pytest.raises(ValueError, match="act"):
        evaluate_agent(object(), NAV, config, [0])
    with pytest.raises(ValueError, match="seeds is empty"):
        evaluate_agent(RandomAgent(), NAV, config, [])
    with pytest.raises(ValueError, match="every seed must be an integer"):
        evaluate_agent(RandomAgent(), NAV, config, [0.5])
    with pytest.raises(ValueError, match="2 dicts for 3 seeds"):
        evaluate_agent(RandomAgent(), NAV, config, [0, 1, 2], [None, None])
    with pytest.raises(ValueError, match="unknown config key"):
        evaluate_agent(RandomAgent(), NAV, {"bogus": 1}, [0])
    with pytest.raises(ValueError, match="action_mask"):
        RandomAgent().act({}, {})
    with pytest.raises(ValueError, match="allows no action"):
        RandomAgent().act({}, {"action_mask": np.zeros(3)})


def test_random_agent_picks_only_valid_actions_and_all_of_them():
    agent = RandomAgent(0)
    mask = np.array([0, 1, 0, 1, 1], dtype=np.int8)
    actions = [agent.act({}, {"action_mask": mask}) for _ in range(300)]
    assert set(actions) == {1, 3, 4}


# The training record ------------------------------------------------------------------


def test_training_record_round_trips_through_json():
    record = TrainingRecord(
        env_id=SEARCH,
        algo="dqn",
        predictor={"name": "hist", "bins": 24},
        env_config={**SMALL_OFFICE, "data_dir": Path("/data"), "max_steps": np.int64(50)},
        timesteps=128,
        seed=4,
        n_envs=2,
        algo_kwargs={"learning_starts": 16},
    )
    again = TrainingRecord.from_json(record.to_json())
    assert again.env_config == {**SMALL_OFFICE, "data_dir": "/data", "max_steps": 50}
    assert (again.env_id, again.algo, again.predictor) == (SEARCH, "dqn", record.predictor)
    assert (again.timesteps, again.seed, again.n_envs) == (128, 4, 2)
    assert again.algo_kwargs == {"learning_starts": 16}


def test_a_record_without_its_defaulted_keys_takes_the_defaults():
    good = json.loads(
        TrainingRecord(NAV, "ppo", "fremen", {"predictor": "fremen"}, 64, 0).to_json()
    )
    older = {k: v for k, v in good.items() if k not in ("n_envs", "algo_kwargs", "flatten")}
    record = TrainingRecord.from_json(json.dumps(older))
    assert (record.n_envs, record.algo_kwargs, record.flatten) == (1, {}, False)


def test_broken_training_records_name_the_file():
    good = json.loads(
        TrainingRecord(NAV, "ppo", "fremen", {"predictor": "fremen"}, 64, 0).to_json()
    )
    with pytest.raises(ValueError, match=r"agent\.json:3: not JSON"):
        TrainingRecord.from_json('{\n "algo": "ppo",\n oops}', "agent.json")
    with pytest.raises(ValueError, match=r"agent\.json: training record without the key 'seed'"):
        TrainingRecord.from_json(
            json.dumps({k: v for k, v in good.items() if k != "seed"}), "agent.json"
        )
    with pytest.raises(ValueError, match="unknown training record key 'colour'"):
        TrainingRecord.from_json(json.dumps({**good, "colour": 1}), "agent.json")
    with pytest.raises(ValueError, match=r"agent\.json: unknown algo 'a2c'"):
        TrainingRecord.from_json(json.dumps({**good, "algo": "a2c"}), "agent.json")
    with pytest.raises(ValueError, match="JSON object"):
        TrainingRecord.from_json("[1]", "agent.json")


def test_a_record_with_objects_json_cannot_hold_is_refused():
    from chronoenv.data.synthetic import synthetic_world

    world = synthetic_world(n_rooms=1, weeks=2, learn_weeks=1)
    record = TrainingRecord(NAV, "ppo", "fremen", {"world": world}, 64, 0)
    with pytest.raises(ValueError, match="env_config cannot be saved"):
        record.to_json()


# Training, saving and loading ---------------------------------------------------------


@pytest.mark.parametrize("algo", list(TINY))
def test_save_and_load_give_the_same_model_and_actions(algo, tiny_models, tmp_path):
    model = tiny_models[algo]
    record = TrainingRecord(NAV, algo, PREDICTOR, small_config(), 64, 3, 1, TINY[algo], True)
    archive, sidecar = save_agent(model, tmp_path / "run" / "agent", record)
    assert archive == tmp_path / "run" / "agent.zip" and archive.is_file()
    assert sidecar == tmp_path / "run" / "agent.json"
    loaded = load_agent(archive, deterministic=True)  # with or without ".zip"
    assert not load_agent(archive).agent.deterministic  # TopoNav agents sample by default
    assert loaded.record == record
    assert type(loaded.agent.model) is type(model)
    before, after = model.policy.state_dict(), loaded.agent.model.policy.state_dict()
    assert before.keys() == after.keys()
    assert all(np.array_equal(before[k].numpy(), after[k].numpy()) for k in before)
    env = gym.make(NAV, config=small_config())
    original, walker = nav_agent(model), RandomAgent(1)
    obs, info = env.reset(seed=9)
    for _ in range(60):
        assert loaded.agent.act(obs, info) == original.act(obs, info)
        obs, _, terminated, truncated, info = env.step(walker.act(obs, info))
        if terminated or truncated:
            obs, info = env.reset()


def test_an_agent_loads_from_its_out_directory_or_its_record_as_from_its_path(
    tiny_models, tmp_path
):
    model = tiny_models["maskable_ppo"]
    record = TrainingRecord(NAV, "maskable_ppo", PREDICTOR, small_config(), 64, 3)
    save_agent(model, tmp_path / "agent", record)
    expected = model.policy.state_dict()
    for given in (tmp_path, tmp_path / "agent.json", str(tmp_path / "agent")):
        loaded = load_agent(given)
        assert loaded.record == record == read_record(given)
        weights = loaded.agent.model.policy.state_dict()
        assert all(np.array_equal(weights[k].numpy(), expected[k].numpy()) for k in expected)
    with pytest.raises(FileNotFoundError, match="no training record"):
        load_agent(tmp_path / "evaluation.json")


def test_train_agent_saves_what_it_trained(tmp_path):
    pytest.importorskip("stable_baselines3")
    model = train_agent(
        SEARCH,
        "ppo",
        64,
        {"name": "hist", "bins": 12},
        SMALL_OFFICE,
        seed=2,
        n_envs=2,
        progress=False,
        save_path=tmp_path / "agent",
        algo_kwargs={"n_steps": 32, "batch_size": 32, "n_epochs": 1},
    )
    assert model.n_envs == 2 and model.num_timesteps == 64
    record = read_record(tmp_path / "agent.zip")
    assert record.env_config == {**SMALL_OFFICE, "predictor": {"name": "hist", "bins": 12}}
    assert (record.env_id, record.algo, record.timesteps, record.seed, record.n_envs) == (
        SEARCH,
        "ppo",
        64,
        2,
        2,
    )
    assert record.algo_kwargs == {"n_steps": 32, "batch_size": 32, "n_epochs": 1}


@pytest.mark.parametrize(
    ("algo", "algo_kwargs", "steps"),
    [
        ("ppo", {"n_steps": 16, "batch_size": 48, "n_epochs": 1}, 144),  # 3 rollouts of 48
        ("dqn", {"learning_starts": 4, "train_freq": 4}, 108),  # 9 collections of 12
    ],
)
def test_the_progress_bar_counts_to_the_steps_training_takes(algo, algo_kwargs, steps, capsys):
    pytest.importorskip("stable_baselines3")
    kwargs = {"n_envs": 3, "algo_kwargs": algo_kwargs}
    model = train_agent(NAV, algo, 100, PREDICTOR, SMALL_OFFICE, progress=True, **kwargs)
    assert model.num_timesteps == steps
    assert f"{steps}/{steps}" in capsys.readouterr().err


def test_maskable_agent_takes_only_the_one_action_a_mask_allows(tiny_models):
    agent = nav_agent(tiny_models["maskable_ppo"])
    assert agent.uses_masks and not nav_agent(tiny_models["ppo"]).uses_masks
    env = gym.make(NAV, config=small_config())
    obs, info = env.reset(seed=0)
    n = env.action_space.n
    for k in range(n):
        only_k = np.zeros(n, dtype=np.int8)
        only_k[k] = 1
        assert agent.act(obs, {**info, "action_mask": only_k}) == k


def test_maskable_agent_never_takes_a_masked_action_in_episodes(tiny_models):
    agent = nav_agent(tiny_models["maskable_ppo"], deterministic=False)
    episodes = evaluate_agent(agent, NAV, small_config(time_budget=1200.0), range(6))
    assert sum(e["length"] for e in episodes) > 50
    assert all(e["invalid_actions"] == 0 for e in episodes)


def test_a_sampling_agent_draws_the_policys_probabilities_from_its_seed(tiny_models):
    import torch

    model = tiny_models["maskable_ppo"]
    env = gym.make(NAV, config=small_config())
    obs, info = env.reset(seed=4)
    flat = gym.spaces.flatten(env.observation_space, obs)
    with torch.no_grad():
        tensor, _ = model.policy.obs_to_tensor(flat)
        probabilities = (
            model.policy.get_distribution(tensor, action_masks=info["action_mask"])
            .distribution.probs[0]
            .numpy()
        )
    agent = nav_agent(model, deterministic=False, seed=5)
    draws = np.array([agent.act(obs, info) for _ in range(4000)])
    frequencies = np.bincount(draws, minlength=probabilities.size) / draws.size
    np.testing.assert_allclose(frequencies, probabilities, atol=0.03)
    assert np.all(frequencies[np.asarray(info["action_mask"]) == 0] == 0)
    again = nav_agent(model, deterministic=False, seed=5)
    assert [again.act(obs, info) for _ in range(50)] == draws[:50].tolist()


@pytest.mark.parametrize(
    ("algo", "algo_kwargs", "message"),
    [
        ("maskable_ppo", {"learning_rate": "fast"}, r"\['learning_rate'\] must be a number or a"),
        ("maskable_ppo", {"n_steps": 0}, r"\['n_steps'\] must be at least 1, got 0"),
        ("ppo", {"batch_size": 1.5}, r"\['batch_size'\] must be an integer, got 1.5"),
        ("ppo", {"normalize_advantage": 1}, r"\['normalize_advantage'\] must be true or false"),
        ("dqn", {"train_freq": [4, "step"]}, "algo_kwargs do not build a DQN"),
        ("maskable_ppo", {"policy_kwargs": {"bogus": 1}}, "do not build a MaskablePPO"),
        ("ppo", {"policy_kwargs": {"net_arch": "x"}}, "algo_kwargs do not build a PPO"),
    ],
)
def test_algo_kwargs_sb3_would_fail_on_are_refused_before_training(algo, algo_kwargs, message):
    pytest.importorskip("sb3_contrib")
    with pytest.raises(ValueError, match=message):
        train_agent(NAV, algo, 64, PREDICTOR, SMALL_OFFICE, progress=False, algo_kwargs=algo_kwargs)


def test_bad_training_input_raises(tmp_path, tiny_models):
    with pytest.raises(ValueError, match="unknown algo 'a2c'"):
        train_agent(NAV, "a2c", 64, progress=False)
    with pytest.raises(ValueError, match="unknown env id 'CartPole-v1'"):
        train_agent("CartPole-v1", "ppo", 64, progress=False)
    with pytest.raises(ValueError, match="give it as the predictor argument"):
        training_config(NAV, {"predictor": "hist"})
    with pytest.raises(ValueError, match="env_config must be a dict"):
        training_config(NAV, ["world"])
    with pytest.raises(ValueError, match="timesteps must be a positive integer"):
        train_agent(NAV, "ppo", 0, PREDICTOR, SMALL_OFFICE, progress=False)
    with pytest.raises(ValueError, match="n_envs must be a positive integer"):
        train_agent(NAV, "ppo", 64, PREDICTOR, SMALL_OFFICE, n_envs=0, progress=False)
    with pytest.raises(ValueError, match="PPO has no argument 'n_stepz'"):
        train_agent(
            NAV, "ppo", 64, PREDICTOR, SMALL_OFFICE, progress=False, algo_kwargs={"n_stepz": 1}
        )
    with pytest.raises(ValueError, match=r"algo_kwargs\['seed'\] is set by train_agent"):
        train_agent(
            NAV, "ppo", 64, PREDICTOR, SMALL_OFFICE, progress=False, algo_kwargs={"seed": 1}
        )
    with pytest.raises(ValueError, match="unknown config key"):
        train_agent(NAV, "ppo", 64, PREDICTOR, {"bogus": 1}, progress=False)
    # Every chronoenv action space is Discrete; a continuous one is refused by name.
    with pytest.raises(ValueError, match="'dqn' needs a Discrete action space"):
        check_action_space("dqn", gym.spaces.Box(-1.0, 1.0, (2,)))
    record = TrainingRecord(NAV, "dqn", PREDICTOR, small_config(), 64, 3)
    with pytest.raises(ValueError, match="the model is a PPO"):
        save_agent(tiny_models["ppo"], tmp_path / "agent", record)
    assert not (tmp_path / "agent.zip").exists()
    with pytest.raises(FileNotFoundError, match="no training record"):
        load_agent(tmp_path / "agent")
    (tmp_path / "agent.json").write_text(record.to_json())
    with pytest.raises(FileNotFoundError, match="no saved model"):
        load_agent(tmp_path / "agent")
    with pytest.raises(ValueError, match="predict"):
        RLAgent(object())


def test_torch_threads_are_restored_after_training():
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    with limited_torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before
    with pytest.raises(ValueError, match="torch_threads"), limited_torch_threads(0):
        pass


def test_planners_rl_imports_and_evaluates_without_stable_baselines3():
    code = (
        "import sys\n"
        "sys.modules['stable_baselines3'] = None\n"
        "sys.modules['sb3_contrib'] = None\n"
        "import planners\n"
        "assert 'planners.rl' not in sys.modules\n"
        "from planners.rl import RandomAgent, evaluate_agent, train_agent\n"
        f"config = {small_config()!r}\n"
        f"print(evaluate_agent(RandomAgent(0), {SEARCH!r}, config, [0])[0]['length'])\n"
        "try:\n"
        f"    train_agent({SEARCH!r}, 'ppo', 64, progress=False)\n"
        "except ImportError as err:\n"
        "    print(err)\n"
    )
    repo = Path(__file__).resolve().parents[3]
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=repo, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    length, message = done.stdout.strip().splitlines()
    assert int(length) >= 1
    assert "pip install 'chronoenv[rl]'" in message


# The `chronoenv train` command --------------------------------------------------------


def train_command(*argv: str) -> int:
    return main(["train", *argv])


def test_train_command_writes_the_agent_its_record_the_evaluation_and_the_curve(
    tmp_path, capsys, monkeypatch
):
    pytest.importorskip("sb3_contrib")
    import chronoenv.app.train_command as command

    out = tmp_path / "out"
    # The curve's episodes are the first two of four: its baseline lines must be theirs.
    monkeypatch.setattr(command, "CURVE_EPISODES", 2)
    plotted = {}
    draw = command.plot_learning_curve
    monkeypatch.setattr(
        command,
        "plot_learning_curve",
        lambda path, curve, lines, *rest: (plotted.update(lines), draw(path, curve, lines, *rest)),
    )
    status = train_command(
        NAV,
        "--timesteps", "256",
        "--predictor", '{"name": "hist", "bins": 24}',
        "--config", json.dumps(SMALL_OFFICE),
        "--algo-kwargs", '{"n_steps": 16, "batch_size": 64, "n_epochs": 1}',
        "--seed", "1",
        "--n-envs", "4",
        "--out", str(out),
        "--tensorboard", str(tmp_path / "tb"),
        "--episodes", "4",
    )  # fmt: skip
    captured = capsys.readouterr()
    assert status == 0, captured.err
    record = read_record(out / "agent")
    assert record.env_id == NAV and record.algo == "maskable_ppo"  # the default algo
    assert record.timesteps == 256 and record.seed == 1 and record.n_envs == 4
    assert record.env_config == {**SMALL_OFFICE, "predictor": {"name": "hist", "bins": 24}}
    given = {"n_steps": 16, "batch_size": 64, "n_epochs": 1}
    assert record.algo_kwargs == {**DEFAULT_ALGO_KWARGS["maskable_ppo"], **given}
    assert load_agent(out / "agent").agent.uses_masks
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert evaluation["cost_unit"] == ENV_TASKS[NAV].cost_unit
    assert evaluation["seeds"] == [1_000_000, 1_000_003]
    config = {**SMALL_OFFICE, "predictor": {"name": "hist", "bins": 24}}
    seeds = range(1_000_000, 1_000_004)
    rows = {line.split()[0]: line.split() for line in captured.out.splitlines()}
    for name in ("agent", "random", "planner"):
        summary = evaluation[name]
        assert summary["episodes"] == len(summary["costs"]) == 4
        assert summary["mean_cost"] == pytest.approx(np.mean(summary["costs"]))
        low, high = summary["ci95"]
        assert low <= summary["mean_cost"] <= high
        assert float(rows[name][1]) == pytest.approx(summary["mean_cost"], abs=0.01)
    # The same episodes: the random policy again gives the same costs.
    again = evaluate_agent(RandomAgent(1), NAV, config, seeds)
    assert [e["cost"] for e in again] == evaluation["random"]["costs"]
    curve = evaluation["learning_curve"]
    assert [point["timesteps"] for point in curve][-1] == 256 and len(curve) >= 2
    for name in ("planner", "random"):
        assert plotted[name] == pytest.approx(np.mean(evaluation[name]["costs"][:2]))
    assert (out / "learning_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob("*.tmp"))
    assert evaluation["training"]["timesteps"] == 256
    assert any((tmp_path / "tb").rglob("events.out.tfevents.*"))
    assert "256/256" in captured.err  # the tqdm bar
    assert "256 steps" in captured.out.splitlines()[0] and "steps/s" in captured.out
    # TopoNav's agent samples its policy, seeded by --seed: the saved agent acts the same.
    assert evaluation["agent"]["deterministic"] is False
    loaded = evaluate_agent(load_agent(out / "agent").agent, NAV, config, seeds)
    assert [e["cost"] for e in loaded] == evaluation["agent"]["costs"]


def test_policy_summary_by_hand():
    episodes = [{"cost": c, "success": c < 3, "return": -c, "length": 1} for c in (1.0, 2.0, 3.0)]
    summary = policy_summary(episodes)
    half = 4.302652729911275 * 1.0 / np.sqrt(3)  # t(0.975, 2) x sd / sqrt(n)
    assert summary["mean_cost"] == 2.0 and summary["success_rate"] == pytest.approx(2 / 3)
    np.testing.assert_allclose(summary["ci95"], [2.0 - half, 2.0 + half])
    assert policy_summary(episodes[:1])["ci95"] is None


def test_the_train_summary_and_summarize_agree_on_the_same_episodes():
    # 20 costs whose sum in row order and numpy's pairwise sum differ in the last bit: the
    # curve's mean (summarize) and the report's (policy_summary) are one mean.
    costs = np.random.default_rng(0).uniform(0.0, 7200.0, 20).tolist()
    episodes = [
        {"return": -c / 60, "cost": c, "length": 3, "success": c < 3600, "elapsed": c,
         "invalid_actions": 0}
        for c in costs
    ]  # fmt: skip
    summary, report = summarize(episodes), policy_summary(episodes)
    assert summary["cost"] == report["mean_cost"] == float(np.mean(costs))
    assert summary["return"] == report["mean_return"]
    assert summary["success"] == report["success_rate"] == np.mean([c < 3600 for c in costs])
    assert summary["length"] == report["mean_length"] == 3.0
    assert summary["episodes"] == report["episodes"] == 20


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (("chronoenv/Nope-v0",), "unknown env id"),
        ((NAV, "--algo", "a2c"), "unknown algo"),
        ((NAV, "--config", "{oops"), "--config: not JSON"),
        ((NAV, "--config", "[1]"), "--config must be a JSON object"),
        ((NAV, "--predictor", "{}"), "needs the key 'name'"),
        ((NAV, "--predictor", "prophet"), "unknown predictor"),
        ((NAV, "--episodes", "0"), "--episodes must be at least 1"),
    ],
)
def test_train_command_reports_bad_input(argv, message, tmp_path, capsys):
    assert train_command(*argv, "--out", str(tmp_path)) == 2
    err = capsys.readouterr().err
    assert err.startswith("chronoenv train: error: ") and message in err
    assert not (tmp_path / "agent.zip").exists()


def test_train_command_refuses_an_out_that_is_a_file_before_training(tmp_path, capsys):
    out = tmp_path / "results"
    out.write_text("notes")
    assert train_command(NAV, "--timesteps", "16", "--out", str(out)) == 2
    assert "exists and is not a directory" in capsys.readouterr().err
    assert out.read_text() == "notes"


def test_train_command_keeps_an_earlier_training_unless_told_to_overwrite(
    tmp_path, capsys, monkeypatch
):
    import chronoenv.app.train_command as command

    (tmp_path / "evaluation.json").write_text("{}")
    (tmp_path / "agent.zip").write_bytes(b"earlier")

    def train_agent(*args, **kwargs):
        raise ValueError("trained")  # reached only past the check of --out

    monkeypatch.setattr(command, "train_agent", train_agent)
    argv = (NAV, "--timesteps", "16", "--config", json.dumps(SMALL_OFFICE), "--out", str(tmp_path))
    assert train_command(*argv) == 2
    err = capsys.readouterr().err
    assert "already holds agent.zip, evaluation.json" in err and "--overwrite" in err
    assert (tmp_path / "agent.zip").read_bytes() == b"earlier"
    assert train_command(*argv, "--overwrite") == 2
    assert "error: trained" in capsys.readouterr().err


# Learning -----------------------------------------------------------------------------


@pytest.mark.slow
def test_maskable_ppo_with_the_command_defaults_beats_the_random_policy_on_topo_nav():
    pytest.importorskip("sb3_contrib")
    # The default world (on the small office a random walk finds goals as fast as anything
    # learnt in this budget), 200k steps on the native vector env (8 robots) with `chronoenv
    # train`'s settings: about a minute on one core. Measured (sampling the policy, as
    # `chronoenv train` evaluates TopoNav agents): 564 s against 1533 s.
    model = train_agent(
        NAV,
        "maskable_ppo",
        200_000,
        PREDICTOR,
        seed=0,
        n_envs=8,
        progress=False,
        algo_kwargs=DEFAULT_ALGO_KWARGS["maskable_ppo"],
    )
    seeds = range(1_000_000, 1_000_040)
    config = {"predictor": PREDICTOR}
    space = gym.make(NAV, config=config).observation_space
    sampling = RLAgent(model, deterministic=False, flatten_from=space)
    agent = summarize(evaluate_agent(sampling, NAV, config, seeds))
    random = summarize(evaluate_agent(RandomAgent(0), NAV, config, seeds))
    assert agent["cost"] < 0.9 * random["cost"]
    assert agent["success"] >= random["success"] - 0.1
    assert agent["invalid_actions"] == 0


@pytest.mark.slow
def test_a_trained_agent_finds_the_person_far_sooner_than_the_random_policy():
    pytest.importorskip("sb3_contrib")
    # PersonSearch on the small office: the synthetic person works at a home place most of
    # the day, which a forecast shows; 8192 steps learn it on all of training seeds 0, 1, 2.
    model = train_agent(
        SEARCH,
        "maskable_ppo",
        8192,
        PREDICTOR,
        SMALL_OFFICE,
        seed=0,
        progress=False,
        algo_kwargs={"n_steps": 512},
    )
    seeds = range(100, 130)
    config = small_config()
    space = gym.make(SEARCH, config=config).observation_space
    agent = summarize(evaluate_agent(RLAgent(model, flatten_from=space), SEARCH, config, seeds))
    random = summarize(evaluate_agent(RandomAgent(0), SEARCH, config, seeds))
    # Measured: 63 s against 251 s to find the person; assert half of random's time.
    assert agent["cost"] < 0.5 * random["cost"]
    assert agent["success"] >= random["success"] - 0.05
    assert agent["invalid_actions"] == 0


# The SB3 VecEnv over the native vector TopoNav ------------------------------------------


def assert_same_observations(obs, expected):
    """Dict observations key by key, flat ones (float32 against Gymnasium's float64) whole."""
    if isinstance(expected, np.ndarray):
        assert obs.dtype == np.float32 and obs.shape == expected.shape
        np.testing.assert_array_equal(obs, expected)
        return
    assert obs.keys() == expected.keys()
    for key in expected:
        np.testing.assert_array_equal(obs[key], expected[key], err_msg=key)


@pytest.mark.parametrize("flatten", [False, True])
def test_native_vec_env_matches_a_dummy_vec_env_of_single_envs_step_for_step(flatten):
    pytest.importorskip("stable_baselines3")
    from gymnasium.wrappers import FlattenObservation
    from stable_baselines3.common.vec_env import DummyVecEnv

    from chronoenv.envs.topo_nav import TopoNavEnv
    from planners.rl.vec_env import NativeVecEnv, same_step_vector_env

    def single():
        env = TopoNavEnv(config)
        return FlattenObservation(env) if flatten else env

    n, config = 4, small_config(time_budget=900.0)
    native = NativeVecEnv(same_step_vector_env(NAV, n, config), flatten=flatten)
    singles = DummyVecEnv([single for _ in range(n)])
    assert native.observation_space.shape == singles.observation_space.shape
    native.seed(7), singles.seed(7)
    obs, expected = native.reset(), singles.reset()
    actions = np.random.default_rng(1).integers(0, native.action_space.n, (300, n))
    ends = 0
    for row in actions:
        assert_same_observations(obs, expected)
        np.testing.assert_array_equal(
            np.stack(native.env_method("action_masks")),
            np.stack(singles.env_method("action_masks")),
        )
        obs, rewards, dones, infos = native.step(row)
        expected, s_rewards, s_dones, s_infos = singles.step(row)
        np.testing.assert_allclose(rewards, s_rewards, rtol=1e-6)
        np.testing.assert_array_equal(dones, s_dones)
        for info, s_info in zip(infos, s_infos, strict=True):
            assert info["TimeLimit.truncated"] == s_info["TimeLimit.truncated"]
            if "terminal_observation" in s_info:
                assert info["is_success"] == s_info["is_success"]
                assert_same_observations(
                    info["terminal_observation"], s_info["terminal_observation"]
                )
        ends += int(dones.sum())
    assert ends > 5  # the run crossed episode ends of several robots


def test_native_vec_env_resets_each_robot_with_its_own_options():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from chronoenv.envs.topo_nav import TopoNavEnv
    from planners.rl.vec_env import NativeVecEnv, same_step_vector_env

    config = small_config()
    native = NativeVecEnv(same_step_vector_env(NAV, 3, config))
    singles = DummyVecEnv([lambda: TopoNavEnv(config) for _ in range(3)])
    options = [{"start_node": 2, "goal": 0}, {}, {"start_node": 2, "goal": 0}]
    for venv in (native, singles):
        venv.seed(4)
        venv.set_options(options)
    obs, expected = native.reset(), singles.reset()
    assert obs["node"].tolist() == [2, expected["node"][1], 2]
    for _ in range(30):
        assert_same_observations(obs, expected)
        actions = np.stack(singles.env_method("action_masks")).argmax(axis=1)
        obs, expected = native.step(actions)[0], singles.step(actions)[0]


def test_native_vec_env_needs_a_vector_env_that_resets_in_the_ending_step():
    pytest.importorskip("stable_baselines3")
    from planners.rl.vec_env import NativeVecEnv

    next_step = gym.make_vec(
        NAV, num_envs=2, vectorization_mode="vector_entry_point", config=small_config()
    )
    with pytest.raises(ValueError, match="SAME_STEP"):
        NativeVecEnv(next_step)


def test_batch_flattener_rows_are_gymnasiums_flatten_of_each_observation():
    from planners.rl.flat import BatchFlattener

    venv = gym.make_vec(
        NAV, num_envs=3, vectorization_mode="vector_entry_point", config=small_config()
    )
    flattener = BatchFlattener(venv.single_observation_space)
    obs, _ = venv.reset(seed=0)
    for _ in range(20):
        flat = flattener.flatten(obs)
        assert flat.dtype == np.float32 and flattener.space.contains(flat[0])
        for i in range(3):
            row = {key: value[i] for key, value in obs.items()}
            np.testing.assert_array_equal(
                flat[i], gym.spaces.flatten(venv.single_observation_space, row)
            )
        obs, *_ = venv.step(venv.action_space.sample())
    with pytest.raises(ValueError, match="only a Dict observation space"):
        BatchFlattener(gym.spaces.Box(0, 1, (2,)))
    with pytest.raises(ValueError, match="key 'x': cannot flatten a Graph"):
        BatchFlattener(gym.spaces.Dict({"x": gym.spaces.Graph(gym.spaces.Discrete(2), None)}))


def test_training_envs_step_in_this_process_with_flat_observations():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from planners.rl.vec_env import NativeVecEnv, make_training_env

    search = make_training_env(SEARCH, small_config(), 3, 0)
    assert isinstance(search, DummyVecEnv) and search.num_envs == 3
    single = gym.make(SEARCH, config=small_config()).observation_space
    assert search.observation_space == gym.spaces.flatten_space(single)
    nav = make_training_env(NAV, small_config(), 3, 0)
    assert isinstance(nav.venv, NativeVecEnv) and nav.num_envs == 3  # under VecMonitor
    assert (
        nav.observation_space.shape
        == gym.spaces.flatten_space(nav.venv.vector_env.single_observation_space).shape
    )
    assert isinstance(
        make_training_env(NAV, small_config(), 3, 0, flatten=False).observation_space,
        gym.spaces.Dict,
    )


def test_train_command_without_a_planner_baseline_fails_before_training(
    tmp_path, capsys, monkeypatch
):
    import chronoenv.app.train_command as command

    def no_planner(env_id, env):
        raise ValueError(f"no planner baseline for env id {env_id!r}")

    def train_agent(*args, **kwargs):
        raise AssertionError("trained although the evaluation could not run")

    monkeypatch.setattr(command, "planner_agent", no_planner)
    monkeypatch.setattr(command, "train_agent", train_agent)
    status = train_command(
        NAV, "--timesteps", "256", "--config", json.dumps(SMALL_OFFICE), "--out", str(tmp_path)
    )
    assert status == 2
    assert "no planner baseline for env id" in capsys.readouterr().err
    assert [path.name for path in tmp_path.iterdir()] == [LOCK_FILE]  # nothing but the lock
