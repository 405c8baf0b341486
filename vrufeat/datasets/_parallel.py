"""Parse the files of a data set in parallel (joblib) while they are still being read."""

import collections
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor

from joblib import Parallel, cpu_count, delayed, effective_n_jobs
from joblib._parallel_backends import LokyBackend
from joblib.parallel import get_active_backend

#: Beyond this many parsing processes, reading (decompression) is the bottleneck.
MAX_WORKERS = 4
#: With the default ``n_jobs``, each worker must get at least this many tasks (where
#: their number is known): a worker's start and its first parse are slower than the
#: in-process parse of a task or two (4 scaled PIE files: 0.36 s in 2 workers, 0.25 s
#: in this process).
MIN_TASKS_PER_WORKER = 4


def parallel_map(func, tasks, n_jobs=None, n_tasks=None):
    """Yield ``(key, func(*args))`` for each ``(key, args)`` of ``tasks``, in order.

    ``tasks`` is consumed lazily (a few tasks ahead of the workers), so that a
    file is parsed while the next ones are read and at most a few files are in
    memory at once.

    Parameters
    ----------
    func : callable
        A module-level function (it is sent to worker processes).
    tasks : iterable of (key, tuple)
        Keys to pass through and the arguments of ``func``.
    n_jobs : int or None, default=None
        Worker processes, at most ``MAX_WORKERS``: -1 every core; None the
        idle cores (:func:`idle_cores`), unless a :func:`joblib.parallel_config`
        context sets ``n_jobs`` or a backend other than loky: then as in
        scikit-learn (1 unless the context sets ``n_jobs``). One worker
        parses in this process. Where joblib's default backend (loky) would
        start the workers and fork is available, they are forked instead (see
        :func:`_forked`); any other backend of a :func:`joblib.parallel_config`
        context is used as it is.
    n_tasks : int or None, default=None
        How many tasks there are, where the caller knows: the default
        ``n_jobs`` then starts at most one worker per
        ``MIN_TASKS_PER_WORKER`` tasks.

    Yields
    ------
    key, result

    Examples
    --------
    >>> from vrufeat.datasets._parallel import parallel_map
    >>> list(parallel_map(divmod, [("a", (7, 2)), ("b", (9, 4))], n_jobs=2))
    [('a', (3, 1)), ('b', (2, 1))]
    """
    backend, context_jobs = get_active_backend()
    default = type(backend) is LokyBackend and context_jobs is None
    if n_jobs is None and default:
        n_jobs = idle_cores()
        if n_tasks is not None:
            n_jobs = min(n_jobs, max(1, n_tasks // MIN_TASKS_PER_WORKER))
    else:
        n_jobs = effective_n_jobs(n_jobs)
    n_jobs = min(n_jobs, MAX_WORKERS)
    if n_jobs == 1:
        for key, args in tasks:
            yield key, func(*args)
        return
    if isinstance(backend, LokyBackend) and "fork" in multiprocessing.get_all_start_methods():
        yield from _forked(func, tasks, n_jobs)
        return
    keys = collections.deque()

    def calls():
        for key, args in tasks:
            keys.append(key)
            yield delayed(func)(*args)

    for result in Parallel(n_jobs=n_jobs, return_as="generator")(calls()):
        yield keys.popleft(), result


def idle_cores():
    """The cores this process may use (:func:`joblib.cpu_count`) less those other
    processes keep busy now (:func:`busy_elsewhere`), at least 1: parsing in more
    processes than idle cores is slower than parsing in one (the workers' inputs and
    results are copied between them).

    Examples
    --------
    >>> from vrufeat.datasets._parallel import idle_cores
    >>> idle_cores() >= 1
    True
    """
    return max(1, cpu_count() - round(busy_elsewhere()))


def busy_elsewhere():
    """How many tasks of other processes are running or waiting for a core, now.

    On Linux, the runnable tasks of ``/proc/loadavg`` less the running threads
    of this process (numpy's may still spin after an import): the median of
    nine snapshots 0.5 ms apart, about 8 ms in all (three snapshots missed a
    busy loop on the other core in 1 call of 20). Elsewhere, the load average
    of the last minute. Not the load average on Linux: it trails by a minute,
    so a load run right after another busy program (a benchmark's loop, a test
    run) saw the cores as busy and parsed in one process; and it counts tasks
    waiting on disk or network, which keep no core busy (this machine's read
    1.1 with its cores idle).

    Examples
    --------
    >>> from vrufeat.datasets._parallel import busy_elsewhere
    >>> busy_elsewhere() >= 0
    True
    """
    try:
        snapshots = []
        for _ in range(9):
            snapshots.append(_runnable() - _running_threads())
            time.sleep(0.0005)
    except (OSError, IndexError, ValueError):
        return os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
    return max(0, sorted(snapshots)[4])


def _runnable():
    with open("/proc/loadavg", "rb") as f:
        return int(f.read().split()[3].split(b"/")[0])


def _running_threads():
    running = 0
    for task in os.scandir("/proc/self/task"):
        try:
            with open(os.path.join(task.path, "stat"), "rb") as f:
                running += f.read().rpartition(b")")[2].split()[0] == b"R"
        except FileNotFoundError:  # the thread ended
            pass
    return running


def _forked(func, tasks, n_jobs):
    """:func:`parallel_map` in ``n_jobs`` forked processes.

    Not joblib's: loky's workers are fresh interpreters that import numpy and the
    readers anew, which takes longer than a 2-core machine saves by parsing in two
    processes (a load runs once), and joblib's ``multiprocessing`` backend, which
    forks, cannot hand results back as they come (``return_as="generator"``).
    """
    pool = ProcessPoolExecutor(n_jobs, mp_context=multiprocessing.get_context("fork"))
    try:
        # The workers are forked now, before ``tasks`` starts the archive's reading thread.
        pool.submit(int).result()
        pending = collections.deque()
        for key, args in tasks:
            pending.append((key, pool.submit(func, *args)))
            while len(pending) > 4 * n_jobs:  # bounds the bytes in flight
                key, future = pending.popleft()
                yield key, future.result()
        for key, future in pending:
            yield key, future.result()
    finally:
        pool.shutdown(cancel_futures=True)
