"""`chronoenv forecast`: what a temporal model fitted on a world folder's whole log expects of
its edges and nodes over the coming hours, as a table (CSV or JSON) and a figure.

The model is fitted per element on every attempt of traversals.csv (or those before `until`):
`p_success` on every attempt (a failure is a 0), the duration on the successes only (a
failure's duration is the time lost before giving up, not a traversal time), people on
people.csv's counts where the folder has one. The forecast may start after the log ends:
that is what it is for. Rules per element, as `chronoenv.core.forecast.build_forecast`'s:
an edge without attempts takes its reverse edge's, else the pooled success rate and its
length at the world's nominal speed; fewer than core's `MIN_SAMPLES` values (or all equal) give
their mean. Durations given success are clipped to the range of the edge's successful ones.
`duration_sd_s` is the spread of the model's predicted distribution where it has one
(`predict_distribution`: HyT-EM, HyT-KM), else empty.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from zoneinfo import ZoneInfo

import numpy as np

from chronoenv.app.compare.specs import spec_label
from chronoenv.core.forecast import duration_prior, predict_element
from chronoenv.core.models import ORACLE, make_predictor
from chronoenv.core.world import World
from chronoenv.data._files import PathLike
from chronoenv.data.world_folder import WorldFolder, WorldParts, edge_id, read_world_folder
from chronoenv.utils.atomic import atomic_path, write_text

FORMATS = (".csv", ".json")
CSV_COLUMNS = (
    *("kind", "element", "time", "local_time"),
    *("p_success", "duration_s", "duration_sd_s", "people"),
)
# Points of the duration grid a predicted distribution is summed over.
DURATION_GRID = 64
# The hours of the day whose maps the figure shows, and how many edges get a profile.
FIGURE_HOURS = (3.0, 8.0, 12.0, 18.0)
PROFILE_EDGES = 5

__all__ = ["WorldForecast", "forecast_world", "plot_forecast", "write_forecast"]


@dataclass(frozen=True)
class WorldForecast:
    """Per edge (`edges`, ids `from--to`) and row time (`times`, unix s): `p_success` and
    `duration` (s, given success), `duration_sd` (s) or None; per node `people` or None."""

    folder: Path
    world: str
    timezone: str
    model: str
    times: np.ndarray
    edges: tuple[str, ...]
    p_success: np.ndarray
    duration: np.ndarray
    duration_sd: np.ndarray | None
    nodes: tuple[str, ...]
    people: np.ndarray | None

    def local_times(self) -> list[str]:
        """The row times in the world's time zone, ISO 8601 with their offset."""
        zone = ZoneInfo(self.timezone)
        return [datetime.fromtimestamp(t, zone).isoformat() for t in self.times.tolist()]


def forecast_world(
    path: PathLike | WorldFolder,
    model: str | dict = "hist",
    start: float | None = None,
    hours: float = 24.0,
    step: float = 900.0,
    until: float | None = None,
) -> WorldForecast:
    """The forecast of the world folder `path` (or the folder as read) by `model` (a
    `chronoenv.core.models` spec),
    fitted on the log up to `until` (None: all of it), every `step` seconds for `hours`
    from `start` (unix s; None: the first whole step after the fitted log ends)."""
    if not (math.isfinite(hours) and hours > 0):
        raise ValueError(f"hours must be a positive number, got {hours}")
    if not (math.isfinite(step) and 0 < step <= hours * 3600):
        raise ValueError(f"step must be positive seconds within the {hours:g} hours, got {step}")
    if model == ORACLE or (isinstance(model, dict) and model.get("name") == ORACLE):
        raise ValueError("the oracle knows only the recorded past: choose a model to forecast")
    read = path if isinstance(path, WorldFolder) else read_world_folder(path)
    parts = read.parts
    estimator = make_predictor(model)
    log = parts.traversals
    kept = np.ones(len(log), dtype=bool) if until is None else log.start < until
    if not kept.any():
        raise ValueError(f"until={until} lies before the first attempt of {read.path}")
    if start is None:
        start = math.floor(float(log.start[kept][-1]) / step + 1) * step
    times = start + step * np.arange(math.ceil(hours * 3600 / step - 1e-9))
    p_success, duration, spread = _edge_tables(parts, kept, until, estimator, times)
    people = None
    if parts.people is not None:
        people = _people_table(parts, estimator, times, until)
    return WorldForecast(
        folder=read.path,
        world=parts.name,
        timezone=parts.timezone,
        model=model if isinstance(model, str) else spec_label(model),
        times=times,
        edges=tuple(edge_id(*e) for e in parts.edges),
        p_success=p_success,
        duration=duration,
        duration_sd=spread,
        nodes=tuple(parts.nodes),
        people=people,
    )


def _edge_tables(
    parts: WorldParts, kept: np.ndarray, until: float | None, estimator, times: np.ndarray
):
    """(p_success, duration given success, its spread or None), each (edges, times), from
    the attempts started before `until` (`kept` marks them in the log)."""
    edges = parts.edges
    log = parts.traversals
    lengths = {e: c.length_m for c in parts.corridors for e in c.directed}
    attempts = dict(zip(edges, _attempts_of(parts, until), strict=True))
    for edge in edges:  # an edge never tried stands in for by its reverse, as load_world does
        if attempts[edge][0].size == 0 and (edge[1], edge[0]) in attempts:
            attempts[edge] = attempts[edge[1], edge[0]]
    kept_success = log.success[kept]
    rate = float(kept_success.mean())
    good_times = log.duration[kept][kept_success]
    pooled = float(np.median(good_times)) if good_times.size else None
    shape = (len(edges), times.size)
    p_success, duration, spread = np.empty(shape), np.empty(shape), np.full(shape, np.nan)
    for row, edge in enumerate(edges):
        start, took, ok = attempts[edge]
        p_success[row], _ = _curve(estimator, start, ok.astype(float), times, rate, (0.0, 1.0))
        prior = duration_prior(lengths[edge], parts.nominal_speed, pooled, edge_id(*edge))
        good = took[ok]
        low, high = (good.min(), good.max()) if good.size else (prior, prior)
        duration[row], fitted = _curve(estimator, start[ok], good, times, prior, (low, high))
        if fitted is not None and hasattr(fitted, "predict_distribution") and high > low:
            spread[row] = _spread(fitted, times, np.linspace(low, high, DURATION_GRID))
    return p_success, duration, None if np.isnan(spread).all() else spread


def _attempts_of(parts: WorldParts, until: float | None):
    """Each edge's (times, durations, successes) of the attempts started before `until`."""
    per_edge = parts.traversals.of_edges(parts.edges)
    if until is None:
        return per_edge
    return [tuple(a[t < until] for a in (t, d, s)) for t, d, s in per_edge]


def _curve(estimator, times, values, at, prior: float, bounds):
    """(the predicted values at `at`, the fitted model or None where a constant stands):
    `predict_element`'s, and the values' mean where they are all equal."""
    if values.size and np.ptp(values) == 0:
        return np.full(at.size, values.mean()), None
    return predict_element(estimator, times, values, at, prior, bounds)


def _spread(fitted, times: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The standard deviation of the model's distribution over `grid` at each time."""
    weights = fitted.predict_distribution(times[:, None], grid)
    mean = weights @ grid
    return np.sqrt(np.maximum(weights @ grid**2 - mean**2, 0.0))


def _people_table(parts: WorldParts, estimator, times, until: float | None) -> np.ndarray:
    people = parts.people
    assert people is not None
    kept = people.time < (math.inf if until is None else until)
    names = np.array(people.node, dtype=object)
    pooled = float(people.count[kept].mean()) if kept.any() else 0.0
    table = np.empty((len(parts.nodes), times.size))
    for row, node in enumerate(parts.nodes):
        seen = kept & (names == node)
        counts = people.count[seen]
        top = counts.max() if counts.size else pooled
        table[row], _ = _curve(estimator, people.time[seen], counts, times, pooled, (0.0, top))
    return table


def write_forecast(
    forecast: WorldForecast, out: PathLike, world: World | None = None
) -> list[Path]:
    """Write `forecast` to `out` (.csv: one row per edge or node and time; .json: arrays
    per element) and its figure beside it (`out` with suffix .png, `plot_forecast`'s, of
    `world`); the paths written."""
    target = Path(out).expanduser()
    if target.suffix.lower() not in FORMATS:
        raise ValueError(f"--out must end in {' or '.join(FORMATS)}, got {str(out)!r}")
    target.parent.mkdir(parents=True, exist_ok=True)
    text = _csv(forecast) if target.suffix.lower() == ".csv" else _json(forecast)
    write_text(target, text)
    figure = plot_forecast(forecast, target.with_suffix(".png"), world)
    return [target, figure]


def _csv(forecast: WorldForecast) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    local = forecast.local_times()
    stamps = [repr(t) for t in forecast.times.tolist()]
    spread = forecast.duration_sd
    for row, edge in enumerate(forecast.edges):
        for b in range(forecast.times.size):
            sd = "" if spread is None or np.isnan(spread[row, b]) else f"{spread[row, b]:.6g}"
            p, d = forecast.p_success[row, b], forecast.duration[row, b]
            writer.writerow(("edge", edge, stamps[b], local[b], f"{p:.6g}", f"{d:.6g}", sd, ""))
    if forecast.people is not None:
        for row, node in enumerate(forecast.nodes):
            for b, count in enumerate(forecast.people[row].tolist()):
                writer.writerow(("node", node, stamps[b], local[b], "", "", "", f"{count:.6g}"))
    return buffer.getvalue()


def _json(forecast: WorldForecast) -> str:
    def column(values: np.ndarray | None, row: int) -> list[float | None] | None:
        if values is None:
            return None
        return [None if math.isnan(v) else v for v in values[row].tolist()]

    document = {
        "world": forecast.world,
        "timezone": forecast.timezone,
        "model": forecast.model,
        "times": forecast.times.tolist(),
        "local_times": forecast.local_times(),
        "edges": {
            edge: {
                "p_success": forecast.p_success[row].tolist(),
                "duration_s": forecast.duration[row].tolist(),
                "duration_sd_s": column(forecast.duration_sd, row),
            }
            for row, edge in enumerate(forecast.edges)
        },
        "nodes": None
        if forecast.people is None
        else {
            node: {"people": column(forecast.people, row)}
            for row, node in enumerate(forecast.nodes)
        },
    }
    return json.dumps(document, indent=1) + "\n"


def plot_forecast(forecast: WorldForecast, out: PathLike, world: World | None = None) -> Path:
    """The figure of `forecast`: the map of `world` (None: loaded from the forecast's folder)
    with each edge coloured by p_success at the rows nearest `FIGURE_HOURS` local time, and
    the profile over the forecast of the `PROFILE_EDGES` edges whose p_success changes most."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    from chronoenv.core.render import EDGE_COLOURS, MapRenderer
    from chronoenv.data.world_folder import load_world

    if world is None:
        world = load_world(forecast.folder)
    renderer = MapRenderer(world, width=400, height=300)
    local = forecast.local_times()
    hours = np.array([int(t[11:13]) + int(t[14:16]) / 60 for t in local])
    figure = Figure(figsize=(13, 6), dpi=90)
    for i, hour in enumerate(FIGURE_HOURS):
        b = int(np.argmin(np.abs((hours - hour + 12) % 24 - 12)))
        axes = figure.add_subplot(2, 4, (1, 2, 5, 6)[i])
        picture = renderer.draw(forecast.p_success[:, b], title="")
        axes.imshow(picture)
        axes.set_axis_off()
        axes.set_title(f"p_success at {local[b][11:16]} local", fontsize=9)
    renderer.close()
    colours = ScalarMappable(Normalize(0.0, 1.0), EDGE_COLOURS)
    figure.colorbar(colours, ax=figure.axes, location="left", shrink=0.6, label="p_success")
    profile = figure.add_subplot(1, 2, 2)
    change = np.ptp(forecast.p_success, axis=1)
    for row in np.argsort(-change, kind="stable")[:PROFILE_EDGES]:
        profile.plot(
            _hours_since_start(forecast), forecast.p_success[row], label=forecast.edges[row]
        )
    profile.set_xlabel(f"hours from {local[0][:16]} ({forecast.timezone})")
    profile.set_ylabel("p_success")
    profile.set_ylim(-0.02, 1.02)
    profile.legend(fontsize=7, loc="lower left")
    profile.set_title(
        f"{forecast.world}: the edges that change most ({forecast.model})", fontsize=9
    )
    target = Path(out)
    with atomic_path(target) as staging:
        figure.savefig(staging, format="png")
    return target


def _hours_since_start(forecast: WorldForecast) -> np.ndarray:
    return (forecast.times - forecast.times[0]) / 3600.0
