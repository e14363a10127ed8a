"""``flexarm claims``."""

from __future__ import annotations

import json

from flexarm_mj import __version__
from flexarm_mj.apps.cli.options import (
    add_intent,
    add_json,
    add_quiet,
    clean,
    intent_of,
    number,
    outdir,
    stderr,
)


def run(args):
    from flexarm_mj.studies.claims import STATEMENTS, claims_sweep, load_claims_spec

    intent = intent_of(args)
    spec = load_claims_spec(args.spec)  # validated before any work
    out = outdir(args.out)
    rows = claims_sweep(spec, out, quick=args.quick, workers=args.workers, intent=intent,
                        progress=not args.json and not args.quiet, log=None if args.quiet else stderr)
    ok = [r for r in rows if not r.get("exception")]
    counts = {k: sum(bool(r.get(f"holds_{k}")) for r in ok) for k in STATEMENTS}
    all_hold = [r["candidate"] for r in ok if r.get("n_hold") == len(STATEMENTS)]
    if args.json:
        print(json.dumps(clean({"study": spec.name, "out": str(out), "version": __version__, "candidates": len(rows),
                                 "errors": len(rows) - len(ok), "holds": counts, "all_hold": all_hold}),
                         indent=1, allow_nan=False))
    else:
        for k, what in STATEMENTS.items():
            print(f"{counts[k]:5d} of {len(ok)}  {what}")
        print(f"all statements together: {len(all_hold)} of {len(ok)} candidates; "
              f"wrote {out}/report.md, claims.csv and results.sqlite")


def add_parser(sub) -> None:
    """Add the ``claims`` subcommand to ``sub``."""
    sp = sub.add_parser("claims", help="the unknown-arm study: which arms make the paper's statements true (resumable)",
                        description="Evaluate the paper's checkable statements (Figs. 2a, 2b, 3, 4, 6) on candidate "
                                    "arms drawn from a box of the unknowns (hubs, motor, payload, damping, output "
                                    "units, duration); see flexarm_mj.studies.claims.")
    sp.add_argument("spec", help="claims spec (TOML), e.g. scripts/studies/unknown_arm.toml")
    sp.add_argument("--out", required=True, help="results folder")
    sp.add_argument("--quick", action="store_true", help="the spec's quick_samples candidates on coarse θ2 grids")
    sp.add_argument("--workers", type=number("--workers", 1, 256, integer=True), default=2,
                    help="local worker processes (1: serial, no Dask)")
    add_intent(sp)
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=run)
