"""The sweep on a real Dask cluster (scheduler and two workers as processes on 127.0.0.1)
and on Ray's joblib backend: the same records as a sequential run, computed elsewhere."""

from __future__ import annotations

import os

import pytest
from world_folders import write_office

from chronoenv.app.compare.command import folder_spec
from chronoenv.app.compare.specs import TrialSpec, WorldSpec
from chronoenv.app.compare.sweep import run_sweep
from chronoenv.app.compare.task_envs import TASKS


def specs() -> list[TrialSpec]:
    options = TASKS["terminal"].options()
    return [
        TrialSpec(WorldSpec(), "terminal", {"name": m}, "shift", seed, 2, options)
        for m in ("none", "oracle", "hist")
        for seed in (0, 1)
    ]


def results(records) -> list[dict]:
    return [{k: r[k] for k in ("key", "status", "costs", "prediction_error")} for r in records]


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    out = tmp_path_factory.mktemp("sequential")
    return run_sweep(specs(), out, n_jobs=1, progress=False, log=lambda _: None).records


@pytest.mark.slow
def test_a_world_folder_sweeps_on_a_dask_cluster_as_in_one_process(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    world = folder_spec(str(write_office(tmp_path / "office", n_rooms=4, days=14)))
    assert world is not None
    options = TASKS["nav"].options()
    folder_specs = [
        TrialSpec(world, "nav", {"name": m}, "expected", seed, 2, options)
        for m in ("static", "hist")
        for seed in (0, 1)
    ]
    alone = run_sweep(folder_specs, tmp_path / "alone", n_jobs=1, progress=False, log=print)
    cluster = distributed.LocalCluster(
        processes=True, n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
    )
    try:
        spread = run_sweep(
            folder_specs,
            tmp_path / "dask",
            "dask",
            scheduler=cluster.scheduler_address,
            progress=False,
            log=lambda _: None,
        )
    finally:
        cluster.close()
    assert [r["status"] for r in alone.records] == ["ok"] * 4
    assert results(spread.records) == results(alone.records)
    assert {r["pid"] for r in spread.records}.isdisjoint({os.getpid()})  # the workers loaded it


@pytest.mark.slow
def test_a_sweep_on_a_dask_cluster(tmp_path, sequential):
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(
        processes=True, n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
    )
    try:
        first, again = (
            run_sweep(
                specs(),
                tmp_path,
                "dask",
                scheduler=cluster.scheduler_address,
                progress=False,
                log=lambda _: None,
            )
            for _ in range(2)
        )
    finally:
        cluster.close()
    assert results(first.records) == results(sequential)
    assert first.ran == 6 and first.fitted == 1
    assert {r["pid"] for r in first.records}.isdisjoint({os.getpid()})  # run by the workers
    assert again.ran == 0 and again.records == first.records


@pytest.mark.slow
def test_a_sweep_on_ray(tmp_path, sequential):
    pytest.importorskip("ray")
    record = run_sweep(specs(), tmp_path, "ray", progress=False, log=lambda _: None)
    assert results(record.records) == results(sequential)
    assert {r["pid"] for r in record.records}.isdisjoint({os.getpid()})
