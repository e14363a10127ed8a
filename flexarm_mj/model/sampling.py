"""Sampling of continuous-time linear systems through a zero-order hold, and the hat
functions that piecewise-linear torque corrections are built from."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["zoh", "hat_functions"]


def zoh(A: np.ndarray, B: np.ndarray, h: float):
    """Exact zero-order-hold discretisation (Φ, Γ) of x' = A x + B u over h seconds:
    [Φ Γ; 0 I] = expm([A B; 0 0] h)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = sla.expm(M * h)
    return E[:n, :n], E[:n, n:]


def hat_functions(t, knots: np.ndarray, knot_s: float) -> np.ndarray:
    """Hat functions of width 2·knot_s (s) centred on the knots (s), at times t (s; broadcast
    against the knots): with knots every knot_s, Σ c_j φ_j(t) interpolates c linearly."""
    return np.clip(1.0 - np.abs(t - knots) / knot_s, 0.0, None)
