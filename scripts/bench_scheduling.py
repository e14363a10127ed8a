"""Benchmark: the exact online law against the runtime gain table that every run uses
(DiscreteSchedule: Φ, Γ, C_K of the discretised controller over the scheduling domain)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _bench import report, timeit, update_readme  # noqa: E402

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
    update_readme("scheduling", "\n".join([
        "| what | measured | target |", "|---|---|---|",
        f"| online F(θ2), L(θ2), paper's law, exact | {t_on * 1e6:.0f} µs | < 200 µs |",
        f"| exact discretised controller (Φ, Γ, C_K): law + expm | {t_exact * 1e6:.0f} µs | |",
        f"| runtime gain table (Φ, Γ, C_K), {ds.table} points | {t_ds * 1e6:.1f} µs ({t_exact / t_ds:.0f}× faster) | < 20 µs |",
        f"| table vs exact, worst relative error between nodes (Φ / Γ / C_K) | "
        f"{err['Phi']:.1e} / {err['Gamma']:.1e} / {err['C_K']:.1e} | < 1e-3 (tested) |"]))


if __name__ == "__main__":
    main()
