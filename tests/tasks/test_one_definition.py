"""Each task is defined once: a `chronoenv compare` trial of a planner row costs what the same
planner costs when rolled out, episode by episode, in the task's registered env made with its
defaults (`gymnasium.make(env_id)`), and `compare --agents` takes an agent of every env id."""

from __future__ import annotations

import gymnasium as gym
import pytest
from tiny_agents import SMALL, tiny_agent

from chronoenv.app.compare.agent_rows import agent_records
from chronoenv.app.compare.specs import TrialSpec
from chronoenv.app.compare.task_envs import env_id_of, make_env
from chronoenv.app.compare.trial import run_trial, trial_episodes
from chronoenv.core.models import STATIC
from chronoenv.envs import ENV_IDS, ENV_TASKS
from chronoenv.tasks.catalog import TASK_NAMES, task_named
from chronoenv.tasks.day import DayAgent
from chronoenv.tasks.rollout import rollout

RESET_KEYS = ("start_time", "start_node", "goal")


def test_every_env_runs_the_rules_of_its_task():
    for env_id in ENV_IDS:
        task = task_named(ENV_TASKS[env_id].name)
        defaults = gym.spec(env_id).make().unwrapped.default_config()
        assert {key: defaults[key] for key in task.settings} == dict(task.settings)
        assert ENV_TASKS[env_id].cost_unit == task.cost_unit
        assert env_id_of(task) == env_id


@pytest.mark.parametrize("name", TASK_NAMES)
def test_a_trial_costs_what_its_planner_costs_in_the_registered_env(name):
    task = task_named(name)
    options = task.options({"relearn": []} if "relearn" in task.default_options else {})
    spec = TrialSpec(SMALL, name, {"name": STATIC}, task.planners[0], 3, 4, options)
    record = run_trial(spec)
    config = {"world_options": dict(SMALL.options), "predictor": "none"}
    if name == "search":
        config["person_seed"] = options["person_seed"]
    env = gym.make(env_id_of(task), config=config)  # the env's defaults: the task's rules
    scoring = make_env(task, SMALL, options, 900.0)
    try:
        episodes = trial_episodes(task, scoring, spec, options)
        costs = []
        for episode in episodes:
            agent = task.make_agent(env, STATIC, task.planners[0], {})
            if isinstance(agent, DayAgent):
                env.unwrapped.use_planner(agent.planner)
            reset = {key: episode[key] for key in RESET_KEYS if key in episode}
            costs.append(rollout(env, agent, episode["seed"], reset).cost)
    finally:
        env.close()
        scoring.close()
    assert record["costs"] == pytest.approx(costs, rel=1e-12, abs=1e-9)
    assert len(set(costs)) > 1  # the episodes differ: the comparison is not vacuous


@pytest.fixture(scope="module")
def agent_dirs(tmp_path_factory):
    pytest.importorskip("sb3_contrib")
    directories = {}
    for env_id in ENV_IDS:
        directory = tmp_path_factory.mktemp(env_id.split("/")[1].lower())
        directories[env_id] = tiny_agent(directory, env_id)
    return directories


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_compare_takes_an_agent_of_every_env_id(agent_dirs, env_id):
    name = ENV_TASKS[env_id].name
    (record,) = agent_records(agent_dirs[env_id], SMALL, [name], 1, 2, {}, 900.0)
    assert record["status"] == "ok" and record["spec"]["task"] == name
    assert len(record["costs"]) == 2
    assert all(cost >= 0 for cost in record["costs"])
