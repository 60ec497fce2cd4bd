"""The FreMEn periodogram against the naive formula and known signals."""

import numpy as np
import pytest

from predictors.spectrum import (
    fremen_periods,
    frequency_grid_periods,
    spectrum,
)


def naive_spectrum(t, s, periods):
    """c_k = (1/l) sum (s - mean) exp(-2 pi j t / T_k), one period at a time, with Python floats."""
    t = np.asarray(t, dtype=np.float64)
    residual = s - s.mean()
    out = []
    for T in periods:
        angle = 2 * np.pi * np.mod(t, T) / T
        out.append(np.sum(residual * (np.cos(angle) - 1j * np.sin(angle))) / len(t))
    return np.array(out)


@pytest.fixture
def irregular():
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(1.45e9, 1.45e9 + 30 * 86400, 5000))
    s = rng.normal(size=t.size) + np.cos(2 * np.pi * t / 86400)
    return t, s


def test_reference_periods_use_integer_division():
    periods = fremen_periods()
    assert periods.shape == (84,)
    assert periods[0] == 604800 and periods[-1] == 7200
    assert periods[10] == 604800 // 11 == 54981


@pytest.mark.parametrize("method", ["direct", "nufft"])
@pytest.mark.parametrize(
    "periods", [fremen_periods(), frequency_grid_periods(604800, 300)], ids=["fremen", "grid"]
)
def test_matches_naive_formula(irregular, method, periods):
    t, s = irregular
    result = spectrum(t, s, periods, method=method)
    np.testing.assert_allclose(result.coefficients, naive_spectrum(t, s, periods), atol=1e-9)


def test_several_series_at_once(irregular):
    t, s = irregular
    stacked = np.column_stack([s, 2 * s + 1, np.sin(t / 1000)])
    for method in ("direct", "nufft"):
        result = spectrum(t, stacked, fremen_periods(), method=method)
        assert result.coefficients.shape == (84, 3)
        for j in range(3):
            expected = naive_spectrum(t, stacked[:, j], fremen_periods())
            np.testing.assert_allclose(result.coefficients[:, j], expected, atol=1e-9)


def test_pure_sinusoid_recovers_period_amplitude_and_phase():
    t = np.arange(0, 14 * 86400, 300.0) + 1.46e9
    amplitude, phase = 0.3, 1.1
    s = 0.5 + amplitude * np.cos(2 * np.pi * t / 21600 - phase)
    result = spectrum(t, s, fremen_periods())
    strongest = result.strongest(1)[0]
    assert result.periods[strongest] == 21600
    # A component contributes 2 A cos(wt - phi): A is half the sinusoid's amplitude.
    assert result.amplitudes[strongest] == pytest.approx(amplitude / 2, abs=1e-9)
    assert result.phases[strongest] == pytest.approx(phase, abs=1e-9)
    assert result.mean == pytest.approx(0.5)


def test_strongest_skips_excluded_periods():
    t = np.arange(0, 14 * 86400, 600.0)
    s = np.cos(2 * np.pi * t / 86400) + 0.5 * np.cos(2 * np.pi * t / 43200)
    result = spectrum(t, s, fremen_periods())
    assert result.periods[result.strongest(2)].tolist() == [86400, 43200]
    assert result.periods[result.strongest(1, exclude=[86400])].tolist() == [43200]


def test_door_check_values(greg_door):
    times, states, _ = greg_door
    result = spectrum(times, states, fremen_periods())
    strongest = result.strongest(5)
    assert result.mean == pytest.approx(0.11814, abs=5e-6)
    assert result.periods[strongest].tolist() == [86400, 604800, 21600, 302400, 75600]
    np.testing.assert_allclose(
        result.amplitudes[strongest], [0.08866, 0.04488, 0.04038, 0.03821, 0.03409], atol=5e-6
    )


def test_datetime64_times_and_timedelta64_periods_are_seconds(irregular):
    t, s = irregular
    times = (t * 1e6).astype(np.int64).astype("datetime64[us]")
    periods = np.array([86400, 43200], dtype="timedelta64[s]").astype("timedelta64[m]")
    np.testing.assert_allclose(
        spectrum(times, s, periods).coefficients,
        spectrum(np.floor(t * 1e6) / 1e6, s, [86400.0, 43200.0]).coefficients,
        atol=1e-12,
    )


@pytest.mark.parametrize(
    ("times", "values", "periods", "message"),
    [
        ([0.0, np.nan], [0.0, 1.0], [10.0], "times"),
        ([0.0, 1.0], [0.0, np.inf], [10.0], "values"),
        ([0.0, 1.0], [0.0], [10.0], "values must have shape"),
        ([], [], [10.0], "times is empty"),
        ([0.0, 1.0], [0.0, 1.0], [10.0, -1.0], "periods must be positive"),
        ([0.0, 1.0], [0.0, 1.0], [0.0], "periods must be positive"),
        ([0.0, 1.0], [0.0, 1j], [10.0], "values holds complex numbers"),
        ([0.0, 1j], [0.0, 1.0], [10.0], "times holds complex numbers"),
        ([0.0, 1.0], ["shut", "open"], [10.0], "values must hold numbers"),
    ],
)
def test_bad_input_names_the_argument(times, values, periods, message):
    with pytest.raises(ValueError, match=message):
        spectrum(times, values, periods)
