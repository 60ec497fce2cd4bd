"""The CSV files of a world folder, read cell by cell with errors that name file, line and
column.

Every file has a header row naming its columns (in any order); a required column missing, a
column no one knows (a typo such as `lenght_m` would otherwise be ignored) or a row of the
wrong width is an error. Blank lines are skipped; cells are stripped of surrounding spaces.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from chronoenv.data.errors import DataFormatError

TRUE_WORDS = ("1", "true")
FALSE_WORDS = ("0", "false")


class WorldFolderError(DataFormatError):
    """A world folder is malformed: the message starts `<file>:<line>:<column>:` (as far as
    they are known) and says what was expected."""

    def __init__(
        self, path: str | Path, problem: str, line: int | None = None, column: int | None = None
    ) -> None:
        super().__init__(path, problem, line)
        self.column = column
        if line is not None and column is not None:
            self.args = (f"{path}:{line}:{column}: {problem}",)

    def __reduce__(self):
        return type(self), (self.path, self.problem, self.line, self.column)


@dataclass(frozen=True)
class Row:
    """One data row: its line in the file and its cells by column name."""

    line: int
    cells: dict[str, str]


@dataclass(frozen=True)
class CsvTable:
    """A parsed CSV file: the header's columns, in file order, and the data rows."""

    path: Path
    columns: tuple[str, ...]
    rows: tuple[Row, ...]

    def column_number(self, name: str) -> int:
        """The 1-based position of column `name` in the file."""
        return self.columns.index(name) + 1

    def error(self, row: Row, column: str, problem: str) -> WorldFolderError:
        """An error at `row`'s cell of `column`."""
        return WorldFolderError(
            self.path, f"column {column!r}: {problem}", row.line, self.column_number(column)
        )

    def has(self, column: str) -> bool:
        return column in self.columns


def read_csv(
    path: Path, data: bytes, required: Sequence[str], optional: Sequence[str] = ()
) -> CsvTable:
    """The table of `data` (the bytes of `path`), checked against its expected columns."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise WorldFolderError(path, f"is not UTF-8 text (byte {error.start})") from None
    records = _records(path, text)
    header = next(records, None)
    if header is None:
        raise WorldFolderError(path, f"is empty: expected the header {','.join(required)}", 1)
    line, names = header
    columns = tuple(name.strip() for name in names)
    _check_header(path, line, columns, required, optional)
    rows = []
    for line, cells in records:
        if len(cells) != len(columns):
            raise WorldFolderError(
                path,
                f"expected {len(columns)} fields ({','.join(columns)}), got {len(cells)}",
                line,
            )
        rows.append(Row(line, {c: cell.strip() for c, cell in zip(columns, cells, strict=True)}))
    return CsvTable(path, columns, tuple(rows))


def _records(path: Path, text: str) -> Iterator[tuple[int, list[str]]]:
    """(line, fields) of every non-blank record."""
    reader = csv.reader(io.StringIO(text, newline=""))
    line = 1
    try:
        for fields in reader:
            if any(field.strip() for field in fields):
                yield line, fields
            line = reader.line_num + 1
    except csv.Error as error:
        raise WorldFolderError(path, f"is not valid CSV ({error})", reader.line_num) from None


def _check_header(
    path: Path,
    line: int,
    columns: tuple[str, ...],
    required: Sequence[str],
    optional: Sequence[str],
) -> None:
    expected = f"expected the columns {','.join(required)}" + (
        f" (and optionally {','.join(optional)})" if optional else ""
    )
    missing = [c for c in required if c not in columns]
    if missing:
        raise WorldFolderError(path, f"missing column {missing[0]!r}: {expected}", line)
    for number, column in enumerate(columns, start=1):
        if column not in (*required, *optional):
            raise WorldFolderError(path, f"unknown column {column!r}: {expected}", line, number)
        if columns.index(column) != number - 1:
            raise WorldFolderError(path, f"column {column!r} appears twice", line, number)


def number_cell(table: CsvTable, row: Row, column: str, minimum: float | None = None) -> float:
    """The cell as a finite float (at least `minimum`, if given)."""
    cell = row.cells[column]
    try:
        value = float(cell)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise table.error(row, column, f"expected a finite number, got {cell!r}")
    if minimum is not None and value < minimum:
        raise table.error(row, column, f"expected a number >= {minimum:g}, got {cell!r}")
    return value


def time_cell(table: CsvTable, row: Row, column: str) -> float:
    """The cell as unix seconds: a number, or ISO 8601 with an offset (e.g. `...+01:00`, `Z`)."""
    cell = row.cells[column]
    try:
        value = float(cell)
    except ValueError:
        return _iso_time(table, row, column, cell)
    if not math.isfinite(value):
        raise table.error(row, column, f"expected unix seconds or ISO 8601, got {cell!r}")
    return value


def _iso_time(table: CsvTable, row: Row, column: str, cell: str) -> float:
    try:
        moment = datetime.fromisoformat(cell)
    except ValueError:
        raise table.error(
            row, column, f"expected unix seconds or an ISO 8601 time, got {cell!r}"
        ) from None
    if moment.tzinfo is None:
        raise table.error(
            row,
            column,
            f"ISO time {cell!r} has no UTC offset: write it as e.g. {cell}+00:00 or {cell}Z "
            "(a local time is ambiguous at daylight-saving changes)",
        )
    return moment.timestamp()


def flag_cell(table: CsvTable, row: Row, column: str) -> bool:
    """The cell as a boolean: 1/0 or true/false (any case)."""
    cell = row.cells[column].lower()
    if cell in TRUE_WORDS:
        return True
    if cell in FALSE_WORDS:
        return False
    raise table.error(row, column, f"expected 1/0 or true/false, got {row.cells[column]!r}")


def node_cell(table: CsvTable, row: Row, column: str, known: Collection[str]) -> str:
    """The cell as the name of a node in `known`; an unknown name gets the closest ones."""
    name = row.cells[column]
    if name not in known:
        raise table.error(row, column, unknown_node_message(name, known))
    return name


def unknown_node_message(name: str, known: Collection[str]) -> str:
    """'unknown node ...' with the closest known names (difflib), for every file's errors."""
    close = difflib.get_close_matches(name, list(known), n=3)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    return f"unknown node {name!r} (not in nodes.csv){hint}"
