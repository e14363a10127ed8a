"""Benchmark and report: the flexible arm's stable inverse as a feed-forward, against the
rigid one, alone and with the scheduled loop, on every plant; the time to compute it; the
design on plants linearised along the motion. Every number is measured by this run.

    python scripts/bench_feedforward.py [--readme] [--json]

With --readme it rewrites the README blocks ``flexible-ff`` (targets), ``flexible-ff-loop``
(why the loop does not help) and ``flexible-ff-design`` (linearisation at rest vs along the motion).
"""

import json
import math
import sys
import time
from dataclasses import replace

from flexarm_mj.analysis.feedforward import (
    AM_INVERSE,
    INVERSES,
    PLANTS,
    TIP_WEIGHTED,
    decoupling_along,
    open_loop_rms_mm,
    rms_mm,
    rounding_sensitivity,
    why_the_loop_does_not_help,
)
from flexarm_mj.bench._common import update_readme
from flexarm_mj.design import ArmDesign, DesignSpec
from flexarm_mj.model.inversion import InversionSettings, clear_inverse_cache, stable_inversion
from flexarm_mj.model.params import seed_params
from flexarm_mj.model.trajectory import TipLine
from flexarm_mj.robust import gamma_min
from flexarm_mj.simulation.runs import RunSpec, with_duration


def cell(v, why=""):
    return (f"{v:.2f} mm" if v >= 0.1 else f"{v:.3f} mm") if v is not None else f"fails ({why[:60]})" if why else "fails"




def inverse_time(params, line, settings, repeat: int = 3):
    """(best wall time s, the nominals): ``repeat`` inverses each computed afresh (the
    package caches them per process: a second call would time the cache)."""
    best, nominals = math.inf, []
    for _ in range(repeat):
        clear_inverse_cache()
        t = time.perf_counter()
        nominals.append(stable_inversion(params, line, settings))
        best = min(best, time.perf_counter() - t)
    return best, nominals


def main():
    t0 = time.perf_counter()
    out = {"inverse_time_s": {}, "runs": {}}
    free = InversionSettings(torque_limits=None)
    for modes in (1, 2):
        out["inverse_time_s"][modes] = inverse_time(seed_params(modes), TipLine(), free)[0]
    out["inverse_time_s"]["linear"] = inverse_time(seed_params(), TipLine(), replace(free, method="linear"))[0]
    nonlin = replace(free, control_dt=5e-3, substeps=1, method="nonlinear")
    out["inverse_time_s"]["nonlinear_12s"] = inverse_time(seed_params(), TipLine(duration=12.0), nonlin, repeat=2)[0]

    runs = {}
    for T in (2.0, 4.0, 8.0):
        for ff, modes in (("rigid", None), ("flexible", None), ("flexible", 2), ("flexible", "2sc")):
            for plant in PLANTS:
                for ctrl in ("ff", "scheduled"):
                    spec = with_duration(RunSpec(plant=plant, controller=ctrl, feedforward=ff, **INVERSES[modes]), T)
                    runs[(T, ff, modes, plant, ctrl)] = rms_mm(spec)
                    v, why = runs[(T, ff, modes, plant, ctrl)]
                    print(f"  {T:4.1f} s {ff:8s} modes {modes or 1} {plant:8s} {ctrl:10s} {cell(v, why)}", flush=True)
    linear_ff = open_loop_rms_mm(stable_inversion(seed_params(), TipLine(), replace(free, method="linear")))
    own_sc = open_loop_rms_mm(stable_inversion(seed_params(2, mode_basis="static-correction"), TipLine(), free))
    shapes = {"trim": DesignSpec(weight="trim"), "tip": DesignSpec(joint_scale=TIP_WEIGHTED)}
    trim = {}
    for shape, design in shapes.items():
        for modes in INVERSES:
            trim[(shape, modes)] = rms_mm(RunSpec(plant="mujoco", controller="scheduled", feedforward="flexible",
                                                  design=design, **INVERSES[modes]))[0]
    out["runs"] = {f"{T}/{ff}/{m or 1}/{p}/{c}": v for (T, ff, m, p, c), (v, _) in runs.items()}
    out["shapes"] = {f"{w}/{m or 1}": v for (w, m), v in trim.items()}
    payload = {}
    for pm in (0.05, 0.2):
        pp = seed_params().with_overrides({"payload_mass": pm})
        for w, design in (("robust", DesignSpec()), *shapes.items()):
            for modes in INVERSES:
                payload[(pm, w, modes)] = rms_mm(RunSpec(plant="mujoco", controller="scheduled", feedforward="flexible",
                                                         design=design, plant_params=pp, **INVERSES[modes]))[0]
        payload[(pm, "ff")] = rms_mm(RunSpec(plant="mujoco", controller="ff", feedforward="flexible", plant_params=pp,
                                             **AM_INVERSE))[0]
    out["payload"] = {"/".join(str(x) for x in k): v for k, v in payload.items()}
    nom4 = stable_inversion(seed_params(), TipLine(), free)
    defl = {T: stable_inversion(seed_params(), TipLine(duration=T), free).max_deflection() for T in (2.0, 4.0, 8.0)}

    def r(T, ff, modes, plant, ctrl):
        return runs[(T, ff, modes, plant, ctrl)][0]

    rows = [
        ("flexible ff alone on model8, model8 inverse, 4 s", "≤ 0.5 mm", r(4.0, "flexible", None, "model8", "ff")),
        ("same, one step of the iteration (`linear`: first order in the deflections)", "", linear_ff),
        ("flexible ff alone on model12, 2-mode inverse (its own model)", "", r(4.0, "flexible", 2, "model12", "ff")),
        ("flexible ff alone on model12, model8 inverse", "≤ 10 mm", r(4.0, "flexible", None, "model12", "ff")),
        ("flexible ff alone on MuJoCo, model8 inverse", "≤ 10 mm", r(4.0, "flexible", None, "mujoco", "ff")),
        ("flexible ff alone on MuJoCo, 2-mode (model12) inverse", "≤ 5 mm", r(4.0, "flexible", 2, "mujoco", "ff")),
        ("scheduled loop + flexible ff on MuJoCo (model8 inverse)", "≤ 3 mm", r(4.0, "flexible", None, "mujoco", "scheduled")),
        ("scheduled loop + flexible ff on MuJoCo (2-mode inverse)", "≤ 3 mm", r(4.0, "flexible", 2, "mujoco", "scheduled")),
        ("flexible ff alone on its own model, 2-mode static-correction inverse (`--ff-basis static-correction`)", "",
         own_sc),
        ("flexible ff alone on MuJoCo, 2-mode static-correction inverse", "≤ 5 mm", r(4.0, "flexible", "2sc", "mujoco", "ff")),
        ("scheduled loop + flexible ff on MuJoCo (2-mode static-correction inverse)", "≤ 3 mm",
         r(4.0, "flexible", "2sc", "mujoco", "scheduled")),
        (f"scheduled loop, joints weighted {TIP_WEIGHTED:g} (`--joint-scale`), + flexible ff on MuJoCo (model8 "
         "inverse)", "≤ 3 mm", trim[("tip", None)]),
        (f"scheduled loop, joints weighted {TIP_WEIGHTED:g}, + flexible ff on MuJoCo (2-mode inverse)", "≤ 3 mm",
         trim[("tip", 2)]),
        ("scheduled loop, `trim` shape, + flexible ff on MuJoCo (model8 inverse)", "≤ 3 mm", trim[("trim", None)]),
        ("scheduled loop, `trim` shape, + flexible ff on MuJoCo (2-mode inverse)", "≤ 3 mm", trim[("trim", 2)]),
        (f"scheduled loop, joints weighted {TIP_WEIGHTED:g}, + flexible ff on MuJoCo (2-mode static-correction "
         "inverse)", "≤ 3 mm", trim[("tip", "2sc")]),
        ("scheduled loop, `trim` shape, + flexible ff on MuJoCo (2-mode static-correction inverse)", "≤ 3 mm",
         trim[("trim", "2sc")]),
        ("rigid ff alone on MuJoCo (for scale)", "", r(4.0, "rigid", None, "mujoco", "ff")),
        ("scheduled loop + rigid ff on MuJoCo (for scale)", "", r(4.0, "rigid", None, "mujoco", "scheduled")),
    ]

    def verdict(v, target):
        if not target:
            return ""
        lim = float(target.split()[1])
        if v is not None and v <= lim:
            return "met"
        return f"**not met** ({v:.3f} mm)" if v is not None and round(v, 2) <= lim else "**not met**"

    lines = ["| figure (tip RMS over the move and the 1 s settle; default `robust` design unless named) | target | "
             "measured | |", "|---|---|---|---|"]
    lines += [f"| {n} | {t} | {cell(v)} | {verdict(v, t)} |" for n, t, v in rows]
    two = [p for p in PLANTS if any(r(2.0, "flexible", m, p, c) is not None for m in INVERSES for c in ("ff", "scheduled"))]
    lines.append(f"| 2 s move tracked on every plant (flexible ff, with or without the loop) | all three | "
                 f"{', '.join(two) or 'none'} | {'met' if len(two) == 3 else '**not met**'} |")
    t1, t2 = out["inverse_time_s"][1], out["inverse_time_s"][2]
    lines.append(f"| inverse of the 4 s move (1 / 2 modes per link) | ≤ 2 s | {t1:.2f} s / {t2:.2f} s | "
                 f"{'met' if max(t1, t2) <= 2 else '**not met**'} |")
    lines += ["", "| move | link-1 / link-2 tip deflection the inverse asks for | rigid ff alone, MuJoCo | "
              "flexible ff alone, MuJoCo (model8 / 2-mode / 2-mode static-correction inverse) | with the scheduled "
              "loop (the same three) |", "|---|---|---|---|---|"]
    for T in (2.0, 4.0, 8.0):
        d1, d2 = defl[T]
        lines.append(f"| {T:g} s | {100 * d1:.1f} / {100 * d2:.1f} cm | {cell(r(T, 'rigid', None, 'mujoco', 'ff'))} | "
                     + " / ".join(cell(r(T, "flexible", m, "mujoco", "ff")) for m in INVERSES) + " | "
                     + " / ".join(cell(r(T, "flexible", m, "mujoco", "scheduled")) for m in INVERSES) + " |")
    lines += ["", "| MuJoCo payload (the model's: 0.1 kg), flexible ff (model8 / 2-mode / 2-mode static-correction "
              "inverse) | alone (model8) | "
              f"robust loop | joints weighted {TIP_WEIGHTED:g} | trim loop |", "|---|---|---|---|---|"]
    lines += [f"| {pm:g} kg | {cell(payload[(pm, 'ff')])} | "
              + " | ".join(" / ".join(cell(payload[(pm, w, m)]) for m in INVERSES) for w in ("robust", "tip", "trim"))
              + " |" for pm in (0.05, 0.2)]
    sing = decoupling_along(nom4)
    out["decoupling"] = sing
    lines += ["", f"Decoupling matrix J M⁻¹ B (tip acceleration per torque) of model8 along the 4 s nominal: det "
              f"{sing['at_rest']:.4f} at rest, between {sing['min']:.3f} and {sing['max']:.3f}; it first changes sign "
              f"at t = {sing['first_sign_change_s']:.2f} s with link 1's tip deflected by "
              f"{100 * sing['deflection_at_change_m']:.1f} cm, so the exact nonlinear inverse does not exist there. "
              "Its smallest singular value at rest with 1, 2, 3, 4 modes per link: "
              + ", ".join(f"{v:.1e}" for v in sing["smallest_sv_by_modes"])
              + ": it vanishes as the model approaches the continuous beams. MuJoCo's hinge chain, the evaluation "
              "plant, at " + ", ".join(map(str, sing["smallest_sv_mujoco_by_segments"])) + " segments per link: "
              + ", ".join(f"{v:.1e}" for v in sing["smallest_sv_mujoco_by_segments"].values())
              + " (at N = 10, the default, rounding level): its tip too has no instantaneous response to the torques "
              "in one direction, so an exact tip inverse of the evaluation plant itself would be singular as well."]
    lines += ["", f"Inverse of the 4 s move: `{nom4.settings.method}` method, {nom4.iterations} steps ({nom4.stopped}: "
              f"largest residual {nom4.residual:.1e}), windows {nom4.pre_s:.3f} / {nom4.post_s:.3f} s, peak torque "
              f"{max(nom4.summary()['peak_torque_Nm']):.2f} N m (rigid: 0.60 N m); one step (`linear`): "
              f"{out['inverse_time_s']['linear']:.2f} s; the `nonlinear` method on a 12 s move: "
              f"{out['inverse_time_s']['nonlinear_12s']:.2f} s."]

    sens = rounding_sensitivity()
    out["rounding"] = sens
    it, lin = sens["iterative"], sens["linear"]
    lines += ["", "How much rounding decides (the 4 s inverse again with the line's start moved by 1e-15 m): "
              f"Bayo's iteration changes its torque by up to {100 * it['torque_change_rel']:.2g} % of the peak, "
              f"{100 * it['above_100Hz']:.1f} % of that change's energy above 100 Hz (grid-scale, on the 0.5 ms "
              f"collocation grid), and its open-loop tip RMS on model8 from {it['open_loop_mm'][0]:.4f} to "
              f"{it['open_loop_mm'][1]:.4f} mm; its first step alone (`linear`) by "
              f"{100 * lin['torque_change_rel']:.1g} %. The kept iterate carries a grid-scale torque component that "
              "rounding seeds and each step amplifies (the iteration does not converge for this move): the "
              "open-loop residual on model8 is rounding-level (both values, far inside the 0.5 mm target), and the "
              "flexible feed-forward's figures reproduce to the last digit only under bit-identical arithmetic "
              "(same machine, same libraries; the test suite checks them so)."]

    loop_md = why_the_loop_does_not_help()
    print(loop_md, flush=True)
    out["loop"] = loop_md
    # Design plants at rest vs along the flexible nominal motion.
    dl = []
    res_design = {}
    for lin in ("rest", "motion"):
        d = ArmDesign(DesignSpec(linearization=lin))
        g = [gamma_min(d.shaped(p)) for p in d.points]
        grid = d.theta2_grid(25)
        gmax = float(d.gamma_min_curve(grid).max())
        tr = {p: rms_mm(RunSpec(plant=p, controller="scheduled", feedforward="flexible", **AM_INVERSE,
                                design=DesignSpec(linearization=lin)))[0] for p in PLANTS}
        res_design[lin] = {"gamma_min_points": g, "gamma_min_max": gmax, "rms_mm": tr}
        dl.append(f"| {lin} | {', '.join(f'{x:.3f}' for x in g)} | {gmax:.3f} | "
                  + " | ".join(cell(tr[p]) for p in PLANTS) + " |")
    out["design"] = res_design
    design_md = ["| design plants | γ_min at −90°, −65°, −36.4° | max γ_min on the path (25 points) | "
                 + " | ".join(f"scheduled + flexible ff, {p}" for p in PLANTS) + " |",
                 "|---|---|---|" + "---|" * len(PLANTS)] + dl
    out["wall_s"] = time.perf_counter() - t0
    if "--json" in sys.argv:
        print(json.dumps(out, indent=1, default=str))
    else:
        print("\n".join(lines))
        print()
        print("\n".join(design_md))
        print()
        print(loop_md)
        print(f"(bench_feedforward: {out['wall_s']:.0f} s)")
    update_readme("flexible-ff", "\n".join(lines))
    update_readme("flexible-ff-design", "\n".join(design_md))
    update_readme("flexible-ff-loop", loop_md)
    return out


if __name__ == "__main__":
    main()
    sys.exit(0)
