"""A tqdm progress bar over SB3 training (SB3's own `progress_bar=True` needs rich)."""

from __future__ import annotations

from typing import TextIO

from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm


class TqdmProgress(BaseCallback):
    """Drives a tqdm bar of the timesteps of one `learn()` call (n_envs per env step)."""

    def __init__(self, description: str = "training", file: TextIO | None = None):
        super().__init__()
        self.description = description
        self.file = file
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        total = self.locals["total_timesteps"] - self.model.num_timesteps
        self.bar = tqdm(total=total, desc=self.description, unit="step", file=self.file)

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
