"""``flexarm render``."""

from __future__ import annotations

import json
from pathlib import Path

from flexarm_mj import __version__
from flexarm_mj.apps.cli.options import (
    UsageError,
    add_design,
    add_json,
    add_params,
    add_quiet,
    add_run,
    arm_params,
    clean,
    controller_name,
    outdir,
    prov,
    run_spec,
)


def _video_path(path: str) -> Path:
    p = Path(path)
    if not p.name.lower().endswith((".mp4", ".gif")):
        raise UsageError(f"--out must be a file ending in .mp4 or .gif, got {path!r}")
    if p.is_dir():
        raise UsageError(f"--out {path!r} is a directory; give a file name ending in .mp4 or .gif")
    outdir(str(p.parent))
    return p


def run(args):
    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
        if not (16 <= w <= 1920 and 16 <= h <= 1080):
            raise ValueError
    except ValueError:
        raise UsageError(f"--size must be WxH with 16 <= W <= 1920 and 16 <= H <= 1080, got {args.size!r}") from None
    params, plant_params = arm_params(args)
    from flexarm_mj.output.render import render_result
    from flexarm_mj.simulation.runs import simulate

    spec = run_spec(args, args.controller, params, plant_params)
    other_spec = run_spec(args, args.compare, params, plant_params) if args.compare else None
    path = _video_path(args.out)
    from flexarm_mj.progress import progress

    runs = [simulate(s) for s in progress([spec, other_spec] if other_spec else [spec], "closed-loop runs", unit="run")]
    res, other = runs[0], (runs[1] if other_spec else None)
    path = render_result(res, path, params=spec.evaluation_params, segments=spec.segments, fps=args.fps, size=(w, h),
                         other=other, labels=(str(spec.controller), str(args.compare or "")),
                         log=None if args.json or args.quiet else print)
    if args.json:
        print(json.dumps(clean({"video": str(path), "fps": args.fps, "size": [w, h], "version": __version__,
                                 "runs": [r.meta.get("run") for r in runs], "provenance": prov()})))


def add_parser(sub) -> None:
    """Add the ``render`` subcommand to ``sub``."""
    sp = sub.add_parser("render", help="offscreen video of a closed-loop run")
    add_run(sp, "mujoco", "the plant worth watching: the hinge chains, not the design model")
    sp.add_argument("--compare", type=controller_name, default=None, help="second controller, side by side")
    sp.add_argument("--out", default="flexarm.mp4", help="FILE.mp4 (H.264) or FILE.gif")
    sp.add_argument("--fps", type=int, choices=range(1, 121), default=30, metavar="{1..120}", help="frames per second")
    sp.add_argument("--size", default="640x480", help="WxH pixels")
    add_design(sp)
    add_params(sp, plant=True)
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=run)
