"""compare's summary.csv, summary.md and figures are one group: a run interrupted while it
writes them leaves the previous run's files whole, and the next run replaces all of them."""

from __future__ import annotations

import pytest

import chronoenv.app.compare.comparison as comparison_module
from chronoenv.app.compare.comparison import Comparison, run_comparison
from chronoenv.app.compare.specs import WorldSpec
from chronoenv.app.compare.summary import CSV_COLUMNS
from chronoenv.utils.atomic import STAGING_PREFIX

SMALL = {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}
GROUP = ("summary.csv", "summary.md", "error_vs_cost.png", "cost_per_model.png")


def compare(out):
    comparison = Comparison(
        world=WorldSpec("synthetic", SMALL), tasks=["nav"], models=[], seeds=1, episodes=1
    )
    return run_comparison(comparison, out, n_jobs=1, progress=False, render=False, log=str)


def test_an_interrupted_summary_leaves_the_previous_set_and_a_rerun_replaces_it(
    tmp_path, monkeypatch
):
    compare(tmp_path)
    for name in GROUP:  # marks of the previous run, which no new file can hold
        (tmp_path / name).write_bytes(f"previous {name}".encode())
    plot_costs = comparison_module.plot_costs

    def interrupted_at_the_column_figure(summaries, path, width=None):
        if width is not None:  # summary.csv and two figures are written by now
            raise KeyboardInterrupt
        return plot_costs(summaries, path)

    monkeypatch.setattr(comparison_module, "plot_costs", interrupted_at_the_column_figure)
    with pytest.raises(KeyboardInterrupt):
        compare(tmp_path)
    for name in GROUP:
        assert (tmp_path / name).read_bytes() == f"previous {name}".encode()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(STAGING_PREFIX)]

    monkeypatch.setattr(comparison_module, "plot_costs", plot_costs)
    result = compare(tmp_path)
    assert {path.name for path in result.files} >= set(GROUP)
    assert (tmp_path / "summary.csv").read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    assert (tmp_path / "summary.md").read_text().startswith("# chronoenv compare")
    for name in GROUP[2:]:
        assert (tmp_path / name).read_bytes().startswith(b"\x89PNG")
