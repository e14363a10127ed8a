"""``flexarm plant``."""

from __future__ import annotations

from flexarm_mj import __version__, constants
from flexarm_mj.apps.cli.options import (
    ZERO_TOL,
    add_json,
    add_params,
    arm_params,
    clean_roots,
    deg_in_range,
    emit,
    prov,
)


def run(args):
    import numpy as np

    from flexarm_mj.model.arm import AssumedModesArm
    from flexarm_mj.model.linearize import crossover_frequency, frozen_plant
    from flexarm_mj.model.trajectory import ReferenceMotion

    p, _ = arm_params(args, n_modes=args.n_modes)
    ref = ReferenceMotion(p)
    P = frozen_plant(AssumedModesArm(p), deg_in_range(args.theta2, ref), args.outputs, ref)
    poles = P.poles()
    zeros = clean_roots(P.zeros()) if P.noutputs == P.ninputs else np.array([])
    wc = crossover_frequency(P, input_index=0)
    cx = lambda z: [[float(v.real), float(v.imag)] for v in z]  # noqa: E731
    data = {"poles": cx(poles), "zeros": cx(zeros), "zero_tolerance": ZERO_TOL, "crossover_rad_s": wc,
            "outputs": args.outputs, "theta2_deg": args.theta2, "params": p.to_dict(), "version": __version__,
            "provenance": prov()}
    text = (f"P(θ2 = {args.theta2:g}°), outputs {args.outputs}, {P.nstates} states\n"
            f"poles: {np.array2string(poles, precision=3)}\nzeros: {np.array2string(zeros, precision=3)}\n"
            f"crossover u1 → outputs: {wc:.3f} rad/s")
    emit(args, data, text)


def add_parser(sub) -> None:
    """Add the ``plant`` subcommand to ``sub``."""
    sp = sub.add_parser("plant", help="poles, zeros and crossover of the frozen plant P(θ2)",
                        description="Poles, transmission zeros and crossover of P(θ2). Zeros whose imaginary "
                                    "part is below 1e-6·max(1, |z|) are printed as real (rounding of the "
                                    "zero computation).")
    sp.add_argument("--theta2", type=float, default=-65.0, help="elbow angle, deg (inside the path's range)")
    sp.add_argument("--outputs", choices=constants.OUTPUTS, default="tip",
                    help="outputs of P; default tip, as in the paper's Fig. 2a (u1 → tip), where the designs "
                         "default to both")
    sp.add_argument("--n-modes", type=int, choices=range(1, constants.MAX_MODES + 1), default=1, metavar=f"{{1..{constants.MAX_MODES}}}",
                    help="assumed modes per link (1: the 8-state design model)")
    add_params(sp)
    add_json(sp)
    sp.set_defaults(func=run)
