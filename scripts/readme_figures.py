"""Copy the study and certificate figures the README shows into scripts/readme/ (the
reproduce figures are copied by scripts/readme_numbers.py with the numbers).

    flexarm sweep scripts/studies/motion.toml --out results/motion
    flexarm sweep scripts/studies/payload_stiffness.toml --out results/payload_stiffness
    flexarm certify --method lyapunov --schemes scheduled,naive,switching,lti-65 --out results/certify
    python scripts/readme_figures.py results
"""

import shutil
import sys
from pathlib import Path

FIGURES = {
    "motion/error_vs_duration_mujoco.png": "motion_mujoco.png",
    "payload_stiffness/stability_map_mujoco.png": "payload_stiffness_map.png",
    "certify/gain_rates.png": "gain_rates.png",
}


def main():
    src = Path(sys.argv[1] if len(sys.argv) > 1 else "results")
    dst = Path(__file__).parent / "readme"
    dst.mkdir(exist_ok=True)
    for a, b in FIGURES.items():
        if (src / a).exists():
            shutil.copy(src / a, dst / b)
            print(f"{src / a} -> {dst / b}")
        else:
            print(f"missing {src / a}")


if __name__ == "__main__":
    main()
