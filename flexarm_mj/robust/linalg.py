"""Small dense building blocks shared by the synthesis, the scheduling law and the
certificates: the SPD square root and the feedback interconnection of two state-space
systems."""

from __future__ import annotations

import numpy as np

from flexarm_mj.errors import NumericalError

__all__ = ["spd_sqrt", "closed_loop_matrix"]


def spd_sqrt(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P^{1/2}, P^{-1/2}) of a symmetric positive definite (n, n) matrix by
    eigendecomposition of its symmetric part (rounding can make P slightly non-symmetric).
    Raises NumericalError when P is not positive definite."""
    w, V = np.linalg.eigh(0.5 * (P + P.T))
    if w[0] <= 0:
        raise NumericalError(f"matrix is not positive definite (smallest eigenvalue {w[0]:.3g})")
    r = np.sqrt(w)
    return (V * r) @ V.T, (V / r) @ V.T


def closed_loop_matrix(plant, controller) -> np.ndarray:
    """State matrix of a plant (A, B, C) with a strictly proper controller (A_K, B_K, C_K)
    in positive feedback (u = C_K z, z' = A_K z + B_K y): [[A, B C_K], [B_K C, A_K]],
    shape (n + n_K, n + n_K). The same block form holds for discrete-time pairs
    (plant (Φ, Γ, C) and controller (Φ_K, Γ_K, C_K)) and for the observer-based controller
    (A_K = A + BF + LC, B_K = −L, C_K = F)."""
    A, B, C = plant
    AK, BK, CK = controller
    return np.block([[A, B @ CK], [BK @ C, AK]])
