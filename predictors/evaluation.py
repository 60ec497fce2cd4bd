"""The evaluation protocol of the warped-hypertime paper (Krajnik et al., RA-L 2019).

Every candidate (a model name, its parameter and an unfitted scikit-learn estimator) is fitted
once on the training set and scored on every test file by MSE and by the binary error. Each
model's parameter is the one with the lowest sum of MSE over the files; models are compared by
paired one-sided t-tests on their per-file errors, a graph with an arrow A -> B when A's
errors are significantly lower. Nothing here knows which model it scores: any object with
`fit(X, y)` returning itself and `predict(X)` will do. Everything here returns data; reading
and writing score files, figures and tables belong to the application
(`chronoenv.app.reproduce`).

Typical use::

    scores = evaluate(candidates, (X, y), tests)
    files, errors = best_model_errors(scores)
    graph = significance_graph(errors)
    print(ranked_models(graph), graph.edges(data="p_value"))
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import networkx as nx
import numpy as np
from scipy import stats
from sklearn.base import clone
from tqdm import tqdm

from predictors._validation import check_array_1d

Parameter = int | float | str | None
Candidate = tuple[str, Parameter, Any]
Metric = Literal["mse", "binary_error"]

METRICS = ("mse", "binary_error")

# Per-file differences within this fraction of the errors' magnitude are floating-point noise
# (e.g. Hist_1 against Mean): they count as equal rather than as a significant difference.
_NOISE = 1e-12


def mse(predicted, truth) -> float:
    """Mean of (predicted - truth)^2 over samples."""
    p, s = _check_pair(predicted, truth)
    return float(np.mean((p - s) ** 2))


def binary_error(predicted, truth) -> float:
    """Mean of ((predicted > 0.5) - truth)^2: the error of the thresholded prediction."""
    p, s = _check_pair(predicted, truth)
    return float(np.mean(((p > 0.5) - s) ** 2))


def candidate_label(model: str, parameter: Parameter) -> str:
    """The name of a model with its parameter as the paper writes it: "FreMEn_5", "Mean"."""
    return model if parameter is None else f"{model}_{parameter}"


@dataclass(frozen=True)
class Score:
    """The errors of one model with one parameter on one test file."""

    model: str
    parameter: Parameter
    file: str
    mse: float
    binary_error: float

    @property
    def label(self) -> str:
        return candidate_label(self.model, self.parameter)


def iter_scores(
    candidates: Iterable[Candidate],
    train: tuple[Any, Any],
    tests: Mapping[str, tuple[Any, Any]],
    progress: bool = True,
    rounding: int | None = None,
) -> Iterator[Score]:
    """Yield the Score of every candidate on every test file, candidate by candidate.

    Each estimator is cloned (`sklearn.base.clone`) and fitted once on `train` = (X, y), then
    predicts every file of `tests` (file name -> (X, y)), in the mapping's order. With
    `rounding`, predictions are rounded to that many decimals before scoring (the reference
    rounded to 3). The arguments are checked at once; the fitting happens as the caller
    iterates, so scores can be written while later candidates are still being fitted.
    """
    X_train, y_train = _check_xy_pair(train, "train")
    truths = _check_tests(tests)
    if rounding is not None and (not isinstance(rounding, int | np.integer) or rounding < 0):
        raise ValueError(f"rounding must be None or a non-negative integer, got {rounding!r}")
    return _scores(candidates, X_train, y_train, truths, progress, rounding)


def evaluate(
    candidates: Iterable[Candidate],
    train: tuple[Any, Any],
    tests: Mapping[str, tuple[Any, Any]],
    progress: bool = True,
    rounding: int | None = None,
    on_score: Callable[[Score], None] | None = None,
) -> list[Score]:
    """All Scores of `iter_scores`; `on_score` is called with each one as soon as it exists."""
    scores = []
    for score in iter_scores(candidates, train, tests, progress=progress, rounding=rounding):
        if on_score is not None:
            on_score(score)
        scores.append(score)
    return scores


def best_parameters(scores: Iterable[Score], metric: Metric = "mse") -> dict[str, Parameter]:
    """Per model, the parameter with the lowest sum of `metric` over files.

    Ties go to the parameter that comes first in `scores`. Every parameter of a model must
    have been scored on the same files (an interrupted run is an error, not a silent win).
    """
    table, _ = _index(scores)
    _check_metric(metric)
    best: dict[str, tuple[Parameter, float]] = {}
    for (model, parameter), by_file in table.items():
        total = math.fsum(getattr(score, metric) for score in by_file.values())
        if model not in best:
            best[model] = (parameter, total)
            continue
        first = table[(model, best[model][0])]
        if by_file.keys() != first.keys():
            raise ValueError(
                f"{candidate_label(model, parameter)} was scored on the files {sorted(by_file)} "
                f"but {candidate_label(model, best[model][0])} on {sorted(first)}: their sums "
                "are not comparable"
            )
        if total < best[model][1]:
            best[model] = (parameter, total)
    return {model: parameter for model, (parameter, _) in best.items()}


def per_file_errors(
    scores: Iterable[Score], model: str, parameter: Parameter, metric: Metric = "mse"
) -> tuple[list[str], np.ndarray]:
    """(files, errors) of one model and parameter; files in their order of first appearance."""
    table, files = _index(scores)
    _check_metric(metric)
    by_file = table.get((model, parameter))
    if by_file is None:
        raise ValueError(f"scores hold no results for {candidate_label(model, parameter)}")
    present = [file for file in files if file in by_file]
    return present, np.array([getattr(by_file[file], metric) for file in present])


def best_model_errors(
    scores: Iterable[Score],
    best: Mapping[str, Parameter] | None = None,
    metric: Metric = "mse",
) -> tuple[list[str], dict[str, np.ndarray]]:
    """(files, label -> per-file errors) of each model with its best parameter.

    `best` defaults to `best_parameters(scores)`. All models must share the same files, so
    the arrays pair up for `significance_graph`.
    """
    scores = list(scores)
    if best is None:
        best = best_parameters(scores)
    files: list[str] | None = None
    errors: dict[str, np.ndarray] = {}
    for model, parameter in best.items():
        these, values = per_file_errors(scores, model, parameter, metric)
        if files is not None and these != files:
            raise ValueError(
                f"{candidate_label(model, parameter)} was scored on the files {these} but the "
                f"other models on {files}; paired tests need the same files"
            )
        files = these
        errors[candidate_label(model, parameter)] = values
    if files is None:
        raise ValueError("best is empty: no model to report")
    return files, errors


def paired_t_test(errors_a, errors_b) -> tuple[float, float]:
    """(t statistic, p-value) of the one-sided paired test "A's errors are lower than B's".

    A one-sample t-test of the per-file differences a - b against the alternative mean < 0.
    scipy returns NaN when every difference is the same; instead (differences within 1e-12 of
    the errors' magnitude count as equal):
    - identical errors: (0.0, 1.0), not significant;
    - a constant non-zero difference: (-inf, 0.0) when a < b, (inf, 1.0) when a > b.
    """
    a = check_array_1d(errors_a, "errors_a")
    b = check_array_1d(errors_b, "errors_b")
    if a.shape != b.shape:
        raise ValueError(
            f"errors_a and errors_b must be paired, got {a.shape[0]} and {b.shape[0]} files"
        )
    if a.shape[0] < 2:
        raise ValueError(f"a paired t-test needs at least 2 files, got {a.shape[0]}")
    difference = a - b
    noise = _NOISE * max(np.abs(a).max(), np.abs(b).max())
    if np.abs(difference).max() <= noise:
        return 0.0, 1.0
    if np.ptp(difference) <= noise:
        return (-math.inf, 0.0) if difference.mean() < 0 else (math.inf, 1.0)
    result = stats.ttest_1samp(difference, 0.0, alternative="less")
    return float(result.statistic), float(result.pvalue)


ALPHA = 0.05  # the protocol's level of the one-sided paired t-tests


def significance_graph(errors: Mapping[str, Any], alpha: float = ALPHA) -> nx.DiGraph:
    """Models as nodes (attribute `sum`: their errors' sum), A -> B when A is significantly better.

    `errors` maps a model label to its per-file errors (all of the same length, files in the
    same order). An edge carries `p_value` and `statistic` of `paired_t_test(A, B)` and exists
    when p_value < alpha. No correction for multiple comparisons, as in the paper.
    """
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must lie in (0, 1), got {alpha!r}")
    if not errors:
        raise ValueError("errors is empty: no model to compare")
    arrays = {
        label: check_array_1d(values, f"errors[{label!r}]") for label, values in errors.items()
    }
    lengths = {label: values.shape[0] for label, values in arrays.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"errors must hold the same number of files per model, got {lengths}")
    graph = nx.DiGraph()
    for label, values in arrays.items():
        graph.add_node(label, sum=math.fsum(values))
    for a, errors_a in arrays.items():
        for b, errors_b in arrays.items():
            if a == b:
                continue
            statistic, p_value = paired_t_test(errors_a, errors_b)
            if p_value < alpha:
                graph.add_edge(a, b, p_value=p_value, statistic=statistic)
    return graph


def ranked_models(graph: nx.DiGraph) -> list[str]:
    """The models of a significance graph, lowest sum of errors first (no sum: last)."""
    return sorted(graph, key=lambda node: graph.nodes[node].get("sum", math.inf))


def _scores(
    candidates: Iterable[Candidate],
    X_train,
    y_train,
    truths: dict[str, tuple[Any, np.ndarray]],
    progress: bool,
    rounding: int | None,
) -> Iterator[Score]:
    seen: set[tuple[str, Parameter]] = set()
    bar = tqdm(candidates, desc="evaluate", unit="model", disable=not progress)
    for candidate in bar:
        model, parameter, estimator = _check_candidate(candidate)
        if (model, parameter) in seen:
            raise ValueError(f"candidates hold {candidate_label(model, parameter)} twice")
        seen.add((model, parameter))
        bar.set_postfix_str(candidate_label(model, parameter))
        fitted = clone(estimator).fit(X_train, y_train)
        for file, (X, truth) in truths.items():
            predicted = np.asarray(fitted.predict(X), dtype=np.float64)
            if rounding is not None:
                predicted = np.round(predicted, rounding)
            try:
                errors = mse(predicted, truth), binary_error(predicted, truth)
            except ValueError as err:
                raise ValueError(
                    f"the prediction of {candidate_label(model, parameter)} on {file!r}: {err}"
                ) from err
            yield Score(model, parameter, file, *errors)


def _check_pair(predicted, truth) -> tuple[np.ndarray, np.ndarray]:
    p = check_array_1d(predicted, "predicted")
    s = check_array_1d(truth, "truth")
    if p.shape != s.shape:
        raise ValueError(
            f"predicted and truth have different lengths: {p.shape[0]} and {s.shape[0]}"
        )
    return p, s


def _check_xy_pair(pair, name: str) -> tuple[Any, Any]:
    if not isinstance(pair, tuple | list) or len(pair) != 2:
        raise ValueError(f"{name} must be an (X, y) pair, got {type(pair).__name__}")
    X, y = pair
    if len(X) != len(y):
        raise ValueError(f"{name} has {len(X)} rows in X but {len(y)} values in y")
    return X, y


def _check_tests(tests: Mapping[str, tuple[Any, Any]]) -> dict[str, tuple[Any, np.ndarray]]:
    if not isinstance(tests, Mapping) or not tests:
        raise ValueError("tests must be a non-empty mapping: file name -> (X, y)")
    truths = {}
    for file, pair in tests.items():
        if not isinstance(file, str):
            raise ValueError(f"tests keys must be file names (str), got {file!r}")
        X, y = _check_xy_pair(pair, f"tests[{file!r}]")
        truths[file] = (X, check_array_1d(y, f"tests[{file!r}] y"))
    return truths


def _check_candidate(candidate) -> Candidate:
    if not isinstance(candidate, tuple | list) or len(candidate) != 3:
        raise ValueError(
            f"each candidate must be (model_name, parameter, estimator), got {candidate!r}"
        )
    model, parameter, estimator = candidate
    if isinstance(parameter, np.generic):  # np.arange(1, 6) grids: store plain Python numbers
        parameter = parameter.item()
    if not isinstance(model, str) or not model:
        raise ValueError(f"a candidate's model_name must be a non-empty str, got {model!r}")
    if not isinstance(parameter, int | float | str | type(None)) or isinstance(parameter, bool):
        raise ValueError(
            f"the parameter of {model} must be an int, float, str or None, got {parameter!r}"
        )
    return model, parameter, estimator


def _check_metric(metric: str) -> None:
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")


def _index(
    scores: Iterable[Score],
) -> tuple[dict[tuple[str, Parameter], dict[str, Score]], list[str]]:
    """(model, parameter) -> file -> Score, and the files in order of first appearance."""
    table: dict[tuple[str, Parameter], dict[str, Score]] = {}
    files: dict[str, None] = {}
    for score in scores:
        by_file = table.setdefault((score.model, score.parameter), {})
        if score.file in by_file:
            raise ValueError(f"scores hold {score.label} on {score.file!r} twice")
        by_file[score.file] = score
        files[score.file] = None
    if not table:
        raise ValueError("scores is empty")
    return table, list(files)
