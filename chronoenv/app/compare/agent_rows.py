"""Trained RL agents as rows of a comparison (`chronoenv compare --agents DIR[,DIR]`).

A directory of `chronoenv train` (`DIR/agent.zip` and its JSON record) holds an agent of one
env id; it becomes a row of that env's task (`chronoenv.envs.ENV_TASKS[id].name`):
for every seed, the task's env is made with the agent's predictor (so it sees what it was
trained on), it acts on the very episodes the model rows meet (`trial_episodes`), and its
record has the trial records' form, model {"name": "agent", "dir": DIR's name}. Its
prediction error is its predictor's. Agent rows are run again on every run (they are not
stored in trials.jsonl).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from chronoenv.app.compare.forecasts import model_forecast, prediction_error
from chronoenv.app.compare.specs import TrialSpec
from chronoenv.app.compare.task_envs import make_env, task_named
from chronoenv.app.compare.trial import ok_record, trial_episodes
from chronoenv.envs import ENV_TASKS
from chronoenv.tasks.definition import env_world

AGENT_ROW = "agent"
AGENT_FILE = "agent"  # DIR/agent.zip and DIR/agent.json, as `chronoenv train` saves them

__all__ = ["AGENT_ROW", "CheckedAgent", "agent_records", "agent_row", "agent_task", "check_agent"]


class TrainedPolicy:
    """A trained agent as the tasks drive their agents: it acts, and learns nothing while
    it does (`forget` and `observe` do nothing; it logs no attempts)."""

    def __init__(self, agent):
        self.agent = agent
        self.attempts: list = []

    def act(self, obs, info) -> int:
        return self.agent.act(obs, info)

    def forget(self) -> None:
        """Nothing to forget: the policy keeps no episode state."""

    def observe(self, info) -> None:
        """Nothing to learn from: the policy is fixed."""


def agent_row(directory: str | Path) -> dict:
    """The row's model spec of the agent saved in `directory`."""
    return {"name": AGENT_ROW, "dir": Path(directory).name}


def agent_task(directory: str | Path, tasks) -> str:
    """The name of the task the agent saved in `directory` is a row of.

    Reads the agent's JSON record only, so that every --agents directory is checked before
    any trial runs. ValueError naming the directory when it holds no saved agent (record and
    model), when its env is not a registered one, or when its task is not among `tasks`.
    """
    from planners.rl.record import model_file, read_record

    path = Path(directory) / AGENT_FILE
    try:
        record = read_record(path)
        if not model_file(path).exists():  # a FIFO or device in its place: load_agent says
            raise FileNotFoundError(f"no saved model {model_file(path)} beside its record")
    except FileNotFoundError as err:
        raise ValueError(f"--agents: {err}") from err
    return _task_of(record, directory, tasks)


def _task_of(record, directory: str | Path, tasks) -> str:
    """The name of the task of the agent whose training record is `record` (`agent_task`)."""
    if record.env_id not in ENV_TASKS:
        raise ValueError(
            f"--agents: the agent in {directory} is one of env {record.env_id!r}, not of "
            f"{', '.join(ENV_TASKS)}"
        )
    name = ENV_TASKS[record.env_id].name
    if name not in tasks:
        raise ValueError(
            f"--agents: the agent in {directory} is one of task {name!r}, not compared"
        )
    return name


@dataclass(frozen=True)
class CheckedAgent:
    """An agent of --agents checked against its env (`check_agent`): its directory, the
    name of its task, the agent as loaded (`planners.rl.LoadedAgent`, used again for its
    rows) and the line for summary.md of an agent trained on another seed (else None)."""

    directory: Path
    task: str
    loaded: Any
    note: str | None


def check_agent(
    directory: str | Path,
    world,
    tasks,
    options: Mapping[str, Mapping],
    forecast_step: float,
) -> CheckedAgent:
    """Load the agent saved in `directory` and check it against the env of its task on
    `world`, before any trial runs (`planners.rl.agent.agent_env_mismatch`): its files load
    (finite weights, a policy of bounded size), and its spaces and world config are the
    env's.

    ValueError, one line naming the directory, for any mismatch; for an agent trained on
    another seed of the world, the line for summary.md is the result's `note`.
    """
    from planners.rl import load_agent  # the RL extra, only when agents are compared
    from planners.rl.agent import agent_env_mismatch

    name = agent_task(directory, tasks)
    try:
        loaded = load_agent(Path(directory) / AGENT_FILE)
    except ValueError as err:
        raise ValueError(f"--agents {directory}: {err}") from err
    task = task_named(name)
    env = make_env(
        task,
        world,
        task.options(options.get(name)),
        forecast_step,
        predictor=loaded.record.predictor,
    )
    try:
        seed_note = agent_env_mismatch(loaded.record, loaded.agent.spaces, env)
    except ValueError as err:
        raise ValueError(f"--agents {directory}: {err}") from err
    finally:
        env.close()
    note = None if seed_note is None else f"agent {directory} was {seed_note}"
    return CheckedAgent(Path(directory), name, loaded, note)


def agent_records(
    directory: str | Path,
    world,
    tasks,
    seeds: int,
    episodes: int,
    options: Mapping[str, Mapping],
    forecast_step: float,
    loaded: Any = None,
) -> list[dict]:
    """One trial record per seed of the agent saved in `directory` on its env's task;
    `loaded` is that agent as loaded already (`CheckedAgent.loaded`), None to load it here.

    ValueError when the directory holds no agent or its task is not among `tasks`.
    """
    if loaded is None:
        from planners.rl import load_agent  # the RL extra, only when agents are compared

        name = agent_task(directory, tasks)
        loaded = load_agent(Path(directory) / AGENT_FILE)
    else:
        name = _task_of(loaded.record, directory, tasks)
    predictor = loaded.record.predictor
    task = task_named(name)
    task_options = task.options(options.get(name))
    model = dict(predictor) if isinstance(predictor, Mapping) else {"name": predictor}
    env = make_env(task, world, task_options, forecast_step, predictor=predictor)
    policy = TrainedPolicy(loaded.agent)
    try:
        row = agent_row(directory)
        task_world = env_world(env)
        judged = model_forecast(task_world, task.part, model, forecast_step)
        window = task.window(task_options)
        errors = prediction_error(
            task_world, task.part, judged, lambda times: window.contains(times, task_world.timezone)
        )
        records = []
        for seed in range(seeds):
            spec = TrialSpec(
                world, name, row, task.planners[0], seed, episodes, task_options, forecast_step
            )
            results = [
                task.run_episode(env, policy, episode, task_options)
                for episode in trial_episodes(task, env, spec, task_options)
            ]
            records.append(ok_record(spec, task, results, errors))
    finally:
        env.close()
    return records
