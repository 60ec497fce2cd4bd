"""The CSV files of a world folder, read column by column with errors that name file, line
and column.

A file is split into its fields in bulk (by csv.reader only where it holds quotes) and
each column is converted as one numpy array (`number_column`, `time_column`, ...); where
a column holds a bad cell, the earliest bad row is read again by the cell function
(`number_cell`, `time_cell`, ...), whose message is the one error, so the vectorised path
and a cell by cell reading give the same errors.

Every file has a header row naming its columns (in any order); a required column missing, a
column no one knows (a typo such as `lenght_m` would otherwise be ignored) or a row of the
wrong width is an error. Blank lines are skipped; cells are stripped of surrounding spaces.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
import re
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from itertools import repeat
from pathlib import Path

import numpy as np

from chronoenv.data.errors import DataFormatError

TRUE_WORDS = ("1", "true")
FALSE_WORDS = ("0", "false")
# The line ends csv.reader knows.
LINE_BREAK = re.compile(r"\r\n|\r|\n")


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
    """A parsed CSV file: the header's columns, in file order, the file line of each data row
    and the stripped cells, column by column."""

    path: Path
    columns: tuple[str, ...]
    lines: np.ndarray  # (n_rows,) int
    cells: dict[str, list[str]]

    def __len__(self) -> int:
        return self.lines.shape[0]

    def row(self, index: int) -> Row:
        """The data row `index` (0-based, in file order)."""
        return Row(int(self.lines[index]), {c: self.cells[c][index] for c in self.columns})

    @property
    def rows(self) -> list[Row]:
        """Every data row (for the small files, read row by row)."""
        return [self.row(i) for i in range(len(self))]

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
    records = _split_records(text) if '"' not in text else _quoted_records(path, text)
    if not records.lines:
        raise WorldFolderError(path, f"is empty: expected the header {','.join(required)}", 1)
    width = int(records.widths[0])
    columns = tuple(name.strip() for name in records.fields[:width])
    _check_header(path, records.lines[0], columns, required, optional)
    wrong = np.flatnonzero(records.widths != width)
    if wrong.size:
        raise WorldFolderError(
            path,
            f"expected {width} fields ({','.join(columns)}), got {records.widths[wrong[0]]}",
            records.lines[wrong[0]],
        )
    data_fields = records.fields[width:]
    cells = {c: list(map(str.strip, data_fields[i::width])) for i, c in enumerate(columns)}
    return CsvTable(path, columns, np.array(records.lines[1:], dtype=np.int64), cells)


@dataclass(frozen=True)
class _Records:
    """The non-blank records of a file: the line each starts on, its number of fields, and
    all fields, record after record, in one flat list (no list per row to build)."""

    lines: list[int]
    widths: np.ndarray
    fields: list[str]


def _split_records(text: str) -> _Records:
    """The records of a text without quotes, as csv.reader reads them."""
    physical = LINE_BREAK.split(text)
    if physical and physical[-1] == "":
        physical.pop()
    # map, not a comprehension: these run once per line of files of 10^5-10^6 lines.
    filled = map(str.strip, map(str.replace, physical, repeat(","), repeat("")))
    kept = np.flatnonzero(np.fromiter(map(bool, filled), bool, len(physical)))
    rows = physical if kept.size == len(physical) else [physical[i] for i in kept.tolist()]
    widths = np.fromiter(map(str.count, rows, repeat(",")), np.int64, len(rows)) + 1
    fields = ",".join(rows).split(",") if rows else []
    return _Records((kept + 1).tolist(), widths, fields)


def _quoted_records(path: Path, text: str) -> _Records:
    """The records of any text, by csv.reader (quoted fields may hold commas and line
    breaks)."""
    reader = csv.reader(io.StringIO(text, newline=""))
    lines, widths, fields = [], [], []
    line = 1
    try:
        for record in reader:
            if any(field.strip() for field in record):
                lines.append(line)
                widths.append(len(record))
                fields += record
            line = reader.line_num + 1
    except csv.Error as error:
        raise WorldFolderError(path, f"is not valid CSV ({error})", reader.line_num) from None
    return _Records(lines, np.array(widths, dtype=np.int64), fields)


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


# The ISO 8601 spelling parsed as one numpy datetime64 array (UTC offset checked by this
# regex); any other spelling `datetime.fromisoformat` accepts is parsed cell by cell.
ISO_TIME = re.compile(
    r"(\d{4}-\d\d-\d\dT(?:[01]\d|2[0-3]):[0-5]\d(?::[0-5]\d(?:\.\d{1,6})?)?)"
    r"(Z|[+-](?:[01]\d|2[0-3]):[0-5]\d)"
)
FLAG_CODES = {**dict.fromkeys(TRUE_WORDS, 1), **dict.fromkeys(FALSE_WORDS, 0)}


@dataclass(frozen=True)
class Column:
    """A column converted as one array, and the first row whose cell is bad (None: none)."""

    values: np.ndarray
    first_bad: int | None


Problem = tuple[int | None, Callable[[Row], object]]


def raise_first(table: CsvTable, problems: Sequence[Problem]) -> None:
    """Raise the error of the earliest bad row: `problems` are (first bad row, check) in the
    order a row's cells are checked, and `check(row)` raises that row's error."""
    found = [(bad, order, check) for order, (bad, check) in enumerate(problems) if bad is not None]
    if found:
        bad, _, check = min(found, key=lambda problem: problem[:2])
        check(table.row(bad))


def first_index(bad: np.ndarray) -> int | None:
    """The index of the first True of `bad`, or None."""
    hits = np.flatnonzero(bad)
    return int(hits[0]) if hits.size else None


def number_column(table: CsvTable, column: str, minimum: float | None = None) -> Column:
    """The column as finite floats (at least `minimum`, if given); `number_cell` per cell."""
    values = _floats(table.cells[column])
    bad = ~np.isfinite(values)
    if minimum is not None:
        bad |= values < minimum
    return Column(values, first_index(bad))


def time_column(table: CsvTable, column: str) -> Column:
    """The column as unix seconds; `time_cell` per cell."""
    cells = table.cells[column]
    try:
        values = np.fromiter(map(float, cells), np.float64, len(cells))
    except ValueError:
        values = _mixed_times(cells)
    return Column(values, first_index(~np.isfinite(values)))


def flag_column(table: CsvTable, column: str) -> Column:
    """The column as booleans; `flag_cell` per cell."""
    cells = table.cells[column]
    lowered = map(str.lower, cells)
    codes = np.fromiter(map(FLAG_CODES.get, lowered, repeat(-1)), np.int8, len(cells))
    return Column(codes == 1, first_index(codes < 0))


def node_column(table: CsvTable, column: str, index: Mapping[str, int]) -> Column:
    """The column as indices into `index` (node name -> index); `node_cell` per cell."""
    cells = table.cells[column]
    codes = np.fromiter(map(index.get, cells, repeat(-1)), np.int64, len(cells))
    return Column(codes, first_index(codes < 0))


def _floats(cells: Sequence[str]) -> np.ndarray:
    """float(cell) of every cell, NaN where a cell is not a number."""
    try:
        return np.fromiter(map(float, cells), np.float64, len(cells))
    except ValueError:
        return np.fromiter(map(_float_or_nan, cells), np.float64, len(cells))


def _float_or_nan(cell: str) -> float:
    try:
        return float(cell)
    except ValueError:
        return math.nan


def _mixed_times(cells: Sequence[str]) -> np.ndarray:
    """Unix seconds of cells holding numbers or ISO times, NaN where a cell holds neither (or
    an ISO time without an offset)."""
    matches = [ISO_TIME.fullmatch(cell) for cell in cells]
    iso = np.fromiter((m is not None for m in matches), bool, len(cells))
    values = np.empty(len(cells))
    rest = [c for c, m in zip(cells, matches, strict=True) if m is None]
    values[~iso] = np.fromiter(map(_number_or_iso, rest), np.float64, len(rest))
    found = [m for m in matches if m is not None]
    try:
        local = np.array([m[1] for m in found], dtype="datetime64[us]").astype(np.int64)
    except ValueError:  # e.g. 2024-02-30: the cell by cell parse names it
        values[iso] = [_iso_or_nan(m[0]) for m in found]
        return values
    offsets = [m[2] for m in found]
    seconds = {text: _offset_seconds(text) for text in set(offsets)}
    shift = np.fromiter((seconds[text] for text in offsets), np.int64, len(offsets))
    # Whole microseconds divided once, as datetime.timestamp() does: the same float64.
    values[iso] = (local - shift * 1_000_000) / 1_000_000
    return values


def _offset_seconds(text: str) -> int:
    if text == "Z":
        return 0
    sign = -1 if text[0] == "-" else 1
    return sign * (int(text[1:3]) * 3600 + int(text[4:6]) * 60)


def _number_or_iso(cell: str) -> float:
    try:
        return float(cell)
    except ValueError:
        return _iso_or_nan(cell)


def _iso_or_nan(cell: str) -> float:
    try:
        moment = datetime.fromisoformat(cell)
    except ValueError:
        return math.nan
    return math.nan if moment.tzinfo is None else moment.timestamp()
