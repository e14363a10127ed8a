"""``flexarm simulate``."""

from __future__ import annotations

import json

from flexarm_mj import __version__
from flexarm_mj.apps.cli.options import (
    add_design,
    add_json,
    add_params,
    add_run,
    arm_params,
    clean,
    emit,
    outdir,
    prov,
    run_spec,
)


def run(args):
    import numpy as np

    from flexarm_mj.protocols import SENSOR_NAMES, SENSOR_UNITS

    params, plant_params = arm_params(args)  # refused before the numerical stack loads
    from flexarm_mj.simulation.runs import simulate

    spec = run_spec(args, args.controller, params, plant_params)
    out = outdir(args.out) if args.out else None
    res = simulate(spec)
    m = res.metrics()
    m.update({"plant": str(spec.plant), "controller": str(spec.controller), "reason": res.reason or None,
              "run": spec.to_dict(), "inverse": res.meta.get("inverse"), "version": __version__,
              "provenance": prov()})
    if out is not None:
        from flexarm_mj.storage import atomic_path

        with atomic_path(out / f"run_{spec.plant}_{spec.controller}.npz") as tmp, open(tmp, "wb") as fh:
            np.savez(fh, t=res.t, sensors=res.sensors, torque=res.torque, tip_ref=res.tip_ref,
                     theta_ref=res.theta_ref, sensor_names=np.array(SENSOR_NAMES), sensor_units=np.array(SENSOR_UNITS),
                     units=np.array(json.dumps({"t": "s", "torque": "N m", "tip_ref": "m", "theta_ref": "rad"})),
                     run=np.array(json.dumps(clean(m))))
    learned, adapt = res.meta.get("ilc"), res.meta.get("adapt")
    m.update({k: v for k, v in (("ilc", learned), ("adapt", adapt)) if v})
    status = "stable" if m["stable"] else f"DIVERGED at {m['diverged_at_s']:.3f} s ({res.reason})"
    text = (f"{spec.plant} / {spec.controller} ({spec.feedforward} feed-forward): tip RMS "
            f"{m['rms_tip_error_m'] * 1e3:.2f} mm, max {m['max_tip_error_m'] * 1e3:.2f} mm, final "
            f"{m['final_tip_error_m'] * 1e3:.2f} mm, peak torque {m['peak_torque_Nm']:.2f} N m, {status}")
    if adapt:
        text += "; identified " + ", ".join(f"{k} {v:.4g}" for k, v in adapt["identified"].items())
    if learned:
        text += "; learning (tip RMS by trial, mm): " + ", ".join(f"{1e3 * v:.3f}" for v in learned["rms_tip_error_m"])
    emit(args, m, text)


def add_parser(sub) -> None:
    """Add the ``simulate`` subcommand to ``sub``."""
    sp = sub.add_parser("simulate", help="one closed-loop run")
    add_run(sp, "model8", "the design model (fast, and the paper's Fig. 5)")
    sp.add_argument("--out", default=None, help="folder to save the time history (.npz) in")
    add_design(sp)
    add_params(sp, plant=True)
    add_json(sp)
    sp.set_defaults(func=run)
