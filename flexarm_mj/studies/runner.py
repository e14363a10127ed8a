"""Resumable parallel execution of a study on Dask (local cluster or any scheduler).

Every finished run is appended to ``runs.jsonl`` (one JSON object per line: its id, inputs,
seed, metrics or error) and flushed at once, so a killed sweep loses only the runs in
flight; ``resume=True`` skips every id already there. A run that raises or diverges is a
row with its error, never the end of the sweep.
"""

from __future__ import annotations

import itertools
import json
import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from flexarm_mj.studies.spec import StudySpec

__all__ = ["Job", "expand_jobs", "run_job", "run_spec", "design_spec", "sweep", "perturbed_params"]


@dataclass(frozen=True)
class Job:
    """One run of a study: id, plant, controller, the point's inputs, seed, design."""

    id: str
    plant: str
    controller: str
    inputs: dict
    seed: int
    design: dict
    plugins: tuple = ()


def expand_jobs(spec: StudySpec) -> list[Job]:
    """All runs of a study, in a fixed order (the same spec gives the same jobs)."""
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
                jobs.append(Job(id=f"{plant}/{ctrl}/{i:05d}", plant=plant, controller=ctrl, inputs=pt,
                                seed=spec.seed + i, design=dict(spec.design), plugins=spec.plugins))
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
                                     "elbow_inertia", "damping_ratio") if k in inputs}
    return replace(p, link1=links[1], link2=links[2], **direct)


def design_spec(design: dict, duration: float):
    """The DesignSpec of a study's [design] table for a move of ``duration`` s (the
    paper's γ with the seed weight unless γ is given)."""
    from flexarm_mj.constants import PAPER_GAMMA
    from flexarm_mj.design import DesignSpec
    from flexarm_mj.model.trajectory import TipLine

    d = dict(design)
    if d.get("weight") == "seed" and "gamma" not in d:
        d["gamma"] = PAPER_GAMMA
    return DesignSpec(line=TipLine(duration=duration), **d)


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
                   segments=int(x.get("segments", DEFAULT_SEGMENTS)), options=opts)


def run_job(job: Job) -> dict:
    """Run one job; returns its row (metrics, or the error that stopped it)."""
    from flexarm_mj.registry import load_plugins
    from flexarm_mj.simulation.runs import simulate

    t0 = time.perf_counter()
    row = {"id": job.id, "plant": job.plant, "controller": job.controller, "seed": job.seed, **job.inputs}
    try:
        load_plugins(job.plugins)  # a Dask worker process registers the study's own names too
        res = simulate(run_spec(job))
        row.update(res.metrics())
        row["error"] = res.reason or None
    except Exception as exc:  # recorded, never fatal for the sweep
        row.update({"stable": False, "error": f"{type(exc).__name__}: {exc}",
                    "traceback": traceback.format_exc(limit=3)})
    row["wall_s"] = time.perf_counter() - t0
    return row


def _local_cluster(workers: int):
    """A LocalCluster of single-threaded worker processes. BLAS threads are pinned to one
    per worker (set in the environment the worker processes inherit): the runs are many
    small matrix products, and two workers each spawning BLAS threads on two cores only
    oversubscribe them."""
    import os

    from dask.distributed import LocalCluster

    keys = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: "1" for k in keys})
    try:
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _read_done(path: Path) -> dict:
    done = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:  # a line cut by a kill: that run is redone
                    continue
                done[row["id"]] = row
    return done


def sweep(spec: StudySpec, out, workers: int = 2, scheduler: str | None = None, resume: bool = False,
          progress: bool = True, jobs: list | None = None) -> list[dict]:
    """Run the study into ``out``; returns all rows (finished earlier ones included).

    workers: local worker processes (1: serial, in this process, no Dask); scheduler: the
    address of an existing Dask scheduler (then ``workers`` is ignored).
    """
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = expand_jobs(spec) if jobs is None else jobs
    (out / "spec.json").write_text(json.dumps(spec.to_dict(), indent=1))
    runs_path = out / "runs.jsonl"
    if not resume and runs_path.exists():
        runs_path.unlink()
    done = _read_done(runs_path) if resume else {}
    todo = [j for j in jobs if j.id not in done]
    rows = dict(done)
    failed = sum(1 for r in done.values() if not r.get("stable"))
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=spec.name, unit="run", disable=not progress)
    with open(runs_path, "a") as fh:
        def record(row):
            nonlocal failed
            fh.write(json.dumps(row, default=float) + "\n")
            fh.flush()
            rows[row["id"]] = row
            failed += not row.get("stable")
            bar.set_postfix(failed=failed)
            bar.update()

        if scheduler is None and workers <= 1:
            for j in todo:
                record(run_job(j))
        else:
            from dask.distributed import Client, as_completed

            cluster = None
            if scheduler is None:
                cluster = _local_cluster(workers)
            client = Client(scheduler or cluster)
            try:
                futures = {client.submit(run_job, j, pure=False, key=f"run-{j.id}"): j for j in todo}
                for fut in as_completed(futures):
                    try:
                        row = fut.result()
                    except Exception as exc:  # the worker died: record and go on
                        j = futures[fut]
                        row = {"id": j.id, "plant": j.plant, "controller": j.controller, "seed": j.seed,
                               **j.inputs, "stable": False, "error": f"worker failure: {exc}"}
                    record(row)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    bar.close()
    ordered = [rows[j.id] for j in jobs if j.id in rows]
    from flexarm_mj.studies.results import write_outputs

    write_outputs(ordered, spec, out)
    return ordered
