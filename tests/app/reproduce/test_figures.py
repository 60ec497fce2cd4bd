"""The protocol's figures: PNG files, ticks and titles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from protocol_examples import SCORES, score

from chronoenv.app.reproduce import figures as figures_module
from chronoenv.app.reproduce.figures import plot_errors, plot_significance
from predictors.evaluation import best_model_errors, best_parameters, significance_graph

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_plots_write_png_files(tmp_path):
    bars = plot_errors(SCORES, best_parameters(SCORES), tmp_path / "errors.png")
    _, errors = best_model_errors(SCORES)
    graph = significance_graph(
        {**errors, "Worse": errors["Mean"] + np.array([0.1, 0.2])}, alpha=0.5
    )
    drawing = plot_significance(graph, tmp_path / "graph.png")
    for path in (bars, drawing):
        data = Path(path).read_bytes()
        assert data.startswith(PNG_SIGNATURE)
        assert len(data) > 1000
    assert graph.number_of_edges() > 0


def test_error_bars_name_the_dataset_once_and_mark_the_training_set(tmp_path, monkeypatch):
    figures = []
    monkeypatch.setattr(
        figures_module, "_save", lambda figure, path: figures.append(figure) or Path(path)
    )
    scores = [score("Mean", None, f"door:test_{i}", mse) for i, mse in enumerate((0.1, 0.2, 0.3))]
    plot_errors(scores, None, tmp_path / "e.png", training_files={"door:test_0"})
    (axes,) = figures[0].axes
    assert [t.get_text() for t in axes.get_xticklabels()] == [
        "test_0\n(training set)",
        "test_1",
        "test_2",
    ]
    assert axes.get_title() == "door"
