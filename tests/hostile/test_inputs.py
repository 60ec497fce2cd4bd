"""Hostile input to every estimator: each case works correctly or raises a clear error."""

from __future__ import annotations

import datetime

import numpy as np
import pytest
from fast_models import fast_models, model_id
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import sparse
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import cross_val_score

from predictors import FreMEn, Hist, HyperTimeEM, HyperTimeKM, Mean, WeekHist

MODELS = fast_models()
IDS = [model_id(m) for m in MODELS]
START = 1456790400  # 2016-03-01 00:00 UTC


def half_open_days(n_days=7, step=600):
    """Times every `step` s; the state is 1 in the first half of each UTC day."""
    t = START + np.arange(0, n_days * 86400, step, dtype=np.int64)
    return t, ((t % 86400) < 43200).astype(float)


def test_datetime64_ns_times_are_unix_seconds_not_nanoseconds():
    t, y = half_open_days()
    model = Hist(bins=24).fit(t.astype("datetime64[s]").astype("datetime64[ns]"), y)
    train_mse = np.mean((model.predict(t) - y) ** 2)
    assert train_mse < 1e-5  # the clip at 0.001 / 0.999 leaves 1e-6; read as seconds: 0.25


@pytest.mark.parametrize("unit", ["D", "h", "m", "s", "ms", "us", "ns"])
def test_datetime64_of_every_unit_equals_unix_seconds(unit):
    t, y = half_open_days(step=86400)  # midnights: exact in every unit down to days
    as_dates = t.astype("datetime64[s]").astype(f"datetime64[{unit}]")
    from_dates = FreMEn(order=1).fit(as_dates, y)
    from_seconds = FreMEn(order=1).fit(t.astype(float), y)
    np.testing.assert_array_equal(from_dates.periods_, from_seconds.periods_)
    np.testing.assert_array_equal(from_dates.predict(as_dates), from_seconds.predict(t))


def test_missing_datetime_is_refused_with_its_index():
    t, y = half_open_days()
    times = t.astype("datetime64[s]")
    times[5] = np.datetime64("NaT")
    with pytest.raises(ValueError, match=r"missing time \(NaT\) at index 5"):
        Mean().fit(times, y)


@pytest.mark.parametrize(
    "stamp",
    [
        datetime.datetime(2016, 3, 1, 12),
        datetime.datetime(2016, 3, 1, 12, tzinfo=datetime.timezone(datetime.timedelta(hours=2))),
        datetime.date(2016, 3, 1),
    ],
    ids=["naive", "aware", "date"],
)
def test_python_datetimes_are_refused_not_guessed(stamp):
    X = np.array([stamp, stamp], dtype=object)
    with pytest.raises(TypeError, match="datetime objects"):
        Hist().fit(X, [0.0, 1.0])


def test_timedeltas_and_datetime_positions_are_refused():
    with pytest.raises(TypeError, match="timedelta64"):
        Mean().fit(np.array([1, 2], dtype="timedelta64[s]"), [0.0, 1.0])
    two_columns = np.array([["2016-03-01", "2016-03-02"]] * 2, dtype="datetime64[D]")
    with pytest.raises(TypeError, match="only the time can be a datetime"):
        HyperTimeEM().fit(two_columns, [0.0, 1.0])


def test_absurd_sizes_are_refused_before_allocating():
    t, y = half_open_days()
    with pytest.raises(ValueError, match=r"'bins' parameter of Hist .* range \[1, 86400\]"):
        Hist(bins=10**15).fit(t, y)
    with pytest.raises(ValueError, match=r"'n_candidates' .* range \[1, 1048576\]"):
        HyperTimeKM(n_candidates=10**12).fit(t, y)
    with pytest.raises(ValueError, match=r"'value_bins' .* range \[2, 65536\]"):
        HyperTimeKM(value_bins=10**12).fit(t, y + 0.5)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
@pytest.mark.parametrize(
    ("X", "y", "error", "message"),
    [
        (np.array([1.0, 2.0]) + 1j, [0.0, 1.0], ValueError, "Complex data not supported"),
        ([1.0, 2.0], np.array([0.0, 1.0]) + 1j, ValueError, "y holds complex numbers"),
        (sparse.csr_matrix(np.ones((2, 1))), [0.0, 1.0], TypeError, "Sparse data"),
        (["noon", "midnight"], [0.0, 1.0], ValueError, "X must hold numbers.*could not convert"),
        ([1.0, 2.0], ["open", "closed"], ValueError, "y must hold numbers"),
        ([1.0, 2.0], None, ValueError, "requires y to be passed"),
        ([1.0, 2.0], np.zeros((2, 2)), ValueError, r"y must be 1-D"),
        ([[1.0], [2.0, 3.0]], [0.0, 1.0], ValueError, "X is not a rectangular array"),
        ([1.0, 2.0**60], [0.0, 1.0], ValueError, r"within \+-2\*\*53 s"),
        ([1.0, 2.0], [0.0, 1e200], ValueError, r"y holds 1e\+200"),
        ([1.0, -np.inf], [0.0, 1.0], ValueError, r"X holds a non-finite value \(-inf\)"),
    ],
    ids=[
        "complex-X",
        "complex-y",
        "sparse-X",
        "text-X",
        "text-y",
        "no-y",
        "2d-y",
        "ragged-X",
        "far-time",
        "huge-y",
        "minus-inf",
    ],
)
def test_hostile_training_sets_raise_errors_that_name_the_argument(model, X, y, error, message):
    with pytest.raises(error, match=message):
        clone(model).fit(X, y)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_predict_checks_the_fitted_columns_and_fitting(model):
    t, y = half_open_days(3)
    with pytest.raises(NotFittedError):
        clone(model).predict(t)
    fitted = clone(model).fit(t, y)
    with pytest.raises(ValueError, match=r"X has 3 features, but .* is expecting 1 features"):
        fitted.predict(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="X holds a non-finite value"):
        fitted.predict([np.nan])


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_probabilities_exist_only_for_binary_fits(model):
    t, y = half_open_days(3)
    assert not hasattr(clone(model), "predict_proba")  # unfitted: not known yet
    continuous = clone(model).fit(t, y * 3.0 + np.sin(t / 5000.0))
    assert not hasattr(continuous, "predict_proba")
    assert not hasattr(continuous, "decision_function")
    binary = clone(model).fit(t, y)
    proba = binary.predict_proba(t[:50])
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    np.testing.assert_array_equal(binary.decision_function(t[:50]), proba[:, 1])


HISTOGRAMS_AND_FREMEN = [m for m in MODELS if isinstance(m, Mean | Hist | WeekHist | FreMEn)]


@pytest.mark.parametrize("model", HISTOGRAMS_AND_FREMEN, ids=model_id)
def test_roc_auc_scoring_gives_a_number_for_binary_states(model):
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(START, START + 14 * 86400, 3000))
    y = (rng.random(t.size) < 0.3 + 0.25 * np.cos(2 * np.pi * t / 86400)).astype(float)
    scores = cross_val_score(clone(model), t, y, scoring="roc_auc", cv=3, error_score="raise")
    assert np.all(np.isfinite(scores))
    if not isinstance(model, Mean):  # the mean ranks every sample alike: 0.5
        assert scores.min() > 0.6


def test_parameters_changed_after_fitting_do_not_corrupt_the_model():
    t, y = half_open_days(3)
    model = Hist(bins=24).fit(t, y)
    before = model.predict(t)
    model.set_params(bins=12)
    np.testing.assert_array_equal(model.predict(t), before)  # the fitted 24 bins
    with pytest.raises(ValueError, match="bins is 12 but the model was fitted with 24"):
        model.partial_fit(t, y)
    assert model.fit(t, y).bin_means_.shape == (12,)


def test_partial_fit_keeps_the_value_type_of_the_first_call():
    t, y = half_open_days(3)
    for model in (Mean(), Hist(), FreMEn()):
        model.partial_fit(t, y)
        with pytest.raises(ValueError, match="value_type='binary' but y holds"):
            model.partial_fit(t, 3.0 * y)


# -- the cases inside the hypertime models


def test_hyt_em_with_positions_and_a_rare_class_fits_or_raises_a_clear_error():
    rng = np.random.default_rng(3)
    X = np.column_stack([START + rng.uniform(0, 7 * 86400, 40), rng.uniform(0, 5, (40, 2))])
    y = np.zeros(40)
    y[:2] = 1.0
    try:
        model = HyperTimeEM(n_components=2, max_periods=2).fit(X, y)
    except ValueError as err:
        assert "y" in str(err)
        return
    assert np.all(np.isfinite(model.predict(X)))


def test_hyt_em_at_huge_values_fits_finite_or_refuses():
    rng = np.random.default_rng(0)
    t = START + rng.uniform(0, 7 * 86400, 300)
    X = np.column_stack([t, rng.uniform(0, 10, 300)])
    y = (rng.random(300) < 0.5 + 0.4 * np.cos(2 * np.pi * t / 86400)).astype(float)
    assert np.all(np.isfinite(HyperTimeEM(max_periods=2).fit(X, 1e140 * y).predict(X)))
    with pytest.raises(ValueError, match=r"y holds 1e\+300; values must lie within"):
        HyperTimeEM(max_periods=2).fit(X, 1e300 * y)


def test_hyt_km_continuous_predictions_follow_the_units_of_y():
    rng = np.random.default_rng(0)
    t = START + np.arange(0, 14 * 86400, 600.0)
    y = np.sin(2 * np.pi * t / 86400) + 0.1 * rng.standard_normal(t.size)
    metres = HyperTimeKM(max_periods=1, random_state=0).fit(t, y).predict(t)
    millimetres = HyperTimeKM(max_periods=1, random_state=0).fit(t, 1e3 * y).predict(t)
    np.testing.assert_allclose(millimetres / 1e3, metres, rtol=1e-6, atol=1e-9)


def test_hyt_em_predict_grid_refuses_positions_of_another_width():
    rng = np.random.default_rng(0)
    X = np.column_stack([START + rng.uniform(0, 7 * 86400, 200), rng.uniform(0, 5, (200, 2))])
    y = rng.poisson(2.0, 200).astype(float)
    model = HyperTimeEM(max_periods=1, value_type="count").fit(X, y)
    with pytest.raises(ValueError, match="positions"):
        model.predict_grid(X[:3, 0], np.zeros((2, 3)))


# -- property-based sweep: random training sets, then predictions at random times


def training_sets(spatial: bool):
    """(X, y): a few samples at odd times (duplicates, one sample, decades apart), with
    binary, count or continuous values, sometimes constant; positions for spatial models."""
    times = st.one_of(
        st.floats(-1e10, 1e10, allow_nan=False),
        st.integers(START, START + 3 * 86400).map(float),
        st.sampled_from([0.0, 1e-300, 2.0**53, -(2.0**53)]),
    )
    values = st.one_of(
        st.sampled_from([0.0, 1.0]),
        st.integers(0, 20).map(float),
        st.floats(-1e150, 1e150, allow_nan=False, allow_infinity=False),
    )
    columns = st.integers(0, 2) if spatial else st.just(0)

    @st.composite
    def training_set(draw):
        n = draw(st.integers(1, 40))
        d = draw(columns)
        t = draw(st.lists(times, min_size=n, max_size=n))
        kind = draw(st.sampled_from(["binary", "count", "any"]))
        if kind == "binary":
            y = draw(st.lists(st.sampled_from([0.0, 1.0]), min_size=n, max_size=n))
        elif kind == "count":
            y = draw(st.lists(st.integers(0, 20).map(float), min_size=n, max_size=n))
        else:
            y = draw(st.lists(values, min_size=n, max_size=n))
        positions = draw(
            st.lists(
                st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=d, max_size=d),
                min_size=n,
                max_size=n,
            )
        )
        X = np.column_stack([t, np.array(positions).reshape(n, d)]) if d else np.array(t)
        return X, np.array(y)

    return training_set()


def _sweep(model, X, y, query_times):
    try:
        fitted = clone(model).fit(X, y)
    except (ValueError, TypeError) as err:
        assert str(err)  # a message that says what is wrong
        return
    query = np.zeros((len(query_times), fitted.n_features_in_))
    query[:, 0] = query_times
    p = fitted.predict(query)
    assert p.shape == (len(query_times),)
    assert np.all(np.isfinite(p)), p
    if hasattr(fitted, "predict_proba"):
        proba = fitted.predict_proba(query)
        assert np.all((proba >= 0) & (proba <= 1)), proba
    if hasattr(fitted, "predict_distribution"):
        binary = fitted.value_type_ == "binary"
        grid = np.array([0.0, 1.0]) if binary else np.linspace(y.min(), y.max() + 1.0, 7)
        distribution = fitted.predict_distribution(query, grid)
        assert np.all(np.isfinite(distribution)), distribution
        np.testing.assert_allclose(distribution.sum(axis=1), 1.0)


QUERY_TIMES = st.lists(st.floats(-1e10, 1e10, allow_nan=False), min_size=1, max_size=5)
SWEEP = settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# Found by this sweep inside the HyT-EM / HyT-KM bodies (their fixes belong to those models).


@pytest.mark.parametrize("model", MODELS, ids=IDS)
@pytest.mark.slow
def test_random_training_sets_fit_or_raise_and_never_predict_nan(model):
    @SWEEP
    @given(data=training_sets(model.takes_positions), query_times=QUERY_TIMES)
    def sweep(data, query_times):
        _sweep(model, *data, query_times)

    sweep()
