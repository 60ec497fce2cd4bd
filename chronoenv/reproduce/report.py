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


def run_protocol(
    name: str,
    candidates: Sequence[tuple],
    train: tuple,
    tests: Mapping[str, tuple],
    out: Path,
    progress: bool = True,
    n_jobs: int = -1,
) -> ScenarioResult:
    """Fit each candidate once, score it on every test file, append rows to OUT/mse.csv.

    Candidates whose rows are already all in the file are not fitted again, so an
    interrupted run resumes where it stopped.
    """
    out.mkdir(parents=True, exist_ok=True)
    path = out / SCORES_FILE
    done = _finished(path, tests)
    todo = [c for c in candidates if (c[0], c[1]) not in done]
    with ScoreWriter(path) as writer:
        jobs = Parallel(n_jobs=n_jobs, return_as="generator")(
            delayed(evaluate)([candidate], train, tests, progress=False) for candidate in todo
        )
        bar = tqdm(jobs, total=len(todo), desc=name, unit="model", disable=not progress)
        for scores in bar:
            for score in scores:
                writer.write(score)
            bar.set_postfix_str(scores[0].label)
    wanted = {(c[0], c[1]) for c in candidates}
    scores = [
        s for s in read_scores_csv(path) if s.file in tests and (s.model, s.parameter) in wanted
    ]
    best = best_parameters(scores)
    _, errors = best_model_errors(scores, best)
    graph = significance_graph(errors)
    figures = [
        plot_errors(scores, best, out / f"{name}_errors.png"),
        plot_significance(graph, out / f"{name}_significance.png"),
    ]
    return ScenarioResult(name, scores, best, graph, figures)


def write_summary(path: Path, title: str, results: Sequence[ScenarioResult], note: str = "") -> Path:
    body = "\n".join(result.markdown() for result in results)
    path.write_text(f"# {title}\n\n{note}\n\n{body}")
    return path


def _finished(path: Path, tests: Mapping[str, tuple]) -> set[tuple]:
    """(model, parameter) pairs with a row for every test file already in `path`."""
    if not path.exists():
        return set()
    files: dict[tuple, set[str]] = {}
    for score in read_scores_csv(path):
        files.setdefault((score.model, score.parameter), set()).add(score.file)
    return {key for key, seen in files.items() if set(tests) <= seen}
