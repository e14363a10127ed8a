"""The worker processes the package starts, and what each does first.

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

__all__ = ["default_workers", "die_with_parent", "child_init", "fork_pool", "exit_guard", "LOCAL_WORKER_ENV"]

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
    from flexarm_mj.errors import ProtocolError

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
