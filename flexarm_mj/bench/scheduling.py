"""Benchmark: the exact online law against the runtime gain table that every run uses
(DiscreteSchedule: Φ, Γ, C_K of the discretised controller over the scheduling domain), and
how much of the law is LAPACK's own time: its three real Schur forms (dgees) by the law's
compiled core (flexarm_mj.scheduling._kernel) and through SciPy's Python wrapper, on the
same 12 × 12 matrices."""


import numpy as np
import scipy.linalg as sla

from flexarm_mj.bench._common import report, timeit, update_readme
from flexarm_mj.controllers import controller_bank
from flexarm_mj.design import DesignSpec


def main():
    from flexarm_mj.scheduling._kernel import _schur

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
    # The law's three Schur forms at mid-domain: the frozen plant A(θ2) and the interpolated
    # closed loops Ā_F, Ā_L (laws.PaperScheduler.transforms).
    mid = float(grid[len(grid) // 2])
    _, _, AFb, _, ALb, _ = sch.interpolants(mid)
    schur_inputs = (np.asarray(fam(mid)[0]), AFb, ALb)
    dgees = sla.lapack.get_lapack_funcs("gees", dtype=np.float64)

    def through_scipy(M):
        return dgees(lambda x, y: None, M, compute_v=1, sort_t=0)

    for M in schur_inputs:
        T, Z, _ = _schur(M)
        assert np.array_equal(T, through_scipy(M)[0])  # the same LAPACK routine on the same data
    t_schur = timeit(lambda: [through_scipy(M) for M in schur_inputs], number=200)
    t_schur_nb = timeit(lambda: [_schur(M) for M in schur_inputs], number=200)
    n_states = schur_inputs[0].shape[0]
    report(f"scheduling: exact law vs the runtime gain table ({ds.table} points)", [
        ("shaped frozen plant (A, B, C) at θ2", t_fam * 1e6, "µs"),
        ("online F, L (two Sylvester solves + plant)", t_on * 1e6, "µs"),
        ("exact (Φ, Γ, C_K): law + matrix exponential", t_exact * 1e6, "µs"),
        ("runtime table (Φ, Γ, C_K), linear interpolation", t_ds * 1e6, "µs"),
        ("table worst relative error between nodes, Φ", err["Phi"], ""),
        ("table worst relative error between nodes, Γ", err["Gamma"], ""),
        ("table worst relative error between nodes, C_K", err["C_K"], ""),
        (f"the law's three real Schur forms ({n_states} states), dgees through SciPy's wrapper", t_schur * 1e6, "µs"),
        ("the same in the law's compiled core (numba, cython_lapack)", t_schur_nb * 1e6, "µs"),
    ], [("exact / table", t_exact / t_ds), ("online F, L / 200 µs target", t_on / 200e-6),
        ("three compiled Schur forms / online F, L", t_schur_nb / t_on), ("dgees through SciPy / compiled", t_schur / t_schur_nb)],
           readme=False)
    update_readme("scheduling", "\n".join([
        "| what | measured | target |", "|---|---|---|",
        f"| online F(θ2), L(θ2), paper's law, exact | {t_on * 1e6:.0f} µs | < 200 µs"
        f"{'' if t_on < 200e-6 else ' (not met)'} |",
        f"| … of which its three real Schur forms ({n_states} × {n_states}, LAPACK dgees, compiled) | "
        f"{t_schur_nb * 1e6:.0f} µs ({100 * t_schur_nb / t_on:.0f} %) | |",
        f"| the same three through SciPy's Python wrapper ÷ compiled | "
        f"{t_schur * 1e6:.0f} µs ÷ {t_schur_nb * 1e6:.0f} µs = {t_schur / t_schur_nb:.2f} | |",
        f"| exact discretised controller (Φ, Γ, C_K): law + expm | {t_exact * 1e6:.0f} µs | |",
        f"| runtime gain table (Φ, Γ, C_K), {ds.table} points | {t_ds * 1e6:.1f} µs ({t_exact / t_ds:.0f}× faster) | < 20 µs |",
        f"| table vs exact, worst relative error between nodes (Φ / Γ / C_K) | "
        f"{err['Phi']:.1e} / {err['Gamma']:.1e} / {err['C_K']:.1e} | < 1e-3 (tested) |"]))


if __name__ == "__main__":
    main()
