"""``flexarm modes``."""

from __future__ import annotations

import math
import sys

from flexarm_mj import __version__, constants
from flexarm_mj.apps.cli.options import (
    add_json,
    add_params,
    arm_params,
    emit,
    number,
    prov,
)

#: A model's frequency this far (relative) from MuJoCo's is flagged.
WARN_ABOVE = 0.01


def _against_mujoco(plants: dict, model: str) -> tuple[list, list[str]]:
    """(relative differences of ``model``'s frequencies from MuJoCo's, mode by mode; warning
    lines for those above WARN_ABOVE)."""
    if model not in plants or "mujoco" not in plants:
        return [], []
    pairs = list(zip(plants[model]["omega_rad_s"], plants["mujoco"]["omega_rad_s"]))
    diff = [m / j - 1.0 for m, j in pairs]
    warn = [f"warning: {model}'s mode {k + 1} is {100 * d:+.2f} % from MuJoCo's ({m:.3f} against {j:.3f} rad/s): "
            f"more modes per link, the static-correction basis, or more MuJoCo segments"
            for k, (d, (m, j)) in enumerate(zip(diff, pairs)) if abs(d) > WARN_ABOVE]
    return diff, warn


def run(args):
    from flexarm_mj.analysis.paper_audit import coupled_modes
    from flexarm_mj.model.beam import beam_frequencies

    p, _ = arm_params(args, n_modes=args.n_modes)
    th = math.radians(args.theta2)  # the arm at rest: no tip line, so no path to check it against
    beam = beam_frequencies(p.link1, max(3, args.n_modes)).tolist()
    rows = coupled_modes(p, th, args.n_modes, args.segments, analytic=args.plant in ("all", "model"),
                         mujoco=args.plant in ("all", "mujoco"), on_path=False)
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
    model = constants.model_name(args.n_modes)
    diff, warn = _against_mujoco(plants, model)
    if diff:
        data["model_vs_mujoco"] = {"model": model, "relative_difference": diff, "warn_above": WARN_ABOVE}
        lines.append(f"  {model} against mujoco, mode by mode: " + ", ".join(f"{100 * d:+.2f} %" for d in diff))
    for w in warn:
        print(w, file=sys.stderr)
    emit(args, data, "\n".join(lines))


def add_parser(sub) -> None:
    """Add the ``modes`` subcommand to ``sub``."""
    sp = sub.add_parser("modes", help="natural frequencies and damping ratios of every plant",
                        description="Clamped-free beam frequencies, and the coupled arm's modes at rest "
                                    "(natural frequency and damping ratio of each) on every plant.")
    sp.add_argument("--n-modes", type=int, choices=range(1, constants.MAX_MODES + 1), default=2, metavar=f"{{1..{constants.MAX_MODES}}}",
                    help="assumed modes per link")
    sp.add_argument("--theta2", type=number("--theta2", -180.0, 180.0), default=-65.0,
                    help="elbow angle of the arm at rest, deg, in [-180, 180]")
    sp.add_argument("--plant", choices=("all", "model", "mujoco"), default="all",
                    help="all: the 8-state model, the --n-modes model and MuJoCo; model: assumed modes; "
                         "mujoco: the hinge chains")
    sp.add_argument("--segments", type=int, choices=range(2, 101), default=constants.DEFAULT_SEGMENTS, metavar="{2..100}",
                    help="MuJoCo segments per link")
    add_params(sp)
    add_json(sp)
    sp.set_defaults(func=run)
