"""A tqdm progress bar over SB3 training (SB3's own `progress_bar=True` needs rich)."""

from __future__ import annotations

from typing import TextIO

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit
from tqdm import tqdm


class TqdmProgress(BaseCallback):
    """Drives a tqdm bar of the timesteps of one `learn()` call (n_envs per env step)."""

    def __init__(self, description: str = "training", file: TextIO | None = None):
        super().__init__()
        self.description = description
        self.file = file
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        total = steps_to_run(self.model, self.locals["total_timesteps"] - self.model.num_timesteps)
        self.bar = tqdm(total=total, desc=self.description, unit="step", file=self.file)

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


def steps_to_run(model, remaining: int) -> int:
    """The env steps `model.learn` takes to do `remaining` more: SB3 stops at the first
    whole round past them, a round being a rollout of `n_steps` per env (PPO), a collection
    of `train_freq` steps per env (DQN, counted in steps), else one step of every env."""
    round_steps = model.n_envs
    if isinstance(model, OnPolicyAlgorithm):
        round_steps *= model.n_steps
    elif isinstance(model, OffPolicyAlgorithm):
        every = model.train_freq  # a TrainFreq once the model is set up
        if isinstance(every, TrainFreq) and every.unit == TrainFrequencyUnit.STEP:
            round_steps *= every.frequency
    return -(-remaining // round_steps) * round_steps
