"""Benchmark: online F(θ2), L(θ2) vs the precomputed table (issue 5)."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _bench import report, timeit  # noqa: E402

from flexarm_mj.design import ArmDesign  # noqa: E402
from flexarm_mj.experiments import ControllerBank  # noqa: E402
from flexarm_mj.scheduling import GainTable  # noqa: E402


def main():
    bank = ControllerBank(ArmDesign())
    sch = bank.scheduler("scheduled")
    grid = np.linspace(*sch.theta_range, 97)
    fam = bank.design.shaped_matrices
    t_fam = timeit(lambda: [fam(float(t)) for t in grid]) / grid.size
    t_on = timeit(lambda: [sch.gains(float(t)) for t in grid]) / grid.size
    tab = GainTable(sch, 401)
    t_tab = timeit(lambda: [tab.gains(float(t)) for t in grid], number=10) / grid.size
    ds = bank.schedule("scheduled")
    t_ds = timeit(lambda: [ds(float(t)) for t in grid], number=10) / grid.size
    err = tab.max_error()
    report("scheduling (targets: online < 200 µs, table < 20 µs)", [
        ("shaped frozen plant (A, B, C) at θ2", t_fam * 1e6, "µs"),
        ("online F, L (two Sylvester solves + plant)", t_on * 1e6, "µs"),
        ("table F, L (401 points, linear)", t_tab * 1e6, "µs"),
        ("table of discretised controller (Φ, Γ, C_K)", t_ds * 1e6, "µs"),
        ("table worst relative error, F", err["F"], ""),
        ("table worst relative error, L", err["L"], ""),
    ], [("online / table", t_on / t_tab), ("online / 200 µs target", t_on / 200e-6)])


if __name__ == "__main__":
    main()
