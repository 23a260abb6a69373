"""Dask clusters for a sweep's cases: a local one (worker processes, one thread each) or an existing one."""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import sys
from collections.abc import Callable, Iterator

from ..errors import MissingExtraError, SweepError

__all__ = ["dask_client", "default_start_method", "THREAD_ENV", "WORKER_START_METHODS"]

#: Environment of the worker processes, set before they start (docs/sweeps.md).
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
# Dask settings of the local cluster (dask_client): the periodic work a sweep's cases do not need, less often
_QUIET_CLUSTER = {"admin.tick.interval": "1s", "admin.system-monitor.interval": "5s",
                  "worker.memory.monitor-interval": "1s", "scheduler.work-stealing": False,
                  "scheduler.active-memory-manager.start": False}
#: How a local cluster's worker processes start (multiprocessing's start methods; docs/sweeps.md).
WORKER_START_METHODS = ("fork", "spawn", "forkserver")


def default_start_method() -> str:
    """"fork" on Linux (workers inherit the imports: module docstring), else "spawn"."""
    return "fork" if sys.platform.startswith("linux") else "spawn"


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, *, connect_timeout_s: float = 5.0,
                worker_timeout_s: float = 60.0, start_method: str | None = None,
                prepare_fork: Callable[[], bool] | None = None) -> Iterator:
    """A ``distributed.Client``: on an existing cluster (``scheduler`` address), or on a local cluster.

    The local cluster: ``workers`` processes (default: the machine's cores), one thread each, started
    with :data:`THREAD_ENV`, without dashboard or worker profiler, with Dask's periodic housekeeping less
    often, started by ``start_method`` (one of :data:`WORKER_START_METHODS`; default
    :func:`default_start_method`; with "fork", ``prepare_fork()`` runs first, to import what the cases need, and
    its False falls back to "spawn": no threadpoolctl to limit the thread pools a forked worker inherited). On an
    existing
    cluster the workers' environment is theirs (``dask worker``'s nanny sets the same thread counts by
    default).

    Raises
    ------
    SweepError
        The scheduler cannot be reached within ``connect_timeout_s`` (the message names it), or has no
        worker after ``worker_timeout_s``; an unknown ``start_method`` or one this platform does not have.
    MissingExtraError
        Dask is not installed (``.fix``: the ``pip install``).
    """
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError:
        fix = 'pip install "nonholo_pin[sweep]"'
        raise MissingExtraError(f"a sweep on workers needs Dask, which is not installed: {fix} (or --workers 0 to run "
                                "the cases one after another in this process)", extra="sweep", fix=fix) from None

    if scheduler:
        try:
            client = Client(scheduler, timeout=connect_timeout_s)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler} within {connect_timeout_s:g} s ({exc}); "
                             f"start one (`dask scheduler`, then `dask worker {scheduler}`) or leave out --scheduler "
                             "to run on this machine", address=scheduler) from None
        with client:
            try:
                client.wait_for_workers(1, timeout=worker_timeout_s)
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"the Dask scheduler at {scheduler} has no worker after {worker_timeout_s:g} s "
                                 f"({exc}); start some with `dask worker {scheduler}`", address=scheduler) from None
            yield client
        return
    n = (os.cpu_count() or 1) if workers is None else int(workers)
    if n < 1:
        raise SweepError(f"a local cluster needs at least one worker, got {n}", option="workers", value=n)
    method = default_start_method() if start_method is None else start_method
    if method not in WORKER_START_METHODS:
        raise SweepError(f"unknown worker start method {method!r}; use one of {', '.join(WORKER_START_METHODS)}",
                         option="start_method", value=method)
    available = multiprocessing.get_all_start_methods()
    if method not in available:
        raise SweepError(f"the worker start method {method!r} is not available on {sys.platform} (it has "
                         f"{', '.join(available)}); pass --worker-start spawn", option="start_method", value=method)
    if method == "fork" and prepare_fork is not None and not prepare_fork():
        method = "spawn"
    env = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **THREAD_ENV}
    # no dashboard, so no use for the workers' statistical profiler, which samples the running case's stack
    # every 10 ms (its thread takes the GIL from the case); and the periodic callbacks a dashboard and a
    # memory-bound workload need, at their defaults every 20 ms (event-loop tick), 100 ms (memory monitor,
    # psutil) and 500 ms (system monitor), cost a worker's other threads 6-8 % of the case's CPU time (0.3-0.4 s
    # over 8 cases of 0.6 s, against 0.02 s at these intervals): a case is small and CPU-bound. Work stealing
    # and the active memory manager have nothing to do here (queued tasks, results of a few kB).
    config = {"distributed.nanny.pre-spawn-environ": env, "distributed.worker.profile.enabled": False,
              "distributed.worker.multiprocessing-method": method,
              **{f"distributed.{k}": v for k, v in _QUIET_CLUSTER.items()}}
    with dask.config.set(config):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    with cluster, Client(cluster) as client:
        yield client


