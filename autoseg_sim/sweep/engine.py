"""Run the cases of a sweep on Dask distributed and gather their rows as they finish.

By default a ``LocalCluster`` of worker processes on this machine (``workers`` of them, one thread
each, ``memory_limit`` per worker); with ``scheduler="tcp://HOST:PORT"`` an existing cluster.
Every case is one task (``case_run.run_case``).  A case that fails returns an error row; a worker
that dies while running a case (killed by the nanny for memory, or crashed) makes that case an error
row too (the task is not retried: ``distributed.scheduler.allowed-failures`` is 0 for the sweep, and
a worker is sent one case at a time, ``worker-saturation`` 1.0, so it takes no other case with it), and
the sweep goes on with the other workers and a restarted one.  Cases finished earlier with the same
fingerprint are not submitted again (``case_run.finished_row``).

The workers are processes, not threads: the pipeline holds the GIL in much of its numpy glue, and
the nanny's environment pins numpy's, numba's and BLAS's threads to one per worker
(``OMP_NUM_THREADS=1``), so ``workers`` equal to the cores is the right default.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable

from ..errors import InputError
from .case_run import base_row, finished_row, run_case
from .spec import SweepSpec

Progress = Callable[[str, float], None]


def _noop(name: str, fraction: float) -> None:
    pass


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def _client(scheduler: str | None, workers: int | None, memory_limit: str):
    import dask
    from distributed import Client, LocalCluster

    dask.config.set({"distributed.scheduler.allowed-failures": 0,
                     # one task per worker thread at a time: a worker that dies takes only its own case
                     "distributed.scheduler.worker-saturation": 1.0,
                     "distributed.worker.daemon": False,
                     "distributed.admin.system-monitor.gil.enabled": False,
                     # the statistical profiler samples every thread's stack every 10 ms, holding the
                     # GIL; a sweep does not need it
                     "distributed.worker.profile.enabled": False,
                     # Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 in its workers: glibc then gives
                     # memory back after every large free, and the pipeline's many short-lived numpy
                     # arrays made every case 37 % slower (8 small cases, one process: 18.2 s, 24.9 s
                     # with the variable).  The thread caps stay.
                     "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1,
                                                             "OPENBLAS_NUM_THREADS": 1}})
    if scheduler is not None:
        if workers is not None:
            raise InputError("--workers is for the local cluster; an existing cluster (--scheduler) has its own")
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    n = default_workers() if workers is None else int(workers)
    if n < 1:
        raise InputError(f"--workers must be at least 1 (got {n})")
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, memory_limit=memory_limit,
                           dashboard_address=None, silence_logs=50)
    return Client(cluster), cluster


def _died_row(case, exc: BaseException) -> dict[str, Any]:
    row = base_row(case)
    name = type(exc).__name__
    if name == "KilledWorker":
        msg = "the worker running this case died (killed for exceeding its memory limit, or crashed)"
    else:
        first = (str(exc).splitlines() or [""])[0]
        msg = f"task failed: {name}: {first}"[:500]
    row.update({"error": msg, "worker": ""})
    return row


def warm_worker() -> str:
    """Import the pipeline in a worker (numpy, scipy, trimesh, Open3D, PyBullet, numba's caches), so
    the first case a worker runs does not pay it; returns the worker's name."""
    import importlib

    for name in ("autoseg_sim.workflow", "autoseg_sim.paint.deposition", "autoseg_sim.planning.plan",
                 "autoseg_sim.segmentation.pipeline", "autoseg_sim.sim.replay", "autoseg_sim.pictures"):
        importlib.import_module(name)
    from .case_run import worker_name

    return worker_name()


def local_client(workers: int | None = None, memory_limit: str = "auto"):
    """``(Client, LocalCluster)`` as ``run_sweep`` makes them, for callers that run several sweeps
    (or time one) on the same cluster; close both when done."""
    return _client(None, workers, memory_limit)


def run_sweep(spec: SweepSpec, out: str | os.PathLike, *, scheduler: str | None = None, workers: int | None = None,
              memory_limit: str = "auto", progress: Progress = _noop,
              runner: Callable[..., dict[str, Any]] = run_case, client=None) -> list[dict[str, Any]]:
    """The rows of every case of ``spec`` (in the spec's case order), running what is not finished.

    ``runner`` is ``case_run.run_case`` (tests pass one that crashes its worker); ``client`` an open
    Dask client to use instead of making one (it is left open).
    """
    out = Path(out)
    rows: dict[str, dict[str, Any]] = {}
    todo = []
    for case in spec.cases:
        done = finished_row(out, case, spec.outputs)
        if done is not None:
            rows[case.id] = {**done, "skipped": True}
        else:
            todo.append(case)
    total = len(spec.cases)
    progress("sweep", len(rows) / total if total else 1.0)
    if todo:
        from distributed import as_completed

        own = client is None
        if own:
            client, cluster = _client(scheduler, workers, memory_limit)
        try:
            futures = {client.submit(runner, case, str(out), spec.outputs, key=f"case-{case.id}", pure=False): case
                       for case in todo}
            for fut in as_completed(list(futures)):
                case = futures.pop(fut)
                try:
                    rows[case.id] = {**fut.result(), "skipped": False}
                except Exception as exc:  # the worker died, or the task could not run
                    rows[case.id] = {**_died_row(case, exc), "skipped": False}
                fut.release()  # a result lost with a dying worker later is not recomputed
                progress("sweep", len(rows) / total)
        finally:
            if own:
                client.close()
                if cluster is not None:
                    cluster.close()
    progress("sweep", 1.0)
    return [rows[c.id] for c in spec.cases]
