"""The README's convergence table of the arm's coupled frequencies: assumed-modes arms by
shapes per link (clamped-free and static-correction) and MuJoCo hinge chains by segments, each
against a converged reference: the hinge chain of flexarm_mj.model.chain at 20 and 40
segments per link, Richardson-extrapolated (its error is second order in 1/N: w = w40 +
(w40 − w20)/3), for the seed arm and two arms with other mass distributions.

    python scripts/modes_table.py [--readme]

Prints the table; with --readme writes it into the README's ``modes-convergence`` block.
"""

import math

import numpy as np

from flexarm_mj.bench._common import update_readme
from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.chain import HingeChain
from flexarm_mj.model.params import seed_params
from flexarm_mj.plants.mjcf import build_model, rest_frequencies

THETA2 = math.radians(-65.0)
#: The arms: name -> overrides of the seed arm.
ARMS = {"seed arm": {},
        "heavy elbow (0.5 m links, 1 kg elbow, 0.1 kg m² elbow stator)": {
            "link1.length": 0.5, "link2.length": 0.5, "elbow_mass": 1.0, "elbow_inertia": 0.1},
        "heavy payload (1 kg, 0.01 kg m²)": {"payload_mass": 1.0, "payload_inertia": 0.01}}
MODES = 4  # coupled frequencies compared


def _mujoco(params, segments: int) -> np.ndarray:
    model = build_model(params, segments)
    qpos = np.zeros(model.nq)
    qpos[model.joint("theta2").qposadr[0]] = THETA2
    return rest_frequencies(model, qpos)[:MODES]


def _rows(params) -> list[tuple[str, np.ndarray]]:
    rows = []
    for n in (1, 2, 3, 4, 6, 8):
        for basis in ("clamped-free", "static-correction"):
            if basis == "static-correction" and n < 2:
                continue
            w = AssumedModesArm(params.with_(n_modes=n, mode_basis=basis)).natural_frequencies(THETA2)[:MODES]
            rows.append((f"{n} {basis} shape(s) per link", w))
    rows += [(f"MuJoCo, {s} segments per link", _mujoco(params, s)) for s in (10, 20, 40)]
    return rows


def main() -> None:
    lines = []
    for name, overrides in ARMS.items():
        params = seed_params().with_overrides(overrides)
        w20, w40 = (HingeChain(params, n).natural_frequencies((0.0, THETA2))[:MODES] for n in (20, 40))
        ref = w40 + (w40 - w20) / 3
        lines += [f"*{name}: coupled frequencies at θ2 = −65° against the converged hinge chain "
                  f"({', '.join(f'{w:.2f}' for w in ref)} rad/s), relative difference*", "",
                  "| model | " + " | ".join(f"mode {k + 1}" for k in range(MODES)) + " |",
                  "|---|" + "---|" * MODES]
        for label, w in _rows(params):
            cells = [f"{100 * (a / b - 1):+.2f} %" if k < w.size else "–" for k, (a, b) in
                     enumerate(zip(np.pad(w, (0, MODES - w.size), constant_values=np.nan), ref))]
            lines.append(f"| {label} | " + " | ".join(c if "nan" not in c else "–" for c in cells) + " |")
        lines.append("")
    text = "\n".join(lines).rstrip()
    print(text)
    update_readme("modes-convergence", text)


if __name__ == "__main__":
    main()
