"""The protocol's results as markdown: per-model errors and the significance relations."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import networkx as nx
import numpy as np

from predictors.evaluation import (
    ALPHA,
    Metric,
    Parameter,
    Score,
    best_model_errors,
    best_parameters,
    candidate_label,
    ranked_models,
)


def significance_word(p_value: float, alpha: float = ALPHA) -> str:
    """ "significantly" if `p_value` < `alpha`, else "not significantly": how tables say it."""
    return "significantly" if p_value < alpha else "not significantly"


def summary_table(
    scores: Iterable[Score],
    metric: Metric = "mse",
    max_files: int = 10,
    best: Mapping[str, Parameter] | None = None,
) -> str:
    """Markdown table: each model's parameter, its per-file errors and sum, best first.

    The parameters are `best` (default: `best_parameters(scores, metric)`). With more than
    `max_files` files the per-file columns give way to the number of files, the mean, the
    sum and the number of files on which the model is the best.
    """
    scores = list(scores)
    best = best_parameters(scores, metric) if best is None else best
    files, errors = best_model_errors(scores, best, metric)
    rows = sorted(
        (
            (model, parameter, errors[candidate_label(model, parameter)])
            for model, parameter in best.items()
        ),
        key=lambda row: math.fsum(row[2]),
    )
    if len(files) > max_files:
        winners = np.argmin(np.array([values for *_, values in rows]), axis=0)
        lines = [
            "| model | parameter | files | mean | sum | best on files |",
            "|---|---|---|---|---|---|",
        ]
        for rank, (model, parameter, values) in enumerate(rows):
            cells = [model, "" if parameter is None else str(parameter), str(len(values))]
            cells += [f"{np.mean(values):.5f}", f"{math.fsum(values):.5f}"]
            cells.append(str(int(np.count_nonzero(winners == rank))))
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)
    lines = [
        "| " + " | ".join(["model", "parameter", *files, "sum"]) + " |",
        "|" + "---|" * (len(files) + 3),
    ]
    for model, parameter, values in rows:
        cells = [model, "" if parameter is None else str(parameter)]
        cells += [f"{value:.5f}" for value in values] + [f"{math.fsum(values):.5f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def significance_table(graph: nx.DiGraph) -> str:
    """Markdown table of the relations "better than worse (p-value)", best models first."""
    order = {label: rank for rank, label in enumerate(ranked_models(graph))}
    edges = sorted(graph.edges(data="p_value"), key=lambda e: (order[e[0]], order[e[1]]))
    lines = ["| better | worse | p-value |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {p:.3g} |" for a, b, p in edges]
    return "\n".join(lines)
