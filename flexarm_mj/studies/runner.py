"""Resumable parallel execution of a study on Dask (a local cluster or any scheduler).

Every finished run is committed at once to the folder's results store (SQLite, one
transaction per run, keyed by the content hash of the run's fully resolved description:
:mod:`flexarm_mj.storage`), so a killed sweep loses only the runs in flight, and a resumed
one redoes exactly those. A run that diverges is a result (status "diverged"); a run that
raises is recorded with its exception (status "error"); neither ends the sweep. A run
lost with a dying worker is not recorded (Dask reruns it on another worker; if all fail,
--resume reruns it).
"""

from __future__ import annotations

import functools
import itertools
import math
import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from flexarm_mj.constants import worker_blas_threads
from flexarm_mj.errors import ClusterError, ParameterError
from flexarm_mj.studies.spec import StudySpec

__all__ = ["Job", "expand_jobs", "count_runs", "estimate_seconds", "run_job", "run_spec", "design_spec", "sweep",
           "perturbed_params", "job_key", "execute", "RUNS_NEEDING_YES", "MAX_RUNS"]

#: A study with more runs than this asks for --yes (yes=True) before it launches.
RUNS_NEEDING_YES = 2000
#: No study launches more runs than this.
MAX_RUNS = 1_000_000
#: Rough wall seconds per simulated second per run on one core (this project's machine,
#: default segments): for the estimate printed before a study launches.
_WALL_PER_SIM_S = {"mujoco": 0.12, "model": 0.3}


@dataclass(frozen=True)
class Job:
    """One run of a study: id, plant, controller, the point's inputs, seed, design, and
    the feed-forward it runs with."""

    id: str
    plant: str
    controller: str
    inputs: dict
    seed: int
    design: dict
    plugins: tuple = ()
    feedforward: str = "rigid"
    feedforward_modes: int | None = None
    feedforward_basis: str | None = None


def count_runs(spec: StudySpec) -> int:
    """Number of runs of a study, computed without expanding it."""
    n = math.prod(len(d.grid) for d in spec.dimensions if d.grid is not None)
    return n * max(spec.samples, 1) * len(spec.plants) * len(spec.controllers) * len(spec.feedforwards)


def estimate_seconds(spec: StudySpec, runs: int, workers: int) -> float:
    """A rough wall-time estimate (s) of ``runs`` runs of the study on ``workers`` cores."""
    from flexarm_mj.constants import DEFAULT_DURATION_S, SETTLE_S

    durations = [d for d in spec.dimensions if d.name == "duration"]
    dur = float(np.mean(durations[0].grid if durations[0].grid else [durations[0].mean or durations[0].high])) \
        if durations else DEFAULT_DURATION_S
    per = np.mean([_WALL_PER_SIM_S["mujoco" if p == "mujoco" else "model"] for p in spec.plants])
    return runs * per * (dur + SETTLE_S) / max(1, workers)


def job_key(job: "Job") -> str:
    """The store key of a job: the content hash of its fully resolved RunSpec (plant,
    controller, design, every parameter, perturbation, options and seed) plus the plugins
    that define its names."""
    from flexarm_mj.storage import run_key

    return run_key({"run": run_spec(job).to_dict(), "plugins": list(job.plugins)})


def expand_jobs(spec: StudySpec) -> list[Job]:
    """All runs of a study, in a fixed order (the same spec gives the same jobs)."""
    from flexarm_mj.simulation.runs import run_label

    grid_dims = [d for d in spec.dimensions if d.grid is not None]
    dist_dims = [d for d in spec.dimensions if d.dist is not None]
    combos = list(itertools.product(*[d.grid for d in grid_dims])) if grid_dims else [()]
    points = []
    if spec.samples:
        rng = np.random.default_rng(spec.seed)
        for _ in range(spec.samples):
            draw = {d.name: d.draw(rng) for d in dist_dims}
            for c in combos:
                points.append({**dict(zip([d.name for d in grid_dims], c)), **draw})
    else:
        points = [dict(zip([d.name for d in grid_dims], c)) for c in combos]
    jobs = []
    for i, pt in enumerate(points):
        for plant in spec.plants:
            for ctrl in spec.controllers:
                for ff in spec.feedforwards:
                    jobs.append(Job(id=f"{plant}/{run_label(ctrl, ff)}/{i:05d}", plant=plant, controller=ctrl, inputs=pt,
                                    seed=spec.seed + i, design=dict(spec.design), plugins=spec.plugins,
                                    feedforward=ff, feedforward_modes=spec.feedforward_modes,
                                    feedforward_basis=spec.feedforward_basis))
    return jobs


def perturbed_params(inputs: dict):
    """The evaluation plant's ArmParams: seed_params() changed once by the inputs."""
    from flexarm_mj.model.params import seed_params

    p = seed_params()
    links = {1: p.link1, 2: p.link2}
    for i in (1, 2):
        ch = {}
        if f"EI{i}_pct" in inputs:
            ch["EI"] = links[i].EI * (1 + inputs[f"EI{i}_pct"] / 100)
        if f"rho{i}_pct" in inputs:
            ch["rho"] = links[i].rho * (1 + inputs[f"rho{i}_pct"] / 100)
        if ch:
            links[i] = replace(links[i], **ch)
    direct = {k: inputs[k] for k in ("payload_mass", "hub1_inertia", "hub2_inertia", "elbow_mass",
                                     "elbow_inertia", "damping_ratio", "damping_model") if k in inputs}
    return replace(p, link1=links[1], link2=links[2], **direct)


def design_spec(design: dict, duration: float):
    """The DesignSpec of a study's [design] table for a move of ``duration`` s (the
    paper's γ with the seed weight unless γ is given)."""
    return _design_spec(tuple(sorted(design.items())), float(duration))


@functools.lru_cache(maxsize=256)
def _design_spec(items: tuple, duration: float):
    from flexarm_mj.constants import PAPER_GAMMA
    from flexarm_mj.design import DesignSpec
    from flexarm_mj.model.trajectory import TipLine

    d = dict(items)
    if d.get("weight") == "seed" and "gamma" not in d:
        d["gamma"] = PAPER_GAMMA
    profile = d.pop("speed_profile", "smooth")
    return DesignSpec(line=TipLine(duration=duration, speed_profile=profile), **d)


def run_spec(job: Job):
    """The RunSpec of one job: the design from the study, the plant perturbed by the
    job's inputs, sampled-data options from them."""
    from flexarm_mj.constants import CONTROL_DT, DEFAULT_DURATION_S, DEFAULT_SEGMENTS, TORQUE_LIMITS
    from flexarm_mj.simulation.loop import LoopOptions
    from flexarm_mj.simulation.runs import RunSpec

    x = job.inputs
    dt = 1.0 / x["control_rate_hz"] if "control_rate_hz" in x else CONTROL_DT
    noise = None
    if "noise_tip_m" in x or "noise_joint_rad" in x:
        nt, nj = x.get("noise_tip_m", 0.0), x.get("noise_joint_rad", 0.0)
        noise = (nt, nt, nj, nj, 0.0, 0.0)
    opts = LoopOptions(noise_std=noise, delay=int(x.get("delay", 0)), torque_limit=x.get("torque_limit", TORQUE_LIMITS),
                       seed=job.seed)
    return RunSpec(plant=job.plant, controller=job.controller,
                   design=design_spec(job.design, float(x.get("duration", DEFAULT_DURATION_S))),
                   plant_params=perturbed_params(x), control_dt=dt,
                   segments=int(x.get("segments", DEFAULT_SEGMENTS)), options=opts,
                   feedforward=job.feedforward, feedforward_modes=job.feedforward_modes,
                   feedforward_basis=job.feedforward_basis)


def run_job(job: Job) -> dict:
    """Run one job; returns its row: inputs, metrics, the divergence reason, or the
    exception that stopped it (``exception`` with a short traceback)."""
    from flexarm_mj.processes import exit_guard
    from flexarm_mj.registry import load_plugins
    from flexarm_mj.simulation.runs import simulate

    t0 = time.perf_counter()
    row = {"id": job.id, "plant": job.plant, "controller": job.controller, "feedforward": job.feedforward,
           "seed": job.seed, **job.inputs}
    try:
        load_plugins(job.plugins)  # a Dask worker process registers the study's own names too
        with exit_guard(f"run {job.id}"):
            res = simulate(run_spec(job))
        row.update(res.metrics())
        row["reason"] = res.reason or None
    except Exception as exc:  # recorded, never fatal for the sweep
        row.update({"stable": False, "exception": f"{type(exc).__name__}: {exc}",
                    "traceback": traceback.format_exc(limit=3)})
    row["wall_s"] = time.perf_counter() - t0
    return row


#: What a study's Dask worker imports as it starts (``dask worker ADDRESS --preload`` this).
WORKER_PRELOAD = "flexarm_mj.studies.preload"


def _local_cluster(workers: int):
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

    from flexarm_mj.environ import preserved_environ
    from flexarm_mj.processes import LOCAL_WORKER_ENV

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


def _client(scheduler: str | None, workers: int):
    """(client, cluster or None): a Client of the scheduler at ``scheduler``, or of a new
    LocalCluster. An unreachable scheduler is a ClusterError within about 5 s."""
    from dask.distributed import Client

    if scheduler is None:
        cluster = _local_cluster(workers)
        return Client(cluster), cluster
    try:
        _probe(scheduler)
        return Client(scheduler, timeout=5), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterError(f"cannot reach the Dask scheduler at {scheduler!r} within 5 s "
                           f"({type(exc).__name__}); is `dask scheduler` running there?") from None


def execute(todo, fn, client, record) -> int:
    """Run ``fn(job)`` for each (key, job) of ``todo``, serially (client None) or on the Dask
    client, calling ``record(key, job, row)`` as each finishes; returns how many tasks were
    lost with their workers (not results: a resume reruns them)."""
    if client is None:
        for k, j in todo:
            record(k, j, fn(j))
        return 0
    from dask.distributed import as_completed

    lost = 0
    futures = {client.submit(fn, j, pure=False, key=f"{fn.__name__}-{k[:16]}"): (k, j) for k, j in todo}
    for fut in as_completed(futures):
        k, j = futures[fut]
        try:
            row = fut.result()
        except Exception:  # the task died with its workers: not a result; --resume reruns it
            lost += 1
            continue
        record(k, j, row)
    return lost


def sweep(spec: StudySpec, out, workers: int = 2, scheduler: str | None = None, resume: bool = False,
          progress: bool = True, jobs: list | None = None, intent: str | None = None, yes: bool = False,
          log=None, figures: bool = True) -> list[dict]:
    """Run the study into ``out``; returns every row the folder holds for it.

    Args:
        workers: local worker processes (1: serial, in this process, no Dask).
        scheduler: address of an existing Dask scheduler (then ``workers`` is ignored).
        intent: "new" (default; the folder must hold no finished runs), "resume" (same
            study and spec: redo only what is missing), "extend" (same study, changed
            spec: keep the old runs, add the new), "replace" (start over; the old store is
            kept beside). ``resume=True`` means intent "resume".
        yes: launch a study above RUNS_NEEDING_YES runs.
        log: where the run count and time estimate go before launching (None: silent).
        figures: draw the study's PNG figures (a few tenths of a second each); False writes
            the store and the tables only, and ``flexarm report`` draws the figures later.
    Raises (before any run): ParameterError for a study too large without ``yes``;
    StoreError when the folder refuses the intent; ClusterError for an unreachable
    scheduler. Nothing in ``out`` is changed by a refused sweep.
    """
    from tqdm import tqdm

    from flexarm_mj.progress import quiet
    from flexarm_mj.storage import ResultStore, atomic_write_text, canonical_json
    from flexarm_mj.storage.provenance import provenance
    from flexarm_mj.storage.store import check_owner

    from .results import write_outputs

    intent = intent or ("resume" if resume else "new")
    out = Path(out)
    n_runs = len(jobs) if jobs is not None else count_runs(spec)
    if n_runs > MAX_RUNS:
        raise ParameterError(f"study {spec.name!r} has {n_runs:,} runs, more than the {MAX_RUNS:,} any study may have")
    eta = estimate_seconds(spec, n_runs, 1 if scheduler is None and workers <= 1 else max(workers, 1))
    if n_runs > RUNS_NEEDING_YES and not yes:
        raise ParameterError(f"study {spec.name!r} has {n_runs:,} runs (about {eta / 3600:.1f} h); "
                             f"pass --yes to launch a study above {RUNS_NEEDING_YES} runs")
    owner = {"kind": "study", "name": spec.name, "spec": spec.to_dict()}
    check_owner(out, owner, intent)  # read-only, before the jobs are expanded or any cluster starts
    jobs = expand_jobs(spec) if jobs is None else jobs
    # Every RunSpec is built and hashed (bad names and values are refused here, about
    # 0.2 ms a run), and what is done is read from the store's rows: a resume never trusts
    # a list it stored earlier.
    keys = [job_key(j) for j in jobs]
    client = cluster = None
    if scheduler is not None or workers > 1:
        client, cluster = _client(scheduler, workers)
    try:
        with ResultStore(out, owner, intent) as store:
            done = store.keys()
            todo = [(k, j) for k, j in zip(keys, jobs) if k not in done]
            if log:
                log(f"study {spec.name!r}: {len(jobs)} runs, {len(jobs) - len(todo)} already finished, "
                    f"{len(todo)} to run (about {estimate_seconds(spec, len(todo), 1 if client is None else max(workers, 1)):.0f} s)")
            atomic_write_text(out / "spec.json", canonical_json(spec.to_dict()))
            atomic_write_text(out / "provenance.json", canonical_json(provenance(study=spec.name)))
            counts = {"diverged": 0, "errors": 0, "lost": 0}
            bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=f"study {spec.name}", unit="run",
                       disable=not progress or quiet())

            def record(key, job, row):
                store.add(key, row, run_id=job.id)
                if row.get("exception"):
                    counts["errors"] += 1
                elif not row.get("stable"):
                    counts["diverged"] += 1
                bar.set_postfix(diverged=counts["diverged"], errors=counts["errors"])
                bar.update()

            counts["lost"] = execute(todo, run_job, client, record)
            bar.close()
            if counts["lost"] and log:
                log(f"{counts['lost']} runs were lost with failed workers and not recorded; --resume reruns them")
            rows = store.rows(set(keys)) if intent != "extend" else store.rows()
            write_outputs(rows, spec, out, figures=figures)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    order = {k: i for i, k in enumerate(keys)}
    return sorted(rows, key=lambda r: order.get(r["key"], len(order)))
