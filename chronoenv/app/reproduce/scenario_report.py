"""Run the protocol on one dataset with resumable, incremental output, and report it."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import networkx as nx
import numpy as np
from joblib import Parallel, delayed
from tqdm import tqdm

from chronoenv.app.reproduce.figures import plot_errors, plot_significance
from chronoenv.app.reproduce.scores_csv import ScoreWriter, read_scores_csv
from chronoenv.app.reproduce.tables import significance_table, significance_word, summary_table
from predictors.evaluation import (
    ALPHA,
    Score,
    best_model_errors,
    best_parameters,
    candidate_label,
    evaluate,
    paired_t_test,
    significance_graph,
)
from predictors.safe_files import atomic_write

SCORES_FILE = "mse.csv"
VALIDATION_FILE = "validation.csv"
VALIDATION_FRACTION = 0.2  # the held-out protocol's validation block: the last 20 % of samples
PROTOCOLS = ("paper", "held-out")


@dataclass(frozen=True)
class ReproduceRun:
    """What every scenario of `reproduce` runs with: the data root holding the dataset
    folders, the output root (each scenario writes OUT/SCENARIO/), the models (None: all),
    whether to show progress, where to log a line, and the protocol ("paper" or "held-out")."""

    data: Path
    out: Path
    models: Iterable[str] | None = None
    progress: bool = True
    log: Callable[[str], None] = print
    protocol: str = "paper"


@dataclass(frozen=True)
class ScenarioResult:
    """The protocol's outcome on one dataset."""

    name: str
    scores: list[Score]
    best: dict
    graph: nx.DiGraph
    figures: list[Path]
    failures: list[str] = field(default_factory=list)

    def best_label(self, model: str) -> str:
        return candidate_label(model, self.best[model])

    def total(self, model: str) -> float:
        label = self.best_label(model)
        return sum(s.mse for s in self.scores if s.label == label)

    def markdown(self) -> str:
        figures = "\n".join(f"![{p.stem}]({p.name})" for p in self.figures)
        comparison = week_hist_comparison(self)
        claim = "" if comparison is None else comparison.sentence() + "\n\n"
        return (
            f"## {self.name}\n\n{summary_table(self.scores, best=self.best)}\n\n{claim}"
            f"Significant relations (one-sided paired t-test, alpha = {ALPHA}):\n\n"
            f"{significance_table(self.graph)}\n\n{figures}\n"
        )


@dataclass(frozen=True)
class FileSplit:
    """A training set (X, y) and its test files (name -> (X, y)); file names are unique
    across the tasks of one dataset."""

    train: tuple
    tests: Mapping[str, tuple]
    reconstruction: frozenset[str] = frozenset()  # test files that are the training set

    def validation_split(self) -> tuple[tuple, dict[str, tuple]]:
        """(train without its last `VALIDATION_FRACTION` of samples in time, {"validation":
        that block})."""
        X, y = (np.asarray(a) for a in self.train)
        order = np.argsort(X if X.ndim == 1 else X[:, 0], kind="stable")
        cut = int(np.floor((1 - VALIDATION_FRACTION) * order.shape[0]))
        if cut < 2 or cut == order.shape[0]:
            raise ValueError(
                f"{order.shape[0]} training samples are too few to hold out a validation block"
            )
        head, tail = order[:cut], order[cut:]
        return (X[head], y[head]), {"validation": (X[tail], y[tail])}


def run_protocol(
    name: str,
    candidates: Sequence[tuple],
    tasks: Sequence[FileSplit],
    out: Path,
    progress: bool = True,
    n_jobs: int = -1,
    protocol: str = "paper",
) -> list[ScenarioResult]:
    """Fit each candidate once per task, score it on the task's test files, and append the
    rows to OUT/mse.csv as they come; the paper's protocol then chooses parameters and tests
    significance over all files of all tasks.

    A (candidate, task) pair whose rows are already all in the file is not fitted again, so
    an interrupted run resumes where it stopped; a pair a kill left with some of its rows
    is fitted again and only its missing rows are added. A candidate that raises is reported in the
    result's `failures` (one line each) and left out; the others go on. With
    `protocol="held-out"` a second result follows: each model's parameter chosen by its
    summed MSE on the validation blocks (`FileSplit.validation_split`, fitted again without
    them, rows in OUT/validation.csv), scored on the test files that are not the training
    set itself.
    """
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    out.mkdir(parents=True, exist_ok=True)
    scores, failures = _score_all(name, candidates, tasks, out / SCORES_FILE, progress, n_jobs)
    files = {file for task in tasks for file in task.tests}
    reconstruction = {file for task in tasks for file in task.reconstruction}
    kept = [c for c in candidates if candidate_label(c[0], c[1]) not in failures]
    paper = summarise(name, scores, kept, files, out, training_files=reconstruction)
    results = [with_failures(paper, failures)]
    if protocol == "held-out":
        splits = [task.validation_split() for task in tasks]
        # Named by dataset and task: datasets of one scenario share OUT/validation.csv.
        validation_tasks = [
            FileSplit(train, {f"{name}:{i}:{key}": pair for key, pair in tests.items()})
            for i, (train, tests) in enumerate(splits)
        ]
        validation, failures = _score_all(
            f"{name} validation", kept, validation_tasks, out / VALIDATION_FILE, progress, n_jobs
        )
        kept = [c for c in kept if candidate_label(c[0], c[1]) not in failures]
        wanted = {(c[0], c[1]) for c in kept}
        blocks = {file for task in validation_tasks for file in task.tests}
        chosen = best_parameters(
            [s for s in validation if (s.model, s.parameter) in wanted and s.file in blocks]
        )
        held = summarise(
            f"{name} (held-out)", scores, kept, files - reconstruction, out, best=chosen
        )
        results.append(with_failures(held, failures))
    return results


def with_failures(result: ScenarioResult, failures: Mapping[str, str]) -> ScenarioResult:
    lines = [f"{result.name}: {label}: {reason}" for label, reason in failures.items()]
    return ScenarioResult(
        result.name, result.scores, result.best, result.graph, result.figures, lines
    )


def _score_all(
    name, candidates, tasks, path: Path, progress: bool, n_jobs: int
) -> tuple[list[Score], dict[str, str]]:
    """Score every (candidate, task) pair not yet in `path`: (every score the file then
    holds, read once and extended as rows are written; the reason of every failed
    candidate, by label)."""
    failures: dict[str, str] = {}
    resumed = path.exists()
    # The writer first: it drops a line cut by a kill (warning once), then the file is read.
    with ScoreWriter(path) as writer:
        scores = read_scores_csv(path) if resumed else []
        done: dict[tuple, set[str]] = {}
        for score in scores:
            done.setdefault((score.model, score.parameter), set()).add(score.file)
        todo = [
            (candidate, task)
            for task in tasks
            for candidate in candidates
            if not set(task.tests) <= done.get((candidate[0], candidate[1]), set())
        ]
        jobs = Parallel(n_jobs=n_jobs, return_as="generator")(
            delayed(_evaluate_or_failure)(candidate, task) for candidate, task in todo
        )
        bar = tqdm(jobs, total=len(todo), desc=name, unit="fit", disable=not progress)
        for label, new, failure in bar:
            if failure is not None:
                failures.setdefault(label, failure)
                continue
            new = [s for s in new if s.file not in done.get((s.model, s.parameter), set())]
            for score in new:
                writer.write(score)
            scores += new
            bar.set_postfix_str(label)
    return scores, failures


def _evaluate_or_failure(candidate, task: FileSplit) -> tuple[str, list[Score], str | None]:
    """(label, scores, None), or (label, [], "ErrorType: message") when the fit or a
    prediction raised."""
    label = candidate_label(candidate[0], candidate[1])
    try:
        return label, evaluate([candidate], task.train, task.tests, progress=False), None
    except Exception as err:  # a model's failure is reported, the others go on
        first_line = str(err).splitlines()[0] if str(err) else ""
        return label, [], f"{type(err).__name__}: {first_line}"


def summarise(
    name: str,
    scores,
    candidates,
    files,
    out: Path,
    best: Mapping | None = None,
    training_files: Iterable[str] = (),
) -> ScenarioResult:
    """The significance graph and figures over `files` of each model with its parameter
    `best` (default: the paper's choice, the lowest sum over `files`); the figure marks the
    `training_files` (the training set scored as a test file)."""
    wanted = {(c[0], c[1]) for c in candidates}
    scores = [s for s in scores if s.file in files and (s.model, s.parameter) in wanted]
    best = best_parameters(scores) if best is None else dict(best)
    _, errors = best_model_errors(scores, best)
    graph = significance_graph(errors)
    stem = re.sub(r"\W+", "_", name).strip("_")
    figures = [
        plot_errors(scores, best, out / f"{stem}_errors.png", training_files=training_files),
        plot_significance(graph, out / f"{stem}_significance.png"),
    ]
    return ScenarioResult(name, scores, best, graph, figures)


@dataclass(frozen=True)
class WeekHistComparison:
    """The best model other than WeekHist against WeekHist, over the same files: the
    one-sided paired t-test in the direction of the lower sum."""

    label: str
    total: float
    week: str
    week_total: float
    p_value: float
    files: int

    @property
    def winner(self) -> str:
        return self.label if self.total <= self.week_total else self.week

    @property
    def loser(self) -> str:
        return self.week if self.winner == self.label else self.label

    @property
    def significant(self) -> bool:
        return self.p_value < ALPHA

    def sentence(self) -> str:
        verdict = significance_word(self.p_value)
        return (
            f"Against the weekly histogram: {self.label} (sum {self.total:.5f}) and "
            f"{self.week} (sum {self.week_total:.5f}): {self.winner} is {verdict} better than "
            f"{self.loser} (one-sided paired t-test over {self.files} files, "
            f"p = {self.p_value:.3g})."
        )


def week_hist_comparison(result: ScenarioResult) -> WeekHistComparison | None:
    """The WeekHistComparison of `result`; None without WeekHist or another model."""
    others = [m for m in result.best if m != "WeekHist"]
    if "WeekHist" not in result.best or not others:
        return None
    best = min(others, key=result.total)
    label, week = result.best_label(best), result.best_label("WeekHist")
    pair = {best: result.best[best], "WeekHist": result.best["WeekHist"]}
    files, errors = best_model_errors(result.scores, pair)
    a, b = errors[label], errors[week]
    _, p = paired_t_test(a, b) if a.sum() <= b.sum() else paired_t_test(b, a)
    return WeekHistComparison(label, float(a.sum()), week, float(b.sum()), p, len(files))


def write_summary(
    path: Path, title: str, results: Sequence[ScenarioResult], note: str = ""
) -> Path:
    body = "\n".join(result.markdown() for result in results)
    with atomic_write(path) as f:
        f.write(f"# {title}\n\n{note}\n\n{body}")
    return path
