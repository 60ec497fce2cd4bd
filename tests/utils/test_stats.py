"""The shared t-interval (checked by hand in tests/app/compare/test_metrics.py) as `chronoenv
train`'s policy summary reports it, against scipy's own interval."""

from __future__ import annotations

import math

import pytest
from scipy import stats

from chronoenv.app.compare import metrics
from chronoenv.utils.stats import Interval, t_interval
from planners.rl.training_report import policy_summary


def test_the_train_summary_reports_the_shared_interval():
    costs = [10.0, 12.0, 17.0, 9.0, 30.0]
    episodes = [{"cost": c, "success": c < 15, "return": -c, "length": 3} for c in costs]
    summary = policy_summary(episodes)
    scipy_low, scipy_high = stats.t.interval(0.95, 4, loc=sum(costs) / 5, scale=stats.sem(costs))
    assert summary["ci95"] == pytest.approx([scipy_low, scipy_high])
    assert summary["mean_cost"] == pytest.approx(15.6) and summary["success_rate"] == 0.6
    assert policy_summary(episodes[:1])["ci95"] is None
    assert policy_summary([episodes[0]] * 3)["ci95"] == [10.0, 10.0]
    assert metrics.t_interval is t_interval and metrics.Interval is Interval


def test_a_non_finite_cost_is_refused_not_averaged():
    with pytest.raises(ValueError, match="values holds a non-finite value"):
        policy_summary([{"cost": math.nan, "success": False, "return": 0.0, "length": 1}])
