"""scikit-learn's estimator checks on every estimator of predictors.ESTIMATORS.

Each check expected to fail is declared with its reason; every other check must pass.
"""

from __future__ import annotations

from fast_models import fast_models
from sklearn.utils.estimator_checks import parametrize_with_checks

from predictors import TemporalModel

# Time-only models declare the one_d_array tag, so sklearn's checks hand them a 1-D X of
# times; these checks then index a second axis of X or build 2-D input from it.
_INDEXES_2D_X = "the check indexes X[:, j], but a time-only model is checked on a 1-D X"
_TIME_ONLY_FAILURES = {
    name: _INDEXES_2D_X
    for name in (
        "check_dict_unchanged",
        "check_dont_overwrite_parameters",
        "check_dtype_object",
        "check_f_contiguous_array_estimator",
        "check_fit2d_1feature",
        "check_fit2d_1sample",
        "check_fit2d_predict1d",
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_n_features_in",
        "check_n_features_in_after_fitting",
        "check_regressors_no_decision_function",
    )
}
_TIME_ONLY_FAILURES["check_estimator_sparse_array"] = (
    "scipy cannot build the 1-D sparse array the check makes from a time-only model's X"
)
_PARTIAL_FIT_FAILURE = {"check_estimators_partial_fit_n_features": _INDEXES_2D_X}


def expected_failures(model: TemporalModel) -> dict[str, str]:
    """Check name -> why it fails for `model`, by design or for a limit of the check."""
    failures = {"check_fit1d": "a 1-D X is a vector of times by design; sklearn wants an error"}
    if not model.takes_positions:
        failures |= _TIME_ONLY_FAILURES
        if hasattr(model, "partial_fit"):
            failures |= _PARTIAL_FIT_FAILURE
    if "max_iter" in model.get_params():
        failures["check_non_transformer_estimators_n_iter"] = (
            "max_iter bounds each EM fit of the period search: there is no single n_iter_"
        )
    return failures


@parametrize_with_checks(fast_models(), expected_failed_checks=expected_failures)
def test_sklearn_compatible_estimator(estimator, check):
    check(estimator)
