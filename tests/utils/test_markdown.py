"""The markdown table helper, by hand."""

from __future__ import annotations

import pytest

from chronoenv.utils.markdown import markdown_table


def test_a_table_by_hand():
    table = markdown_table(["model", "cost"], [["static", 1.5], ["a|b", 2]])
    assert table == "| model | cost |\n|---|---|\n| static | 1.5 |\n| a\\|b | 2 |"


def test_rows_must_fit_the_header():
    assert markdown_table(["x"], []) == "| x |\n|---|"
    with pytest.raises(ValueError, match="row 1 has 2 cells for 1 columns"):
        markdown_table(["x"], [[1], [1, 2]])
