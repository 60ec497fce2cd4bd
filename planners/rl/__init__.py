"""RL agents on the registered chronoenv envs: train stable-baselines3 PPO / DQN and
sb3-contrib MaskablePPO with `MultiInputPolicy` on the forecast of any predictor, save and
load them with a JSON training record, act through the planners' `act(obs, info) -> int`,
and run any such agent (planner or RL) on the same seeded episodes (`evaluate_agent`).

stable-baselines3 and sb3-contrib (the optional extra `rl`) are imported only when a model
is trained or loaded, so this package and `evaluate_agent` work without them.
"""

from planners.rl.agent import RandomAgent, RLAgent
from planners.rl.algorithms import ALGORITHMS
from planners.rl.evaluate import evaluate_agent, summarize
from planners.rl.record import TrainingRecord, read_record
from planners.rl.train import (
    LoadedAgent,
    limited_torch_threads,
    load_agent,
    save_agent,
    train_agent,
    training_config,
)

__all__ = [
    "ALGORITHMS",
    "LoadedAgent",
    "RLAgent",
    "RandomAgent",
    "TrainingRecord",
    "evaluate_agent",
    "limited_torch_threads",
    "load_agent",
    "read_record",
    "save_agent",
    "summarize",
    "train_agent",
    "training_config",
]
