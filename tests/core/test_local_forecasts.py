"""Local time through forecasts: a door of a Europe/London building whose log crosses the
change to summer time (2016-03-27) is forecast on the building's clock (issue 18)."""

from datetime import datetime, timedelta
from zoneinfo import ZoneInfo

import numpy as np
import pytest

from chronoenv.core import forecast_cache
from chronoenv.core.models import local_predictor, predictor_key
from chronoenv.core.processes import RecordedTraversal
from chronoenv.core.timegrid import TimeWindow
from chronoenv.data.synthetic import synthetic_door_series
from chronoenv.data.world_folder import load_world
from chronoenv.data.worlds import forecast_for

LONDON = ZoneInfo("Europe/London")
OPENS, CLOSES = 7.5, 19.0  # local hours, Monday to Friday
FIRST_DAY = datetime(2016, 3, 7, tzinfo=LONDON)  # a Monday, three weeks before the change
DAYS = 39  # to Thursday 2016-04-14


def local_time(day: datetime, hour: float) -> float:
    """The instant of `hour` local on the calendar day of `day`, in London."""
    midnight = datetime(day.year, day.month, day.day, tzinfo=LONDON)
    return (midnight + timedelta(hours=hour)).timestamp()


def door_log() -> str:
    """traversals.csv: the door A->B tried every 5 minutes, passable only while open."""
    start = FIRST_DAY.timestamp()
    times = start + 300.0 * np.arange(DAYS * 288) + 17.0
    rows = ["start,from,to,duration_s,success"]
    for t in times:
        moment = datetime.fromtimestamp(t, LONDON)
        hour = moment.hour + moment.minute / 60
        opened = moment.weekday() < 5 and OPENS <= hour < CLOSES
        rows.append(f"{t:.0f},A,B,{8.0 if opened else 60.0},{int(opened)}")
    return "\n".join(rows) + "\n"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("london") / "world"
    folder.mkdir()
    files = {
        "world.toml": 'format = 1\nname = "london door"\ntimezone = "Europe/London"\n',
        "nodes.csv": "node,x,y\nA,0,0\nB,4,0\n",
        "edges.csv": "from,to\nA,B\n",
        "traversals.csv": door_log(),
    }
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
    return folder


# Where the learn part ends, and two weekdays of the act part to check: 17 days before the
# change (the act part runs across it: Thursday 24 March GMT, Tuesday 29 March BST), and
# 31 days across it (the act part after it).
SPLITS = {
    "before": (datetime(2016, 3, 24, tzinfo=LONDON), datetime(2016, 3, 29, tzinfo=LONDON)),
    "after": (datetime(2016, 4, 7, tzinfo=LONDON), datetime(2016, 4, 8, tzinfo=LONDON)),
}


@pytest.mark.parametrize("split", sorted(SPLITS))
@pytest.mark.parametrize("model", ["hist", "week-hist", {"name": "hyt-em", "random_state": 0}])
def test_the_door_is_forecast_closed_at_3_and_open_at_10_local(folder, split, model):
    world = load_world(folder, split=SPLITS[split][0].timestamp())
    assert world.timezone == "Europe/London"
    forecast = forecast_for(world, model, 900.0)
    door = world.edge_index[("A", "B")]
    for day in SPLITS[split]:  # weekdays of the act part
        night, morning = (forecast.grid.index(local_time(day, h)) for h in (3.0, 10.0))
        # Closed and open: on the side of 0.5 a planner reads (a daily histogram's 10:00
        # holds weekends too: 5/7 open).
        assert forecast.success[door, night] < 0.5, (split, day, "03:00")
        assert forecast.success[door, morning] > 0.5, (split, day, "10:00")


def test_a_local_week_histogram_gets_the_opening_quarter_right_after_the_change(folder):
    world = load_world(folder, split=SPLITS["after"][0].timestamp())
    door = world.edge_index[("A", "B")]
    quarter = {"name": "week-hist", "bins": 672}
    local = forecast_for(world, quarter, 900.0)
    utc = forecast_for(world, {**quarter, "timezone": "UTC"}, 900.0)
    opening = local.grid.index(local_time(SPLITS["after"][0], 7.6))  # 07:36 BST
    # Of the four Thursdays learnt, three are GMT: in UTC's bins 07:36 BST is 06:36 GMT.
    assert local.success[door, opening] > 0.99
    assert utc.success[door, opening] < 0.5


def test_the_timezone_is_in_the_forecast_cache_key(folder):
    world = load_world(folder)
    assert local_predictor("hist", "Europe/London").timezone == "Europe/London"
    assert local_predictor({"name": "hist", "timezone": "UTC"}, "Asia/Tokyo").timezone == "UTC"
    assert local_predictor("fremen", "Europe/London").get_params()["order"] == 2
    grid = forecast_cache.TimeGrid.covering(*world.act_span, 900.0)
    assert forecast_cache.cache_key(world, "hist", grid) != forecast_cache.cache_key(
        world, {"name": "hist", "timezone": "UTC"}, grid
    )
    assert predictor_key(local_predictor("hist", "UTC")) == predictor_key("hist")


def test_windows_and_the_synthetic_door_follow_the_local_clock():
    # Monday 2016-03-28 08:30 BST is 07:30 UTC: inside 08:00-18:00 local, outside in UTC.
    t = np.array([datetime(2016, 3, 28, 8, 30, tzinfo=LONDON).timestamp()])
    window = TimeWindow(8.0, 18.0, weekdays_only=True)
    assert window.contains(t, "Europe/London").tolist() == [True]
    assert window.contains(t).tolist() == [False]
    # A week from Monday 2016-03-28 00:00 BST, all of it summer time: the London door is the
    # UTC door of the same seed an hour earlier in instants.
    monday = datetime(2016, 3, 28, tzinfo=LONDON).timestamp()
    times, local_door = synthetic_door_series(1, 3, start=monday, timezone="Europe/London")
    _, utc_door = synthetic_door_series(1, 3, start=monday + 3600)
    np.testing.assert_array_equal(local_door, utc_door)
    assert local_door[(times - monday) // 3600 == 10].mean() > 0.5  # Monday 10:00 BST


def test_replayed_truth_draws_from_the_same_local_hour_of_the_week():
    # Act-part attempts at Monday 09:10 local in a GMT week (success) and at Monday 10:10
    # local in a BST week (failure); asked Monday 09:40 BST, far from both, the replay takes
    # the same local hour of the week: the GMT success. In UTC hours (08:40, and both
    # attempts at 09:10) no attempt shares the hour, and it would draw from both.
    gmt = datetime(2016, 3, 21, 9, 10, tzinfo=LONDON).timestamp()
    bst = datetime(2016, 4, 4, 10, 10, tzinfo=LONDON).timestamp()
    attempts = [(np.array([gmt, bst]), np.array([5.0, 60.0]), np.array([True, False]))]
    query = np.array([datetime(2016, 4, 11, 9, 40, tzinfo=LONDON).timestamp()])
    split = gmt - 3600.0
    local = RecordedTraversal(attempts, timezone="Europe/London")
    utc = RecordedTraversal(attempts)
    edge = np.zeros(1, dtype=np.int64)
    assert local.expected(edge, query, split)[0].tolist() == [1.0]
    assert utc.expected(edge, query, split)[0].tolist() == [0.5]


def naive_hour_of_week(t: float) -> int:
    moment = datetime.fromtimestamp(t, LONDON)
    return moment.weekday() * 24 + moment.hour


def test_each_edge_replays_from_its_own_attempts_of_the_local_hour_of_the_week():
    """Edges of different sizes (one without attempts) over the change to summer time: far
    from every attempt, each edge's expected success is the mean over its own act-part
    attempts in the query's local hour of the week (zoneinfo's), else over all of them."""
    rng = np.random.default_rng(4)
    start = FIRST_DAY.timestamp()
    sizes = (40, 0, 7, 120, 1)
    attempts = [
        (
            np.sort(start + rng.uniform(0, 5 * 7 * 86400, n)),
            rng.uniform(5, 9, n),
            rng.random(n) < 0.6,
        )
        for n in sizes
    ]
    split = start + 7 * 86400
    traversal = RecordedTraversal(attempts, window=0.0, timezone="Europe/London")
    for e, (times, _, success) in enumerate(attempts):
        if times.size == 0:
            continue
        query = start + rng.uniform(0, 6 * 7 * 86400, 50)
        act = times >= split
        act_hours = np.array([naive_hour_of_week(t) for t in times[act]])
        expected = []
        for t in query:
            same_hour = act_hours == naive_hour_of_week(t)
            pool = success[act][same_hour] if same_hour.any() else success[act]
            expected.append(pool.mean() if act.any() else success.mean())
        edges = np.full(query.shape, e)
        np.testing.assert_allclose(traversal.expected(edges, query, split)[0], expected, rtol=1e-12)
