"""``flexarm sweep``."""

from __future__ import annotations

import json

from flexarm_mj import __version__
from flexarm_mj.apps.cli.options import (
    add_intent,
    add_json,
    add_quiet,
    clean,
    intent_of,
    mm,
    number,
    outdir,
    stderr,
)


def run(args):
    from flexarm_mj.studies import load_spec, sweep
    from flexarm_mj.studies.results import summarize

    intent = intent_of(args)
    out = outdir(args.out)
    spec = load_spec(args.spec, log=None if args.quiet else stderr)  # validated before any run starts
    rows = sweep(spec, out, workers=args.workers, scheduler=args.scheduler, intent=intent, yes=args.yes,
                 progress=not args.json and not args.quiet, log=None if args.quiet else stderr, figures=args.figures)
    summ = summarize(rows)
    if args.json:
        from flexarm_mj.simulation.runs import design_dict

        data = {"study": spec.name, "out": str(out), "version": __version__, "design": design_dict(spec.design_spec()),
                "summary": summ, "reasons": sorted({r["reason"] for r in rows if r.get("reason")}),
                "errors": sorted({r["exception"] for r in rows if r.get("exception")})}
        print(json.dumps(clean(data), indent=1, allow_nan=False))
    else:
        for r in summ:
            print(f"{r['plant']:8s} {r['controller']:10s} runs {r['runs']:4d}  stable {r['stable']:4d}  "
                  f"diverged {r['diverged']:4d}  errors {r['errors']:3d}  median {mm(r['median_rms_tip_error_m'])}  "
                  f"p95 {mm(r['p95_rms_tip_error_m'])}")
        print(f"wrote {out}/results.sqlite (the store), runs.csv, summary.csv, summary.json"
              + (" and plots" if args.figures else f"; figures: flexarm report {out}"))


def add_parser(sub) -> None:
    """Add the ``sweep`` subcommand to ``sub``."""
    sp = sub.add_parser("sweep", help="a model-mismatch study on Dask (resumable)")
    sp.add_argument("spec", help="study spec (TOML), e.g. scripts/studies/payload_stiffness.toml")
    sp.add_argument("--out", required=True, help="results folder")
    sp.add_argument("--workers", type=number("--workers", 1, 256, integer=True), default=2,
                    help="local worker processes (1: serial, no Dask)")
    sp.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    add_intent(sp)
    sp.add_argument("--yes", action="store_true",
                    help="launch a study of more than 2000 runs (its run count and time estimate are printed first)")
    sp.add_argument("--no-figures", dest="figures", action="store_false",
                    help="write the store and the tables only; `flexarm report OUT` draws the figures later")
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=run)
