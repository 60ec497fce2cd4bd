"""HyT-EM: the paper's argument for hypertime, continuous values and robustness."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from predictors import FreMEn, HyperTimeEM, Mean

MONDAY = 1451865600.0  # 2016-01-04 00:00 UTC


def weekday_door(weeks, start=MONDAY):
    """Open 09:00-09:10 every weekday, closed otherwise, sampled every minute."""
    t = start + np.arange(0, weeks * 604800, 60.0)
    seconds, day = (t - MONDAY) % 86400, ((t - MONDAY) // 86400) % 7
    return t, ((seconds >= 9 * 3600) & (seconds < 9 * 3600 + 600) & (day < 5)).astype(float)


def test_short_daily_event_beats_fremen():
    t, y = weekday_door(3)
    tq, yq = weekday_door(1, start=MONDAY + 3 * 604800)
    hyt = HyperTimeEM(n_components=2).fit(t, y)
    fremen = FreMEn(order=5).fit(t, y)
    mse_hyt = np.mean((hyt.predict(tq) - yq) ** 2)
    mse_fremen = np.mean((fremen.predict(tq) - yq) ** 2)
    assert 86400 in hyt.periods_
    assert mse_hyt < 0.6 * mse_fremen
    assert np.all((hyt.predict(tq) >= 0) & (hyt.predict(tq) <= 1))


def test_training_error_decreases_over_the_kept_periods():
    t, y = weekday_door(2)
    model = HyperTimeEM(n_components=2, max_periods=3).fit(t, y)
    assert len(model.training_errors_) == len(model.periods_) + 1
    assert np.all(np.diff(model.training_errors_) < 0)
    assert len(model.periods_) <= 3


def test_gamma_calibrates_the_training_mean():
    t, y = weekday_door(2)
    model = HyperTimeEM(n_components=1, max_periods=1).fit(t, y)
    assert model.predict(t).mean() == pytest.approx(y.mean(), rel=1e-3)


def daily_speed(n_samples):
    """A speed of 0.4 +- 0.15 over the day, with noise, at random times of 3 weeks."""
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(MONDAY, MONDAY + 21 * 86400, n_samples))
    return t, 0.4 + 0.15 * np.cos(2 * np.pi * t / 86400) + 0.02 * rng.normal(size=t.size)


def test_continuous_speed_with_a_daily_rhythm():
    t, speed = daily_speed(2000)
    model = HyperTimeEM(n_components=3, max_periods=2).fit(t, speed)
    assert model.value_type_ == "continuous" and model.periods_[0] == 86400
    tq = np.linspace(MONDAY + 21 * 86400, MONDAY + 28 * 86400, 400)
    truth = 0.4 + 0.15 * np.cos(2 * np.pi * tq / 86400)
    assert np.mean((model.predict(tq) - truth) ** 2) < 0.1 * np.var(truth)
    grid = np.linspace(0.0, 0.8, 81)
    distribution = model.predict_distribution(tq, grid)
    np.testing.assert_allclose(distribution.sum(axis=1), 1.0)
    # The grid mean follows the rhythm as the closed-form mean does.
    grid_mean = distribution @ grid
    assert np.corrcoef(grid_mean, truth)[0, 1] > 0.95


@pytest.mark.parametrize("max_periods", [0, 2])
def test_continuous_distribution_is_the_normalised_mixture_density(max_periods):
    t, speed = daily_speed(500)
    model = HyperTimeEM(n_components=3, max_periods=max_periods).fit(t, speed)
    assert model.periods_.size == max_periods
    tq = MONDAY + 21 * 86400 + np.array([0.0, 3 * 3600, 11.5 * 3600, 20 * 3600])
    grid = np.linspace(0.1, 0.7, 13)
    # One density of the mixture over (z, cos, sin, ...) per (time, value), by scipy.
    weights, means, covariances = (
        model.mixture_weights_[0],
        model.mixture_means_[0],
        model.mixture_covariances_[0],
    )
    expected = np.empty((tq.size, grid.size))
    for i, time in enumerate(tq):
        phases = [2 * np.pi * (time % period) / period for period in model.periods_]
        hypertime = [f(phase) for phase in phases for f in (np.cos, np.sin)]
        for j, value in enumerate(grid):
            x = [(value - model.value_mean_) / model.value_std_, *hypertime]
            expected[i, j] = sum(
                w * multivariate_normal(m, c).pdf(x)
                for w, m, c in zip(weights, means, covariances, strict=True)
            )
    expected /= expected.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(model.predict_distribution(tq, grid), expected, rtol=1e-9)


def test_binary_distribution_is_the_probability():
    t, y = weekday_door(1)
    model = HyperTimeEM(n_components=1, max_periods=1).fit(t, y)
    np.testing.assert_allclose(
        model.predict_distribution(t[:50], [0, 1])[:, 1], model.predict(t[:50])
    )
    with pytest.raises(ValueError, match="grid must be"):
        model.predict_distribution(t[:5], [0, 0.5, 1])


@pytest.mark.parametrize("n_samples", [5, 12, 40])
def test_many_periods_few_samples_stay_finite(n_samples):
    rng = np.random.default_rng(n_samples)
    t = np.sort(rng.uniform(MONDAY, MONDAY + 14 * 86400, n_samples))
    y = (rng.random(n_samples) < 0.5).astype(float)
    y[:2] = [0, 1]
    for value in (y, rng.normal(size=n_samples)):
        model = HyperTimeEM(n_components=3, max_periods=5).fit(t, value)
        p = model.predict(np.linspace(MONDAY, MONDAY + 28 * 86400, 500))
        assert np.isfinite(p).all()
        assert np.isfinite(model.mixture_covariances_).all()
        assert np.all(np.linalg.eigvalsh(model.mixture_covariances_) > 0)


def test_a_class_with_too_few_samples_gives_the_mean():
    t = MONDAY + np.arange(100) * 600.0
    y = np.zeros(100)
    y[[10, 50]] = 1.0
    model = HyperTimeEM(n_components=2).fit(t, y)
    assert model.periods_.size == 0
    assert model.predict([t[3]])[0] == pytest.approx(Mean().fit(t, y).mean_)


def test_single_class_is_a_constant():
    t = MONDAY + np.arange(50) * 600.0
    assert np.all(HyperTimeEM().fit(t, np.zeros(50)).predict(t) == 0.0)
    assert np.all(HyperTimeEM().fit(t, np.ones(50)).predict(t) == 1.0)


@pytest.mark.slow
def test_door_beats_fremen_5(greg_door):
    times, states, tests = greg_door
    model = HyperTimeEM(n_components=3).fit(times, states)
    fremen = FreMEn(order=5).fit(times, states)
    hyt = [np.mean((model.predict(t) - s) ** 2) for t, s in tests]
    baseline = [np.mean((fremen.predict(t) - s) ** 2) for t, s in tests]
    assert sum(hyt) < sum(baseline)


def hotspot_counts(days, seed, start=MONDAY):
    """People per 1 m cell of a 10 m x 10 m area per 10 minutes: a crowd at (2, 2) in the
    morning and at (8, 8) in the afternoon."""
    rng = np.random.default_rng(seed)
    t = start + np.arange(0, days * 86400, 600.0)
    cx, cy = np.meshgrid(np.arange(10) + 0.5, np.arange(10) + 0.5)
    cells = np.column_stack([cx.ravel(), cy.ravel()])
    hour = ((t - MONDAY) % 86400) / 3600
    morning = np.exp(-((hour - 9) ** 2) / 2)[:, None]
    afternoon = np.exp(-((hour - 15) ** 2) / 2)[:, None]
    near = lambda x, y: np.exp(-((cells[:, 0] - x) ** 2 + (cells[:, 1] - y) ** 2))[None]  # noqa: E731
    rate = 3 * (morning * near(2, 2) + afternoon * near(8, 8))
    X = np.column_stack([np.repeat(t, len(cells)), np.tile(cells, (len(t), 1))])
    return X, rng.poisson(rate).ravel().astype(float), rate.ravel()


def test_intensity_model_of_people_counts_at_positions():
    X, counts, _ = hotspot_counts(3, seed=0)
    Xq, _, rate = hotspot_counts(1, seed=1, start=MONDAY + 3 * 86400)
    model = HyperTimeEM(n_components=2, value_type="count", max_periods=2).fit(X, counts)
    assert model.kind_ == "intensity" and model.periods_[0] == 86400
    predicted = model.predict(Xq)
    assert predicted.sum() == pytest.approx(rate.sum(), rel=0.15)
    static = np.full_like(rate, counts.mean())
    assert np.mean((predicted - rate) ** 2) < 0.3 * np.mean((static - rate) ** 2)
    # Predicted totals over the training grid equal the observed ones (gamma).
    assert model.predict(X).sum() == pytest.approx(counts.sum(), rel=1e-9)
    distribution = model.predict_distribution(Xq[:20], np.arange(10))
    np.testing.assert_allclose(distribution.sum(axis=1), 1.0)


def test_initial_periods_are_kept():
    X, counts, _ = hotspot_counts(2, seed=2)
    model = HyperTimeEM(
        n_components=2, value_type="count", max_periods=2, initial_periods=[86400, 604800]
    ).fit(X, counts)
    assert model.periods_[:2].tolist() == [86400, 604800]


@pytest.mark.parametrize("value_type", ["count", "binary"])
def test_predict_grid_equals_predict_on_the_stacked_pairs(value_type):
    X, counts, _ = hotspot_counts(2, seed=3)
    y = counts if value_type == "count" else (counts > 0).astype(float)
    model = HyperTimeEM(n_components=3, value_type=value_type, max_periods=2).fit(X, y)
    times = MONDAY + np.array([3600.0, 9.5 * 3600, 15 * 3600, 2.5 * 86400])
    cells = np.array([[2.0, 2.0], [8.0, 8.0], [5.0, 1.0]])
    stacked = np.column_stack([np.repeat(times, 3), np.tile(cells, (4, 1))])
    np.testing.assert_allclose(
        model.predict_grid(times, cells), model.predict(stacked).reshape(4, 3), rtol=1e-9
    )


# --- the held-out stopping rule ----------------------------------------------------------


def test_validation_selection_keeps_no_period_on_pure_noise():
    t = MONDAY + np.arange(0, 4 * 86400, 900.0)
    y = (np.random.default_rng(3).random(t.size) < 0.3).astype(float)
    trained = HyperTimeEM(n_components=5, max_periods=3).fit(t, y)
    held_out = HyperTimeEM(n_components=5, max_periods=3, selection="validation").fit(t, y)
    assert trained.periods_.size == 3  # the training error keeps fitting the noise
    assert held_out.periods_.size == 0
    np.testing.assert_allclose(held_out.predict(t[:5]), y.mean())


def test_validation_selection_keeps_a_strong_daily_period():
    t = MONDAY + np.arange(0, 14 * 86400, 600.0)
    noise = np.random.default_rng(4).random(t.size) < 0.05
    daytime = ((t - MONDAY) % 86400 >= 8 * 3600) & ((t - MONDAY) % 86400 < 18 * 3600)
    y = (daytime ^ noise).astype(float)
    model = HyperTimeEM(n_components=2, max_periods=3, selection="validation").fit(t, y)
    assert model.periods_[0] == 86400
    errors = model.selection_errors_
    assert np.argmin(errors) == len(model.periods_)
    assert errors[1] < 0.5 * errors[0]  # the daily period halves the held-out error at least
    assert model.training_errors_.shape == (1,)
