"""Local time: `local_seconds` against datetime, and Hist / WeekHist binning the local clock."""

import json
from datetime import UTC, datetime
from zoneinfo import ZoneInfo

import numpy as np
import pytest
from sklearn.base import clone

from predictors import Hist, ModelFileError, WeekHist, load
from predictors._local_time import checked_timezone, local_seconds, utc_of_local

ZONES = ("Europe/London", "America/New_York", "Australia/Lord_Howe", "Asia/Kolkata", "UTC")
# 2016-03-27 01:00 UTC and 2016-10-30 01:00 UTC: London's changes to and from summer time.
LONDON_CHANGES = (1459040400, 1477789200)


def naive_local(times, timezone):
    zone = ZoneInfo(timezone)
    return np.array(
        [t + datetime.fromtimestamp(t, zone).utcoffset().total_seconds() for t in times]
    )


@pytest.mark.parametrize("timezone", ZONES)
def test_local_seconds_equal_datetime_on_random_instants(timezone):
    rng = np.random.default_rng(1)
    times = np.concatenate([rng.uniform(-2e9, 4e9, 3000), rng.uniform(1.4e9, 1.5e9, 3000)])
    np.testing.assert_array_equal(local_seconds(times, timezone), naive_local(times, timezone))


def test_local_seconds_at_the_seconds_around_daylight_saving_changes():
    times = np.concatenate([np.arange(c - 3, c + 3, 0.5) for c in LONDON_CHANGES])
    np.testing.assert_array_equal(
        local_seconds(times, "Europe/London"), naive_local(times, "Europe/London")
    )
    np.testing.assert_array_equal(local_seconds(times, "UTC"), times)


# Each zone's changes of 2016 (UTC): New York's and Sydney's (a southern zone) to and from
# daylight saving time.
CHANGES = {
    "Europe/London": LONDON_CHANGES,
    "America/New_York": (1457852400, 1478412000),
    "Australia/Sydney": (1459612800, 1475337600),
}


@pytest.mark.parametrize("timezone", sorted(CHANGES))
def test_small_batches_across_the_changes_equal_datetime_element_by_element(timezone):
    """The recorded-traversal path asks for a few times at a time: each batch, one to five
    times within hours of a change (or decades apart), against zoneinfo per element."""
    zone = ZoneInfo(timezone)
    for change in CHANGES[timezone]:  # the table's changes are the zone's own
        before, after = (datetime.fromtimestamp(t, zone).utcoffset() for t in (change - 1, change))
        assert before != after
    rng = np.random.default_rng(5)
    for _ in range(300):
        centre = rng.choice(CHANGES[timezone])
        times = centre + rng.uniform(-7200, 7200, rng.integers(1, 6))
        if rng.random() < 0.2:  # a batch over many years, and one beyond 200 years apart
            times = np.append(times, rng.choice([centre - 40 * 3.2e7, centre + 300 * 3.2e7]))
        np.testing.assert_array_equal(local_seconds(times, timezone), naive_local(times, timezone))


def test_a_nan_time_stays_nan_and_leaves_the_others_exact():
    summer_nine = datetime(2016, 7, 1, 9, tzinfo=UTC).timestamp()
    local = local_seconds(np.array([np.nan, summer_nine]), "Europe/London")
    assert np.isnan(local[0]) and local[1] == summer_nine + 3600
    assert np.isnan(local_seconds(np.array([np.nan]), "Europe/London")).all()


def test_utc_of_local_inverts_local_seconds_away_from_the_changes():
    times = 1.45e9 + np.arange(0, 4e7, 3607.0)
    far = np.min(np.abs(times[:, None] - np.array(LONDON_CHANGES)), axis=1) > 3600
    back = utc_of_local(local_seconds(times, "Europe/London"), "Europe/London")
    np.testing.assert_array_equal(back[far], times[far])
    # 2016-07-01 09:00 local is 08:00 UTC.
    summer_nine = datetime(2016, 7, 1, 9, tzinfo=UTC).timestamp()
    assert utc_of_local(np.array([summer_nine]), "Europe/London")[0] == summer_nine - 3600


def test_a_bad_timezone_is_refused_naming_it():
    assert checked_timezone("Europe/London") == "Europe/London"
    for bad in ("Europe/Lundon", "", 3, "../etc/passwd"):
        with pytest.raises(ValueError, match="timezone must be an IANA"):
            checked_timezone(bad)
    with pytest.raises(ValueError, match="timezone"):
        Hist(timezone="Mars/Olympus").fit([0.0, 1.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="timezone"):
        WeekHist(bins=168, timezone=None).fit([0.0, 1.0], [0.0, 1.0])


def _door_at_local_hours(timezone, first, last, days=60):
    """Hourly samples from 2016-03-01 00:00 UTC: 1 from `first` to `last` local, else 0."""
    times = 1456790400.0 + 3600.0 * np.arange(24 * days)
    hour = np.array([datetime.fromtimestamp(t, ZoneInfo(timezone)).hour for t in times])
    return times, ((hour >= first) & (hour < last)).astype(float)


@pytest.mark.parametrize("model", [Hist(bins=24), WeekHist(bins=168)])
def test_bins_follow_the_local_clock_across_a_change(model):
    times, opened = _door_at_local_hours("Europe/London", 8, 18)
    local = clone(model).set_params(timezone="Europe/London").fit(times, opened)
    np.testing.assert_allclose(local.predict(times), np.clip(opened, 0.001, 0.999))
    # In UTC the bins of 07:00 and 17:00 UTC mix winter and summer samples.
    utc = clone(model).fit(times, opened)
    assert np.abs(utc.predict(times) - opened).max() > 0.3


@pytest.mark.parametrize("model", [Hist(bins=24, timezone="Asia/Kolkata"), WeekHist(168)])
def test_timezone_survives_clone_and_save(tmp_path, model):
    times, opened = _door_at_local_hours("Asia/Kolkata", 9, 17, days=14)
    fitted = clone(model).fit(times, opened)
    assert clone(model).get_params()["timezone"] == model.timezone
    loaded = load(fitted.save(tmp_path / "m.npz"))
    assert loaded.timezone == model.timezone
    np.testing.assert_array_equal(loaded.predict(times), fitted.predict(times))


def _rewrite_params(path, edit):
    """The saved model at `path` with its header's params passed through `edit`."""
    with np.load(path) as stored:
        arrays = dict(stored)
    header = json.loads(arrays["__header__"].tobytes())
    edit(header["params"])
    arrays["__header__"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(path, **arrays)


def test_a_model_file_without_timezone_loads_as_utc_and_a_bad_one_is_refused(tmp_path):
    times, opened = _door_at_local_hours("UTC", 8, 18, days=7)
    path = Hist(bins=24).fit(times, opened).save(tmp_path / "old.npz")
    _rewrite_params(path, lambda params: params.pop("timezone"))
    assert load(path).timezone == "UTC"
    _rewrite_params(path, lambda params: params.update(timezone="Nowhere/Land"))
    with pytest.raises(ModelFileError, match="timezone"):
        load(path)
