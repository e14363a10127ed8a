"""The README's "paper's claims, made exact" numbers and figures, computed, never typed.

    python scripts/paper_audit.py [--readme] [--grid N]
    python scripts/paper_audit.py --claims DIR [--readme]    (DIR: flexarm claims ... --out DIR)

Computes (flexarm_mj.analysis.paper_audit) γ_min and the margins against the output units,
Eq. 24 along the path and what Eq. 25 selects with it, design points marched with Eq. 20's
distance, the gap and the ν-gap, the frequency content of those distances, and the
coupled-arm damping of every plant; keeps the numbers in scripts/readme/paper_audit.json,
draws scripts/readme/{output_scaling,distance_spectra,delta_n}.png and, with --readme,
rewrites the README blocks output-scaling, eq24, selection, distance-spectra and
damping-modes from the JSON (tests/project/test_readme.py renders them again and compares).
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from flexarm_mj.bench._common import update_readme  # noqa: E402

HERE = Path(__file__).resolve().parent
NUMBERS = HERE / "readme" / "paper_audit.json"
CLAIMS = HERE / "readme" / "unknown_arm.json"


def compute(n_selection: int = 60) -> dict:
    from flexarm_mj.analysis.paper_audit import (
        damping_rows,
        delta_n_rows,
        distance_spectra,
        output_scaling_rows,
        selection_rows,
    )
    from flexarm_mj.design import DesignSpec, paper_spec

    t0 = time.perf_counter()
    paper, robust = paper_spec(), DesignSpec()
    data = {
        "output_scaling": output_scaling_rows(paper_spec(gamma=None)),
        "delta_n": [delta_n_rows(paper), delta_n_rows(paper_spec(outputs="tip")), delta_n_rows(robust)],
        "selection": selection_rows(paper, n_selection) + selection_rows(robust, n_selection),
        "spectra": [distance_spectra(paper_spec(outputs=o), -90.0, (-87.6, -65.0, -36.39)) for o in ("both", "tip")],
        "damping": damping_rows(),
    }
    data["wall_s"] = time.perf_counter() - t0
    return data


def _g(x, d=3) -> str:
    return "–" if x is None else (f"{x:.{d}g}" if abs(x) < 10 ** d else f"{x:.0f}")


def render(n: dict) -> dict:
    """The README blocks from the numbers (a test renders them again)."""
    out = {}
    rows = ["| outputs | tip scale (1/m) | γ_min on the path | ε_max | margin: paper's law / naive (same θ2) | at θ2 |",
            "|---|---|---|---|---|---|"]
    for r in n["output_scaling"]:
        rows.append(f"| {r['outputs']} | {r['tip_scale']:g} | {r['gamma_min_min']:.3g}–{r['gamma_min_max']:.3g} | "
                    f"{r['epsilon_max_min']:.3g} | "
                    + ("law not built (T_F or T_L singular)" if r["margin_scheduled"] is None
                       else f"{r['margin_scheduled']:.3g}") + f" / {r['margin_naive']:.3g} | "
                    f"{r['theta_worst_deg']:.1f}° |")
    out["output-scaling"] = "\n".join(rows)
    rows = ["| design | ‖Δ_N‖∞ along the path (Eq. 24) | ε_max | ν-gap(8-state, 12-state) | Eq. 25 |",
            "|---|---|---|---|---|"]
    for r in n["delta_n"]:
        i65 = min(range(len(r["theta2_deg"])), key=lambda i: abs(r["theta2_deg"][i] + 65))
        dn = ("unbounded: Δ_N has a pole at ω = 0 (the integrating weight meets the plants' different static "
              "gains)" if r["unbounded"] else
              f"{_g(r['delta_n_min'])}–{_g(r['delta_n_max'])} ({_g(r['delta_n'][i65])} at {r['theta2_deg'][i65]:.1f}°)")
        eq25 = ("admits no design point: ‖Δ_N‖∞ ≥ ε_max at the first" if r["eq25"]["error"] else
                ", ".join(f"{p:.1f}" for p in r["eq25"]["points_deg"]) + "°")
        rows.append(f"| {r['weight']}, outputs {r['outputs']} | {dn} | {min(r['epsilon_max']):.3g}–"
                    f"{max(r['epsilon_max']):.3g} | {min(r['nugap_8_12']):.3g}–{max(r['nugap_8_12']):.3g} | {eq25} |")
    out["eq24"] = "\n".join(rows)
    names = {"ncf": "Eq. 20's ‖[ΔN, ΔM]‖∞", "gap": "gap metric", "nugap": "ν-gap"}
    rows = ["| design | distance | points selected (deg) | count |", "|---|---|---|---|"]
    for r in n["selection"]:
        rows.append(f"| {r['weight']} | {names[r['metric']]} | {', '.join(f'{p:.1f}' for p in r['points_deg'])} | "
                    f"{len(r['points_deg'])} |")
    out["selection"] = f"On a {n['selection'][0]['grid']}-point θ2 grid, marching from −90° against ε_max:\n\n" + "\n".join(rows)
    rows = ["| outputs | from −90° to | κ at 0.01 rad/s | κ peak (ν-gap if wno holds) | at ω "
            "| Eq. 20 pointwise at 0.01 rad/s | Eq. 20 distance |",
            "|---|---|---|---|---|---|---|"]
    for sp in n["spectra"]:
        for th, c in sp["curves"].items():
            rows.append(f"| {sp['outputs']} | {th}° | {c['chordal_low_frequency']:.3f} | {c['chordal_peak']:.3f} | "
                        f"{c['chordal_peak_rad_s']:.1f} rad/s | {c['eq20_low_frequency']:.3f} | {c['eq20_peak']:.3f} |")
    out["distance-spectra"] = "\n".join(rows)
    rows = ["| plant | damping | coupled modes at θ2 = −65°: ω_n rad/s (ζ) |", "|---|---|---|"]
    for r in n["damping"]:
        rows.append(f"| {r['plant']} | {r['damping_model']} | "
                    + ", ".join(f"{w:.2f} ({z:.4f})" for w, z in zip(r["omega_rad_s"], r["damping_ratio"])) + " |")
    out["damping-modes"] = "\n".join(rows)
    return out


def claims_numbers(folder) -> dict:
    """The unknown-arm study's summary from its results store (flexarm claims ... --out DIR)."""
    from flexarm_mj.storage import load
    from flexarm_mj.studies.claims import STATEMENTS, ClaimsSpec

    owner, rows, _ = load(folder)
    if owner.get("kind") != "claims":
        raise SystemExit(f"{folder} is not a claims study folder")
    spec = ClaimsSpec.from_dict(owner["spec"])
    ok = [r for r in rows if not r.get("exception")]
    best = sorted(ok, key=lambda r: (-r["n_hold"], r["gamma_min_max"]))[:5]
    keep = [d.name for d in spec.box] + ["candidate", "n_hold", "gamma_min_max", "eq20_points", "crossover_u1_rad_s",
                                         "crossover_shaped_rad_s"] + [f"holds_{k}" for k in STATEMENTS]
    return {"spec": owner["spec"], "candidates": len(rows), "errors": len(rows) - len(ok),
            "holds": {k: sum(bool(r[f"holds_{k}"]) for r in ok) for k in STATEMENTS},
            "all_hold": sum(r["n_hold"] == len(STATEMENTS) for r in ok),
            "max_hold": max((r["n_hold"] for r in ok), default=0),
            "gamma_min_max_lowest": min((r["gamma_min_max"] for r in ok), default=None),
            "pairs": {f"{a}+{b}": sum(bool(r[f"holds_{a}"] and r[f"holds_{b}"]) for r in ok)
                      for i, a in enumerate(STATEMENTS) for b in list(STATEMENTS)[i + 1:]},
            "best": [{k: r.get(k) for k in keep} for r in best],
            "gamma_holds": _span([r for r in ok if r["holds_gamma_below_4_6"]]),
            "crossover_holds": _span([r for r in ok if r["holds_crossover_u1"]])}


def _span(rows: list[dict]) -> dict | None:
    """Ranges of the tip scale, the u1 → tip crossover and γ_min over some candidates."""
    if not rows:
        return None
    cu = [c for r in rows for c in r["crossover_u1_rad_s"]]
    return {"n": len(rows), "tip_scale": [min(r["tip_scale"] for r in rows), max(r["tip_scale"] for r in rows)],
            "crossover_u1_rad_s": [min(cu), max(cu)],
            "gamma_min_max": [min(r["gamma_min_max"] for r in rows), max(r["gamma_min_max"] for r in rows)]}


def render_claims(c: dict) -> str:
    from flexarm_mj.studies.claims import STATEMENTS

    box = c["spec"]["box"]
    lines = [f"{c['candidates']} candidate arms (a Latin hypercube, seed {c['spec']['seed']}) in the box "
             + ", ".join(f"`{k}` ∈ [{v['low']:g}, {v['high']:g}]"
                         + (" (log)" if v["scale"] == "log" else "") for k, v in box.items())
             + f"; {c['errors']} errors.", "", "| statement | holds for |", "|---|---|"]
    lines += [f"| {what} | {c['holds'][k]} of {c['candidates'] - c['errors']} |" for k, what in STATEMENTS.items()]
    lines += ["", f"All five together: **{c['all_hold']}** candidates; at most {c['max_hold']} of 5 hold for any "
                  f"candidate; the lowest γ_min on the path (tip outputs, W_s) of any candidate is "
                  f"{c['gamma_min_max_lowest']:.3g}. Best candidates:", "",
              "| " + " | ".join(box) + " | holds | γ_min max | Eq. 20 points | crossover u1 / shaped (rad/s) |",
              "|" + "---|" * (len(box) + 4)]
    for r in c["best"]:
        holds = ", ".join(k for k in STATEMENTS if r[f"holds_{k}"]) or "none"
        cu = "/".join(f"{x:.3g}" for x in r["crossover_u1_rad_s"])
        cs = "/".join(f"{x:.3g}" for x in r["crossover_shaped_rad_s"])
        lines.append("| " + " | ".join(f"{r[k]:.3g}" for k in box) + f" | {holds} | {r['gamma_min_max']:.3g} | "
                     f"{r['eq20_points']} | {cu} / {cs} |")
    g, x = c["gamma_holds"], c["crossover_holds"]
    if g and x:
        lines += ["", f"The statements pull the output unit apart: γ_min < 4.6 holds only for tip scales "
                      f"{g['tip_scale'][0]:.3g}–{g['tip_scale'][1]:.3g} per metre (the tip counted in units of "
                      f"{1 / g['tip_scale'][1]:.0f}–{1 / g['tip_scale'][0]:.0f} m), where the u1 → tip crossover is "
                      f"{g['crossover_u1_rad_s'][0]:.2g}–{g['crossover_u1_rad_s'][1]:.2g} rad/s; the crossover near 1 rad/s "
                      f"holds for tip scales {x['tip_scale'][0]:.3g}–{x['tip_scale'][1]:.3g}, where γ_min is "
                      f"{x['gamma_min_max'][0]:.3g}–{x['gamma_min_max'][1]:.3g}."]
    return "\n".join(lines)


def figures(n: dict, folder: Path) -> None:
    from flexarm_mj.output.plots import fig_delta_n, fig_distance_spectra, fig_output_scaling

    fig_output_scaling(n["output_scaling"], folder / "output_scaling.png")
    fig_distance_spectra(n["spectra"], folder / "distance_spectra.png")
    fig_delta_n(n["delta_n"], folder / "delta_n.png")


def main():
    argv = sys.argv[1:]
    if "--claims" in argv:
        c = claims_numbers(argv[argv.index("--claims") + 1])
        CLAIMS.write_text(json.dumps(c, indent=1, allow_nan=False) + "\n")
        body = render_claims(c)
        print(body)
        update_readme("unknown-arm", body)
        return 0
    grid = int(argv[argv.index("--grid") + 1]) if "--grid" in argv else 60
    n = compute(grid)
    NUMBERS.write_text(json.dumps(n, indent=1, allow_nan=False, default=lambda x: None) + "\n")
    figures(n, HERE / "readme")
    blocks = render(n)
    for key, body in blocks.items():
        print(f"== {key}\n{body}\n")
        update_readme(key, body)
    print(f"computed in {n['wall_s']:.1f} s; wrote {NUMBERS.relative_to(HERE.parent)} and the figures")
    return 0 if all(math.isfinite(r["gamma_min_max"]) for r in n["output_scaling"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
