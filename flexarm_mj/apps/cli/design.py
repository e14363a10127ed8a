"""``flexarm design``."""

from __future__ import annotations

import json
import math

from flexarm_mj import __version__
from flexarm_mj.apps.cli.options import (
    add_design,
    add_json,
    add_params,
    add_quiet,
    arm_params,
    clean,
    delta_n_value,
    design_spec,
    emit,
    number,
    outdir,
    prov,
)
from flexarm_mj.errors import ParameterError


def run(args):
    import numpy as np

    from flexarm_mj.controllers.builtin import arm_design

    params, _ = arm_params(args)
    out = outdir(args.out) if args.out else None
    d = arm_design(design_spec(args, params))
    grid = d.theta2_grid(args.grid)
    g = d.gamma_min_curve(grid)
    dist = d.distance_curve(grid)
    delta_n = d.delta_n_curve(grid) if args.delta_n == "eq24" else args.delta_n
    try:
        sel = d.select_points(grid, delta_n=delta_n, metric=args.distance)
        points, why = np.degrees(sel.points).tolist(), None
    except ParameterError as exc:  # Eq. 25 admits no design point: a result, not a usage error
        points, why = None, str(exc)
    syn = d.designs()
    data = {"theta2_deg": np.degrees(grid).tolist(), "gamma_min": g.tolist(),
            "distance_from_first": dist.tolist(), "design_points_deg": points, "selection_error": why,
            "distance": args.distance, "delta_n": (np.where(np.isfinite(delta_n), delta_n, None).tolist()
                                                  if args.delta_n == "eq24" else args.delta_n),
            "paper_points_deg": np.degrees(d.points).tolist(),
            "controllers": [{"theta2_deg": math.degrees(p), "gamma": s.gamma, "gamma_min": s.gamma_min,
                             "F": s.F.tolist(), "L": s.L.tolist()} for p, s in zip(d.points, syn)],
            "params": params.to_dict(), "version": __version__, "provenance": prov()}
    if out is not None:
        from flexarm_mj.storage import atomic_write_text

        atomic_write_text(out / "design.json", json.dumps(clean(data), indent=1, allow_nan=False))
    text = (f"γ_min over θ2 ∈ [{np.degrees(grid[0]):.1f}, {np.degrees(grid[-1]):.1f}]°: "
            f"{g.min():.3f} .. {g.max():.3f} (outputs {d.spec.outputs})\n"
            f"design points by Eq. {'25' if args.delta_n else '20'} ({args.distance} distance): "
            + (f"{', '.join(f'{x:.1f}' for x in points)} deg\n" if points is not None else f"none: {why}\n")
            + "\n".join(f"K at {math.degrees(p):.1f}°: γ = {s.gamma:.3f} (γ_min {s.gamma_min:.3f}), "
                        f"‖F‖ = {np.linalg.norm(s.F):.3g}, ‖L‖ = {np.linalg.norm(s.L):.3g}"
                        for p, s in zip(d.points, syn)))
    emit(args, data, text)


def add_parser(sub) -> None:
    """Add the ``design`` subcommand to ``sub``."""
    sp = sub.add_parser("design", help="γ_min and distance curves, design points, controllers")
    sp.add_argument("--grid", type=number("--grid", 2, 10_000, integer=True), default=200,
                    help="θ2 grid points, in [2, 10000]")
    sp.add_argument("--delta-n", type=delta_n_value, default=0.0,
                    help="unmodelled-dynamics bound ‖Δ_N‖∞ of Eq. 25: a number in [0, 1], or eq24 to compute "
                         "Eq. 24 against the 12-state model at every grid point")
    sp.add_argument("--distance", choices=("ncf", "gap", "nugap"), default="ncf",
                    help="distance the design points are marched with: Eq. 20's ‖[ΔN, ΔM]‖∞, the gap metric "
                         "or the ν-gap")
    sp.add_argument("--out", default=None, help="folder to save design.json in")
    add_design(sp)
    add_params(sp)
    add_quiet(sp)
    add_json(sp)
    sp.set_defaults(func=run)
