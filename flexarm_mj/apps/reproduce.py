"""`flexarm reproduce`: the paper's Sec. VII end to end, into one results folder."""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from flexarm_mj import constants
from flexarm_mj.constants import PAPER_GAMMA
from flexarm_mj.controllers.builtin import ControllerBank, controller_bank
from flexarm_mj.design import ArmDesign, DesignSpec, paper_spec
from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.linearize import frozen_plant
from flexarm_mj.model.params import ArmParams
from flexarm_mj.output import plots
from flexarm_mj.registry import controller_names, feedback_names, plant_names
from flexarm_mj.robust import gamma_min, shape_plant
from flexarm_mj.scheduling import frozen_stability_report
from flexarm_mj.simulation.runs import RunSpec, simulate

__all__ = ["reproduce", "SUMMARY_FIELDS"]

SUMMARY_FIELDS = ("design", "plant", "controller", "stable", "diverged_at_s", "rms_tip_error_m", "max_tip_error_m",
                  "final_tip_error_m", "peak_torque_Nm", "saturated_fraction", "duration_s", "wall_s", "reason")


def _design_section(design: ArmDesign, robust: ArmDesign, out: Path, n_grid: int, log) -> dict:
    grid = design.theta2_grid(n_grid)
    deg = np.degrees(grid)
    t0 = time.perf_counter()
    gmin = design.gamma_min_curve(grid)
    dist = design.distance_curve(grid)
    t_curves = time.perf_counter() - t0
    sel = design.select_points(grid)
    # γ_min for the other output choices (what moves it: README).
    alt = {}
    sub_grid = grid[:: max(1, n_grid // 40)]  # the comparison curves on a coarser grid
    for outputs in ("tip", "joints", "both"):
        if outputs == design.spec.outputs:
            continue
        alt[f"γ_min, outputs = {outputs}"] = np.array(
            [gamma_min(shape_plant(frozen_plant(design.arm, float(t), outputs, design.ref), design.W1)) for t in sub_grid])
    alt["γ_min, robust loop shape (this project)"] = robust.gamma_min_curve(sub_grid)
    th_typ = design.points[1] if len(design.points) > 1 else design.points[0]
    P_tip = frozen_plant(design.arm, th_typ, "tip", design.ref)
    plots.fig_loop_gains(P_tip, shape_plant(P_tip, design.W1), out / "fig2_loop_gains.png",
                         theta2_deg=math.degrees(th_typ))
    plots.fig_gamma_min(deg, gmin, out / "fig3_gamma_min.png", gamma=PAPER_GAMMA,
                        extra={k: np.interp(deg, np.degrees(sub_grid), v) for k, v in alt.items()})
    plots.fig_distance(deg, dist, 1.0 / gmin[0], out / "fig4_distance.png",
                       points_deg=np.degrees(design.points))
    syn = design.designs()
    info = {
        "outputs": design.spec.outputs,
        "theta2_deg": deg.tolist(),
        "gamma_min": gmin.tolist(),
        "distance_from_first": dist.tolist(),
        "design_points_deg": np.degrees(sel.points).tolist(),
        "paper_points_deg": np.degrees(design.points).tolist(),
        "gamma_min_at_paper_points": [s.gamma_min for s in syn],
        "gamma_used": [s.gamma for s in syn],
        "gamma_min_other_outputs": {k: float(np.max(v)) for k, v in alt.items()},
        "curves_wall_s": t_curves,
    }
    log(f"design: γ_min {gmin.min():.3f}..{gmin.max():.3f} ({design.spec.outputs} outputs); "
        f"Eq. 20 selects {len(sel.points)} points; curves in {t_curves:.2f} s")
    (out / "design.json").write_text(json.dumps(info, indent=1))
    return info


def figure_schemes(points_deg) -> tuple[str, ...]:
    """What the tracking figures show: feed-forward, the paper's law, naive interpolation
    and the LTI controller at the middle design point (``lti-65`` for the paper's)."""
    mid = [n for n in controller_names(points_deg) if n.startswith("lti-")][len(points_deg) // 2]
    return ("ff", "scheduled", "naive", mid)


def _frozen_section(bank: ControllerBank, out: Path, n_grid: int, log, tag: str) -> dict:
    grid = bank.design.domain.grid(n_grid)
    reports = {}
    for name in feedback_names(bank.design.spec.points_deg):
        reports[name] = frozen_stability_report(bank.scheduler(name), grid)
    plots.fig_frozen(reports, out / f"frozen_certificates_{tag}.png", points_deg=np.degrees(bank.design.points))
    table = {n: {"stable_everywhere": r.stable, "max_abscissa": float(r.abscissa.max()),
                 "intervals": r.interval_minima(bank.design.points),
                 "max_cond_TF": None if r.cond_TF is None else float(r.cond_TF.max()),
                 "max_cond_TL": None if r.cond_TL is None else float(r.cond_TL.max())}
             for n, r in reports.items()}
    log(f"frozen ({tag}): " + ", ".join(f"{n} {'stable' if t['stable_everywhere'] else 'UNSTABLE'}"
                               f" (min margin {min(i['min_margin'] for i in t['intervals']):.3f})"
                               for n, t in table.items()))
    return table


def _runs_section(specs: dict, out: Path, plants, resume: bool, log, quick: bool = False, plant_params=None):
    """Every (design, plant, controller) run; each row is appended to runs.jsonl as it
    finishes, and --resume reuses the rows found there."""
    rows_path = out / "runs.jsonl"
    done = {}
    if resume and rows_path.exists():
        for line in rows_path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                done[(row["design"], row["plant"], row["controller"])] = row
    elif rows_path.exists():
        rows_path.unlink()
    results = {}
    rows = []
    # --quick runs the paper's design with the schemes its figures show only.
    shown = {tag: figure_schemes(sp.points_deg) for tag, sp in specs.items()}
    jobs = [(d, p, c) for d, sp in specs.items() for p in plants for c in controller_names(sp.points_deg)
            if not (quick and d == "paper" and c not in shown[d])]
    with open(rows_path, "a") as fh:
        for key in tqdm(jobs, desc="closed-loop runs", unit="run", leave=False):
            tag, plant, ctrl = key
            # Figures need the time histories: rerun what they show even when resuming.
            need_hist = ctrl in shown[tag]
            if key in done and not need_hist:
                rows.append(done[key])
                continue
            t0 = time.perf_counter()
            res = simulate(RunSpec(plant=plant, controller=ctrl, design=specs[tag], plant_params=plant_params))
            m = res.metrics()
            row = {"design": tag, "plant": plant, "controller": ctrl, **m, "wall_s": time.perf_counter() - t0,
                   "reason": res.reason}
            results[key] = res
            rows.append(row)
            if key not in done:
                fh.write(json.dumps(row) + "\n")
                fh.flush()
    figs = (("model8", "fig5_design_model"), ("model12", "fig6_evaluation_model"), ("mujoco", "fig7_mujoco"))
    for tag in specs:
        for plant, fig in figs:
            sel = {c: results[(tag, plant, c)] for c in shown[tag] if (tag, plant, c) in results}
            if sel:
                plots.fig_tracking(sel, out / f"{fig}_{tag}.png", title=f"{tag} design, plant {plant}")
    with open(out / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=SUMMARY_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in SUMMARY_FIELDS})
    (out / "summary.json").write_text(json.dumps(rows, indent=1))
    for r in rows:
        status = "stable" if r["stable"] else f"diverged at {r['diverged_at_s']:.3f} s"
        log(f"  {r['design']:6s} {r['plant']:8s} {r['controller']:10s} rms {r['rms_tip_error_m']:.4f} m, "
            f"max {r['max_tip_error_m']:.4f} m, peak {r['peak_torque_Nm']:.2f} N m, {status}")
    return rows, results


def _report(out: Path, specs: dict, design_info: dict, frozen: dict, rows: list, wall: float, quick: bool):
    by = {(r["design"], r["plant"], r["controller"]): r for r in rows}

    def cell(d, p, c):
        r = by.get((d, p, c))
        if r is None:
            return "–"
        return (f"{100 * r['rms_tip_error_m']:.2f} cm" if r["stable"]
                else f"diverged {r['diverged_at_s']:.2f} s")

    order_p = plant_names()
    order_c = controller_names(next(iter(specs.values())).points_deg)
    plants = sorted({r["plant"] for r in rows}, key=lambda p: order_p.index(p) if p in order_p else len(order_p))
    ctrls = sorted({r["controller"] for r in rows}, key=lambda c: order_c.index(c) if c in order_c else len(order_c))
    g = design_info["gamma_min_at_paper_points"]
    lines = ["# flexarm reproduce: the seed paper's Sec. VII, measured", "",
             f"Generated in {wall:.0f} s{' (--quick)' if quick else ''}. Every number below is computed by this run.",
             "Two designs: `paper` (W_s = (s+1e5)/(s+100) per input, γ = 4.6, Eq. 41) and `robust` (this",
             "project's loop shape, kept beside it). Both measure tip and joint angles.", "",
             "## Claims side by side (paper design)", "", "| paper says | measured here |", "|---|---|"]
    lines.append(f"| γ = 4.6 > γ_min at −90°, −65°, −36° (tip outputs) | γ_min = {', '.join(f'{x:.2f}' for x in g)} "
                 f"with `{design_info['outputs']}` outputs; "
                 + "; ".join(f"{k}: up to {v:.1f}" for k, v in design_info["gamma_min_other_outputs"].items()) + " |")
    pts = design_info["design_points_deg"]
    lines.append(f"| Eq. 20 with Fig. 4 gives three design points | Eq. 20 marching from −90° selects {len(pts)}: "
                 f"{', '.join(f'{x:.1f}°' for x in pts)} |")
    fs = frozen["paper"]["scheduled"]
    lines.append(f"| the scheduled law is stable at every frozen point | spectral abscissa ≤ {fs['max_abscissa']:.3f} 1/s "
                 f"on the grid: {'holds' if fs['stable_everywhere'] else 'FAILS'} |")
    mins = {n: min(i["min_margin"] for i in t["intervals"]) for n, t in frozen["paper"].items()}
    lines.append("| performance at intermediate points is left open | smallest frozen NCF margin between design "
                 "points: " + ", ".join(f"{n} {v:.3f}" for n, v in mins.items())
                 + f" (design: 1/γ = {1 / design_info['gamma_used'][0]:.3f}) |")
    lti = [c for c in ctrls if c.startswith("lti-")]
    for p in plants:
        unstable = [c for c in lti if ("paper", p, c) in by and not by[("paper", p, c)]["stable"]]
        lines.append(f"| each single LTI controller destabilizes the time-varying loop ({p}) | "
                     f"{len(unstable)} of {len(lti)} LTI controllers diverge |")
    lines.append(f"| the scheduled controller tracks the line (design model) | tip RMS {cell('paper', 'model8', 'scheduled')}"
                 f" vs feed-forward alone {cell('paper', 'model8', 'ff')} |")
    lines.append(f"| the second mode has no effect on stability (12-state model) | scheduled: "
                 f"{cell('paper', 'model12', 'scheduled')} |")
    for tag in specs:
        lines += ["", f"## Tip RMS error, {tag} design", "",
                  "| controller | " + " | ".join(plants) + " |", "|---|" + "---|" * len(plants)]
        for c in ctrls:
            lines.append(f"| {c} | " + " | ".join(cell(tag, p, c) for p in plants) + " |")
        mins = {n: min(i["min_margin"] for i in t["intervals"]) for n, t in frozen[tag].items()}
        lines += ["", "Smallest frozen NCF margin between design points: "
                  + ", ".join(f"{n} {v:.3f}" for n, v in mins.items()) + "."]
    spec = next(iter(specs.values()))
    lines += ["", "## Assumptions", "", "Arm parameters (seed link data + this project's choices, or --param / --params):", "",
              "```json", json.dumps(asdict(spec.params), indent=1), "```", ""]
    for tag, sp in specs.items():
        lines.append(f"- {tag}: outputs `{sp.outputs}`, weight `{sp.weight}`, points {list(sp.points_deg)} deg, "
                     f"γ = {sp.gamma if sp.gamma is not None else f'{sp.factor}·γ_min'}")
    lim = constants.TORQUE_LIMITS
    lines += [f"- move {spec.line.duration} s from {spec.line.start} to {spec.line.end}, Gaussian speed σ/T = "
              f"{spec.line.width:.3f}, then {constants.SETTLE_S:g} s of settling; control every "
              f"{constants.CONTROL_DT * 1e3:g} ms ({1 / constants.CONTROL_DT:g} Hz) with zero-order hold; MuJoCo physics "
              f"step {constants.SIM_DT:g} s; scheduled on the measured θ2 with a {constants.GAIN_TABLE_POINTS}-point gain "
              f"table; torque limits ±{lim[0]:g} / ±{lim[1]:g} N m on every plant; the paper's γ = {PAPER_GAMMA}.", ""]
    (out / "report.md").write_text("\n".join(lines))


def reproduce(out: str | Path = "results", quick: bool = False, resume: bool = False,
              video: bool = True, log=print, params: ArmParams | None = None,
              plant_params: ArmParams | None = None) -> dict:
    """Design, certify, run every controller on every plant for the paper's design and this
    project's robust design, and write figures, tables, a report and a video into ``out``.

    quick: coarser grids (CI, about a minute). params: the design model's arm (default
    seed_params()); plant_params: the evaluation plants' arm (default: params)."""
    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = {} if params is None else {"params": params}
    specs = {"paper": paper_spec(**base), "robust": DesignSpec(**base)}
    designs = {k: controller_bank(v).design for k, v in specs.items()}
    arm_info = AssumedModesArm(specs["paper"].params)
    log(f"arm: flexible frequencies at θ2 = −65°: "
        f"{np.round(arm_info.natural_frequencies(math.radians(-65)), 3).tolist()} rad/s")
    design_info = _design_section(designs["paper"], designs["robust"], out, 60 if quick else 200, log)
    frozen = {k: _frozen_section(controller_bank(sp), out, 60 if quick else 500, log, k) for k, sp in specs.items()}
    (out / "frozen.json").write_text(json.dumps(frozen, indent=1))
    rows, results = _runs_section(specs, out, plant_names(), resume, log, quick, plant_params)
    if video:
        try:
            from flexarm_mj.output.render import render_result

            res = results.get(("robust", "mujoco", "scheduled"))
            if res is not None:
                from PIL import Image

                from flexarm_mj.output.render import render_frames

                still = render_frames(res, params=specs["robust"].params, size=(640, 480), times=[3.0],
                                      caption="robust design, scheduled, MuJoCo")[0]
                Image.fromarray(still).save(out / "frame.png")
                render_result(res, out / "flexarm_mujoco.mp4", params=specs["robust"].params,
                              size=(320, 240) if quick else (640, 480), fps=15 if quick else 30, log=log,
                              labels=("robust design, scheduled, MuJoCo", ""))
        except Exception as exc:  # the video is a bonus; say why it is missing
            log(f"video skipped: {exc}")
    wall = time.perf_counter() - t0
    _report(out, specs, design_info, frozen, rows, wall, quick)
    log(f"wrote {out}/ in {wall:.0f} s")
    return {"design": design_info, "frozen": frozen, "runs": rows, "wall_s": wall}
