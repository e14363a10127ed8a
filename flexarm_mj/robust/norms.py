"""Norms, margins and distances between plants: H∞, Hankel, NCF margin, the coprime
distance of Eq. 20, the gap metric and Vinnicombe's ν-gap.

Methods and tolerances:
- ``hinf_norm``: SLICOT's AB13DD through slycot (what python-control's
  ``system_norm(sys, 'inf')`` calls, without its per-call overhead), relative tolerance
  ``tol`` (default 1e-8).
- ``gap_metric``: exact state-space method: each directed gap is a two-block Nehari problem
  solved by bisection on γ (Georgiou & Smith 1990), each step one Riccati equation (spectral
  factor) and one Hankel norm; absolute tolerance ``tol`` (default 1e-6) on the gap.
- ``ncf_additive_perturbation``: ‖Δ_N‖∞ = ‖M(G_true − G_nominal)‖∞ of Eq. 24 on the
  frequency axis, refined like the ν-gap.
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
from flexarm_mj.robust.linalg import spd_sqrt
from flexarm_mj.robust.ncf import _abcd, _care, left_factor_matrices, left_ncf, right_ncf

try:  # python-control's SLICOT backend (a declared dependency)
    from slycot import ab13dd
except ImportError:  # pragma: no cover
    ab13dd = None

__all__ = ["hinf_norm", "hankel_norm", "epsilon_max_hankel", "closed_loop_four_block", "four_block_matrices",
           "ncf_margin", "coprime_distance", "left_graph", "graph_difference_norm", "gap_metric", "directed_gap",
           "nu_gap", "ncf_additive_perturbation", "DISTANCES", "plant_distance", "chordal_distance",
           "coprime_distance_response"]


def hinf_norm(sys, tol: float = 1e-8) -> float:
    """‖sys‖∞ of a continuous-time StateSpace or (A, B, C, D) arrays; inf when it has a pole
    on or right of the imaginary axis. SLICOT's AB13DD (Bruinsma-Steinbuch, relative
    tolerance ``tol``) through slycot, called directly; python-control's system_norm
    without slycot."""
    A, B, C, D = _abcd(sys)
    if A.shape[0] == 0:
        return float(np.linalg.norm(D, 2))
    if np.max(np.linalg.eigvals(A).real) >= 0:
        return float("inf")
    if ab13dd is not None:
        n, m, p = A.shape[0], B.shape[1], C.shape[0]
        return float(ab13dd("C", "I", "N", "D", n, m, p, A, np.eye(n), B, C, D, tol)[0])
    return float(control.system_norm(control.ss(A, B, C, D), "inf", tol=tol, print_warning=False))  # pragma: no cover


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
    """H = [I; K'](I − P K')⁻¹[I, P] with K' = sign·K, as a StateSpace, and its A matrix
    (:func:`four_block_matrices`)."""
    A, B, C, D = four_block_matrices(P, K, sign)
    return control.ss(A, B, C, D), A


def four_block_matrices(P, K, sign: int = +1):
    """(A, B, C, D) arrays of H = [I; K'](I − P K')⁻¹[I, P] with K' = sign·K; P and K as
    StateSpace or (A, B, C[, D]) arrays.

    sign = +1: positive feedback u = K y (this package, Eq. 10 of the paper);
    sign = −1: negative feedback u = −K y (MATLAB's ncfmargin). Inputs: [d_y, d_u] (output
    and input disturbances), outputs: [y, v] (plant output and controller output).
    P may have a feedthrough D_p when I − D_p D_k' is invertible (a well-posed loop).
    """
    if sign not in (1, -1):
        raise ParameterError(f"sign must be +1 (positive feedback) or -1 (negative feedback), got {sign!r}")
    Ap, Bp, Cp, Dp = _abcd(P)
    Ak, Bk, Ck, Dk = _abcd(K)
    Ck, Dk = sign * Ck, sign * Dk
    ny, nu = Cp.shape[0], Bp.shape[1]
    n, nk = Ap.shape[0], Ak.shape[0]
    Iw = np.eye(ny) - Dp @ Dk
    if np.linalg.cond(Iw) > 1e12:
        raise ParameterError("the loop is ill-posed: I - D_p D_k is singular")
    E = np.linalg.inv(Iw)
    # y = Cp xp + Dp u + dy, v = Ck xk + Dk y, u = v + du: y = E(Cp xp + Dp Ck xk + dy + Dp du).
    Cy, Dy = E @ np.hstack([Cp, Dp @ Ck]), E @ np.hstack([np.eye(ny), Dp])
    Cv, Dv = np.hstack([np.zeros((nu, n)), Ck]) + Dk @ Cy, Dk @ Dy
    Du = Dv + np.hstack([np.zeros((nu, ny)), np.eye(nu)])
    Bpk = np.vstack([Bp, np.zeros((nk, nu))])
    Bky = np.vstack([np.zeros((n, ny)), Bk])
    A = sla.block_diag(Ap, Ak) + Bpk @ Cv + Bky @ Cy
    B = Bpk @ Du + Bky @ Dy
    C, D = np.vstack([Cy, Cv]), np.vstack([Dy, Dv])
    return A, B, C, D


def ncf_margin(P, K, sign: int = +1) -> float:
    """Normalized coprime-factor stability margin b(P, K) = 1/‖[I; K](I − PK)⁻¹[I, P]‖∞.

    0 when the loop is unstable. sign = +1 for positive feedback (u = K y, this package),
    −1 for negative feedback (u = −K y, MATLAB's ``ncfmargin``). Equal to 1/‖[K; I](I −
    GK)⁻¹M⁻¹‖∞ of Eq. 10 since [M N] is co-inner.
    """
    H = four_block_matrices(P, K, sign)
    if np.max(np.linalg.eigvals(H[0]).real) >= 0:
        return 0.0
    return 1.0 / hinf_norm(H)


def left_graph(P):
    """The normalized left factors as one system [N M] (they share A + HC and its state),
    (A, B, C, D) arrays with n states and inputs [u, y] (:func:`left_factor_matrices`)."""
    Ah, Bn, H, Cr, Dn, Rmh = left_factor_matrices(P)
    return Ah, np.hstack([Bn, H]), Cr, np.hstack([Dn, Rmh])


def graph_difference_norm(g1, g2) -> float:
    """‖g1 − g2‖∞ of two (A, B, C, D) systems with the same inputs and outputs."""
    A1, B1, C1, D1 = g1
    A2, B2, C2, D2 = g2
    return hinf_norm((sla.block_diag(A1, A2), np.vstack([B1, B2]), np.hstack([C1, -C2]), D1 - D2))


def coprime_distance(P1, P2) -> float:
    """‖[N1 − N2, M1 − M2]‖∞ of Eq. 20, normalized left factors built the same way
    (from the filter Riccati equation) for both plants; a system of n1 + n2 states."""
    return graph_difference_norm(left_graph(P1), left_graph(P2))


def coprime_distance_response(P1, P2, w) -> np.ndarray:
    """σ̄([N1 − N2, M1 − M2](jω)) at each ω of ``w`` (rad/s), shape (W,): the pointwise
    value whose supremum is :func:`coprime_distance` (Eq. 20)."""
    w = np.asarray(w, dtype=float)
    return np.linalg.norm(_freqresp(left_graph(P1), w) - _freqresp(left_graph(P2), w), ord=2, axis=(1, 2))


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
            Cphi = -np.linalg.solve(spd_sqrt(Rs)[0], Bs.T @ X + Ds.T @ Cs)
        else:
            Cphi = np.zeros((m, 0))
        Dphi = spd_sqrt(Rs)[0]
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


def gap_metric(P1, P2, tol: float = 1e-6):
    """Gap δ(P1, P2) = max(δ⃗(P1, P2), δ⃗(P2, P1)) in [0, 1].

    Returns (gap, directed_12, directed_21). Each directed gap is exact to ``tol``.
    """
    d12 = directed_gap(P1, P2, tol)
    d21 = directed_gap(P2, P1, tol)
    return max(d12, d21), d12, d21


# ------------------------------------------------------------------------------ ν-gap
def _freq_grid(systems, n: int = 3000, lo: float = 1e-4, hi: float = 1e5):
    """Log grid on [lo, hi] rad/s plus the systems' modal frequencies inside it (numerically
    zero poles, e.g. integrators at 1e-17, add no frequency)."""
    w = list(np.logspace(np.log10(lo), np.log10(hi), n))
    for s in systems:
        for p in np.linalg.eigvals(s[0]) if s[0].size else []:
            r = abs(p)
            if r > 0:
                w.extend(r * np.array([0.98, 0.995, 1.0, 1.005, 1.02]))
                w.append(abs(p.imag))
    w = np.unique(np.array([x for x in w if lo <= x <= hi]))
    return w


def _freqresp(sys, w):
    """Frequency response of (A, B, C, D) at each ω of ``w`` (rad/s), shape (W, p, m): one
    batched solve of (jω I − A) X = B."""
    A, B, C, D = sys
    w = np.asarray(w, dtype=float)
    n = A.shape[0]
    if not n:
        return np.broadcast_to(D.astype(complex), (w.size, *D.shape)).copy()
    X = np.linalg.solve(1j * w[:, None, None] * np.eye(n) - A, np.broadcast_to(B.astype(complex), (w.size, *B.shape)))
    return D + C @ X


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

    return float(min(_sup_over_frequency(lambda x: chordal_distance(P1, P2, x, _symbols=(g1, p2t)), w), 1.0))


def chordal_distance(P1, P2, w, _symbols=None) -> np.ndarray:
    """Pointwise chordal distance κ(P1(jω), P2(jω)) = σ̄(G̃2(jω) G1(jω)) (G1 the right graph
    symbol of P1, G̃2 the left one of P2), in [0, 1], at each ω of ``w`` (rad/s), shape (W,).
    The ν-gap is its supremum when the winding condition holds."""
    g1, p2t = _symbols or (_graph_right(P1), _graph_left_perp(P2))
    w = np.asarray(w, dtype=float)
    return np.linalg.norm(_freqresp(p2t, w) @ _freqresp(g1, w), ord=2, axis=(1, 2))


def _sup_over_frequency(sigma, w) -> float:
    """sup over ω of a scalar function (a largest singular value) given as ``sigma(ω array)
    -> array``, from a grid ``w`` (rad/s, ascending) refined by bounded scalar search between
    the grid neighbours of its largest sample."""
    vals = sigma(w)
    i = int(np.argmax(vals))
    best = vals[i]
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    if hi > lo:
        r = minimize_scalar(lambda x: -float(sigma(np.array([np.exp(x)]))[0]), bounds=(np.log(lo), np.log(hi)),
                            method="bounded", options={"xatol": 1e-10})
        best = max(best, -r.fun)
    return float(best)


def ncf_additive_perturbation(G_nominal, G_true, w=None) -> float:
    """‖Δ_N‖∞ of Eqs. 22-24: G_true = M⁻¹(N + Δ_N) with (M, N) the normalized left factors
    of G_nominal, so Δ_N = M (G_true − G_nominal), the additive error ΔG seen by the
    numerator factor.

    Computed on the frequency axis (the product's state space keeps the poles of ΔG that M
    cancels, e.g. the rigid-body poles at 0 both plants share): σ̄(Δ_N(jω)) on ``w``
    (default: 3000 log points on 1e-4..1e5 rad/s plus both plants' modal frequencies), the
    peak refined by bounded scalar search (relative accuracy about 1e-6 on lightly damped
    peaks). Returns inf when Δ_N has a pole at ω = 0 that M does not cancel (σ̄ growing like
    1/ω: more than 3× from 1e-3 to 1e-4 rad/s), as with an integrating weight when the two
    plants' static gains differ. Both plants must have the same inputs and outputs.
    """
    gn, gt = _abcd(G_nominal), _abcd(G_true)
    if gn[3].shape != gt[3].shape:
        raise ParameterError(f"G_nominal is {gn[3].shape[0]}x{gn[3].shape[1]} but G_true is "
                             f"{gt[3].shape[0]}x{gt[3].shape[1]}")
    Ah, _, H, Cr, _, Rmh = left_factor_matrices(gn)
    m = (Ah, H, Cr, Rmh)  # the normalized left denominator M
    if w is None:
        w = _freq_grid([m, gn, gt])
    w = np.asarray(w, dtype=float)

    def sigma(x):
        return np.linalg.norm(_freqresp(m, x) @ (_freqresp(gt, x) - _freqresp(gn, x)), ord=2, axis=(1, 2))

    low = sigma(np.array([1e-4, 1e-3]))
    if low[0] > 3.0 * low[1]:
        return float("inf")
    return _sup_over_frequency(sigma, w)


#: Distances between plants a design-point selection can march with (Eq. 20's and two metrics).
DISTANCES = ("ncf", "gap", "nugap")


def plant_distance(P1, P2, kind: str = "ncf") -> float:
    """Distance between two plants: "ncf" = ‖[N1 − N2, M1 − M2]‖∞ (Eq. 20), "gap" = the
    gap metric, "nugap" = Vinnicombe's ν-gap (both in [0, 1])."""
    if kind == "ncf":
        return coprime_distance(P1, P2)
    if kind == "gap":
        return gap_metric(P1, P2)[0]
    if kind == "nugap":
        return nu_gap(P1, P2)
    raise ParameterError(f"distance must be one of {DISTANCES}, got {kind!r}")
