"""Rate-bounded stability certificates of linear parameter-varying loops ẋ = A(θ) x.

Generic: the functions take any family θ -> A(θ) and know nothing of the arm.

The frozen loops ẋ = A(θ) x of a scheme are stable at every θ; the moving arm sweeps θ2
at a rate. With a parameter-dependent Lyapunov function V = xᵀ P(θ) x, P piecewise linear
on a θ grid (nodes P_i, slope D_i on segment i), V decreases along every trajectory with
|θ̇| ≤ ν if, on every segment and at both of its ends θ_e (A taken from inside the segment,
so a switching point between segments is handled) and at its middle,

    A(θ_e)ᵀ P(θ_e) + P(θ_e) A(θ_e) ± ν D_i ⪯ −2α P(θ_e),      I ⪯ P_i ⪯ t I  (t minimised),

with a small decay α > 0 (a fraction of the slowest frozen decay rate).

These LMIs are solved with cvxpy (Clarabel, else SCS) and ν is maximised by bisection (ν
is a cvxpy Parameter: the problem is compiled once per grid, not once per solve);
a constant P (D_i = 0) feasible for all θ proves quadratic stability (any rate, ν = ∞).
Since A(θ) is not affine in θ, every candidate is checked again on a grid 4 times finer
with the interpolated P (``dense_check``, its worst eigenvalue, must be < 0); the grid is
refined where that check fails. The certificate is therefore a gridded one (the standard
practice for LPV analysis), confirmed between nodes on the finer grid, not a proof for
every real θ.
States are balanced once by a fixed diagonal similarity, which changes no eigenvalue.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from flexarm_mj.progress import counter

__all__ = ["RateCertificate", "rate_certificate", "lyapunov_rate_certificate"]


@dataclass(frozen=True)
class RateCertificate:
    """Largest certified |dθ2/dt| for one scheme.

    Attributes:
        name: scheme.  max_rate_rad_s: certified ν (inf: quadratically stable; 0: not even
            the frozen LMIs were feasible on the grid).  quadratic: constant P works.
        grid_deg: the grid.  dense_check: worst max-eigenvalue of the LMI on the 4x finer
            grid at the certified rate (< 0 confirms between grid points).
        wall_s: time of the computation.  solver: the SDP solver used.
    """

    name: str
    max_rate_rad_s: float
    quadratic: bool
    grid_deg: tuple
    dense_check: float
    wall_s: float
    solver: str

    def to_dict(self) -> dict:
        return {"name": self.name, "max_rate_rad_s": self.max_rate_rad_s, "quadratic": self.quadratic,
                "grid_deg": list(self.grid_deg), "dense_check": self.dense_check, "wall_s": self.wall_s,
                "solver": self.solver}


def _balancing(a_of_theta, grid):
    """A fixed diagonal similarity (S, S⁻¹) balancing A at the range's middle, and n."""
    A_mid = a_of_theta(0.5 * (grid[0] + grid[-1]))
    _, (scale, _perm) = sla.matrix_balance(A_mid, permute=False, separate=True)
    return np.diag(scale), np.diag(1.0 / scale), A_mid.shape[0]


def _solver():
    import cvxpy as cp

    for name in ("CLARABEL", "SCS"):
        if name in cp.installed_solvers():
            return name
    raise RuntimeError("no SDP solver: install clarabel or scs (pip install clarabel)")


def rate_certificate(a_of_theta, grid, name: str = "", nu_max: float = 50.0, tol: float = 0.02,
                     decay: float = 0.2, max_nodes: int = 64, periodic: bool = False) -> RateCertificate:
    """Certify the largest θ-rate ν (rad/s) for the loop family ``a_of_theta(θ) -> A``.

    A rate counts as certified only if the grid LMIs are feasible *and* the a-posteriori
    check on the 4x finer grid passes; when the latter fails even at ν = 0 the grid is
    refined (midpoints inserted) up to ``max_nodes`` nodes.

    Args:
        a_of_theta: θ (rad) -> closed-loop A (n, n), Hurwitz at every θ.
        grid: increasing θ nodes (rad), including every point where A jumps.
        nu_max: upper end of the bisection (rad/s); tol: relative bisection tolerance.
        decay: the LMIs ask for V̇ ≤ −2α V with α = decay × the smallest frozen decay rate
            on the grid: a margin relative to P, so that the conditions still hold between
            nodes (the dense check) instead of only at them.
        periodic: θ is an angle and the grid one full period: P(θ_first) = P(θ_last), so the
            certificate holds for all time, not only while θ crosses the range once.

    Over a finite range (the arm's θ2 sweeps it once) V = xᵀP(θ)x decreases while θ stays
    in the range: |x| may still grow by up to √(λmax P / λmin P) on the way.
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    grid = np.asarray(grid, dtype=float)
    S, Si, n = _balancing(a_of_theta, grid)
    solver = _solver()

    alpha = decay * min(-np.max(np.linalg.eigvals(a_of_theta(t)).real) for t in grid)
    if not alpha > 0:
        return RateCertificate(name, 0.0, False, tuple(np.degrees(grid)), float("nan"), time.perf_counter() - t0,
                               "none: a frozen loop on the grid is not stable")

    def setup(grid):
        # Per segment: A at the left end, the middle and the right end, each from inside.
        delta = 1e-9 * max(1.0, float(np.ptp(grid)))
        ends = [tuple(Si @ a_of_theta(th) @ S for th in (grid[i] + delta, 0.5 * (grid[i] + grid[i + 1]),
                                                          grid[i + 1] - delta))
                for i in range(grid.size - 1)]
        return ends, np.diff(grid)

    problems = {}  # (grid size, constant) -> (problem, P, ν parameter): built once per grid

    def build(ends, h, constant):
        G = len(ends) + 1
        P = [cp.Variable((n, n), symmetric=True) for _ in range(1 if constant else G)]
        Pn = (lambda i: P[0]) if constant else (lambda i: P[i])  # noqa: E731
        t = cp.Variable()
        nu = cp.Parameter(nonneg=True)  # the rate: one compilation serves the whole bisection
        # P ⪰ I fixes the scale; the decay margin 2αP and minimising the largest eigenvalue
        # of the P_i keep them well conditioned, so that P interpolated between nodes stays
        # a Lyapunov function (the dense check).
        cons = [p >> np.eye(n) for p in P] + [p << t * np.eye(n) for p in P]
        if periodic and not constant:
            cons.append(P[0] == P[-1])
        for i, (Al, Am, Ar) in enumerate(ends):
            D = (Pn(i + 1) - Pn(i)) / h[i]
            for A, Pe in ((Al, Pn(i)), (Am, 0.5 * (Pn(i) + Pn(i + 1))), (Ar, Pn(i + 1))):
                Lm = A.T @ Pe + Pe @ A
                if constant:
                    cons.append(Lm << -2 * alpha * Pe)
                else:
                    cons += [Lm + sgn * nu * D << -2 * alpha * Pe for sgn in (1.0, -1.0)]
        return cp.Problem(cp.Minimize(t), cons), P, nu

    def feasible(grid, ends, h, nu, constant=False):
        G = grid.size
        key = (G, constant)
        if key not in problems:  # a refined grid gets its own problem
            problems[key] = build(ends, h, constant)
        prob, P, nu_par = problems[key]
        nu_par.value = float(nu)
        try:
            prob.solve(solver=solver)
        except cp.error.SolverError:
            return False, None, np.inf
        finally:
            bar.update()
            bar.set_postfix(rate=f"{nu:.3g} rad/s", nodes=G)
        if prob.status not in ("optimal", "optimal_inaccurate"):
            return False, None, np.inf
        Pv = [p.value for p in P] * (G if constant else 1)
        dense = _dense_check(a_of_theta, grid, Pv, nu, S, Si)
        return dense < 0, Pv, dense

    bar = counter(f"SDP solves, {name or 'rate certificate'}", unit="solve")

    def done(nu, quad, dense, grid):
        bar.close()
        return RateCertificate(name, float(nu), quad, tuple(np.degrees(grid)), float(dense),
                               time.perf_counter() - t0, solver)

    ends, h = setup(grid)
    ok, _, dense = feasible(grid, ends, h, 0.0, constant=True)
    if ok:
        return done(math.inf, True, dense, grid)
    while True:
        ok, _, dense = feasible(grid, ends, h, 0.0)
        if ok or grid.size * 2 - 1 > max_nodes:
            break
        grid = np.sort(np.concatenate([grid, 0.5 * (grid[:-1] + grid[1:])]))
        ends, h = setup(grid)
    if not ok:
        return done(0.0, False, dense, grid)
    lo, best = 0.0, dense
    ok, _, dense = feasible(grid, ends, h, nu_max)
    if ok:
        return done(nu_max, False, dense, grid)
    hi = nu_max
    while hi - lo > tol * max(hi, 1e-3):
        mid = 0.5 * (lo + hi)
        ok, _, dense = feasible(grid, ends, h, mid)
        if ok:
            lo, best = mid, dense
        else:
            hi = mid
    return done(lo, False, best, grid)


def lyapunov_rate_certificate(a_of_theta, grid, name: str = "", checks: int = 8,
                              max_nodes: int = 257) -> RateCertificate:
    """A fast certificate with a fixed P(θ): P_i solves A(θ_i)ᵀP + P A(θ_i) = −I at the
    nodes, linear in between. Then on segment i, with M(θ) = AᵀP + PA and D_i its slope,
    V̇ < 0 for |θ̇| ≤ ν iff −M ∓ ν D_i ≻ 0, i.e. ν < 1/ρ(L⁻¹ D_i L⁻ᵀ) with −M = L Lᵀ; ν is the
    minimum over ``checks`` points per segment (ends included). No SDP: milliseconds, and
    sound on those points; conservative, since P is not optimised (the SDP method is).
    Where −M is not positive definite between nodes the grid is refined."""
    t0 = time.perf_counter()
    grid = np.asarray(grid, dtype=float)
    S, Si, n = _balancing(a_of_theta, grid)
    delta = 1e-9 * max(1.0, float(np.ptp(grid)))
    while True:
        P = []
        for th in grid:
            A = Si @ a_of_theta(th) @ S
            X = sla.solve_continuous_lyapunov(A.T, -np.eye(n))
            P.append(0.5 * (X + X.T))
        nu, refine = math.inf, []
        for i in range(grid.size - 1):
            D = (P[i + 1] - P[i]) / (grid[i + 1] - grid[i])
            for w in np.linspace(0.0, 1.0, checks):
                th = min(max(grid[i] + w * (grid[i + 1] - grid[i]), grid[i] + delta), grid[i + 1] - delta)
                A = Si @ a_of_theta(th) @ S
                Pt = (1 - w) * P[i] + w * P[i + 1]
                Mneg = -(A.T @ Pt + Pt @ A)
                try:
                    Lc = np.linalg.cholesky(0.5 * (Mneg + Mneg.T))
                except np.linalg.LinAlgError:
                    refine.append(i)
                    break
                K = np.linalg.solve(Lc, np.linalg.solve(Lc, D).T)
                rho = float(np.max(np.abs(np.linalg.eigvalsh(0.5 * (K + K.T)))))
                nu = min(nu, 1.0 / rho if rho > 0 else math.inf)
        if not refine:
            break
        if grid.size + len(refine) > max_nodes:
            nu = 0.0
            break
        grid = np.sort(np.concatenate([grid, [0.5 * (grid[i] + grid[i + 1]) for i in set(refine)]]))
    return RateCertificate(name, float(nu), False, tuple(np.degrees(grid)), float("nan"),
                           time.perf_counter() - t0, "lyapunov (no SDP)")


def _dense_check(a_of_theta, grid, P, nu, S, Si) -> float:
    worst = -np.inf
    for i in range(grid.size - 1):
        D = (P[i + 1] - P[i]) / (grid[i + 1] - grid[i])
        for w in (0.125, 0.25, 0.375, 0.625, 0.75, 0.875):
            th = (1 - w) * grid[i] + w * grid[i + 1]
            A = Si @ a_of_theta(th) @ S
            Pt = (1 - w) * P[i] + w * P[i + 1]
            for sgn in (1.0, -1.0):
                M = A.T @ Pt + Pt @ A + sgn * nu * D
                worst = max(worst, float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1]))
    return worst
