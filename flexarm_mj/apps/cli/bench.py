"""``flexarm bench``."""

from __future__ import annotations

import sys
from pathlib import Path

from flexarm_mj.apps.cli.options import (
    UsageError,
    add_json,
)


def _scripts_dir() -> Path | None:
    """scripts/ of the source checkout: beside the package (editable install) or in the
    current folder."""
    for cand in (Path(__file__).resolve().parents[2] / "scripts", Path.cwd() / "scripts"):
        if any(cand.glob("bench_*.py")):
            return cand
    return None


def run(args):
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


def add_parser(sub) -> None:
    """Add the ``bench`` subcommand to ``sub``."""
    sp = sub.add_parser("bench", help="run a benchmark script of the source checkout (numbers and ratios)")
    sp.add_argument("what", help="limits (every figure of the speed targets, as ratios) | tick | model | design | "
                                 "scheduling | mujoco | render | sweep | certify | cli | ... (scripts/bench_WHAT.py)")
    sp.add_argument("--readme", action="store_true", help="write the numbers into the README's block")
    sp.add_argument("--full", action="store_true", help="limits: also the full reproduce, the tests and BLAS pairs; "
                    "certify: also one 24-state solve against the split ones")
    add_json(sp)
    sp.set_defaults(func=run)
