"""The protocol's figures (PNG): each model's per-file errors, and the significance graph."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

import networkx as nx
import numpy as np

from chronoenv.utils.atomic import atomic_path
from predictors.evaluation import Metric, Parameter, Score, best_model_errors, ranked_models


def plot_errors(
    scores: Iterable[Score],
    best: Mapping[str, Parameter] | None,
    path: str | Path,
    metric: Metric = "mse",
    training_files: Iterable[str] = (),
) -> Path:
    """Grouped bar chart (PNG) of each model's per-file errors with its best parameter.

    `best` = None takes `best_parameters(scores)`. One group of bars per test file, one bar
    per model, as in the paper's figures. The files' common "dataset:" prefix goes to the
    title once instead of into every tick; files in `training_files` (the training set
    scored as a test file) are marked "(training set)" under their tick.
    """
    from matplotlib.figure import Figure

    files, errors = best_model_errors(scores, best, metric)
    if len(files) > 12:
        return _box_plot(files, errors, path, metric)
    prefix, ticks = _common_prefix(files)
    training = set(training_files)
    ticks = [
        f"{tick}\n(training set)" if file in training else tick
        for file, tick in zip(files, ticks, strict=True)
    ]
    width = 0.8 / len(errors)
    x = np.arange(len(files))
    figure = Figure(figsize=(max(6.0, 0.5 * len(files) * len(errors) + 2.0), 4.0))
    axes = figure.add_subplot()
    for rank, (label, values) in enumerate(errors.items()):
        axes.bar(x + (rank - (len(errors) - 1) / 2) * width, values, width, label=label)
    axes.set_xticks(x, ticks)
    axes.set_xlabel("test file")
    axes.set_ylabel(metric.upper() if metric == "mse" else "binary error")
    if prefix:
        axes.set_title(prefix)
    axes.legend(fontsize="small", ncols=min(len(errors), 4))
    figure.tight_layout()
    return _save(figure, path)


def _common_prefix(files: list[str]) -> tuple[str, list[str]]:
    """(the "name:" prefix every file shares, or "", the files without it)."""
    heads = {file.rpartition(":")[0] for file in files}
    if len(heads) != 1 or not next(iter(heads)):
        return "", list(files)
    prefix = heads.pop()
    return prefix, [file[len(prefix) + 1 :] for file in files]


def _box_plot(files: list[str], errors: dict[str, np.ndarray], path, metric: Metric) -> Path:
    """Per-model distribution of the per-file errors, for more files than bars can show."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(max(6.0, 1.2 * len(errors) + 2.0), 4.0))
    axes = figure.add_subplot()
    labels = sorted(errors, key=lambda label: np.sum(errors[label]))
    axes.boxplot([errors[label] for label in labels], tick_labels=labels)
    axes.set_ylabel(metric.upper() if metric == "mse" else "binary error")
    axes.set_title(f"error per test file ({len(files)} files)")
    figure.tight_layout()
    return _save(figure, path)


def plot_significance(graph: nx.DiGraph, path: str | Path) -> Path:
    """The significance graph as a PNG: models on a circle, best first, arrows A -> B."""
    from matplotlib.figure import Figure

    if graph.number_of_nodes() == 0:
        raise ValueError("graph has no nodes: nothing to draw")
    nodes = ranked_models(graph)
    position = nx.circular_layout(nodes)
    figure = Figure(figsize=(6.0, 6.0))
    axes = figure.add_subplot()
    labels = {
        node: f"{node}\n{graph.nodes[node]['sum']:.4g}" if "sum" in graph.nodes[node] else node
        for node in nodes
    }
    nx.draw_networkx_nodes(graph, position, ax=axes, node_size=2200, node_color="#dde8f5")
    nx.draw_networkx_labels(graph, position, labels, ax=axes, font_size=8)
    nx.draw_networkx_edges(
        graph, position, ax=axes, arrows=True, arrowsize=18, node_size=2200, width=1.2
    )
    axes.set_title("A -> B: A's errors are significantly lower\nnodes: model, sum of errors")
    axes.margins(0.2)
    axes.set_axis_off()
    return _save(figure, path)


def _save(figure, path: str | Path) -> Path:
    path = Path(path)
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png", dpi=100)
    return path
