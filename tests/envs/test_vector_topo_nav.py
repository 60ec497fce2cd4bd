"""The native vector TopoNav against N single envs stepped with the same seeds and actions."""

from __future__ import annotations

from copy import deepcopy

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import chronoenv  # noqa: F401  (registers the ids)
from chronoenv.envs import goal_times
from chronoenv.envs.goal_times import profile_of
from chronoenv.envs.topo_nav import OUTCOMES, TopoNavEnv
from chronoenv.envs.vector_topo_nav import (
    NOT_MET,
    OUTCOME_NAMES,
    SEARCH_ROW,
    GoalProfiles,
    VectorTopoNavEnv,
)

CONFIG = {
    "world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1},
    "predictor": "hist",
    "time_budget": 900.0,
    "wait_seconds": 60.0,
}
# episodes drawn at any time of the act part (CONFIG draws among the working hours' times)
ANY_TIME = {**CONFIG, "start_hours": None, "start_days": "all"}
N = 5


def single_reference(seed: int, actions: np.ndarray, config: dict = CONFIG):
    """N single envs driven like a NEXT_STEP vector env: a step after an episode's end resets."""
    envs = [TopoNavEnv(config) for _ in range(N)]
    first = [env.reset(seed=seed + i) for i, env in enumerate(envs)]
    done = [False] * N
    steps = []
    for row in actions:
        results = []
        for i, env in enumerate(envs):
            if done[i]:
                obs, info = env.reset()
                results.append((obs, 0.0, False, False, info))
                done[i] = False
            else:
                results.append(env.step(row[i]))
                done[i] = results[-1][2] or results[-1][3]
        steps.append(results)
    return first, steps


def assert_robot_matches(vector_obs, vector_info, i, obs, info):
    for key, value in obs.items():
        np.testing.assert_array_equal(vector_obs[key][i], value, err_msg=key)
    for key in ("sim_time", "duration", "action_mask"):
        assert np.all(vector_info[key][i] == info[key]), key
        assert vector_info[f"_{key}"][i]
    assert vector_info["_outcome"][i] and OUTCOMES[vector_info["outcome"][i]] == info["outcome"]
    if "is_success" in info:  # a step that ended the episode
        assert vector_info["_is_success"][i]
        assert vector_info["is_success"][i] == info["is_success"]
    elif "_is_success" in vector_info:
        assert not vector_info["_is_success"][i]


@pytest.mark.parametrize("config", [CONFIG, ANY_TIME], ids=["start-hours", "any-time"])
def test_vector_env_matches_single_envs_with_the_same_seeds_and_actions(config):
    assert_matches_single_envs(VectorTopoNavEnv(N, config), config)


def test_goals_over_budget_match_single_envs_and_the_profiles_to_tolerance(monkeypatch):
    with monkeypatch.context() as patch:
        patch.setattr(goal_times, "MAX_PROFILE_PIECES", 1)
        searched = VectorTopoNavEnv(N, ANY_TIME)
        assert_matches_single_envs(searched, ANY_TIME)
        row_of_goal, *_, searching = searched._profiles.values()
        assert searching and np.all(row_of_goal[row_of_goal != NOT_MET] == SEARCH_ROW)
        from_searches = goal_rollouts(searched)
    assert not profile_of(searched._profiles.planner, 0).over_budget
    from_profiles = goal_rollouts(VectorTopoNavEnv(N, ANY_TIME))
    for (obs, seconds), (expected, expected_seconds) in zip(
        from_searches, from_profiles, strict=True
    ):
        for key, value in expected.items():
            np.testing.assert_allclose(obs[key], value, rtol=0, atol=1e-6, err_msg=key)
        np.testing.assert_allclose(seconds, expected_seconds, rtol=0, atol=goal_times.TOLERANCE)


def goal_rollouts(venv: VectorTopoNavEnv) -> list[tuple[dict, np.ndarray]]:
    """(observations, goal seconds through each action) of seeded episodes of random actions."""
    rng = np.random.default_rng(3)
    seen = []
    for seed in range(3):
        obs, _ = venv.reset(seed=seed)
        for _ in range(60):
            seen.append((obs, venv.robots.action_seconds.copy()))
            obs = venv.step(rng.integers(0, venv.single_action_space.n, N))[0]
    return seen


def assert_matches_single_envs(venv: VectorTopoNavEnv, config: dict) -> None:
    actions = np.random.default_rng(0).integers(0, venv.single_action_space.n, (400, N))
    first, steps = single_reference(20, actions, config)
    obs, info = venv.reset(seed=20)
    for i, (single_obs, single_info) in enumerate(first):
        assert_robot_matches(obs, info, i, single_obs, single_info)
    ends = 0
    for row, expected in zip(actions, steps, strict=True):
        obs, reward, terminated, truncated, info = venv.step(row)
        for i, (s_obs, s_reward, s_terminated, s_truncated, s_info) in enumerate(expected):
            assert_robot_matches(obs, info, i, s_obs, s_info)
            assert reward[i] == s_reward
            assert (terminated[i], truncated[i]) == (s_terminated, s_truncated)
        ends += int(terminated.sum() + truncated.sum())
    assert ends > 10  # the run crossed many autoresets


def test_autoreset_is_next_step():
    venv = VectorTopoNavEnv(2, {**CONFIG, "max_steps": 1, "goal_shaping": 0, "wait_seconds": 60})
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    venv.reset(seed=0)
    wait = venv.single_action_space.n - 1
    _, reward, terminated, truncated, info = venv.step(np.array([wait, wait]))
    assert truncated.all() and not terminated.any()
    np.testing.assert_allclose(reward, -1.0)
    _, reward, terminated, truncated, info = venv.step(np.array([0, 0]))
    np.testing.assert_array_equal(reward, [0.0, 0.0])
    assert not (terminated.any() or truncated.any())
    assert info["outcome"].dtype == np.uint8
    assert list(OUTCOME_NAMES[info["outcome"]]) == ["reset", "reset"]
    np.testing.assert_array_equal(info["duration"], [0.0, 0.0])


def test_same_step_autoreset_matches_single_envs_reset_at_each_end():
    venv = VectorTopoNavEnv(N, CONFIG, autoreset_mode=AutoresetMode.SAME_STEP)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    envs = [TopoNavEnv(CONFIG) for _ in range(N)]
    obs, info = venv.reset(seed=30)
    for i, env in enumerate(envs):
        assert_robot_matches(obs, info, i, *env.reset(seed=30 + i))
    actions = np.random.default_rng(3).integers(0, venv.single_action_space.n, (400, N))
    ends = 0
    for row in actions:
        obs, reward, terminated, truncated, info = venv.step(row)
        for i, env in enumerate(envs):
            s_obs, s_reward, s_terminated, s_truncated, s_info = env.step(row[i])
            assert reward[i] == s_reward
            assert (terminated[i], truncated[i]) == (s_terminated, s_truncated)
            if not (s_terminated or s_truncated):
                assert_robot_matches(obs, info, i, s_obs, s_info)
                assert not info.get("_final_obs", np.zeros(N, dtype=bool))[i]
                continue
            ends += 1
            assert info["_final_obs"][i] and info["_final_info"][i]
            for key, value in s_obs.items():
                np.testing.assert_array_equal(info["final_obs"][i][key], value, err_msg=key)
            final = info["final_info"]
            for key in ("sim_time", "duration", "action_mask", "is_success"):
                assert final[f"_{key}"][i] and np.all(final[key][i] == s_info[key]), key
            assert final["_outcome"][i] and OUTCOMES[final["outcome"][i]] == s_info["outcome"]
            assert "is_success" not in info  # the robots' infos are their resets' now
            assert_robot_matches(obs, info, i, *env.reset())
    assert ends > 10


def test_step_batch_gives_the_steps_arrays_without_the_info_dict():
    batch = VectorTopoNavEnv(N, CONFIG, autoreset_mode=AutoresetMode.SAME_STEP)
    full = VectorTopoNavEnv(N, CONFIG, autoreset_mode=AutoresetMode.SAME_STEP)
    batch.reset(seed=8), full.reset(seed=8)
    actions = np.random.default_rng(4).integers(0, batch.single_action_space.n, (300, N))
    ends = 0
    for row in actions:
        obs, reward, terminated, truncated, ended, final_obs = batch.step_batch(row)
        expected, s_reward, s_terminated, s_truncated, info = full.step(row)
        np.testing.assert_array_equal(reward, s_reward)
        np.testing.assert_array_equal(terminated, s_terminated)
        np.testing.assert_array_equal(truncated, s_truncated)
        np.testing.assert_array_equal(ended, np.flatnonzero(info.get("_final_obs", [])))
        for key, value in expected.items():
            np.testing.assert_array_equal(obs[key], value, err_msg=key)
            for k, robot in enumerate(ended):
                np.testing.assert_array_equal(final_obs[key][k], info["final_obs"][robot][key])
        np.testing.assert_array_equal(
            batch.action_masks(), np.asarray(info["action_mask"], dtype=bool)
        )
        ends += ended.size
    assert ends > 10
    with pytest.raises(RuntimeError, match="SAME_STEP"):
        VectorTopoNavEnv(2, CONFIG).step_batch(np.array([0, 0]))


def test_a_refused_step_changes_nothing_even_when_it_would_reset_robots():
    config = {**CONFIG, "max_steps": 2}
    venv, reference = VectorTopoNavEnv(3, config), VectorTopoNavEnv(3, config)
    wait = np.full(3, venv.single_action_space.n - 1)
    for env in (venv, reference):
        env.reset(seed=6)
        env.step(wait)
        env.step(wait)  # max_steps: every episode ends, the next step resets
    with pytest.raises(ValueError, match="actions"):
        venv.step(np.array([0, 0, 99]))
    for _ in range(5):
        obs, reward, *_, info = venv.step(wait)
        expected, expected_reward, *_, expected_info = reference.step(wait)
        np.testing.assert_array_equal(reward, expected_reward)
        np.testing.assert_array_equal(info["sim_time"], expected_info["sim_time"])
        for key, value in expected.items():
            np.testing.assert_array_equal(obs[key], value, err_msg=key)


def test_reset_mask_resets_only_the_chosen_robots():
    venv = VectorTopoNavEnv(3, CONFIG)
    venv.reset(seed=1)
    before, _, _, _, info = venv.step(np.full(3, venv.single_action_space.n - 1))
    times = info["sim_time"]
    after, info = venv.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(info["_sim_time"], [False, True, False])
    np.testing.assert_array_equal(info["sim_time"][[0, 2]], [0.0, 0.0])  # as SyncVectorEnv
    assert info["sim_time"][1] not in (0.0, times[1])
    for key in before:
        np.testing.assert_array_equal(after[key][[0, 2]], before[key][[0, 2]])


def test_make_vec_uses_the_vector_entry_point():
    venv = gym.make_vec(
        "chronoenv/TopoNav-v0", num_envs=4, vectorization_mode="vector_entry_point", config=CONFIG
    )
    assert isinstance(venv, VectorTopoNavEnv)
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    assert obs["edge_success"].shape == (4, venv.layout.max_degree)


def test_list_of_seeds_and_start_options_apply_per_robot():
    venv = VectorTopoNavEnv(2, CONFIG)
    world = venv.world
    options = {"start_node": "Corridor0", "goal": "Room1"}
    obs, info = venv.reset(seed=[5, 9], options=options)
    np.testing.assert_array_equal(obs["node"], [world.node_index["Corridor0"]] * 2)
    np.testing.assert_array_equal(obs["goal"], [world.node_index["Room1"]] * 2)
    single = TopoNavEnv(CONFIG)
    for i, seed in enumerate((5, 9)):
        _, single_info = single.reset(seed=seed, options=options)
        assert info["sim_time"][i] == single_info["sim_time"]
    assert info["sim_time"][0] != info["sim_time"][1]


@pytest.mark.parametrize(
    "actions", [np.array([0, 1]), np.array([0.0, 1.0, 2.0]), np.array([0, 1, 99]), [-1, 0, 0]]
)
def test_bad_actions_raise(actions):
    venv = VectorTopoNavEnv(3, CONFIG)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        venv.step(actions)


def test_misuse_raises():
    with pytest.raises(ValueError, match="num_envs"):
        VectorTopoNavEnv(0, CONFIG)
    venv = VectorTopoNavEnv(2, CONFIG)
    with pytest.raises(gym.error.ResetNeeded, match="reset"):  # as a SyncVectorEnv's
        venv.step(np.array([0, 0]))
    with pytest.raises(ValueError, match="seed"):
        venv.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([True, False])})
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([1, 0])})
    with pytest.raises(ValueError, match="render_mode"):
        VectorTopoNavEnv(2, CONFIG, render_mode="rgb_array")
    with pytest.raises(ValueError, match="autoreset_mode"):
        VectorTopoNavEnv(2, CONFIG, autoreset_mode="Never")


def test_flat_observations_are_gymnasiums_flatten_of_the_dict_ones():
    flat_env = gym.make_vec(
        "chronoenv/TopoNav-v0",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        config=CONFIG,
        flatten=True,
    )
    dict_env = VectorTopoNavEnv(3, CONFIG)
    space = dict_env.single_observation_space
    assert flat_env.single_observation_space.shape == (gym.spaces.flatdim(space),)
    flat, _ = flat_env.reset(seed=4)
    obs, _ = dict_env.reset(seed=4)
    actions = np.random.default_rng(2).integers(0, dict_env.single_action_space.n, (200, 3))
    for row in actions:
        assert flat.dtype == np.float32 and flat_env.observation_space.contains(flat)
        for i in range(3):
            expected = gym.spaces.flatten(space, {key: value[i] for key, value in obs.items()})
            np.testing.assert_array_equal(flat[i], expected)
        flat, flat_reward, *_ = flat_env.step(row)
        obs, reward, *_ = dict_env.step(row)
        np.testing.assert_array_equal(flat_reward, reward)
    with pytest.raises(TypeError, match="flatten"):
        VectorTopoNavEnv(2, CONFIG, flatten=1)


def test_actions_of_any_integer_type_step_alike():
    results = []
    for dtype in (np.int64, np.uint8, np.uint64, np.int32):
        venv = VectorTopoNavEnv(3, CONFIG)
        venv.reset(seed=3)
        obs, reward, *_ = venv.step(np.array([0, 1, venv.single_action_space.n - 1], dtype=dtype))
        results.append((obs, reward))
    for obs, reward in results[1:]:
        np.testing.assert_array_equal(reward, results[0][1])
        for key, value in obs.items():
            np.testing.assert_array_equal(value, results[0][0][key], err_msg=key)


def outcome_codes(names: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """A SyncVectorEnv's outcome strings as codes by hand: the name's place in the single
    env's OUTCOMES, 0 where the mask is False (as Gymnasium fills numeric infos)."""
    return np.array(
        [OUTCOMES.index(n) if m else 0 for n, m in zip(names, mask, strict=True)], np.uint8
    )


def assert_same_infos(native: dict, reference: dict, where: str) -> None:
    """Infos equal key by key: the same keys, masks, dtypes and values (also where a mask
    is False), "final_obs" entry by entry and "final_info" as infos themselves; "outcome"
    the codes of the reference's strings."""
    assert sorted(native) == sorted(reference), where
    for key, expected in reference.items():
        value = native[key]
        if key == "outcome":
            expected = outcome_codes(expected, reference["_outcome"])
        if key == "final_info":
            assert_same_infos(value, expected, f"{where} final_info")
        elif key == "final_obs":
            for robot, (got, want) in enumerate(zip(value, expected, strict=True)):
                assert (got is None) == (want is None), f"{where} final_obs[{robot}]"
                for name in () if want is None else want:
                    np.testing.assert_array_equal(got[name], want[name], err_msg=name)
        else:
            assert value.dtype == expected.dtype, f"{where} {key}"
            np.testing.assert_array_equal(value, expected, err_msg=f"{where} {key}")


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_infos_are_those_of_a_sync_vector_env_of_single_envs(mode):
    native = VectorTopoNavEnv(N, CONFIG, autoreset_mode=mode)
    reference = gym.vector.SyncVectorEnv(
        [lambda: TopoNavEnv(CONFIG) for _ in range(N)], autoreset_mode=mode
    )
    assert_same_infos(native.reset(seed=40)[1], reference.reset(seed=40)[1], "reset")
    actions = np.random.default_rng(5).integers(0, native.single_action_space.n, (300, N))
    ends = 0
    for t, row in enumerate(actions):
        *_, terminated, truncated, info = native.step(row)
        assert_same_infos(info, reference.step(row)[4], f"step {t}")
        ends += int(np.sum(terminated | truncated))
    assert ends > 10


def sync_reference(mode=AutoresetMode.NEXT_STEP, n=N):
    return gym.vector.SyncVectorEnv(
        [lambda: TopoNavEnv(CONFIG) for _ in range(n)], autoreset_mode=mode
    )


def test_disabled_autoreset_matches_a_sync_vector_env_reset_by_mask():
    native = VectorTopoNavEnv(N, CONFIG, autoreset_mode=AutoresetMode.DISABLED)
    reference = sync_reference(AutoresetMode.DISABLED)
    assert native.metadata["autoreset_mode"] == AutoresetMode.DISABLED
    assert_same_infos(native.reset(seed=50)[1], reference.reset(seed=50)[1], "reset")
    actions = np.random.default_rng(6).integers(0, native.single_action_space.n, (300, N))
    ends = 0
    for t, row in enumerate(actions):
        obs, reward, terminated, truncated, info = native.step(row)
        s_obs, s_reward, s_terminated, s_truncated, s_info = reference.step(row)
        assert_same_infos(info, s_info, f"step {t}")
        np.testing.assert_array_equal(reward, s_reward)
        np.testing.assert_array_equal(terminated | truncated, s_terminated | s_truncated)
        for key, value in s_obs.items():
            np.testing.assert_array_equal(obs[key], value, err_msg=key)
        ended = terminated | truncated
        if ended.any():
            ends += int(ended.sum())
            with pytest.raises(gym.error.ResetNeeded, match="reset_mask"):
                native.step(row)  # an ended robot stepped without its reset
            obs, info = native.reset(options={"reset_mask": ended})
            s_obs, s_info = reference.reset(options={"reset_mask": ended.copy()})
            assert_same_infos(info, s_info, f"reset {t}")
            for key, value in s_obs.items():
                np.testing.assert_array_equal(obs[key], value, err_msg=key)
    assert ends > 10


def test_np_random_seed_is_the_tuple_of_the_robots_seeds_as_sync_vector_env():
    native, reference = VectorTopoNavEnv(3, CONFIG), sync_reference(n=3)
    native.reset(seed=7), reference.reset(seed=7)
    assert native.np_random_seed == reference.np_random_seed == (7, 8, 9)
    native.reset(seed=[1, None, 4]), reference.reset(seed=[1, None, 4])
    assert native.np_random_seed == reference.np_random_seed == (1, 8, 4)
    fresh = VectorTopoNavEnv(2, CONFIG)
    seeds = fresh.np_random_seed  # never seeded: drawn from entropy, kept by reset()
    assert all(isinstance(seed, int) and seed >= 0 for seed in seeds)
    fresh.reset()
    assert fresh.np_random_seed == seeds
    single = TopoNavEnv(CONFIG)
    single.reset(seed=seeds[1])
    np.testing.assert_array_equal(fresh.reset()[1]["sim_time"][1], single.reset()[1]["sim_time"])


def test_get_attr_call_and_set_attr_behave_as_on_a_sync_vector_env():
    native, reference = VectorTopoNavEnv(3, CONFIG), sync_reference(n=3)
    native.reset(seed=2), reference.reset(seed=2)
    for name in ("np_random_seed", "action_space", "observation_space", "metadata"):
        assert native.get_attr(name) == reference.get_attr(name), name
    for name in ("settings", "config"):
        assert native.get_attr(name) == reference.get_attr(name), name
    worlds = native.get_attr("world")
    assert len(worlds) == 3 and all(world is native.world for world in worlds)
    for got, want in zip(native.call("action_masks"), reference.call("action_masks"), strict=True):
        np.testing.assert_array_equal(got, want)
    draws = [rng.random() for rng in native.get_attr("np_random")]
    assert draws == [rng.random() for rng in reference.get_attr("np_random")]
    generators = [np.random.default_rng(s) for s in (10, 11, 12)]
    twins = [np.random.default_rng(s) for s in (10, 11, 12)]
    native.set_attr("np_random", generators)
    reference.set_attr("np_random", twins)
    assert native.np_random_seed == reference.np_random_seed == (-1, -1, -1)
    assert native.np_random == tuple(generators)
    _, info = native.reset()
    _, s_info = reference.reset()
    np.testing.assert_array_equal(info["sim_time"], s_info["sim_time"])
    native.set_attr("np_random", np.random.default_rng(0))  # one value for every robot
    assert len(set(map(id, native.np_random))) == 1


def test_spec_of_a_robot_is_the_single_envs_spec():
    native = gym.make_vec(
        "chronoenv/TopoNav-v0", num_envs=2, vectorization_mode="vector_entry_point", config=CONFIG
    )
    sync = gym.make_vec(
        "chronoenv/TopoNav-v0", num_envs=2, vectorization_mode="sync", config=CONFIG
    )
    for got, want in zip(native.get_attr("spec"), sync.get_attr("spec"), strict=True):
        assert (got.id, got.kwargs) == (want.id, want.kwargs)
    assert VectorTopoNavEnv(2, CONFIG).get_attr("spec") == (None, None)


def test_unknown_or_shared_attributes_raise_clear_errors():
    venv = VectorTopoNavEnv(2, CONFIG)
    with pytest.raises(AttributeError, match="no attribute 'trainer'"):
        venv.get_attr("trainer")
    with pytest.raises(AttributeError, match="no attribute '_node'"):
        venv.call("_node")
    with pytest.raises(AttributeError, match="shared by every robot"):
        venv.set_attr("settings", venv.settings)
    with pytest.raises(ValueError, match="2 values"):
        venv.set_attr("np_random", [np.random.default_rng(0)] * 3)
    with pytest.raises(TypeError, match="np_random"):
        venv.set_attr("np_random", 5)


def test_flat_observations_are_flatten_observation_of_the_single_env_in_float32():
    flat_env = VectorTopoNavEnv(3, CONFIG, flatten=True)
    singles = [gym.wrappers.FlattenObservation(TopoNavEnv(CONFIG)) for _ in range(3)]
    flat, _ = flat_env.reset(seed=12)
    expected = [env.reset(seed=12 + i)[0] for i, env in enumerate(singles)]
    actions = np.random.default_rng(8).integers(0, flat_env.single_action_space.n, (100, 3))
    ended = [False] * 3
    for row in actions:
        assert flat.dtype == np.float32 and expected[0].dtype == np.float64
        for i, want in enumerate(expected):
            np.testing.assert_array_equal(flat[i].astype(np.float64), want)
        flat, *_ = flat_env.step(row)
        for i, env in enumerate(singles):  # NEXT_STEP: a step after an end resets
            if ended[i]:
                expected[i], ended[i] = env.reset()[0], False
            else:
                expected[i], _, s_terminated, s_truncated, _ = env.step(row[i])
                ended[i] = s_terminated or s_truncated


def test_joined_goal_profiles_hold_each_goals_own_pieces_as_goals_are_added():
    env = VectorTopoNavEnv(N, config=CONFIG)
    planner = env._template.goal_times.planner
    profiles = GoalProfiles(planner, env.layout.n_nodes)
    met: list[int] = []
    first_rows = None
    for goals in ([3, 1], [1], [0, 5, 3], [7]):
        profiles.add(np.array(goals))
        met = sorted({*met, *goals})
        row_of_goal, pieces, bucket, searching = profiles.values()
        assert not searching
        np.testing.assert_array_equal(np.flatnonzero(row_of_goal >= 0), met)
        if first_rows is None:
            first_rows = bucket[row_of_goal[[1, 3]]].copy()
        np.testing.assert_array_equal(bucket[row_of_goal[[1, 3]]], first_rows)  # appended after
        for goal in met:
            own = profile_of(planner, goal)
            # the goal's index points at its own pieces, moved to where they were joined
            at = bucket[row_of_goal[goal], 0, 0] - own.bucket[0, 0]
            np.testing.assert_array_equal(bucket[row_of_goal[goal]], own.bucket + at)
            np.testing.assert_array_equal(pieces[at : at + len(own.pieces)], own.pieces)
    assert sorted(row_of_goal[met].tolist()) == list(range(len(met)))


def test_a_reset_that_fails_for_one_robot_changes_no_robot():
    """A goal option that is the last robot's drawn start fails the reset there, after the
    others found their starts: every robot steps on as in an env never given that reset."""
    venv, reference = VectorTopoNavEnv(N, CONFIG), VectorTopoNavEnv(N, CONFIG)
    layout = venv.layout
    for seed in range(50):  # the first seed whose last robot alone starts at the goal
        starts = VectorTopoNavEnv(N, CONFIG).reset(seed=seed)[0]["node"]
        goal = starts[-1]
        if all(goal in layout.reachable[start] for start in starts[:-1]):
            break
    options = {"goal": venv.world.nodes[goal]}
    rng = np.random.default_rng(3)
    for env in (venv, reference):
        env.reset(seed=8)
    with pytest.raises(ValueError, match="is the start node"):
        venv.reset(seed=seed, options=options)
    with pytest.raises(ValueError, match="is the start node"):  # unseeded: the same draws
        venv.reset(options={**options, "start_node": venv.world.nodes[goal]})
    for step in range(120):
        if step == 60:
            results = [env.reset(seed=seed + 1) for env in (venv, reference)]
        else:
            actions = (rng.random((N, layout.n_actions)) * venv.action_masks()).argmax(axis=1)
            results = [env.step(actions) for env in (venv, reference)]
        for got, expected in zip(*results, strict=True):
            for key in expected if isinstance(expected, dict) else [None]:
                value = expected if key is None else expected[key]
                np.testing.assert_array_equal(got if key is None else got[key], value, key)


def assert_robot_1_steps_as(single: TopoNavEnv, venv: VectorTopoNavEnv, obs, expected) -> None:
    """30 steps of valid random actions: robot 1 of `venv` observes and earns as `single`
    (from their reset observations `obs` and `expected`), with no episode ending."""
    rng = np.random.default_rng(0)
    for _ in range(30):
        for key, value in expected.items():
            np.testing.assert_array_equal(obs[key][1], value, err_msg=key)
        masks = venv.action_masks()
        actions = (rng.random(masks.shape) * masks).argmax(axis=1)
        obs, reward, *_ = venv.step(actions)
        expected, single_reward, *ended, _ = single.step(int(actions[1]))
        assert reward[1] == single_reward and not any(ended)


def test_the_vector_and_single_env_step_on_a_map_of_2000_nodes():
    """Goal profiles sized by the goals met, each index bounded (at 2,000 nodes a joined
    index of every goal would be 80 GiB); robot i steps as a single env seeded alike."""
    from benchmarks.bench_scaling import scaling_world
    from chronoenv.envs.goal_times import MAX_BUCKET_ENTRIES

    config = {"world": scaling_world(2000, 1), "predictor": "static"}
    venv, single = VectorTopoNavEnv(2, config), TopoNavEnv(config)
    obs, _ = venv.reset(seed=4)
    expected, _ = single.reset(seed=5)
    row_of_goal, _, bucket, _ = venv._profiles.values()
    assert np.count_nonzero(row_of_goal >= 0) == len(set(obs["goal"].tolist()))
    assert bucket[0].size <= MAX_BUCKET_ENTRIES and bucket.shape[0] <= 2
    assert_robot_1_steps_as(single, venv, obs, expected)


def test_goals_over_budget_on_a_map_of_2000_nodes_with_a_forecast_of_every_bin():
    """FreMEn's forecast changes every bin: a goal's profile would hold 88.6M pieces, so its
    goal seconds are searched; robot i steps as a single env seeded alike."""
    from benchmarks.bench_scaling import scaling_world

    config = {"world": scaling_world(2000, 1), "predictor": "fremen"}
    venv, single = VectorTopoNavEnv(2, config), TopoNavEnv(config)
    obs, _ = venv.reset(seed=4)
    expected, _ = single.reset(seed=5)
    row_of_goal, *_, searching = venv._profiles.values()
    assert searching and np.all(row_of_goal[obs["goal"]] == SEARCH_ROW)
    assert_robot_1_steps_as(single, venv, obs, expected)


def test_a_deep_copy_of_the_vector_env_steps_as_the_original():
    env = VectorTopoNavEnv(N, config=CONFIG)
    env.reset(seed=4)
    copy = deepcopy(env)
    actions = np.random.default_rng(0).integers(0, env.single_action_space.n, (40, N))
    for row in actions:
        obs, reward, terminated, truncated, _ = env.step(row)
        copy_obs, copy_reward, copy_terminated, copy_truncated, _ = copy.step(row)
        for key in obs:
            np.testing.assert_array_equal(copy_obs[key], obs[key], err_msg=key)
        np.testing.assert_array_equal(copy_reward, reward)
        np.testing.assert_array_equal(copy_terminated | copy_truncated, terminated | truncated)


@pytest.mark.parametrize("flatten", [False, True])
def test_observations_kept_by_the_caller_stay_as_they_were_returned(flatten):
    def arrays(observation):
        return list(observation.values()) if isinstance(observation, dict) else [observation]

    env = VectorTopoNavEnv(N, CONFIG, flatten=flatten)
    kept = [env.reset(seed=4)[0]]
    snapshots = [deepcopy(kept[0])]
    rng = np.random.default_rng(0)
    for _ in range(30):
        masks = env.action_masks()
        kept.append(env.step((rng.random(masks.shape) * masks).argmax(axis=1))[0])
        snapshots.append(deepcopy(kept[-1]))
    for observation, snapshot in zip(kept, snapshots, strict=True):
        for value, expected in zip(arrays(observation), arrays(snapshot), strict=True):
            np.testing.assert_array_equal(value, expected)
            assert not np.shares_memory(value, env.robots.observation)


def test_step_batch_returns_fresh_final_observations_when_no_episode_ended():
    env = VectorTopoNavEnv(N, CONFIG, autoreset_mode=AutoresetMode.SAME_STEP)
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    empties: list[dict] = []
    while len(empties) < 2:
        masks = env.action_masks()
        *_, ended, final_obs = env.step_batch((rng.random(masks.shape) * masks).argmax(axis=1))
        if not ended.size:
            empties.append(final_obs)
    empties[0]["written by the caller"] = np.zeros(0)
    assert "written by the caller" not in empties[1]
    assert all(len(value) == 0 for key, value in empties[1].items())
