"""One parallel map for every study: any :class:`concurrent.futures.Executor`, order kept.

:func:`parallel_map` runs ``fn`` over ``items`` on the executor it is handed (a local
process pool, a thread pool, or a Dask client's ``get_executor()`` on a cluster) and
returns the results in the order of ``items``. Without an executor it makes a process
pool itself, forked where the platform allows it (the workers inherit the numba kernels
compiled or loaded here, instead of compiling them again), or runs in this process for
``workers=1``. The result of each item depends only on the item, so the results do not
depend on the number of workers.

:func:`dask_executor` gives the same interface on dask.distributed: a client of an existing
scheduler (``tcp://HOST:8786``), or of a :class:`distributed.LocalCluster` of worker
processes started here. Studies take an executor, never a pool: ``reproduce``, ``tune``
and ``sweep`` run unchanged on this machine or on a cluster.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from typing import TypeVar

from . import _validate as check
from ._signals import deferred

#: prctl(2) option: the signal a process gets when its parent dies
_PR_SET_PDEATHSIG = 1

T = TypeVar("T")
R = TypeVar("R")


def worker_count(workers: int | None = None) -> int:
    """Processes :func:`parallel_map` uses without an executor.

    Parameters
    ----------
    workers : int, optional
        Asked-for number, 1 to 64; the machine's CPU count if omitted.

    Returns
    -------
    int
        The number of processes (1: run in this process).
    """
    if workers is None:
        return os.cpu_count() or 1
    return check.integer("workers", workers, 1, 64)


def can_fork() -> bool:
    """Whether a forked process pool is available (it is on Linux and macOS).

    Returns
    -------
    bool
        True if the ``fork`` start method exists.
    """
    return "fork" in multiprocessing.get_all_start_methods()


def parallel_map(
    fn: Callable[[T], R],
    items: Iterable[T],
    *,
    executor: Executor | None = None,
    workers: int | None = None,
    progress: Callable[[R], None] | None = None,
) -> list[R]:
    """``[fn(x) for x in items]``, on an executor or a process pool, in the items' order.

    Parameters
    ----------
    fn : callable
        A function of one item; picklable (module level) when it runs in other processes.
    items : iterable
        The inputs; each (and each result) is pickled to and from other processes.
    executor : concurrent.futures.Executor, optional
        Where to run; ``workers`` is then ignored and the executor is left open.
    workers : int, optional
        Without an executor: processes of the pool made here (forked where available),
        the CPU count if omitted; 1, a single item or no ``fork`` runs in this process.
    progress : callable, optional
        Called with each result, in the items' order, as it becomes available.

    Returns
    -------
    list
        ``fn(item)`` for every item, in order.

    Examples
    --------
    >>> parallel_map(abs, [-2, 1, -3], workers=1)
    [2, 1, 3]
    """
    jobs = list(items)
    if executor is not None:
        return _collect(executor, fn, jobs, progress)
    with process_pool(max(1, min(worker_count(workers), len(jobs)))) as pool:
        if pool is not None:
            return _collect(pool, fn, jobs, progress)
    results = []
    for job in jobs:
        results.append(fn(job))
        if progress is not None:
            progress(results[-1])
    return results


@contextmanager
def process_pool(workers: int | None = None) -> Iterator[Executor | None]:
    """A forked process pool to hand to several :func:`parallel_map` calls, or None.

    Parameters
    ----------
    workers : int, optional
        Processes, the CPU count if omitted.

    Yields
    ------
    concurrent.futures.ProcessPoolExecutor or None
        The pool (shut down on exit); None for one worker or without ``fork``, meaning
        "run in this process".
    """
    n = worker_count(workers)
    if n <= 1 or not can_fork():
        yield None
        return
    with forked_pool(n) as pool:
        yield pool


@contextmanager
def forked_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A pool of exactly ``workers`` forked processes, one included.

    The processes fork at the first ``submit`` and keep what they import between jobs:
    a single worker given a job that imports a library now and the work that needs it
    later runs that work while this process computes something else (``nanostage
    simulate`` draws its figure so). Ctrl-C belongs to this process; a worker ends with
    SIGTERM and with this process's death. :func:`process_pool` is this for two or more.

    Parameters
    ----------
    workers : int
        Processes, 1 to 64; ``fork`` must be available (:func:`can_fork`).

    Yields
    ------
    concurrent.futures.ProcessPoolExecutor
        The pool: shut down on exit, its workers ended at once on an exception.
    """
    n = check.integer("workers", workers, 1, 64)
    ctx = multiprocessing.get_context("fork")
    pool = ProcessPoolExecutor(
        max_workers=n, mp_context=ctx, initializer=_worker_signals, initargs=(os.getpid(),)
    )
    try:
        yield pool
    except BaseException:
        # interrupted (Ctrl-C, SIGTERM) or failed: end the workers now instead of waiting
        # for their running jobs, so the command exits within a moment
        workers_alive = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in workers_alive:
            proc.terminate()
        for proc in workers_alive:
            proc.join(timeout=1.0)
        raise
    pool.shutdown(wait=True)


#: seconds to wait for a scheduler given by address
CONNECT_TIMEOUT_S = 10.0


def _distributed():
    try:
        import distributed
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError(
            "running on Dask needs dask.distributed: pip install 'nanostage[sweep]'"
        ) from None
    return distributed


@contextmanager
def dask_executor(scheduler: str | None = None, workers: int | None = None) -> Iterator[Executor]:
    """A :class:`concurrent.futures.Executor` on dask.distributed (``Client.get_executor()``).

    A task whose worker is lost (its process or machine dies) is run again on another
    worker by the scheduler; an exception raised by the task itself reaches ``result()``.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://HOST:8786``); without it a
        ``LocalCluster`` of ``workers`` processes, one thread each, is started here and
        shut down on exit.
    workers : int, optional
        Processes of the local cluster, 1 to 64 (the CPU count if omitted); ignored with
        ``scheduler``.

    Yields
    ------
    concurrent.futures.Executor
        The client's executor; ``executor.client`` is the :class:`distributed.Client`.

    Raises
    ------
    ValueError
        The scheduler cannot be reached within :data:`CONNECT_TIMEOUT_S` (the message
        names the address).
    """
    import logging

    distributed = _distributed()
    cluster = None
    if scheduler is None:
        cluster = distributed.LocalCluster(
            n_workers=worker_count(workers),
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
        client = distributed.Client(cluster)
    else:
        try:
            client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise ValueError(
                f"--scheduler {scheduler!r}: cannot connect within {CONNECT_TIMEOUT_S:g} s "
                f"({type(exc).__name__}: {exc})"
            ) from None
    try:
        yield client.get_executor()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _worker_signals(parent: int) -> None:
    """In a worker: Ctrl-C belongs to the parent (it ends the workers); SIGTERM ends it,
    and so does the parent's death, even by SIGKILL (Linux ``PR_SET_PDEATHSIG``): an
    orphaned worker would wait forever on a queue its siblings keep open."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    import ctypes

    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # not Linux: the worker ends with its queue
        return
    prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request took hold
        os._exit(1)


def _collect(executor: Executor, fn, jobs: list, progress) -> list:
    # a pool forks its workers while jobs are submitted: no signal may land in a fork
    with deferred():
        futures = [executor.submit(fn, job) for job in jobs]
    results = []
    for future in futures:
        results.append(future.result())
        if progress is not None:
            progress(results[-1])
    return results
