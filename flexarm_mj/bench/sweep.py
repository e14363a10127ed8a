"""Benchmark: study runs per second on 1 and 2 Dask workers for a MuJoCo study,
and the per-run overhead of scheduling and result writing against in-process serial runs;
the package's LocalCluster start, first in a process (it starts the forkserver the workers
are forked from) and later (forked from that server); a flexible inverse in a worker
against the same in this process."""

import tempfile
import time

from flexarm_mj.bench._common import report
from flexarm_mj.studies import StudySpec, sweep

SPEC = StudySpec.from_dict({
    "name": "bench_mujoco", "plants": ["mujoco"], "controllers": ["scheduled"],
    "design": {"weight": "robust"},
    "dimensions": {"payload_mass": {"grid": [round(0.02 * i, 2) for i in range(24)]}},
})


def timed(workers, serial=False):
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rows = sweep(SPEC, tmp, workers=1 if serial else workers, progress=False) if serial else \
            _dask(tmp, workers)
        return time.perf_counter() - t0, len(rows)


def _dask(tmp, workers):
    # A LocalCluster even for one worker, so 1 vs 2 workers compares like with like.
    from flexarm_mj.processes import local_cluster

    cluster = local_cluster(workers)
    try:
        return sweep(SPEC, tmp, scheduler=cluster.scheduler_address, progress=False)
    finally:
        cluster.close()


def cluster_starts(workers: int = 2) -> tuple[float, float]:
    """(first, later) wall s to start the package's LocalCluster in this process: the first
    also starts the forkserver its workers are forked from (which imports the run layer
    once: what every `flexarm sweep` process pays), a later one only forks from it. Call it
    before any other cluster of the process."""
    from flexarm_mj.processes import local_cluster

    out = []
    for _ in range(2):
        t0 = time.perf_counter()
        cluster = local_cluster(workers)
        out.append(time.perf_counter() - t0)
        cluster.close()
    return out[0], out[1]


def reused(workers) -> tuple[float, float, float]:
    """(cluster start s, first sweep s, second sweep s) on one started cluster, as
    `flexarm sweep --scheduler ADDRESS` uses it: the first sweep's workers build the design
    (about 1 s each, once per worker process), the second, into another folder, runs the
    same 24 runs again on workers that already hold it."""
    from flexarm_mj.processes import local_cluster

    t0 = time.perf_counter()
    cluster = local_cluster(workers)
    start = time.perf_counter() - t0
    try:
        times = []
        for _ in range(2):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                sweep(SPEC, tmp, scheduler=cluster.scheduler_address, progress=False)
                times.append(time.perf_counter() - t0)
        return start, times[0], times[1]
    finally:
        cluster.close()


def _inverse_time() -> float:
    """Best of 3 wall s of a fresh flexible inverse (the 4 s move, 2 modes per link)."""
    from flexarm_mj import TipLine, seed_params, stable_inversion
    from flexarm_mj.model.inversion import clear_inverse_cache

    def once():
        clear_inverse_cache()
        t0 = time.perf_counter()
        stable_inversion(seed_params(2), TipLine())
        return time.perf_counter() - t0

    once()
    return min(once() for _ in range(3))


def inverse_in_worker() -> tuple[float, float]:
    """(in a worker of the package's LocalCluster, in this process): the same inverse, s. A
    worker runs with the allocator settings it was started with (Dask's default for them,
    MALLOC_TRIM_THRESHOLD_=65536, made this 1.7 times slower)."""
    from dask.distributed import Client

    from flexarm_mj.processes import local_cluster

    cluster = local_cluster(1)
    try:
        with Client(cluster) as client:
            (worker,) = client.run(_inverse_time).values()
    finally:
        cluster.close()
    return worker, _inverse_time()


REPEATS = 3


def paired(fn):
    """(best of fn(1), best of fn(2)), the two measured in turn REPEATS times."""
    ones, twos = [], []
    for _ in range(REPEATS):
        ones.append(fn(1))
        twos.append(fn(2))
    return (tuple(min(v) for v in zip(*ones)), tuple(min(v) for v in zip(*twos)))


def main():
    first, later = cluster_starts(2)  # also starts the forkserver before the timed sweeps
    in_worker, here = inverse_in_worker()
    t_serial, n = timed(1, serial=True)
    (t1, _), (t2, _) = paired(timed)
    (s1, f1, r1), (s2, f2, r2) = paired(reused)
    report(f"study throughput, {n} MuJoCo runs (5 s each, N = 10; Dask rows: best of {REPEATS}, 1 and 2 workers in turn)", [
        ("serial, in process: runs/s", n / t_serial, "runs/s"),
        ("Dask, 1 worker: runs/s", n / t1, "runs/s"),
        ("Dask, 2 workers: runs/s", n / t2, "runs/s"),
        ("overhead per run, Dask 1 worker vs serial (cluster start, design per worker, writing)",
         (t1 - t_serial) / n, "s"),
        ("cluster start, 2 workers, the process's first (starts the forkserver)", first, "s"),
        ("cluster start, 2 workers, a later one of the process", later, "s"),
        ("cluster start, 1 worker", s1, "s"),
        ("cluster start, 2 workers", s2, "s"),
        ("on a started cluster, first sweep, 1 worker: runs/s", n / f1, "runs/s"),
        ("on a started cluster, first sweep, 2 workers: runs/s", n / f2, "runs/s"),
        ("on a reused cluster, a later sweep, 1 worker: runs/s", n / r1, "runs/s"),
        ("on a reused cluster, a later sweep, 2 workers: runs/s", n / r2, "runs/s"),
        ("flexible inverse (4 s move, 2 modes) in a Dask worker", in_worker, "s"),
        ("the same in this process", here, "s"),
    ], [("flexible inverse, Dask worker / this process", in_worker / here),
        ("speed-up, 2 workers / 1 worker, cluster started by the sweep (forkserver up)", t1 / t2),
        ("speed-up, 2 workers / 1 worker, first sweep on a started cluster", f1 / f2),
        ("speed-up, 2 workers / 1 worker, a later sweep on the reused cluster", r1 / r2)])


if __name__ == "__main__":
    main()
