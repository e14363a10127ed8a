"""Benchmark: the rate certificate (issue: the certificate in a minute), the default design.

    flexarm bench certify [--full] [--readme] [--json]
    flexarm bench certify [--full] [--readme]

Default: `certify_design` for the paper's law and naive interpolation (what `flexarm
certify` runs: the loop split into the shaped plant's and the estimation error's 12-state
blocks), each scheme's wall time against the 60 s target and its bound against the one
the 24-state SDP gave before the split (7.81 and 7.97 rad/s, the same default grid), and
one block's solve with Clarabel on every core against one thread (--full: the whole loop's
too).
--full adds the side-by-side at single rates: the phase-I value s*(ν) and the wall time of
one 24-state solve against the two 12-state solves at the same rate, below the bound
(7.5 rad/s) and above it (9 rad/s), for the paper's law; about five minutes, almost all in
the two 24-state solves.
"""

import functools
import sys
import time

from flexarm_mj.bench._common import update_readme

RECORDED = {"scheduled": 7.81, "naive": 7.97}  # rad/s: the 24-state SDP on the default grid


def split_certificates() -> dict:
    """certify_design's certificate per scheme (dicts of RateCertificate.to_dict())."""
    from flexarm_mj.analysis.certify import certify_design
    from flexarm_mj.design import DesignSpec

    return certify_design(DesignSpec(), schemes=tuple(RECORDED), grid_points=3, method="sdp", nu_max=10.0)["schemes"]


@functools.cache
def _paper_law_loop():
    """The default design's loop under the paper's law on the default grid: (A(θ) of the
    whole loop, its separated form, the plant block's size k, grid, α of rate_certificate),
    built once for both side-by-side measurements."""
    from flexarm_mj.analysis.certify import certify_grid, loop_family, separated_family
    from flexarm_mj.controllers.builtin import controller_bank
    from flexarm_mj.design import DesignSpec
    from flexarm_mj.robust.lpv import frozen_decay

    bank = controller_bank(DesignSpec())
    grid = certify_grid(bank.design, 3)
    sch = bank.scheduler("scheduled")
    whole = loop_family(bank.design, sch)
    a_sep, k = separated_family(bank.design, sch, grid)
    return whole, a_sep, k, grid, 0.2 * frozen_decay(whole, grid)  # rate_certificate's default decay margin


def side_by_side(rates=(7.5, 9.0)) -> list[tuple]:
    """(ν, problem, status, s*, wall s) for the whole 24-state loop and its two blocks."""
    import numpy as np

    from flexarm_mj.robust.lpv import RateLMI

    whole, a_sep, k, grid, alpha = _paper_law_loop()
    n = whole(grid[0]).shape[0]
    problems = [(f"whole loop ({n} states)", RateLMI(whole, grid, alpha))]
    for label, sl in ((f"plant block ({k})", slice(0, k)), (f"error block ({n - k})", slice(k, n))):
        problems.append((label, RateLMI(lambda th, sl=sl: a_sep(th)[sl, sl], grid, alpha)))
    rows = []
    for nu in rates:
        for label, prob in problems:
            t0 = time.perf_counter()
            status, s, _ = prob.margin(nu)
            rows.append((nu, label, status, s if s is not None else float(np.nan), time.perf_counter() - t0))
            print(f"  ν = {nu:g}: {label}: {status}, s* = {rows[-1][3]:.3g}, {rows[-1][4]:.1f} s", file=sys.stderr)
    return rows


def threads_side_by_side(nu: float = 7.5, whole: bool = False) -> list[tuple]:
    """(problem, states, threads, status, s*, wall s): the plant block's solve at ν (and, ``whole``,
    the whole 24-state loop's) with Clarabel on every core (max_threads 0) and on one
    thread, one after the other: what RateLMI.threads' default chooses from."""
    from flexarm_mj.robust.lpv import RateLMI

    loop, a_sep, k, grid, alpha = _paper_law_loop()
    problems = [("plant block", k, RateLMI(lambda th: a_sep(th)[:k, :k], grid, alpha))]
    if whole:
        problems.append(("whole loop", loop(grid[0]).shape[0], RateLMI(loop, grid, alpha)))
    rows = []
    for label, n, prob in problems:
        for threads in (0, 1):
            prob.threads = threads
            t0 = time.perf_counter()
            status, s, _ = prob.margin(nu)
            rows.append((f"{label} ({n} states)", n, threads, status, s, time.perf_counter() - t0))
            print(f"  {rows[-1][0]}, threads {threads}: {status}, {rows[-1][-1]:.1f} s", file=sys.stderr)
    return rows


def main():
    from flexarm_mj.robust.lpv import RateLMI

    certs = split_certificates()
    lines = ["| scheme | certified rate | 24-state SDP (before) | wall ÷ 60 s | SDP solves (blocks) | undecided |",
             "|---|---|---|---|---|---|"]
    for name, c in certs.items():
        lines.append(f"| {name} | {c['max_rate_rad_s']:.4g} rad/s | {RECORDED[name]:.3g} rad/s | "
                     f"{c['wall_s']:.1f} s ÷ 60 s = {c['wall_s'] / 60:.2f} | {c['solves']} "
                     f"({' + '.join(map(str, c['blocks']))} states) | {len(c['undecided_rad_s'])} |")
    out = {"certificates": certs}
    if "--full" in sys.argv:
        rows = side_by_side()
        out["side_by_side"] = [dict(zip(("rate_rad_s", "problem", "status", "s", "wall_s"), r)) for r in rows]
        lines += ["", "| rate | problem | solver status | s*(ν) | wall |", "|---|---|---|---|---|"]
        lines += [f"| {nu:g} rad/s | {label} | {status} | {s:.3g} | {w:.1f} s |" for nu, label, status, s, w in rows]
        for nu in sorted({r[0] for r in rows}):
            w = [r[4] for r in rows if r[0] == nu]
            lines.append(f"| {nu:g} rad/s | ratio: whole ÷ both blocks | | | {w[0] / sum(w[1:]):.3g} |")
    threads = threads_side_by_side(whole="--full" in sys.argv)
    out["threads"] = [dict(zip(("problem", "states", "threads", "status", "s", "wall_s"), r)) for r in threads]
    lines += ["", "| one solve at 7.5 rad/s | Clarabel on every core | on one thread | ratio | the package's default |",
              "|---|---|---|---|---|"]
    for (label, n, _, st0, s0, w0), (*_, st1, s1, w1) in zip(threads[::2], threads[1::2]):
        default = "one thread" if n <= RateLMI.SERIAL_STATES else "every core"
        lines.append(f"| {label} | {w0:.2f} s ({st0}, s* = {s0:.4g}) | {w1:.2f} s ({st1}, s* = {s1:.4g}) | "
                     f"{w0 / w1:.2f} | {default} |")
    if "--json" in sys.argv:
        import json

        print(json.dumps(out, indent=1, default=float))
        return
    print("\n".join(lines))
    update_readme("certify-bench", "\n".join(lines))


if __name__ == "__main__":
    main()
