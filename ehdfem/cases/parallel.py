"""Independent tasks on dask.distributed or in this process, and their ideal speed-up.

The one place that creates the dask cluster and client of ``ehdfem sweep``
(:func:`ehdfem.cases.sweep.sweep`) and of the studies that farm out independent
cases (``studies/testrig_running_in``): a ``LocalCluster`` of worker processes with
one thread each by default, the workers of a running scheduler given its address,
or no dask at all (``"serial"``). dask is imported only when a cluster is used.

:func:`run_tasks` submits the tasks and hands each outcome back in this process as
it finishes (so the caller can write it to disk at once: a killed run loses only the
unfinished tasks). :func:`lpt_makespan` and :func:`ideal_speedup` tell from the tasks'
measured times what more workers could gain at best.
"""

from __future__ import annotations

import heapq
import logging
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from contextlib import ExitStack, contextmanager

from ..linalg.memory import tuned_allocator_environ

__all__ = ["SERIAL", "check_workers", "cores", "dask_client", "ideal_speedup", "lpt_makespan", "run_tasks"]

logger = logging.getLogger(__name__)

#: the ``scheduler`` that runs the tasks in this process, one after the other, without dask
SERIAL = "serial"

#: variables of dask's worker environment (``distributed.nanny.pre-spawn-environ``) that a
#: ``LocalCluster`` of :func:`dask_client` leaves out (see there)
WORKER_ENVIRON_DROPPED = ("MALLOC_TRIM_THRESHOLD_",)


def cores() -> int:
    """The processor cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def check_workers(n_workers) -> None:
    """ValueError unless ``n_workers`` is None or an integer >= 1."""
    if n_workers is not None and (isinstance(n_workers, bool) or not isinstance(n_workers, int)
                                  or n_workers < 1):
        raise ValueError(f"n_workers must be an integer >= 1, got {n_workers!r}")


def _restore_environ(saved: Mapping) -> None:
    """Set the variables of ``saved`` back to their values (None: unset)."""
    for name, value in saved.items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value


@contextmanager
def dask_client(scheduler=None, *, n_workers: int | None = None, n_tasks: int | None = None,
                cluster_options: Mapping | None = None):
    """A ``distributed.Client`` for the duration of the ``with`` block.

    Parameters
    ----------
    scheduler : None, str or distributed.Client
        None: a ``LocalCluster`` of ``n_workers`` processes with one thread each
        (default ``min(cores, n_tasks)``), started here and closed at the end; an
        address (``"tcp://host:8786"``): a ``Client`` connected to that scheduler
        (closed at the end, the scheduler is not); a ``Client``: used as it is.
    n_workers : int, optional
        Worker processes of the ``LocalCluster`` (ignored otherwise).
    n_tasks : int, optional
        The tasks to run: the default ``LocalCluster`` has no more workers than that.
    cluster_options : mapping, optional
        More keywords for ``distributed.LocalCluster`` (``memory_limit``,
        ``dashboard_address``; the dashboard is off unless one is given).

    Raises
    ------
    TypeError
        For a ``scheduler`` of another type (``"serial"`` included: it needs no client).
    ValueError
        For ``n_workers`` not an integer >= 1.
    """
    check_workers(n_workers)
    import dask
    from distributed import Client, LocalCluster

    with ExitStack() as stack:
        if scheduler is None:
            # dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536: glibc then hands
            # every freed block above 64 KB back to the kernel and faults it in again on the
            # next allocation. A load cycle of the rig's film allocates such arrays at every
            # Newton step: measured 89 000 minor page faults per second and 40 % system time
            # per worker, each cycle 2.4 times slower than in a plain process. The workers
            # get the allocator of `ehdfem run` instead (tune_allocator), unless the
            # environment of the process that starts them sets it: then they inherit that.
            environ = {k: v for k, v in
                       dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
                       if k not in WORKER_ENVIRON_DROPPED}
            environ.update(tuned_allocator_environ())
            # the nanny writes these into this process's os.environ when it spawns a worker;
            # they are put back as they were when the cluster closes
            stack.callback(_restore_environ, {k: os.environ.get(k) for k in environ})
            stack.enter_context(dask.config.set({"distributed.nanny.pre-spawn-environ": environ}))
            n = n_workers or max(1, min(cores(), n_tasks or cores()))
            options = {"dashboard_address": None, **(cluster_options or {})}
            if options["dashboard_address"] is None:
                # no dashboard; the scheduler's other HTTP routes (metrics, health) on a free
                # port, not on 8787, which a second cluster on the machine would find taken
                sched = dict(options.get("scheduler_kwargs") or {})
                sched.setdefault("dashboard_address", ":0")
                options["scheduler_kwargs"] = sched
            cluster = stack.enter_context(
                LocalCluster(n_workers=n, threads_per_worker=1, processes=True, **options)
            )
            client = stack.enter_context(Client(cluster))
            logger.info("LocalCluster of %d worker processes", n)
        elif isinstance(scheduler, str) and scheduler == SERIAL:
            raise TypeError("scheduler 'serial' runs without dask: it has no client")
        elif isinstance(scheduler, str):
            client = stack.enter_context(Client(scheduler))
            logger.info("dask scheduler at %s", scheduler)
        elif isinstance(scheduler, Client):
            client = scheduler
        else:
            raise TypeError(
                f"scheduler must be None, 'serial', an address or a distributed.Client, "
                f"got {scheduler!r}"
            )
        yield client


def run_tasks(func: Callable, tasks: Sequence, on_done: Callable, *, scheduler=None,
              n_workers: int | None = None, cluster_options: Mapping | None = None,
              upload_files: Sequence = (), key_prefix: str = "ehdfem") -> None:
    """Run ``func(*args)`` for every ``(item, args)`` of ``tasks``; ``on_done`` gets each outcome.

    Parameters
    ----------
    func : callable
        A module-level function (the workers import its module: a module that is not
        installed there goes in ``upload_files``).
    tasks : sequence of (item, tuple)
        ``item`` identifies the task for ``on_done``; ``args`` are ``func``'s arguments
        (picklable).
    on_done : callable
        ``on_done(item, result, error)``, called in this process as each task finishes,
        in the order they finish: ``error`` None and the return value of ``func``, or
        ``result`` None and ``error`` ("Type: message") when the task raised or its
        worker was lost.
    scheduler : None, "serial", str or distributed.Client
        ``"serial"`` (:data:`SERIAL`): in this process, in order, without dask; an
        exception of ``func`` propagates (plain tracebacks, for debugging). Otherwise
        as :func:`dask_client`.
    n_workers, cluster_options :
        The ``LocalCluster``'s (:func:`dask_client`).
    upload_files : sequence of path
        Python files sent to every worker, present and later ones, and imported there
        (the ``UploadFile`` worker plugin), such as a study's module beside its script.
    key_prefix : str
        Names the tasks on the dask dashboard.
    """
    check_workers(n_workers)
    if isinstance(scheduler, str) and scheduler == SERIAL:
        for item, args in tasks:
            on_done(item, func(*args), None)
        return
    if not tasks:
        return
    from distributed import as_completed
    from distributed.diagnostics.plugin import UploadFile

    with dask_client(scheduler, n_workers=n_workers, n_tasks=len(tasks),
                     cluster_options=cluster_options) as client:
        for path in upload_files:
            # to the workers only (Client.upload_file would also import it into the scheduler,
            # which for a LocalCluster is this process: the caller's module would be replaced)
            client.register_plugin(UploadFile(str(path)), name=f"ehdfem-upload-{path}")
        futures = {}
        for i, (item, args) in enumerate(tasks):
            fut = client.submit(func, *args, pure=False,
                                key=f"{key_prefix}-{i}-{time.time_ns()}")
            futures[fut] = item
        try:
            for fut in as_completed(futures):
                item = futures[fut]
                if fut.status == "finished":
                    on_done(item, fut.result(), None)
                else:  # the task raised, or its worker died or it was lost
                    exc = fut.exception() if fut.status == "error" else None
                    on_done(item, None, f"{type(exc).__name__}: {exc}" if exc
                            else f"task {fut.status}")
        finally:
            for fut in futures:
                if not fut.done():
                    fut.cancel()


def lpt_makespan(times: Sequence[float], workers: int) -> float:
    """The makespan of the longest-processing-time-first schedule of ``times`` on ``workers``.

    Each task, longest first, goes to the worker that is free first (Graham's LPT
    rule: at most 4/3 - 1/(3 workers) times the optimal makespan). Tasks are
    independent and run whole on one worker; start-up and transfer times are not
    counted.

    Raises
    ------
    ValueError
        For ``workers`` not an integer >= 1 or a time that is negative or not finite.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    ts = [float(t) for t in times]
    bad = [t for t in ts if not (math.isfinite(t) and t >= 0.0)]
    if bad:
        raise ValueError(f"times must be finite and >= 0, got {bad[0]!r}")
    loads = [0.0] * min(workers, max(len(ts), 1))
    for t in sorted(ts, reverse=True):
        heapq.heapreplace(loads, loads[0] + t)
    return max(loads)


def ideal_speedup(times: Sequence[float], workers: int) -> float:
    """``sum(times) / lpt_makespan(times, workers)``: the speed-up over one worker that
    ``workers`` workers reach at best with the LPT schedule (1.0 for no work)."""
    span = lpt_makespan(times, workers)
    return math.fsum(float(t) for t in times) / span if span > 0 else 1.0
