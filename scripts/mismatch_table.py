"""The README's worst-case table and figure of the mismatch study, from its store.

    flexarm sweep scripts/studies/mismatch.toml --out results/mismatch --yes
    python scripts/mismatch_table.py results/mismatch [--readme]

Rewrites the folder's derived files from its store (worst.md, worst_vs_dimensions_*.png),
prints the worst case per scheme (for each value of the design dimension joint_scale when
the study has it), and with --readme writes them into the README's ``mismatch`` block and
copies the figures to docs/figures/.
"""

import shutil
import sys
from pathlib import Path

from flexarm_mj.bench._common import update_readme
from flexarm_mj.storage import load
from flexarm_mj.studies.results import regenerate, worst_cases, worst_markdown

ROOT = Path(__file__).resolve().parents[1]
BY = "joint_scale"


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    folder = Path(args[0] if args else "results/mismatch")
    regenerate(folder)
    owner, rows, _ = load(folder)
    dims = tuple(owner["spec"]["dimensions"])
    groups = sorted({r.get(BY) for r in rows}, key=lambda v: -v) if BY in dims else [None]
    tables = []
    for value in groups:
        sel = [r for r in rows if value is None or r.get(BY) == value]
        title = owner["spec"]["name"] + ("" if value is None else f", {BY} = {value:g}")
        tables.append(worst_markdown(worst_cases(sel, dims), f"{title} ({len(sel)} runs)"))
    text = "\n".join(tables)
    print(text)
    if "--readme" in sys.argv:
        figures = ROOT / "docs" / "figures"
        figures.mkdir(parents=True, exist_ok=True)
        for plant in ("mujoco", "model12"):
            shutil.copyfile(folder / f"worst_vs_dimensions_{plant}.png", figures / f"mismatch_worst_{plant}.png")
        update_readme("mismatch", text + "\n![worst case against each dimension, MuJoCo]"
                                         "(docs/figures/mismatch_worst_mujoco.png)\n")


if __name__ == "__main__":
    main()
