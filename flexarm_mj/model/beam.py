"""Clamped-free Euler–Bernoulli beam modes and the modal integrals the arm model needs.

Mode j (1-based) of a beam of length l:

    φ_j(x) = cosh(β x) − cos(β x) − σ_j (sinh(β x) − sin(β x)),
    σ_j = (cosh βl + cos βl) / (sinh βl + sin βl),

with β_j l the j-th root of cos β cosh β = −1. This normalisation gives ∫₀ˡ φ_j² dx = l
and |φ_j(l)| = 2 (Blevins, *Formulas for Natural Frequency and Mode Shape*, Table 8-1).
Natural frequency ω_j = (β_j l)² √(EI / (ρ l⁴)).

Static correction. Clamped-free modes have no curvature at the free end, so a moment M
applied there (link 1 carries the elbow motor's reaction) reaches the retained modes only
through a slowly converging series: the tip slope per unit moment, Σ φ_j'(l)²/k_j, is
0.61 / 0.80 / 0.87 of the beam's l/EI with 1 / 2 / 3 modes. The basis "static-correction"
keeps the first n − 1 modes and replaces the n-th by the beam's static shape under a tip
moment, ψ(x) = x², made mass-orthogonal to them (modal truncation augmentation: Dickens,
Nakagawa and Wittbrodt, *Computers & Structures* 62 (1997) 985–998):

    χ = s (ψ − Σ_j c_j φ_j),   c_j = ∫ψ φ_j dx / l = 2 φ_j'(l) / (β_j⁴ l),

with s such that ∫χ² dx = l. (∫x² φ_j dx = 2 φ_j'(l)/β_j⁴: integrate φ_j'''' = β_j⁴ φ_j
against x² by parts, with φ_j(0) = φ_j'(0) = φ_j''(l) = φ_j'''(l) = 0.) This is the
Rayleigh–Ritz basis of span{φ_1..φ_{n−1}, ψ}: the φ_j, exact modes, are Ritz vectors of it
and keep their frequencies, and χ, stiffness-orthogonal to them as well, gets its Rayleigh
quotient ω_χ² = EI ∫χ''² dx / (ρ l). As ψ is the exact static deflection under a tip moment,
such a link's tip-moment compliance is the beam's l/EI for every n ≥ 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.optimize import brentq

from flexarm_mj.constants import MODE_BASES, MODE_BASIS_MIN_MODES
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
    """Modal integrals of the n assumed shapes of one link (shapes (n,) or (n, n)): the first
    n clamped-free modes, or with ``basis`` "static-correction" the first n − 1 and the
    static correction χ (module docstring). Either way ∫φ_jφ_k dx = l δ_jk and the stiffness
    is diagonal, which the arm model relies on.

    Attributes:
        length: l, m. rho: ρ, kg/m. EI: N m².
        beta_l: β_j l of the clamped-free modes among the shapes, dimensionless (n or n − 1).
        omega: the shapes' frequencies as modes of the single clamped-free link, rad/s
            (χ's: its Rayleigh quotient).
        tip: φ_j(l), dimensionless (= ±2 for the clamped-free modes).
        tip_slope: φ_j'(l), 1/m.
        int_phi: ∫ φ_j dx, m.
        int_x_phi: ∫ x φ_j dx, m².
        int_phi_phi: ∫ φ_j φ_k dx, m (= l I).
        stiffness: EI ∫ φ_j'' φ_k'' dx, N m (= EI (β l)⁴ / l³ on the diagonal).
        basis: "clamped-free" or "static-correction" (constants.MODE_BASES).
        correction: (s, c_1..c_{n−1}) of χ (s in 1/m², the c_j in m²); () for the
            clamped-free basis.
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
    basis: str = "clamped-free"
    correction: tuple = ()

    def shapes(self, x, derivative: int = 0) -> np.ndarray:
        """The n shapes at positions x (m, array-like of k values), or their first (1/m) or
        second (1/m²) derivative: shape (n, k)."""
        x = np.atleast_1d(np.asarray(x, dtype=float)).ravel()
        kept = self.beta_l.size
        out = np.array([mode_shape(j, x, self.length, derivative) for j in range(1, kept + 1)]).reshape(kept, x.size)
        if not self.correction:
            return out
        s, c = self.correction[0], np.asarray(self.correction[1:])
        psi = (x * x, 2.0 * x, np.full_like(x, 2.0))[derivative]
        return np.vstack([out, s * (psi - c @ out)])


def modal_data(link: LinkParams, n: int, basis: str = "clamped-free") -> ModalData:
    """Modal integrals of the link's n assumed shapes (see :class:`ModalData`), in closed form.

    With β = β_j l / l and σ_j as in the module docstring (integrate φ and xφ termwise and
    use cos βl cosh βl = −1): ∫φ dx = 2σ/β, ∫xφ dx = 2/β², ∫φ_jφ_k dx = l δ_jk,
    EI∫φ_j''φ_k'' dx = EI (β_j l)⁴/l³ δ_jk; χ's from ψ = x² and the c_j of the module
    docstring (∫ψ''φ_j'' dx = β_j⁴ l c_j by the same integration by parts, so
    EI∫χ''² dx = s² EI (4 l − l Σ_j β_j⁴ c_j²)). :func:`modal_integrals_quadrature` checks them.

    Raises:
        ParameterError: an unknown basis, or "static-correction" with n < 2.
    """
    if basis not in MODE_BASES:
        raise ParameterError(f"mode basis must be one of {MODE_BASES}, got {basis!r}")
    if n < MODE_BASIS_MIN_MODES[basis]:
        raise ParameterError(f"the static-correction basis needs n_modes >= 2 (n − 1 clamped-free modes and "
                             f"the correction; allowed 2..4), got {n}")
    l, EI, rho = link.length, link.EI, link.rho
    kept = n if basis == "clamped-free" else n - 1
    bl = np.array([clamped_free_root(j) for j in range(1, kept + 1)])
    b = bl / l
    sigma = np.array([_sigma(v) for v in bl])
    tip = np.array([mode_shape(j, l, l) for j in range(1, kept + 1)], dtype=float)
    slope = np.array([mode_shape(j, l, l, 1) for j in range(1, kept + 1)], dtype=float)
    int_phi, int_x_phi, k = 2.0 * sigma / b, 2.0 / b**2, EI * bl**4 / l**3
    correction = ()
    if basis == "static-correction":
        c = 2.0 * slope / (b**4 * l)
        s = math.sqrt(l / (l**5 / 5 - l * float(c @ c)))  # ∫χ² = s² (∫ψ² − l Σ c_j²) = l
        tip = np.append(tip, s * (l * l - c @ tip))
        slope = np.append(slope, s * (2 * l - c @ slope))
        int_phi = np.append(int_phi, s * (l**3 / 3 - c @ int_phi))
        int_x_phi = np.append(int_x_phi, s * (l**4 / 4 - c @ int_x_phi))
        k = np.append(k, s * s * EI * (4 * l - l * float(b**4 @ c**2)))
        correction = (s, *c.tolist())
    return ModalData(
        length=l,
        rho=rho,
        EI=EI,
        beta_l=bl,
        omega=np.sqrt(k / (rho * l)),
        tip=tip,
        tip_slope=slope,
        int_phi=int_phi,
        int_x_phi=int_x_phi,
        int_phi_phi=l * np.eye(n),
        stiffness=np.diag(k),
        basis=basis,
        correction=correction,
    )


def modal_integrals_quadrature(link: LinkParams, n: int, quad_points: int = 64,
                               basis: str = "clamped-free") -> dict:
    """The same integrals by Gauss–Legendre quadrature of the shapes (64 points: ~1e-13 for
    4 modes), with the tip values and slopes read off the shapes."""
    l = link.length
    xg, wg = np.polynomial.legendre.leggauss(quad_points)
    x = 0.5 * l * (xg + 1.0)
    w = 0.5 * l * wg
    md = modal_data(link, n, basis)
    phi, ddphi = md.shapes(x), md.shapes(x, 2)
    return {
        "int_phi": phi @ w,
        "int_x_phi": phi @ (w * x),
        "int_phi_phi": (phi * w) @ phi.T,
        "stiffness": link.EI * (ddphi * w) @ ddphi.T,
        "tip": md.shapes(l)[:, 0],
        "tip_slope": md.shapes(l, 1)[:, 0],
    }


def beam_frequencies(link: LinkParams, n: int) -> np.ndarray:
    """First n clamped-free natural frequencies of the link, rad/s, shape (n,)."""
    bl = np.array([clamped_free_root(j) for j in range(1, n + 1)])
    return bl**2 * math.sqrt(link.EI / (link.rho * link.length**4))
