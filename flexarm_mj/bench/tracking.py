"""Benchmark of robust tracking (not of speed): tip RMS on MuJoCo at the nominal arm and at
the corners of the payload × EI box, for the flexible feed-forward alone and the default
scheduled loop around it; with the payload (``+adapt(payload)``) or the payload and EI
(``+adapt``) identified before the run; with the inverse computed on the 2-mode
static-correction model ("2-mode s.c."), alone, in the loop and adapted; with 10 trials of
iterative learning, and with learning and adaptation. Each row is printed as it is
measured.

``flexarm bench tracking [--json] [--readme] [--trials N]``.
"""

from __future__ import annotations

import argparse
import itertools
import json
from dataclasses import replace

from flexarm_mj.bench._common import machine, update_readme
from flexarm_mj.processes import fork_pool

#: The cases: name -> arm overrides of the evaluation plant (EI as a factor of the seed's 1.4).
CASES = {"nominal": {}} | {
    f"payload {m:g} kg, EI x{e:g}": {"payload_mass": m, "link1.EI": 1.4 * e, "link2.EI": 1.4 * e}
    for m, e in itertools.product((0.05, 0.2), (0.8, 1.2))}

#: The schemes: label -> RunSpec changes (the learning ones get their trials from --trials).
_SC2 = {"feedforward_modes": 2, "feedforward_basis": "static-correction"}
SCHEMES = {"ff+flexible": {"controller": "ff"}, "scheduled+flexible": {},
           "+adapt(payload)": {"adapt": "payload"}, "+adapt": {"adapt": "payload+EI"},
           "ff, 2-mode s.c.": {"controller": "ff", **_SC2}, "2-mode s.c.": _SC2,
           "2-mode s.c.+adapt": {**_SC2, "adapt": "payload+EI"},
           "+ILC": {"ilc": True}, "+adapt+ILC": {"adapt": "payload+EI", "ilc": True}}


def _one(args) -> dict:
    from flexarm_mj.simulation.runs import RunSpec, simulate

    case, scheme, trials, plant = args
    changes = dict(SCHEMES[scheme])
    if changes.pop("ilc", False):
        changes["ilc_trials"] = trials
    spec = RunSpec(plant=plant, **({"controller": "scheduled", "feedforward": "flexible"} | changes))
    spec = replace(spec, plant_params=spec.design.params.with_overrides(CASES[case]))
    res = simulate(spec)
    m = res.metrics()
    row = {"plant": plant, "case": case, "scheme": scheme, "rms_mm": 1e3 * m["rms_tip_error_m"],
           "max_mm": 1e3 * m["max_tip_error_m"], "peak_torque_Nm": m["peak_torque_Nm"], "stable": m["stable"],
           "saturated_fraction": m["saturated_fraction"]}
    if "ilc" in res.meta:
        row.update(ilc_rms_mm=[1e3 * v for v in res.meta["ilc"]["rms_tip_error_m"]],
                   monotone=res.meta["ilc"]["monotone"], largest_rise_mm=1e3 * res.meta["ilc"]["largest_rise_m"])
    if "adapt" in res.meta:
        row["payload_estimate_kg"] = res.meta["adapt"]["identified"]["payload"]
        row["ei_factor_estimate"] = res.meta["adapt"]["identified"].get("EI")
    return row


def _line(r: dict) -> str:
    extra = ""
    if "payload_estimate_kg" in r:
        extra += f"  m̂ {r['payload_estimate_kg']:.4f} kg"
        if r.get("ei_factor_estimate") is not None:
            extra += f", EI x{r['ei_factor_estimate']:.3f}"
    if "ilc_rms_mm" in r:
        extra += f"  trials {' '.join(f'{v:.3g}' for v in r['ilc_rms_mm'])}  monotone {r['monotone']}"
    return (f"{r['plant']:7s} {r['case']:26s} {r['scheme']:20s} {r['rms_mm']:9.3f} {r['max_mm']:9.3f} "
            f"{r['peak_torque_Nm']:6.2f} {'stable' if r['stable'] else 'DIVERGED'}{extra}")


def _cell(r: dict) -> str:
    """A table cell: the tip RMS (mm), the payload estimate where there is one."""
    text = f"{r['rms_mm']:.3g}" + ("" if r["stable"] else " (diverged)")
    if "payload_estimate_kg" not in r:
        return text
    ei = r.get("ei_factor_estimate")
    return text + f" (m̂ {r['payload_estimate_kg']:.3g} kg" + ("" if ei is None else f", EI x{ei:.2f}") + ")"


def main() -> None:
    ap = argparse.ArgumentParser(prog="flexarm bench tracking", description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the rows as JSON at the end")
    ap.add_argument("--trials", type=int, default=10, help="learning trials of the ILC rows")
    ap.add_argument("--workers", type=int, default=2, help="processes")
    ap.add_argument("--readme", action="store_true", help="write the README's tracking block (source checkout)")
    args = ap.parse_args()
    jobs = [(c, s, args.trials, "mujoco") for c in CASES for s in SCHEMES]
    jobs += [("nominal", s, args.trials, "model12") for s in ("ff+flexible", "scheduled+flexible")]
    print(f"{'plant':7s} {'case':26s} {'scheme':20s} {'RMS mm':>9s} {'max mm':>9s} {'|u|max':>6s}", flush=True)
    rows = []
    pool = fork_pool(args.workers)
    try:
        for row in (pool.map(_one, jobs) if pool else map(_one, jobs)):
            rows.append(row)
            print(_line(row), flush=True)
    finally:
        if pool:
            pool.shutdown()
    worst = {s: max(r["rms_mm"] for r in rows if r["scheme"] == s and r["plant"] == "mujoco") for s in SCHEMES}
    print("worst MuJoCo tip RMS over the cases, mm: " + ", ".join(f"{s} {v:.3f}" for s, v in worst.items()))
    if args.json:
        print(json.dumps({"rows": rows, "worst_mm": worst}))
    update_readme("tracking", _markdown(rows, worst, args.trials))


def _markdown(rows: list, worst: dict, trials: int) -> str:
    """The README block: tip RMS (mm) per case and scheme, and the learning's trials."""

    head = "| plant | case | " + " | ".join(SCHEMES) + " |"
    lines = [f"*Tip RMS, mm, 4 s move, default design; ILC: {trials} trials (`flexarm bench tracking --readme`, "
             f"{machine()})*", "", head, "|" + "---|" * (len(SCHEMES) + 2)]
    for plant, case in dict.fromkeys((r["plant"], r["case"]) for r in rows):
        cells = {r["scheme"]: r for r in rows if (r["plant"], r["case"]) == (plant, case)}
        lines.append(f"| {plant} | {case} | " + " | ".join(
            _cell(cells[s]) if s in cells else "–" for s in SCHEMES) + " |")
    lines.append("| | **worst on MuJoCo** | " + " | ".join(f"**{worst[s]:.3g}**" for s in SCHEMES) + " |")
    learned = [r for r in rows if "ilc_rms_mm" in r]
    lines += ["", "Learning, tip RMS by trial (mm):", ""]
    lines += [f"- {r['case']}, {r['scheme']}: " + ", ".join(f"{v:.3g}" for v in r["ilc_rms_mm"])
              + ("" if r["monotone"] else f" (not monotone: largest rise {r['largest_rise_mm']:.2g} mm)") for r in learned]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
