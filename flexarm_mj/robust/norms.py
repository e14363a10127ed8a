"""Norms, margins and distances between plants: H∞, Hankel, NCF margin, the coprime
distance of Eq. 20, the gap metric and Vinnicombe's ν-gap.

Methods and tolerances:
- ``hinf_norm``: python-control's ``system_norm(sys, 'inf')`` (SLICOT AB13DD when slycot is
  installed, else a Hamiltonian bisection), relative tolerance ``tol`` (default 1e-8).
- ``gap_metric``: exact state-space method: each directed gap is a two-block Nehari problem
  solved by bisection on γ (Georgiou & Smith 1990), each step one Riccati equation (spectral
  factor) and one Hankel norm; absolute tolerance ``tol`` (default 1e-6) on the gap.
- ``nu_gap``: pointwise chordal distance on a frequency grid (Vinnicombe 1993) with the
  winding-number condition; the grid holds the systems' modal frequencies and the peak is
  refined by bounded scalar search, relative accuracy about 1e-6 on the sup.
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

from flexarm_mj.errors import ParameterError
from flexarm_mj.robust.ncf import _abcd, _as_ss, _care, left_ncf, right_ncf

__all__ = ["hinf_norm", "hankel_norm", "epsilon_max_hankel", "closed_loop_four_block",
           "ncf_margin", "coprime_distance", "gap_metric", "directed_gap", "nu_gap"]


def hinf_norm(sys, tol: float = 1e-8) -> float:
    """‖sys‖∞ of a continuous-time StateSpace; inf when it has a pole on or right of the
    imaginary axis."""
    sys = _as_ss(sys)
    if sys.nstates and np.max(np.linalg.eigvals(sys.A).real) >= 0:
        return float("inf")
    if sys.nstates == 0:
        return float(np.linalg.norm(sys.D, 2))
    return float(control.system_norm(sys, "inf", tol=tol, print_warning=False))


def _gramians(A, B, C):
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    Q = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    return P, Q


def hankel_norm(G) -> float:
    """Hankel norm √λmax(P Q) of a stable StateSpace (P, Q its gramians)."""
    A, B, C, _ = _abcd(G)
    if A.shape[0] == 0:
        return 0.0
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise ParameterError("hankel_norm needs a stable system (all poles in the open left half-plane)")
    P, Q = _gramians(A, B, C)
    return float(np.sqrt(max(np.max(np.linalg.eigvals(P @ Q).real), 0.0)))


def epsilon_max_hankel(G) -> float:
    """ε_max of Eq. 13 from the Hankel norm of the left NCF [N M]: √(1 − ‖[N M]‖_H²)."""
    M, N = left_ncf(G)
    NM = control.ss(N.A, np.hstack([N.B, M.B]), N.C, np.hstack([N.D, M.D]))
    h = hankel_norm(NM)
    return float(np.sqrt(max(1.0 - h * h, 0.0)))


def closed_loop_four_block(P, K, sign: int = +1):
    """H = [I; K'](I − P K')⁻¹[I, P] with K' = sign·K, as a StateSpace, and its A matrix.

    sign = +1: positive feedback u = K y (this package, Eq. 10 of the paper);
    sign = −1: negative feedback u = −K y (MATLAB's ncfmargin). Inputs: [d_y, d_u] (output
    and input disturbances), outputs: [y, v] (plant output and controller output).
    P must be strictly proper.
    """
    if sign not in (1, -1):
        raise ParameterError(f"sign must be +1 (positive feedback) or -1 (negative feedback), got {sign!r}")
    Ap, Bp, Cp, Dp = _abcd(P)
    Ak, Bk, Ck, Dk = _abcd(K)
    Ck, Dk, Bk = sign * Ck, sign * Dk, Bk
    if np.any(Dp):
        raise ParameterError("closed_loop_four_block needs a strictly proper plant (D = 0)")
    ny, nu = Cp.shape[0], Bp.shape[1]
    nk = Ak.shape[0]
    # y = Cp xp + dy; v = Ck xk + Dk y; u = v + du.
    A = np.block([[Ap + Bp @ Dk @ Cp, Bp @ Ck], [Bk @ Cp, Ak]])
    B = np.block([[Bp @ Dk, Bp], [Bk, np.zeros((nk, nu))]])
    C = np.block([[Cp, np.zeros((ny, nk))], [Dk @ Cp, Ck]])
    D = np.block([[np.eye(ny), np.zeros((ny, nu))], [Dk, np.zeros((nu, nu))]])
    return control.ss(A, B, C, D), A


def ncf_margin(P, K, sign: int = +1) -> float:
    """Normalized coprime-factor stability margin b(P, K) = 1/‖[I; K](I − PK)⁻¹[I, P]‖∞.

    0 when the loop is unstable. sign = +1 for positive feedback (u = K y, this package),
    −1 for negative feedback (u = −K y, MATLAB's ``ncfmargin``). Equal to 1/‖[K; I](I −
    GK)⁻¹M⁻¹‖∞ of Eq. 10 since [M N] is co-inner.
    """
    H, A = closed_loop_four_block(P, K, sign)
    if np.max(np.linalg.eigvals(A).real) >= 0:
        return 0.0
    return 1.0 / hinf_norm(H)


def _hstack_ss(G1, G2):
    A1, B1, C1, D1 = _abcd(G1)
    A2, B2, C2, D2 = _abcd(G2)
    return control.ss(sla.block_diag(A1, A2), sla.block_diag(B1, B2), np.hstack([C1, C2]),
                      np.hstack([D1, D2]))


def coprime_distance(P1, P2) -> float:
    """‖[N1 − N2, M1 − M2]‖∞ of Eq. 20, normalized left factors built the same way
    (from the filter Riccati equation) for both plants."""
    M1, N1 = left_ncf(P1)
    M2, N2 = left_ncf(P2)
    f1 = _hstack_ss(N1, M1)
    f2 = _hstack_ss(N2, M2)
    # f1 − f2 with one stacked input [u, y]: append and subtract.
    A1, B1, C1, D1 = _abcd(f1)
    A2, B2, C2, D2 = _abcd(f2)
    diff = control.ss(sla.block_diag(A1, A2), np.vstack([B1, B2]), np.hstack([C1, -C2]), D1 - D2)
    return hinf_norm(diff)


# ------------------------------------------------------------------------------ gap
def _graph_right(P):
    """Right graph symbol G = [M; N] (inner), as (A, B, C, D)."""
    M, N = right_ncf(P)
    A, B, Cm, Dm = _abcd(M)
    _, _, Cn, Dn = _abcd(N)
    return A, B, np.vstack([Cm, Cn]), np.vstack([Dm, Dn])


def _graph_left_perp(P):
    """Left graph symbol G̃ = [−Ñ, M̃] (co-inner), as (A, B, C, D)."""
    M, N = left_ncf(P)
    A, Bn, C, Dn = _abcd(N)
    _, Bm, _, Dm = _abcd(M)
    return A, np.hstack([-Bn, Bm]), C, np.hstack([-Dn, Dm])


def _series(a, b):
    """State space of b(s)·a(s) (a first), tuples (A, B, C, D)."""
    A1, B1, C1, D1 = a
    A2, B2, C2, D2 = b
    A = np.block([[A1, np.zeros((A1.shape[0], A2.shape[0]))], [B2 @ C1, A2]])
    return A, np.vstack([B1, B2 @ D1]), np.hstack([D2 @ C1, C2]), D2 @ D1


def _antistable_part(A, B, C):
    """(A_u, B_u, C_u) of the part of C(sI − A)⁻¹B with poles in the open RHP."""
    T, U, k = sla.schur(A, output="real", sort="lhp")
    n = A.shape[0]
    if k == n:
        return None
    T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
    # Block-diagonalise: X solves T11 X − X T22 = −T12.
    X = sla.solve_sylvester(T11, -T22, -T12)
    Bt, Ct = U.T @ B, C @ U
    Bu = Bt[k:]
    Cu = Ct[:, :k] @ X + Ct[:, k:]
    return T22, Bu, Cu


def directed_gap(P1, P2, tol: float = 1e-6) -> float:
    """Directed gap δ⃗(P1, P2) = inf_{Q ∈ H∞} ‖G1 − G2 Q‖∞ (right graph symbols).

    ‖G1 − G2 Q‖ = ‖[G2~G1 − Q; G̃2 G1]‖ since [G2~; G̃2] is all-pass. For γ above
    ‖G̃2 G1‖∞, factor γ² − (G̃2G1)~(G̃2G1) = Φ~Φ; then the infimum is below γ iff the
    Hankel norm of the antistable part of (G2~G1)Φ⁻¹ is below 1 (Nehari). Bisection on γ.
    """
    g1 = _graph_right(P1)
    A2, B2, C2, D2 = _graph_right(P2)
    g2t = (-A2.T, -C2.T, B2.T, D2.T)  # G2~(s) = G2(−s)ᵀ
    R = _series(g1, g2t)
    S = _series(g1, _graph_left_perp(P2))
    As, Bs, Cs, Ds = S
    s_norm = hinf_norm(control.ss(As, Bs, Cs, Ds)) if As.shape[0] else float(np.linalg.norm(Ds, 2))
    m = Bs.shape[1]

    def feasible(gam):
        if gam <= s_norm * (1 + 1e-12):
            return False
        Rs = gam**2 * np.eye(m) - Ds.T @ Ds
        if As.shape[0]:
            X = _care(As, Bs, Cs.T @ Cs, -Rs, s=Cs.T @ Ds, name="spectral-factor")
            Cphi = -np.linalg.solve(_sqrt(Rs), Bs.T @ X + Ds.T @ Cs)
        else:
            Cphi = np.zeros((m, 0))
        Dphi = _sqrt(Rs)
        Di = np.linalg.inv(Dphi)
        phi_inv = (As - Bs @ Di @ Cphi, Bs @ Di, -Di @ Cphi, Di)
        Fa = _series(phi_inv, R)
        part = _antistable_part(Fa[0], Fa[1], Fa[2])
        if part is None:
            return True
        Au, Bu, Cu = part
        P, Q = _gramians(-Au, Bu, Cu)
        return np.sqrt(max(np.max(np.linalg.eigvals(P @ Q).real), 0.0)) < 1.0

    lo, hi = s_norm, 1.0
    if not feasible(hi * (1 + 1e-9)):
        return 1.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return float(min(hi, 1.0))


def _sqrt(R):
    w, V = np.linalg.eigh(0.5 * (R + R.T))
    return (V * np.sqrt(w)) @ V.T


def gap_metric(P1, P2, tol: float = 1e-6):
    """Gap δ(P1, P2) = max(δ⃗(P1, P2), δ⃗(P2, P1)) in [0, 1].

    Returns (gap, directed_12, directed_21). Each directed gap is exact to ``tol``.
    """
    d12 = directed_gap(P1, P2, tol)
    d21 = directed_gap(P2, P1, tol)
    return max(d12, d21), d12, d21


# ------------------------------------------------------------------------------ ν-gap
def _freq_grid(systems, n: int = 3000):
    w = list(np.logspace(-4, 5, n))
    for s in systems:
        for p in np.linalg.eigvals(s[0]) if s[0].size else []:
            r = abs(p)
            if r > 0:
                w.extend(r * np.array([0.98, 0.995, 1.0, 1.005, 1.02]))
                w.append(abs(p.imag))
    w = np.unique(np.array([x for x in w if x > 0]))
    return w


def _freqresp(sys, w):
    A, B, C, D = sys
    n = A.shape[0]
    out = np.empty((w.size, C.shape[0], B.shape[1]), dtype=complex)
    for i, wi in enumerate(w):
        out[i] = D + (C @ np.linalg.solve(1j * wi * np.eye(n) - A, B) if n else 0)
    return out


def nu_gap(P1, P2, w=None) -> float:
    """Vinnicombe's ν-gap δ_ν(P1, P2) in [0, 1].

    δ_ν = sup_ω σ̄(G̃2(jω) G1(jω)) if det(G2~G1)(jω) ≠ 0 for all ω and its winding number
    is zero (equivalently wno det(I + P2~P1) + η(P1) − η(P2) − η0(P2) = 0), else 1.
    The graph-symbol form needs no indentation around imaginary-axis poles. ``w``: rad/s
    grid (default: 3000 log points on 1e-4..1e5 plus the factors' modal frequencies).
    """
    g1 = _graph_right(P1)
    g2 = _graph_right(P2)
    p2t = _graph_left_perp(P2)
    if w is None:
        w = _freq_grid([g1, g2, p2t])
    w = np.asarray(w, dtype=float)
    # Winding number of det(G2~ G1) along the whole imaginary axis (real system: the
    # negative half mirrors the positive one, so twice the phase change from 0 to ∞).
    wz = np.concatenate([[0.0], w, [1e9]])
    G1 = _freqresp(g1, wz)
    G2 = _freqresp(g2, wz)
    det = np.linalg.det(np.conj(np.transpose(G2, (0, 2, 1))) @ G1)
    if np.min(np.abs(det)) < 1e-10:
        return 1.0
    phase = np.unwrap(np.angle(det))
    wno = 2 * (phase[-1] - phase[0]) / (2 * np.pi)
    if abs(wno) > 0.5:
        return 1.0

    def kappa(wi):
        a = _freqresp(p2t, np.array([wi]))[0] @ _freqresp(g1, np.array([wi]))[0]
        return np.linalg.norm(a, 2)

    vals = np.array([kappa(x) for x in w])
    i = int(np.argmax(vals))
    best = vals[i]
    lo = w[max(i - 1, 0)]
    hi = w[min(i + 1, w.size - 1)]
    if hi > lo:
        r = minimize_scalar(lambda x: -kappa(np.exp(x)), bounds=(np.log(lo), np.log(hi)),
                            method="bounded", options={"xatol": 1e-10})
        best = max(best, -r.fun)
    return float(min(best, 1.0))


