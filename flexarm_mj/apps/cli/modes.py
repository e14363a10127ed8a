"""``flexarm modes``."""

from __future__ import annotations

from flexarm_mj import __version__, constants
from flexarm_mj.apps.cli.options import (
    add_json,
    add_params,
    arm_params,
    deg_in_range,
    emit,
    prov,
)


def run(args):
    from flexarm_mj.analysis.paper_audit import coupled_modes
    from flexarm_mj.model.beam import beam_frequencies
    from flexarm_mj.model.trajectory import ReferenceMotion

    p, _ = arm_params(args, n_modes=args.n_modes)
    th = deg_in_range(args.theta2, ReferenceMotion(p))
    beam = beam_frequencies(p.link1, max(3, args.n_modes)).tolist()
    rows = coupled_modes(p, th, args.n_modes, args.segments, analytic=args.plant in ("all", "model"),
                         mujoco=args.plant in ("all", "mujoco"))
    what = {constants.model_name(n): f"assumed-modes arm, {n} mode(s) per link"
            + (f" ({b})" if (b := p.with_n_modes(n).mode_basis) != "clamped-free" else "") + f", damping {p.damping_model}"
            for n in (1, args.n_modes)}
    what["mujoco"] = f"MuJoCo arm, {args.segments} segments per link, hinge damping (Kelvin-Voigt)"
    plants = {r["plant"]: r for r in rows}
    main_name = "mujoco" if args.plant == "mujoco" else constants.model_name(args.n_modes)
    data = {"beam_clamped_free_rad_s": beam, "arm_rad_s": plants[main_name]["omega_rad_s"],
            "plants": {n: {"description": what[n], "omega_rad_s": r["omega_rad_s"],
                           "damping_ratio": r["damping_ratio"]} for n, r in plants.items()},
            "theta2_deg": args.theta2, "plant": args.plant, "n_modes": args.n_modes, "params": p.to_dict(),
            "version": __version__, "provenance": prov()}
    lines = [f"clamped-free beam (link 1): {', '.join(f'{w:.3f}' for w in beam)} rad/s",
             f"coupled arm at rest at θ2 = {args.theta2:g}°, ζ = {p.damping_ratio:g} ({p.damping_model} damping "
             f"on the analytic models): ω_n rad/s (ζ)"]
    lines += [f"  {n:8s} " + ", ".join(f"{wi:.3f} ({zi:.4f})" for wi, zi in zip(r["omega_rad_s"], r["damping_ratio"]))
              + f"   [{what[n]}]" for n, r in plants.items()]
    emit(args, data, "\n".join(lines))


def add_parser(sub) -> None:
    """Add the ``modes`` subcommand to ``sub``."""
    sp = sub.add_parser("modes", help="natural frequencies and damping ratios of every plant",
                        description="Clamped-free beam frequencies, and the coupled arm's modes at rest "
                                    "(natural frequency and damping ratio of each) on every plant.")
    sp.add_argument("--n-modes", type=int, choices=range(1, 5), default=2, metavar="{1..4}",
                    help="assumed modes per link")
    sp.add_argument("--theta2", type=float, default=-65.0, help="elbow angle, deg (inside the path's range)")
    sp.add_argument("--plant", choices=("all", "model", "mujoco"), default="all",
                    help="all: the 8-state model, the --n-modes model and MuJoCo; model: assumed modes; "
                         "mujoco: the hinge chains")
    sp.add_argument("--segments", type=int, choices=range(2, 101), default=constants.DEFAULT_SEGMENTS, metavar="{2..100}",
                    help="MuJoCo segments per link")
    add_params(sp)
    add_json(sp)
    sp.set_defaults(func=run)
