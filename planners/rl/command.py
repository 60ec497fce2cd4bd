"""The `chronoenv train` command: train an agent, save it with its record, then evaluate it,
the random policy and the env's planner (`planners.rl.baselines`) on the same seeded
episodes, and write what a user reads: `evaluation.json` and `learning_curve.png`.

`chronoenv train ENV_ID --algo maskable_ppo --timesteps N --predictor fremen [--seed S]
[--out DIR [--overwrite]] [--n-envs N] [--episodes E] [--tensorboard DIR]`.
`add_train_arguments` / `run_train` are wired into `chronoenv.cli`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from chronoenv.atomic import committed_together
from chronoenv.envs import ENV_IDS, ENV_TASKS
from chronoenv.envs.rollout import Agent
from chronoenv.locks import output_lock
from planners.rl.agent import RandomAgent, RLAgent, acts_deterministically
from planners.rl.algorithms import (
    ALGORITHMS,
    DEFAULT_ALGO_KWARGS,
    MASKABLE_PPO,
    PPO,
    check_algorithm,
)
from planners.rl.baselines import planner_agent
from planners.rl.evaluate import evaluate_agent
from planners.rl.record import AGENT_NAME, model_file, sidecar_file
from planners.rl.report import plot_learning_curve, policy_summary, write_json
from planners.rl.train import (
    DEFAULT_TORCH_THREADS,
    limited_torch_threads,
    train_agent,
    training_config,
)

EVALUATION_NAME = "evaluation.json"
CURVE_NAME = "learning_curve.png"
CURVE_POINTS = 10  # evaluations along the training
CURVE_EPISODES = 20  # the first evaluation episodes, used for the curve
DEFAULT_N_ENVS = 8
# Evaluation episodes are seeded apart from training's (seed + i), and alike for every
# training seed, so agents trained with different seeds meet the same episodes.
FIRST_EVALUATION_SEED = 1_000_000


def add_train_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of `chronoenv train` to `parser` (run them with `run_train`)."""
    parser.add_argument("env_id", metavar="ENV_ID", help=f"one of {', '.join(ENV_IDS)}")
    parser.add_argument(
        "--algo", default=MASKABLE_PPO, help=f"{', '.join(ALGORITHMS)} (default {MASKABLE_PPO})"
    )
    parser.add_argument("--timesteps", type=int, default=10_000, help="env steps (default 10000)")
    parser.add_argument(
        "--predictor",
        default="fremen",
        help="what the agent forecasts: a name (default fremen) or a JSON spec such as "
        '\'{"name": "hist", "bins": 24}\'',
    )
    parser.add_argument(
        "--config",
        default=None,
        help='JSON object of the env config, e.g. \'{"world_options": {"n_rooms": 4}}\'',
    )
    parser.add_argument(
        "--algo-kwargs",
        default=None,
        help="JSON object of algorithm arguments over the defaults "
        f"({json.dumps(DEFAULT_ALGO_KWARGS[PPO])} for the PPOs), e.g. '{{\"n_steps\": 512}}'",
    )
    parser.add_argument("--seed", type=int, default=0, help="seeds the algorithm and the envs")
    parser.add_argument(
        "--n-envs",
        type=int,
        default=DEFAULT_N_ENVS,
        help=f"envs stepped together in one process (default {DEFAULT_N_ENVS}): the env's "
        "native vector env where it has one, else SB3's DummyVecEnv",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("results") / "train", help="output directory"
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the agent and evaluation an earlier training left in --out",
    )
    parser.add_argument("--tensorboard", type=Path, default=None, help="TensorBoard log dir")
    parser.add_argument(
        "--episodes", type=int, default=100, help="evaluation episodes per policy (default 100)"
    )
    parser.add_argument(
        "--torch-threads",
        type=int,
        default=DEFAULT_TORCH_THREADS,
        help=f"torch threads (default {DEFAULT_TORCH_THREADS}: small networks train faster)",
    )
    policy = parser.add_mutually_exclusive_group()
    policy.add_argument(
        "--deterministic",
        dest="deterministic",
        action="store_const",
        const=True,
        default=None,
        help="evaluate the agent's most probable actions",
    )
    policy.add_argument(
        "--stochastic",
        dest="deterministic",
        action="store_const",
        const=False,
        help="evaluate the agent sampling its policy (seeded by --seed); default for "
        "TopoNav (see planners.rl.agent.samples_by_default), else --deterministic",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_train(args: argparse.Namespace) -> int:
    """Run `chronoenv train` from the options of `add_train_arguments`; the exit status.

    Writes `<out>/agent.zip`, `<out>/agent.json` (the training record),
    `<out>/evaluation.json` and `<out>/learning_curve.png` (see `evaluation_report`), and
    prints the training speed and each policy's mean cost with its 95 % interval and
    success rate. An error prints `chronoenv train: error: ...` on stderr and returns 2.

    The run holds --out's lock (`chronoenv.locks.output_lock`: a second training into it is
    refused while this one runs), and the four files are committed together when it ends
    (`chronoenv.atomic.committed_together`): interrupted, it leaves the earlier agent, record,
    evaluation and curve as they were.
    """
    try:
        check_algorithm(args.algo)
        env_config = _json_object(args.config, "--config")
        predictor = _predictor(args.predictor)
        if args.episodes < 1:
            raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
        if args.timesteps < 1:
            raise ValueError(f"--timesteps must be at least 1, got {args.timesteps}")
        training_config(args.env_id, env_config, predictor)
        with output_lock(args.out), committed_together(args.out) as staging:
            _check_out(args.out, args.overwrite)
            _train_into(staging, args, env_config, predictor)
    except (ValueError, FileNotFoundError, ImportError) as err:
        print(f"chronoenv train: error: {err}", file=sys.stderr)
        return 2
    _print_results(args, predictor)
    return 0


def _train_into(staging: Path, args: argparse.Namespace, env_config: dict, predictor) -> None:
    """`run_train`'s training and evaluation, its files written into `staging`."""
    algo_kwargs = {
        **DEFAULT_ALGO_KWARGS.get(args.algo, {}),
        **_json_object(args.algo_kwargs, "--algo-kwargs"),
    }
    config = training_config(args.env_id, env_config, predictor)
    deterministic = acts_deterministically(args.env_id, args.deterministic)
    # Builds (and caches) the world and forecast, so a bad config fails before training
    # and the timing below is the training's.
    env = gym.make(args.env_id, config=config)
    planner = planner_agent(args.env_id, env)  # an env without one fails before training
    from planners.rl.curve import EvaluationCurve  # needs stable-baselines3

    seeds = range(FIRST_EVALUATION_SEED, FIRST_EVALUATION_SEED + args.episodes)
    curve = EvaluationCurve(
        args.env_id,
        config,
        seeds[:CURVE_EPISODES],
        max(args.timesteps // CURVE_POINTS, 1),
        flatten_from=env.observation_space,
        deterministic=deterministic,
        seed=args.seed,
    )
    started = time.perf_counter()
    model = train_agent(
        args.env_id,
        algo=args.algo,
        timesteps=args.timesteps,
        predictor=predictor,
        env_config=env_config,
        seed=args.seed,
        n_envs=args.n_envs,
        log_dir=args.tensorboard,
        progress=not args.no_progress,
        save_path=staging / AGENT_NAME,
        algo_kwargs=algo_kwargs,
        torch_threads=args.torch_threads,
        callbacks=[curve],
    )
    seconds = time.perf_counter() - started - curve.seconds
    with limited_torch_threads(args.torch_threads):
        policies: dict[str, Agent] = {
            "agent": RLAgent(model, deterministic, env.observation_space, args.seed),
            "random": RandomAgent(args.seed),
            "planner": planner,
        }
        episodes = {
            name: evaluate_agent(agent, args.env_id, config, seeds)
            for name, agent in policies.items()
        }
    env.close()
    steps = int(model.num_timesteps)
    training = {
        "algo": args.algo,
        "timesteps": steps,
        "n_envs": args.n_envs,
        "seconds": seconds,
        "steps_per_second": steps / seconds,
    }
    report = evaluation_report(args.env_id, seeds, episodes, curve.points, training, deterministic)
    write_json(staging / EVALUATION_NAME, report)
    unit = report["cost_unit"]
    plot_learning_curve(
        staging / CURVE_NAME,
        [(step, cost) for step, cost, _ in curve.points],
        # The lines on the curve's own episodes: a mean over all of them would not compare.
        {
            name: float(np.mean(report[name]["costs"][:CURVE_EPISODES]))
            for name in ("planner", "random")
        },
        unit,
        f"{args.algo} on {args.env_id} ({json.dumps(predictor)} forecast)\n"
        f"the first {min(CURVE_EPISODES, args.episodes)} evaluation episodes",
    )


def _print_results(args: argparse.Namespace, predictor) -> None:
    """What `run_train` prints once its files are in --out (read back from them)."""
    report = json.loads((args.out / EVALUATION_NAME).read_text(encoding="utf-8"))
    training = report["training"]
    steps, seconds = training["timesteps"], training["seconds"]
    first, last = report["seeds"]
    print(
        f"{args.env_id}: {args.algo}, predictor {json.dumps(predictor)}, "
        f"{'deterministic' if report['agent']['deterministic'] else 'sampled'} actions, "
        f"{steps} steps in {seconds:.1f} s ({steps / seconds:.0f} steps/s, evaluations excluded)"
    )
    print(f"saved {args.out / AGENT_NAME}.zip, .json, {EVALUATION_NAME} and {CURVE_NAME}")
    print(f"{args.episodes} episodes (seeds {first}..{last}); cost: {report['cost_unit']}")
    print(f"{'policy':<8}{'cost':>12}{'95% interval':>26}{'success':>9}")
    for name in ("agent", "random", "planner"):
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


def _predictor(text: str):
    """A --predictor value: a JSON object when it starts with "{", else a name."""
    return _json_object(text, "--predictor") if text.lstrip().startswith("{") else text


def _json_object(text: str | None, option: str) -> dict:
    """The JSON object in `text` (None: {}), else ValueError naming the option."""
    if text is None:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"{option}: not JSON ({err.msg} at column {err.colno})") from err
    if not isinstance(value, dict):
        raise ValueError(f"{option} must be a JSON object, got {text!r}")
    return value
