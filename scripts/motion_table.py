"""Markdown table of a motion study (flexarm sweep scripts/studies/motion.toml --out DIR):
tip RMS error (mm) or the divergence time, per plant, controller (with "+flexible" for the
flexible feed-forward, "+flexible+adapt" for it adapted to the plant) and move duration, read
from the study's results store; ``--readme`` writes it into the README's ``motion`` block.

    python scripts/motion_table.py results/motion [--readme]
    python scripts/motion_table.py results/ff_payload --dim payload_mass --block ff-payload [--readme]
    python scripts/motion_table.py results/speed --block speed [--readme]

``--dim NAME`` tabulates another swept dimension (columns: plant × its values) and
``--block KEY`` names the README block it writes.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from flexarm_mj.bench._common import update_readme  # noqa: E402
from flexarm_mj.registry import plant_names  # noqa: E402
from flexarm_mj.storage import load  # noqa: E402
from flexarm_mj.studies.results import curve  # noqa: E402


def _option(name: str, default: str) -> str:
    argv = sys.argv[1:]
    return argv[argv.index(name) + 1] if name in argv else default


def main():
    dim, block = _option("--dim", "duration"), _option("--block", "motion")
    args = [a for a in sys.argv[1:] if not a.startswith("--") and a not in (dim, block)]
    d = Path(args[0] if args else "results/motion")
    _owner, rows, _meta = load(d)
    out = []
    print = out.append  # noqa: A001 - collect the lines, then print and write them
    durations = sorted({r[dim] for r in rows}, key=lambda v: (isinstance(v, str), v))
    order = plant_names()
    plants = sorted({r["plant"] for r in rows}, key=lambda p: order.index(p) if p in order else len(order))
    schemes = list(dict.fromkeys(r["controller"] for r in rows))
    labels = {curve(r) for r in rows}
    ctrls = [lab for c in schemes for lab in (c, f"{c}+flexible", f"{c}+flexible+adapt") if lab in labels]
    by = {(r["plant"], curve(r), r[dim]): r for r in rows}
    col = (lambda p, t: f"{p} {t:g} s") if dim == "duration" else (
        lambda p, t: f"{p}, {dim} = {t:g}" if isinstance(t, (int, float)) else f"{p}, {t}")
    head = "| controller | " + " | ".join(col(p, t) for p in plants for t in durations) + " |"
    print(head)
    print("|---|" + "---|" * (len(plants) * len(durations)))
    for c in ctrls:
        cells = []
        for p in plants:
            for t in durations:
                r = by.get((p, c, t))
                if r is None:
                    cells.append("–")
                elif r.get("stable"):
                    mm = 1000 * r["rms_tip_error_m"]
                    cells.append(f"{mm:.2f}" if mm < 10 else f"{mm:.1f}")
                elif r.get("exception"):
                    cells.append("refused" if "actuator limit" in r["exception"] else "error")
                else:
                    at = r.get("diverged_at_s")
                    cells.append(f"div. {at:.3g}" if at is not None else "error")
        print(f"| {c} | " + " | ".join(cells) + " |")
    text = "\n".join(out)
    sys.stdout.write(text + "\n")
    update_readme(block, text)


if __name__ == "__main__":
    main()
