"""Benchmark: every speed figure of issue 18, each as a ratio against its reference measured
in the same run, with the target beside it.

    flexarm bench limits [--full] [--readme] [--json]
    flexarm bench limits [--full] [--readme]

Default: the control tick (three controllers against the raw MuJoCo loop), the renderer
(project frames against MuJoCo's raw Renderer), the design curves, the analytic plant's
forward dynamics, the rate certificate per scheme (bench_certify.py), the Dask sweep (2
workers against 1) and `flexarm reproduce --quick` (2 worker processes against 1). --full
adds the full `flexarm reproduce`, the test suite, and reproduce --quick with the default
BLAS threads against OPENBLAS_NUM_THREADS=1 (paired runs).
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import flexarm_mj  # noqa: E402,F401  (selects headless rendering before any module loads mujoco)
from flexarm_mj.bench._common import machine, update_readme

#: The source checkout the test-suite row runs in (an installed package has no tests).
ROOT = Path(__file__).resolve().parents[2]


def _wall(cmd, env=None, cwd=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env={**os.environ, **(env or {})}, cwd=cwd, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _reproduce(args=(), env=None) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        return _wall(["flexarm", "reproduce", "--out", str(Path(tmp) / "r"), "--quiet", *args], env=env, cwd=tmp)


def tick_rows():
    import flexarm_mj.bench.tick as bt

    rows = []
    for label, name, target in (("trivial controller", None, 1.1), ("feed-forward only", "ff", 1.15),
                                ("scheduled controller", "scheduled", 1.3)):
        wall, res = bt.loop_time(name)
        raw = bt.raw_time(res.torque)
        rows.append((f"5 s loop on MuJoCo N = 10, {label} ÷ raw mj_step replay", f"{wall:.3f} s ÷ {raw:.3f} s",
                     wall / raw, f"≤ {target}"))
    return rows


def render_rows():
    import flexarm_mj.bench.render as br

    _, frames, t_r, raw = br.project_and_raw()
    fps = len(frames) / t_r
    return [("offscreen 640 × 480: project's frames ÷ raw mujoco.Renderer", f"{fps:.2f} ÷ {raw:.2f} fps", fps / raw,
             "≥ 0.9")]


def curve_rows():
    from flexarm_mj.design import ArmDesign, paper_spec

    rows = []
    for tag, d in (("robust", ArmDesign()), ("paper", ArmDesign(paper_spec()))):
        grid = d.theta2_grid(200)
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            d.gamma_min_curve(grid)
            d.distance_curve(grid)
            best = min(best, time.perf_counter() - t0)
        rows.append((f"γ_min + distance curves, 200 points, {tag} design ÷ 1 s", f"{best:.3f} s", best / 1.0, "≤ 1"))
    return rows


def plant_rows():
    import numpy as np

    from flexarm_mj.bench._common import timeit
    from flexarm_mj.model.arm import AssumedModesArm
    from flexarm_mj.model.params import seed_params

    arm = AssumedModesArm(seed_params(1))
    q = np.zeros(arm.nq)
    q[1], q[2:] = -1.0, 0.01
    qd = np.full(arm.nq, 0.1)
    t = timeit(lambda: arm.forward_dynamics(q, qd, [0.1, 0.0]), number=2000)
    return [("analytic plant forward dynamics, 1 mode/link ÷ 10 µs", f"{t * 1e6:.1f} µs", t / 10e-6, "≤ 1")]


def sweep_rows():
    import flexarm_mj.bench.sweep as bs

    first, later = bs.cluster_starts(2)  # the first cluster of this process starts the forkserver
    (t1, n), (t2, _) = bs.paired(bs.timed)  # best of bs.REPEATS each, 1 and 2 workers in turn
    (_, f1, r1), (_, f2, r2) = bs.paired(bs.reused)
    return [("Dask LocalCluster start, 2 workers: the process's first (it starts the forkserver, which imports "
             "the run layer once) ÷ a later one (forked from it)", f"{first:.2f} s ÷ {later:.2f} s", first / later,
             "(reported)"),
            (f"sweep of {n} MuJoCo runs, Dask 1 worker ÷ 2 workers (best of {bs.REPEATS} each), cluster started by "
             "each sweep (forkserver up)",
             f"{t1:.1f} s ÷ {t2:.1f} s", t1 / t2, "≥ 1.85 (two bare physics processes)"),
            ("same, first sweep on a started cluster (`--scheduler`; each worker builds the design)",
             f"{f1:.1f} s ÷ {f2:.1f} s", f1 / f2, "(reported)"),
            ("same, a later sweep on that cluster (reused: the workers hold the design)", f"{r1:.1f} s ÷ {r2:.1f} s",
             r1 / r2, "≥ 1.85")]


def certify_rows():
    import flexarm_mj.bench.certify as bc

    return [(f"rate certificate (SDP, default grid), {name} ÷ 60 s; bound {c['max_rate_rad_s']:.3g} rad/s "
             f"(24-state SDP: {bc.RECORDED[name]:.3g})", f"{c['wall_s']:.1f} s", c["wall_s"] / 60.0, "≤ 1, bound within 2 %")
            for name, c in bc.split_certificates().items()]


def reproduce_rows(full: bool):
    q1 = _reproduce(["--quick", "--workers", "1"])
    q2 = _reproduce(["--quick", "--workers", "2"])
    rows = [("flexarm reproduce --quick, 1 worker ÷ 2 workers", f"{q1:.0f} s ÷ {q2:.0f} s", q1 / q2, "(≤ 30 s)"),
            ("flexarm reproduce --quick (2 workers) ÷ 30 s", f"{q2:.0f} s", q2 / 30.0, "≤ 1")]
    if full:
        f2 = _reproduce()
        rows.append(("flexarm reproduce (2 workers) ÷ 90 s", f"{f2:.0f} s", f2 / 90.0, "≤ 1"))
        pinned = _reproduce(["--quick"], env={"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
        rows.append(("flexarm reproduce --quick, default BLAS threads ÷ OPENBLAS_NUM_THREADS=1", f"{q2:.0f} s ÷ "
                     f"{pinned:.0f} s", q2 / pinned, "1.0"))
        if (ROOT / "tests").is_dir():
            tp = _wall([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"], cwd=ROOT)
            rows.append(("python -m pytest (default selection) ÷ 45 s", f"{tp:.0f} s", tp / 45.0, "≤ 1"))
    return rows


def main():
    full = "--full" in sys.argv
    rows = []
    for part in (tick_rows, render_rows, curve_rows, plant_rows, certify_rows, sweep_rows):
        rows += part()
        print(f"  measured: {part.__name__}", file=sys.stderr)
    rows += reproduce_rows(full)
    if "--json" in sys.argv:
        import json

        print(json.dumps([{"figure": f, "measured": m, "ratio": r, "target": t} for f, m, r, t in rows], indent=1))
        return
    lines = [f"Measured on {machine()}.", "", "| figure | measured | ratio | target |", "|---|---|---|---|"]
    lines += [f"| {f} | {m} | {r:.3g} | {t} |" for f, m, r, t in rows]
    print("\n".join(lines))
    update_readme("limits", "\n".join(lines))


if __name__ == "__main__":
    main()
