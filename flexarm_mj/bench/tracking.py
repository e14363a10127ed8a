"""Benchmark of robust tracking (not of speed): tip RMS on MuJoCo at the nominal arm and at
the corners of the payload × EI box, and on model12 at the nominal arm, for the default
flexible feed-forward (the hinge chain's least-squares inverse, recomputed for the payload, EI
and hub inertias identified on the plant) alone and with the default scheduled loop; with 10
trials of iterative learning on top; the chain inverse not adapted; and the assumed-modes
inverses it replaced (the design model's, 1 mode per link: the default before; the 2-mode
static-correction model's, alone, in the loop, and adapted in that model). Each row is
printed as it is measured.

``flexarm bench tracking [--json] [--readme] [--trials N]``.
"""

from __future__ import annotations

import argparse
import itertools
import json
from dataclasses import replace

from flexarm_mj.bench._common import machine, update_readme
from flexarm_mj.model.params import seed_params
from flexarm_mj.processes import fork_pool

_EI = seed_params().link1.EI  # both links' EI in the seed, N m²
#: The cases: name -> arm overrides of the evaluation plant (EI as a factor of the seed's).
CASES = {"nominal": {}} | {
    f"payload {m:g} kg, EI x{e:g}": {"payload_mass": m, "link1.EI": _EI * e, "link2.EI": _EI * e}
    for m, e in itertools.product((0.05, 0.2), (0.8, 1.2))}

_AM = {"feedforward_chain": 0, "adapt": None}  # the assumed-modes inverse alone
_SC2 = {**_AM, "feedforward_modes": 2, "feedforward_basis": "static-correction"}
#: The schemes: label -> RunSpec changes from the default scheduled + flexible run ("ilc": the
#: learning trials from --trials; "joint_scale": the design's).
SCHEMES = {"ff+flexible (default)": {"controller": "ff"}, "scheduled+flexible (default)": {},
           "+ILC": {"ilc": True},
           "ff, chain, not adapted": {"controller": "ff", "adapt": None}, "chain, not adapted": {"adapt": None},
           "ff, 1-mode inverse (old default)": {"controller": "ff", **_AM}, "1-mode inverse (old default)": _AM,
           "ff, 2-mode s.c. inverse": {"controller": "ff", **_SC2}, "2-mode s.c. inverse": _SC2,
           "2-mode s.c., adapted in that model": {**_SC2, "adapt": "payload+EI+hubs"}}
#: The feed-forward alone on MuJoCo at the nominal arm by the inverse's model: the chain's
#: resolution, and the assumed-modes inverse by its number of static-correction shapes.
RESOLUTION = {f"ff, chain of {n} segments": {"controller": "ff", "adapt": None, "feedforward_chain": n} for n in (4, 6, 8)} | {
    f"ff, {n}-mode s.c. inverse": {"controller": "ff", **_SC2, "feedforward_modes": n} for n in (2, 3)}


def _one(args) -> dict:
    from flexarm_mj.design import DesignSpec
    from flexarm_mj.simulation.runs import RunSpec, simulate

    case, scheme, trials, plant = args
    changes = dict((SCHEMES | RESOLUTION)[scheme])
    if changes.pop("ilc", False):
        changes["ilc_trials"] = trials
    design = DesignSpec(joint_scale=changes.pop("joint_scale", 1.0))
    spec = RunSpec(plant=plant, design=design, **({"controller": "scheduled", "feedforward": "flexible"} | changes))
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
        row["identified"] = res.meta["adapt"]["identified"]
    return row


def _line(r: dict) -> str:
    extra = ""
    if "identified" in r:
        extra += "  identified " + _estimates(r)
    if "ilc_rms_mm" in r:
        extra += f"  trials {' '.join(f'{v:.3g}' for v in r['ilc_rms_mm'])}  monotone {r['monotone']}"
    return (f"{r['plant']:7s} {r['case']:26s} {r['scheme']:35s} {r['rms_mm']:9.3f} {r['max_mm']:9.3f} "
            f"{r['peak_torque_Nm']:6.2f} {'stable' if r['stable'] else 'DIVERGED'}{extra}")


def _markdown(rows: list, worst: dict, trials: int) -> str:
    """The README block: tip RMS (mm) per scheme (rows) and case (columns), the identified
    values, and the learning's trials."""
    cases = list(dict.fromkeys((r["plant"], r["case"]) for r in rows))
    by = {(r["scheme"], r["plant"], r["case"]): r for r in rows}
    lines = [f"*Tip RMS, mm, 4 s move, default design; ILC: {trials} trials (`flexarm bench tracking --readme`, "
             f"{machine()})*", "",
             "| scheme | " + " | ".join(f"{p}, {c}" for p, c in cases) + " | worst on MuJoCo |",
             "|---|" + "---|" * (len(cases) + 1)]
    for s in SCHEMES:
        cells = [_cell(by[(s, p, c)]) if (s, p, c) in by else "–" for p, c in cases]
        lines.append(f"| {s} | " + " | ".join(cells) + f" | **{worst[s]:.3g}** |")
    lines += ["", "The feed-forward alone on MuJoCo (10 segments per link) at the nominal arm, by its model: "
              + "; ".join(f"{s.removeprefix('ff, ')} {_cell(by[(s, 'mujoco', 'nominal')])}" for s in RESOLUTION
                          if (s, "mujoco", "nominal") in by) + " mm."]
    adapted = [r for r in rows if "identified" in r and r["scheme"] == "scheduled+flexible (default)"]
    lines += ["", "Identified by the probe (in the hinge chain): "
              + "; ".join(f"{r['plant']}, {r['case']}: {_estimates(r)}" for r in adapted)]
    lines += ["", "Learning, tip RMS by trial (mm):", ""]
    lines += [_trials(r) for r in rows if "ilc_rms_mm" in r]
    return "\n".join(lines)


def _trials(r: dict) -> str:
    """One learning run's trials as a list item."""
    rise = "" if r["monotone"] else f" (not monotone: largest rise {r['largest_rise_mm']:.2g} mm)"
    return f"- {r['plant']}, {r['case']}, {r['scheme']}: " + ", ".join(f"{v:.3g}" for v in r["ilc_rms_mm"]) + rise


def _estimates(r: dict) -> str:
    return ", ".join(f"{k} {v:.3g}" + (" kg" if k == "payload" else "") for k, v in r["identified"].items())


def _cell(r: dict) -> str:
    """A table cell: the tip RMS (mm), or that the run diverged."""
    return f"{r['rms_mm']:.3g}" + ("" if r["stable"] else " (diverged)")


def main() -> None:
    ap = argparse.ArgumentParser(prog="flexarm bench tracking", description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the rows as JSON at the end")
    ap.add_argument("--trials", type=int, default=10, help="learning trials of the ILC rows")
    ap.add_argument("--workers", type=int, default=2, help="processes")
    ap.add_argument("--readme", action="store_true", help="write the README's tracking block (source checkout)")
    args = ap.parse_args()
    jobs = [(c, s, args.trials, "mujoco") for c in CASES for s in SCHEMES]
    jobs += [("nominal", s, args.trials, "model12") for s in SCHEMES]
    jobs += [("nominal", s, args.trials, "mujoco") for s in RESOLUTION]
    print(f"{'plant':7s} {'case':26s} {'scheme':35s} {'RMS mm':>9s} {'max mm':>9s} {'|u|max':>6s}", flush=True)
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


if __name__ == "__main__":
    main()
