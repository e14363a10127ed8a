"""``flexarm reproduce``."""

from __future__ import annotations

import json

from flexarm_mj import constants
from flexarm_mj.apps.cli.options import (
    add_ff,
    add_intent,
    add_json,
    add_line,
    add_params,
    add_quiet,
    arm_params,
    clean,
    intent_of,
    log_for,
    number,
    outdir,
    tip_line,
)


def run(args):
    from flexarm_mj.apps.reproduce import reproduce

    params, plant_params = arm_params(args)
    out = outdir(args.out)
    ffs = constants.FEEDFORWARDS if args.ff == "both" else (args.ff,)
    res = reproduce(out, quick=args.quick, intent=intent_of(args), video=not args.no_video,
                    log=log_for(args), params=params, plant_params=plant_params, feedforwards=ffs,
                    feedforward_modes=args.ff_modes, feedforward_basis=args.ff_basis, workers=args.workers,
                    line=tip_line(args), feedforward_chain=args.ff_chain)
    if args.json:
        print(json.dumps(clean(res["runs"]), indent=1, allow_nan=False))


def add_parser(sub) -> None:
    """Add the ``reproduce`` subcommand to ``sub``."""
    sp = sub.add_parser("reproduce", help="the paper's Sec. VII end to end: figures, tables, report, video")
    sp.add_argument("--out", default="results", help="results folder")
    sp.add_argument("--quick", action="store_true", help="coarser grids, fewer runs of the paper design (CI)")
    add_intent(sp)
    sp.add_argument("--no-video", action="store_true", help="skip the video and the still")
    sp.add_argument("--workers", type=number("--workers", 1, 256, integer=True), default=None,
                    help="processes the closed-loop runs are spread over, in [1, 256] (default: the machine's "
                         "cores; results do not depend on it)")
    add_ff(sp, both=True)
    add_line(sp)
    add_params(sp, plant=True)
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=run)
