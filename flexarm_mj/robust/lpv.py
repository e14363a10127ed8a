"""Rate-bounded stability certificates of linear parameter-varying loops ẋ = A(θ) x.

Generic: the functions take any family θ -> A(θ) and know nothing of the arm.

The frozen loops ẋ = A(θ) x of a scheme are stable at every θ; the moving arm sweeps θ2
at a rate. With a parameter-dependent Lyapunov function V = xᵀ P(θ) x, P piecewise linear
on a θ grid (nodes P_i, slope D_i on segment i), V decreases along every trajectory with
|θ̇| ≤ ν if, on every segment and at both of its ends θ_e (A taken from inside the segment,
so a switching point between segments is handled) and at its middle,

    A(θ_e)ᵀ P(θ_e) + P(θ_e) A(θ_e) ± ν D_i ⪯ −2α P(θ_e),      P_i ≻ 0,

with a small decay α > 0 (a fraction of the slowest frozen decay rate).

The LMIs are homogeneous in P, so at each rate their strict feasibility is the sign of the
phase-I value s*(ν) = max s subject to (left side + 2αP) ⪯ −s I, P_i ⪰ s I and
Σ_i tr P_i = G n (G nodes of n states): s* > 0 gives a P, s* < 0 proves that none exists.
Unlike the plain feasibility problem, this one is strictly feasible and bounded at every
rate, so the solver (cvxpy with Clarabel, else SCS) converges to an optimum instead of
having to detect infeasibility. ν is maximised by bisection (ν is a cvxpy Parameter: the
problem is compiled once per grid, not once per solve); a constant P (D_i = 0) with s* > 0
proves quadratic stability (any rate, ν = ∞). A solve that fails, or whose s* is within the
solver's accuracy of 0, proves nothing: it bounds the bisection from above (the certified
rate stays a proven lower bound) and is reported (``undecided_rad_s``), never counted as
infeasible.

Since A(θ) is not affine in θ, every candidate is checked again on a grid 4 times finer
with the interpolated P (``dense_check``, its worst eigenvalue, must be < 0); the grid is
refined where that check fails. The certificate is therefore a gridded one (the standard
practice for LPV analysis), confirmed between nodes on the finer grid, not a proof for
every real θ.

Block-triangular families (``split``): when A(θ) = [[A11(θ), A12(θ)], [0, A22(θ)]] in fixed
coordinates, as the closed loop of an observer-based controller is in (plant state,
estimation error), the certificate is the smaller of those of A11 and A22 with the same α:
their P11, P22 give P = diag(P11, k P22) for the whole loop once k is large enough (on the
finitely many LMIs, the Schur complement of k·(negative definite) swamps the fixed coupling
P11 A12), and conversely any P of the whole loop restricts to one of A11 (compress to the
invariant subspace x2 = 0) — so the two smaller SDPs decide exactly the same rates. The
arm's loops have two blocks of 12 states instead of one of 24: an order of magnitude less
per solve, and the 24-state problem's degeneracy (P supported on the estimation error alone,
which is quadratically stable, satisfies the LMIs non-strictly at every rate, so the larger
problem is only weakly infeasible above the bound) is gone.
States are balanced once by a fixed diagonal similarity, which changes no eigenvalue.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from flexarm_mj.errors import ParameterError
from flexarm_mj.progress import counter

__all__ = ["RateCertificate", "RateLMI", "rate_certificate", "lyapunov_rate_certificate", "block_triangular",
           "frozen_decay"]

#: |s*| below this (after normalisation Σ tr P_i = G n) decides nothing: the solvers'
#: default accuracy is about 1e-8; "optimal_inaccurate" solutions get the looser bound.
_S_TOL = {"optimal": 1e-7, "optimal_inaccurate": 1e-4}


@dataclass(frozen=True)
class RateCertificate:
    """Largest certified |dθ2/dt| for one scheme.

    Attributes:
        name: scheme.  max_rate_rad_s: certified ν (inf: quadratically stable; 0: not even
            the frozen LMIs were feasible on the grid).  quadratic: constant P works.
        grid_deg: the grid.  dense_check: worst max-eigenvalue of the LMI on the 4x finer
            grid at the certified rate (< 0 confirms between grid points).
        wall_s: time of the computation.  solver: the SDP solver used.
        undecided_rad_s: rates at which the solver failed or could not tell the sign of s*
            (they bounded the bisection from above; the certified rate is below them).
        blocks: sizes of the diagonal blocks certified separately (one entry: no split).
        solves: SDP solves done.
    """

    name: str
    max_rate_rad_s: float
    quadratic: bool
    grid_deg: tuple
    dense_check: float
    wall_s: float
    solver: str
    undecided_rad_s: tuple = ()
    blocks: tuple = ()
    solves: int = 0

    def to_dict(self) -> dict:
        return {"name": self.name, "max_rate_rad_s": self.max_rate_rad_s, "quadratic": self.quadratic,
                "grid_deg": list(self.grid_deg), "dense_check": self.dense_check, "wall_s": self.wall_s,
                "solver": self.solver, "undecided_rad_s": list(self.undecided_rad_s), "blocks": list(self.blocks),
                "solves": self.solves}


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


def block_triangular(a_of_theta, grid, split: int) -> bool:
    """Whether A(θ)[split:, :split] vanishes (relative to max |A|, 1e-10) at every θ of grid."""
    for th in grid:
        A = np.asarray(a_of_theta(th))
        if np.abs(A[split:, :split]).max() > 1e-10 * np.abs(A).max():
            return False
    return True


def frozen_decay(a_of_theta, grid) -> float:
    """Smallest decay rate −max Re λ(A(θ)) over the grid (1/s; ≤ 0 if a frozen loop is unstable)."""
    return min(-np.max(np.linalg.eigvals(a_of_theta(t)).real) for t in grid)


def rate_certificate(a_of_theta, grid, name: str = "", nu_max: float = 50.0, tol: float = 0.02,
                     decay: float = 0.2, max_nodes: int = 64, periodic: bool = False,
                     split: int | None = None, nu_min: float = 0.0) -> RateCertificate:
    """Certify the largest θ-rate ν (rad/s) for the loop family ``a_of_theta(θ) -> A``.

    A rate counts as certified only if the grid LMIs are feasible *and* the a-posteriori
    check on the 4x finer grid passes; when the latter fails even at ν = 0 the grid is
    refined (midpoints inserted) up to ``max_nodes`` nodes.

    Args:
        a_of_theta: θ (rad) -> closed-loop A (n, n), Hurwitz at every θ.
        grid: increasing θ nodes (rad), including every point where A jumps.
        nu_max: upper end of the bisection (rad/s); tol: relative bisection tolerance.
        nu_min: a rate to try first (rad/s): when certified, the bisection runs on
            [nu_min, nu_max] and skips ν = 0 (and the grid refinement there); else as if 0.
        decay: the LMIs ask for V̇ ≤ −2α V with α = decay × the smallest frozen decay rate
            on the grid: a margin relative to P, so that the conditions still hold between
            nodes (the dense check) instead of only at them.
        periodic: θ is an angle and the grid one full period: P(θ_first) = P(θ_last), so the
            certificate holds for all time, not only while θ crosses the range once.
        split: k when A(θ) is block upper-triangular with diagonal blocks A[:k, :k] and
            A[k:, k:] (checked at every grid node): each block is certified on its own, with
            the whole family's α, and the rate is the smaller (module docstring).

    Over a finite range (the arm's θ2 sweeps it once) V = xᵀP(θ)x decreases while θ stays
    in the range: |x| may still grow by up to √(λmax P / λmin P) on the way.

    Raises:
        ParameterError: ``split`` outside 1..n−1, or A(θ) not block-triangular for it;
            not 0 ≤ nu_min < nu_max.
    """
    t0 = time.perf_counter()
    grid = np.asarray(grid, dtype=float)
    if not 0.0 <= nu_min < nu_max:
        raise ParameterError(f"need 0 <= nu_min < nu_max (rad/s), got nu_min = {nu_min!r}, nu_max = {nu_max!r}")
    n = np.asarray(a_of_theta(grid[0])).shape[0]
    parts = [slice(0, n)]
    if split is not None:
        if isinstance(split, bool) or not isinstance(split, int) or not 0 < split < n:
            raise ParameterError(f"split must be an integer in 1..{n - 1}, got {split!r}")
        if not block_triangular(a_of_theta, grid, split):
            raise ParameterError(f"split = {split}: A(θ)[{split}:, :{split}] does not vanish on the grid "
                                 "(A(θ) is not block upper-triangular)")
        parts = [slice(0, split), slice(split, n)]
    solver = _solver()
    alpha = decay * frozen_decay(a_of_theta, grid)
    if not alpha > 0:
        return RateCertificate(name, 0.0, False, tuple(np.degrees(grid)), float("nan"), time.perf_counter() - t0,
                               "none: a frozen loop on the grid is not stable", blocks=(n,))
    bar = counter(f"SDP solves, {name or 'rate certificate'}", unit="solve")
    try:
        found = [_certify_block(lambda th, sl=sl: np.asarray(a_of_theta(th))[sl, sl], grid, alpha, nu_min, nu_max,
                                tol, max_nodes, periodic, solver, bar) for sl in parts]
    finally:
        bar.close()
    nu = min(f[0] for f in found)
    grids = np.unique(np.concatenate([f[3] for f in found]))
    return RateCertificate(name, float(nu), all(f[1] for f in found), tuple(np.degrees(grids)),
                           float(max(f[2] for f in found)), time.perf_counter() - t0, solver,
                           tuple(sorted({r for f in found for r in f[4]})),
                           tuple(sl.stop - sl.start for sl in parts), int(sum(f[5] for f in found)))


class RateLMI:
    """The phase-I SDP of one family on one grid (module docstring), compiled once: ν is a
    cvxpy Parameter, so :meth:`margin` at another rate re-solves without rebuilding.

    Args:
        a_of_theta: θ (rad) -> A (n, n).  grid: increasing θ nodes (rad).
        alpha: decay margin (1/s).  constant: one P for every θ (quadratic stability; ν
            plays no part).  periodic: P at the first and last node equal.
        solver: a cvxpy solver name (default: Clarabel, else SCS).
    """

    def __init__(self, a_of_theta, grid, alpha: float, constant: bool = False, periodic: bool = False,
                 solver: str | None = None):
        import cvxpy as cp

        self.grid = np.asarray(grid, dtype=float)
        self.alpha, self.constant, self.solver = float(alpha), constant, solver or _solver()
        self.a_of_theta = a_of_theta
        self.S, self.Si, n = _balancing(a_of_theta, self.grid)
        # Per segment: A at the left end, the middle and the right end, each from inside.
        delta = 1e-9 * max(1.0, float(np.ptp(self.grid)))
        g = self.grid
        ends = [tuple(self.Si @ a_of_theta(th) @ self.S for th in (g[i] + delta, 0.5 * (g[i] + g[i + 1]),
                                                                    g[i + 1] - delta))
                for i in range(g.size - 1)]
        h = np.diff(g)
        P = [cp.Variable((n, n), symmetric=True) for _ in range(1 if constant else g.size)]
        Pn = (lambda i: P[0]) if constant else (lambda i: P[i])  # noqa: E731
        self._s = cp.Variable()
        self._nu = cp.Parameter(nonneg=True)
        eye = np.eye(n)
        cons = [p >> self._s * eye for p in P] + [sum(cp.trace(p) for p in P) == len(P) * n]
        if periodic and not constant:
            cons.append(P[0] == P[-1])
        for i, (Al, Am, Ar) in enumerate(ends):
            D = (Pn(i + 1) - Pn(i)) / h[i]
            for A, Pe in ((Al, Pn(i)), (Am, 0.5 * (Pn(i) + Pn(i + 1))), (Ar, Pn(i + 1))):
                Lm = A.T @ Pe + Pe @ A + 2 * self.alpha * Pe
                if constant:
                    cons.append(Lm << -self._s * eye)
                else:
                    cons += [Lm + sgn * self._nu * D << -self._s * eye for sgn in (1.0, -1.0)]
        self._P = P
        self._problem = cp.Problem(cp.Maximize(self._s), cons)

    def margin(self, nu: float):
        """(status, s*, P) at rate ν (rad/s): the solver's status ("optimal",
        "optimal_inaccurate", or what went wrong: then s* and P are None), s* and the G nodes
        P_i (n, n) in the balanced coordinates."""
        import cvxpy as cp

        self._nu.value = float(nu)
        try:
            with warnings.catch_warnings():  # "may be inaccurate": the status says so, and is handled
                warnings.simplefilter("ignore", UserWarning)
                self._problem.solve(solver=self.solver)
        except cp.error.SolverError as exc:
            return f"solver error: {exc}", None, None
        if self._problem.status not in _S_TOL or self._s.value is None:
            return str(self._problem.status), None, None
        return self._problem.status, float(self._s.value), [p.value for p in self._P] * (
            self.grid.size if self.constant else 1)

    def certified(self, nu: float):
        """(verdict, dense check) at ν: verdict "certified" (s* > 0 and the between-node check
        passes), "between nodes" (s* > 0, the check fails), "infeasible" (s* < 0) or
        "undecided" (the solve failed, or |s*| is within the solver's accuracy)."""
        status, s, P = self.margin(nu)
        if s is None or abs(s) <= _S_TOL[status]:
            return "undecided", math.inf
        if s < 0:
            return "infeasible", math.inf
        dense = _dense_check(self.a_of_theta, self.grid, P, nu, self.S, self.Si)
        return ("certified" if dense < 0 else "between nodes"), dense


def _certify_block(a_of_theta, grid, alpha, nu_min, nu_max, tol, max_nodes, periodic, solver, bar):
    """The bisection on one family: (ν, quadratic, dense check, grid, undecided rates, solves)."""
    undecided = []
    solves = 0
    problems = {}  # (grid size, constant) -> RateLMI: built once per grid

    def certified(grid, nu, constant=False):
        nonlocal solves
        key = (grid.size, constant)
        if key not in problems:  # a refined grid gets its own problem
            problems[key] = RateLMI(a_of_theta, grid, alpha, constant=constant, periodic=periodic, solver=solver)
        solves += 1
        verdict, dense = problems[key].certified(nu)
        bar.update()
        bar.set_postfix(rate=f"{nu:.3g} rad/s", nodes=grid.size)
        if verdict == "undecided":
            undecided.append(float(nu))
        return verdict == "certified", dense

    def done(nu, quad, dense, grid):
        return float(nu), quad, float(dense), grid, undecided, solves

    def bisect(grid, lo, best):
        """Bisection on [lo, nu_max], lo certified (its dense check ``best``)."""
        ok, dense = certified(grid, nu_max)
        if ok:
            return done(nu_max, False, dense, grid)
        hi = nu_max
        while hi - lo > tol * max(hi, 1e-3):
            mid = 0.5 * (lo + hi)
            ok, dense = certified(grid, mid)
            if ok:
                lo, best = mid, dense
            else:
                hi = mid
        return done(lo, False, best, grid)

    ok, dense = certified(grid, 0.0, constant=True)
    if ok:
        return done(math.inf, True, dense, grid)
    if nu_min > 0:  # a bracket's lower end to try first: certified, it replaces ν = 0
        ok, dense = certified(grid, nu_min)
        if ok:
            return bisect(grid, nu_min, dense)
    while True:
        ok, dense = certified(grid, 0.0)
        if ok or grid.size * 2 - 1 > max_nodes:
            break
        grid = np.sort(np.concatenate([grid, 0.5 * (grid[:-1] + grid[1:])]))
    if not ok:
        return done(0.0, False, dense, grid)
    return bisect(grid, 0.0, dense)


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
                           time.perf_counter() - t0, "lyapunov (no SDP)", blocks=(n,))


def _dense_check(a_of_theta, grid, P, nu, S, Si) -> float:
    """Worst max-eigenvalue of AᵀP + PA ± νD (V̇ < 0 needs it negative) at six points inside
    each segment, P interpolated linearly, A in the balanced coordinates."""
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
