"""Rate-bounded stability certificate of a scheduled loop (beyond the paper).

The frozen loops ẋ = A(θ) x of a scheme are stable at every θ; the moving arm sweeps θ2
at a rate. With a parameter-dependent Lyapunov function V = xᵀ P(θ) x, P piecewise linear
on a θ grid (nodes P_i, slope D_i on segment i), V decreases along every trajectory with
|θ̇| ≤ ν if, on every segment and at both of its ends θ_e (A taken from inside the segment,
so a switching point between segments is handled) and at its middle,

    A(θ_e)ᵀ P(θ_e) + P(θ_e) A(θ_e) ± ν D_i ⪯ −2α P(θ_e),      I ⪯ P_i ⪯ t I  (t minimised),

with a small decay α > 0 (a fraction of the slowest frozen decay rate).

These LMIs are solved with cvxpy (Clarabel, else SCS) and ν is maximised by bisection;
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

__all__ = ["RateCertificate", "closed_loop_matrix", "rate_certificate", "lyapunov_rate_certificate",
           "schedule_profile", "certify_design", "lpv_response", "loop_family"]


def loop_family(design, scheduler):
    """θ2 (rad, clamped to the design's range) -> A of the frozen continuous loop of the
    design model with the scheme's controller."""
    from .controller import controller_state_space
    from .linearize import frozen_matrices

    lo, hi = design.ref.theta2_range

    def a_of(th):
        th = min(max(th, lo), hi)
        plant = frozen_matrices(design.arm, th, design.spec.outputs, design.ref)
        return closed_loop_matrix(plant, controller_state_space(*scheduler.controller(th), design.W1_matrices,
                                                                design.W2))

    return a_of


def closed_loop_matrix(plant, controller_ss) -> np.ndarray:
    """A of the continuous frozen loop: plant (A, B, C) with controller (A_K, B_K, C_K)
    in positive feedback (δu = K δy)."""
    A, B, C = plant
    AK, BK, CK = controller_ss
    return np.block([[A, B @ CK], [BK @ C, AK]])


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

    def feasible(grid, ends, h, nu, constant=False):
        G = grid.size
        P = [cp.Variable((n, n), symmetric=True) for _ in range(1 if constant else G)]
        Pn = (lambda i: P[0]) if constant else (lambda i: P[i])  # noqa: E731
        t = cp.Variable()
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
        prob = cp.Problem(cp.Minimize(t), cons)
        try:
            prob.solve(solver=solver)
        except cp.error.SolverError:
            return False, None, np.inf
        if prob.status not in ("optimal", "optimal_inaccurate"):
            return False, None, np.inf
        Pv = [p.value for p in P] * (G if constant else 1)
        dense = _dense_check(a_of_theta, grid, Pv, nu, S, Si)
        return dense < 0, Pv, dense

    def done(nu, quad, dense, grid):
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


def schedule_profile(bank, grid) -> dict:
    """Along θ2, per scheme: ‖dF/dθ2‖ and ‖dL/dθ2‖ (per rad, by differences on the grid:
    a jump shows as a large value) and, for the paper's law, cond(T_F) and cond(T_L)."""
    out = {}
    for name in ("scheduled", "naive", "switching"):
        sch = bank.scheduler(name)
        F, L, cF, cL = [], [], [], []
        for th in grid:
            f, l = sch.gains(float(th))
            F.append(f)
            L.append(l)
            if name == "scheduled":
                cF.append(sch.last_conditions[0])
                cL.append(sch.last_conditions[1])
        dth = np.diff(grid)
        dF = np.array([np.linalg.norm(b - a) for a, b in zip(F, F[1:])]) / dth
        dL = np.array([np.linalg.norm(b - a) for a, b in zip(L, L[1:])]) / dth
        out[name] = {"theta_deg": np.degrees(grid).tolist(), "dF": dF.tolist(), "dL": dL.tolist(),
                     "max_dF_per_rad": float(dF.max()), "max_dL_per_rad": float(dL.max()),
                     "max_rel_dL_per_rad": float(np.max(dL / np.array([np.linalg.norm(x) for x in L[:-1]]))),
                     "cond_TF": cF or None, "cond_TL": cL or None}
    return out


def certify_design(spec, schemes=("scheduled", "naive"), grid_points: int = 3,
                   nu_max: float = 10.0, out=None, log=None, method: str = "sdp") -> dict:
    """Rate certificates (max |dθ2/dt|, rad/s) for each scheme of a design, beside the θ2
    rates of the 2, 4, 8, 16 s moves, and the gain-rate profile. Writes certify.json and
    gain_rates.png into ``out`` when given. method: "lyapunov" (fixed P, fast) or "sdp"
    (P optimised by cvxpy, tighter, minutes per scheme)."""
    import json

    from .design import ArmDesign
    from .experiments import ControllerBank
    from .trajectory import ReferenceMotion, TipLine

    d = ArmDesign(spec)
    bank = ControllerBank(d)
    lo, hi = d.ref.theta2_range
    grid = np.unique(np.concatenate([np.linspace(lo, hi, grid_points), d.points,
                                     0.5 * (np.array(d.points[:-1]) + np.array(d.points[1:]))]))
    res = {"design": {"weight": spec.weight, "outputs": spec.outputs, "gamma": spec.gamma}, "schemes": {},
           "move_rates_rad_s": {}}
    for T in (2.0, 4.0, 8.0, 16.0):
        ref = ReferenceMotion(spec.params, TipLine(duration=T))
        res["move_rates_rad_s"][f"{T:g}s"] = float(np.abs(ref.sample(np.linspace(0, T, 2001))["theta_d"][:, 1]).max())
    for name in schemes:
        a_of = loop_family(d, bank.scheduler(name))
        frozen_ok = all(np.max(np.linalg.eigvals(a_of(t)).real) < 0 for t in np.linspace(lo, hi, 41))
        if not frozen_ok:
            cert = RateCertificate(name, 0.0, False, tuple(np.degrees(grid)), float("nan"), 0.0, "none")
        else:
            if method == "sdp":
                cert = rate_certificate(a_of, grid, name, nu_max=nu_max)
            else:
                cert = lyapunov_rate_certificate(a_of, np.unique(np.concatenate([grid, np.linspace(lo, hi, 33)])), name)
        res["schemes"][name] = {**cert.to_dict(), "frozen_stable": frozen_ok}
        if log:
            rate = "any rate (quadratic)" if cert.quadratic else f"{cert.max_rate_rad_s:.3g} rad/s"
            log(f"{name:10s} frozen-stable {frozen_ok}; certified |dθ2/dt| ≤ {rate} "
                f"(dense check {cert.dense_check:.3g}, {cert.wall_s:.0f} s, {cert.solver})")
    prof = schedule_profile(bank, np.linspace(lo, hi, 271))
    res["profile"] = {k: {kk: vv for kk, vv in v.items() if not isinstance(vv, list)} for k, v in prof.items()}
    if log:
        log("move θ2 rates: " + ", ".join(f"{k} {v:.3f} rad/s" for k, v in res["move_rates_rad_s"].items()))
        for k, v in res["profile"].items():
            log(f"{k:10s} max ‖dF/dθ2‖ {v['max_dF_per_rad']:.3g} /rad, max ‖dL/dθ2‖ {v['max_dL_per_rad']:.3g} /rad")
    res["max_rate_rad_s"] = {k: v["max_rate_rad_s"] for k, v in res["schemes"].items()}
    if out is not None:
        from pathlib import Path

        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out = Path(out)
        (out / "certify.json").write_text(json.dumps(res, indent=1, default=float))
        fig, axes = plt.subplots(1, 3, figsize=(14, 4))
        for k, v in prof.items():
            th = np.array(v["theta_deg"])[1:]
            axes[0].semilogy(th, v["dF"], label=k)
            axes[1].semilogy(th, v["dL"], label=k)
        c = prof["scheduled"]
        axes[2].semilogy(c["theta_deg"], c["cond_TF"], label="cond T_F")
        axes[2].semilogy(c["theta_deg"], c["cond_TL"], label="cond T_L")
        for ax, lab in zip(axes, ("‖dF/dθ2‖ (1/rad)", "‖dL/dθ2‖ (1/rad)", "condition number (paper's law)")):
            ax.set_xlabel("θ2 (deg)")
            ax.set_ylabel(lab)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "gain_rates.png", dpi=110)
        plt.close(fig)
    return res


def lpv_response(spec, scheme: str, rates, duration: float = 30.0, grid_points: int = 401) -> list[dict]:
    """Simulate the scheme's frozen closed loop ẋ = A(θ2) x as an LPV system while θ2 sweeps
    the whole range back and forth at each constant |dθ2/dt| (triangle wave), from a unit
    initial state; returns per rate the largest and the final ‖x‖ (the check of a rate
    certificate against simulation: below a certified rate the state must decay)."""
    from scipy.integrate import solve_ivp

    from .design import ArmDesign
    from .experiments import ControllerBank

    d = ArmDesign(spec)
    a_of = loop_family(d, ControllerBank(d).scheduler(scheme))
    lo, hi = d.ref.theta2_range
    grid = np.linspace(lo, hi, grid_points)
    As = np.array([a_of(t) for t in grid])
    span = hi - lo
    n = As.shape[1]
    x0 = np.ones(n) / math.sqrt(n)
    out = []
    for nu in rates:
        def rhs(t, x, nu=nu):
            s = (nu * t) % (2 * span)
            th = lo + (s if s <= span else 2 * span - s)
            i = min(max(int((th - lo) / span * (grid.size - 1)), 0), grid.size - 2)
            w = (th - grid[i]) / (grid[i + 1] - grid[i])
            return ((1 - w) * As[i] + w * As[i + 1]) @ x

        sol = solve_ivp(rhs, (0, duration), x0, rtol=1e-7, atol=1e-10, t_eval=np.linspace(0, duration, 601),
                        method="LSODA")
        norms = np.linalg.norm(sol.y, axis=0)
        out.append({"rate_rad_s": float(nu), "max_norm": float(norms.max()), "final_norm": float(norms[-1])})
    return out
