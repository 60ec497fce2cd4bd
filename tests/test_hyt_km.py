"""HyT-KM: the binned residual spectrum, the hypertime distance and weights, the search,
robustness on degenerate data, persistence, and the recorded door."""

import numpy as np
import pytest
from sklearn.base import clone

from predictors import FreMEn, Mean, load
from predictors._hypertime_clusters import angular_difference, fit_clusters, reference_weights
from predictors.hyt_km import HyperTimeKM, TimeBins, residual_spectrum
from predictors.spectrum import frequency_grid_periods

MONDAY = 1451865600.0  # 2016-01-04 00:00 UTC
DAY, WEEK = 86400.0, 604800.0
HYT_KM_CANDIDATES = frequency_grid_periods(2419200.0, 168)


def weekday_door(weeks, start=MONDAY, noise=0.0, seed=0):
    """Open 09:00-09:10 every weekday, closed otherwise, sampled every minute; a fraction
    `noise` of the states flipped at random."""
    t = start + np.arange(0, weeks * WEEK, 60.0)
    seconds, day = (t - MONDAY) % DAY, ((t - MONDAY) // DAY) % 7
    y = ((seconds >= 9 * 3600) & (seconds < 9 * 3600 + 600) & (day < 5)).astype(float)
    flipped = np.random.default_rng(seed).random(t.size) < noise
    return t, np.where(flipped, 1.0 - y, y)


def mse(model, t, y):
    return float(np.mean((model.predict(t) - y) ** 2))


# The binned residual spectrum


def test_time_bins_by_hand():
    # Centres at t0 + b * 60 with t0 = 1000: 1059 rounds to the bin of 1060, 1200 to 1180.
    bins = TimeBins.from_times([1000.0, 1059.0, 1061.0, 1200.0], 60.0)
    np.testing.assert_array_equal(bins.centres, [1000.0, 1060.0, 1180.0])
    np.testing.assert_array_equal(bins.index, [0, 1, 1, 2])
    assert bins.n_bins == 4
    np.testing.assert_array_equal(bins.sums(np.array([1.0, 2.0, 3.0, 4.0])), [1.0, 5.0, 4.0])


def test_residual_spectrum_against_the_formula():
    rng = np.random.default_rng(3)
    t = MONDAY + np.sort(rng.choice(20000, 300, replace=False)) * 60.0
    residual = rng.normal(size=t.size)
    bins = TimeBins.from_times(t, 120.0)
    spectrum = residual_spectrum(bins, residual, HYT_KM_CANDIDATES)
    # The definition, written out: S_b per bin centre, G = mean_b S_b exp(-2 pi j t_b / T).
    number = np.floor((t - t.min()) / 120.0 + 0.5)
    centres = np.unique(number)
    s = np.array([residual[number == c].sum() for c in centres])
    t_b = t.min() + centres * 120.0
    expected = np.array(
        [np.mean(s * np.exp(-2j * np.pi * np.fmod(t_b, T) / T)) for T in HYT_KM_CANDIDATES]
    )
    np.testing.assert_allclose(spectrum.coefficients, expected, rtol=0, atol=1e-12)


def test_first_spectrum_check_values_on_the_door(greg_door):
    t, y, _ = greg_door
    bins = TimeBins.from_times(t, 60.0)
    assert bins.n_bins == 100800
    assert bins.centres.size == 96480
    assert y.sum() == 11398
    # The first model (no periods) predicts the mean in every bin.
    spectrum = residual_spectrum(bins, y - y.mean(), HYT_KM_CANDIDATES)
    strongest = spectrum.strongest(3)
    np.testing.assert_array_equal(spectrum.periods[strongest], [86400.0, 604800.0, 21600.0])
    # The check values are truncated; 0.04035 is 3e-5 below the FreMEn check value 0.04038
    # of the same quantity (one sample per bin), hence the tolerance.
    np.testing.assert_allclose(
        spectrum.amplitudes[strongest], [0.08865, 0.0448, 0.04035], rtol=0, atol=1e-4
    )
    # Independent of the transform: the daily coefficient by the plain sum.
    daily = np.mean((y - y.mean()) * np.exp(-2j * np.pi * np.fmod(t, DAY) / DAY))
    assert abs(daily) == pytest.approx(spectrum.amplitudes[strongest[0]], rel=1e-9)


# Distance, weights, clusters


def test_angular_difference_by_hand():
    degrees = np.pi / 180
    a = np.array([350.0, 10.0, 90.0, 180.0, 725.0]) * degrees
    b = np.array([10.0, 350.0, 0.0, 0.0, 0.0]) * degrees
    np.testing.assert_allclose(
        angular_difference(a, b) / degrees, [-20.0, 20.0, 90.0, 180.0, 5.0], atol=1e-9
    )
    # Its magnitude is the paper's arc r * arccos(<u, v> / r^2) on the unit circle.
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-20, 20, 500), rng.uniform(-20, 20, 500)
    arc = np.arccos(np.clip(np.cos(a) * np.cos(b) + np.sin(a) * np.sin(b), -1, 1))
    np.testing.assert_allclose(np.abs(angular_difference(a, b)), arc, atol=1e-7)


def test_reference_weight_formula():
    d = np.array([0.0, 0.25, 1.0, 2.0, 4.0, 100.0])
    np.testing.assert_allclose(reference_weights(d), [1, 1, 1, 0.25, 0.0625, 1e-4])


def test_covariances_come_from_each_clusters_own_members():
    rng = np.random.default_rng(1)
    tight = rng.normal(0.0, 0.05, 400)
    wide = np.pi + rng.normal(0.0, 0.3, 400)
    points = np.concatenate([tight, wide])[:, None]
    clusters = fit_clusters(points, 2, 0, np.array([1e-12]), rng, em_iterations=0)
    order = np.argsort(np.cos(clusters.centres[:, 0]))[::-1]  # the cluster at 0 first
    variances = clusters.covariances[order, 0, 0]
    # Second moments about each group's own circular mean, computed here directly.
    own = [
        np.mean(np.angle(np.exp(1j * (g - np.angle(np.exp(1j * g).sum())))) ** 2)
        for g in (tight, wide)
    ]
    np.testing.assert_allclose(variances, own, rtol=1e-4)


def test_weights_and_gamma_against_a_hand_computation():
    t, y = weekday_door(2, noise=0.01)
    model = HyperTimeKM(max_clusters=1, max_periods=2, random_state=0).fit(t, y)
    assert model.n_clusters_ == 1
    centre, precision = model.centres_[0], model.precisions_[0]

    def weight(time):
        phase = 2 * np.pi * np.fmod(time, model.periods_) / model.periods_
        delta = np.arctan2(np.sin(phase - centre), np.cos(phase - centre))
        distance = delta @ precision @ delta
        return min(1.0, 1.0 / distance) ** 2 if distance > 0 else 1.0

    w = np.array([weight(time) for time in t])
    # gamma = n_c / sum of the weight over the training samples; with one cluster n_c is
    # the number of positives.
    assert model.gammas_[0] == pytest.approx(y.sum() / w.sum(), rel=1e-9)
    np.testing.assert_allclose(
        model.predict(t), np.clip(y.sum() / w.sum() * w, 0, 1), rtol=1e-9, atol=1e-12
    )


# The model on synthetic doors


def test_synthetic_door_finds_the_day_and_beats_mean_and_fremen():
    t, y = weekday_door(4, noise=0.002)
    tq, yq = weekday_door(1, start=MONDAY + 4 * WEEK)
    model = HyperTimeKM(random_state=0).fit(t, y)
    assert DAY in model.periods_
    mse_hyt = mse(model, tq, yq)
    assert mse_hyt < 0.5 * mse(Mean().fit(t, y), tq, yq)
    assert mse_hyt < 0.5 * mse(FreMEn(order=2).fit(t, y), tq, yq)
    p = model.predict(tq)
    assert p[yq == 1].mean() > 0.5 > 0.01 > p[yq == 0].mean()


def test_kept_periods_lower_the_training_error():
    t, y = weekday_door(3, noise=0.002)
    model = HyperTimeKM(max_periods=3, random_state=0).fit(t, y)
    errors = model.training_errors_
    assert 1 <= len(model.periods_) <= 3
    assert len(errors) == len(model.periods_) + 1
    assert np.all(np.diff(errors) < 0)
    # The first error is the mean model's: the RMS of y - mean over one-sample bins.
    assert errors[0] == pytest.approx(np.std(y), rel=1e-12)


def test_gamma_makes_the_training_mean_right():
    # Open with probability 0.5 in 09:00-10:00: predictions stay below 1, nothing is clipped,
    # so the summed prediction over the training samples is the number of positives.
    rng = np.random.default_rng(2)
    t = MONDAY + np.arange(0, 3 * WEEK, 60.0)
    morning = ((t - MONDAY) % DAY >= 9 * 3600) & ((t - MONDAY) % DAY < 10 * 3600)
    y = (morning & (rng.random(t.size) < 0.5)).astype(float)
    model = HyperTimeKM(max_periods=1, random_state=0).fit(t, y)
    p = model.predict(t)
    assert p.max() < 1
    assert p.sum() == pytest.approx(y.sum(), rel=1e-9)


def test_same_seed_same_model_and_different_seeds_run():
    t, y = weekday_door(1, noise=0.005)
    a = HyperTimeKM(max_periods=2, random_state=7).fit(t, y)
    b = HyperTimeKM(max_periods=2, random_state=7).fit(t, y)
    np.testing.assert_array_equal(a.predict(t), b.predict(t))
    np.testing.assert_array_equal(a.periods_, b.periods_)
    c = HyperTimeKM(max_periods=2, random_state=None).fit(t, y)
    assert np.all(np.isfinite(c.predict(t)))


def test_row_order_does_not_matter():
    t, y = weekday_door(1, noise=0.005)
    order = np.random.default_rng(4).permutation(t.size)
    straight = HyperTimeKM(max_periods=2, random_state=1).fit(t, y)
    shuffled = HyperTimeKM(max_periods=2, random_state=1).fit(t[order], y[order])
    tq = MONDAY + WEEK + np.arange(0, WEEK, 600.0)
    np.testing.assert_array_equal(shuffled.predict(tq), straight.predict(tq))


# Continuous values


def test_continuous_speed_with_a_daily_rhythm():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(MONDAY, MONDAY + 21 * DAY, 1500))
    speed = 0.4 + 0.15 * np.cos(2 * np.pi * t / DAY) + 0.02 * rng.normal(size=t.size)
    model = HyperTimeKM(
        max_periods=2, max_clusters=4, value_bins=50, time_step=600.0, random_state=0
    ).fit(t, speed)
    assert model.value_type_ == "continuous" and DAY in model.periods_
    tq = np.linspace(MONDAY + 21 * DAY, MONDAY + 28 * DAY, 400)
    truth = 0.4 + 0.15 * np.cos(2 * np.pi * tq / DAY)
    assert np.mean((model.predict(tq) - truth) ** 2) < 0.1 * np.var(truth)
    grid = np.linspace(0.0, 0.8, 81)
    distribution = model.predict_distribution(tq, grid)
    assert np.all(distribution >= 0)
    np.testing.assert_allclose(distribution.sum(axis=1), 1.0)
    assert np.corrcoef(distribution @ grid, truth)[0, 1] > 0.95


# Bad input and the estimator contract


@pytest.mark.parametrize(
    ("X", "y", "message"),
    [
        ([1.0, np.nan, 3.0], [0, 1, 0], "X holds a non-finite"),
        ([1.0, 2.0, 3.0], [0, np.nan, 0], "y holds a non-finite"),
        ([1.0, 2.0, 3.0], [0, 1], "different lengths"),
        ([], [], "empty"),
        (np.zeros((2, 2, 2)), [0, 1], "shape"),
        (np.column_stack([[1.0, 2.0], [0.0, 1.0]]), [0, 1], "position column"),
        ([1.0, 2.0, 3.0], [0, 2, 5], "count"),
    ],
)
def test_bad_input_raises(X, y, message):
    value_type = "count" if message == "count" else "auto"
    with pytest.raises(ValueError, match=message):
        HyperTimeKM(value_type=value_type).fit(X, y)


@pytest.mark.parametrize(
    ("params", "name"),
    [
        ({"max_periods": -1}, "max_periods"),
        ({"max_clusters": 0}, "max_clusters"),
        ({"time_step": 0.0}, "time_step"),
        ({"longest_period": np.inf}, "longest_period"),
        ({"weight": "cauchy"}, "weight"),
        ({"random_state": 1.5}, "random_state"),
    ],
)
def test_bad_parameters_raise(params, name):
    t, y = weekday_door(1)
    with pytest.raises(ValueError, match=name):
        HyperTimeKM(**params).fit(t, y)


def test_predict_checks_its_input():
    t, y = weekday_door(1, noise=0.01)
    model = HyperTimeKM(max_periods=1, random_state=0).fit(t, y)
    with pytest.raises(ValueError, match="non-finite"):
        model.predict([np.inf])
    with pytest.raises(ValueError, match="grid must be"):
        model.predict_distribution(t[:3], [0.0, 0.5, 1.0])
    distribution = model.predict_distribution(t[:100], [0.0, 1.0])
    np.testing.assert_allclose(distribution[:, 1], model.predict(t[:100]))
    np.testing.assert_allclose(model.predict_proba(t[:100]), distribution)


def test_clone_and_get_params():
    model = HyperTimeKM(max_periods=2, time_step=120.0, weight="gaussian", random_state=3)
    copy = clone(model)
    assert copy.get_params() == model.get_params()
    assert copy.get_params()["time_step"] == 120.0
    assert not hasattr(copy, "periods_")


@pytest.mark.parametrize("kind", ["binary", "continuous"])
def test_save_and_load_give_identical_predictions(tmp_path, kind):
    t, y = weekday_door(2, noise=0.005)
    if kind == "continuous":
        y = 0.3 + 0.2 * y + 0.01 * np.random.default_rng(0).normal(size=t.size)
        t, y = t[::20], y[::20]
    model = HyperTimeKM(max_periods=2, random_state=0).fit(t, y)
    restored = load(model.save(tmp_path / "hyt_km.npz"))
    assert isinstance(restored, HyperTimeKM)
    tq = MONDAY + 2 * WEEK + np.arange(0, DAY, 300.0)
    np.testing.assert_array_equal(restored.predict(tq), model.predict(tq))
    np.testing.assert_array_equal(restored.periods_, model.periods_)
    assert restored.n_clusters_ == model.n_clusters_


# Degenerate and adversarial data


def check_probabilities(model, t):
    p = model.predict(t)
    assert np.all(np.isfinite(p)) and np.all((p >= 0) & (p <= 1))
    return p


@pytest.mark.parametrize("constant", [0.0, 1.0])
def test_constant_states_predict_the_constant(constant):
    t = MONDAY + np.arange(0, 2 * DAY, 60.0)
    model = HyperTimeKM(random_state=0).fit(t, np.full(t.size, constant))
    assert model.n_clusters_ == 0 and model.periods_.size == 0
    np.testing.assert_array_equal(check_probabilities(model, t + 3 * DAY), constant)


def test_no_periods_allowed_gives_the_mean():
    t, y = weekday_door(1, noise=0.01)
    model = HyperTimeKM(max_periods=0, random_state=0).fit(t, y)
    assert model.periods_.size == 0 and model.n_clusters_ == 0
    np.testing.assert_allclose(model.predict(t[:50]), y.mean())
    assert model.training_errors_.tolist() == pytest.approx([np.std(y)])


def test_one_positive_sample():
    t = MONDAY + np.arange(0, 3 * DAY, 60.0)
    y = np.zeros(t.size)
    y[1234] = 1.0
    model = HyperTimeKM(random_state=0).fit(t, y)
    p = check_probabilities(model, np.linspace(t[0], t[-1] + WEEK, 5000))
    np.testing.assert_allclose(p, 1.0 / t.size)


def test_five_samples_with_many_periods():
    t = MONDAY + np.array([0.0, 4000.0, 9000.0, 30000.0, 80000.0])
    model = HyperTimeKM(max_periods=4, n_candidates=168, random_state=0)
    model.fit(t, [0.0, 1.0, 1.0, 0.0, 1.0])
    check_probabilities(model, np.linspace(t[0], t[0] + 2 * WEEK, 3000))


def test_events_with_identical_phases_get_the_floor_covariance():
    # The door is seen open only at exactly 09:00, once a day: every event has the same
    # phase on every circle, so the raw covariance is zero. What is left is the floor, the
    # variance of a uniform spread over one 600 s bin on each circle.
    t = MONDAY + np.arange(0, 7 * DAY, 600.0)
    y = ((t - MONDAY) % DAY == 9 * 3600).astype(float)
    model = HyperTimeKM(max_periods=4, time_step=600.0, random_state=0).fit(t, y)
    assert model.n_clusters_ == 1 and len(model.periods_) >= 1
    floor = (2 * np.pi * 600.0 / model.periods_) ** 2 / 12
    np.testing.assert_allclose(np.linalg.inv(model.precisions_[0]), np.diag(floor), rtol=1e-5)
    nine, ten = MONDAY + 8 * DAY + 9 * 3600, MONDAY + 8 * DAY + 10 * 3600
    p = check_probabilities(model, np.array([nine, ten]))
    assert p[0] > 0.9 and p[1] < 0.01


def test_identical_points_cluster_without_a_singular_covariance():
    points = np.full((50, 3), 0.7)
    floor = np.array([1e-4, 1e-6, 1e-8])
    clusters = fit_clusters(points, 3, 1, floor, np.random.default_rng(0), em_iterations=5)
    assert clusters.counts.sum() == pytest.approx(50)
    for covariance in clusters.covariances:
        np.testing.assert_allclose(covariance, np.diag(floor), rtol=1e-5, atol=1e-20)


def test_random_states_with_many_periods_stay_finite():
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(MONDAY, MONDAY + 10 * DAY, 40))
    y = (rng.random(40) < 0.4).astype(float)
    model = HyperTimeKM(max_periods=4, random_state=0).fit(t, y)
    check_probabilities(model, np.linspace(MONDAY, MONDAY + 20 * DAY, 3000))


# The recorded door


@pytest.mark.slow
@pytest.mark.parametrize("weight", ["reference", "gaussian"])
def test_recorded_door_test_weeks(greg_door, weight):
    t, y, tests = greg_door
    model = HyperTimeKM(weight=weight, random_state=0).fit(t, y)
    errors = np.array([mse(model, tt, yy) for tt, yy in tests])
    fremen5 = np.array([0.07338, 0.06825, 0.06963, 0.07329, 0.06363, 0.06249, 0.06393])
    mean = np.array([0.10418, 0.08994, 0.07722, 0.08350, 0.08487, 0.06812, 0.07487])
    print(f"\nHyT-KM ({weight}) periods {model.periods_.tolist()}, {model.n_clusters_} clusters")
    print("MSE per week  ", np.round(errors, 5).tolist())
    print("HyT-KM - FreMEn_5", np.round(errors - fremen5, 5).tolist())
    assert np.all(np.isfinite(errors))
    assert 86400.0 in model.periods_
    assert errors.sum() < mean.sum()
    assert errors[0] < fremen5[0]  # the reconstruction of the training weeks
