"""Summary tables: the columns, undefined values, failed trials and the noise caveat."""

from __future__ import annotations

import csv

import pytest

from chronoenv.app.compare.metrics import summarise
from chronoenv.app.compare.summary import (
    CSV_COLUMNS,
    SummaryLine,
    read_csv,
    task_table,
    write_csv,
    write_markdown,
)


def record(model: str, costs, error: float) -> dict:
    return {
        "spec": {"task": "search", "model": {"name": model}, "seed": 0},
        "status": "ok",
        "costs": list(costs),
        "done": [True] * len(costs),
        "error_metric": "people_mse",
        "prediction_error": {"people_mse": error, "people_mse_all": error},
    }


def summaries(model_costs):
    return summarise(
        [
            record("static", [10.0, 12.0, 14.0, 16.0], 0.3),
            record("hist", model_costs, 0.1),
            record("fremen", [10.0, 12.0, 14.0, 16.5], 0.2),
            record("oracle", [1.0, 1.0, 1.0, 1.0], 0.0),
        ]
    )


def test_a_table_per_task_with_a_caveat_when_no_saving_is_significant():
    noisy = task_table(summaries([9.0, 13.0, 13.0, 16.0])[0])
    assert noisy.startswith("## search")
    assert "| static | 13 [" in noisy and "| oracle | 1 [" in noisy
    assert "within the noise" in noisy and "no finding" in noisy
    clear = task_table(summaries([5.0, 6.0, 7.0, 8.5])[0])  # saves 5, 6, 7, 7.5 seconds
    assert "within the noise" not in clear
    assert "tau = " in clear


def test_csv_and_markdown(tmp_path):
    (summary,) = summaries([5.0, 6.0, 7.0, 8.5])
    with write_csv([summary], tmp_path / "s.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert tuple(rows[0]) == CSV_COLUMNS
    static = next(r for r in rows if r["model"] == "static")
    assert static["saving"] == "" and static["mean_cost"] == "13.0"  # undefined: empty
    failure = {
        "spec": {"task": "search", "model": {"name": "hyt-km"}, "seed": 3},
        "error": {"stage": "forecast", "type": "ValueError", "message": "no samples"},
    }
    text = write_markdown([summary], tmp_path / "s.md", "Title", ["a note"], [failure]).read_text()
    assert text.startswith("# Title") and "- a note" in text
    assert "search / hyt-km / seed 3: forecast raised ValueError: no samples" in text


def test_read_csv_gives_back_the_lines_written(tmp_path):
    (summary,) = summaries([5.0, 6.0, 7.0, 8.5])
    lines = read_csv(write_csv([summary], tmp_path / "s.csv"))
    assert lines == [SummaryLine.of(row) for row in summary.rows]
    static = next(line for line in lines if line.model == "static")
    assert static.saving is None and static.mean_cost == 13.0 and static.episodes == 4


def test_read_csv_names_the_file_line_and_column_of_a_bad_value(tmp_path):
    (summary,) = summaries([5.0, 6.0, 7.0, 8.5])
    path = write_csv([summary], tmp_path / "s.csv")
    header, first, *rest = path.read_text().splitlines()
    path.write_text("\n".join([header, first.replace(",13.0,", ",many,", 1), *rest]))
    with pytest.raises(ValueError, match=r"s\.csv:2: column mean_cost: could not convert"):
        read_csv(path)
    path.write_text("task,model\nsearch,hist\n")
    with pytest.raises(ValueError, match=r"s\.csv:1: expected the columns task,model,trials"):
        read_csv(path)
