"""Write the README's numbers from one `flexarm reproduce` run, never by hand.

    flexarm reproduce --out results
    python scripts/readme_numbers.py results [--certify results/certify]

Without --certify the certificate's numbers already in scripts/readme/reproduce.json are kept.

Reads the run's results store (summary, design curves, frozen certificates, wall time),
keeps the numbers the README quotes in scripts/readme/reproduce.json, rewrites the README's
generated blocks (``<!-- bench:KEY -->`` ... ``<!-- /bench:KEY -->``) from that file, and
copies the figures the README shows into scripts/readme/. tests/project/test_readme.py renders the
blocks from scripts/readme/reproduce.json again and fails when the README disagrees.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
NUMBERS = HERE / "readme" / "reproduce.json"
FIGURES = ("fig2_loop_gains.png", "fig3_gamma_min.png", "fig4_distance.png", "fig5_design_model_paper.png",
           "fig7_mujoco_robust.png", "frozen_certificates_paper.png", "error_torque_robust.png", "frame.png")
PLANTS = ("model8", "model12", "mujoco")
CERTIFY_KEYS = ("certify_profile", "certify_schemes", "certify_move_rates")  # written by --certify only


def extract(folder) -> dict:
    """The numbers the README quotes, from a reproduce folder's store."""
    from flexarm_mj.storage import load

    owner, rows, meta = load(folder)
    if owner.get("kind") != "reproduce" or owner["spec"].get("quick"):
        raise SystemExit(f"{folder} is not a full `flexarm reproduce` folder")
    keys = meta.get("run_keys") or [r["key"] for r in rows]
    by = {r["key"]: r for r in rows}
    from flexarm_mj.simulation.runs import run_label

    runs = {f"{r['design']}/{r['plant']}/{run_label(r['controller'], r.get('feedforward'))}": {k: r.get(k) for k in (
        "stable", "diverged_at_s", "rms_tip_error_m", "max_tip_error_m", "peak_torque_Nm", "reason", "settle_s",
        "rms_move_tip_error_m", "max_move_tip_error_m", "rms_settle_tip_error_m", "max_settle_tip_error_m")}
        for r in (by[k] for k in keys if k in by)}
    d, fz, curves = meta["design"], meta["frozen"], meta["frozen_curves"]
    same_theta = {}
    for tag in curves:
        c = curves[tag]
        th = c["scheduled"]["theta_deg"]
        i = min(range(len(th)), key=lambda j: c["scheduled"]["margin"][j])
        same_theta[tag] = {"theta_deg": th[i], **{n: c[n]["margin"][i] for n in c if c[n].get("margin")}}
    return {
        "wall_s": meta.get("wall_s"), "total_wall_s": meta.get("total_wall_s"),
        "gamma_min_at_points": d["gamma_min_at_paper_points"], "gamma_used": d["gamma_used"],
        "points_deg": d["paper_points_deg"], "eq20_points_deg": d["design_points_deg"],
        "eq20_grid": len(d["theta2_deg"]), "gamma_min_other_outputs": d["gamma_min_other_outputs"],
        "max_abscissa": {tag: {n: v["max_abscissa"] for n, v in fz[tag].items()} for tag in fz},
        "stable_everywhere": {tag: {n: v["stable_everywhere"] for n, v in fz[tag].items()} for tag in fz},
        "min_margin": {tag: {n: min(i["min_margin"] for i in v["intervals"]) for n, v in fz[tag].items()} for tag in fz},
        "margin_at_worst_theta": same_theta,
        "runs": runs,
        "arithmetic": (meta.get("provenance") or {}).get("arithmetic"),
    }


def _mm(x) -> str:
    v = 1000 * x
    return f"{v:.2f}" if v < 10 else f"{v:.1f}"


def _cell(run) -> str:
    if run is None:
        return "–"
    return _mm(run["rms_tip_error_m"]) if run["stable"] else f"div. {run['diverged_at_s']:.3g}"


def _headline(runs: dict) -> str:
    """The default combination (robust design, scheduled + flexible) beside its feed-forward
    alone and the rigid feed-forward's loop, per plant: reproduce's headline."""
    cols = ("scheduled+flexible", "ff+flexible", "scheduled")
    lines = ["| tip RMS, 4 s move + 1 s settle | " + " | ".join(PLANTS) + " |", "|---" * (len(PLANTS) + 1) + "|"]
    for lab, name in zip(cols, ("**scheduled + flexible (the default)**", "its feed-forward alone",
                                "scheduled + rigid (the paper's scheme)")):
        cells = [(r := runs.get(f"robust/{p}/{lab}")) and r["stable"] and _cell(r) + " mm" or _cell(r) for p in PLANTS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def render(n: dict) -> dict[str, str]:
    """The README blocks, from the numbers."""
    runs = n["runs"]
    ctrls = ("ff", "lti-90", "lti-65", "lti-36", "naive", "switching", "scheduled")
    names = {"ff": "ff (rigid feed-forward only)", "ff+flexible": "ff+flexible (flexible feed-forward only)",
             "scheduled": "scheduled (paper's law)"}
    head = "| controller | " + " | ".join(f"{t}: {p}" for t in ("paper", "robust") for p in PLANTS) + " |"
    table = [head, "|---" * 7 + "|"]
    for c in ctrls:
        for lab in (c, f"{c}+flexible"):
            if lab != c and not any(f"{t}/{p}/{lab}" in runs for t in ("paper", "robust") for p in PLANTS):
                continue
            name = names.get(lab, lab if lab != c else names.get(c, c))
            table.append(f"| {name} | " + " | ".join(_cell(runs.get(f"{t}/{p}/{lab}")) for t in ("paper", "robust")
                                                     for p in PLANTS) + " |")
    g = n["gamma_min_at_points"]
    pts = n["points_deg"]
    tip_only = n["gamma_min_other_outputs"].get("γ_min, outputs = tip")
    e20 = n["eq20_points_deg"]
    ab = n["max_abscissa"]
    ws = n["margin_at_worst_theta"]
    pw, rw = ws["paper"], ws["robust"]
    lti = [c for c in ctrls if c.startswith("lti-")]

    def diverged(tag, plant, cs):
        return [c for c in cs if runs.get(f"{tag}/{plant}/{c}") and not runs[f"{tag}/{plant}/{c}"]["stable"]]

    fb = [c for c in ctrls if c != "ff"]
    div12 = [runs[f"paper/{p}/{c}"]["diverged_at_s"] for p in ("model12", "mujoco") for c in fb
             if not runs[f"paper/{p}/{c}"]["stable"]]
    claims = [
        "| paper says | measured here (paper design unless noted) |", "|---|---|",
        f"| γ = 4.6 is above γ_min at the design points | γ_min = {', '.join(f'{x:.2f}' for x in g)} at "
        f"{', '.join(f'{p:.1f}°' for p in pts)} (tip + joints); with tip outputs only up to {tip_only:.1f}, so "
        f"γ = 4.6 is infeasible with the paper's outputs on this arm |",
        f"| Eq. 20 with Fig. 4 selects three design points | Eq. 20 marching from −90° selects {len(e20)} points on a "
        f"{n['eq20_grid']}-point grid ({', '.join(f'{x:.1f}' for x in e20)}°): the distance from the −90° plant passes "
        f"ε_max = {1 / g[0]:.3f} by {e20[1]:.1f}°, the second point (Fig. 4) |",
        f"| the scheduled law is stable at every frozen point | holds, for both designs: spectral abscissa ≤ "
        f"{ab['paper']['scheduled']:.2f} (paper) and ≤ {ab['robust']['scheduled']:.2f} 1/s (robust) on a 500-point "
        "grid. The Lyapunov inequality of the proof holds at every point, as it must by construction (Ā_F with "
        "P_F0): it certifies frozen stability through T_F⁻ᵀ P_F0 T_F⁻¹, which varies with θ2, and gives no bound "
        "on the rate of θ2 (see the rate certificate below) |",
        f"| (open) performance at intermediate points | paper design: the law keeps stability, but **its NCF "
        f"robustness margin collapses between design points**: at θ2 = {pw['theta_deg']:.2f}°, where it is smallest, "
        f"{pw['scheduled']:.4f} for the paper's law against {pw['naive']:.4f} for naive interpolation and "
        f"{pw['switching']:.4f} for switching at the same θ2 (design 1/γ = {1 / n['gamma_used'][0]:.3f}). Robust "
        f"design, at its worst θ2 = {rw['theta_deg']:.2f}°: {rw['scheduled']:.3f} for the law, {rw['naive']:.3f} "
        "naive |",
        f"| single LTI controllers destabilize the time-varying loop | paper design on the 8-state model: "
        f"{len(diverged('paper', 'model8', lti))} of {len(lti)} diverge (all are frozen-stable on the whole path: "
        f"{', '.join(c for c in lti if n['stable_everywhere']['paper'][c])}). Robust design: "
        + "; ".join(f"{p}: {len(diverged('robust', p, lti))} of {len(lti)} diverge" for p in PLANTS) + " |",
        f"| the scheduled controller tracks the line | paper design on the 8-state model: tip RMS "
        f"{_mm(runs['paper/model8/scheduled']['rms_tip_error_m'])} mm vs {_mm(runs['paper/model8/ff']['rms_tip_error_m'])}"
        f" mm for feed-forward alone. Robust design: {_mm(runs['robust/model8/scheduled']['rms_tip_error_m'])} mm |",
        f"| the second mode has no effect on stability | paper design: {len(div12)} of {2 * len(fb)} feedback runs on "
        f"the 12-state model and MuJoCo diverge, within {max(div12):.2f} s (torque limit cycle). Robust design: "
        + ("stable on all three plants" if all(runs[f"robust/{p}/scheduled"]["stable"] for p in PLANTS)
           else "unstable on " + ", ".join(p for p in PLANTS if not runs[f"robust/{p}/scheduled"]["stable"])) + " |",
    ]
    ff = {p: runs[f"paper/{p}/ff"] for p in PLANTS}
    settle = ff["model8"]["settle_s"]
    feedforward = ("On the flexible arm the same torque leaves the tip, during the 4 s move, "
                   + ", ".join(f"{_mm(ff[p]['max_move_tip_error_m'])} mm off at worst ({_mm(ff[p]['rms_move_tip_error_m'])}"
                               f" mm RMS) on {p}" for p in PLANTS)
                   + f"; over the {settle:g} s of settling after it, where the arm coasts with zero torque and "
                     "the error keeps growing with the settle's length, "
                   + ", ".join(f"{_mm(ff[p]['max_settle_tip_error_m'])} mm at worst ({_mm(ff[p]['rms_settle_tip_error_m'])}"
                               f" mm RMS)" for p in PLANTS)
                   + ". Every figure over t ≥ 0 names its settle length for that reason")
    flex = {p: runs.get(f"paper/{p}/ff+flexible") for p in PLANTS}
    if all(flex.values()):
        feedforward += (". The default flexible feed-forward (the hinge chain's least-squares inverse, recomputed "
                        "for the arm identified on each plant: \"Tracking under mismatch\") leaves "
                        + ", ".join(f"{_mm(flex[p]['rms_tip_error_m'])} mm RMS on {p}" for p in PLANTS)
                        + " over the move and the settle: it is built for the geometrically exact plant, and the "
                          "small-deflection models are not that plant (the assumed-modes stable inverse below is "
                          "exact on its own model)")
    feedforward += "."
    wall = n["total_wall_s"]
    took = f"{int(wall // 60)} min {wall % 60:.0f} s" if wall >= 60 else f"{wall:.0f} s"
    timing = (f"`flexarm reproduce` took {took} for this README's numbers "
              f"on this 2-core machine ({n['wall_s']:.0f} s of design, certificates and runs, the rest figures "
              "and the video).")
    split = [f"| run (settle {settle:g} s) | " + " | ".join(f"{t}: {p}" for t in ("paper", "robust") for p in PLANTS) + " |",
             "|---" * 7 + "|"]
    for lab in ("ff", "ff+flexible", "scheduled", "scheduled+flexible"):
        cells = []
        for t in ("paper", "robust"):
            for p in PLANTS:
                r = runs.get(f"{t}/{p}/{lab}")
                cells.append(_cell(r) if r is None or not r["stable"] else
                             f"{_mm(r['rms_move_tip_error_m'])} / {_mm(r['rms_settle_tip_error_m'])}")
        split.append(f"| {lab} | " + " | ".join(cells) + " |")
    blocks = {"claims": "\n".join(claims), "tip-rms": "\n".join(table), "feedforward": feedforward,
              "move-settle": "\n".join(split),
              "reproduce-time": timing, "headline": _headline(runs)}
    prof = n.get("certify_profile")
    if prof:
        s, nv, sw = prof["scheduled"], prof["naive"], prof["switching"]
        blocks["gain-rates"] = (
            f"paper's law ‖dF/dθ2‖ ≤ {s['max_dF_per_rad']:.3g} /rad, ‖dL/dθ2‖ ≤ {s['max_dL_per_rad']:.3g} /rad "
            f"(relative to ‖L‖: ≤ {s['max_rel_dL_per_rad']:.3g} per radian), 1-norm cond(T_F) ≤ {s['max_cond_TF']:.3g}, "
            f"cond(T_L) ≤ {s['max_cond_TL']:.3g}; naive interpolation {nv['max_dF_per_rad']:.3g} and "
            f"{nv['max_dL_per_rad']:.3g} /rad; switching jumps (finite differences of {sw['max_dF_per_rad']:.3g} and "
            f"{sw['max_dL_per_rad']:.3g} /rad across the switch), on a 271-point θ2 grid, default design.")
    cert = n.get("certify_schemes")
    if cert:
        label = {"scheduled": "the paper's law", "naive": "naive interpolation"}
        parts = []
        for name, c in cert.items():
            rate = "any rate (quadratic)" if c["quadratic"] else f"|dθ2/dt| ≤ {c['max_rate_rad_s']:.3g} rad/s"
            split = " + ".join(str(b) for b in c["blocks"])
            parts.append(f"{label.get(name, name)}: **{rate}** ({len(c['grid_deg'])} θ2 nodes, between-node check "
                         f"{c['dense_check']:.3g} < 0; "
                         f"{c['wall_s']:.0f} s, {c['solves']} SDP solves of {split} states"
                         + (f"; undecided at {', '.join(f'{r:.3g}' for r in c['undecided_rad_s'])} rad/s"
                            if c["undecided_rad_s"] else "") + ")")
        rates = n["certify_move_rates"]
        blocks["certify"] = ("; ".join(parts) + ". The moves' peak θ2 rates: "
                             + ", ".join(f"{v:.2f} rad/s ({k})" for k, v in rates.items()) + ".")
    return blocks


def update_readme(blocks: dict, readme: Path) -> str:
    text = readme.read_text()
    for key, body in blocks.items():
        start, end = f"<!-- bench:{key} -->", f"<!-- /bench:{key} -->"
        if start not in text:
            raise SystemExit(f"README.md has no {start} block")
        head, rest = text.split(start, 1)
        _, tail = rest.split(end, 1)
        text = f"{head}{start}\n{body.strip()}\n{end}{tail}"
    return text


def main():
    args = sys.argv[1:]
    certify = None
    if "--certify" in args:
        i = args.index("--certify")
        certify = Path(args[i + 1])
        del args[i:i + 2]
    src = Path(args[0] if args else "results")
    numbers = extract(src)
    if certify is not None:
        cj = json.loads((certify / "certify.json").read_text())
        numbers["certify_profile"] = cj["profile"]
        numbers["certify_schemes"] = {k: {f: v[f] for f in ("max_rate_rad_s", "quadratic", "dense_check", "wall_s",
                                                           "solves", "blocks", "undecided_rad_s", "grid_deg")}
                                      for k, v in cj["schemes"].items()}
        numbers["certify_move_rates"] = cj["move_rates_rad_s"]
    elif NUMBERS.exists():  # a reproduce run alone keeps the certificate's recorded numbers
        kept = json.loads(NUMBERS.read_text())
        numbers.update({k: kept[k] for k in CERTIFY_KEYS if k in kept})
    NUMBERS.write_text(json.dumps(numbers, indent=1, allow_nan=False) + "\n")
    readme = HERE.parent / "README.md"
    readme.write_text(update_readme(render(numbers), readme))
    for f in FIGURES:
        if (src / f).exists():
            shutil.copy(src / f, HERE / "readme" / f)
    print(f"wrote {NUMBERS}, README.md blocks and {len(FIGURES)} figures from {src}")
    assert all(math.isfinite(v) for v in numbers["gamma_min_at_points"])


if __name__ == "__main__":
    main()
