"""The learning curve: the agent under training evaluated every `every` timesteps on the
same seeded episodes (an SB3 callback)."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

from gymnasium.spaces import Space
from stable_baselines3.common.callbacks import BaseCallback

from planners.rl.agent import RLAgent
from planners.rl.evaluate import evaluate_agent, summarize


class EvaluationCurve(BaseCallback):
    """Evaluates the model on `seeds` of `env_id` made with `config` every `every`
    timesteps and at the end of training, as an `RLAgent` (`flatten_from`, `deterministic`
    and `seed` as there: most probable or sampled actions); `points` holds the (timesteps,
    mean task cost, success rate) of each evaluation, `seconds` the time they took (to
    tell the training's own speed)."""

    def __init__(
        self,
        env_id: str,
        config: Mapping,
        seeds: Sequence[int],
        every: int,
        flatten_from: Space | None = None,
        deterministic: bool = True,
        seed: int | None = 0,
    ):
        super().__init__()
        if every < 1:
            raise ValueError(f"every must be a positive number of timesteps, got {every}")
        self.env_id, self.config, self.seeds, self.every = env_id, dict(config), seeds, every
        self.flatten_from = flatten_from
        self.deterministic, self.seed = deterministic, seed
        self.points: list[tuple[int, float, float]] = []
        self._next = every
        self.seconds = 0.0

    def _evaluate(self) -> None:
        started = time.perf_counter()
        agent = RLAgent(self.model, self.deterministic, self.flatten_from, self.seed)
        episodes = evaluate_agent(agent, self.env_id, self.config, self.seeds)
        summary = summarize(episodes)
        self.points.append((int(self.num_timesteps), summary["cost"], summary["success"]))
        self.seconds += time.perf_counter() - started

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._evaluate()
            self._next += self.every
        return True

    def _on_training_end(self) -> None:
        if not self.points or self.points[-1][0] != self.num_timesteps:
            self._evaluate()
