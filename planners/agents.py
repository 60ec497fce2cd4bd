"""Planners as agents: `agent.act(obs, info) -> int` inside the chronoenv envs, as an RL agent.

The layout read (chronoenv.envs.topo_nav): action k < max out-degree tries the k-th outgoing
edge of the current node (the world's edge order: a planner `Leg.action`), the last action
waits; `obs["node"]` is the current node's index (`info["node"]` for an env whose
observation is not a dict), `info["sim_time"]` the time and `info["action_mask"]` the valid
actions. Agents replan at every step: a failed attempt leaves the robot where it was and the
next call simply plans again from there (retrying, or going round, as the plan says).

Agents never take a masked action: when the planned one is masked they take the valid edge
whose end reaches the target earliest by the plan, else wait, else the first valid action.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence

import numpy as np

from planners.search import SearchPolicy
from planners.td_dijkstra import TimeDependentPlanner


def current_node(obs, info: Mapping) -> int:
    """The robot's node index: obs["node"] for a dict observation, else info["node"]."""
    if isinstance(obs, Mapping) and "node" in obs:
        return int(obs["node"])
    if "node" in info:
        return int(info["node"])
    raise ValueError("neither obs nor info has a 'node' entry: cannot tell where the robot is")


class RouteFollower:
    """Turns "go to node `target` now" into the env's action, by a planner's route."""

    def __init__(self, planner: TimeDependentPlanner):
        if not isinstance(planner, TimeDependentPlanner):
            raise ValueError(f"planner must be a TimeDependentPlanner, got {type(planner)}")
        self.planner = planner

    def action_towards(self, node: int, target: int, t: float, mask) -> int:
        """The action that follows the planned route from `node` at `t` to `target`."""
        mask = np.asarray(mask).astype(bool)
        wait = mask.shape[0] - 1
        if node == target:
            return self._valid(wait, mask)
        leg = self.planner.plan(node, target, t).legs[0]
        wanted = wait if leg.depart > t else leg.action
        if mask[wanted]:
            return wanted
        return self._fallback(node, target, t, mask)

    def _fallback(self, node: int, target: int, t: float, mask: np.ndarray) -> int:
        arrays, tables = self.planner.arrays, self.planner.tables
        first = int(arrays.indptr[node])
        best, best_arrival = None, np.inf
        for action in np.flatnonzero(mask[: arrays.out_degree[node]]).tolist():
            slot = first + action
            there = t + float(tables.cost[tables.bin(t), slot])
            arrival = self.planner.arrival_times(int(arrays.targets[slot]), there)[target]
            if arrival < best_arrival:
                best, best_arrival = action, arrival
        if best is not None:
            return best
        return self._valid(mask.shape[0] - 1, mask)

    @staticmethod
    def _valid(action: int, mask: np.ndarray) -> int:
        if mask[action]:
            return action
        valid = np.flatnonzero(mask)
        if valid.size == 0:
            raise ValueError("the action mask allows no action")
        return int(valid[0])


class NavigationAgent(RouteFollower):
    """Goes to `goal` (default: the observation's "goal") by the planner's routes."""

    def __init__(self, planner: TimeDependentPlanner, goal: Hashable | None = None):
        super().__init__(planner)
        self.goal = None if goal is None else planner.arrays.index_of_node(goal)

    def act(self, obs, info: Mapping) -> int:
        goal = self.goal
        if goal is None:
            if not (isinstance(obs, Mapping) and "goal" in obs):
                raise ValueError("no goal: give one to NavigationAgent or in obs['goal']")
            goal = int(obs["goal"])
        return self.action_towards(
            current_node(obs, info), goal, info["sim_time"], info["action_mask"]
        )


class PlacementAgent(RouteFollower):
    """Takes the info terminal to where `policy.choose(time)` puts it, and stays there."""

    def __init__(self, policy, planner: TimeDependentPlanner):
        super().__init__(planner)
        if not hasattr(policy, "choose"):
            raise ValueError(f"policy must have a choose(times) method, got {type(policy)}")
        self.policy = policy

    def act(self, obs, info: Mapping) -> int:
        t = info["sim_time"]
        target = int(self.policy.choose(t))
        return self.action_towards(current_node(obs, info), target, t, info["action_mask"])


class SearchAgent(RouteFollower):
    """Visits `places` in the order `policy` plans at the first step of an episode.

    The order is planned when the agent has none (after construction or `reset()`, or when
    `info["outcome"]` is "reset"); a place counts as visited once the robot stands on it
    (also on the way to another).
    """

    def __init__(self, policy: SearchPolicy, places: Sequence[Hashable]):
        if not isinstance(policy, SearchPolicy):
            raise ValueError(f"policy must be a SearchPolicy, got {type(policy).__name__}")
        super().__init__(policy.planner)
        self.policy = policy
        self.places = [policy.planner.arrays.index_of_node(p) for p in places]
        self.remaining: list[int] | None = None

    def reset(self) -> None:
        self.remaining = None

    def act(self, obs, info: Mapping) -> int:
        node, t = current_node(obs, info), info["sim_time"]
        if self.remaining is None or info.get("outcome") == "reset":
            self.remaining = list(self.policy.plan(node, t, self.places).places)
        self.remaining = [place for place in self.remaining if place != node]
        target = self.remaining[0] if self.remaining else node
        return self.action_towards(node, target, t, info["action_mask"])
