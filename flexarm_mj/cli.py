"""The ``flexarm`` command line: thin subcommands over the library.

Every subcommand takes ``--json`` for machine-readable output where it prints numbers.
Bad input exits with status 2 and one line saying what was wrong and what is allowed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

__all__ = ["main"]


class UsageError(Exception):
    """Bad command-line input: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2 (argparse prints usage + message)
        raise UsageError(message)


def _deg_in_range(value: float, ref) -> float:
    lo, hi = (math.degrees(x) for x in ref.theta2_range)
    if not lo - 1e-9 <= value <= hi + 1e-9:
        raise UsageError(f"--theta2 {value:g} deg is outside the path's range [{lo:.2f}, {hi:.2f}] deg")
    return math.radians(value)


def _emit(args, data: dict, text: str) -> None:
    print(json.dumps(data, indent=1) if args.json else text)


def _positive(name):
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {s!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name} must be > 0, got {s}")
        return v
    return conv


def _outdir(path: str) -> Path:
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"output folder {path!r} is not writable ({exc.strerror}); choose a writable --out") from None
    return p


# ------------------------------------------------------------------------ subcommands
def cmd_modes(args):
    from .arm import AssumedModesArm
    from .beam import beam_frequencies
    from .params import seed_params
    from .trajectory import ReferenceMotion

    p = seed_params(args.n_modes)
    ref = ReferenceMotion(p)
    th = _deg_in_range(args.theta2, ref)
    th1, th2 = ref.configuration_at_theta2(th)
    beam = beam_frequencies(p.link1, max(3, args.n_modes)).tolist()
    if args.plant == "mujoco":
        from .plants.mjcf import build_model, rest_frequencies

        m = build_model(p, args.segments)
        q = np.zeros(m.nq)
        q[m.joint("theta1").qposadr[0]], q[m.joint("theta2").qposadr[0]] = th1, th2
        arm_w = rest_frequencies(m, q)[: 2 * max(args.n_modes, 2)].tolist()
        what = f"MuJoCo arm, {args.segments} segments per link"
    else:
        arm_w = AssumedModesArm(p).natural_frequencies(th2, th1).tolist()
        what = f"assumed-modes arm, {args.n_modes} mode(s) per link"
    data = {"beam_clamped_free_rad_s": beam, "arm_rad_s": arm_w, "theta2_deg": args.theta2,
            "plant": args.plant, "n_modes": args.n_modes}
    text = (f"clamped-free beam (seed link): {', '.join(f'{w:.3f}' for w in beam)} rad/s\n"
            f"{what} at θ2 = {args.theta2:g}°: {', '.join(f'{w:.3f}' for w in arm_w)} rad/s")
    _emit(args, data, text)


def cmd_plant(args):
    from .arm import AssumedModesArm
    from .linearize import crossover_frequency, frozen_plant
    from .params import seed_params
    from .trajectory import ReferenceMotion

    p = seed_params(args.n_modes)
    ref = ReferenceMotion(p)
    P = frozen_plant(AssumedModesArm(p), _deg_in_range(args.theta2, ref), args.outputs, ref)
    poles = P.poles()
    zeros = P.zeros() if P.noutputs == P.ninputs else np.array([])
    wc = crossover_frequency(P, input_index=0)
    cx = lambda z: [[float(v.real), float(v.imag)] for v in z]  # noqa: E731
    data = {"poles": cx(poles), "zeros": cx(zeros), "crossover_rad_s": wc, "outputs": args.outputs,
            "theta2_deg": args.theta2}
    text = (f"P(θ2 = {args.theta2:g}°), outputs {args.outputs}, {P.nstates} states\n"
            f"poles: {np.array2string(poles, precision=3)}\nzeros: {np.array2string(zeros, precision=3)}\n"
            f"crossover u1 → outputs: {wc:.3f} rad/s")
    _emit(args, data, text)


def _design_spec(args):
    from .design import PAPER_GAMMA, DesignSpec

    weight = getattr(args, "weight", "robust") or "robust"
    gamma = getattr(args, "gamma", None)
    if gamma is None and weight == "seed":
        gamma = PAPER_GAMMA
    return DesignSpec(outputs=getattr(args, "outputs", "both") or "both", weight=weight, gamma=gamma)


def cmd_design(args):
    from .design import ArmDesign

    d = ArmDesign(_design_spec(args))
    grid = d.theta2_grid(args.grid)
    g = d.gamma_min_curve(grid)
    dist = d.distance_curve(grid)
    sel = d.select_points(grid, delta_n=args.delta_n)
    syn = d.designs()
    data = {"theta2_deg": np.degrees(grid).tolist(), "gamma_min": g.tolist(),
            "distance_from_first": dist.tolist(), "design_points_deg": np.degrees(sel.points).tolist(),
            "paper_points_deg": np.degrees(d.points).tolist(),
            "controllers": [{"theta2_deg": math.degrees(p), "gamma": s.gamma, "gamma_min": s.gamma_min,
                             "F": s.F.tolist(), "L": s.L.tolist()} for p, s in zip(d.points, syn)]}
    if args.out:
        out = _outdir(args.out)
        (out / "design.json").write_text(json.dumps(data, indent=1))
    text = (f"γ_min over θ2 ∈ [{np.degrees(grid[0]):.1f}, {np.degrees(grid[-1]):.1f}]°: "
            f"{g.min():.3f} .. {g.max():.3f} (outputs {d.spec.outputs})\n"
            f"design points by Eq. {'25' if args.delta_n else '20'}: "
            f"{', '.join(f'{x:.1f}' for x in np.degrees(sel.points))} deg\n"
            + "\n".join(f"K at {math.degrees(p):.1f}°: γ = {s.gamma:.3f} (γ_min {s.gamma_min:.3f}), "
                        f"‖F‖ = {np.linalg.norm(s.F):.3g}, ‖L‖ = {np.linalg.norm(s.L):.3g}"
                        for p, s in zip(d.points, syn)))
    _emit(args, data, text)


def cmd_simulate(args):
    from .experiments import RunSpec, simulate
    from .trajectory import TipLine

    spec = _design_spec(args)
    from dataclasses import replace

    spec = replace(spec, line=TipLine(duration=args.duration))
    res = simulate(RunSpec(plant=args.plant, controller=args.controller, design=spec,
                           schedule_on=args.schedule_on, segments=args.segments))
    m = res.metrics()
    m.update({"plant": args.plant, "controller": args.controller})
    if args.out:
        out = _outdir(args.out)
        np.savez(out / f"run_{args.plant}_{args.controller}.npz", t=res.t, sensors=res.sensors,
                 torque=res.torque, tip_ref=res.tip_ref, theta_ref=res.theta_ref)
    status = "stable" if m["stable"] else f"DIVERGED at {m['diverged_at_s']:.3f} s ({res.reason})"
    text = (f"{args.plant} / {args.controller}: tip RMS {m['rms_tip_error_m'] * 100:.2f} cm, "
            f"max {m['max_tip_error_m'] * 100:.2f} cm, final {m['final_tip_error_m'] * 100:.2f} cm, "
            f"peak torque {m['peak_torque_Nm']:.2f} N m, {status}")
    _emit(args, m, text)


def cmd_reproduce(args):
    from .reproduce import reproduce

    out = _outdir(args.out)
    res = reproduce(out, quick=args.quick, resume=args.resume, video=not args.no_video,
                    log=(lambda *a: None) if args.json else print)
    if args.json:
        print(json.dumps(res["runs"], indent=1))


def cmd_render(args):
    from .experiments import RunSpec, simulate
    from .render import render_result

    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
        if not (16 <= w <= 1920 and 16 <= h <= 1080):
            raise ValueError
    except ValueError:
        raise UsageError(f"--size must be WxH with 16 <= W <= 1920 and 16 <= H <= 1080, got {args.size!r}") from None
    if not args.out.lower().endswith((".mp4", ".gif")):
        raise UsageError(f"--out must end in .mp4 or .gif, got {args.out!r}")
    _outdir(str(Path(args.out).parent or "."))
    spec = _design_spec(args)
    res = simulate(RunSpec(plant=args.plant, controller=args.controller, design=spec))
    other = None
    if args.compare:
        other = simulate(RunSpec(plant=args.plant, controller=args.compare, design=spec))
    path = render_result(res, args.out, params=spec.params, fps=args.fps, size=(w, h), other=other,
                         labels=(args.controller, args.compare or ""), log=None if args.json else print)
    if args.json:
        print(json.dumps({"video": str(path), "fps": args.fps, "size": [w, h]}))


def cmd_sweep(args):
    from .studies import load_spec, sweep
    from .studies.results import summarize

    spec = load_spec(args.spec)  # validated before any run starts
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    out = _outdir(args.out)
    rows = sweep(spec, out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                 progress=not args.json)
    summ = summarize(rows)
    if args.json:
        print(json.dumps(summ, indent=1))
    else:
        for r in summ:
            print(f"{r['plant']:8s} {r['controller']:10s} runs {r['runs']:4d}  stable {100 * r['stable_fraction']:5.1f} %  "
                  f"median {100 * r['median_rms_tip_error_m']:.2f} cm  p95 {100 * r['p95_rms_tip_error_m']:.2f} cm")
        print(f"wrote {out}/runs.jsonl, runs.csv, summary.csv and plots")


def cmd_certify(args):
    from .certify import certify_design

    out = _outdir(args.out) if args.out else None
    res = certify_design(_design_spec(args), schemes=tuple(args.schemes.split(",")), grid_points=args.grid,
                         nu_max=args.nu_max, out=out, log=None if args.json else print, method=args.method)
    if args.json:
        print(json.dumps(res, indent=1, default=float))


def cmd_bench(args):
    import runpy

    scripts = Path(__file__).resolve().parents[1] / "scripts"
    allowed = sorted(p.stem[len("bench_"):] for p in scripts.glob("bench_*.py"))
    script = scripts / f"bench_{args.what}.py"
    if not script.exists():
        raise UsageError(f"no benchmark {args.what!r}; allowed: {', '.join(allowed) or 'none (scripts/ not found)'}")
    sys.argv = [str(script)] + (["--json"] if args.json else [])
    runpy.run_path(str(script), run_name="__main__")


# ------------------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    from .experiments import CONTROLLERS, PLANTS
    from .linearize import OUTPUTS

    p = _Parser(prog="flexarm", description="Gain-scheduled H∞ control of a two-link flexible arm "
                                            "(analytic design model, MuJoCo evaluation plant).")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)

    def common(sp, outputs=True):
        sp.add_argument("--json", action="store_true", help="print machine-readable JSON")
        if outputs:
            sp.add_argument("--outputs", choices=OUTPUTS, default="both",
                            help="measured outputs of the design (default: both = tip + joint encoders)")
            sp.add_argument("--weight", choices=("seed", "robust", "none"), default="robust",
                            help="loop shape: robust (default) = this project's 5(s+1)/s·10/(s+10) per input with "
                                 "joint outputs weighted 0.3; seed = the paper's (s+1e5)/(s+100) (Eq. 41) at γ = 4.6")
            sp.add_argument("--gamma", type=_positive("--gamma"), default=None,
                            help="absolute γ (default: 4.6 with --weight seed, else 1.1·γ_min)")

    sp = sub.add_parser("modes", help="beam and arm natural frequencies")
    sp.add_argument("--n-modes", type=int, choices=range(1, 5), default=2, metavar="{1..4}")
    sp.add_argument("--theta2", type=float, default=-65.0, help="elbow angle, deg (path range)")
    sp.add_argument("--plant", choices=("model", "mujoco"), default="model")
    sp.add_argument("--segments", type=int, choices=range(2, 101), default=10, metavar="{2..100}")
    common(sp, outputs=False)
    sp.set_defaults(func=cmd_modes)

    sp = sub.add_parser("plant", help="poles, zeros and crossover of the frozen plant P(θ2)")
    sp.add_argument("--theta2", type=float, default=-65.0, help="deg")
    sp.add_argument("--outputs", choices=OUTPUTS, default="tip")
    sp.add_argument("--n-modes", type=int, choices=range(1, 5), default=1, metavar="{1..4}")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_plant)

    sp = sub.add_parser("design", help="γ_min and distance curves, design points, controllers")
    sp.add_argument("--grid", type=int, default=200, help="θ2 grid points (>= 2)")
    sp.add_argument("--delta-n", type=float, default=0.0, help="unmodelled-dynamics bound ‖Δ_N‖∞ (Eq. 25)")
    sp.add_argument("--out", default=None, help="folder to save design.json in")
    common(sp)
    sp.set_defaults(func=cmd_design)

    sp = sub.add_parser("simulate", help="one closed-loop run")
    sp.add_argument("--plant", choices=PLANTS, default="model8")
    sp.add_argument("--controller", choices=CONTROLLERS, default="scheduled")
    sp.add_argument("--duration", type=_positive("--duration"), default=4.0, help="move duration, s (> 0)")
    sp.add_argument("--schedule-on", choices=("measured", "nominal"), default="measured")
    sp.add_argument("--segments", type=int, choices=range(2, 101), default=10, metavar="{2..100}")
    sp.add_argument("--out", default=None, help="folder to save the time history (.npz) in")
    common(sp)
    sp.set_defaults(func=cmd_simulate)

    sp = sub.add_parser("reproduce", help="the paper's Sec. VII end to end: figures, tables, report, video")
    sp.add_argument("--out", default="results")
    sp.add_argument("--quick", action="store_true", help="coarser grids (CI: under 2 minutes)")
    sp.add_argument("--resume", action="store_true", help="reuse finished runs in OUT/runs.jsonl")
    sp.add_argument("--no-video", action="store_true")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_reproduce)

    sp = sub.add_parser("render", help="offscreen video of a closed-loop run")
    sp.add_argument("--plant", choices=PLANTS, default="mujoco")
    sp.add_argument("--controller", choices=CONTROLLERS, default="scheduled")
    sp.add_argument("--compare", choices=CONTROLLERS, default=None, help="second controller, side by side")
    sp.add_argument("--out", default="flexarm.mp4", help="FILE.mp4 (H.264) or FILE.gif")
    sp.add_argument("--fps", type=int, choices=range(1, 121), default=30, metavar="{1..120}")
    sp.add_argument("--size", default="640x480", help="WxH pixels")
    common(sp)
    sp.set_defaults(func=cmd_render)

    sp = sub.add_parser("sweep", help="a model-mismatch study on Dask (resumable)")
    sp.add_argument("spec", help="study spec (TOML), e.g. scripts/studies/payload_stiffness.toml")
    sp.add_argument("--out", required=True, help="results folder")
    sp.add_argument("--workers", type=int, default=2, help="local worker processes (1: serial, no Dask)")
    sp.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    sp.add_argument("--resume", action="store_true", help="redo only the runs missing from OUT/runs.jsonl")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_sweep)

    sp = sub.add_parser("certify", help="rate-bounded stability certificate and gain rates per scheme")
    sp.add_argument("--schemes", default="scheduled,naive",
                    help="comma-separated controllers (default: scheduled,naive)")
    sp.add_argument("--grid", type=int, default=3, help="θ2 grid nodes besides the design points (>= 2)")
    sp.add_argument("--nu-max", type=_positive("--nu-max"), default=10.0, help="upper end of the rate search, rad/s")
    sp.add_argument("--method", choices=("sdp", "lyapunov"), default="sdp",
                    help="sdp (default): P(θ) optimised as an LMI with cvxpy/Clarabel, about 15 minutes per "
                         "scheme on 2 cores; lyapunov: P(θ) fixed by frozen Lyapunov equations, seconds, "
                         "sound but very conservative")
    sp.add_argument("--out", default=None, help="folder for certify.json and gain_rates.png")
    common(sp)
    sp.set_defaults(func=cmd_certify)

    sp = sub.add_parser("bench", help="run a benchmark script (numbers and ratios)")
    sp.add_argument("what", help="model | design | scheduling | mujoco | render | sweep (scripts/bench_WHAT.py)")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_bench)
    return p


def main(argv=None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        args.func(args)
    except UsageError as exc:
        print(f"flexarm: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # bad values caught by the library's own validation
        print(f"flexarm: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())


def _entry() -> None:
    sys.exit(main())
