"""The protocol's markdown tables, against hand-written tables."""

from __future__ import annotations

import math

from protocol_examples import SCORES, t_cdf_2_dof

from chronoenv.app.reproduce.tables import significance_table, significance_word, summary_table
from predictors.evaluation import significance_graph


def test_summary_table_sorted_by_sum():
    assert summary_table(SCORES).splitlines() == [
        "| model | parameter | w0 | w1 | sum |",
        "|---|---|---|---|---|",
        "| FreMEn | 2 | 0.10000 | 0.20000 | 0.30000 |",
        "| Hist | 4 | 0.25000 | 0.35000 | 0.60000 |",
        "| Mean |  | 0.50000 | 0.40000 | 0.90000 |",
    ]


def test_significance_table_lists_the_relations_best_first():
    errors = {"C": [3.0, 4.0, 6.0], "A": [0.0, 0.0, 0.0], "B": [1.0, 2.0, 3.0]}
    lines = significance_table(significance_graph(errors)).splitlines()
    assert lines[:2] == ["| better | worse | p-value |", "|---|---|---|"]
    pairs = [tuple(cell.strip() for cell in line.strip("|").split("|")[:2]) for line in lines[2:]]
    assert pairs == [("A", "B"), ("A", "C"), ("B", "C")]
    # A -> B is the hand case d = [-1, -2, -3]
    assert lines[2] == f"| A | B | {t_cdf_2_dof(-2 * math.sqrt(3)):.3g} |"


def test_significance_word_follows_alpha():
    assert significance_word(0.049) == "significantly"
    assert significance_word(0.05) == "not significantly"
    assert significance_word(0.09, alpha=0.1) == "significantly"
