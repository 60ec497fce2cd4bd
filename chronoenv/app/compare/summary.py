"""The summary of a comparison: `summary.csv`, `summary.md` (a table per task) and figures
(prediction error vs task cost per model, the key plot; cost per model with intervals)."""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import Any, get_args, get_type_hints

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from chronoenv.app.compare.metrics import (
    CI_LEVEL,
    CVAR_LEVEL,
    ORACLE_LABEL,
    SummaryRow,
    TaskSummary,
)
from chronoenv.app.compare.task_envs import TASKS
from chronoenv.core.models import STATIC
from chronoenv.utils.atomic import atomic_path, open_regular, write_text
from chronoenv.utils.markdown import markdown_table
from chronoenv.utils.stats import Interval

ROW_COLOURS = {STATIC: "tab:red", ORACLE_LABEL: "tab:green"}
MAX_SUMMARY_BYTES = 64 * 2**20  # a line per (task, row): a few KiB in practice

__all__ = [
    "CSV_COLUMNS",
    "SummaryLine",
    "plot_costs",
    "plot_error_vs_cost",
    "read_csv",
    "task_table",
    "write_csv",
    "write_markdown",
]


def _number(value: float | None, digits: int = 4) -> str:
    return "n/a" if value is None else f"{value + 0.0:.{digits}g}"  # + 0.0: no "-0"


@dataclass(frozen=True)
class SummaryLine:
    """One line of summary.csv: a (task, model) row's numbers, None where undefined (an
    empty field). The fields are the file's columns, in order."""

    task: str
    model: str
    trials: int
    failed_trials: int
    episodes: int | None
    mean_cost: float | None
    ci_low: float | None
    ci_high: float | None
    done_rate: float | None
    gap_closed: float | None
    saving: float | None
    saving_ci_low: float | None
    saving_ci_high: float | None
    regret: float | None
    regret_ci_low: float | None
    regret_ci_high: float | None
    cvar90: float | None
    error_metric: str | None
    prediction_error: float | None
    prediction_error_all: float | None
    prediction_error_used: float | None

    @classmethod
    def of(cls, row: SummaryRow) -> SummaryLine:
        return cls(
            row.task,
            row.model,
            row.trials,
            row.failed_trials,
            None if row.cost is None else row.cost.n,
            *_mean_low_high(row.cost),
            row.done_rate,
            row.gap_closed,
            *_mean_low_high(row.saving),
            *_mean_low_high(row.regret),
            row.cvar,
            row.error_metric,
            row.prediction_error,
            row.prediction_error_all,
            row.prediction_error_used,
        )


def _mean_low_high(
    interval: Interval | None,
) -> tuple[float | None, float | None, float | None]:
    """(mean, low, high) of an interval; all None for none."""
    return (None, None, None) if interval is None else (interval.mean, interval.low, interval.high)


CSV_COLUMNS = tuple(f.name for f in fields(SummaryLine))


def write_csv(summaries: Sequence[TaskSummary], path: str | Path) -> Path:
    """One line per (task, model) with the columns `CSV_COLUMNS` (empty: undefined)."""
    path = Path(path)
    with atomic_path(path) as temporary, temporary.open("w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(CSV_COLUMNS)
        for summary in summaries:
            for row in summary.rows:
                line = SummaryLine.of(row)
                writer.writerow(["" if v is None else str(v) for v in astuple(line)])
    return path


def read_csv(path: str | Path) -> list[SummaryLine]:
    """The lines of a summary.csv written by `write_csv`; ValueError naming the file and
    line for another header, a short line or a value of the wrong type, and naming the file
    for one that is not a regular file or is over MAX_SUMMARY_BYTES (`UnsafeFileError`)."""
    path = Path(path)
    hints = get_type_hints(SummaryLine)
    with open_regular(path, "r", max_bytes=MAX_SUMMARY_BYTES) as file:
        reader = csv.reader(file)
        header = tuple(next(reader, ()))
        if header != CSV_COLUMNS:
            raise ValueError(f"{path}:1: expected the columns {','.join(CSV_COLUMNS)}")
        lines = []
        for number, values in enumerate(reader, start=2):
            if len(values) != len(CSV_COLUMNS):
                raise ValueError(
                    f"{path}:{number}: expected {len(CSV_COLUMNS)} values, got {len(values)}"
                )
            parsed = []
            for column, value in zip(CSV_COLUMNS, values, strict=True):
                try:
                    parsed.append(_parse(value, hints[column]))
                except ValueError as err:
                    raise ValueError(f"{path}:{number}: column {column}: {err}") from err
            lines.append(SummaryLine(*parsed))
    return lines


def _parse(text: str, hint: Any) -> Any:
    """`text` as the type `hint` (str, int or float, or one of them | None: "" is None)."""
    kinds = get_args(hint) or (hint,)
    if text == "" and type(None) in kinds:
        return None
    return kinds[0](text)


def _interval(mean: float, low: float | None, high: float | None) -> str:
    if low is None or high is None:
        return _number(mean)
    return f"{_number(mean)} [{_number(low)}, {_number(high)}]"


def _paired(interval) -> str:
    return "n/a" if interval is None else _interval(interval.mean, interval.low, interval.high)


def task_table(summary: TaskSummary) -> str:
    """The markdown table of one task, its Kendall tau and its failed trials."""
    task = TASKS[summary.task]
    metric = next((r.error_metric for r in summary.rows if r.error_metric), "prediction error")
    level = f"{CI_LEVEL:.0%}"
    lines = [
        f"## {summary.task}",
        "",
        f"Cost: {task.cost_unit} (lower is better). Prediction error: {metric} where the "
        "episodes looked (the cells of their attempts, or the places over their spans, by "
        "visits), in the task's window, and over the whole act part.",
        "",
    ]
    header = [
        "model",
        f"mean cost [{level} CI]",
        "done",
        "gap closed G",
        f"saving vs static [{level} CI]",
        f"regret vs oracle [{level} CI]",
        f"CVaR {CVAR_LEVEL:g}",
        f"{metric} (used)",
        "(window)",
        "(all)",
        "episodes",
        "failed trials",
    ]
    rows = [
        [
            row.model,
            "n/a" if row.cost is None else _interval(row.cost.mean, row.cost.low, row.cost.high),
            "n/a" if row.done_rate is None else f"{row.done_rate:.0%}",
            _number(row.gap_closed, 3),
            _paired(row.saving),
            _paired(row.regret),
            _number(row.cvar),
            _number(row.prediction_error_used),
            _number(row.prediction_error),
            _number(row.prediction_error_all),
            "0" if row.cost is None else str(row.cost.n),
            f"{row.failed_trials}/{row.trials}",
        ]
        for row in summary.rows
    ]
    lines += [markdown_table(header, rows), ""]
    models = sum(1 for r in summary.rows if r.model != ORACLE_LABEL and r.cost is not None)
    lines.append(tau_sentence(summary, models))
    return "\n".join(lines)


def tau_sentence(summary: TaskSummary, models: int) -> str:
    """The Kendall tau line of a task: a finding only when the cost ranking is significant."""
    if summary.kendall is None:
        return f"Kendall tau (prediction error vs cost, {models} rows): undefined."
    tau, p = summary.kendall
    stated = (
        f"Kendall tau between the ranking by prediction error ({summary.kendall_on}) and by "
        f"mean cost over {models} rows (models and static): tau = {tau:.3f} (p = {p:.3g})."
    )
    if summary.significant:
        return stated
    return (
        "No model's saving vs static differs from 0 at this level: the ranking by cost is "
        f"within the noise, so tau is no finding. ({stated})"
    )


def write_markdown(
    summaries: Sequence[TaskSummary],
    path: str | Path,
    title: str,
    notes: Sequence[str] = (),
    failures: Sequence[Mapping] = (),
    figures: Sequence[Path] = (),
    sections: Sequence[tuple[str, Sequence[TaskSummary]]] = (),
) -> Path:
    """summary.md: the notes, a table per task, the tables of each `sections` entry (a
    heading and its summaries: one learn/act split, say), the failed trials and the
    figures."""
    path = Path(path)
    parts = [f"# {title}", ""]
    parts += [f"- {note}" for note in notes]
    for summary in summaries:
        parts += ["", task_table(summary)]
    for heading, section in sections:
        for summary in section:
            title = f"## {summary.task}"
            parts += ["", task_table(summary).replace(title, f"{title}, {heading}", 1)]
    if failures:
        parts += ["", "## Failed trials", ""]
        for record in failures:
            spec, error = record["spec"], record["error"]
            parts.append(
                f"- {spec['task']} / {spec['model']['name']} / seed {spec['seed']}: "
                f"{error['stage']} raised {error['type']}: {error['message']}"
            )
    if figures:
        parts += ["", "## Figures", ""]
        parts += [f"![{figure.stem}]({figure.name})" for figure in figures]
    return write_text(path, "\n".join(parts) + "\n")


def _panels(n: int, height: float = 3.6) -> tuple[Figure, list]:
    figure = Figure(figsize=(4.6 * n, height), dpi=100, layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, n, squeeze=False)[0]
    return figure, list(axes)


def _colour(row: SummaryRow) -> str:
    return ROW_COLOURS.get(row.model, "tab:blue")


def _yerr(interval) -> np.ndarray:
    if interval.low is None:
        return np.zeros((2, 1))
    return np.array([[interval.mean - interval.low], [interval.high - interval.mean]])


def plot_error_vs_cost(summaries: Sequence[TaskSummary], path: str | Path) -> Path:
    """Per task: each row's prediction error (x) against its mean cost (y, with its interval);
    the static and oracle costs as dashed lines."""
    shown = [s for s in summaries if any(r.cost is not None for r in s.rows)]
    figure, axes = _panels(max(1, len(shown)))
    for ax, summary in zip(axes, shown, strict=False):
        used = summary.kendall_on == "used"
        rows = [r for r in summary.rows if r.cost is not None and _error(r, used) is not None]
        metric = next((r.error_metric for r in rows if r.error_metric), "prediction error")
        # the baselines last, on top; rows on one point (static and mean, say) share a label
        rows.sort(key=lambda r: r.kind != "model")
        labels: dict[str, tuple[tuple[float, float], list[str]]] = {}
        for row in rows:
            cost, error = row.measured_cost, _error(row, used)
            assert error is not None, "rows without an error are filtered out above"
            point = (error, cost.mean)
            same = f"{point[0]:.3g} {point[1]:.3g}"  # equal to the plot's eye
            labels.setdefault(same, (point, []))[1].append(row.model)
            ax.errorbar(*point, yerr=_yerr(cost), fmt="o", color=_colour(row), capsize=3)
            if row.kind != "model":
                ax.axhline(cost.mean, color=_colour(row), linestyle="--", linewidth=0.8)
        for i, (point, names) in enumerate(labels.values()):
            ax.annotate(
                " = ".join(names),
                point,
                xytext=(4, 4 if i % 2 == 0 else -10),  # alternate: near points stay legible
                textcoords="offset points",
                fontsize=7,
            )
        tau = ""
        if summary.kendall is not None:
            tau = f", Kendall tau {summary.kendall[0]:.2f}"
            if not summary.significant:
                tau += " (cost ranking not significant)"
        ax.set_title(f"{summary.task}{tau}", fontsize=9)
        ax.set_xlabel(f"{metric} ({'where the task looked' if used else 'task window'})")
        ax.set_ylabel(f"mean cost: {TASKS[summary.task].cost_unit}", fontsize=8)
        ax.grid(alpha=0.3)
    figure.suptitle(f"Prediction error vs task cost per model ({CI_LEVEL:.0%} t-intervals)")
    return _save(figure, path)


def _error(row: SummaryRow, used: bool) -> float | None:
    return row.prediction_error_used if used else row.prediction_error


def plot_costs(
    summaries: Sequence[TaskSummary], path: str | Path, width: float | None = None
) -> Path:
    """Per task: each row's mean cost with its interval (static in red, oracle in green), and
    below it each row's saving vs static with its paired interval (the same episodes), a
    dashed line at 0. `width` (inches) stacks the tasks in one column of that width (3.5 for
    a paper's column); by default they stand side by side."""
    shown = [s for s in summaries if any(r.cost is not None for r in s.rows)]
    n = max(1, len(shown))
    column = width is not None
    size = (float(width), 2.6 * n) if width is not None else (4.6 * n, 5.2)
    figure = Figure(figsize=size, dpi=150 if column else 100, layout="constrained")
    FigureCanvasAgg(figure)
    if column:
        grid = figure.subplots(n, 2, squeeze=False)
    else:
        grid = figure.subplots(2, n, squeeze=False).T
    small = 6 if column else 8
    for (cost_ax, saving_ax), summary in zip(grid, shown, strict=False):
        rows = [r for r in summary.rows if r.cost is not None]
        y = np.arange(len(rows))
        for i, row in enumerate(rows):
            cost = row.measured_cost
            cost_ax.errorbar(cost.mean, i, xerr=_yerr(cost), fmt="o", color=_colour(row), capsize=3)
            if row.saving is not None:
                saving_ax.errorbar(
                    row.saving.mean,
                    i,
                    xerr=_yerr(row.saving),
                    fmt="s",
                    color=_colour(row),
                    capsize=3,
                )
        for ax in (cost_ax, saving_ax):
            ax.set_yticks(y, [r.model for r in rows], fontsize=small)
            ax.invert_yaxis()
            ax.grid(axis="x", alpha=0.3)
            ax.tick_params(axis="x", labelsize=small)
        saving_ax.axvline(0.0, color="black", linestyle="--", linewidth=0.8)
        unit = TASKS[summary.task].cost_unit
        if column:  # narrow: the saving panel shares the cost panel's row labels
            saving_ax.tick_params(axis="y", labelleft=False)
            cost_ax.set_title(f"{summary.task}: cost", fontsize=small + 1)
            saving_ax.set_title("saving vs static", fontsize=small + 1)
            cost_ax.set_xlabel(unit, fontsize=small - 1)
            saving_ax.set_xlabel("paired, same unit", fontsize=small - 1)
        else:
            cost_ax.set_title(f"{summary.task}: mean cost", fontsize=small + 1)
            saving_ax.set_title(f"{summary.task}: saving vs static (paired)", fontsize=small + 1)
            cost_ax.set_xlabel(unit, fontsize=small)
            saving_ax.set_xlabel(f"static minus row, {unit}", fontsize=small)
    title = "Task cost and saving vs static per model"
    figure.suptitle(
        f"{title}\n({CI_LEVEL:.0%} t-intervals over episodes)"
        if column
        else f"{title} ({CI_LEVEL:.0%} t-intervals over episodes)",
        fontsize=7 if column else 11,
    )
    return _save(figure, path)


def _save(figure: Figure, path: str | Path) -> Path:
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format=Path(path).suffix.lstrip(".") or "png")
    return Path(path)
