"""What every chronoenv task shares: config, world and forecast, the act-part clock, time
features, config checks, action checks and masks, the info dict and the rendering hook.

Worlds, forecasts and the tables derived from them are built once per process
(`chronoenv.data.worlds`): envs only read them, so many envs (a SyncVectorEnv of 64, say) share
one copy.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import MISSING, dataclass, fields
from datetime import datetime
from typing import Any, ClassVar, TypeVar
from zoneinfo import ZoneInfo

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from chronoenv.core.forecast import ORACLE
from chronoenv.core.timegrid import DAY, DAYS, HOUR, WEEK, TimeWindow
from chronoenv.core.world import World
from chronoenv.data.worlds import SYNTHETIC, derived, forecast_for, resolve_world
from chronoenv.envs.env_task import EnvTask
from chronoenv.tasks.definition import fitting_starts
from chronoenv.utils.checks import is_integer, is_number, positive_number
from predictors._local_time import local_seconds, utc_of_local
from predictors.hypertime import hypertime_features

TIME_FEATURES = 4  # cos and sin of the day, cos and sin of the week
T = TypeVar("T")


@dataclass(frozen=True, eq=False)
class ActClock:
    """The cells of the world's clock that overlap its act part: the envs' truth look-ups.

    Cell c covers [origin + c step, origin + (c + 1) step). `times[c]` is where the truth is
    asked for the cell: its start, or the act part's start for a first cell that begins
    before it. `features[c]` are the time features at `times[c]` (read-only float32, shape
    (count, 4)): cos and sin of 2 pi s / day and of 2 pi s / week, s the local seconds of
    `times[c]` on the world's clock (`timezone`, the one episode start windows are read on:
    an agent sees the hour people keep, daylight saving included), from
    `predictors.hypertime.hypertime_features`.
    """

    origin: float
    step: float
    count: int
    start: float
    end: float
    times: np.ndarray
    features: np.ndarray
    timezone: str

    @classmethod
    def of(cls, world: World) -> ActClock:
        return derived(world, "act clock", lambda: cls._build(world))

    @classmethod
    def _build(cls, world: World) -> ActClock:
        clock = world.clock
        start, end = world.act_span
        first = math.floor((start - clock.start) / clock.step)
        count = math.ceil((end - clock.start) / clock.step - 1e-9) - first
        origin = clock.start + first * clock.step
        times = np.maximum(origin + clock.step * np.arange(count), start)
        local = local_seconds(times, world.timezone)
        features = hypertime_features(local, np.array([DAY, WEEK])).astype(np.float32)
        times, features = readonly(times), readonly(features)
        return cls(origin, clock.step, count, start, end, times, features, world.timezone)

    def cell(self, t: float) -> int:
        """The cell holding time t; the last cell for a t at or after the act part's end (an
        episode's final time). t before the act part is not checked."""
        return min(int((t - self.origin) // self.step), self.count - 1)

    def deadline(self, start: float, seconds: float) -> float:
        """When an episode started at `start` that may last `seconds` ends: then, or at the
        act part's end."""
        return min(start + seconds, self.end)


def uniform_pick(values: np.ndarray, u: float) -> Any:
    """The element of `values` that a uniform draw u in [0, 1) picks: each with chance
    1 / values.size (how the envs draw an episode's start among allowed values)."""
    return values[int(u * values.size)]


def reset_options(options: Mapping | None, allowed: tuple[str, ...], owner: str) -> dict:
    """The reset options as a dict; ValueError for a key not in `allowed` (naming `owner`)."""
    return checked_keys(options, ("options", "reset option"), list(allowed), owner)


def checked_keys(given: Mapping | None, names: tuple[str, str], allowed: list, owner: str) -> dict:
    """`given` (None: empty) as a dict; ValueError unless it is a mapping of keys in
    `allowed`. `names`: what `given` is called and what one key is ("config", "config key"),
    for the messages, which also name `owner`."""
    if given is None:
        return {}
    what, key = names
    if not isinstance(given, Mapping):
        raise ValueError(f"{what} must be a dict, got {type(given).__name__}")
    unknown = sorted(set(given) - set(allowed), key=str)
    if unknown:
        raise ValueError(f"unknown {key} {unknown[0]!r} for {owner}; valid: {allowed}")
    return dict(given)


def with_config_keys(config: Mapping | None, config_keys: Mapping[str, Any]) -> Mapping | None:
    """`config` with the config keys given as keyword arguments (`gym.make(env_id,
    world=PATH)`) merged over it; ValueError for a key given both ways. A `config` that is
    not a mapping is left to `configure` to refuse."""
    if not config_keys:
        return config
    if config is None:
        return dict(config_keys)
    if not isinstance(config, Mapping):
        return config
    both = sorted(set(config) & set(config_keys), key=str)
    if both:
        raise ValueError(
            f"config key {both[0]!r} is given both in config and as a keyword argument: give "
            "it once"
        )
    return {**config, **config_keys}


def time_option(value, clock: ActClock, name: str = "start_time") -> float:
    """A start time option: a finite unix time inside the act part, else ValueError."""
    if not is_number(value):
        raise ValueError(f"options[{name!r}] must be a unix time in seconds, got {value!r}")
    t = float(value)
    if not (math.isfinite(t) and clock.start <= t < clock.end):
        raise ValueError(
            f"options[{name!r}] = {value!r} lies outside the act part [{clock.start}, {clock.end})"
        )
    return t


def node_option(world: World, value, name: str) -> int:
    """A node option (name or index) as an index, else ValueError naming the option."""
    try:
        return world.index_of_node(value)
    except (ValueError, TypeError) as err:
        raise ValueError(f"options[{name!r}]: {err}") from err


class ChronoEnv(gym.Env, ABC):
    """Base of the chronoenv tasks: a world, the agent's forecast of it, and the act clock.

    Configuration follows highway-env: `default_config()` (a classmethod, extended by each
    task) holds every key, a user `config` dict overrides some; an unknown key is an error.
    Config keys may also be given as keyword arguments, as Gymnasium users expect
    (`gym.make("chronoenv/TopoNav-v0", world="PATH", predictor="hist")`), merged over
    `config`; a key given both ways is a ValueError naming it.
    Base keys:

    - "world": a name of `chronoenv.data.worlds.WORLDS` ("synthetic", the default, is built in
      and needs no data; the others are recorded), the path of a world folder (a directory
      holding world.toml, `chronoenv.data.world_folder`) or a `chronoenv.World`;
    - "world_options": keyword arguments of the world's builder (e.g. {"seed": 1} or
      {"split": 0.6}; a world folder's: "split", "window" and "fingerprint", the content
      it must have);
    - "data_dir": the recorded datasets' root (None: CHRONOENV_DATA, else ../shared/datasets);
    - "predictor": what the agent believes, a `chronoenv.core.models` spec: "static",
      "oracle" (the truth), or a model such as "fremen" or {"name": "hist", "bins": 24};
    - "forecast_step": seconds per bin of the forecast tables (default 900).

    The world scores the agent; the forecast only feeds its observation. Subclasses set
    `task` (their module's `TASK`, an `chronoenv.envs.env_task.EnvTask`) and `settings_class` (the
    dataclass of their own keys, one field per key): `default_config()` is the base keys,
    the task's settings and the dataclass's field defaults, each declared once. They set
    `action_space`, `observation_space` and `_mask` (the current action mask), and give
    `_render_scene()` for `render()`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012 (gymnasium's)
    task: ClassVar[EnvTask]
    settings_class: ClassVar[type]
    _mask: np.ndarray

    def __init__(
        self, config: Mapping | None = None, render_mode: str | None = None, **config_keys: Any
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got "
                f"{render_mode!r}"
            )
        self.render_mode = render_mode
        self.config = self.configure(with_config_keys(config, config_keys))
        world = resolve_world(
            self.config["world"], self.config["data_dir"], self.config["world_options"]
        )
        self.world = self._task_world(world)
        step = option(self.config, "forecast_step", positive_number)
        self.forecast = forecast_for(self.world, self.config["predictor"], step)
        self.clock = ActClock.of(self.world)
        self._renderer = None

    @classmethod
    def default_config(cls) -> dict:
        """Every configuration key with its default: the base keys (see the class
        docstring), the task's settings, and the defaults of `settings_class`'s fields."""
        return {
            "world": SYNTHETIC,
            "world_options": {},
            "data_dir": None,
            "predictor": "fremen",
            "forecast_step": 900.0,
            **cls.task.settings,
            **field_defaults(cls.settings_class),
        }

    @classmethod
    def configure(cls, config: Mapping | None) -> dict:
        """`default_config()` updated by `config`; ValueError for a key it does not have."""
        merged = cls.default_config()
        names = ("config", "config key")
        merged.update(checked_keys(config, names, sorted(merged), cls.__name__))
        return merged

    def _task_world(self, world: World) -> World:
        """The world the task runs on, from the configured one (a hook for subclasses)."""
        return world

    def action_masks(self) -> np.ndarray:
        """The valid actions now, as bool (for sb3-contrib's MaskablePPO)."""
        return self._mask.astype(bool)

    def render(self):
        """An (H, W, 3) uint8 picture of the map for render_mode "rgb_array", else None."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from chronoenv.core.render import MapRenderer

            self._renderer = MapRenderer(self.world)
        return self._renderer.draw(**self._render_scene())

    @abstractmethod
    def _render_scene(self) -> dict:
        """The keyword arguments of `MapRenderer.draw` for the current state."""

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    @staticmethod
    def _info(sim_time: float, duration: float, mask: np.ndarray) -> dict:
        return {"sim_time": sim_time, "duration": duration, "action_mask": mask}


class ResetNeeded(gym.error.ResetNeeded, RuntimeError):
    """A step outside an episode (after its end, or before the first reset), as Gymnasium's
    `OrderEnforcing` wrapper raises it."""


def check_action(space: spaces.Discrete, action: Any) -> int:
    """`action` as an int if it is an integer that `space` contains: an int, a numpy integer
    or a one-element integer array (what SB3 and `action_space.sample()` give); else
    ValueError: a float such as 1.7, a string such as "0" or a bool is not an action.
    O(1): the bounds are compared directly (`Discrete.contains` costs some 5 us a step)."""
    value = action
    if type(value) is not int:
        if isinstance(value, np.ndarray) and value.size == 1 and value.dtype.kind in "iu":
            value = value.reshape(()).item()
        if not is_integer(value):
            raise ValueError(f"action {action!r} is not in {space}: not an integer")
        value = int(value)
    start = int(space.start)
    if not start <= value < start + int(space.n):
        raise ValueError(f"action {action!r} is not in {space}")
    return value


def field_defaults(settings_class: type) -> dict[str, Any]:
    """The fields of a Settings dataclass that have defaults, with them."""
    return {f.name: f.default for f in fields(settings_class) if f.default is not MISSING}


def shading_label(what: str, model: str) -> str:
    """What colours a rendered map, for its title: "edges: the truth" when `model` is the
    oracle, else e.g. "people: fremen forecast"."""
    return f"{what}: the truth" if model == ORACLE else f"{what}: {model} forecast"


def local_label(t: float, timezone: str) -> str:
    """A unix time as a short label of the local time in `timezone` for titles, e.g.
    "Mon 2024-01-15 09:30"."""
    return datetime.fromtimestamp(t, ZoneInfo(timezone)).strftime("%a %Y-%m-%d %H:%M")


def option(config: Mapping, key: str, check: Callable[[Any, str], T]) -> T:
    """config[key] through `check` (a `chronoenv.utils.checks` function), the error naming
    the key."""
    return check(config[key], f"config[{key!r}]")


def window_option(config: Mapping, hours_key: str | None, days_key: str) -> TimeWindow:
    """The window of config[hours_key] ((first, last) hours of the world's local day, or
    None for the whole day; no key: the whole day) on config[days_key] (one of `DAYS`);
    ValueError naming the key."""
    days = config[days_key]
    if days not in DAYS:
        raise ValueError(f"config[{days_key!r}] must be one of {DAYS}, got {days!r}")
    hours = None if hours_key is None else config[hours_key]
    return TimeWindow.of(hours, days, f"config[{hours_key!r}]")


def daily_starts(
    world: World, clock: ActClock, start_hour: float, seconds: float, window: TimeWindow, what: str
) -> np.ndarray:
    """The times, at `start_hour` local time of each day, from which `seconds` (a shift, a
    working day) lie wholly inside the act part, on the days `window` holds; read-only.

    Raises ValueError, naming `what` and the world, when no day holds one.
    """
    first, last = local_seconds(np.array([clock.start, clock.end]), clock.timezone)
    local_days = np.arange(math.floor(first / DAY) * DAY, last + DAY, DAY)
    starts = utc_of_local(local_days + start_hour * HOUR, clock.timezone)
    inside = fitting_starts(starts, clock, window, seconds)
    if not inside.any():
        days = DAYS[0] if window.weekdays_only else DAYS[1]
        raise ValueError(
            f"the act part of world {world.name!r} holds no whole {what} of "
            f"{seconds / HOUR:g} h from {start_hour:g} h local time on the days {days!r}"
        )
    return readonly(starts[inside])


def readonly(array: np.ndarray) -> np.ndarray:
    """`array`, marked read-only: a table observations are views of, never changed."""
    array.flags.writeable = False
    return array
