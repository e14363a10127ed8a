"""Clamped-free Euler–Bernoulli beam modes and the modal integrals the arm model needs.

Mode j (1-based) of a beam of length l:

    φ_j(x) = cosh(β x) − cos(β x) − σ_j (sinh(β x) − sin(β x)),
    σ_j = (cosh βl + cos βl) / (sinh βl + sin βl),

with β_j l the j-th root of cos β cosh β = −1. This normalisation gives ∫₀ˡ φ_j² dx = l
and |φ_j(l)| = 2 (Blevins, *Formulas for Natural Frequency and Mode Shape*, Table 8-1).
Natural frequency ω_j = (β_j l)² √(EI / (ρ l⁴)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.optimize import brentq

from flexarm_mj.errors import ParameterError
from flexarm_mj.model.params import LinkParams

__all__ = [
    "clamped_free_root", "mode_shape", "ModalData", "modal_data",
    "modal_integrals_quadrature", "beam_frequencies",
]


def _char(b: float) -> float:
    # cos β cosh β + 1, scaled by 1/cosh β so that it stays O(1) for large β.
    return math.cos(b) + 1.0 / math.cosh(b)


@cache
def clamped_free_root(j: int) -> float:
    """β_j l, the j-th positive root of cos β cosh β = −1 (j = 1, 2, ...), to ~1e-14."""
    if j < 1:
        raise ParameterError(f"mode index j must be >= 1, got {j}")
    # cos β + sech β is monotone on each ((j-1)π, jπ) and changes sign there exactly once.
    lo, hi = max((j - 1) * math.pi, 1.0), j * math.pi
    return brentq(_char, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)


def _sigma(bl: float) -> float:
    return (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))


def mode_shape(j: int, x, length: float = 1.0, derivative: int = 0):
    """φ_j(x) and its derivatives (0, 1 or 2) on a beam of the given length.

    Args:
        j: mode index, 1-based.
        x: positions along the beam, m (array-like, shape (...)).
        length: beam length l, m.
        derivative: 0 for φ, 1 for φ' (1/m), 2 for φ'' (1/m²).
    Returns:
        array of the same shape as x.
    """
    if derivative not in (0, 1, 2):
        raise ParameterError(f"derivative must be 0, 1 or 2, got {derivative}")
    bl = clamped_free_root(j)
    b = bl / length
    s = _sigma(bl)
    bx = b * np.asarray(x, dtype=float)
    ch, sh, c, sn = np.cosh(bx), np.sinh(bx), np.cos(bx), np.sin(bx)
    if derivative == 0:
        return ch - c - s * (sh - sn)
    if derivative == 1:
        return b * (sh + sn - s * (ch - c))
    return b * b * (ch + c - s * (sh + sn))


@dataclass(frozen=True)
class ModalData:
    """Modal integrals of the first n clamped-free modes of one link (shapes (n,) or (n, n)).

    Attributes:
        length: l, m. rho: ρ, kg/m. EI: N m².
        beta_l: β_j l, dimensionless.
        omega: clamped-free natural frequencies, rad/s.
        tip: φ_j(l), dimensionless (= ±2).
        tip_slope: φ_j'(l), 1/m.
        int_phi: ∫ φ_j dx, m.
        int_x_phi: ∫ x φ_j dx, m².
        int_phi_phi: ∫ φ_j φ_k dx, m (= l I).
        stiffness: EI ∫ φ_j'' φ_k'' dx, N m (= EI (β l)⁴ / l³ on the diagonal).
    """

    length: float
    rho: float
    EI: float
    beta_l: np.ndarray
    omega: np.ndarray
    tip: np.ndarray
    tip_slope: np.ndarray
    int_phi: np.ndarray
    int_x_phi: np.ndarray
    int_phi_phi: np.ndarray
    stiffness: np.ndarray


def modal_data(link: LinkParams, n: int) -> ModalData:
    """Modal integrals of the link's first n modes, in closed form.

    With β = β_j l / l and σ_j as in the module docstring (integrate φ and xφ termwise and
    use cos βl cosh βl = −1): ∫φ dx = 2σ/β, ∫xφ dx = 2/β², ∫φ_jφ_k dx = l δ_jk,
    EI∫φ_j''φ_k'' dx = EI (β_j l)⁴/l³ δ_jk. :func:`modal_integrals_quadrature` checks them.
    """
    l = link.length
    bl = np.array([clamped_free_root(j) for j in range(1, n + 1)])
    b = bl / l
    sigma = np.array([_sigma(v) for v in bl])
    return ModalData(
        length=l,
        rho=link.rho,
        EI=link.EI,
        beta_l=bl,
        omega=bl**2 * math.sqrt(link.EI / (link.rho * l**4)),
        tip=np.array([mode_shape(j, l, l) for j in range(1, n + 1)], dtype=float),
        tip_slope=np.array([mode_shape(j, l, l, 1) for j in range(1, n + 1)], dtype=float),
        int_phi=2.0 * sigma / b,
        int_x_phi=2.0 / b**2,
        int_phi_phi=l * np.eye(n),
        stiffness=np.diag(link.EI * bl**4 / l**3),
    )


def modal_integrals_quadrature(link: LinkParams, n: int, quad_points: int = 64) -> dict:
    """The same integrals by Gauss–Legendre quadrature (64 points: ~1e-13 for 4 modes)."""
    l = link.length
    xg, wg = np.polynomial.legendre.leggauss(quad_points)
    x = 0.5 * l * (xg + 1.0)
    w = 0.5 * l * wg
    phi = np.array([mode_shape(j, x, l) for j in range(1, n + 1)])
    ddphi = np.array([mode_shape(j, x, l, 2) for j in range(1, n + 1)])
    return {
        "int_phi": phi @ w,
        "int_x_phi": phi @ (w * x),
        "int_phi_phi": (phi * w) @ phi.T,
        "stiffness": link.EI * (ddphi * w) @ ddphi.T,
    }


def beam_frequencies(link: LinkParams, n: int) -> np.ndarray:
    """First n clamped-free natural frequencies of the link, rad/s, shape (n,)."""
    bl = np.array([clamped_free_root(j) for j in range(1, n + 1)])
    return bl**2 * math.sqrt(link.EI / (link.rho * link.length**4))
