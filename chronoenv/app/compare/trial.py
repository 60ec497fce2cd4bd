"""The trial: a pure function of its spec (world, task, model, planner, seed) -> metrics.

`run_trial` makes the task's env, builds the row's belief (or takes a forecast built for the
same spec elsewhere: `build_forecast_for`), draws the seed's episodes (the same for every
row), runs them, and measures the belief's prediction error. Its record is JSON values only:

    {"key", "spec", "status": "ok", "costs": [...], "done": [...], "error_metric",
     "prediction_error": {...}}

`execute` is what a sweep sends to a worker: the trial with its failure captured as
{"status": "error", "error": {"type", "message"}} and the run time and process id added.
"""

from __future__ import annotations

import os
import time
import traceback
import zlib
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from chronoenv.app.compare.forecasts import (
    PRIMARY_ERROR,
    act_grid,
    model_forecast,
    part_truth,
    prediction_error,
    used_cells,
    used_error,
    world_of,
)
from chronoenv.app.compare.relearn import NightlyRelearner
from chronoenv.app.compare.specs import BASELINES, TrialSpec, canonical_json
from chronoenv.app.compare.task_envs import make_env, task_named
from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import local_day
from chronoenv.tasks.definition import (
    ORACLE,
    STATIC,
    Belief,
    EpisodeResult,
    TaskDefinition,
    env_world,
)
from chronoenv.utils.checks import positive_int

Trial = Callable[[TrialSpec, Forecast | None], dict]

__all__ = [
    "build_forecast_for",
    "execute",
    "failure",
    "forecast_key",
    "row_belief",
    "run_trial",
    "trial_episodes",
]


def forecast_key(spec: TrialSpec) -> str | None:
    """What decides the model forecast a trial needs (None for the static and oracle rows):
    trials with equal keys share one fit."""
    if spec.model["name"] in BASELINES:
        return None
    task = task_named(spec.task)
    scope = task.forecast_scope(spec.world.name, task.options(spec.options))
    return canonical_json(
        {
            "world": spec.world.identity(),
            "scope": scope,
            "model": dict(spec.model),
            "step": spec.forecast_step,
        }
    )


def build_forecast_for(spec: TrialSpec) -> Forecast:
    """The model forecast `run_trial(spec)` would build (cached per process)."""
    if spec.model["name"] in BASELINES:
        raise ValueError(f"model {spec.model['name']!r} is a baseline row: it has no forecast")
    task = task_named(spec.task)
    options = task.options(spec.options)
    world = task.task_world(world_of(spec.world), spec.world.name, options)
    return model_forecast(world, task.part, spec.model, spec.forecast_step)


def trial_episodes(task: TaskDefinition, env, spec: TrialSpec, options: Mapping) -> list[dict]:
    """The episodes of a (task, seed): the same for every model and planner."""
    rng = np.random.default_rng([spec.seed, zlib.crc32(task.name.encode())])
    return task.draw_episodes(env, rng, spec.episodes, options)


def run_trial(spec: TrialSpec | Mapping, forecast: Forecast | None = None) -> dict:
    """Run the trial `spec` (a TrialSpec or its dict); see the module doc.

    `forecast`, if given, must be the one `build_forecast_for(spec)` makes (a sweep builds
    it once for all trials that share it); it is checked against the task world's grid.
    """
    if isinstance(spec, Mapping):
        spec = TrialSpec.from_dict(spec)
    task = task_named(spec.task)
    options = task.options(spec.options)
    task.check_planner(spec.planner)
    positive_int(spec.episodes, "episodes")
    env = make_env(task, spec.world, options, spec.forecast_step)
    try:
        world = env_world(env)
        belief = row_belief(spec, task, world, forecast)
        episodes = trial_episodes(task, env, spec, options)
        if isinstance(belief, Forecast) and "daily" in options.get("relearn", ()):
            results = _run_by_day(task, env, spec, options, belief, episodes)
        else:
            agent = task.make_agent(env, belief, spec.planner, options)
            results = [task.run_episode(env, agent, episode, options) for episode in episodes]
    finally:
        env.close()
    if isinstance(belief, Forecast):
        judged = belief
    else:
        grid = act_grid(world, spec.forecast_step)
        if belief == ORACLE:
            judged = part_truth(world, task.part, grid)
        else:
            judged = model_forecast(world, task.part, {"name": STATIC}, spec.forecast_step)
    window = task.window(options)
    errors = prediction_error(
        world, task.part, judged, lambda times: window.contains(times, world.timezone)
    )
    rows = len(world.edges) if task.part == "edges" else len(world.nodes)
    errors.update(
        used_error(world, task.part, judged, used_cells(task.part, judged.grid, rows, results))
    )
    return ok_record(spec, task, results, errors)


def ok_record(
    spec: TrialSpec, task: TaskDefinition, results: Sequence[EpisodeResult], errors: Mapping
) -> dict:
    """The record of a finished trial: its spec, the episodes' costs and goals, and the
    prediction errors of its row."""
    return {
        "key": spec.key,
        "spec": spec.as_dict(),
        "status": "ok",
        "costs": [r.cost for r in results],
        "done": [r.done for r in results],
        "error_metric": PRIMARY_ERROR[task.part],
        "prediction_error": dict(errors),
    }


def _run_by_day(
    task: TaskDefinition, env, spec: TrialSpec, options: Mapping, forecast: Forecast, episodes: list
) -> list[EpisodeResult]:
    """The episodes in time order, the model updated each night (local midnight on the
    world's clock) with the attempts the robot made that day (`NightlyRelearner`); results
    in the episodes' order."""
    world = env_world(env)
    relearner = NightlyRelearner(world, spec.model, forecast)
    results: list[EpisodeResult | None] = [None] * len(episodes)
    agent = task.make_agent(env, forecast, spec.planner, options)
    starts = [float(episode["start_time"]) for episode in episodes]
    days = local_day(np.array(starts), world.timezone).tolist()
    day: int | None = None
    today: list[tuple[int, float, float, bool]] = []
    for i in sorted(range(len(episodes)), key=starts.__getitem__):
        this_day = days[i]
        if day is not None and this_day != day and today:
            agent = task.make_agent(env, relearner.night(today), spec.planner, options)
            today = []
        day = this_day
        results[i] = result = task.run_episode(env, agent, episodes[i], options)
        today.extend(result.attempts)
    return [r for r in results if r is not None]


def execute(trial: Trial, spec: TrialSpec, forecast: Forecast | None = None) -> dict:
    """`trial(spec, forecast)` with any exception recorded, plus "seconds" and "pid"."""
    start = time.perf_counter()
    try:
        record = trial(spec, forecast)
    except Exception as error:  # a failed trial is a result: the sweep goes on
        record = failure(spec, error)
    record["seconds"] = round(time.perf_counter() - start, 3)
    record["pid"] = os.getpid()
    return record


def failure(spec: TrialSpec, error: BaseException, stage: str = "trial") -> dict:
    """The record of a trial that raised `error` at `stage` ("trial" or "forecast")."""
    return {
        "key": spec.key,
        "spec": spec.as_dict(),
        "status": "error",
        "error": {
            "stage": stage,
            "type": type(error).__name__,
            "message": str(error),
            "where": _where(error),
        },
    }


def _where(error: BaseException) -> str:
    """file:line in function of the innermost frame of the error's traceback ("" if none)."""
    frames = traceback.extract_tb(error.__traceback__)
    if not frames:
        return ""
    frame = frames[-1]
    return f"{frame.filename}:{frame.lineno} in {frame.name}"


def row_belief(spec: TrialSpec, task: TaskDefinition, world, forecast: Forecast | None) -> Belief:
    """The belief of the trial's row: STATIC, ORACLE, or the model's forecast (built, or
    `forecast` checked against the task world)."""
    name = spec.model["name"]
    if name in BASELINES:
        if forecast is not None:
            raise ValueError(f"model {name!r} takes no forecast")
        return name
    if forecast is None:
        return model_forecast(world, task.part, spec.model, spec.forecast_step)
    expected = act_grid(world, spec.forecast_step)
    rows = len(world.edges) if task.part == "edges" else len(world.nodes)
    table = forecast.success if task.part == "edges" else forecast.people
    if forecast.grid != expected or table is None or table.shape[0] != rows:
        raise ValueError(
            f"the forecast given for trial {spec.label!r} on {spec.task!r} does not fit the "
            f"task world (grid {forecast.grid} vs {expected})"
        )
    return forecast
