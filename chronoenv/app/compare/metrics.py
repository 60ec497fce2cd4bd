"""The statistics of a comparison: per (task, model) cost with a t-interval, the gap closed
between the static planner and the oracle, regret, CVaR, and the Kendall tau between the
ranking by prediction error and the ranking by task cost.

Definitions (costs: lower is better; one cost per episode):
- t-interval at level L (`chronoenv.utils.stats.t_interval`): mean +- t_{(1+L)/2, n-1} s / sqrt(n)
  (s the sample standard deviation); undefined (None) for a single episode.
- gap closed G = (C_static - C_model) / (C_static - C_oracle) on mean costs: 0 is no better
  than the static planner, 1 as good as the oracle, negative worse than static. Undefined
  (None) when the oracle is not cheaper than the static planner (within `tolerance`,
  relative): there is no gap to close.
- regret: the mean of the paired differences C_model - C_oracle over the episodes both ran
  (the same seeded episodes), with its t-interval; saving: the same for C_static - C_model
  (an interval above 0: the model beats the static planner on these episodes).
- CVaR_a: the mean of the worst (1 - a) share of the episodes' costs, the boundary episode
  weighted by its fraction (for 15 episodes and a = 0.9: (x_15 + x_14 / 2) / 1.5 over the
  sorted costs).
- prediction errors: each averaged over a row's trials (seeds, and learn/act splits).
- Kendall tau (`scipy.stats.kendalltau`, tau-b) between the models' prediction errors and
  their mean costs, over the temporal models and the static row (the oracle's error is 0 by
  definition and is left out); undefined with fewer than 2 rows or a constant column. It is
  computed on the error where the task looked (the "_used" metric of
  `chronoenv.app.compare.forecasts.used_error`) when every ranked row has it, else on the
  uniform one, and it is a finding only when the cost ranking itself is significant: some
  model's saving vs static has an interval that excludes 0 (`TaskSummary.significant`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from chronoenv.app.compare.specs import canonical_json, spec_label
from chronoenv.core.models import ORACLE, STATIC
from chronoenv.utils.stats import CI_LEVEL, Interval, finite_sample, t_interval, unit_level

ORACLE_LABEL = ORACLE
CVAR_LEVEL = 0.9

__all__ = [
    "CI_LEVEL",
    "Interval",
    "SummaryRow",
    "TaskSummary",
    "cvar",
    "gap_closed",
    "kendall_tau",
    "paired_difference",
    "summarise",
    "t_interval",
]


def gap_closed(static: float, model: float, oracle: float, tolerance: float = 1e-9) -> float | None:
    """G = (static - model) / (static - oracle); None when the oracle is not cheaper."""
    for name, value in (("static", static), ("model", model), ("oracle", oracle)):
        if not math.isfinite(value):
            raise ValueError(f"{name} cost must be finite, got {value!r}")
    gap = static - oracle
    if gap <= tolerance * max(1.0, abs(static), abs(oracle)):
        return None
    return (static - model) / gap


def paired_difference(costs, baseline_costs, level: float = CI_LEVEL) -> Interval:
    """Mean of costs - baseline_costs over paired episodes, with its t-interval: the regret
    against the oracle as baseline, minus the saving against the static planner."""
    costs = finite_sample(costs, "costs")
    baseline = finite_sample(baseline_costs, "baseline_costs")
    if costs.shape != baseline.shape:
        raise ValueError(f"costs {costs.shape} and baseline_costs {baseline.shape} must pair")
    return t_interval(costs - baseline, level)


def cvar(values, level: float = CVAR_LEVEL) -> float:
    """The mean of the worst (1 - level) share of `values` (see the module doc)."""
    x = np.sort(finite_sample(values, "values"))
    level = unit_level(level)
    tail = round((1.0 - level) * x.size, 9)  # the worst share, in episodes
    whole = math.floor(tail)
    fraction = tail - whole
    total = x[x.size - whole :].sum() if whole else 0.0
    if fraction > 0:
        total += fraction * x[x.size - whole - 1]
    return float(total / tail)


def kendall_tau(errors, costs) -> tuple[float, float] | None:
    """(tau, p-value) between prediction errors and costs; None when undefined."""
    x = finite_sample(errors, "errors")
    y = finite_sample(costs, "costs")
    if x.shape != y.shape:
        raise ValueError(f"errors {x.shape} and costs {y.shape} must have the same length")
    if x.size < 2 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    result = stats.kendalltau(x, y)
    return float(result.statistic), float(result.pvalue)


@dataclass(frozen=True)
class SummaryRow:
    """One (task, model) line of the summary."""

    task: str
    model: str
    trials: int
    failed_trials: int
    cost: Interval | None
    done_rate: float | None
    gap_closed: float | None
    saving: Interval | None
    regret: Interval | None
    cvar: float | None
    error_metric: str | None
    prediction_error: float | None
    prediction_error_all: float | None
    prediction_error_used: float | None = None

    @property
    def kind(self) -> str:
        if self.model in (STATIC, ORACLE_LABEL):
            return self.model
        return "model"

    @property
    def measured_cost(self) -> Interval:
        """`cost` of a row that has one; ValueError for a row without (all its trials failed)."""
        if self.cost is None:
            raise ValueError(f"row {self.model!r} of task {self.task!r} has no cost")
        return self.cost


@dataclass(frozen=True)
class TaskSummary:
    """The rows of one task, the Kendall tau of its models (None when undefined) and the
    error it was computed on ("used" or "uniform")."""

    task: str
    rows: list[SummaryRow]
    kendall: tuple[float, float] | None
    kendall_on: str = "uniform"

    @property
    def significant(self) -> bool:
        """Some model's saving vs static has an interval that excludes 0."""
        return any(
            r.saving is not None
            and r.saving.low is not None
            and r.saving.high is not None
            and (r.saving.low > 0 or r.saving.high < 0)
            for r in self.rows
            if r.kind == "model"
        )


def summarise(records: Iterable[Mapping]) -> list[TaskSummary]:
    """The summary of trial records (see the module doc), tasks and models in the order
    they first appear; failed trials are counted, not averaged."""
    groups: dict[str, dict[str, list[Mapping]]] = {}
    for record in records:
        spec = record["spec"]
        task = groups.setdefault(spec["task"], {})
        task.setdefault(spec_label(spec["model"]), []).append(record)
    return [_task_summary(task, models) for task, models in groups.items()]


def _episode_costs(records: Sequence[Mapping]) -> dict[tuple[str, int, int], tuple[float, bool]]:
    """(world options, seed, episode) -> (cost, done) over the successful records: episodes
    pair across rows within one learn/act split, and pool over splits."""
    costs = {}
    for record in records:
        if record.get("status") != "ok":
            continue
        spec = record["spec"]
        split = canonical_json(spec.get("world", {}).get("options", {}))
        seed = int(spec["seed"])
        for i, (cost, done) in enumerate(zip(record["costs"], record["done"], strict=True)):
            costs[split, seed, i] = (float(cost), bool(done))
    return costs


def _mean_errors(records: Sequence[Mapping]) -> dict[str, float] | None:
    """Each prediction error averaged over the records that have it (over seeds, whose
    episodes differ where the task looked, and over learn/act splits); None without records."""
    if not records:
        return None
    errors = [r["prediction_error"] for r in records]
    names = {name for e in errors for name in e}
    return {name: float(np.mean([e[name] for e in errors if name in e])) for name in names}


def _paired(costs: Mapping | None, baseline: Mapping | None) -> Interval | None:
    """costs - baseline over the (seed, episode) pairs both have (None if there is none)."""
    if not costs or not baseline:
        return None
    pairs = sorted(set(costs) & set(baseline))
    if not pairs:
        return None
    return paired_difference([costs[k][0] for k in pairs], [baseline[k][0] for k in pairs])


def _task_summary(task: str, models: Mapping[str, list[Mapping]]) -> TaskSummary:
    episodes = {label: _episode_costs(records) for label, records in models.items()}
    means = {
        label: float(np.mean([c for c, _ in costs.values()]))
        for label, costs in episodes.items()
        if costs
    }
    static, oracle = means.get(STATIC), means.get(ORACLE_LABEL)
    rows = []
    for label, records in models.items():
        costs = episodes[label]
        ok = [r for r in records if r.get("status") == "ok"]
        values = [c for c, _ in costs.values()]
        errors = _mean_errors(ok)
        metric = ok[0]["error_metric"] if ok else None
        regret = None if label == ORACLE_LABEL else _paired(costs, episodes.get(ORACLE_LABEL))
        saving = None
        if label != STATIC:
            saving = _paired(episodes.get(STATIC), costs)
        gap = None
        if values and static is not None and oracle is not None:
            gap = gap_closed(static, means[label], oracle)
        rows.append(
            SummaryRow(
                task=task,
                model=label,
                trials=len(records),
                failed_trials=len(records) - len(ok),
                cost=t_interval(values) if values else None,
                done_rate=float(np.mean([d for _, d in costs.values()])) if costs else None,
                gap_closed=gap,
                saving=saving,
                regret=regret,
                cvar=cvar(values) if values else None,
                error_metric=metric,
                prediction_error=None if errors is None or metric is None else errors[metric],
                prediction_error_all=None if errors is None else errors.get(f"{metric}_all"),
                prediction_error_used=None if errors is None else errors.get(f"{metric}_used"),
            )
        )
    ranked = [
        r
        for r in rows
        if r.model != ORACLE_LABEL and r.cost is not None and r.prediction_error is not None
    ]
    kendall, on = None, "uniform"
    if len(ranked) >= 2:
        used = [r.prediction_error_used for r in ranked]
        ranked_errors = [r.prediction_error for r in ranked]
        if all(u is not None for u in used):
            ranked_errors, on = used, "used"
        ranked_costs = [r.measured_cost.mean for r in ranked]
        kendall = kendall_tau(ranked_errors, ranked_costs)
    return TaskSummary(task, rows, kendall, on)
