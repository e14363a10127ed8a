"""The worker processes the package starts, what each does first, and the one way every
batch of tasks is spread over them.

Three backends run a batch alike (:func:`backend`): in this process, on a pool of forked
processes (which inherit what this process built: designs, gain tables, nominals), or on a
Dask cluster (a local one of single-threaded workers, or any scheduler).

A child of this package dies with the process that started it (Linux's parent-death
signal; elsewhere it checks its parent once at start): a killed ``flexarm report`` or
``flexarm reproduce`` leaves no worker behind holding a pipe open. It ignores SIGINT, which
a terminal sends to the whole process group: the parent alone turns an interrupt into one
line and leaves a resumable store. And it computes on one BLAS thread
(:func:`~flexarm_mj.constants.worker_blas_threads`): the workers already fill the cores.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

from flexarm_mj.errors import ClusterError, ProtocolError

__all__ = ["default_workers", "die_with_parent", "child_init", "fork_pool", "exit_guard", "LOCAL_WORKER_ENV",
           "WORKER_PRELOAD", "local_cluster", "dask_client", "Serial", "ForkPool", "DaskCluster", "backend"]

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
#: Set ("1") in the environment of the Dask workers of the package's own local cluster: they
#: leave SIGINT to the study's process, as the forked pools' workers do.
LOCAL_WORKER_ENV = "FLEXARM_LOCAL_WORKER"


def default_workers() -> int:
    """The processors this process may run on (its affinity mask), at least 1."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def die_with_parent(parent_pid: int) -> None:
    """Make this process end when ``parent_pid`` ends: SIGKILL from the kernel on Linux
    once the parent is gone; and, everywhere, an exit now when it already is (the parent
    died before the signal was armed)."""
    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent_pid:
        os._exit(1)


def child_init(parent_pid: int) -> None:
    """What every worker process runs first (see the module docstring)."""
    from threadpoolctl import threadpool_limits

    from flexarm_mj.constants import worker_blas_threads

    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threadpool_limits(worker_blas_threads())


def fork_pool(workers: int):
    """A ProcessPoolExecutor of ``workers`` forked processes (each through
    :func:`child_init`), or None for fewer than 2 workers or a platform without fork:
    the children inherit every design, table and nominal built before the fork."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    if workers < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return None
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork"),
                               initializer=child_init, initargs=(os.getpid(),))


@contextlib.contextmanager
def exit_guard(what: str):
    """Inside the block, a call of ``os._exit`` or ``sys.exit`` from this thread (a user's
    controller or plant ending the process in the middle of a run) raises ProtocolError
    naming ``what`` instead, so the study records the run as an error and goes on. Other
    threads, and processes forked inside the block, exit as usual."""
    real, pid, me = os._exit, os.getpid(), threading.get_ident()

    def guarded(code):
        if os.getpid() == pid and threading.get_ident() == me:
            raise ProtocolError(f"{what} called os._exit({code}); a run may not end the process")
        real(code)

    os._exit = guarded
    try:
        yield
    except SystemExit as exc:
        raise ProtocolError(f"{what} called sys.exit({exc.code!r}); a run may not end the process") from None
    finally:
        os._exit = real


#: What a study's Dask worker imports as it starts (``dask worker ADDRESS --preload`` this).
WORKER_PRELOAD = "flexarm_mj.studies.preload"


def local_cluster(workers: int):
    """A LocalCluster of single-threaded worker processes, on Linux forked from one forkserver
    process that has imported the run layer (:mod:`flexarm_mj.studies.preload`; elsewhere
    spawned, see :func:`_start_method`): the workers start in a tenth of a second instead of
    each importing numpy, scipy, python-control, MuJoCo and numba for 2-3 s, and a later
    cluster of the same process reuses that server. BLAS
    threads are pinned to one per worker (in the environment the server and the workers
    inherit, and by the preload's ``dask_setup`` in each worker): the runs are many small
    matrix products, and two workers each spawning BLAS threads on two cores only
    oversubscribe them.

    Dask's nanny sets its workers' variables in this process's environment before it starts
    them and leaves them there (PYTHONHASHSEED, MALLOC_TRIM_THRESHOLD_, ...): they are undone
    once the workers have started, so that nothing this process starts later inherits them
    (a worker the nanny restarts later, after a crash, sets them again).
    Of Dask's defaults for the workers, MALLOC_TRIM_THRESHOLD_=65536 is dropped: with it
    glibc unmaps every freed large array and maps it again (and no longer adapts its mmap
    threshold), which makes the flexible inverse 1.7 times slower (the 4 s move, 2 modes:
    0.85 s against 0.51 s in a process with and without it); the workers keep the user's
    setting, if any."""
    import logging
    import os

    import dask
    from dask.distributed import LocalCluster

    from flexarm_mj.constants import worker_blas_threads
    from flexarm_mj.environ import preserved_environ

    blas = str(worker_blas_threads())
    with preserved_environ():  # the BLAS pins below, and whatever Dask sets, are undone after
        os.environ.update({k: blas for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")})
        method = _start_method()
        with dask.config.set({"distributed.worker.multiprocessing-method": method,
                              "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
            # env: a forked worker starts with its server's environment as it was when the
            # server started; Dask then sets these in it: this process's variables now
            # (one removed since stays set there) and the BLAS threads dask_setup pins.
            # Loopback only: a study's cluster (scheduler, workers, nannies, dashboard) is private to
            # this machine (":0" served the dashboard on every interface).
            # silence_logs: Dask's warnings (a worker closing slowly after Ctrl-C, a cancelled
            # task) are not the study's; what a run raised is in its row.
            return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                dashboard_address="127.0.0.1:0", preload=[WORKER_PRELOAD], silence_logs=logging.ERROR,
                                env={**os.environ, "FLEXARM_BLAS_THREADS": blas, LOCAL_WORKER_ENV: "1"})


def _start_method() -> str:
    """"forkserver" with the worker preload imported by the server on Linux, else Dask's
    default "spawn" (macOS forks unsafely once system frameworks are loaded, which is why
    Python spawns there; Windows cannot fork). A server already started by this process
    keeps the modules it was given; the workers' Dask preload then imports the rest."""
    import multiprocessing
    import sys

    import dask

    if not sys.platform.startswith("linux") or "forkserver" not in multiprocessing.get_all_start_methods():
        return "spawn"
    from distributed.utils import get_mp_context

    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        get_mp_context()  # Dask sets its own server preload (its dependencies) once: ours replaces it
    multiprocessing.get_context("forkserver").set_forkserver_preload(["distributed", WORKER_PRELOAD])
    return "forkserver"


def _probe(scheduler: str) -> None:
    """Open and close a TCP connection to a tcp:// or tls:// scheduler address: a refused or
    unroutable one fails here at once (OSError) instead of after Dask's connect timeout."""
    import socket
    from urllib.parse import urlsplit

    u = urlsplit(scheduler)
    if u.scheme in ("tcp", "tls") and u.hostname and u.port:
        socket.create_connection((u.hostname, u.port), timeout=5).close()


def dask_client(scheduler: str | None, workers: int):
    """(client, cluster or None): a Client of the scheduler at ``scheduler``, or of a new
    LocalCluster. An unreachable scheduler is a ClusterError within about 5 s."""
    from dask.distributed import Client

    if scheduler is None:
        cluster = local_cluster(workers)
        return Client(cluster), cluster
    try:
        _probe(scheduler)
        return Client(scheduler, timeout=5), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterError(f"cannot reach the Dask scheduler at {scheduler!r} within 5 s "
                           f"({type(exc).__name__}); is `dask scheduler` running there?") from None


# ------------------------------------------------------------------ backends
class Serial:
    """Every task in this process, one after the other."""

    workers = 1

    def run(self, fn, tasks, record) -> int:
        """``record(task, fn(task.payload))`` for each task; returns 0 (nothing is lost)."""
        for task in tasks:
            record(task, fn(task.payload))
        return 0

    def submit(self, fn, *args, **kwargs):
        """``fn(*args, **kwargs)`` now, as a finished future (its exception raised by ``result()``)."""
        from concurrent.futures import Future

        fut = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except Exception as exc:
            fut.set_exception(exc)
        return fut

    def close(self) -> None:
        """Nothing to release: the tasks ran in this process."""


class ForkPool:
    """The tasks on a pool of forked processes (:func:`fork_pool`), which inherit what
    this process built before the pool started."""

    def __init__(self, pool):
        self.pool, self.workers = pool, pool._max_workers

    def run(self, fn, tasks, record) -> int:
        """``record(task, result)`` as each task finishes, in this process; returns 0 (a
        worker that dies breaks the pool, and its error propagates)."""
        from concurrent.futures import as_completed

        futures = {self.pool.submit(fn, t.payload): t for t in tasks}
        for fut in as_completed(futures):
            record(futures[fut], fut.result())
        return 0

    def submit(self, fn, *args, **kwargs):
        """``fn(*args, **kwargs)`` in a worker: a future."""
        return self.pool.submit(fn, *args, **kwargs)

    def close(self) -> None:
        self.pool.shutdown(cancel_futures=True)


class DaskCluster:
    """The tasks on a Dask client (of a local cluster it closes with itself, or of a
    scheduler it leaves running)."""

    def __init__(self, client, cluster=None, workers: int = 2):
        self.client, self.cluster, self.workers = client, cluster, workers

    def run(self, fn, tasks, record) -> int:
        """``record(task, result)`` as each task finishes, in this process; returns how
        many tasks were lost with their workers (not results: a resume reruns them)."""
        from dask.distributed import as_completed

        lost = 0
        futures = {self.client.submit(fn, t.payload, pure=False, key=f"{fn.__name__}-{t.key[:16]}"): t for t in tasks}
        for fut in as_completed(futures):
            try:
                result = fut.result()
            except Exception:  # the task died with its workers: not a result; a resume reruns it
                lost += 1
                continue
            record(futures[fut], result)
        return lost

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def backend(workers: int = 1, scheduler: str | None = None, *, fork: bool = False):
    """Where a batch runs: the Dask scheduler at ``scheduler``; else with ``workers`` > 1
    a pool of forked processes (``fork``: they inherit this process's state) or a local
    Dask cluster; else this process. ClusterError for an unreachable scheduler."""
    if scheduler is None and workers <= 1:
        return Serial()
    if scheduler is None and fork:
        pool = fork_pool(workers)
        return Serial() if pool is None else ForkPool(pool)
    client, cluster = dask_client(scheduler, workers)
    return DaskCluster(client, cluster, workers)
