"""The sweep runner: resume without re-running, tolerate interrupts, record failures."""

from __future__ import annotations

import json
import multiprocessing.util
import subprocess
import sys

import pytest

from chronoenv.app.compare.specs import TrialSpec, WorldSpec
from chronoenv.app.compare.store import TRIALS_FILE, TruncatedLineWarning, data_fingerprint
from chronoenv.app.compare.sweep import backend_context, run_sweep
from chronoenv.app.compare.task_envs import TASKS
from chronoenv.app.compare.trial import run_trial

CALLS: list[str] = []


def counting_trial(spec, forecast):
    CALLS.append(spec.key)
    return run_trial(spec, forecast)


def flaky_trial(spec, forecast):
    CALLS.append(spec.key)
    if spec.seed == 1:
        raise ValueError("seed 1 fails")
    return run_trial(spec, forecast)


def specs(models=("static", "oracle", "mean"), seeds=(0, 1)) -> list[TrialSpec]:
    options = TASKS["nav"].options()
    return [
        TrialSpec(WorldSpec(), "nav", {"name": m}, "expected", seed, 2, options)
        for m in models
        for seed in seeds
    ]


def sweep(out, trial=counting_trial, wanted=None):
    CALLS.clear()
    return run_sweep(
        wanted or specs(), out, n_jobs=1, progress=False, trial=trial, log=lambda _: None
    )


def test_a_second_run_executes_no_trial_and_returns_the_same_records(tmp_path):
    first = sweep(tmp_path)
    assert len(CALLS) == 6 and first.ran == 6 and first.fitted == 1
    assert all(r["status"] == "ok" for r in first.records)
    second = sweep(tmp_path)
    assert CALLS == [] and second.ran == 0 and second.fitted == 0
    assert second.records == first.records
    assert len((tmp_path / TRIALS_FILE).read_text().splitlines()) == 6


def test_trials_without_a_forecast_run_in_the_fit_stage_and_only_once(tmp_path):
    wanted = specs(models=("mean", "static", "oracle"))
    result = sweep(tmp_path, wanted=wanted)
    baseline_keys = {s.key for s in wanted if s.model["name"] != "mean"}
    assert set(CALLS[:4]) == baseline_keys  # beside the fit, before the model rows
    assert sorted(CALLS) == sorted(s.key for s in wanted)
    assert [r["key"] for r in result.records] == [s.key for s in wanted]


def test_an_interrupted_run_resumes_from_a_partial_file(tmp_path):
    sweep(tmp_path)
    path = tmp_path / TRIALS_FILE
    lines = path.read_text().splitlines(keepends=True)
    finished = [json.loads(line)["key"] for line in lines[:3]]
    path.write_text("".join(lines[:3]) + lines[3][: len(lines[3]) // 2])  # killed mid-write
    with pytest.warns(TruncatedLineWarning, match="dropped a cut last line"):
        result = sweep(tmp_path)
    assert len(CALLS) == 3 and not set(CALLS) & set(finished)
    assert [r["key"] for r in result.records] == [s.key for s in specs()]
    assert all(r["status"] == "ok" for r in result.records)
    for line in path.read_text().splitlines():
        json.loads(line)  # every line is whole again


def test_a_file_written_with_the_static_model_spelled_none_resumes(tmp_path):
    first = sweep(tmp_path)
    path = tmp_path / TRIALS_FILE
    old_lines = []
    for line in path.read_text().splitlines():
        record = json.loads(line)
        if record["spec"]["model"] == {"name": "static"}:  # as earlier versions wrote it
            record["spec"]["model"] = {"name": "none"}
            key = {**json.loads(record["key"]), "model": {"name": "none"}}
            record["key"] = json.dumps(key, sort_keys=True, separators=(",", ":"))
        old_lines.append(json.dumps(record) + "\n")
    assert sum('"none"' in line for line in old_lines) == 2
    path.write_text("".join(old_lines))
    again = sweep(tmp_path)
    assert CALLS == [] and again.ran == 0
    assert again.records == first.records


def test_a_raising_trial_is_recorded_and_the_others_finish(tmp_path):
    result = sweep(tmp_path, flaky_trial)
    assert len(CALLS) == 6
    failed = [r for r in result.records if r["status"] == "error"]
    assert {r["spec"]["seed"] for r in failed} == {1} and len(failed) == 3
    assert failed[0]["error"]["type"] == "ValueError"
    assert failed[0]["error"]["message"] == "seed 1 fails"
    assert result.errors == failed
    assert all(r["status"] == "ok" for r in result.records if r["spec"]["seed"] == 0)
    again = sweep(tmp_path)  # failed trials run again; finished ones do not
    assert sorted(CALLS) == sorted(r["key"] for r in failed)
    assert not again.errors


def test_a_failing_forecast_fails_its_trials_only(tmp_path):
    wanted = [
        *specs(models=("none",), seeds=(0,)),
        TrialSpec(WorldSpec(), "nav", {"name": "hist", "bins": 0}, "expected", 0, 2, {}),
    ]
    result = sweep(tmp_path, wanted=wanted)
    ok, bad = result.records
    assert ok["status"] == "ok" and len(CALLS) == 1
    assert bad["status"] == "error" and bad["error"]["stage"] == "forecast"
    assert "bins" in bad["error"]["message"]


def stub_trial(spec, forecast):
    """A trial that reads no world: what is run, not what it gives, is under test."""
    CALLS.append(spec.key)
    return {
        "key": spec.key,
        "spec": spec.as_dict(),
        "status": "ok",
        "costs": [10.0] * spec.episodes,
        "done": [True] * spec.episodes,
        "error_metric": "mse",
        "prediction_error": {"mse": 0.1},
    }


def test_a_run_on_other_data_into_the_same_out_runs_its_own_trials(tmp_path):
    root = tmp_path / "data"
    root.mkdir()
    (root / "edges.data").write_text("0 1 1\n")
    wanted = [TrialSpec(WorldSpec("witham", {}, str(root)), "nav", {"name": "none"}, "x", 0, 1)]
    out = tmp_path / "out"
    assert sweep(out, stub_trial, wanted).ran == 1 and len(CALLS) == 1
    assert sweep(out, stub_trial, wanted).ran == 0 and CALLS == []
    (root / "edges.data").write_text("0 1 1\n5 1 0\n")  # the data changed
    again = sweep(out, stub_trial, wanted)
    assert again.ran == 1 and len(CALLS) == 1
    assert [r["data"] for r in again.records] == [data_fingerprint(wanted[0].world)]


def test_unknown_backends_and_misplaced_schedulers_are_named():
    with pytest.raises(ValueError, match="backend"), backend_context("spark"):
        pass
    with pytest.raises(ValueError, match="scheduler"), backend_context("loky", "tcp://127.0.0.1:1"):
        pass


@pytest.mark.slow
def test_the_loky_backend_gives_the_records_of_a_sequential_run(tmp_path):
    sequential = sweep(tmp_path / "one", trial=run_trial)
    parallel = run_sweep(specs(), tmp_path / "two", n_jobs=2, progress=False, log=lambda _: None)

    def results(records):
        return [{k: r[k] for k in ("key", "costs", "done", "prediction_error")} for r in records]

    assert results(parallel.records) == results(sequential.records)


def test_the_loky_resource_tracker_starts_without_its_cleanup_warnings(monkeypatch):
    # The tracker runs `python <interpreter flags> -c ...`: the flags a loky sweep sets must
    # silence its leak warnings there and nothing else.
    monkeypatch.setattr(sys, "warnoptions", list(sys.warnoptions))
    with backend_context("loky"):
        flags = multiprocessing.util._args_from_interpreter_flags()
    code = (
        "import warnings\n"
        "for text in ('resource_tracker: There appear to be 1 leaked semlock objects',\n"
        "             'another warning'):\n"
        "    warnings.warn_explicit(text, UserWarning, 'resource_tracker.py', 1,\n"
        "        module='joblib.externals.loky.backend.resource_tracker')\n"
    )
    run = subprocess.run([sys.executable, *flags, "-c", code], capture_output=True, text=True)
    assert "leaked semlock" not in run.stderr and "another warning" in run.stderr
