"""Benchmark: NCF synthesis and the Fig. 3 + Fig. 4 curves."""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _bench import report, timeit  # noqa: E402

from flexarm_mj.design import ArmDesign  # noqa: E402
from flexarm_mj.robust import ncf_synthesis  # noqa: E402


def main():
    d = ArmDesign()
    P, W1 = d.plant(d.points[1]), d.W1
    t_syn = timeit(lambda: ncf_synthesis(P, W1=W1, gamma=4.6), number=20)
    grid = d.theta2_grid(200)
    t0 = time.perf_counter()
    d.gamma_min_curve(grid)
    t_g = time.perf_counter() - t0
    t0 = time.perf_counter()
    d.distance_curve(grid)
    t_d = time.perf_counter() - t0
    t0 = time.perf_counter()
    d.select_points(grid)
    t_s = time.perf_counter() - t0
    report("design (target: Fig. 3 + Fig. 4 under 5 s on one core)", [
        ("one NCF synthesis, 10-state shaped plant", t_syn * 1e3, "ms"),
        ("γ_min curve, 200 points (Fig. 3)", t_g, "s"),
        ("distance curve, 200 points (Fig. 4)", t_d, "s"),
        ("design-point selection, 200 points", t_s, "s"),
    ], [("(Fig. 3 + Fig. 4) / 5 s target", (t_g + t_d) / 5.0)])


if __name__ == "__main__":
    main()
