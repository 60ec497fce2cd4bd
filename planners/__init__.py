"""Planners that act on forecasts: time-dependent routes, oracle, static baseline, tasks."""
