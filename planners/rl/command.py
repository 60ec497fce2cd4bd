"""The `chronoenv train` command: train an agent, save it with its record, then evaluate it
and the random policy on the same seeded episodes and print both.

`chronoenv train ENV_ID --algo ppo --timesteps N --predictor fremen [--seed S] [--out DIR]
[--n-envs N] [--tensorboard DIR]`. `add_train_arguments` / `run_train` are wired into
`chronoenv.cli`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym

from chronoenv.envs import ENV_IDS
from chronoenv.envs.tasks import ENV_TASKS
from planners.rl.agent import RandomAgent, RLAgent
from planners.rl.algorithms import ALGORITHMS, PPO, check_algorithm
from planners.rl.evaluate import evaluate_agent, summarize
from planners.rl.train import (
    DEFAULT_TORCH_THREADS,
    limited_torch_threads,
    train_agent,
    training_config,
)

AGENT_NAME = "agent"  # <out>/agent.zip, <out>/agent.json
EVALUATION_NAME = "evaluation.json"
# Evaluation episodes are seeded apart from training's (seed + i), and alike for every
# training seed, so agents trained with different seeds meet the same episodes.
FIRST_EVALUATION_SEED = 1_000_000


def add_train_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of `chronoenv train` to `parser` (run them with `run_train`)."""
    parser.add_argument("env_id", metavar="ENV_ID", help=f"one of {', '.join(ENV_IDS)}")
    parser.add_argument("--algo", default=PPO, help=f"{', '.join(ALGORITHMS)} (default {PPO})")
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
        help="JSON object of further algorithm arguments, e.g. '{\"n_steps\": 512}'",
    )
    parser.add_argument("--seed", type=int, default=0, help="seeds the algorithm and the envs")
    parser.add_argument("--n-envs", type=int, default=1, help="envs stepped together")
    parser.add_argument(
        "--out", type=Path, default=Path("results") / "train", help="output directory"
    )
    parser.add_argument("--tensorboard", type=Path, default=None, help="TensorBoard log dir")
    parser.add_argument(
        "--episodes", type=int, default=20, help="evaluation episodes per policy (default 20)"
    )
    parser.add_argument(
        "--torch-threads",
        type=int,
        default=DEFAULT_TORCH_THREADS,
        help=f"torch threads (default {DEFAULT_TORCH_THREADS}: small networks train faster)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_train(args: argparse.Namespace) -> int:
    """Run `chronoenv train` from the options of `add_train_arguments`; the exit status.

    Writes `<out>/agent.zip`, `<out>/agent.json` (the training record) and
    `<out>/evaluation.json` (every evaluation episode of the agent and the random policy)
    and prints the training speed and both policies' mean return, cost and success. An
    error prints `chronoenv train: error: ...` on stderr and returns 2.
    """
    try:
        check_algorithm(args.algo)
        env_config = _json_object(args.config, "--config")
        predictor = _predictor(args.predictor)
        algo_kwargs = _json_object(args.algo_kwargs, "--algo-kwargs")
        config = training_config(args.env_id, env_config, predictor)
        if args.episodes < 1:
            raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
        # Builds (and caches) the world and forecast, so a bad config fails before training
        # and the timing below is the training's.
        gym.make(args.env_id, config=config).close()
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
            save_path=args.out / AGENT_NAME,
            algo_kwargs=algo_kwargs,
            torch_threads=args.torch_threads,
        )
        seconds = time.perf_counter() - started
        seeds = range(FIRST_EVALUATION_SEED, FIRST_EVALUATION_SEED + args.episodes)
        with limited_torch_threads(args.torch_threads):
            episodes = {
                "agent": evaluate_agent(RLAgent(model), args.env_id, config, seeds),
                "random": evaluate_agent(RandomAgent(args.seed), args.env_id, config, seeds),
            }
    except (ValueError, FileNotFoundError, ImportError) as err:
        print(f"chronoenv train: error: {err}", file=sys.stderr)
        return 2
    (args.out / EVALUATION_NAME).write_text(json.dumps(episodes, indent=1) + "\n")
    steps = int(model.num_timesteps)
    print(
        f"{args.env_id}: {args.algo}, predictor {json.dumps(predictor)}, "
        f"{steps} steps in {seconds:.1f} s ({steps / seconds:.0f} steps/s)"
    )
    print(f"saved {args.out / AGENT_NAME}.zip, .json and {EVALUATION_NAME}")
    print(
        f"{args.episodes} episodes (seeds {seeds.start}..{seeds.stop - 1}); "
        f"cost: {ENV_TASKS[args.env_id].cost_unit}"
    )
    print(f"{'policy':<8}{'return':>10}{'cost':>10}{'success':>9}{'length':>8}{'invalid':>9}")
    for name, runs in episodes.items():
        s = summarize(runs)
        print(
            f"{name:<8}{s['return']:>10.2f}{s['cost']:>10.1f}{s['success']:>9.0%}"
            f"{s['length']:>8.1f}{s['invalid_actions']:>9.1f}"
        )
    return 0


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
