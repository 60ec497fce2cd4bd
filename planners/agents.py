"""Planners as agents: `agent.act(obs, info) -> int` inside the chronoenv envs, as an RL agent.

Every env gives `obs["node"]` (the robot's node index; `info["node"]` is read for an env
whose observation is not a dict), `info["sim_time"]`, `info["action_mask"]`, and
`info["duration"]` 0 right after a reset.

- TopoNav (`NavigationAgent`): action k < max out-degree tries the k-th outgoing edge of the
  current node (the world's edge order: a planner `Leg.action`), the last action waits. The
  agent replans at every step: a failed attempt leaves the robot where it was and the next
  call plans again from there (retrying, waiting or going round, as the plan says). When
  the planner has an `EdgeBelief`, the agent first tells it how its last attempt went
  (`info["outcome"]` "moved" or "failed"), so the plan reads the revised belief; it forgets
  the attempts when time runs backwards (a new episode earlier in the act part) and on
  `forget()`. Every attempt the agent makes is logged in `attempts` as (edge, start time,
  duration, success), cleared by `forget()`. When the planned action is masked it takes the
  valid edge whose end reaches the goal earliest by the plan, else waits, else the first
  valid action.
- InfoTerminal (`TerminalAgent`, `ShiftAgent`) and PersonSearch (`SearchAgent`): action n
  goes to node n. A masked place is replaced by the current node, else the first valid one.

No agent takes a masked action.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence

import numpy as np

from planners.placement import PlacementPolicy, ShiftPlanner
from planners.search_order import SearchPolicy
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
        self._tried: tuple[int, float] | None = None  # (edge, time) of the last attempt
        self.attempts: list[tuple[int, float, float, bool]] = []

    def forget(self) -> None:
        """Forget the attempts of the episode (a new one begins)."""
        self._tried = None
        self.attempts = []
        if self.planner.belief is not None:
            self.planner.belief.forget()

    def observe(self, info: Mapping) -> None:
        """Log how the last attempt went and tell the planner's belief (see the module doc);
        call it once more after the episode's last step."""
        belief = self.planner.belief
        t = float(info["sim_time"])
        if belief is not None and t < belief.latest:
            belief.forget()
        outcome = info.get("outcome")
        if self._tried is not None and outcome in ("moved", "failed"):
            edge, start = self._tried
            success = outcome == "moved"
            self.attempts.append((edge, start, float(info["duration"]), success))
            if belief is not None:
                belief.observe(edge, start, success)
        self._tried = None

    def action_towards(self, node: int, target: int, t: float, mask) -> int:
        """The action that follows the planned route from `node` at `t` to `target`."""
        mask = np.asarray(mask).astype(bool)
        wait = mask.shape[0] - 1
        if node == target:
            return self._valid(wait, mask)
        leg = self.planner.plan(node, target, t).first_leg()
        if leg is None:  # unreachable: node != target
            raise ValueError(f"no route from node {node} to {target}")
        wanted = wait if leg.depart > t else leg.action
        if not mask[wanted]:
            wanted = self._fallback(node, target, t, mask)
        degree = int(self.planner.arrays.out_degree[node])
        if wanted < degree:
            slot = int(self.planner.arrays.indptr[node]) + wanted
            self._tried = (int(self.planner.arrays.edge_of_slot[slot]), t)
        return wanted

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
        self.observe(info)
        return self.action_towards(
            current_node(obs, info), goal, info["sim_time"], info["action_mask"]
        )


class PlaceAgent:
    """Base of the agents whose action is a place: InfoTerminal and PersonSearch, where
    action n sends the robot to node n (its current node: stay, or look again).

    A masked place is replaced by the current node if that is valid, else the first valid.
    """

    @staticmethod
    def valid_place(place: int, node: int, mask) -> int:
        mask = np.asarray(mask).astype(bool)
        for candidate in (place, node):
            if mask[candidate]:
                return int(candidate)
        return RouteFollower._valid(0, mask)


class TerminalAgent(PlaceAgent):
    """InfoTerminal: each slot, the place `policy.choose(slot start)` (a placement policy of
    `planners.placement`, whose window should be the env's slot length).
    """

    def __init__(self, policy: PlacementPolicy):
        if not isinstance(policy, PlacementPolicy):
            raise ValueError(f"policy must have a choose(times) method, got {type(policy)}")
        self.policy = policy

    def act(self, obs, info: Mapping) -> int:
        place = int(self.policy.choose(info["sim_time"]))
        return self.valid_place(place, current_node(obs, info), info["action_mask"])


class ShiftAgent(PlaceAgent):
    """InfoTerminal: a `ShiftPlanner`'s places for the whole shift of `n_slots` slots,
    planned at the episode's first step (`info["duration"]` 0, as after a reset).
    """

    def __init__(self, planner: ShiftPlanner, n_slots: int):
        if not isinstance(planner, ShiftPlanner):
            raise ValueError(f"planner must be a ShiftPlanner, got {type(planner).__name__}")
        self.planner = planner
        self.n_slots = n_slots
        self.places: np.ndarray | None = None
        self.shift_start = 0.0

    def act(self, obs, info: Mapping) -> int:
        node, t = current_node(obs, info), info["sim_time"]
        if self.places is None or info.get("duration") == 0:
            self.places = self.planner.plan(node, t, self.n_slots)
            self.shift_start = t
        slot = round((t - self.shift_start) / self.planner.slot_seconds)
        place = int(self.places[min(max(slot, 0), self.n_slots - 1)])
        return self.valid_place(place, node, info["action_mask"])


class SearchAgent(PlaceAgent):
    """PersonSearch: the places in the order `policy` plans (`SearchPolicy.plan`), one per
    step. The order is planned at the episode's first step (`info["duration"]` 0, as after
    a reset) and again, from where the robot is, once every place has been looked at (the
    person may have moved). `places` defaults to every node.
    """

    def __init__(self, policy: SearchPolicy, places: Sequence[Hashable] | None = None):
        if not isinstance(policy, SearchPolicy):
            raise ValueError(f"policy must be a SearchPolicy, got {type(policy).__name__}")
        self.policy = policy
        arrays = policy.planner.arrays
        if places is None:
            places = range(arrays.n_nodes)
        self.places = [arrays.index_of_node(p) for p in places]
        self.remaining: list[int] = []

    def act(self, obs, info: Mapping) -> int:
        node, t = current_node(obs, info), info["sim_time"]
        if not self.remaining or info.get("duration") == 0:
            self.remaining = list(self.policy.plan(node, t, self.places).places)
        return self.valid_place(self.remaining.pop(0), node, info["action_mask"])
