"""Every model: the scikit-learn estimator contract, persistence and input checks."""

import numpy as np
import pytest
from fast_models import fast_models, model_id
from sklearn.base import clone

import predictors
from predictors import FreMEn, Hist, HyperTimeEM, Mean

MODELS = fast_models()
IDS = [model_id(m) for m in MODELS]


def door_like(n=3000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(1.45e9, 1.45e9 + 14 * 86400, n))
    p = 0.3 + 0.25 * np.cos(2 * np.pi * t / 86400)
    return t, (rng.random(n) < p).astype(float)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_clone_and_params(model):
    copy = clone(model)
    assert copy.get_params() == model.get_params()
    assert copy is not model
    params = model.get_params()
    assert all(not name.endswith("_") for name in params)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_fit_returns_self_and_predicts_probabilities(model):
    t, y = door_like()
    fitted = clone(model)
    assert fitted.fit(t, y) is fitted
    p = fitted.predict(t[:100])
    assert p.shape == (100,) and np.all((p >= 0) & (p <= 1))
    proba = fitted.predict_proba(t[:100])
    np.testing.assert_allclose(proba[:, 1], p)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_save_load_round_trip(model, tmp_path):
    t, y = door_like()
    fitted = clone(model).fit(t, y)
    path = fitted.save(tmp_path / "model.npz")
    loaded = predictors.load(path)
    assert type(loaded) is type(fitted)
    assert loaded.get_params() == fitted.get_params()
    query = np.linspace(1.45e9, 1.46e9, 200)
    np.testing.assert_array_equal(loaded.predict(query), fitted.predict(query))


def test_load_refuses_foreign_and_corrupt_files(tmp_path):
    missing = tmp_path / "missing.npz"
    with pytest.raises(FileNotFoundError, match=r"missing\.npz"):
        predictors.load(missing)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"this is not a zip file")
    with pytest.raises(predictors.ModelFileError, match=r"garbage\.npz.*not a zip file"):
        predictors.load(garbage)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, weights=np.ones(3))
    with pytest.raises(predictors.ModelFileError, match="no header"):
        predictors.load(foreign)
    t, y = door_like()
    path = Mean().fit(t, y).save(tmp_path / "mean.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:100])
    with pytest.raises(predictors.ModelFileError, match=r"truncated\.npz"):
        predictors.load(truncated)


BAD_INPUTS = [
    (np.array([0.0, np.nan, 2.0]), np.array([0.0, 1.0, 0.0]), "X holds a non-finite"),
    (np.array([0.0, np.inf, 2.0]), np.array([0.0, 1.0, 0.0]), "X holds a non-finite"),
    (np.array([0.0, 1.0, 2.0]), np.array([0.0, np.nan, 0.0]), "y holds a non-finite"),
    (np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0]), "different lengths"),
    (np.array([]), np.array([]), "X is empty"),
    (np.zeros((3, 1, 1)), np.zeros(3), "X must have shape"),
]


@pytest.mark.parametrize("model", MODELS, ids=IDS)
@pytest.mark.parametrize(("X", "y", "message"), BAD_INPUTS)
def test_bad_input_raises_a_clear_error(model, X, y, message):
    with pytest.raises(ValueError, match=message):
        clone(model).fit(X, y)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_position_columns_and_unsorted_times(model):
    t, y = door_like()
    order = np.random.default_rng(0).permutation(t.size)
    shuffled = clone(model).fit(t[order], y[order])
    straight = clone(model).fit(t, y)
    query = np.linspace(1.45e9, 1.46e9, 50)
    np.testing.assert_allclose(shuffled.predict(query), straight.predict(query), atol=1e-6)
    if isinstance(model, HyperTimeEM):  # spatial: the number of columns must match at predict
        fitted = clone(model).fit(np.column_stack([t, np.zeros_like(t)]), y)
        with pytest.raises(ValueError, match="position column"):
            fitted.predict(query)
    else:
        with pytest.raises(ValueError, match="position column"):
            clone(model).fit(np.column_stack([t, t]), y)


def test_non_positive_periods_and_bad_parameters():
    t, y = door_like(200)
    with pytest.raises(ValueError, match="periods must be positive"):
        FreMEn(periods=[86400.0, 0.0]).fit(t, y)
    with pytest.raises(ValueError, match="periods must be positive"):
        HyperTimeEM(periods=[-1.0]).fit(t, y)
    with pytest.raises(ValueError, match=r"'bins' parameter of Hist must be an int in the range"):
        Hist(bins=0).fit(t, y)
    with pytest.raises(ValueError, match="'n_components' parameter of HyperTimeEM"):
        HyperTimeEM(n_components=0).fit(t, y)
    with pytest.raises(ValueError, match="'value_type' parameter of Mean"):
        Mean(value_type="probability").fit(t, y)
    with pytest.raises(ValueError, match="value_type='binary'"):
        Mean(value_type="binary").fit(t, y * 2)
