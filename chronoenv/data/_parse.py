"""The shared parser of whitespace-separated recorded files, with errors by line.

A file is parsed by `np.loadtxt` (numpy's C parser); its row count is checked against the
file's line count, since loadtxt skips blank lines, which may only end a file here. When
loadtxt fails (a field that is not a number, a line of the wrong width) or
gives a value that is not finite, the diagnosis runs: a vectorised scan of the bytes counts
the fields on every line, so the first line of the wrong width is found without a Python
loop, and then a loop over the fields names the first bad one. Either way the error says
`<path>:<line>:` and what is wrong. Lines end at "\\n"; fields are separated by ASCII
whitespace (so "\\r\\n" endings and tabs are fine).

A file is read once, through the safe-file layer (`open_regular`): a FIFO, device or socket in
its place, or a file over `MAX_RECORDED_FILE_BYTES`, is a DataFormatError naming
it before anything is read (a FIFO would hang the read for ever, /dev/zero never end it).
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from itertools import accumulate, pairwise
from pathlib import Path

import numpy as np

from chronoenv.data.errors import DataFormatError, DataNotFoundError
from predictors.safe_files import UnsafeFileError, read_regular_bytes

# A recorded file's cap: the largest recorded set is a few MiB; parsed, a file takes about
# its size again in float64 rows, so 1 GiB bounds what one read may ask of the memory.
MAX_RECORDED_FILE_BYTES = 1 << 30
_NEWLINE = ord("\n")
_SHOWN_CHARS = 60


def read_table(path: Path, fields: Sequence[str]) -> np.ndarray:
    """The rows of a headerless file as a float64 array of shape (n_rows, len(fields)).

    `fields` names the columns, for the messages. Every line must hold len(fields) finite
    numbers; otherwise DataFormatError says `<path>:<line>:` and what is wrong.
    """
    return read_headed_table(path, (), fields)[1]


def read_headed_table(
    path: Path, header: Sequence[Sequence[str]], fields: Sequence[str]
) -> tuple[list[np.ndarray], np.ndarray]:
    """(header lines, rows) of a file whose first len(header) lines are a header.

    `header[k]` names the fields of header line k + 1; each header line is returned as a
    float64 vector, the rows as in `read_table`.
    """
    data = read_recorded_bytes(path)
    parsed = _fast_parse(path, data, header, fields)
    return parsed if parsed is not None else scan_parse(path, data, header, fields)


def scan_parse(
    path: Path, data: bytes, header: Sequence[Sequence[str]], fields: Sequence[str]
) -> tuple[list[np.ndarray], np.ndarray]:
    """`read_headed_table` of the bytes `data` of `path` by the diagnosing scan alone
    (DataFormatError at the first bad line); what runs when loadtxt fails."""
    line_of_field = _line_of_each_field(data)
    _check_field_counts(path, data, line_of_field, header, fields)
    values = _to_float(path, data.split(), line_of_field)
    offsets = list(accumulate((len(names) for names in header), initial=0))
    header_values = [values[start:end] for start, end in pairwise(offsets)]
    return header_values, values[offsets[-1] :].reshape(-1, len(fields))


def _fast_parse(
    path: Path, data: bytes, header: Sequence[Sequence[str]], fields: Sequence[str]
) -> tuple[list[np.ndarray], np.ndarray] | None:
    """(header lines, rows) of the file `path` (whose bytes are `data`) by np.loadtxt when it
    is well formed, else None (the caller then finds and names the problem)."""
    content = data.rstrip()
    n_rows = (content.count(b"\n") + 1 if content else 0) - len(header)
    if n_rows < 0:
        return None
    try:
        header_values = [
            np.array([float(token) for token in line.split()])
            for line in content.split(b"\n", len(header))[: len(header)]
        ]
        if [len(values) for values in header_values] != [len(names) for names in header]:
            return None
        rows = np.empty((0, len(fields)))
        if n_rows:
            # From the bytes already read (opening `path` again could meet another file);
            # as latin-1 text, which numpy parses faster than bytes and maps every byte.
            text = io.StringIO(data.decode("latin-1"))
            rows = np.loadtxt(text, comments=None, skiprows=len(header), ndmin=2)
    except ValueError:
        return None
    # loadtxt skips blank lines, which may only end a file here: then a row is missing.
    if rows.shape != (n_rows, len(fields)) or not (
        np.isfinite(rows).all() and all(np.isfinite(values).all() for values in header_values)
    ):
        return None
    return header_values, rows


def read_lines(path: Path) -> list[str]:
    """The lines of a text file, stripped of surrounding whitespace; blank lines may only
    end the file (they are dropped)."""
    lines = [line.strip() for line in read_recorded_text(path).split("\n")]
    while lines and not lines[-1]:
        lines.pop()
    for number, line in enumerate(lines, start=1):
        if not line:
            raise DataFormatError(path, "blank line before the end of the file", number)
    return lines


def read_recorded_text(path: Path) -> str:
    """The UTF-8 text of the user's file `path` (`read_recorded_bytes`; DataFormatError
    naming the line of the first byte that is not UTF-8)."""
    data = read_recorded_bytes(path)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        number = data.count(b"\n", 0, err.start) + 1
        raise DataFormatError(path, "is not UTF-8 text", number) from err


def check_rows(
    path: Path, valid: np.ndarray, problem: Callable[[int], str], first_line: int = 1
) -> None:
    """Raise DataFormatError at the first row where `valid` is False.

    `problem(row)` says what is wrong with that row; row 0 is line `first_line`.
    """
    invalid = np.flatnonzero(~valid)
    if invalid.size:
        row = int(invalid[0])
        raise DataFormatError(path, problem(row), first_line + row)


def read_recorded_bytes(path: Path) -> bytes:
    """The bytes of the user's file `path` (a recording, a world folder's file, a map): a
    regular file of at most MAX_RECORDED_FILE_BYTES (DataFormatError naming it otherwise)."""
    if path.is_dir():
        raise DataNotFoundError(f"{path} is a directory, expected a file")
    try:
        return read_regular_bytes(path, MAX_RECORDED_FILE_BYTES)
    except FileNotFoundError as err:
        raise DataNotFoundError(f"no such file: {path}") from err
    except UnsafeFileError as err:
        raise DataFormatError(path, str(err).removeprefix(f"{path} ")) from None


def _line_of_each_field(data: bytes) -> np.ndarray:
    """The 0-based line number of every whitespace-separated field, in file order."""
    buf = np.frombuffer(data, dtype=np.uint8)
    # Exactly the bytes that bytes.split() separates on (space, \t \n \v \f \r), so that
    # field k of the scan is field k of data.split().
    space = (buf == ord(" ")) | ((buf >= ord("\t")) & (buf <= ord("\r")))
    starts = np.flatnonzero(~space & np.concatenate(([True], space[:-1])))
    return np.searchsorted(np.flatnonzero(buf == _NEWLINE), starts)


def _check_field_counts(
    path: Path,
    data: bytes,
    line_of_field: np.ndarray,
    header: Sequence[Sequence[str]],
    fields: Sequence[str],
) -> None:
    n_lines = int(line_of_field[-1]) + 1 if line_of_field.size else 0
    expected = np.full(max(n_lines, len(header)), len(fields))
    expected[: len(header)] = [len(names) for names in header]
    found = np.bincount(line_of_field, minlength=expected.size)
    wrong = np.flatnonzero(found != expected)
    if not wrong.size:
        return
    line = int(wrong[0])
    names = header[line] if line < len(header) else fields
    what = "header line" if line < len(header) else "line"
    count = int(found[line])
    problem = f"expected a {what} of {len(names)} field(s) ({' '.join(names)}), found "
    if count == 0:
        problem += "a blank line" if line < n_lines else "the end of the file"
    else:
        problem += f"{count}: {_line_text(data, line)!r}"
    raise DataFormatError(path, problem, line + 1)


def _to_float(path: Path, tokens: list[bytes], line_of_field: np.ndarray) -> np.ndarray:
    try:
        values = np.fromiter(map(float, tokens), dtype=np.float64, count=len(tokens))
    except ValueError:
        index = _first_non_number(tokens)
        raise DataFormatError(
            path, f"{_shown(tokens[index])!r} is not a number", int(line_of_field[index]) + 1
        ) from None
    not_finite = np.flatnonzero(~np.isfinite(values))
    if not_finite.size:
        index = int(not_finite[0])
        raise DataFormatError(
            path, f"{_shown(tokens[index])!r} is not a finite number", int(line_of_field[index]) + 1
        )
    return values


def _first_non_number(tokens: list[bytes]) -> int:
    # Only called once the fast conversion has failed, to find the field that made it fail.
    return next(index for index, token in enumerate(tokens) if not _is_number(token))


def _is_number(token: bytes) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _line_text(data: bytes, line: int) -> str:
    return _shown(data.split(b"\n", line + 1)[line].strip())


def _shown(raw: bytes) -> str:
    text = raw.decode("utf-8", errors="replace")
    return text if len(text) <= _SHOWN_CHARS else text[:_SHOWN_CHARS] + "..."
