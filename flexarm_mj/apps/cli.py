"""The ``flexarm`` command line: thin subcommands over the library.

Every subcommand takes ``--json`` for machine-readable output where it prints numbers.
Bad input (any :class:`~flexarm_mj.errors.FlexarmError`) exits with status 2 and one line
saying what was wrong and what is allowed; anything else is a bug and keeps its traceback.

Building the parser imports only the registry and the constants, so ``flexarm --help``
does not load scipy, python-control or MuJoCo.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from flexarm_mj import __version__, constants
from flexarm_mj.errors import FlexarmError, ParameterError
from flexarm_mj.registry import controller_names, feedback_names, plant_names

__all__ = ["main", "build_parser", "UsageError"]


class UsageError(ParameterError):
    """Bad command-line input: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", argparse.ArgumentDefaultsHelpFormatter)
        super().__init__(*args, **kwargs)
        # argparse reads "-6.5e1" as an option; accept every float notation as a value.
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-inf$|^-nan$")

    def error(self, message):  # one line, status 2 (argparse prints usage + message)
        raise UsageError(message)


def _number(name, lo=-math.inf, hi=math.inf, *, lo_open=False, integer=False):
    """An argparse type: a finite number (or integer) in [lo, hi] ((lo, hi] with lo_open)."""
    def conv(s):
        try:
            v = int(s) if integer else float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be {'an integer' if integer else 'a number'}, "
                                             f"got {s!r}") from None
        ok = math.isfinite(v) and (lo < v if lo_open else lo <= v) and v <= hi
        if not ok:
            rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
            raise argparse.ArgumentTypeError(f"{name} must be in {rng}, got {s}")
        return v
    return conv


def _controller(s):
    from flexarm_mj.registry import parse_controller

    try:
        return parse_controller(s)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _schemes(s):
    """--schemes: a non-empty comma-separated list of feedback schemes (a scheme of the
    design's bank: the paper's law, its rivals, an LTI controller), each checked here."""
    from flexarm_mj.registry import parse_controller

    names = [x.strip() for x in s.split(",")]
    if not s.strip() or any(not x for x in names):
        raise argparse.ArgumentTypeError(f"must be a comma-separated list of feedback schemes, got {s!r}")
    for x in names:
        try:
            ok = parse_controller(x).role in ("lti", "scheduled")
        except ParameterError:
            ok = False
        if not ok:
            raise argparse.ArgumentTypeError(f"{x!r} is not a feedback scheme; allowed: "
                                             f"{', '.join(feedback_names())} or lti-DEG")
    return tuple(names)


def _plant(s):
    from flexarm_mj.registry import parse_plant

    try:
        return parse_plant(s)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _assignment(s):
    name, eq, value = s.partition("=")
    if not eq or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {s!r}")
    named = {"damping_model": constants.DAMPING_MODELS, "mode_basis": constants.MODE_BASES}  # not numeric
    if name.strip() in named:
        allowed = named[name.strip()]
        if value not in allowed:
            raise argparse.ArgumentTypeError(f"{name.strip()} must be one of {allowed}, got {value!r}")
        return name.strip(), value
    try:
        v = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name.strip()}: value must be a number, got {value!r}") from None
    return name.strip(), (int(v) if name.strip() == "n_modes" and v == int(v) else v)


def _delta_n(text):
    if text == "eq24":
        return text
    try:
        return _number("--delta-n", 0.0, 1.0)(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"--delta-n must be a number in [0, 1] or eq24, got {text!r}") from None


#: Relative tolerance below which a computed zero's imaginary part is rounding (a real zero).
ZERO_TOL = 1e-6


def clean_roots(z):
    """Roots with imaginary parts below ZERO_TOL·max(1, |z|) set to zero: python-control's
    transmission zeros of a real system come back with ±1e-5 j parts on real zeros."""
    import numpy as np

    z = np.asarray(z, dtype=complex)
    small = np.abs(z.imag) <= ZERO_TOL * np.maximum(1.0, np.abs(z))
    return np.where(small, z.real + 0j, z)


def _prov() -> dict:
    from flexarm_mj.storage.provenance import provenance

    return provenance()


def _deg_in_range(value: float, ref) -> float:
    lo, hi = (math.degrees(x) for x in ref.theta2_range)
    if not lo - 1e-9 <= value <= hi + 1e-9:
        raise UsageError(f"--theta2 {value:g} deg is outside the path's range [{lo:.2f}, {hi:.2f}] deg")
    return math.radians(value)


def _clean(x):
    """JSON-safe (null for NaN, lists for tuples): the store's own sanitiser."""
    from flexarm_mj.storage.store import jsonable

    return jsonable(x)


def _emit(args, data: dict, text: str) -> None:
    print(json.dumps(_clean(data), indent=1, allow_nan=False) if args.json else text)


def _outdir(path: str) -> Path:
    """The output folder, checked before any work: not a file, not being written by another
    flexarm, and writable where it would be created. It is not created here: a folder
    appears with its first file (:func:`~flexarm_mj.storage.atomic_path`), so a refused
    command leaves nothing behind."""
    import tempfile

    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"output folder {path!r} is a file; choose a folder for --out")
    if p.is_dir():
        from flexarm_mj.storage.store import check_unlocked

        check_unlocked(p)  # a folder another flexarm is writing: refused before any import or work
    probe_in = p
    while not probe_in.exists():
        probe_in = probe_in.parent
    try:
        if not probe_in.is_dir():
            raise NotADirectoryError(20, "not a directory")
        tempfile.TemporaryFile(dir=probe_in).close()
    except OSError as exc:
        raise UsageError(f"output folder {path!r} is not writable ({exc.strerror}); choose a writable --out") from None
    return p


def _params(args, *, n_modes: int | None = None):
    """(design-model params, evaluation-plant params or None) from --params, --param and
    --plant-param, validated by ArmParams."""
    from dataclasses import replace

    from flexarm_mj.model.params import load_params_file, seed_params

    base = seed_params() if n_modes is None else seed_params(n_modes)
    if getattr(args, "params", None):
        base = load_params_file(args.params, base)
    try:
        base = base.with_overrides(dict(getattr(args, "param", None) or []))
    except ParameterError as exc:
        raise UsageError(f"--param: {exc}") from None
    if n_modes is not None:
        base = replace(base, n_modes=n_modes)
    plant = None
    if getattr(args, "plant_param", None):
        try:
            plant = base.with_overrides(dict(args.plant_param))
        except ParameterError as exc:
            raise UsageError(f"--plant-param: {exc}") from None
    return base, plant


def _design_spec(args, params=None):
    from flexarm_mj.design import DesignSpec

    kw = {} if params is None else {"params": params}
    return DesignSpec.for_weight(getattr(args, "weight", "robust") or "robust", getattr(args, "gamma", None),
                                 outputs=getattr(args, "outputs", "both") or "both",
                                 linearization=getattr(args, "linearization", "rest") or "rest",
                                 tip_scale=getattr(args, "tip_scale", 1.0), joint_scale=getattr(args, "joint_scale", 1.0),
                                 **kw)


def _run_spec(args, controller, params, plant_params):
    from dataclasses import replace

    from flexarm_mj.model.trajectory import TipLine
    from flexarm_mj.simulation.runs import RunSpec

    design = replace(_design_spec(args, params), line=TipLine(duration=args.duration, speed_profile=args.speed_profile))
    return RunSpec(plant=args.plant, controller=controller, design=design, plant_params=plant_params,
                   schedule_on=args.schedule_on, segments=args.segments, table=args.table, settle=args.settle,
                   feedforward=args.ff, feedforward_modes=args.ff_modes, feedforward_basis=args.ff_basis)


# ------------------------------------------------------------------------ subcommands
def cmd_modes(args):
    from flexarm_mj.analysis.paper_audit import coupled_modes
    from flexarm_mj.model.beam import beam_frequencies
    from flexarm_mj.model.trajectory import ReferenceMotion

    p, _ = _params(args, n_modes=args.n_modes)
    th = _deg_in_range(args.theta2, ReferenceMotion(p))
    beam = beam_frequencies(p.link1, max(3, args.n_modes)).tolist()
    rows = coupled_modes(p, th, args.n_modes, args.segments, analytic=args.plant in ("all", "model"),
                         mujoco=args.plant in ("all", "mujoco"))
    what = {constants.model_name(n): f"assumed-modes arm, {n} mode(s) per link"
            + (f" ({b})" if (b := p.with_n_modes(n).mode_basis) != "clamped-free" else "") + f", damping {p.damping_model}"
            for n in (1, args.n_modes)}
    what["mujoco"] = f"MuJoCo arm, {args.segments} segments per link, hinge damping (Kelvin-Voigt)"
    plants = {r["plant"]: r for r in rows}
    main_name = "mujoco" if args.plant == "mujoco" else constants.model_name(args.n_modes)
    data = {"beam_clamped_free_rad_s": beam, "arm_rad_s": plants[main_name]["omega_rad_s"],
            "plants": {n: {"description": what[n], "omega_rad_s": r["omega_rad_s"],
                           "damping_ratio": r["damping_ratio"]} for n, r in plants.items()},
            "theta2_deg": args.theta2, "plant": args.plant, "n_modes": args.n_modes, "params": p.to_dict(),
            "version": __version__, "provenance": _prov()}
    lines = [f"clamped-free beam (link 1): {', '.join(f'{w:.3f}' for w in beam)} rad/s",
             f"coupled arm at rest at θ2 = {args.theta2:g}°, ζ = {p.damping_ratio:g} ({p.damping_model} damping "
             f"on the analytic models): ω_n rad/s (ζ)"]
    lines += [f"  {n:8s} " + ", ".join(f"{wi:.3f} ({zi:.4f})" for wi, zi in zip(r["omega_rad_s"], r["damping_ratio"]))
              + f"   [{what[n]}]" for n, r in plants.items()]
    _emit(args, data, "\n".join(lines))


def cmd_plant(args):
    import numpy as np

    from flexarm_mj.model.arm import AssumedModesArm
    from flexarm_mj.model.linearize import crossover_frequency, frozen_plant
    from flexarm_mj.model.trajectory import ReferenceMotion

    p, _ = _params(args, n_modes=args.n_modes)
    ref = ReferenceMotion(p)
    P = frozen_plant(AssumedModesArm(p), _deg_in_range(args.theta2, ref), args.outputs, ref)
    poles = P.poles()
    zeros = clean_roots(P.zeros()) if P.noutputs == P.ninputs else np.array([])
    wc = crossover_frequency(P, input_index=0)
    cx = lambda z: [[float(v.real), float(v.imag)] for v in z]  # noqa: E731
    data = {"poles": cx(poles), "zeros": cx(zeros), "zero_tolerance": ZERO_TOL, "crossover_rad_s": wc,
            "outputs": args.outputs, "theta2_deg": args.theta2, "params": p.to_dict(), "version": __version__,
            "provenance": _prov()}
    text = (f"P(θ2 = {args.theta2:g}°), outputs {args.outputs}, {P.nstates} states\n"
            f"poles: {np.array2string(poles, precision=3)}\nzeros: {np.array2string(zeros, precision=3)}\n"
            f"crossover u1 → outputs: {wc:.3f} rad/s")
    _emit(args, data, text)


def cmd_design(args):
    import numpy as np

    from flexarm_mj.controllers.builtin import arm_design

    params, _ = _params(args)
    out = _outdir(args.out) if args.out else None
    d = arm_design(_design_spec(args, params))
    grid = d.theta2_grid(args.grid)
    g = d.gamma_min_curve(grid)
    dist = d.distance_curve(grid)
    delta_n = d.delta_n_curve(grid) if args.delta_n == "eq24" else args.delta_n
    try:
        sel = d.select_points(grid, delta_n=delta_n, metric=args.distance)
        points, why = np.degrees(sel.points).tolist(), None
    except ParameterError as exc:  # Eq. 25 admits no design point: a result, not a usage error
        points, why = None, str(exc)
    syn = d.designs()
    data = {"theta2_deg": np.degrees(grid).tolist(), "gamma_min": g.tolist(),
            "distance_from_first": dist.tolist(), "design_points_deg": points, "selection_error": why,
            "distance": args.distance, "delta_n": (np.where(np.isfinite(delta_n), delta_n, None).tolist()
                                                  if args.delta_n == "eq24" else args.delta_n),
            "paper_points_deg": np.degrees(d.points).tolist(),
            "controllers": [{"theta2_deg": math.degrees(p), "gamma": s.gamma, "gamma_min": s.gamma_min,
                             "F": s.F.tolist(), "L": s.L.tolist()} for p, s in zip(d.points, syn)],
            "params": params.to_dict(), "version": __version__, "provenance": _prov()}
    if out is not None:
        from flexarm_mj.storage import atomic_write_text

        atomic_write_text(out / "design.json", json.dumps(_clean(data), indent=1, allow_nan=False))
    text = (f"γ_min over θ2 ∈ [{np.degrees(grid[0]):.1f}, {np.degrees(grid[-1]):.1f}]°: "
            f"{g.min():.3f} .. {g.max():.3f} (outputs {d.spec.outputs})\n"
            f"design points by Eq. {'25' if args.delta_n else '20'} ({args.distance} distance): "
            + (f"{', '.join(f'{x:.1f}' for x in points)} deg\n" if points is not None else f"none: {why}\n")
            + "\n".join(f"K at {math.degrees(p):.1f}°: γ = {s.gamma:.3f} (γ_min {s.gamma_min:.3f}), "
                        f"‖F‖ = {np.linalg.norm(s.F):.3g}, ‖L‖ = {np.linalg.norm(s.L):.3g}"
                        for p, s in zip(d.points, syn)))
    _emit(args, data, text)


def cmd_simulate(args):
    import numpy as np

    from flexarm_mj.protocols import SENSOR_NAMES, SENSOR_UNITS

    params, plant_params = _params(args)  # refused before the numerical stack loads
    from flexarm_mj.simulation.runs import simulate

    spec = _run_spec(args, args.controller, params, plant_params)
    out = _outdir(args.out) if args.out else None
    res = simulate(spec)
    m = res.metrics()
    m.update({"plant": str(spec.plant), "controller": str(spec.controller), "reason": res.reason or None,
              "run": spec.to_dict(), "inverse": res.meta.get("inverse"), "version": __version__,
              "provenance": _prov()})
    if out is not None:
        from flexarm_mj.storage import atomic_path

        with atomic_path(out / f"run_{spec.plant}_{spec.controller}.npz") as tmp, open(tmp, "wb") as fh:
            np.savez(fh, t=res.t, sensors=res.sensors, torque=res.torque, tip_ref=res.tip_ref,
                     theta_ref=res.theta_ref, sensor_names=np.array(SENSOR_NAMES), sensor_units=np.array(SENSOR_UNITS),
                     units=np.array(json.dumps({"t": "s", "torque": "N m", "tip_ref": "m", "theta_ref": "rad"})),
                     run=np.array(json.dumps(_clean(m))))
    status = "stable" if m["stable"] else f"DIVERGED at {m['diverged_at_s']:.3f} s ({res.reason})"
    text = (f"{spec.plant} / {spec.controller} ({spec.feedforward} feed-forward): tip RMS "
            f"{m['rms_tip_error_m'] * 1e3:.2f} mm, max {m['max_tip_error_m'] * 1e3:.2f} mm, final "
            f"{m['final_tip_error_m'] * 1e3:.2f} mm, peak torque {m['peak_torque_Nm']:.2f} N m, {status}")
    _emit(args, m, text)


def cmd_reproduce(args):
    from flexarm_mj.apps.reproduce import reproduce

    params, plant_params = _params(args)
    out = _outdir(args.out)
    ffs = constants.FEEDFORWARDS if args.ff == "both" else (args.ff,)
    res = reproduce(out, quick=args.quick, intent=_intent(args), video=not args.no_video,
                    log=_log(args), params=params, plant_params=plant_params, feedforwards=ffs,
                    feedforward_modes=args.ff_modes, feedforward_basis=args.ff_basis, workers=args.workers)
    if args.json:
        print(json.dumps(_clean(res["runs"]), indent=1, allow_nan=False))


def _video_path(path: str) -> Path:
    p = Path(path)
    if not p.name.lower().endswith((".mp4", ".gif")):
        raise UsageError(f"--out must be a file ending in .mp4 or .gif, got {path!r}")
    if p.is_dir():
        raise UsageError(f"--out {path!r} is a directory; give a file name ending in .mp4 or .gif")
    _outdir(str(p.parent))
    return p


def cmd_render(args):
    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
        if not (16 <= w <= 1920 and 16 <= h <= 1080):
            raise ValueError
    except ValueError:
        raise UsageError(f"--size must be WxH with 16 <= W <= 1920 and 16 <= H <= 1080, got {args.size!r}") from None
    params, plant_params = _params(args)
    from flexarm_mj.output.render import render_result
    from flexarm_mj.simulation.runs import simulate

    spec = _run_spec(args, args.controller, params, plant_params)
    other_spec = _run_spec(args, args.compare, params, plant_params) if args.compare else None
    path = _video_path(args.out)
    from flexarm_mj.progress import progress

    runs = [simulate(s) for s in progress([spec, other_spec] if other_spec else [spec], "closed-loop runs", unit="run")]
    res, other = runs[0], (runs[1] if other_spec else None)
    path = render_result(res, path, params=spec.evaluation_params, segments=spec.segments, fps=args.fps, size=(w, h),
                         other=other, labels=(str(spec.controller), str(args.compare or "")),
                         log=None if args.json or args.quiet else print)
    if args.json:
        print(json.dumps(_clean({"video": str(path), "fps": args.fps, "size": [w, h], "version": __version__,
                                 "runs": [r.meta.get("run") for r in runs], "provenance": _prov()})))


def _intent(args) -> str:
    chosen = [k for k in ("resume", "extend", "replace") if getattr(args, k, False)]
    if len(chosen) > 1:
        raise UsageError(f"choose one of --resume, --extend, --replace, got {', '.join('--' + c for c in chosen)}")
    return chosen[0] if chosen else "new"


def _mm(x) -> str:
    return "–" if x is None else f"{1000 * x:.2f} mm"


def cmd_sweep(args):
    from flexarm_mj.studies import load_spec, sweep
    from flexarm_mj.studies.results import summarize

    intent = _intent(args)
    out = _outdir(args.out)
    spec = load_spec(args.spec, log=None if args.quiet else _stderr)  # validated before any run starts
    rows = sweep(spec, out, workers=args.workers, scheduler=args.scheduler, intent=intent, yes=args.yes,
                 progress=not args.json and not args.quiet, log=None if args.quiet else _stderr, figures=args.figures)
    summ = summarize(rows)
    if args.json:
        from flexarm_mj.simulation.runs import design_dict

        data = {"study": spec.name, "out": str(out), "version": __version__, "design": design_dict(spec.design_spec()),
                "summary": summ, "reasons": sorted({r["reason"] for r in rows if r.get("reason")}),
                "errors": sorted({r["exception"] for r in rows if r.get("exception")})}
        print(json.dumps(_clean(data), indent=1, allow_nan=False))
    else:
        for r in summ:
            print(f"{r['plant']:8s} {r['controller']:10s} runs {r['runs']:4d}  stable {r['stable']:4d}  "
                  f"diverged {r['diverged']:4d}  errors {r['errors']:3d}  median {_mm(r['median_rms_tip_error_m'])}  "
                  f"p95 {_mm(r['p95_rms_tip_error_m'])}")
        print(f"wrote {out}/results.sqlite (the store), runs.csv, summary.csv, summary.json"
              + (" and plots" if args.figures else f"; figures: flexarm report {out}"))


def cmd_claims(args):
    from flexarm_mj.studies.claims import STATEMENTS, claims_sweep, load_claims_spec

    intent = _intent(args)
    spec = load_claims_spec(args.spec)  # validated before any work
    out = _outdir(args.out)
    rows = claims_sweep(spec, out, quick=args.quick, workers=args.workers, intent=intent,
                        progress=not args.json and not args.quiet, log=None if args.quiet else _stderr)
    ok = [r for r in rows if not r.get("exception")]
    counts = {k: sum(bool(r.get(f"holds_{k}")) for r in ok) for k in STATEMENTS}
    all_hold = [r["candidate"] for r in ok if r.get("n_hold") == len(STATEMENTS)]
    if args.json:
        print(json.dumps(_clean({"study": spec.name, "out": str(out), "version": __version__, "candidates": len(rows),
                                 "errors": len(rows) - len(ok), "holds": counts, "all_hold": all_hold}),
                         indent=1, allow_nan=False))
    else:
        for k, what in STATEMENTS.items():
            print(f"{counts[k]:5d} of {len(ok)}  {what}")
        print(f"all statements together: {len(all_hold)} of {len(ok)} candidates; "
              f"wrote {out}/report.md, claims.csv and results.sqlite")


def cmd_report(args):
    from flexarm_mj.storage import read_owner
    from flexarm_mj.storage.store import folder_lock

    owner = read_owner(args.folder)
    if owner is None:
        raise UsageError(f"{args.folder} holds no results store (results.sqlite)")
    if owner["kind"] == "study":
        from flexarm_mj.studies.results import regenerate
    elif owner["kind"] == "claims":
        from flexarm_mj.studies.claims import regenerate
    else:
        from flexarm_mj.apps.reproduce import regenerate
    with folder_lock(args.folder):  # it rewrites the folder's files: no writer may be at work
        rows = regenerate(args.folder)
    if args.json:
        print(json.dumps({"folder": str(args.folder), "owner": owner["kind"], "runs": len(rows)}))
    else:
        print(f"regenerated the derived files of {args.folder} ({owner['kind']}, {len(rows)} runs) from its store")


def _log(args):
    """Where stage messages go: stdout, or nowhere with --json (stdout is the JSON) or --quiet."""
    return (lambda *a: None) if args.json or getattr(args, "quiet", False) else print


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr)


def cmd_certify(args):
    from flexarm_mj.analysis.certify import certify_design

    params, _ = _params(args)
    out = _outdir(args.out) if args.out else None
    res = certify_design(_design_spec(args, params), schemes=args.schemes,
                         grid_points=args.grid, nu_max=args.nu_max, out=out,
                         log=None if args.json or args.quiet else print,
                         method=args.method)
    if args.json:
        print(json.dumps(_clean({**res, "params": params.to_dict(), "provenance": _prov()}), indent=1,
                         allow_nan=False))


def _scripts_dir() -> Path | None:
    """scripts/ of the source checkout: beside the package (editable install) or in the
    current folder."""
    for cand in (Path(__file__).resolve().parents[2] / "scripts", Path.cwd() / "scripts"):
        if any(cand.glob("bench_*.py")):
            return cand
    return None


def cmd_bench(args):
    import runpy

    scripts = _scripts_dir()
    if scripts is None:
        raise UsageError("flexarm bench runs the benchmark scripts of a source checkout (scripts/bench_*.py); "
                         "run it from the repository's top folder")
    allowed = sorted(p.stem[len("bench_"):] for p in scripts.glob("bench_*.py"))
    script = scripts / f"bench_{args.what}.py"
    if not script.exists():
        raise UsageError(f"no benchmark {args.what!r}; allowed: {', '.join(allowed)}")
    sys.argv = [str(script)] + [f"--{k}" for k in ("json", "readme", "full") if getattr(args, k, False)]
    runpy.run_path(str(script), run_name="__main__")


# ------------------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    """The ``flexarm`` parser. Imports the registry and the constants only."""
    c = constants
    p = _Parser(prog="flexarm", description="Gain-scheduled H∞ control of a two-link flexible arm "
                                            "(analytic design model, MuJoCo evaluation plant).")
    p.add_argument("--version", action="version", version=f"flexarm_mj {__version__}")
    p.add_argument("--plugin", action="append", metavar="MODULE", default=None,
                   help="import MODULE first, to register your controllers and plants (repeatable; also "
                        "FLEXARM_PLUGINS=mod1,mod2 and the 'flexarm_mj.plugins' entry-point group)")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    ctrl_help = "controller: " + ", ".join(controller_names()) + " (lti-DEG at any design point)"
    plant_help = "plant: " + ", ".join(plant_names()) + " (modelN: assumed modes, N = 4 + 4·modes states)"

    def add_intent(sp):
        g = sp.add_mutually_exclusive_group()
        g.add_argument("--resume", action="store_true",
                       help="continue the same spec in OUT: run only what its store does not hold")
        g.add_argument("--extend", action="store_true",
                       help="add this (changed) spec's runs to OUT, keeping the runs already there")
        g.add_argument("--replace", action="store_true",
                       help="start OUT over; its old store is kept beside as results.replaced-TIME.sqlite")

    def add_quiet(sp):
        sp.add_argument("--quiet", action="store_true", help="no progress bars and no stage messages")

    def add_json(sp):
        sp.add_argument("--json", action="store_true", help="print machine-readable JSON")

    def add_params(sp, plant=False):
        sp.add_argument("--param", action="append", type=_assignment, metavar="NAME=VALUE", default=None,
                        help="set an arm parameter of the design model (repeatable), e.g. payload_mass=0.5 or "
                             "link1.EI=2; names: see flexarm_mj.model.params.param_names()")
        sp.add_argument("--params", metavar="FILE.toml", default=None,
                        help="arm parameters from a TOML file (top-level names, [link1]/[link2] tables); "
                             "--param overrides it")
        if plant:
            sp.add_argument("--plant-param", action="append", type=_assignment, metavar="NAME=VALUE", default=None,
                            help="perturb the evaluation plant only (repeatable): the design keeps --param/--params")

    def add_design(sp):
        sp.add_argument("--outputs", choices=c.OUTPUTS, default="both",
                        help="measured outputs of the design: both = tip + joint encoders")
        sp.add_argument("--weight", choices=c.WEIGHT_NAMES, default="robust",
                        help="loop shape: robust = this project's 5(s+1)/s·10/(s+10) per input with joint outputs "
                             f"weighted 0.3; seed = the paper's (s+1e5)/(s+100) (Eq. 41) at γ = {c.PAPER_GAMMA}; "
                             "trim = 0.1(s+0.3)/s·10/(s+10), joints weighted 0.05, for a loop around --ff flexible")
        sp.add_argument("--gamma", type=_number("--gamma", 1.0, lo_open=True), default=None,
                        help=f"absolute γ (> 1; default: {c.PAPER_GAMMA} with --weight seed, else 1.1·γ_min)")
        sp.add_argument("--linearization", choices=c.LINEARIZATIONS, default="rest",
                        help="design plants at rest at each θ2 (the paper's family) or linearised along the flexible "
                             "nominal motion (velocity, acceleration and deflection terms)")
        sp.add_argument("--tip-scale", type=_number("--tip-scale", 1e-6, 1e6), default=1.0,
                        help="W2 per metre of tip position, in [1e-6, 1e6]: 1 = tip in m, 1000 = in mm "
                             "(γ_min depends on it)")
        sp.add_argument("--joint-scale", type=_number("--joint-scale", 1e-6, 1e6), default=1.0,
                        help="W2 per radian of joint angle, in [1e-6, 1e6]: 1 = rad, 57.3 = deg")

    def add_run(sp, plant_default, why):
        sp.add_argument("--plant", type=_plant, default=plant_default, help=f"{plant_help}; default {why}")
        sp.add_argument("--controller", type=_controller, default="scheduled", help=ctrl_help)
        sp.add_argument("--duration", type=_number("--duration", 0.5, 60.0), default=c.DEFAULT_DURATION_S,
                        help="move duration, s, in [0.5, 60]")
        sp.add_argument("--settle", type=_number("--settle", 0.0, 60.0), default=c.SETTLE_S,
                        help="time after the move, s, in [0, 60]")
        sp.add_argument("--schedule-on", choices=c.SCHEDULE_ON, default="measured",
                        help="θ2 for the gains: measured (elbow encoder) or nominal (reference)")
        sp.add_argument("--segments", type=int, choices=range(2, 101), default=c.DEFAULT_SEGMENTS,
                        metavar="{2..100}", help="MuJoCo segments per link")
        sp.add_argument("--table", type=_number("--table", 0, 100_000, integer=True), default=c.GAIN_TABLE_POINTS,
                        help="gain-table points over the scheduling domain (0: exact gains every tick)")
        add_ff(sp)
        sp.add_argument("--speed-profile", choices=c.SPEED_PROFILES, default="smooth",
                        help="tip speed profile: smooth (Gaussian bell with continuous acceleration) or truncated "
                             "(the bell cut at its ends: acceleration jumps at the start and the end)")

    def add_ff(sp, both=False):
        choices = c.FEEDFORWARDS + (("both",) if both else ())
        sp.add_argument("--ff", choices=choices, default="both" if both else "rigid",
                        help="feed-forward: rigid (rigid-arm inverse dynamics) or flexible (stable inverse of the "
                             "flexible arm, with pre-actuation before t = 0)" + ("; both: side by side" if both else ""))
        sp.add_argument("--ff-modes", type=int, choices=range(1, 5), default=None, metavar="{1..4}",
                        help="modes per link of the model the flexible inverse is computed on; None: the "
                             "design model's (1)")
        sp.add_argument("--ff-basis", choices=c.MODE_BASES, default=None,
                        help="that model's shapes: clamped-free modes, or static-correction (the last mode replaced "
                             "by the static shape under a tip moment, so that link 1 bends under the elbow torque as "
                             "the beam does; needs --ff-modes 2 or more); None: the design model's (clamped-free)")

    sp = sub.add_parser("modes", help="natural frequencies and damping ratios of every plant",
                        description="Clamped-free beam frequencies, and the coupled arm's modes at rest "
                                    "(natural frequency and damping ratio of each) on every plant.")
    sp.add_argument("--n-modes", type=int, choices=range(1, 5), default=2, metavar="{1..4}",
                    help="assumed modes per link")
    sp.add_argument("--theta2", type=float, default=-65.0, help="elbow angle, deg (inside the path's range)")
    sp.add_argument("--plant", choices=("all", "model", "mujoco"), default="all",
                    help="all: the 8-state model, the --n-modes model and MuJoCo; model: assumed modes; "
                         "mujoco: the hinge chains")
    sp.add_argument("--segments", type=int, choices=range(2, 101), default=c.DEFAULT_SEGMENTS, metavar="{2..100}",
                    help="MuJoCo segments per link")
    add_params(sp)
    add_json(sp)
    sp.set_defaults(func=cmd_modes)

    sp = sub.add_parser("plant", help="poles, zeros and crossover of the frozen plant P(θ2)",
                        description="Poles, transmission zeros and crossover of P(θ2). Zeros whose imaginary "
                                    "part is below 1e-6·max(1, |z|) are printed as real (rounding of the "
                                    "zero computation).")
    sp.add_argument("--theta2", type=float, default=-65.0, help="elbow angle, deg (inside the path's range)")
    sp.add_argument("--outputs", choices=c.OUTPUTS, default="tip",
                    help="outputs of P; default tip, as in the paper's Fig. 2a (u1 → tip), where the designs "
                         "default to both")
    sp.add_argument("--n-modes", type=int, choices=range(1, 5), default=1, metavar="{1..4}",
                    help="assumed modes per link (1: the 8-state design model)")
    add_params(sp)
    add_json(sp)
    sp.set_defaults(func=cmd_plant)

    sp = sub.add_parser("design", help="γ_min and distance curves, design points, controllers")
    sp.add_argument("--grid", type=_number("--grid", 2, 10_000, integer=True), default=200,
                    help="θ2 grid points, in [2, 10000]")
    sp.add_argument("--delta-n", type=_delta_n, default=0.0,
                    help="unmodelled-dynamics bound ‖Δ_N‖∞ of Eq. 25: a number in [0, 1], or eq24 to compute "
                         "Eq. 24 against the 12-state model at every grid point")
    sp.add_argument("--distance", choices=("ncf", "gap", "nugap"), default="ncf",
                    help="distance the design points are marched with: Eq. 20's ‖[ΔN, ΔM]‖∞, the gap metric "
                         "or the ν-gap")
    sp.add_argument("--out", default=None, help="folder to save design.json in")
    add_design(sp)
    add_params(sp)
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=cmd_design)

    sp = sub.add_parser("simulate", help="one closed-loop run")
    add_run(sp, "model8", "the design model (fast, and the paper's Fig. 5)")
    sp.add_argument("--out", default=None, help="folder to save the time history (.npz) in")
    add_design(sp)
    add_params(sp, plant=True)
    add_json(sp)
    sp.set_defaults(func=cmd_simulate)

    sp = sub.add_parser("reproduce", help="the paper's Sec. VII end to end: figures, tables, report, video")
    sp.add_argument("--out", default="results", help="results folder")
    sp.add_argument("--quick", action="store_true", help="coarser grids, fewer runs of the paper design (CI)")
    add_intent(sp)
    sp.add_argument("--no-video", action="store_true", help="skip the video and the still")
    sp.add_argument("--workers", type=_number("--workers", 1, 256, integer=True), default=None,
                    help="processes the closed-loop runs are spread over, in [1, 256] (default: the machine's "
                         "cores; results do not depend on it)")
    add_ff(sp, both=True)
    add_params(sp, plant=True)
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=cmd_reproduce)

    sp = sub.add_parser("render", help="offscreen video of a closed-loop run")
    add_run(sp, "mujoco", "the plant worth watching: the hinge chains, not the design model")
    sp.add_argument("--compare", type=_controller, default=None, help="second controller, side by side")
    sp.add_argument("--out", default="flexarm.mp4", help="FILE.mp4 (H.264) or FILE.gif")
    sp.add_argument("--fps", type=int, choices=range(1, 121), default=30, metavar="{1..120}", help="frames per second")
    sp.add_argument("--size", default="640x480", help="WxH pixels")
    add_design(sp)
    add_params(sp, plant=True)
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=cmd_render)

    sp = sub.add_parser("sweep", help="a model-mismatch study on Dask (resumable)")
    sp.add_argument("spec", help="study spec (TOML), e.g. scripts/studies/payload_stiffness.toml")
    sp.add_argument("--out", required=True, help="results folder")
    sp.add_argument("--workers", type=_number("--workers", 1, 256, integer=True), default=2,
                    help="local worker processes (1: serial, no Dask)")
    sp.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    add_intent(sp)
    sp.add_argument("--yes", action="store_true",
                    help="launch a study of more than 2000 runs (its run count and time estimate are printed first)")
    sp.add_argument("--no-figures", dest="figures", action="store_false",
                    help="write the store and the tables only; `flexarm report OUT` draws the figures later")
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=cmd_sweep)

    sp = sub.add_parser("claims", help="the unknown-arm study: which arms make the paper's statements true (resumable)",
                        description="Evaluate the paper's checkable statements (Figs. 2a, 2b, 3, 4, 6) on candidate "
                                    "arms drawn from a box of the unknowns (hubs, motor, payload, damping, output "
                                    "units, duration); see flexarm_mj.studies.claims.")
    sp.add_argument("spec", help="claims spec (TOML), e.g. scripts/studies/unknown_arm.toml")
    sp.add_argument("--out", required=True, help="results folder")
    sp.add_argument("--quick", action="store_true", help="the spec's quick_samples candidates on coarse θ2 grids")
    sp.add_argument("--workers", type=_number("--workers", 1, 256, integer=True), default=2,
                    help="local worker processes (1: serial, no Dask)")
    add_intent(sp)
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=cmd_claims)

    sp = sub.add_parser("report", help="rewrite a results folder's tables, report and figures from its store alone")
    sp.add_argument("folder", help="a folder written by flexarm sweep or flexarm reproduce")
    add_json(sp)
    sp.set_defaults(func=cmd_report)

    sp = sub.add_parser("certify", help="rate-bounded stability certificate and gain rates per scheme")
    sp.add_argument("--schemes", type=_schemes, default="scheduled,naive",
                    help="comma-separated feedback schemes: " + ", ".join(feedback_names()) + " (lti-DEG at any "
                         "design point)")
    sp.add_argument("--grid", type=_number("--grid", 2, 1000, integer=True), default=3,
                    help="θ2 grid nodes besides the design points and their midpoints, in [2, 1000]")
    sp.add_argument("--nu-max", type=_number("--nu-max", 0.0, 1e6, lo_open=True), default=10.0,
                    help="upper end of the rate search, rad/s")
    sp.add_argument("--method", choices=c.CERTIFY_METHODS, default="sdp",
                    help="sdp: P(θ) optimised as an LMI with Clarabel (the observer-based schemes' loop split into "
                         "its plant and estimation-error blocks), about 25 s per scheme on 2 cores; "
                         "lyapunov: P(θ) fixed by frozen Lyapunov equations, seconds, sound but very conservative")
    sp.add_argument("--out", default=None, help="folder for certify.json and gain_rates.png")
    add_design(sp)
    add_params(sp)
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=cmd_certify)

    sp = sub.add_parser("bench", help="run a benchmark script of the source checkout (numbers and ratios)")
    sp.add_argument("what", help="limits (every figure of the speed targets, as ratios) | tick | model | design | "
                                 "scheduling | mujoco | render | sweep | certify | cli | ... (scripts/bench_WHAT.py)")
    sp.add_argument("--readme", action="store_true", help="write the numbers into the README's block")
    sp.add_argument("--full", action="store_true", help="limits: also the full reproduce, the tests and BLAS pairs; "
                    "certify: also one 24-state solve against the split ones")
    add_json(sp)
    sp.set_defaults(func=cmd_bench)
    return p


def _plugin_args(argv) -> list[str]:
    """The --plugin MODULE values, read before the parser is built: a plugin registers
    the names the parser then accepts."""
    out = []
    for i, a in enumerate(argv):
        if a == "--plugin" and i + 1 < len(argv):
            out.append(argv[i + 1])
        elif a.startswith("--plugin="):
            out.append(a.split("=", 1)[1])
    return out


def main(argv=None) -> int:
    """Run ``flexarm`` with argv (default sys.argv[1:]); returns the exit status."""
    from flexarm_mj.registry import load_plugins

    argv = sys.argv[1:] if argv is None else list(argv)
    from flexarm_mj.storage.provenance import set_command

    set_command(["flexarm", *argv])
    try:
        load_plugins(_plugin_args(argv))
        parser = build_parser()
        args = parser.parse_args(argv)
        if getattr(args, "quiet", False):
            from flexarm_mj.progress import set_quiet

            set_quiet(True)
        args.func(args)
    except FlexarmError as exc:  # bad input or a named failure: one line
        print(f"flexarm: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # the store commits each run in its own transaction: nothing finished is lost
        print("flexarm: interrupted; every run that had finished is in the store (the same command with "
              "--resume continues)", file=sys.stderr)
        return 130
    return 0


def _entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    sys.exit(main())
