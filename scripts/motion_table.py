"""Markdown table of a motion study (flexarm sweep scripts/studies/motion.toml --out DIR):
tip RMS error (cm) or the divergence time, per plant, controller and move duration, read
from the study's results store; ``--readme`` writes it into the README's ``motion`` block.

    python scripts/motion_table.py results/motion [--readme]
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _bench import update_readme  # noqa: E402

from flexarm_mj.registry import plant_names  # noqa: E402
from flexarm_mj.storage import load  # noqa: E402


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    d = Path(args[0] if args else "results/motion")
    _owner, rows, _meta = load(d)
    out = []
    print = out.append  # noqa: A001 - collect the lines, then print and write them
    durations = sorted({r["duration"] for r in rows})
    order = plant_names()
    plants = sorted({r["plant"] for r in rows}, key=lambda p: order.index(p) if p in order else len(order))
    ctrls = []
    for r in rows:
        if r["controller"] not in ctrls:
            ctrls.append(r["controller"])
    by = {(r["plant"], r["controller"], r["duration"]): r for r in rows}
    head = "| controller | " + " | ".join(f"{p} {t:g} s" for p in plants for t in durations) + " |"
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
                    cells.append(f"{100 * r['rms_tip_error_m']:.2f}")
                else:
                    at = r.get("diverged_at_s")
                    cells.append(f"div. {at:.2f}" if at is not None else "error")
        print(f"| {c} | " + " | ".join(cells) + " |")
    text = "\n".join(out)
    sys.stdout.write(text + "\n")
    update_readme("motion", text)


if __name__ == "__main__":
    main()
