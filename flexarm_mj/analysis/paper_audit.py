"""What the paper's Secs. V and VII leave implicit, computed: how the output units set γ_min
and the margins, Eq. 24's ‖Δ_N‖∞ along the path and what Eq. 25 then selects, design points
marched with the gap and the ν-gap instead of Eq. 20's distance, the frequency content of
those distances, and the coupled-arm damping of every plant.

Each function returns plain data (lists of dicts of floats, JSON-ready); the README's tables
and figures are written from them by ``scripts/paper_audit.py``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from flexarm_mj.constants import model_name
from flexarm_mj.design import ArmDesign, DesignSpec
from flexarm_mj.errors import ParameterError
from flexarm_mj.robust.norms import DISTANCES, chordal_distance, coprime_distance_response, nu_gap

__all__ = ["output_scaling_rows", "delta_n_rows", "selection_rows", "distance_spectra", "coupled_modes",
           "damping_rows"]


def output_scaling_rows(base: DesignSpec, tip_scales=(0.01, 0.1, 1.0, 10.0, 100.0, 1000.0),
                        outputs=("both", "tip"), n_grid: int = 40) -> list[dict]:
    """γ_min along the path and the frozen NCF margins of the scheduled law and of naive
    interpolation, for each tip unit scale (W2 per metre) and output set.

    The designs use γ = base.factor·γ_min (an absolute γ such as the paper's 4.6 is not
    feasible at every scale). The margins are compared at the same θ2: the one where the
    paper's law's margin is smallest (``theta_worst_deg``; naive's smallest when the law
    cannot be built, ``law_error`` saying why). Returns one dict per (outputs, scale):
    tip_scale, outputs, gamma_min_min / gamma_min_max over the path, epsilon_max_min,
    margin_scheduled (None without a law) / margin_naive at theta_worst_deg, design_margin
    (min 1/γ at the design points).
    """
    from flexarm_mj.controllers.builtin import ControllerBank
    from flexarm_mj.scheduling.laws import SchedulingError, frozen_stability_report

    rows = []
    for out in outputs:
        for sc in tip_scales:
            d = ArmDesign(replace(base, outputs=out, tip_scale=float(sc), gamma=None))
            g = d.gamma_min_curve(d.theta2_grid(n_grid))
            bank = ControllerBank(d)
            grid = d.domain.grid(n_grid)
            row = {"outputs": out, "tip_scale": float(sc), "gamma_min_min": float(g.min()),
                   "gamma_min_max": float(g.max()), "epsilon_max_min": float(1 / g.max()),
                   "gamma_min_at_points": [d.synthesis(p).gamma_min for p in d.points],
                   "design_margin": min(1.0 / d.synthesis(p).gamma for p in d.points),
                   "theta_worst_deg": None, "margin_scheduled": None, "margin_naive": None, "law_error": None}
            naive = frozen_stability_report(bank.scheduler("naive"), grid)
            try:
                sched = frozen_stability_report(bank.scheduler("scheduled"), grid)
                i = int(np.argmin(sched.margin))
                row.update(margin_scheduled=float(sched.margin[i]))
            except SchedulingError as exc:  # the law's transforms do not exist at this scale
                row["law_error"] = str(exc)
                i = int(np.argmin(naive.margin))
            row.update(theta_worst_deg=math.degrees(grid[i]), margin_naive=float(naive.margin[i]))
            rows.append(row)
    return rows


def delta_n_rows(spec: DesignSpec, n_grid: int = 25) -> dict:
    """Eq. 24 along the path for one design: ‖Δ_N‖∞ between the shaped 8-state and 12-state
    plants at each θ2 (inf when Δ_N is unbounded), ε_max there, the ν-gap between the same
    two plants (Vinnicombe's test of the same question: a controller with margin b
    stabilizes the 12-state plant if the ν-gap is below b), and what Eq. 25 selects with
    ‖Δ_N‖∞ (the selection, or why it admits none)."""
    d = ArmDesign(spec)
    grid = d.theta2_grid(n_grid)
    dn = d.delta_n_curve(grid)
    eps = 1.0 / d.gamma_min_curve(grid)
    nu = np.array([nu_gap(d.shaped(float(t)), d.evaluation_design.shaped(float(t))) for t in grid])
    try:
        sel = d.select_points(grid, delta_n=dn)
        eq25 = {"points_deg": np.degrees(sel.points).tolist(), "error": None}
    except ParameterError as exc:
        eq25 = {"points_deg": None, "error": str(exc)}
    finite = dn[np.isfinite(dn)]
    return {"weight": spec.weight, "outputs": spec.outputs, "theta2_deg": np.degrees(grid).tolist(),
            "delta_n": [float(x) if math.isfinite(x) else None for x in dn],
            "unbounded": bool(np.any(~np.isfinite(dn))),
            "delta_n_min": float(finite.min()) if finite.size else None,
            "delta_n_max": float(finite.max()) if finite.size else None,
            "epsilon_max": eps.tolist(), "nugap_8_12": nu.tolist(), "eq25": eq25}


def selection_rows(spec: DesignSpec, n_grid: int = 60, metrics=DISTANCES) -> list[dict]:
    """Design points marched from the path's start with each distance (Eq. 20's, the gap,
    the ν-gap) against ε_max on an n_grid-point θ2 grid."""
    d = ArmDesign(spec)
    grid = d.theta2_grid(n_grid)
    rows = []
    for m in metrics:
        sel = d.select_points(grid, metric=m)
        rows.append({"metric": m, "weight": spec.weight, "outputs": spec.outputs, "grid": n_grid,
                     "points_deg": np.degrees(sel.points).tolist(), "epsilon_max": list(sel.epsilon_max)})
    return rows


def distance_spectra(spec: DesignSpec, ref_deg: float = -90.0, others_deg=(-65.0,),
                     w=None) -> dict:
    """Frequency content of the distance between the shaped plant at ``ref_deg`` and at each
    of ``others_deg``: the pointwise chordal distance κ(ω) (whose supremum is the ν-gap) and
    σ̄([N1 − N2, M1 − M2](jω)) (whose supremum is Eq. 20's distance)."""
    d = ArmDesign(spec)
    w = np.logspace(-2, 3, 500) if w is None else np.asarray(w, dtype=float)
    a = d.shaped(math.radians(ref_deg))
    out = {"omega_rad_s": w.tolist(), "ref_deg": ref_deg, "outputs": spec.outputs, "weight": spec.weight,
           "curves": {}}
    for th in others_deg:
        b = d.shaped(math.radians(th))
        k, c = chordal_distance(a, b, w), coprime_distance_response(a, b, w)
        out["curves"][f"{th:g}"] = {"chordal": k.tolist(), "eq20": c.tolist(),
                                    "chordal_low_frequency": float(k[0]), "chordal_peak": float(k.max()),
                                    "chordal_peak_rad_s": float(w[k.argmax()]), "eq20_peak": float(c.max()),
                                    "eq20_low_frequency": float(c[0])}
    return out


def coupled_modes(params, theta2: float, n_modes: int = 2, segments: int = 10, analytic: bool = True,
                  mujoco: bool = True, on_path: bool = True) -> list[dict]:
    """Coupled-arm modes at rest at θ2 (rad): one row (plant, damping model, ω_n rad/s, ζ)
    per analytic model (1 and ``n_modes`` modes per link, with ``params.damping_model``, and
    ``params.mode_basis`` where it has 2 or more) and for the MuJoCo chain (its first
    2·max(n_modes, 2) modes). ``on_path``: θ1 the default path's at that θ2; else θ1 = 0 and
    no path (the horizontal arm's modes do not depend on θ1)."""
    from flexarm_mj.model.arm import AssumedModesArm
    from flexarm_mj.model.trajectory import ReferenceMotion
    from flexarm_mj.plants.mjcf import build_model, rest_damped_modes

    th1, th2 = ReferenceMotion(params).configuration_at_theta2(theta2) if on_path else (0.0, theta2)
    rows = []
    if analytic:
        for n in sorted({1, n_modes}):
            w, z = AssumedModesArm(params.with_n_modes(n)).damped_modes(th2, th1)
            rows.append({"plant": model_name(n), "damping_model": params.damping_model,
                         "omega_rad_s": w.tolist(), "damping_ratio": z.tolist()})
    if mujoco:
        k = 2 * max(n_modes, 2)
        w, z = rest_damped_modes(build_model(params, segments), th1, th2)
        rows.append({"plant": "mujoco", "damping_model": "hinge (Kelvin-Voigt)", "omega_rad_s": w[:k].tolist(),
                     "damping_ratio": z[:k].tolist()})
    return rows


def damping_rows(theta2_deg: float = -65.0, n_modes: int = 2, segments: int = 10,
                 damping_ratio: float = 0.02) -> list[dict]:
    """:func:`coupled_modes` of the seed arm under each damping model of the analytic
    models, then the MuJoCo chain's."""
    from flexarm_mj.constants import DAMPING_MODELS
    from flexarm_mj.model.params import seed_params

    p, th = seed_params(damping_ratio=damping_ratio), math.radians(theta2_deg)
    rows = [r for dm in DAMPING_MODELS
            for r in coupled_modes(replace(p, damping_model=dm), th, n_modes, segments, mujoco=False)]
    return rows + coupled_modes(p, th, n_modes, segments, analytic=False)
