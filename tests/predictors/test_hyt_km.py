"""HyT-KM: the binned residual spectrum, the hypertime distance and weights, the search,
robustness on degenerate data, persistence, and the recorded door."""

import itertools

import numpy as np
import pytest
from sklearn.base import clone

from predictors import FreMEn, Mean, load
from predictors._hypertime_clusters import Points, fit_clusters, kmeans, reference_weights
from predictors.hyt_km import HyperTimeKM, TimeBins, _Training, residual_spectrum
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


def test_arcs_from_a_centre_by_hand():
    # The authors' offset: arccos(<u, c>) with c an arithmetic mean of unit vectors, so
    # |c| < 1 lengthens the arc; value coordinates subtract.
    phases = np.array([[0.0], [np.pi / 2]])
    points = Points.of(np.array([[1.0], [3.0]]), phases)
    centre = Points(np.array([[2.0]]), np.array([[[0.5, 0.0]]]))
    offsets = points.offsets(centre)
    np.testing.assert_allclose(offsets[0], [[-1.0, np.arccos(0.5)], [1.0, np.pi / 2]])
    # The mean of the two unit vectors is (0.5, 0.5), not renormalised.
    mean = points.means(np.ones((1, 2)))
    np.testing.assert_allclose(mean.units, [[[0.5, 0.5]]])
    np.testing.assert_allclose(mean.values, [[2.0]])


def test_reference_weight_formula():
    d = np.array([0.0, 0.25, 1.0, 2.0, 4.0, 100.0])
    np.testing.assert_allclose(reference_weights(d), [1, 1, 1, 0.25, 0.0625, 1e-4])


def two_groups(rng):
    """Phases on one circle: 40 near 0 and 60 near pi."""
    phases = np.concatenate([rng.normal(0.0, 0.1, 40), np.pi + rng.normal(0.0, 0.3, 60)])
    return Points.of(np.zeros((100, 0)), phases[:, None])


def test_kmeans_separates_two_groups_and_centres_are_member_means():
    rng = np.random.default_rng(1)
    points = two_groups(rng)
    centres, labels = kmeans(points, 2, np.random.default_rng(0))
    assert sorted(np.bincount(labels).tolist()) == [40, 60]
    for c in range(2):
        np.testing.assert_allclose(centres.units[c], points.units[labels == c].mean(axis=0))


@pytest.mark.parametrize("covariance", ["all", "members"])
def test_covariance_of_all_events_or_of_the_members(covariance):
    points = two_groups(np.random.default_rng(1))
    clusters = fit_clusters(points, 2, np.zeros(1), np.random.default_rng(0), covariance)
    centres, labels = kmeans(points, 2, np.random.default_rng(0))
    for c in range(2):
        # The arcs of the events from centre c, written out, and np.cov as the authors use it.
        cosine = points.units[:, 0] @ centres.units[c, 0]
        arcs = np.arccos(np.clip(cosine, -1, 1))
        if covariance == "members":
            arcs = arcs[labels == c]
        expected = np.cov(arcs, bias=True) * (1 + 1e-6)
        assert clusters.covariances[c, 0, 0] == pytest.approx(expected, rel=1e-9)
    np.testing.assert_array_equal(clusters.counts, np.bincount(labels))


def test_identical_points_cluster_without_a_singular_covariance():
    points = Points.of(np.full((50, 1), 0.7), np.full((50, 2), 0.3))
    floor = np.array([1e-4, 1e-6, 1e-8])
    clusters = fit_clusters(points, 3, floor, np.random.default_rng(0), "all")
    assert clusters.counts.sum() == 50
    for covariance in clusters.covariances:
        np.testing.assert_allclose(covariance, np.diag(floor), rtol=1e-5, atol=1e-15)


def test_weights_and_gamma_against_a_hand_computation():
    t, y = weekday_door(2, noise=0.01)
    t = np.delete(t, np.arange(3000, 4000))  # a gap: its cells still count in gamma
    y = np.delete(y, np.arange(3000, 4000))
    model = HyperTimeKM(max_clusters=1, max_periods=2, random_state=0).fit(t, y)
    assert model.n_clusters_ == 1
    centre = model.centres_[0].reshape(-1, 2)
    precision = model.precisions_[0]

    def weight(time):
        phase = 2 * np.pi * np.fmod(time, model.periods_) / model.periods_
        cosine = np.cos(phase) * centre[:, 0] + np.sin(phase) * centre[:, 1]
        arcs = np.arccos(np.clip(cosine, -1, 1))
        distance = arcs @ precision @ arcs
        return min(1.0, 1.0 / distance) ** 2 if distance > 0 else 1.0

    cells = t[0] + 60.0 * np.arange(round((t[-1] - t[0]) / 60) + 1)
    total = sum(weight(time) for time in cells)
    # gamma = n_c / sum of the weight over every cell of the span; one cluster: n_c = positives.
    assert model.gammas_[0] == pytest.approx(y.sum() / total, rel=1e-9)
    w = np.array([weight(time) for time in t[::50]])
    np.testing.assert_allclose(
        model.predict(t[::50]), np.clip(y.sum() / total * w, 0, 1), rtol=1e-9, atol=1e-12
    )


# The authors' search, step by step


def recorded_fits(monkeypatch):
    """Every one fit of the search as (periods, k, remaining candidates)."""
    calls = []
    fit = _Training.fit

    def spy(self, periods, k, remaining, rng):
        calls.append((tuple(periods), k, set(remaining.tolist())))
        return fit(self, periods, k, remaining, rng)

    monkeypatch.setattr(_Training, "fit", spy)
    return calls


def two_openings_door(weeks):
    """Open 09:00-09:30 and 15:00-15:30 on weekdays, every minute: two clusters a day."""
    t = MONDAY + np.arange(0, weeks * WEEK, 60.0)
    seconds, day = (t - MONDAY) % DAY, ((t - MONDAY) // DAY) % 7
    morning = (seconds >= 9 * 3600) & (seconds < 9.5 * 3600)
    afternoon = (seconds >= 15 * 3600) & (seconds < 15.5 * 3600)
    return t, ((morning | afternoon) & (day < 5)).astype(float)


def test_cluster_count_is_carried_over_to_the_next_period(monkeypatch):
    calls = recorded_fits(monkeypatch)
    t, y = two_openings_door(2)
    model = HyperTimeKM(max_periods=2, final_restarts=0, random_state=0).fit(t, y)
    first = [k for periods, k, _ in calls if len(periods) == 1]
    second = [k for periods, k, _ in calls if len(periods) == 2]
    assert first[0] == 1 and first == sorted(first)
    # Three restarts per count; the counts tried go up by one.
    assert all(first.count(k) == 3 for k in set(first))
    accepted_k = max(first) - 1 if len(set(first)) > 1 else first[0]
    if second:
        assert second[0] == accepted_k >= 2
    assert model.n_clusters_ >= 2


def test_chosen_periods_leave_the_candidates(monkeypatch):
    calls = recorded_fits(monkeypatch)
    t, y = two_openings_door(2)
    HyperTimeKM(max_periods=3, final_restarts=2, random_state=0).fit(t, y)
    candidates = set(frequency_grid_periods(2419200.0, 168).tolist())
    for periods, _, remaining in calls:
        assert len(set(periods)) == len(periods)  # no period twice
        # A tried period leaves too, also when it is rejected (the final fits see that).
        assert remaining <= candidates - set(periods)
    # Each new period is tried on top of the accepted ones, in order.
    tried = [periods for periods, _, _ in calls]
    for shorter, longer in itertools.pairwise(tried):
        if len(longer) > len(shorter):
            assert longer[: len(shorter)] == shorter


def test_first_period_is_always_accepted_and_a_worse_one_stops_the_search():
    t, y = weekday_door(2, noise=0.002)
    model = HyperTimeKM(max_periods=4, random_state=0).fit(t, y)
    errors = model.training_errors_
    assert len(errors) == len(model.periods_) + 1
    assert np.all(np.diff(errors[1:]) < 0)
    # The constant model's diff: sqrt of the summed (y - positives / cells)^2 over the cells.
    assert errors[0] == pytest.approx(np.sqrt(np.sum((y - y.sum() / t.size) ** 2)), rel=1e-12)


def test_frequency_zero_strongest_gives_the_mean():
    # Samples every 7.3 h on 60 s cells, normalised over the cells as the authors do: the
    # constant model predicts positives / cells, far below the observed rate, so the
    # residual's mean (w = 0) is its strongest component.
    t = MONDAY + np.arange(0, 4 * WEEK, 7.3 * 3600)
    y = np.ones(t.size)
    y[::5] = 0.0
    model = HyperTimeKM(normalisation="cells").fit(t, y)
    assert model.periods_.size == 0 and model.n_clusters_ == 0
    np.testing.assert_allclose(model.predict(t), y.mean())


def test_default_fits_are_deterministic():
    t, y = two_openings_door(1)
    a, b = HyperTimeKM().fit(t, y), HyperTimeKM().fit(t, y)
    assert HyperTimeKM().random_state == 0
    np.testing.assert_array_equal(a.predict(t), b.predict(t))
    np.testing.assert_array_equal(a.centres_, b.centres_)


# The model on synthetic doors


def test_synthetic_door_finds_the_day_and_beats_mean_and_fremen():
    t, y = weekday_door(4, noise=0.002)
    tq, yq = weekday_door(1, start=MONDAY + 4 * WEEK)
    baseline = min(mse(Mean().fit(t, y), tq, yq), mse(FreMEn(order=2).fit(t, y), tq, yq))
    model = HyperTimeKM().fit(t, y)
    assert DAY in model.periods_
    assert mse(model, tq, yq) < 0.85 * baseline
    # A 10-minute event: clusters as wide as all events (the authors') blur it, clusters
    # with their members' covariance (the paper's text) do not.
    members = HyperTimeKM(covariance="members").fit(t, y)
    assert mse(members, tq, yq) < 0.5 * baseline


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
    assert model.training_errors_.tolist() == pytest.approx([np.sqrt(t.size) * np.std(y)])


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


def test_random_states_with_many_periods_stay_finite():
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(MONDAY, MONDAY + 10 * DAY, 40))
    y = (rng.random(40) < 0.4).astype(float)
    model = HyperTimeKM(max_periods=4, random_state=0).fit(t, y)
    check_probabilities(model, np.linspace(MONDAY, MONDAY + 20 * DAY, 3000))


# The recorded door


@pytest.mark.slow
def test_recorded_door_test_weeks(greg_door):
    t, y, tests = greg_door
    model = HyperTimeKM().fit(t, y)
    errors = np.array([mse(model, tt, yy) for tt, yy in tests])
    print(f"\nHyT-KM periods {model.periods_.tolist()}, {model.n_clusters_} clusters")
    print("MSE per week  ", np.round(errors, 5).tolist())
    # The authors' steps reach .449-.455 over these files; FreMEn_5 0.4746.
    assert model.periods_.tolist() == [86400.0, 604800.0]
    assert errors.sum() <= 0.46


def test_auto_normalisation_follows_the_sampling_density():
    rng = np.random.default_rng(0)
    # Robot attempts at irregular times, ~1 per 20 min: normalised over the samples, the
    # daily rhythm is found (over the cells it would read as events per minute cell).
    t = np.sort(rng.uniform(1.7e9, 1.7e9 + 14 * 86400, 1000))
    y = (rng.random(t.size) < np.where(t % 86400 < 43200, 0.9, 0.2)).astype(float)
    sparse = HyperTimeKM().fit(t, y)
    assert 86400.0 in sparse.periods_
    morning, evening = sparse.predict(1.7e9 + 15 * 86400 + np.array([6.0, 18.0]) * 3600)
    assert morning > 0.7 and evening < 0.4
    samples = HyperTimeKM(normalisation="samples").fit(t, y)
    np.testing.assert_array_equal(sparse.predict(t), samples.predict(t))
    # One sample per minute cell: the authors' normalisation over every cell.
    dense_t = 1.7e9 + 60.0 * np.arange(3 * 1440)
    dense_y = (dense_t % 86400 < 43200).astype(float)
    auto = HyperTimeKM(max_periods=1).fit(dense_t, dense_y).predict(dense_t[:100])
    cells = HyperTimeKM(max_periods=1, normalisation="cells").fit(dense_t, dense_y)
    np.testing.assert_array_equal(auto, cells.predict(dense_t[:100]))


def test_a_span_of_too_many_cells_is_refused_before_allocating():
    t = np.array([0.0, 9.0e15, 1.457e9])
    with pytest.raises(ValueError, match="raise time_step"):
        HyperTimeKM().fit(t, np.array([1.0, 0.0, 1.0]))
