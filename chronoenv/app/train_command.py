"""The `chronoenv train` command: train an agent, save it with its record, then evaluate it,
the random policy and the env's planner (`planners.rl.baselines`) on the same seeded
episodes, and write what a user reads: `evaluation.json` and `learning_curve.png`.

`chronoenv train ENV_ID --algo maskable_ppo --timesteps N --predictor fremen [--seed S]
[--out DIR [--overwrite]] [--n-envs N] [--episodes E] [--tensorboard DIR]`: its options are
in `chronoenv.app.cli`, which calls `run_train` with plain arguments.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from chronoenv.envs import ENV_TASKS
from chronoenv.tasks.rollout import Agent
from chronoenv.utils.atomic import committed_together
from chronoenv.utils.locks import output_lock
from planners.rl.agent import RandomAgent, RLAgent, acts_deterministically
from planners.rl.algorithms import (
    DEFAULT_ALGO_KWARGS,
    MASKABLE_PPO,
    check_algorithm,
)
from planners.rl.baselines import planner_agent
from planners.rl.evaluate import evaluate_agent
from planners.rl.record import AGENT_NAME, model_file, sidecar_file
from planners.rl.train import (
    DEFAULT_TORCH_THREADS,
    limited_torch_threads,
    train_agent,
    training_config,
)
from planners.rl.training_report import plot_learning_curve, policy_summary, write_json

if TYPE_CHECKING:
    from planners.rl.curve import EvaluationCurve

EVALUATION_NAME = "evaluation.json"
CURVE_NAME = "learning_curve.png"
CURVE_POINTS = 10  # evaluations along the training
CURVE_EPISODES = 20  # the first evaluation episodes, used for the curve
DEFAULT_N_ENVS = 8
POLICIES = ("agent", "random", "planner")  # as evaluated and reported
# Evaluation episodes are seeded apart from training's (seed + i), and alike for every
# training seed, so agents trained with different seeds meet the same episodes.
FIRST_EVALUATION_SEED = 1_000_000


def run_train(
    env_id: str,
    *,
    algo: str = MASKABLE_PPO,
    timesteps: int = 10_000,
    predictor: str | dict = "fremen",
    env_config: dict | None = None,
    algo_kwargs: dict | None = None,
    seed: int = 0,
    n_envs: int = DEFAULT_N_ENVS,
    out: Path = Path("results") / "train",
    overwrite: bool = False,
    tensorboard: Path | None = None,
    episodes: int = 100,
    torch_threads: int = DEFAULT_TORCH_THREADS,
    deterministic: bool | None = None,
    progress: bool = True,
) -> int:
    """Run `chronoenv train`: train an `algo` agent on `env_id` (`algo_kwargs` over
    `DEFAULT_ALGO_KWARGS`), evaluate it, the random policy and the env's planner on
    `episodes` seeded episodes, write `<out>/agent.zip`, `agent.json` (the training
    record), `evaluation.json` (`evaluation_report`) and `learning_curve.png`, print the
    speed and each policy's mean cost, 95 % interval and success rate; 0. `deterministic`
    None: the env's default (`planners.rl.agent.acts_deterministically`). Bad arguments
    raise ValueError before training; a missing extra ImportError.

    The run holds `out`'s lock (`chronoenv.utils.locks.output_lock`: a second training into it is
    refused while this one runs), and the four files are committed together when it ends
    (`chronoenv.utils.atomic.committed_together`): interrupted, it leaves the earlier agent, record,
    evaluation and curve as they were.
    """
    check_algorithm(algo)
    env_config = env_config or {}
    algo_kwargs = {**DEFAULT_ALGO_KWARGS.get(algo, {}), **(algo_kwargs or {})}
    config = training_config(env_id, env_config, predictor)
    deterministic = acts_deterministically(env_id, deterministic)
    for option, count in (("--episodes", episodes), ("--timesteps", timesteps)):
        if count < 1:
            raise ValueError(f"{option} must be at least 1, got {count}")
    with output_lock(out), committed_together(out) as staging:
        _check_out(out, overwrite)
        report, about = _train_and_evaluate(
            staging,
            env_id,
            config,
            deterministic,
            algo=algo,
            timesteps=timesteps,
            predictor=predictor,
            env_config=env_config,
            seed=seed,
            n_envs=n_envs,
            log_dir=tensorboard,
            progress=progress,
            algo_kwargs=algo_kwargs,
            torch_threads=torch_threads,
            episodes=episodes,
        )
    _print_summary(report, about, out)
    return 0


def _train_and_evaluate(
    staging: Path, env_id: str, config: dict, deterministic: bool, **options: Any
) -> tuple[dict, str]:
    """`run_train`'s training and evaluation, its files written into `staging`: the
    evaluation report and the line that says what was trained."""
    algo, seed, torch_threads = options["algo"], options["seed"], options["torch_threads"]
    seeds = range(FIRST_EVALUATION_SEED, FIRST_EVALUATION_SEED + options.pop("episodes"))
    # Builds (and caches) the world and forecast, so a bad config fails before training
    # and the timing below is the training's.
    env = gym.make(env_id, config=config)
    planner = planner_agent(env_id, env)  # an env without one fails before training
    model, curve, seconds = _train(
        env_id,
        env.observation_space,
        config,
        seeds,
        deterministic,
        save_path=staging / AGENT_NAME,
        **options,
    )
    policies: tuple[Agent, ...] = (
        RLAgent(model, deterministic, env.observation_space, seed),
        RandomAgent(seed),
        planner,
    )
    with limited_torch_threads(torch_threads):
        runs = {
            name: evaluate_agent(agent, env_id, config, seeds)
            for name, agent in zip(POLICIES, policies, strict=True)
        }
    env.close()
    steps = int(model.num_timesteps)
    training = {"algo": algo, "timesteps": steps, "n_envs": options["n_envs"]}
    training |= {"seconds": seconds, "steps_per_second": steps / seconds}
    report = evaluation_report(env_id, seeds, runs, curve.points, training, deterministic)
    about = f"{algo}, predictor {json.dumps(options['predictor'])}"
    _write_outputs(staging, report, curve.points, f"{algo} on {env_id} ({about} forecast)")
    return report, about


def _train(
    env_id: str,
    observation_space: gym.Space,
    config: dict,
    seeds: range,
    deterministic: bool,
    **options: Any,
) -> tuple[Any, EvaluationCurve, float]:
    """`train_agent(env_id, **options)` with its learning curve on the first evaluation
    `seeds`: the model, the curve and the seconds training took (evaluations excluded)."""
    from planners.rl.curve import EvaluationCurve  # needs stable-baselines3

    timesteps, seed = options["timesteps"], options["seed"]
    curve = EvaluationCurve(
        env_id,
        config,
        seeds[:CURVE_EPISODES],
        max(timesteps // CURVE_POINTS, 1),
        flatten_from=observation_space,
        deterministic=deterministic,
        seed=seed,
    )
    started = time.perf_counter()
    model = train_agent(env_id, callbacks=[curve], **options)
    return model, curve, time.perf_counter() - started - curve.seconds


def _write_outputs(out: Path, report: dict, curve: list, title: str) -> None:
    """`evaluation.json` and the learning curve's figure."""
    write_json(out / EVALUATION_NAME, report)
    plot_learning_curve(
        out / CURVE_NAME,
        [(step, cost) for step, cost, _ in curve],
        # The lines on the curve's own episodes: a mean over all of them would not compare.
        {
            name: float(np.mean(report[name]["costs"][:CURVE_EPISODES]))
            for name in ("planner", "random")
        },
        report["cost_unit"],
        f"{title}\nthe first {min(CURVE_EPISODES, report['agent']['episodes'])} evaluation "
        "episodes",
    )


def _print_summary(report: dict, about: str, out: Path) -> None:
    """What training took and the table of each policy's mean cost, 95 % interval and
    success rate."""
    training, (first, last) = report["training"], report["seeds"]
    actions = "deterministic" if report["agent"]["deterministic"] else "sampled"
    print(
        f"{report['env_id']}: {about}, {actions} actions, {training['timesteps']} steps in "
        f"{training['seconds']:.1f} s ({training['steps_per_second']:.0f} steps/s, "
        "evaluations excluded)"
    )
    print(f"saved {out / AGENT_NAME}.zip, .json, {EVALUATION_NAME} and {CURVE_NAME}")
    print(f"{last - first + 1} episodes (seeds {first}..{last}); cost: {report['cost_unit']}")
    print(f"{'policy':<8}{'cost':>12}{'95% interval':>26}{'success':>9}")
    for name in POLICIES:
        row = report[name]
        interval = row["ci95"] or [row["mean_cost"]] * 2
        print(
            f"{name:<8}{row['mean_cost']:>12.2f}{f'[{interval[0]:.2f}, {interval[1]:.2f}]':>26}"
            f"{row['success_rate']:>9.0%}"
        )


def evaluation_report(
    env_id: str, seeds: range, episodes: dict, curve: list, training: dict, deterministic: bool
) -> dict:
    """The content of `evaluation.json`: "env_id", "cost_unit" (the task's), "seeds"
    ([first, last]), "training" (algo, timesteps, n_envs, seconds, steps_per_second),
    one `policy_summary` per policy ("agent", "random", "planner", on the same episodes)
    each with its episodes' "costs" ("agent" also with "deterministic": whether it took
    its most probable actions or sampled its policy), and "learning_curve" (timesteps,
    mean_cost, success_rate on the first CURVE_EPISODES episodes)."""
    report: dict = {
        "env_id": env_id,
        "cost_unit": ENV_TASKS[env_id].cost_unit,
        "seeds": [seeds.start, seeds.stop - 1],
        "training": training,
    }
    for name, runs in episodes.items():
        report[name] = {**policy_summary(runs), "costs": [float(e["cost"]) for e in runs]}
    report["agent"]["deterministic"] = deterministic
    report["learning_curve"] = [
        {"timesteps": step, "mean_cost": cost, "success_rate": success}
        for step, cost, success in curve
    ]
    return report


def _check_out(out: Path, overwrite: bool) -> None:
    """ValueError, before training, for an --out that holds what an earlier training wrote
    when `overwrite` is False (one that is not a directory `output_lock` refuses)."""
    agent = out / AGENT_NAME
    outputs = (model_file(agent), sidecar_file(agent), out / EVALUATION_NAME, out / CURVE_NAME)
    written = [path.name for path in outputs if path.exists()]
    if written and not overwrite:
        raise ValueError(
            f"--out {out} already holds {', '.join(written)} of an earlier training; "
            "pass --overwrite to replace them, or choose another directory"
        )
