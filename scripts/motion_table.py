"""Markdown table of a motion study (flexarm sweep scripts/studies/motion.toml --out DIR):
tip RMS error (cm) or the divergence time, per plant, controller and move duration.

    python scripts/motion_table.py results/motion
"""

import json
import sys
from pathlib import Path


def main():
    d = Path(sys.argv[1] if len(sys.argv) > 1 else "results/motion")
    rows = [json.loads(x) for x in (d / "runs.jsonl").read_text().splitlines() if x.strip()]
    durations = sorted({r["duration"] for r in rows})
    plants = sorted({r["plant"] for r in rows})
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
    # peak torque of the scheduled loop
    print()
    for p in plants:
        print(p, "scheduled peak torque (N m):",
              ", ".join(f"{t:g} s: {by[(p, 'scheduled', t)].get('peak_torque_Nm', float('nan')):.2f}"
                        for t in durations if (p, "scheduled", t) in by))


if __name__ == "__main__":
    main()
