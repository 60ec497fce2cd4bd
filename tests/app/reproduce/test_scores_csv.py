"""The score files of `chronoenv reproduce`: round trips, appends, resume after a kill."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from protocol_examples import SCORES, score
from sklearn.dummy import DummyRegressor

from chronoenv.app.reproduce.scores_csv import ScoreWriter, read_scores_csv, write_scores_csv
from predictors.evaluation import Score, evaluate


def test_csv_round_trip(tmp_path):
    scores = [
        score("Mean", None, "w0", 0.1041812345678901, 0.11814),
        score("FreMEn", 5, "w0", 0.07338, 0.1),
        score("HyT-EM", 0.5, "file, with comma", 1 / 3, 2 / 3),
        score("HyT-KM", "auto", "w1", 0.0, 1.0),
    ]
    path = tmp_path / "scores.csv"
    write_scores_csv(scores, path)
    back = read_scores_csv(path)
    assert back == scores
    assert [type(s.parameter) for s in back] == [type(None), int, float, str]
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["model", "parameter", "file", "mse", "binary_error"]
    assert rows[1][:3] == ["Mean", "", "w0"]


def test_score_writer_flushes_each_row_and_appends(tmp_path):
    path = tmp_path / "scores.csv"
    with ScoreWriter(path) as writer:
        writer.write(SCORES[0])
        writer.write(SCORES[1])
        assert read_scores_csv(path) == SCORES[:2]  # before closing
    write_scores_csv(SCORES[2:3], path)
    assert read_scores_csv(path) == SCORES[:3]
    assert path.read_text().count("model,parameter") == 1


def test_evaluate_writes_incrementally(tmp_path):
    path = tmp_path / "scores.csv"
    train = (np.array([[0.0], [1.0]]), np.array([0.0, 1.0]))
    tests = {"a": (np.array([[2.0]]), np.array([1.0])), "b": (np.array([[3.0]]), np.array([0.0]))}
    with ScoreWriter(path) as writer:
        scores = evaluate(
            [("Mean", None, DummyRegressor())], train, tests, False, on_score=writer.write
        )
    assert read_scores_csv(path) == scores


def test_read_scores_csv_names_the_bad_line(tmp_path):
    path = tmp_path / "scores.csv"
    path.write_text("model,parameter,file,mse,binary_error\nMean,,w0,0.1,0.2\nMean,,w1,oops,0.2\n")
    with pytest.raises(ValueError, match=r"scores.csv, line 3: mse is not a number"):
        read_scores_csv(path)
    path.write_text("model,parameter,file,mse,binary_error\nMean,,w0,0.1\n")
    with pytest.raises(ValueError, match="line 2: expected 5 columns"):
        read_scores_csv(path)
    path.write_text("model,mse\nMean,0.1\n")
    with pytest.raises(ValueError, match="line 1: expected the header"):
        read_scores_csv(path)
    with pytest.raises(ValueError, match="line 1: expected the header"), ScoreWriter(path):
        pass


def test_score_writer_outside_with_block(tmp_path):
    with pytest.raises(ValueError, match="outside its `with` block"):
        ScoreWriter(tmp_path / "x.csv").write(SCORES[0])


def test_a_cut_last_line_is_dropped_with_a_warning(tmp_path):
    path = tmp_path / "scores.csv"
    whole = "model,parameter,file,mse,binary_error\nMean,,w0,0.1,0.2\n"
    path.write_text(whole + "Mean,,w1,0.0")  # killed while writing the second row
    with pytest.warns(RuntimeWarning, match="was cut"):
        assert [s.file for s in read_scores_csv(path)] == ["w0"]
    with pytest.warns(RuntimeWarning, match="was cut"), ScoreWriter(path) as writer:
        writer.write(Score("Mean", None, "w1", 0.3, 0.4))
    assert path.read_text().replace("\r\n", "\n") == whole + "Mean,,w1,0.3,0.4\n"
    # A cut header: the file is started again.
    path.write_text("model,param")
    with pytest.warns(RuntimeWarning, match="was cut"):
        assert read_scores_csv(path) == []
    with pytest.warns(RuntimeWarning), ScoreWriter(path) as writer:
        writer.write(SCORES[0])
    assert len(read_scores_csv(path)) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["scores.csv"]  # no temporary left
