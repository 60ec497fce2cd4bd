"""The paper's evaluation protocol, against hand-computed values and known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from protocol_examples import SCORES, score, t_cdf_2_dof
from reference_values import DOOR_MSE
from sklearn.base import BaseEstimator

from predictors import FreMEn, Hist, Mean
from predictors.evaluation import (
    best_model_errors,
    best_parameters,
    binary_error,
    candidate_label,
    evaluate,
    iter_scores,
    mse,
    paired_t_test,
    per_file_errors,
    significance_graph,
)


class CountingConstant(BaseEstimator):
    """Predicts `value` everywhere; counts every fit over all instances (clones included)."""

    fit_calls = 0

    def __init__(self, value: float = 0.0):
        self.value = value

    def fit(self, X, y):
        type(self).fit_calls += 1
        self.fitted_ = True
        return self

    def predict(self, X):
        return np.full(len(X), self.value)


class Echo(BaseEstimator):
    """Predicts its input's first column (to test rounding)."""

    def fit(self, X, y):
        return self

    def predict(self, X):
        return np.asarray(X, dtype=float)[:, 0]


class Broken(BaseEstimator):
    def fit(self, X, y):
        return self

    def predict(self, X):
        return np.full(len(X), np.nan)


TRAIN = (np.array([[0.0], [1.0]]), np.array([0.0, 1.0]))
TESTS = {
    "a": (np.array([[0.1234], [0.5678]]), np.array([0.0, 1.0])),
    "b": (np.array([[0.9], [0.2], [0.3]]), np.array([1.0, 1.0, 0.0])),
}


# --- per-file errors ---------------------------------------------------------------------


def test_mse_and_binary_error_by_hand():
    predicted = [0.2, 0.7, 0.5, 1.0]
    truth = [0, 1, 1, 0]
    # (0.04 + 0.09 + 0.25 + 1) / 4; thresholded [0, 1, 0, 1] misses samples 3 and 4
    assert mse(predicted, truth) == pytest.approx(0.345, abs=1e-15)
    assert binary_error(predicted, truth) == 0.5
    assert isinstance(mse(predicted, truth), float)


@pytest.mark.parametrize("function", [mse, binary_error])
@pytest.mark.parametrize(
    ("predicted", "truth", "message"),
    [
        ([0.1, 0.2], [0.0], "different lengths"),
        ([], [], "predicted is empty"),
        ([0.1, np.nan], [0.0, 1.0], "predicted holds a non-finite"),
        ([0.1, 0.2], [0.0, np.inf], "truth holds a non-finite"),
        ([[0.1, 0.2], [0.3, 0.4]], [0.0, 1.0], "predicted must be 1-D"),
    ],
)
def test_error_functions_reject_bad_input(function, predicted, truth, message):
    with pytest.raises(ValueError, match=message):
        function(predicted, truth)


# --- paired t-test -----------------------------------------------------------------------


def test_paired_t_test_by_hand():
    # d = a - b = [-1, -2, -3]: mean -2, sd 1, t = -2 / (1 / sqrt 3)
    statistic, p_value = paired_t_test([0.0, 0.0, 0.0], [1.0, 2.0, 3.0])
    t = -2 * math.sqrt(3)
    assert statistic == pytest.approx(-3.4641016151377544, abs=1e-9)
    assert statistic == pytest.approx(t, abs=1e-9)
    assert p_value == pytest.approx(t_cdf_2_dof(t), abs=1e-9)
    # the other direction: B better, so A's one-sided p is the upper tail
    statistic, p_value = paired_t_test([1.0, 2.0, 3.0], [0.0, 0.0, 0.0])
    assert statistic == pytest.approx(-t, abs=1e-9)
    assert p_value == pytest.approx(1 - t_cdf_2_dof(t), abs=1e-9)


def test_paired_t_test_matches_the_textbook_formula():
    a = np.array([0.07, 0.065, 0.08, 0.071, 0.06])
    b = np.array([0.09, 0.07, 0.081, 0.085, 0.07])
    d = [x - y for x, y in zip(a, b, strict=True)]
    mean = sum(d) / 5
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / 4)
    t = mean / (sd / math.sqrt(5))
    from scipy.stats import t as t_distribution

    statistic, p_value = paired_t_test(a, b)
    assert statistic == pytest.approx(t, rel=1e-12)
    assert p_value == pytest.approx(t_distribution.cdf(t, df=4), rel=1e-10)


def test_paired_t_test_degenerate_cases():
    assert paired_t_test([0.1, 0.2, 0.3], [0.1, 0.2, 0.3]) == (0.0, 1.0)
    assert paired_t_test([0.1, 0.2, 0.3], [0.2, 0.3, 0.4]) == (-math.inf, 0.0)
    assert paired_t_test([0.2, 0.3, 0.4], [0.1, 0.2, 0.3]) == (math.inf, 1.0)
    # ulp-level noise (two ways of summing the same mean) is not a significant difference
    a = np.array([0.1, 0.2, 0.3])
    statistic, p_value = paired_t_test(a, a * (1 + np.array([1e-16, -2e-16, 1e-16])))
    assert p_value == 1.0
    assert math.isfinite(statistic)


@pytest.mark.parametrize(
    ("a", "b", "message"),
    [
        ([0.1, 0.2], [0.1, 0.2, 0.3], "paired"),
        ([0.1], [0.2], "at least 2 files"),
        ([0.1, np.nan], [0.1, 0.2], "errors_a holds a non-finite"),
        ([], [], "errors_a is empty"),
    ],
)
def test_paired_t_test_rejects_bad_input(a, b, message):
    with pytest.raises(ValueError, match=message):
        paired_t_test(a, b)


# --- significance graph ------------------------------------------------------------------


def test_significance_graph_of_clearly_ordered_models():
    noise = np.array([0.001, -0.002, 0.0015, 0.0, -0.001, 0.0005])
    base = np.array([0.07, 0.068, 0.069, 0.073, 0.064, 0.062])
    errors = {"A": base, "B": base + 0.01 + noise, "C": base + 0.02 - noise[::-1]}
    graph = significance_graph(errors)
    assert set(graph.nodes) == {"A", "B", "C"}
    assert set(graph.edges) == {("A", "B"), ("A", "C"), ("B", "C")}
    assert graph.nodes["A"]["sum"] == pytest.approx(base.sum(), abs=1e-15)
    assert graph.nodes["B"]["sum"] == pytest.approx(base.sum() + 0.06 + noise.sum(), abs=1e-12)
    for _, _, p_value in graph.edges(data="p_value"):
        assert 0.0 <= p_value < 0.05


def test_significance_graph_identical_models_have_no_edge():
    errors = np.array([0.07, 0.068, 0.069, 0.073])
    graph = significance_graph({"X": errors, "Y": errors.copy()})
    assert set(graph.nodes) == {"X", "Y"}
    assert graph.number_of_edges() == 0


def test_significance_graph_respects_alpha():
    # d = [-1, -2, -3]: one-sided p = F(-2 sqrt 3) ~ 0.037, significant at 5 % but not at 1 %
    errors = {"A": [0.0, 0.0, 0.0], "B": [1.0, 2.0, 3.0]}
    assert set(significance_graph(errors).edges) == {("A", "B")}
    assert significance_graph(errors, alpha=0.01).number_of_edges() == 0


def test_significance_graph_rejects_bad_input():
    with pytest.raises(ValueError, match="same number of files"):
        significance_graph({"A": [0.1, 0.2, 0.3], "B": [0.1, 0.2]})
    with pytest.raises(ValueError, match="alpha"):
        significance_graph({"A": [0.1, 0.2]}, alpha=1.5)
    with pytest.raises(ValueError, match="empty"):
        significance_graph({})
    with pytest.raises(ValueError, match=r"errors\['B'\] holds a non-finite"):
        significance_graph({"A": [0.1, 0.2], "B": [0.1, np.nan]})


# --- evaluate ----------------------------------------------------------------------------


def test_evaluate_fits_each_candidate_once_and_scores_by_hand():
    CountingConstant.fit_calls = 0
    low, high = CountingConstant(0.25), CountingConstant(0.75)
    candidates = [("Const", 0.25, low), ("Const", 0.75, high), ("Echo", None, Echo())]
    scores = evaluate(candidates, TRAIN, TESTS, progress=False)

    assert CountingConstant.fit_calls == 2  # once per candidate, not once per file
    assert not hasattr(low, "fitted_")  # the caller's estimator is cloned, not fitted
    assert [(s.model, s.parameter, s.file) for s in scores] == [
        ("Const", 0.25, "a"),
        ("Const", 0.25, "b"),
        ("Const", 0.75, "a"),
        ("Const", 0.75, "b"),
        ("Echo", None, "a"),
        ("Echo", None, "b"),
    ]
    expected_mse = [
        (0.25**2 + 0.75**2) / 2,
        (0.75**2 + 0.75**2 + 0.25**2) / 3,
        (0.75**2 + 0.25**2) / 2,
        (0.25**2 + 0.25**2 + 0.75**2) / 3,
        (0.1234**2 + 0.4322**2) / 2,
        (0.1**2 + 0.8**2 + 0.3**2) / 3,
    ]
    # thresholds: 0.25 -> 0, 0.75 -> 1; Echo: a -> [0, 1], b -> [1, 0, 0]
    expected_binary = [1 / 2, 2 / 3, 1 / 2, 1 / 3, 0.0, 1 / 3]
    assert [s.mse for s in scores] == pytest.approx(expected_mse, abs=1e-15)
    assert [s.binary_error for s in scores] == pytest.approx(expected_binary, abs=1e-15)
    assert [s.label for s in scores[::2]] == ["Const_0.25", "Const_0.75", "Echo"]


def test_evaluate_rounds_predictions_before_scoring():
    (score_a, score_b) = evaluate([("Echo", None, Echo())], TRAIN, TESTS, False, rounding=1)
    # a: [0.1234, 0.5678] -> [0.1, 0.6]; b: [0.9, 0.2, 0.3] unchanged
    assert score_a.mse == pytest.approx((0.1**2 + 0.4**2) / 2, abs=1e-15)
    assert score_b.mse == pytest.approx((0.1**2 + 0.8**2 + 0.3**2) / 3, abs=1e-15)
    (rounded_to_0,) = evaluate([("Echo", None, Echo())], TRAIN, {"a": TESTS["a"]}, False, 0)
    assert rounded_to_0.mse == 0.0  # [0, 1] against truth [0, 1]


def test_evaluate_stores_numpy_parameters_as_python_numbers():
    candidates = [("Const", k, CountingConstant(0.5)) for k in np.arange(1, 3)]
    scores = evaluate(candidates, TRAIN, TESTS, progress=False)
    assert [type(s.parameter) for s in scores] == [int] * 4
    assert best_parameters(scores) == {"Const": 1}


def test_evaluate_reports_each_score_as_it_comes():
    seen = []
    scores = evaluate([("Echo", None, Echo())], TRAIN, TESTS, progress=False, on_score=seen.append)
    assert seen == scores
    assert len(seen) == 2


def test_iter_scores_checks_at_once_and_fits_lazily():
    CountingConstant.fit_calls = 0
    generator = iter_scores([("Const", 1, CountingConstant(0.5))], TRAIN, TESTS, progress=False)
    assert CountingConstant.fit_calls == 0
    first = next(generator)
    assert (first.file, CountingConstant.fit_calls) == ("a", 1)
    with pytest.raises(ValueError, match="tests must be a non-empty mapping"):
        iter_scores([("Const", 1, CountingConstant(0.5))], TRAIN, {})


def test_evaluate_shows_a_progress_bar(capsys):
    evaluate([("Echo", None, Echo())], TRAIN, TESTS, progress=True)
    assert "evaluate" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("candidates", "train", "tests", "rounding", "message"),
    [
        ([("E", None, Echo()), ("E", None, Echo())], TRAIN, TESTS, None, "E twice"),
        ([("E", None)], TRAIN, TESTS, None, r"\(model_name, parameter, estimator\)"),
        ([("", None, Echo())], TRAIN, TESTS, None, "model_name must be a non-empty str"),
        ([("E", [1], Echo())], TRAIN, TESTS, None, "int, float, str or None"),
        ([("B", None, Broken())], TRAIN, TESTS, None, "B on 'a'.*non-finite"),
        ([("E", None, Echo())], TRAIN[0], TESTS, None, "train must be an"),
        ([("E", None, Echo())], (TRAIN[0], [1.0]), TESTS, None, "train has 2 rows"),
        ([("E", None, Echo())], TRAIN, {"a": ([[0.1]], [np.nan])}, None, r"tests\['a'\] y"),
        ([("E", None, Echo())], TRAIN, TESTS, -1, "rounding"),
    ],
)
def test_evaluate_rejects_bad_input(candidates, train, tests, rounding, message):
    with pytest.raises(ValueError, match=message):
        evaluate(candidates, train, tests, progress=False, rounding=rounding)


# --- parameter choice --------------------------------------------------------------------


def test_best_parameters_by_lowest_sum_first_on_ties():
    assert best_parameters(SCORES) == {"FreMEn": 2, "Mean": None, "Hist": 4}
    assert best_parameters(SCORES, metric="binary_error") == {
        "FreMEn": 3,
        "Mean": None,
        "Hist": 4,
    }
    order_3_first = SCORES[4:6] + SCORES[2:4]
    assert best_parameters(order_3_first) == {"FreMEn": 3}


def test_best_parameters_rejects_incomparable_scores():
    with pytest.raises(ValueError, match="not comparable"):
        best_parameters([*SCORES, score("FreMEn", 4, "w0", 0.01)])
    with pytest.raises(ValueError, match="twice"):
        best_parameters([*SCORES, SCORES[0]])
    with pytest.raises(ValueError, match="empty"):
        best_parameters([])
    with pytest.raises(ValueError, match="metric"):
        best_parameters(SCORES, metric="rmse")


def test_per_file_errors_in_a_consistent_file_order():
    files, errors = per_file_errors(SCORES, "Hist", 4)
    assert files == ["w0", "w1"]
    np.testing.assert_array_equal(errors, [0.25, 0.35])
    files, errors = per_file_errors(SCORES, "FreMEn", 3, metric="binary_error")
    np.testing.assert_array_equal(errors, [0.1, 0.1])
    with pytest.raises(ValueError, match="no results for FreMEn_9"):
        per_file_errors(SCORES, "FreMEn", 9)


def test_best_model_errors_pairs_the_files():
    files, errors = best_model_errors(SCORES)
    assert files == ["w0", "w1"]
    assert list(errors) == ["FreMEn_2", "Mean", "Hist_4"]
    np.testing.assert_array_equal(errors["Hist_4"], [0.25, 0.35])
    with pytest.raises(ValueError, match="same files"):
        best_model_errors([*SCORES[:8], score("Other", None, "w0", 0.1)])


def test_candidate_label():
    assert candidate_label("FreMEn", 5) == "FreMEn_5"
    assert candidate_label("Mean", None) == "Mean"


# --- the door experiment -----------------------------------------------------------------


def test_door_protocol_reproduces_the_reference_table(greg_door):
    train_times, train_states, test_files = greg_door
    tests = {f"w{i}": pair for i, pair in enumerate(test_files)}
    candidates = [("Mean", None, Mean())]
    candidates += [("Hist", n, Hist(bins=n)) for n in (4, 12, 24)]
    candidates += [("FreMEn", k, FreMEn(order=k)) for k in range(1, 6)]
    scores = evaluate(candidates, (train_times, train_states), tests, progress=False)

    for (model, parameter), expected in DOOR_MSE.items():
        files, errors = per_file_errors(scores, model, parameter)
        assert files == [f"w{i}" for i in range(7)]
        np.testing.assert_allclose(errors, expected, atol=1e-5, err_msg=f"{model}_{parameter}")
    # on these 7 files the table's lowest sums are FreMEn_4 (0.47394) and Hist_24 (0.49827)
    assert best_parameters(scores) == {"Mean": None, "Hist": 24, "FreMEn": 4}

    _, fremen_5 = per_file_errors(scores, "FreMEn", 5)
    _, mean = per_file_errors(scores, "Mean", None)
    graph = significance_graph({"FreMEn_5": fremen_5, "Mean": mean})
    assert set(graph.edges) == {("FreMEn_5", "Mean")}
