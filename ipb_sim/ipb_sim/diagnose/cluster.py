"""Many independent jobs on Dask distributed: an embedded ``LocalCluster`` or a scheduler the user runs.

Dask distributed is the field's standard Python task scheduler; one API covers a
laptop's cores and a lab's machines.  :func:`open_client` starts a
``LocalCluster`` of ``workers`` processes with one thread each (the diagnosis is
single-threaded numpy/numba; processes keep the GIL out of the way), or connects
to ``scheduler`` (``tcp://HOST:8786``, started with ``dask scheduler`` and
``dask worker tcp://HOST:8786 --nthreads 1`` on each machine).

A job whose function raises is run once more (``retries=1``); a job whose worker
dies is rescheduled on another worker, on the embedded cluster once
(``distributed.scheduler.allowed-failures`` = :data:`ALLOWED_FAILURES`; a
scheduler the user runs applies its own setting, dask's default 3).  Either way
only that job fails, as a :class:`JobFailed` result; the others go on.
"""
import contextlib
import logging
import os
from dataclasses import dataclass

#: Worker deaths a job survives on the embedded cluster (one retry, as for an exception).
ALLOWED_FAILURES = 1


@dataclass
class JobFailed:
    """The result of a job that failed after its retry: its exception's type and first line."""

    kind: str
    message: str

    def __str__(self):
        return f"{self.kind}: {self.message}" if self.message else self.kind


def default_workers():
    """Workers of the embedded cluster when none is asked for: one per core."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


@contextlib.contextmanager
def open_client(workers=None, scheduler=None):
    """A ``distributed.Client`` on an embedded ``LocalCluster`` or on ``scheduler``; closed on exit.

    Parameters
    ----------
    workers : int, optional
        Processes of the embedded cluster (one thread each); default :func:`default_workers`.
        Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running scheduler, ``tcp://HOST:PORT``.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler, timeout="20s") as client:
            yield client
        return
    # The scheduler's HTTP server (and dashboard, when bokeh is installed) binds a free loopback
    # port: dask's default 8787 may belong to another cluster on this machine.
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
        with LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                          dashboard_address="127.0.0.1:0", host="127.0.0.1",
                          silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            yield client


def describe(client):
    """``"2 workers at tcp://127.0.0.1:PORT"``: for progress lines."""
    n = len(client.scheduler_info().get("workers", {}))
    return f"{n} worker{'s' if n != 1 else ''} at {client.scheduler.address}"


def each_result(client, fn, items, ordered=False, retries=1):
    """Yield ``(index, fn(item))`` for every item, run on ``client``'s workers.

    ``ordered``: in item order, else as the jobs finish.  A job that still fails after
    its retry yields a :class:`JobFailed` in place of its result.  An interrupted
    caller (``KeyboardInterrupt``, a closed generator) cancels the jobs not yet done.
    """
    from distributed import as_completed

    futures = [client.submit(fn, item, retries=retries, pure=False) for item in items]
    index = {f.key: k for k, f in enumerate(futures)}
    try:
        for f in (futures if ordered else as_completed(futures)):
            yield index[f.key], _outcome(f)
    finally:
        client.cancel([f for f in futures if not f.done()])


def _outcome(future):
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - any job failure costs only that job (module docstring)
        text = str(exc).strip().splitlines()
        return JobFailed(type(exc).__name__, text[0] if text else "")


def map_results(fn, items, workers=1, scheduler=None, ordered=True):
    """Yield ``fn(item)`` for every item: the benchmark scripts' loop.

    In this process one after another when ``workers`` is 1 and there is no
    ``scheduler`` (a traceback stays a traceback), else on Dask (:func:`open_client`),
    where a failed job raises ``RuntimeError`` naming it.
    """
    items = list(items)
    if workers <= 1 and not scheduler:
        yield from map(fn, items)
        return
    with open_client(workers, scheduler) as client:
        for k, out in each_result(client, fn, items, ordered=ordered):
            if isinstance(out, JobFailed):
                raise RuntimeError(f"job {k} ({items[k]!r:.80}) failed: {out}")
            yield out
