"""Normalized coprime factors and the Glover–McFarlane central controller (Eqs. 12-17).

References: McFarlane & Glover, *Robust Controller Design Using Normalized Coprime Factor
Plant Descriptions* (1990); Skogestad & Postlethwaite, *Multivariable Feedback Control*,
2nd ed., Sec. 9.4 (Eqs. 9.61-9.87); Zhou, Doyle & Glover, *Robust and Optimal Control*,
Ch. 13 and 18.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla

from flexarm_mj.errors import NumericalError, ParameterError
from flexarm_mj.robust.linalg import spd_sqrt

try:  # python-control's SLICOT backend (a declared dependency); scipy's solver without it
    from slycot import sb02md
except ImportError:  # pragma: no cover
    sb02md = None

__all__ = ["RiccatiError", "left_ncf", "right_ncf", "normalized_coprime_factors",
           "gamma_min", "NCFSynthesis", "ncf_synthesis", "ncf_riccati", "shape_plant", "shape_matrices",
           "shaped_abcd", "left_factor_matrices"]


class RiccatiError(NumericalError):
    """A Riccati equation of the NCF problem has no stabilizing solution."""


def _static(D):
    D = np.atleast_2d(np.asarray(D, dtype=float))
    return control.ss(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D)


def _as_ss(G):
    """StateSpace from a StateSpace, TransferFunction, or constant matrix/scalar."""
    if isinstance(G, (control.StateSpace, control.TransferFunction)):
        return control.ss(G)
    return _static(G)


def _abcd(G):
    """(A, B, C, D) as float arrays from a StateSpace, TransferFunction, constant, or an
    (A, B, C) / (A, B, C, D) tuple of arrays (no StateSpace is built for those)."""
    if isinstance(G, tuple) and len(G) in (3, 4):
        A, B, C = (np.asarray(m, dtype=float) for m in G[:3])
        D = np.asarray(G[3], dtype=float) if len(G) == 4 else np.zeros((C.shape[0], B.shape[1]))
        return A, B, C, D
    G = _as_ss(G)
    if G.isdtime(strict=True):
        raise ParameterError("only continuous-time systems are supported")
    return (np.asarray(G.A, float), np.asarray(G.B, float), np.asarray(G.C, float),
            np.asarray(G.D, float))


def _pbh_fail(A, B, which: str, tol: float = 1e-9):
    """Eigenvalues λ with Re λ ≥ 0 at which [A − λI, B] (or its dual) loses rank."""
    bad = []
    n = A.shape[0]
    scale = max(1.0, np.linalg.norm(A, 2))
    for lam in np.linalg.eigvals(A):
        if lam.real < -1e-9 * scale:
            continue
        Mat = np.hstack([A - lam * np.eye(n), B]) if which == "ctrb" else np.vstack([A - lam * np.eye(n), B])
        s = np.linalg.svd(Mat, compute_uv=False)
        if s[-1] < tol * scale:  # rank n fails: λ is uncontrollable / unobservable
            bad.append(lam)
    return bad


def _care_schur(a, b, q, r):
    """aᵀX + Xa − X b r⁻¹ bᵀ X + q = 0 by SLICOT's SB02MD (Laub's Schur method on the 2n
    Hamiltonian, via slycot), or None when slycot is missing, the solve fails, or its
    residual exceeds 1e-6 ‖q‖ (it loses digits on badly scaled problems, e.g. outputs in mm,
    which scipy's balanced solver handles)."""
    if sb02md is None:
        return None
    g = b @ np.linalg.solve(r, b.T)
    try:
        X = sb02md(a.shape[0], a.copy(), g, q.copy(), "C", scal="G")[0]
    except ArithmeticError:
        return None
    res = a.T @ X + X @ a - X @ g @ X + q
    return X if np.linalg.norm(res) <= 1e-6 * max(np.linalg.norm(q), 1e-300) else None


def _care(a, b, q, r, s=None, name=""):
    """Stabilizing solution of aᵀX + Xa − (Xb + s) r⁻¹ (bᵀX + sᵀ) + q = 0, checked.

    Without a cross term, first :func:`_care_schur` (about 3× faster than scipy's balanced
    generalized-eigenvalue solver on these 10-24 state problems, and equal to it to 1e-12 on
    this package's designs); otherwise, or when it declines, scipy's solve_continuous_are."""
    try:
        X = _care_schur(a, b, q, r) if s is None else None
        if X is None:
            X = sla.solve_continuous_are(a, b, q, r, s=s)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        raise RiccatiError(f"the {name} Riccati equation has no stabilizing solution: {exc}") from None
    X = 0.5 * (X + X.T)
    s_ = np.zeros_like(b) if s is None else s
    K = np.linalg.solve(r, b.T @ X + s_.T)
    res = a.T @ X + X @ a - (X @ b + s_) @ K + q
    cl = np.linalg.eigvals(a - b @ K)
    scale = max(1.0, np.linalg.norm(q), np.linalg.norm(X) * np.linalg.norm(a))
    if not np.all(np.isfinite(X)) or np.max(cl.real) >= 0 or np.linalg.norm(res) > 1e-6 * scale:
        raise RiccatiError(
            f"the {name} Riccati equation has no stabilizing solution "
            f"(closed-loop spectral abscissa {np.max(cl.real):.3g}, residual {np.linalg.norm(res):.3g})")
    return X


def shape_plant(G, W1=None, W2=None) -> control.StateSpace:
    """Gs = W2 G W1 with a fixed state order [G's states, W1's, W2's]; G may have a
    feedthrough D (then Gs has D2 D D1).

    python-control's series products do not promise a state order; the scheduling law
    needs one, since it interpolates gains across plants in shared coordinates.
    """
    A, B, C, D = _abcd(G)
    m, p = B.shape[1], C.shape[0]
    w1 = _abcd(_static(np.eye(m)) if W1 is None else W1)
    w2 = _abcd(_static(np.eye(p)) if W2 is None else W2)
    return control.ss(*shaped_abcd((A, B, C, D), w1, w2))


def shaped_abcd(plant, W1, W2=None):
    """(A, B, C, D) of W2 G W1 as arrays, states [G's, W1's, W2's], for G = (A, B, C, D)
    and weights W1, W2 given as (A, B, C, D) arrays (W2 may be a static (p, p) matrix or
    None: identity). u -> W1 -> G -> W2:
    x1' = A1 x1 + B1 u, v = C1 x1 + D1 u; x' = A x + B v, y = C x + D v; x2' = A2 x2 + B2 y.
    """
    A, B, C, D = plant
    A1, B1, C1, D1 = W1
    if W2 is None:
        W2 = np.eye(C.shape[0])
    if isinstance(W2, np.ndarray):  # static: no states of its own
        A2 = B2 = C2 = None
        D2 = W2
    else:
        A2, B2, C2, D2 = W2
    n, n1 = A.shape[0], A1.shape[0]
    n2 = 0 if A2 is None else A2.shape[0]
    N = n + n1 + n2
    # Filled block by block (not stacked): the scheduler shapes a plant every control tick.
    As = np.zeros((N, N))
    As[:n, :n] = A
    As[:n, n:n + n1] = B @ C1
    As[n:n + n1, n:n + n1] = A1
    Bs = np.empty((N, B1.shape[1]))
    Bs[:n] = B @ D1
    Bs[n:n + n1] = B1
    Cs = np.empty((D2.shape[0], N))
    Cs[:, :n] = D2 @ C
    Cs[:, n:n + n1] = D2 @ D @ C1
    if n2:
        As[n + n1:, :n] = B2 @ C
        As[n + n1:, n:n + n1] = B2 @ D @ C1
        As[n + n1:, n + n1:] = A2
        Bs[n + n1:] = B2 @ D @ D1
        Cs[:, n + n1:] = C2
    return As, Bs, Cs, D2 @ D @ D1


def shape_matrices(plant, W1, W2=None):
    """(A, B, C) of W2 G W1 for a strictly proper G = (A, B, C): :func:`shaped_abcd`
    without the (zero) feedthrough, for the per-tick shaped plant of the scheduler."""
    A, B, C = plant
    return shaped_abcd((A, B, C, np.zeros((C.shape[0], B.shape[1]))), W1, W2)[:3]


def ncf_riccati(G, control: bool = True, filter: bool = True):
    """(X, Z) of Eq. 16 generalised to D ≠ 0 (Skogestad Eqs. 9.66-9.67); with
    ``control=False`` or ``filter=False`` that equation is not solved (None returned).

    With S = I + DᵀD, R = I + DDᵀ, A_r = A − B S⁻¹ Dᵀ C:
        control:  A_rᵀ X + X A_r − X B S⁻¹ Bᵀ X + Cᵀ R⁻¹ C = 0
        filter:   A_r Z + Z A_rᵀ − Z Cᵀ R⁻¹ C Z + B S⁻¹ Bᵀ = 0
    G: StateSpace or an (A, B, C[, D]) tuple of arrays.
    Raises:
        RiccatiError naming the equation, and why (not stabilizable / not detectable:
        the PBH test runs when a solve fails).
    """
    A, B, C, D = _abcd(G)
    if A.shape[0] == 0:
        return (np.zeros((0, 0)) if control else None), (np.zeros((0, 0)) if filter else None)
    S = np.eye(D.shape[1]) + D.T @ D
    R = np.eye(D.shape[0]) + D @ D.T
    Ar = A - B @ np.linalg.solve(S, D.T @ C)
    X = Z = None
    try:
        if control:
            X = _care(Ar, B, C.T @ np.linalg.solve(R, C), S, name="control (Eq. 16)")
        if filter:
            Z = _care(Ar.T, C.T, B @ np.linalg.solve(S, B.T), R, name="filter (Eq. 16)")
    except RiccatiError:
        bad = _pbh_fail(A, B, "ctrb") if control else []
        if bad:
            raise RiccatiError(f"control Riccati equation (Eq. 16): (A, B) is not stabilizable, "
                               f"uncontrollable modes at {np.round(bad, 6).tolist()}") from None
        bad = _pbh_fail(A, C, "obsv") if filter else []
        if bad:
            raise RiccatiError(f"filter Riccati equation (Eq. 16): (C, A) is not detectable, "
                               f"unobservable modes at {np.round(bad, 6).tolist()}") from None
        raise
    return X, Z


def left_factor_matrices(G):
    """The normalized left factors' matrices (A + HC, B + HD, H, R^{-1/2}C, R^{-1/2}D,
    R^{-1/2}) with H = −(B Dᵀ + Z Cᵀ) R⁻¹: N = [A + HC, B + HD; R^{-1/2}C, R^{-1/2}D],
    M = [A + HC, H; R^{-1/2}C, R^{-1/2}]; one filter Riccati solve, no StateSpace built.
    G: StateSpace or (A, B, C[, D]) arrays."""
    A, B, C, D = _abcd(G)
    _, Z = ncf_riccati((A, B, C, D), control=False)
    R = np.eye(D.shape[0]) + D @ D.T
    _, Rmh = spd_sqrt(R)
    H = -(B @ D.T + Z @ C.T) @ np.linalg.inv(R)
    return A + H @ C, B + H @ D, H, Rmh @ C, Rmh @ D, Rmh


def left_ncf(G):
    """Normalized left coprime factors G = M⁻¹N with M M* + N N* = I (Eqs. 5-6).

    Returns (M, N) as StateSpace (:func:`left_factor_matrices`).
    """
    Ah, Bn, H, Cr, Dn, Rmh = left_factor_matrices(G)
    return control.ss(Ah, H, Cr, Rmh), control.ss(Ah, Bn, Cr, Dn)


normalized_coprime_factors = left_ncf


def right_ncf(G):
    """Normalized right coprime factors G = N M⁻¹ with M*M + N*N = I.

    Returns (M, N): F = −S⁻¹(DᵀC + BᵀX), M = [A + BF, B S^{-1/2}; F, S^{-1/2}],
    N = [A + BF, B S^{-1/2}; C + DF, D S^{-1/2}].
    """
    A, B, C, D = _abcd(G)
    X, _ = ncf_riccati((A, B, C, D), filter=False)
    S = np.eye(D.shape[1]) + D.T @ D
    _, Smh = spd_sqrt(S)
    F = -np.linalg.solve(S, D.T @ C + B.T @ X)
    Af = A + B @ F
    M = control.ss(Af, B @ Smh, F, Smh)
    N = control.ss(Af, B @ Smh, C + D @ F, D @ Smh)
    return M, N


def gamma_min(G) -> float:
    """γ_min = 1/ε_max = √(1 + ρ(XZ)) (Eqs. 12-13), dimensionless, ≥ 1."""
    return _gamma_min_of(*ncf_riccati(G))


def _gamma_min_of(X, Z) -> float:
    """√(1 + ρ(XZ)) from the Riccati solutions of Eq. 16 (1 for a static plant)."""
    if X.size == 0:
        return 1.0
    return float(np.sqrt(1.0 + max(np.max(np.linalg.eigvals(X @ Z).real), 0.0)))


@dataclass(frozen=True)
class NCFSynthesis:
    """Result of :func:`ncf_synthesis` (cf. RobustAndOptimalControl.jl's glover_mcfarlane).

    Sign convention: for a strictly proper shaped plant, δu = F x̂,
    x̂' = A x̂ + B δu + L(C x̂ − δy) with A + BF, A + LC Hurwitz (Eq. 17); K∞ and K map δy
    to δu in *positive* feedback.

    Attributes:
        A, B, C, D: the shaped plant's matrices, (n, n), (n, m), (p, n), (p, m).
        F: state-feedback gain −S⁻¹(DᵀC + BᵀX), (m, n).  L: observer gain γ²W⁻ᵀZCᵀ, (n, p);
            None for the optimal controller (γ = γ_min), which has no observer form.
        X, Z: control and filter Riccati solutions of Eq. 16, (n, n).
        gamma: the γ used; gamma_min: the optimum; epsilon_max = 1/gamma_min.
        shaped: Gs = W2 G W1, states [G, W1, W2] (:func:`shape_plant`).  K_inf: controller for Gs.  K = W1 K∞ W2: for G.
        W1, W2: the weights (StateSpace; identity when not given).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    F: np.ndarray
    L: np.ndarray | None
    X: np.ndarray
    Z: np.ndarray
    gamma: float
    gamma_min: float
    shaped: control.StateSpace
    K_inf: control.StateSpace
    K: control.StateSpace
    W1: control.StateSpace
    W2: control.StateSpace

    @property
    def epsilon_max(self) -> float:
        return 1.0 / self.gamma_min

    @property
    def observer_form(self) -> bool:
        """True when the controller is the observer of Eq. 17 (D = 0 and γ > γ_min), the
        form the scheduling laws interpolate."""
        return self.L is not None and not np.any(self.D)


def _descriptor_to_ss(E, A, B, C, D, rtol: float = 1e-9):
    """A proper descriptor system E ξ' = A ξ + B y, u = C ξ + D y as (A, B, C, D):
    singular directions of E (the optimal controller's, where W = (1 − γ²)I + XZ loses rank)
    are algebraic equations, eliminated (their A block must be invertible: no impulsive modes)."""
    U, s, Vt = np.linalg.svd(E)
    r = int(np.sum(s > rtol * s[0]))
    At, Bt, Ct = U.T @ A @ Vt.T, U.T @ B, C @ Vt.T
    A11, B1, C1 = At[:r, :r], Bt[:r], Ct[:, :r]
    if r < E.shape[0]:
        A12, A21, A22 = At[:r, r:], At[r:, :r], At[r:, r:]
        try:
            X21, XB = np.linalg.solve(A22, A21), np.linalg.solve(A22, Bt[r:])
        except np.linalg.LinAlgError:
            raise NumericalError("the optimal NCF controller's descriptor form is impulsive "
                                 "(its algebraic block is singular)") from None
        A11, B1 = A11 - A12 @ X21, B1 - A12 @ XB
        C1, D = C1 - Ct[:, r:] @ X21, D - Ct[:, r:] @ XB
    Sinv = 1.0 / s[:r]
    return Sinv[:, None] * A11, Sinv[:, None] * B1, C1, D


def ncf_synthesis(G, W1=None, W2=None, gamma: float | None = None, factor: float = 1.1) -> NCFSynthesis:
    """Glover–McFarlane loop-shaping design with the explicit central controller (Eqs. 14-17),
    for shaped plants with or without feedthrough.

    With S = I + DᵀD, X, Z of :func:`ncf_riccati`, F = −S⁻¹(DᵀC + BᵀX) and
    W = (1 − γ²)I + XZ, the central controller (McFarlane & Glover, IEEE TAC 37(6), 1992;
    Skogestad & Postlethwaite Eq. 9.87), in positive feedback, is the descriptor system
        Wᵀ ξ' = (Wᵀ(A + BF) + γ² Z Cᵀ(C + DF)) ξ + γ² Z Cᵀ y,   u = −BᵀX ξ − Dᵀ y
    (ξ the negated state of the textbook's form): for γ > γ_min, K∞ = [A + BF + L(C + DF),
    −L; −BᵀX, −Dᵀ] with L = γ² W⁻ᵀ Z Cᵀ, which for D = 0 is Eq. 17's observer; for
    γ = γ_min (``factor=1``) W is singular and the optimal controller has fewer states, as
    SLICOT's SB10ID returns it.

    Args:
        G: plant, StateSpace (p outputs, m inputs); a feedthrough D is allowed.
        W1: precompensator (m × m), W2: postcompensator (p × p); identity when None.
        gamma: absolute γ (the paper uses 4.6); must be ≥ γ_min of Gs = W2 G W1.
        factor: γ = factor · γ_min when gamma is None; ≥ 1 (1: the optimal controller).
    Returns:
        NCFSynthesis; K = W1 K∞ W2.
    Raises:
        ParameterError: γ < γ_min (the message gives γ_min) or factor < 1.
        RiccatiError: a Riccati equation has no stabilizing solution (it says which).
    """
    G = control.ss(G)
    W1 = _static(np.eye(G.ninputs)) if W1 is None else _as_ss(W1)
    W2 = _static(np.eye(G.noutputs)) if W2 is None else _as_ss(W2)
    Gs = shape_plant(G, W1, W2)
    A, B, C, D = _abcd(Gs)
    X, Z = ncf_riccati(Gs)
    gmin = _gamma_min_of(X, Z)
    if gamma is None:
        if not factor >= 1.0:
            raise ParameterError(f"factor must be >= 1 (γ = factor·γ_min; 1 gives the optimal "
                                 f"controller), got {factor!r}")
        gamma = factor * gmin
    elif not gamma >= gmin:
        raise ParameterError(f"gamma = {gamma:.6g} must be at least gamma_min = {gmin:.6g} of the shaped plant")
    n = A.shape[0]
    S = np.eye(D.shape[1]) + D.T @ D
    F = -np.linalg.solve(S, D.T @ C + B.T @ X)
    W = (1.0 - gamma**2) * np.eye(n) + X @ Z  # Eq. 15
    ZC = gamma**2 * Z @ C.T
    optimal = gamma <= gmin * (1.0 + 1e-9)  # W = (1 − γ²)I + XZ singular: no observer form
    if optimal:
        L = None
        Ak, Bk, Ck, Dk = _descriptor_to_ss(W.T, W.T @ (A + B @ F) + ZC @ (C + D @ F), -ZC,
                                           -B.T @ X, -D.T)
    else:
        L = np.linalg.solve(W.T, ZC)
        Ak, Bk, Ck, Dk = A + B @ F + L @ (C + D @ F), -L, -B.T @ X, -D.T
    K_inf = control.ss(Ak, Bk, Ck, Dk)
    K = control.ss(W1 * K_inf * W2)
    return NCFSynthesis(A=A, B=B, C=C, D=D, F=F, L=L, X=X, Z=Z, gamma=float(gamma), gamma_min=gmin,
                        shaped=Gs, K_inf=K_inf, K=K, W1=W1, W2=W2)
