"""`chronoenv compare --agents`: a trained agent is a row of its env's task, on the very
episodes the model rows meet, priced like them."""

from __future__ import annotations

import pytest
from tiny_agents import SMALL, tiny_agent

from chronoenv.app.compare.agent_rows import TrainedPolicy, agent_records
from chronoenv.app.compare.comparison import Comparison, run_comparison
from chronoenv.app.compare.specs import TrialSpec
from chronoenv.app.compare.task_envs import make_env, task_named
from chronoenv.app.compare.trial import run_trial, trial_episodes
from planners.rl import load_agent


@pytest.fixture(scope="module")
def agent_dir(tmp_path_factory):
    pytest.importorskip("sb3_contrib")
    return tiny_agent(tmp_path_factory.mktemp("nav_agent"))


def test_an_agent_row_meets_the_model_rows_episodes(agent_dir):
    task = task_named("nav")
    options = task.options()
    (record,) = agent_records(agent_dir, SMALL, ["nav"], 1, 3, {}, 900.0)
    assert record["spec"]["model"] == {"name": "agent", "dir": agent_dir.name}
    model_row = run_trial(TrialSpec(SMALL, "nav", {"name": "hist"}, "expected", 0, 3, options))
    for metric, value in record["prediction_error"].items():  # its predictor's errors
        assert model_row["prediction_error"][metric] == value
    # By hand: the agent in an env showing its forecast, on the trial's episodes.
    env = make_env(task, SMALL, options, 900.0, predictor="hist")
    spec = TrialSpec(SMALL, "nav", {"name": "hist"}, "expected", 0, 3, options)
    agent = TrainedPolicy(load_agent(agent_dir / "agent").agent)
    costs = [
        task.run_episode(env, agent, episode, options).cost
        for episode in trial_episodes(task, env, spec, options)
    ]
    assert record["costs"] == costs


def test_compare_lists_the_agent_next_to_the_models(agent_dir, tmp_path):
    comparison = Comparison(
        world=SMALL, tasks=["nav"], models=[], seeds=1, episodes=2, agents=[str(agent_dir)]
    )
    result = run_comparison(comparison, tmp_path, n_jobs=1, progress=False, render=False)
    (summary,) = result.summaries
    labels = [row.model for row in summary.rows]
    assert labels == ["static", "oracle", f"agent(dir={agent_dir.name!r})"]
    assert "agent(dir=" in (tmp_path / "summary.md").read_text()


def test_an_agent_of_a_task_not_compared_is_refused(agent_dir):
    with pytest.raises(ValueError, match="task 'nav', not compared"):
        agent_records(agent_dir, SMALL, ["search"], 1, 2, {}, 900.0)
    with pytest.raises(ValueError, match="--agents"):
        agent_records(agent_dir / "missing", SMALL, ["nav"], 1, 2, {}, 900.0)


def test_a_directory_without_an_agent_stops_the_comparison_before_any_trial(tmp_path):
    comparison = Comparison(
        world=SMALL, tasks=["nav"], models=[], seeds=1, episodes=1, agents=[str(tmp_path / "x")]
    )
    with pytest.raises(ValueError, match=r"--agents: no training record .*x/agent\.json"):
        run_comparison(comparison, tmp_path / "out", n_jobs=1, progress=False, render=False)
    assert not (tmp_path / "out" / "trials.jsonl").exists()
