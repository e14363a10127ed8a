"""How far a `flexarm reproduce` folder's tip errors are from the recorded ones, by kind of run.

    flexarm reproduce --out results
    python scripts/compare_reproduce.py results [--recorded scripts/readme/reproduce.json]

Prints, for each group of runs, the largest relative difference of the RMS tip error and the
run it belongs to, and whether the folder's arithmetic (``provenance.arithmetic``: machine,
CPU, BLAS kernels, library versions) is the recording's. Under the same arithmetic every run
agrees to 1e-9 (tests/simulation/test_loop_controller.py); on another machine the runs that rounding
decides (README, "How much rounding decides") move, and this says by how much.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
GROUPS = (  # (label, predicate on design, plant, controller label); the first that matches
    ("flexible feed-forward alone, model8 (open loop)", lambda d, p, c: c == "ff+flexible" and p == "model8"),
    ("flexible feed-forward in closed loop, model8", lambda d, p, c: c.endswith("+flexible") and p == "model8"),
    ("flexible feed-forward, model12 and MuJoCo", lambda d, p, c: c.endswith("+flexible")),
    ("paper design on MuJoCo", lambda d, p, c: d == "paper" and p == "mujoco"),
    ("paper design, analytic plants", lambda d, p, c: d == "paper"),
    ("robust design, rigid feed-forward", lambda d, p, c: True),
)


def compare(recorded: dict, now: dict) -> dict:
    """{"same_arithmetic": bool or None (the recording names none), "groups": {label: {"runs",
    "max_rel", "worst"}}} for two sets of README numbers (readme_numbers.extract's form)."""
    groups = {label: {"runs": 0, "max_rel": 0.0, "worst": None} for label, _ in GROUPS}
    for key, rec in recorded["runs"].items():
        new = now["runs"].get(key)
        if new is None or rec["rms_tip_error_m"] is None or new["rms_tip_error_m"] is None:
            continue  # a diverged run has no RMS; its stop time is compared by the tests
        rel = abs(new["rms_tip_error_m"] / rec["rms_tip_error_m"] - 1)
        label = next(lab for lab, match in GROUPS if match(*key.split("/")))
        g = groups[label]
        g["runs"] += 1
        if rel >= g["max_rel"]:
            g["max_rel"], g["worst"] = rel, key
    same = None if recorded.get("arithmetic") is None else recorded["arithmetic"] == now.get("arithmetic")
    return {"same_arithmetic": same,
            "recorded_arithmetic": recorded.get("arithmetic"), "arithmetic": now.get("arithmetic"), "groups": groups}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="a full `flexarm reproduce --out` folder")
    ap.add_argument("--recorded", type=Path, default=HERE / "readme" / "reproduce.json",
                    help="recorded numbers (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="print the comparison as JSON")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    from readme_numbers import extract

    res = compare(json.loads(a.recorded.read_text()), extract(a.folder))
    if a.json:
        print(json.dumps(res, indent=1))
        return 0
    same = {True: "yes", False: "no", None: "unknown (the recording names none)"}[res["same_arithmetic"]]
    print(f"same arithmetic as the recording: {same}")
    for label, g in res["groups"].items():
        print(f"  {label}: {g['runs']} runs, largest relative difference {g['max_rel']:.1e} ({g['worst']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
