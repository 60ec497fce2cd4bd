"""Markdown tables, the one format of the tables chronoenv prints and writes."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

__all__ = ["markdown_table"]


def markdown_table(header: Sequence[object], rows: Iterable[Sequence[object]]) -> str:
    """A GitHub-flavoured markdown table (lines joined by newlines, no trailing one).

    Cells are written with `str`; a "|" inside a cell is escaped. ValueError for a row whose
    length differs from the header's.
    """
    width = len(header)
    lines = [_line(header), "|" + "---|" * width]
    for i, row in enumerate(rows):
        if len(row) != width:
            raise ValueError(f"row {i} has {len(row)} cells for {width} columns")
        lines.append(_line(row))
    return "\n".join(lines)


def _line(cells: Sequence[object]) -> str:
    return "| " + " | ".join(str(cell).replace("|", r"\|") for cell in cells) + " |"
