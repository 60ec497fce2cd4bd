"""The score files of `chronoenv reproduce` (OUT/SCENARIO/mse.csv, validation.csv): one row
per model, parameter and test file, `model,parameter,file,mse,binary_error`, appended as the
scores come so that a killed run keeps its rows and a rerun resumes."""

from __future__ import annotations

import csv
import io
import math
import re
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

from chronoenv.utils.atomic import open_regular, write_bytes
from predictors.evaluation import Parameter, Score

CSV_COLUMNS = ("model", "parameter", "file", "mse", "binary_error")

_INTEGER = re.compile(r"[+-]?\d+")


class ScoreWriter:
    """Appends Scores to a CSV file row by row, flushing each, so a killed run keeps its rows.

    The columns are exactly `model,parameter,file,mse,binary_error`; the header is written when
    the file is new or empty, and checked when it is not. A last line cut by a killed run (no
    newline at its end) is dropped with a warning first, the file rewritten atomically. Use
    as a context manager.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file: IO[str] | None = None
        self._writer: Any = None

    def __enter__(self) -> ScoreWriter:
        has_rows = self.path.is_file() and self.path.stat().st_size > 0
        if has_rows:
            text = self.path.read_bytes()
            kept = _without_cut_line(text, self.path)
            if kept != text:
                write_bytes(self.path, kept)
            has_rows = bool(kept)
        if has_rows:
            with self.path.open(newline="", encoding="utf-8") as f:
                _check_header(self.path, next(csv.reader(f), None))
        # Appended in place: never through a symbolic link to a user's file.
        self._file = open_regular(self.path, "a", follow_symlinks=False)
        self._writer = csv.writer(self._file)
        if not has_rows:
            self._writer.writerow(CSV_COLUMNS)
            self._file.flush()
        return self

    def __exit__(self, *exc_info) -> None:
        if self._file is not None:
            self._file.close()
        self._file = self._writer = None

    def write(self, score: Score) -> None:
        if self._writer is None or self._file is None:
            raise ValueError("ScoreWriter.write called outside its `with` block")
        parameter = "" if score.parameter is None else _format_parameter(score.parameter)
        self._writer.writerow(
            [score.model, parameter, score.file, repr(score.mse), repr(score.binary_error)]
        )
        self._file.flush()


def write_scores_csv(scores: Iterable[Score], path: str | Path) -> None:
    """Append `scores` (a list, or the generator of `iter_scores`) to the CSV file `path`."""
    with ScoreWriter(path) as writer:
        for score in scores:
            writer.write(score)


def read_scores_csv(path: str | Path) -> list[Score]:
    """The Scores of a file written by `ScoreWriter`.

    An empty parameter reads as None, an integer as int, a decimal number as float, anything
    else as str. A malformed row is a ValueError naming the file and line; a last line cut
    by a killed run (no newline) is dropped with a warning, and an empty file has no scores.
    """
    path = Path(path)
    text = _without_cut_line(path.read_bytes(), path).decode("utf-8")
    scores: list[Score] = []
    if not text:
        return scores
    with io.StringIO(text, newline="") as f:
        reader = csv.reader(f)
        _check_header(path, next(reader, None))
        for row in reader:
            where = f"{path}, line {reader.line_num}"
            if len(row) != len(CSV_COLUMNS):
                raise ValueError(f"{where}: expected {len(CSV_COLUMNS)} columns, got {len(row)}")
            model, parameter, file, mse_text, binary_text = row
            scores.append(
                Score(
                    model=model,
                    parameter=_parse_parameter(parameter),
                    file=file,
                    mse=_parse_error(mse_text, "mse", where),
                    binary_error=_parse_error(binary_text, "binary_error", where),
                )
            )
    return scores


def _check_header(path: Path, header: list[str] | None) -> None:
    """ValueError naming `path` unless `header`, its first CSV row, is CSV_COLUMNS."""
    if header is None or tuple(header) != CSV_COLUMNS:
        raise ValueError(f"{path}, line 1: expected the header {','.join(CSV_COLUMNS)}")


def _format_parameter(parameter: int | float | str) -> str:
    return repr(parameter) if isinstance(parameter, float) else str(parameter)


def _parse_parameter(text: str) -> Parameter:
    if text == "":
        return None
    if _INTEGER.fullmatch(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def _parse_error(text: str, column: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{where}: {column} is not a number: {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{where}: {column} is not finite: {text!r}")
    return value


def _without_cut_line(text: bytes, path: Path) -> bytes:
    """`text` without a last line that lacks its newline (a write cut by a kill), warning."""
    if not text or text.endswith(b"\n"):
        return text
    start = text.rfind(b"\n") + 1
    warnings.warn(
        f"{path}: the last line {text[start:][:80]!r} was cut (no newline); dropped",
        RuntimeWarning,
        stacklevel=3,
    )
    return text[:start]
