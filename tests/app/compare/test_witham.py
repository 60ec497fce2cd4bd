"""The issue's claims on the recorded Witham Wharf navigation world (skipped without data)."""

from __future__ import annotations

import pytest

from chronoenv.app.compare.comparison import Comparison, run_comparison
from chronoenv.app.compare.specs import WorldSpec


@pytest.mark.slow
def test_on_witham_the_best_model_closes_part_of_the_static_oracle_gap(datasets, tmp_path):
    comparison = Comparison(
        world=WorldSpec("witham", {}, str(datasets)),
        tasks=["nav"],
        models=[{"name": "hist"}, {"name": "hyt-em"}],
        seeds=5,
        episodes=40,
    )
    result = run_comparison(comparison, tmp_path, progress=False, render=False, log=print)
    (nav,) = result.summaries
    rows = {row.model: row for row in nav.rows}
    assert not result.sweep.errors
    assert rows["static"].cost.n == rows["oracle"].cost.n == 200
    # knowing the truth never costs more than knowing nothing of time
    assert rows["static"].cost.mean >= rows["oracle"].cost.mean
    best = max(rows[m].gap_closed for m in ("hist", "hyt-em"))
    print({m: (round(r.cost.mean, 1), r.gap_closed) for m, r in rows.items()})
    assert best > 0
