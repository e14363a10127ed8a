"""``flexarm bench``: a benchmark of the package (:mod:`flexarm_mj.bench`), numbers and ratios."""

from __future__ import annotations

from flexarm_mj.apps.cli.options import UsageError, add_json


def run(args):
    from flexarm_mj import bench

    if args.what not in bench.BENCHMARKS:
        raise UsageError(f"no benchmark {args.what!r}; allowed: {', '.join(bench.BENCHMARKS)}")
    bench.run(args.what, [f"--{k}" for k in ("json", "readme", "full") if getattr(args, k, False)])


def add_parser(sub) -> None:
    """Add the ``bench`` subcommand to ``sub``."""
    from flexarm_mj.bench import BENCHMARKS

    sp = sub.add_parser("bench", help="a benchmark of the package: numbers and ratios measured side by side")
    sp.add_argument("what", help="limits (every figure of the speed targets, as ratios) | " + " | ".join(BENCHMARKS[1:]))
    sp.add_argument("--readme", action="store_true", help="write the numbers into the README's block (a source "
                                                          "checkout)")
    sp.add_argument("--full", action="store_true", help="limits: also the full reproduce, the tests and BLAS pairs; "
                    "certify: also one 24-state solve against the split ones")
    add_json(sp)
    sp.set_defaults(func=run)
