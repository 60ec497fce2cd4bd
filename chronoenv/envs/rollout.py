"""One episode of an agent in a chronoenv env: `rollout`, defined with the tasks
(`chronoenv.tasks.rollout`) that run it, and importable from here beside the envs."""

from chronoenv.tasks.rollout import Agent, Episode, rollout

__all__ = ["Agent", "Episode", "rollout"]
