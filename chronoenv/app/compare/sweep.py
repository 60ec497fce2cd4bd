"""Run many trials through joblib, on one machine or a Dask/Ray cluster, resumably.

A sweep runs in two stages on the same backend:
1. the model forecasts its trials need, one job per distinct `forecast_key` (a fit shared
   by every seed and by tasks reading the same part), saved to OUT/forecasts/ as they come,
   with the trials that need none (the static and oracle rows) on the same workers;
2. the trials (`chronoenv.app.compare.trial.execute`), each given its forecast, each record
   appended to OUT/trials.jsonl and flushed as soon as it arrives.

Re-running with the same OUT skips the trials whose last record succeeded and the forecasts
already saved, both of the same input data (`store.data_fingerprint`), so an interrupt loses
at most the jobs in flight and a run on other data computes its own. A trial that raises (or
whose forecast fails) is recorded with its error and runs again on the next sweep; the
others go on.

Backends: "loky" (joblib's processes, the default), "dask" (`joblib.parallel_config(
backend="dask")` with a `dask.distributed.Client` of `scheduler`, or a local cluster when
no address is given) and "ray" (ray's joblib backend; `scheduler` is the `ray.init` address;
it cannot stream results, so they come, and are written, in chunks of twice its workers).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from joblib import Parallel, delayed, effective_n_jobs, parallel_config
from tqdm import tqdm

from chronoenv.app.compare.command import BACKENDS
from chronoenv.app.compare.specs import TrialSpec
from chronoenv.app.compare.store import (
    FORECASTS_DIR,
    TRIALS_FILE,
    ForecastStore,
    TrialLog,
    data_fingerprint,
    record_problem,
)
from chronoenv.app.compare.trial import (
    Trial,
    build_forecast_for,
    execute,
    failure,
    forecast_key,
    run_trial,
)
from chronoenv.core.forecast import Forecast

__all__ = ["BACKENDS", "SweepResult", "backend_context", "run_sweep"]


class SweepResult:
    """What a sweep leaves: the latest record of each requested trial, in request order,
    and how many trials and forecasts it ran."""

    def __init__(self, records: list[dict], ran: int, fitted: int, skipped_lines: int):
        self.records = records
        self.ran = ran
        self.fitted = fitted
        self.skipped_lines = skipped_lines

    @property
    def errors(self) -> list[dict]:
        return [r for r in self.records if r.get("status") != "ok"]


@contextlib.contextmanager
def backend_context(backend: str, scheduler: str | None = None) -> Iterator[None]:
    """The joblib configuration of `backend` for the Parallel calls inside the block."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "loky":
        if scheduler is not None:
            raise ValueError("--scheduler needs --backend dask or ray")
        _quiet_resource_tracker()
        # Each worker starts watching this process as it starts (not at its first job: a
        # worker killed before it got one would otherwise stay behind).
        with parallel_config(backend="loky", initializer=_start_worker, initargs=(os.getpid(),)):
            yield
    elif backend == "dask":
        try:
            from dask.distributed import Client
        except ImportError as err:
            raise ValueError(
                "backend 'dask' needs dask.distributed: pip install 'chronoenv[dask]'"
            ) from err
        try:
            client = Client(scheduler) if scheduler else Client(processes=True)
        except (OSError, TimeoutError) as err:  # distributed raises OSError on a timeout
            where = f"the Dask scheduler {scheduler}" if scheduler else "a local Dask cluster"
            raise ValueError(f"cannot reach {where}: {str(err).splitlines()[0]}") from err
        with client, parallel_config(backend="dask", wait_for_workers_timeout=60, client=client):
            yield
    else:
        try:
            import ray
            from ray.util.joblib import register_ray
        except ImportError as err:
            raise ValueError("backend 'ray' needs ray: pip install 'chronoenv[ray]'") from err
        register_ray()
        started = not ray.is_initialized()
        if started:
            ray.init(address=scheduler, log_to_driver=False)
        try:
            with parallel_config(backend="ray"):
                yield
        finally:
            if started:
                ray.shutdown()


def run_sweep(
    specs: Sequence[TrialSpec],
    out: str | Path,
    backend: str = "loky",
    n_jobs: int = -1,
    scheduler: str | None = None,
    progress: bool = True,
    trial: Trial = run_trial,
    log: Callable[[str], None] = print,
) -> SweepResult:
    """Run the trials of `specs` not yet finished in OUT (see the module doc).

    `trial` is the trial function (a module-level function, so that workers can import
    it); `n_jobs` the parallel jobs of the local backends (-1: every core).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    trials = TrialLog(out / TRIALS_FILE, record_problem)
    trials.repair()
    unique = list({spec.key: spec for spec in specs}.values())
    roots = {(s.world.name, s.world.data_dir): s.world for s in unique}  # a fingerprint per root
    fingerprints = {root: data_fingerprint(world) for root, world in roots.items()}
    data = {s.key: fingerprints[s.world.name, s.world.data_dir] for s in unique}
    finished = trials.finished(data)
    todo = [spec for spec in unique if spec.key not in finished]
    if len(unique) > len(todo):
        log(f"resuming: {len(unique) - len(todo)} of {len(unique)} trials already in {trials.path}")
    store = ForecastStore(out / FORECASTS_DIR)
    forecasts: dict[tuple[str | None, str], Forecast] = {}
    failures: dict[tuple[str | None, str], Exception] = {}
    fitted = 0
    needed = {
        (key, data[spec.key]): spec for spec in todo if (key := forecast_key(spec)) is not None
    }
    for key, fingerprint in needed:
        saved = store.load(key, fingerprint)
        if saved is not None:
            forecasts[key, fingerprint] = saved
    missing = [(entry, spec) for entry, spec in needed.items() if entry not in forecasts]
    # The trials that need no forecast run beside the fits: a worker done with the short
    # fits would otherwise idle while the longest one runs.
    baselines = [spec for spec in todo if forecast_key(spec) is None] if missing else []

    def log_trial(record: dict, bar: tqdm) -> None:
        trials.append({**_serialisable(record), "data": data[record["key"]]})
        bar.set_postfix_str(f"{record['spec']['task']} {record['status']}")

    with backend_context(backend, scheduler):
        for (key, fingerprint), fit in _fits_beside(
            missing, baselines, trial, n_jobs, scheduler is None, progress, log_trial
        ):
            if isinstance(fit, Forecast):
                store.save(key, fit, fingerprint)
                forecasts[key, fingerprint] = fit
                fitted += 1
            else:
                failures[key, fingerprint] = fit
        runnable = []
        ran_already = {spec.key for spec in baselines}
        for spec in todo:
            entry = (forecast_key(spec), data[spec.key])
            if entry in failures:
                trials.append(
                    {**failure(spec, failures[entry], stage="forecast"), "data": entry[1]}
                )
            elif spec.key not in ran_already:
                runnable.append((spec, forecasts.get(entry)))
        if runnable:
            jobs = _parallel_map(
                execute, [(trial, *job) for job in runnable], n_jobs, watch=scheduler is None
            )
            bar = tqdm(jobs, total=len(runnable), desc="trials", unit="trial", disable=not progress)
            for record in bar:
                log_trial(record, bar)
    latest = trials.latest(data)
    records = [latest[spec.key] for spec in unique if spec.key in latest]
    return SweepResult(records, len(todo), fitted, trials.skipped_lines)


# loky's resource tracker, a process of its own that outlives an interrupted sweep, warns
# on stderr of the semaphores the killed workers left (and unlinks them itself): after a
# Ctrl-C that is noise after the one line the CLI promises. It starts with this process's
# -W options (multiprocessing's interpreter flags), so a filter in sys.warnoptions reaches it.
TRACKER_WARNINGS = (
    "ignore:resource_tracker:UserWarning:joblib.externals.loky.backend.resource_tracker"
)


def _quiet_resource_tracker() -> None:
    """Have loky's resource tracker, when it starts, keep its cleanup warnings to itself."""
    if TRACKER_WARNINGS not in sys.warnoptions:
        sys.warnoptions.append(TRACKER_WARNINGS)


def _parallel_map(
    function: Callable, arguments: Sequence[tuple], n_jobs: int, watch: bool = True
) -> Iterator:
    """`function(*args)` for each tuple of `arguments` on the active backend, each result as
    soon as it is ready; on a backend without generators (ray), chunk by chunk.

    With `watch`, each worker process exits when this process dies (`_bound_to`; loky's
    workers watch from their start, see `backend_context`): loky keeps idle workers for
    minutes, and a killed run must not leave them behind. Workers of a remote cluster (a
    given scheduler) are not this process's to end: pass watch=False.
    """
    owner = (socket.gethostname(), os.getpid()) if watch else None
    jobs = [(function, owner, *args) for args in arguments]
    try:
        parallel = Parallel(n_jobs=n_jobs, return_as="generator_unordered")
    except ValueError as error:
        if "return_as" not in str(error):
            raise
    else:
        with warnings.catch_warnings():
            # An interrupted sweep cancels the trials in flight; its rerun resumes them.
            warnings.filterwarnings("ignore", "[0-9]+ tasks which were still being processed")
            yield from parallel(delayed(_bound_to)(*job) for job in jobs)
        return
    chunk = 2 * effective_n_jobs(n_jobs)
    parallel = Parallel(n_jobs=n_jobs)
    for first in range(0, len(jobs), chunk):
        yield from parallel(delayed(_bound_to)(*job) for job in jobs[first : first + chunk])


def _bound_to(function: Callable, owner: tuple[str, int] | None, *args):
    """`function(*args)`, run in a process that first makes sure it ends when `owner` (host,
    pid), the sweep's process, does."""
    if owner is not None and owner[0] == socket.gethostname() and owner[1] != os.getpid():
        _watch(owner[1])
    return function(*args)


_watched: set[int] = set()
WATCH_INTERVAL_S = 0.5


def _start_worker(pid: int) -> None:
    """A loky worker's start: Ctrl-C is this process's to handle (a terminal sends SIGINT to
    the whole process group, and a worker would print its own traceback), and the worker
    ends when `pid` is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _watch(pid)


def _watch(pid: int) -> None:
    """Start (once per process) a daemon thread that ends this process as soon as `pid` is
    gone: a direct child sees its parent change, a grandchild (a Dask worker under its
    nanny) sees `pid` disappear."""
    if pid in _watched or pid == os.getpid():
        return
    _watched.add(pid)
    child = os.getppid() == pid

    def alive() -> bool:
        if child:
            return os.getppid() == pid
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:  # a process of another user now has that pid
            return False
        return True

    def watch() -> None:
        while alive():
            time.sleep(WATCH_INTERVAL_S)
        os._exit(1)  # the sweep is gone: nobody will read this worker's results

    threading.Thread(target=watch, name=f"exit-with-{pid}", daemon=True).start()


def _fits_beside(
    missing: Sequence[tuple[tuple[str, str], TrialSpec]],
    baselines: Sequence[TrialSpec],
    trial: Trial,
    n_jobs: int,
    watch: bool,
    progress: bool,
    log_trial: Callable[[dict, tqdm], None],
) -> Iterator[tuple[tuple[str, str], Forecast | Exception]]:
    """Each (entry, forecast or exception) of the `missing` fits, as they come, with the
    `baselines` trials run on the same workers (their records go to `log_trial`)."""
    if not missing:
        return
    jobs = [(_fit, *job) for job in missing] + [(execute, trial, s, None) for s in baselines]
    desc = "forecasts and baseline trials" if baselines else "forecasts"
    bar = tqdm(
        _parallel_map(_call, jobs, n_jobs, watch=watch),
        total=len(jobs),
        desc=desc,
        unit="job",
        disable=not progress,
    )
    for result in bar:
        if isinstance(result, dict):
            log_trial(result, bar)
        else:
            yield result


def _call(function: Callable, *args):
    """`function(*args)`: one job of a stage that mixes fits and trials."""
    return function(*args)


def _fit(entry: tuple[str, str], spec: TrialSpec) -> tuple[tuple[str, str], Forecast | Exception]:
    """The forecast of `entry` (forecast key, data fingerprint), or the exception that
    building it raised."""
    try:
        return entry, build_forecast_for(spec)
    except Exception as error:  # a failed fit fails its trials, not the sweep
        return entry, error


def _serialisable(record: dict) -> dict:
    """`record`, or an error record if it does not encode as strict JSON (a NaN, say)."""
    try:
        json.dumps(record, allow_nan=False)
    except (TypeError, ValueError) as error:
        spec = TrialSpec.from_dict(record["spec"])
        bad = failure(spec, ValueError(f"the trial's record is not valid JSON: {error}"))
        return {**bad, "seconds": record.get("seconds"), "pid": record.get("pid")}
    return record
