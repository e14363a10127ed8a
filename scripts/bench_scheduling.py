"""Benchmark: the exact online law against the runtime gain table that every run uses
(DiscreteSchedule: Φ, Γ, C_K of the discretised controller over the scheduling domain)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _bench import report, timeit  # noqa: E402

from flexarm_mj.controllers import controller_bank  # noqa: E402
from flexarm_mj.design import DesignSpec  # noqa: E402


def main():
    bank = controller_bank(DesignSpec())
    sch = bank.scheduler("scheduled")
    grid = bank.design.domain.grid(97)
    fam = bank.design.shaped_matrices
    t_fam = timeit(lambda: [fam(float(t)) for t in grid]) / grid.size
    t_on = timeit(lambda: [sch.gains(float(t)) for t in grid]) / grid.size
    ds = bank.schedule("scheduled")  # the table the runs read every tick
    exact = ds.exact
    t_exact = timeit(lambda: [exact(float(t)) for t in grid]) / grid.size
    t_ds = timeit(lambda: [ds(float(t)) for t in grid], number=10) / grid.size
    err = ds.table_error()
    report(f"scheduling: exact law vs the runtime gain table ({ds.table} points)", [
        ("shaped frozen plant (A, B, C) at θ2", t_fam * 1e6, "µs"),
        ("online F, L (two Sylvester solves + plant)", t_on * 1e6, "µs"),
        ("exact (Φ, Γ, C_K): law + matrix exponential", t_exact * 1e6, "µs"),
        ("runtime table (Φ, Γ, C_K), linear interpolation", t_ds * 1e6, "µs"),
        ("table worst relative error between nodes, Φ", err["Phi"], ""),
        ("table worst relative error between nodes, Γ", err["Gamma"], ""),
        ("table worst relative error between nodes, C_K", err["C_K"], ""),
    ], [("exact / table", t_exact / t_ds), ("online F, L / 200 µs target", t_on / 200e-6)])


if __name__ == "__main__":
    main()
