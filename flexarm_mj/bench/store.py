"""Benchmark: the results store. Overhead per finished run (insert + commit, one
transaction each, WAL) against the time of the run it records, and the start-up of a
resumed study whose store holds 10 000 finished runs (spec expanded, every run's key
computed, the store's keys read, its tables written, nothing left to run).

    flexarm bench store [--json] [--readme]
"""

import shutil
import tempfile
import time
from pathlib import Path

import flexarm_mj.studies.runner as runner
from flexarm_mj.bench._common import report, update_readme
from flexarm_mj.storage import ResultStore
from flexarm_mj.studies import StudySpec, sweep
from flexarm_mj.studies.runner import expand_runs

N = 10_000


def main():
    spec = StudySpec.from_dict({"name": "bench", "plants": ["model8"], "controllers": ["ff", "scheduled"],
                                "dimensions": {"payload_mass": {"grid": [i * 1e-4 for i in range(100)]},
                                               "EI1_pct": {"grid": [float(i) for i in range(-25, 25)]}}})
    work = Path(tempfile.mkdtemp())
    try:
        owner = {"kind": "study", "name": spec.name, "spec": spec.to_dict()}
        jobs = expand_runs(spec)
        assert len(jobs) == N
        t0 = time.perf_counter()
        keys = [j.key for j in jobs]
        t_keys = time.perf_counter() - t0
        row = {"id": "x", "plant": "model8", "controller": "ff", "seed": 0, "payload_mass": 0.1, "stable": True,
               "rms_tip_error_m": 0.05, "max_tip_error_m": 0.09, "reason": None, "wall_s": 1.0}
        with ResultStore(work / "direct", owner, "new") as st:
            t0 = time.perf_counter()
            for k, j in zip(keys, jobs):
                st.add(k, {**row, "id": j.id}, run_id=j.id)
            t_add = (time.perf_counter() - t0) / N
        # A real sweep into a folder, its runs replaced by a stub so that 10 000 finish at
        # once: the store as a finished study leaves it.
        real = runner.run_study_run
        runner.run_study_run = lambda j: {**row, "id": j.id}
        try:
            t0 = time.perf_counter()
            sweep(spec, work, workers=1, progress=False, yes=True, figures=False)
            t_fill = time.perf_counter() - t0
        finally:
            runner.run_study_run = real
        # Resume start-up: what sweep() does before its first run, with all 10 000 finished.
        t0 = time.perf_counter()
        rows = sweep(spec, work, workers=1, progress=False, intent="resume", yes=True, figures=False)
        t_resume = time.perf_counter() - t0
        assert len(rows) == N
        run_s = 0.5  # a MuJoCo run of the default 5 s on this machine, for scale
    finally:
        shutil.rmtree(work, ignore_errors=True)
    report("results store (SQLite, WAL, one transaction per run)", [
        ("insert + commit of one finished run", t_add * 1e3, "ms"),
        (f"resume start-up, {N} finished runs (expand, keys, store read, tables)", t_resume, "s"),
        (f"computing the {N} content-hash keys (every start: completeness is read from the rows)", t_keys, "s"),
        (f"a whole sweep of {N} stub runs (keys, {N} commits)", t_fill, "s"),
    ], [("insert + commit / 5 ms target", t_add / 5e-3), ("resume start-up / 2 s target", t_resume / 2.0),
        ("insert + commit / a 0.5 s MuJoCo run", t_add / run_s)], readme=False)
    update_readme("store", "\n".join([
        "| what | measured | target |", "|---|---|---|",
        f"| store: insert + commit of one finished run | {t_add * 1e3:.2f} ms ({100 * t_add / run_s:.2f} % of a "
        f"0.5 s MuJoCo run) | ≤ 5 ms |",
        f"| resume start-up with {N:,} finished runs (expand the spec into its runs, hash each, read the store, "
        f"write the tables) | {t_resume:.2f} s (of which the {N:,} keys {t_keys:.2f} s: a resume trusts no key "
        f"list it stored earlier) | ≤ 2 s |"]))


if __name__ == "__main__":
    main()
