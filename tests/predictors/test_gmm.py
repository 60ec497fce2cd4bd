"""The weighted EM of the hypertime models against naive per-component formulas."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from predictors._gmm import Mixture, _kmeans_responsibilities, _Moments, fit_mixture
from predictors.hyt_em import _distinct


def random_mixture(rng, k, d):
    factors = rng.normal(size=(k, d, d))
    covariances = factors @ factors.transpose(0, 2, 1) + 0.1 * np.eye(d)
    weights = rng.random(k) + 0.1
    return Mixture(weights / weights.sum(), rng.normal(size=(k, d)), covariances)


@pytest.mark.parametrize("d", [1, 2, 5])
def test_e_step_is_the_normalised_weighted_densities(d):
    rng = np.random.default_rng(d)
    X, w = rng.uniform(-1, 1, size=(40, d)), rng.random(40)
    w /= w.sum()
    mixture = random_mixture(rng, 3, d)
    joint = np.array(
        [
            mixture.weights[c]
            * multivariate_normal(mixture.means[c], mixture.covariances[c]).pdf(X)
            for c in range(3)
        ]
    ).reshape(3, -1)
    log_likelihood, resp = _Moments.of(X, w).e_step(mixture)
    np.testing.assert_allclose(resp, joint / joint.sum(axis=0), rtol=1e-9)
    assert log_likelihood == pytest.approx(w @ np.log(joint.sum(axis=0)), rel=1e-10)


def test_m_step_is_the_weighted_mean_and_covariance_of_each_component():
    rng = np.random.default_rng(0)
    X, w = rng.uniform(-1, 1, size=(50, 4)), rng.random(50)
    w /= w.sum()
    resp = rng.random((3, 50))
    resp /= resp.sum(axis=0)
    mixture = _Moments.of(X, w).m_step(resp, reg_covar=1e-6)
    for c in range(3):
        weight = resp[c] * w
        mean = weight @ X / weight.sum()
        covariance = np.cov(X.T, aweights=weight, bias=True) + 1e-6 * np.eye(4)
        np.testing.assert_allclose(mixture.means[c], mean, rtol=1e-10)
        np.testing.assert_allclose(mixture.covariances[c], covariance, atol=1e-13)
    np.testing.assert_allclose(mixture.weights, (resp * w).sum(axis=1) / w.sum())


def test_an_empty_component_is_reseeded_finite():
    rng = np.random.default_rng(1)
    X, w = rng.uniform(-1, 1, size=(20, 2)), np.full(20, 1 / 20)
    resp = np.zeros((2, 20))
    resp[0] = 1.0
    mixture = _Moments.of(X, w).m_step(resp, reg_covar=1e-6)
    assert mixture.weights[1] > 0
    assert np.all(np.isfinite(mixture.covariances))
    np.linalg.cholesky(mixture.covariances)


def test_weights_stand_for_repeated_points():
    rng = np.random.default_rng(2)
    points = rng.uniform(-1, 1, size=(30, 3))
    counts = rng.integers(1, 5, size=30)
    repeated = np.repeat(points, counts, axis=0)
    weighted = fit_mixture(points, counts.astype(float), 2, np.random.default_rng(0), 100, tol=0.0)
    resp = _kmeans_responsibilities(points, counts / counts.sum(), 2, np.random.default_rng(0))
    # The same start and 100 EM steps on the repeated points give the same mixture.
    moments = _Moments.of(repeated, np.full(repeated.shape[0], 1 / repeated.shape[0]))
    mixture = moments.m_step(np.repeat(resp, counts, axis=1), 1e-6)
    for _ in range(100):
        _, r = moments.e_step(mixture)
        mixture = moments.m_step(r, 1e-6)
    np.testing.assert_allclose(mixture.means, weighted.means, atol=1e-10)
    np.testing.assert_allclose(mixture.covariances, weighted.covariances, atol=1e-10)
    np.testing.assert_allclose(mixture.weights, weighted.weights, atol=1e-10)


def test_kmeans_start_finds_two_separated_groups():
    rng = np.random.default_rng(3)
    X = np.vstack([rng.normal(-5, 0.1, size=(10, 2)), rng.normal(5, 0.1, size=(10, 2))])
    resp = _kmeans_responsibilities(X, np.full(20, 0.05), 2, rng)
    labels = resp.argmax(axis=0)
    assert resp.shape == (2, 20)
    assert len(set(labels[:10])) == len(set(labels[10:])) == 1
    assert labels[0] != labels[10]


def test_distinct_rows_match_numpy_unique():
    rng = np.random.default_rng(4)
    rows = rng.integers(0, 3, size=(200, 3)) / 7.0
    rows[::5] += 1e-14  # below the rounding: the same point
    unique, inverse = _distinct(rows)
    expected, expected_inverse = np.unique(rows.round(12), axis=0, return_inverse=True)
    np.testing.assert_array_equal(unique, expected)
    np.testing.assert_array_equal(inverse, expected_inverse.reshape(-1))
    np.testing.assert_array_equal(unique[inverse], rows.round(12))


def test_a_far_origin_moves_the_fit_and_nothing_else():
    rng = np.random.default_rng(5)
    X = np.vstack([rng.normal(-1, 0.05, size=(40, 2)), rng.normal(1, 0.05, size=(40, 2))])
    w = rng.random(80)
    near = fit_mixture(X, w, 2, np.random.default_rng(0))
    far = fit_mixture(X + 1e6, w, 2, np.random.default_rng(0))
    np.testing.assert_allclose(far.means - 1e6, near.means, atol=1e-9)
    np.testing.assert_allclose(far.covariances, near.covariances, rtol=1e-6)
    np.testing.assert_allclose(far.weights, near.weights, atol=1e-12)
