"""Run the protocol on one dataset with resumable, incremental output, and report it."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import networkx as nx
from joblib import Parallel, delayed
from tqdm import tqdm

from predictors.evaluation import (
    Score,
    ScoreWriter,
    best_model_errors,
    best_parameters,
    evaluate,
    model_label,
    plot_errors,
    plot_significance,
    read_scores_csv,
    significance_graph,
    significance_table,
    summary_table,
)

SCORES_FILE = "mse.csv"


@dataclass(frozen=True)
class ScenarioResult:
    """The protocol's outcome on one dataset."""

    name: str
    scores: list[Score]
    best: dict
    graph: nx.DiGraph
    figures: list[Path]

    def best_label(self, model: str) -> str:
        return model_label(model, self.best[model])

    def total(self, model: str) -> float:
        label = self.best_label(model)
        return sum(s.mse for s in self.scores if s.label == label)

    def markdown(self) -> str:
        figures = "\n".join(f"![{p.stem}]({p.name})" for p in self.figures)
        return (
            f"## {self.name}\n\n{summary_table(self.scores)}\n\n"
            f"Significant relations (one-sided paired t-test, alpha = 0.05):\n\n"
            f"{significance_table(self.graph)}\n\n{figures}\n"
        )


@dataclass(frozen=True)
class Task:
    """A training set (X, y) and its test files (name -> (X, y)); file names are unique
    across the tasks of one dataset."""

    train: tuple
    tests: Mapping[str, tuple]


def run_protocol(
    name: str,
    candidates: Sequence[tuple],
    tasks: Sequence[Task],
    out: Path,
    progress: bool = True,
    n_jobs: int = -1,
) -> ScenarioResult:
    """Fit each candidate once per task, score it on the task's test files, and append the
    rows to OUT/mse.csv as they come.

    A (candidate, task) pair whose rows are already all in the file is not fitted again, so
    an interrupted run resumes where it stopped. The protocol's parameter choice and
    significance tests then run over all files of all tasks.
    """
    out.mkdir(parents=True, exist_ok=True)
    path = out / SCORES_FILE
    done = _rows_on_file(path)
    todo = [
        (candidate, task)
        for task in tasks
        for candidate in candidates
        if not set(task.tests) <= done.get((candidate[0], candidate[1]), set())
    ]
    with ScoreWriter(path) as writer:
        jobs = Parallel(n_jobs=n_jobs, return_as="generator")(
            delayed(evaluate)([candidate], task.train, task.tests, progress=False)
            for candidate, task in todo
        )
        bar = tqdm(jobs, total=len(todo), desc=name, unit="fit", disable=not progress)
        for scores in bar:
            for score in scores:
                writer.write(score)
            bar.set_postfix_str(scores[0].label)
    files = {file for task in tasks for file in task.tests}
    return summarise(name, read_scores_csv(path), candidates, files, out)


def summarise(name: str, scores, candidates, files, out: Path) -> ScenarioResult:
    """The protocol's choice, significance graph and figures over `files`."""
    wanted = {(c[0], c[1]) for c in candidates}
    scores = [s for s in scores if s.file in files and (s.model, s.parameter) in wanted]
    best = best_parameters(scores)
    _, errors = best_model_errors(scores, best)
    graph = significance_graph(errors)
    figures = [
        plot_errors(scores, best, out / f"{name}_errors.png"),
        plot_significance(graph, out / f"{name}_significance.png"),
    ]
    return ScenarioResult(name, scores, best, graph, figures)


def write_summary(
    path: Path, title: str, results: Sequence[ScenarioResult], note: str = ""
) -> Path:
    body = "\n".join(result.markdown() for result in results)
    path.write_text(f"# {title}\n\n{note}\n\n{body}")
    return path


def _rows_on_file(path: Path) -> dict[tuple, set[str]]:
    """The test files already scored in `path`, per (model, parameter)."""
    files: dict[tuple, set[str]] = {}
    if path.exists():
        for score in read_scores_csv(path):
            files.setdefault((score.model, score.parameter), set()).add(score.file)
    return files
