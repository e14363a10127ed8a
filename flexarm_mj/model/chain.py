"""A geometrically exact design model of the arm: a planar hinge chain (finite-segment method).

Each link of length l is cut into N rigid segments in the midpoint ("rigid finite element")
layout: a half segment dl/2 clamped to the hub, N bending hinges at x_i = (i + ½) dl with
rotational springs k = EI/dl, N − 1 full segments between them and a tip half segment
(Wittbrodt, Adamiec-Wójcik & Wojciech, *Dynamics of Flexible Multibody Systems: Rigid
Finite Element Method*, Springer 2006, Ch. 3). Unlike the assumed-modes arm
(:mod:`flexarm_mj.model.arm`), nothing is linearised in the deflection: the segments'
absolute angles and positions are exact, so foreshortening and centrifugal stiffening come
out of the kinematics at any deflection. Damping is stiffness-proportional in the hinges,
c = β k with β = 2ζ/ω₁ (ω₁ the link's clamped-free first frequency), the only damping a
diagonal hinge law can give (every mode's ζ grows as ω/ω₁; ``ArmParams.damping_model`` is
not used).

The chain is the design model's own resolution (``segments``, typically 4-8 per link), not
the MuJoCo evaluation plant's: its code is independent of MuJoCo (Kane's equations for a
serial planar chain, compiled) and is checked against closed forms and the MuJoCo chain
(tests/model/test_chain.py).

Coordinates q = [θ1, φ1_1..φ1_N, θ2, φ2_1..φ2_N] (rad): the actuated joints and each link's
hinge angles; θ2 is measured from link 1's tip tangent, as the plants' elbow encoder reads
it. Dynamics: M(q) q̈ + h(q, q̇) + K q + D q̇ = S u, with S placing the two joint torques.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from flexarm_mj.constants import DEFAULT_CHAIN_SEGMENTS, MAX_CHAIN_SEGMENTS
from flexarm_mj.errors import ParameterError, SimulationDiverged, require_int
from flexarm_mj.model.beam import clamped_free_root
from flexarm_mj.model.params import ArmParams

__all__ = ["HingeChain"]


@njit(cache=True)
def _kinematics(q, d, c):
    """Absolute angles α (B,), joint positions P (B, 2) and centres of mass C (B, 2)."""
    nb = q.shape[0]
    alpha = np.cumsum(q)
    P = np.zeros((nb, 2))
    C = np.zeros((nb, 2))
    for b in range(nb):
        if b > 0:
            P[b, 0] = P[b - 1, 0] + d[b] * math.cos(alpha[b - 1])
            P[b, 1] = P[b - 1, 1] + d[b] * math.sin(alpha[b - 1])
        C[b, 0] = P[b, 0] + c[b] * math.cos(alpha[b])
        C[b, 1] = P[b, 1] + c[b] * math.sin(alpha[b])
    return alpha, P, C


@njit(cache=True)
def _mass_and_bias(q, qd, d, c, m, inertia):
    """M(q) (B, B) and the velocity-product forces h(q, q̇) (B,) by Kane's equations: body
    b's centre of mass has the partial velocities ẑ × (C_b − P_j) for joints j ≤ b and the
    velocity-product acceleration −Σ_{k≤b} d_k ω_{k−1}² e(α_{k−1}) − c_b ω_b² e(α_b)."""
    nb = q.shape[0]
    alpha, P, C = _kinematics(q, d, c)
    w = np.cumsum(qd)
    M = np.zeros((nb, nb))
    h = np.zeros(nb)
    ax, ay = 0.0, 0.0
    for b in range(nb):
        if b > 0:
            ax -= d[b] * w[b - 1] ** 2 * math.cos(alpha[b - 1])
            ay -= d[b] * w[b - 1] ** 2 * math.sin(alpha[b - 1])
        a0x = ax - c[b] * w[b] ** 2 * math.cos(alpha[b])
        a0y = ay - c[b] * w[b] ** 2 * math.sin(alpha[b])
        for i in range(b + 1):
            jix, jiy = -(C[b, 1] - P[i, 1]), C[b, 0] - P[i, 0]
            h[i] += m[b] * (jix * a0x + jiy * a0y)
            for j in range(i + 1):
                jjx, jjy = -(C[b, 1] - P[j, 1]), C[b, 0] - P[j, 0]
                v = m[b] * (jix * jjx + jiy * jjy) + inertia[b]
                M[i, j] += v
                if i != j:
                    M[j, i] += v
    return M, h


@njit(cache=True)
def _rates(x, tau, d, c, m, inertia, k, damp):
    """ẋ = [q̇; q̈] of the chain with generalized forces tau (B,)."""
    nb = d.shape[0]
    q, qd = x[:nb], x[nb:]
    M, h = _mass_and_bias(q, qd, d, c, m, inertia)
    out = np.empty(2 * nb)
    out[:nb] = qd
    out[nb:] = np.linalg.solve(M, tau - h - k * q - damp * qd)
    return out


@njit(cache=True)
def _simulate(x0, u, dt, substeps, joints, d, c, m, inertia, k, damp):
    """(states (K + 1, 2B), periods done) under torques u (K, 2) N m held for dt s each, RK4
    with ``substeps`` steps per period; joints: the coordinates the two torques act on. Stops
    at the first period whose state is not finite or whose hinges turn beyond ±π."""
    nb = d.shape[0]
    X = np.full((u.shape[0] + 1, 2 * nb), np.nan)
    X[0] = x0
    x = x0.copy()
    h = dt / substeps
    tau = np.zeros(nb)
    hinge = k > 0  # the bending hinges (the actuated joints turn freely)
    for n in range(u.shape[0]):
        tau[joints[0]] = u[n, 0]
        tau[joints[1]] = u[n, 1]
        for _ in range(substeps):
            k1 = _rates(x, tau, d, c, m, inertia, k, damp)
            k2 = _rates(x + 0.5 * h * k1, tau, d, c, m, inertia, k, damp)
            k3 = _rates(x + 0.5 * h * k2, tau, d, c, m, inertia, k, damp)
            k4 = _rates(x + h * k3, tau, d, c, m, inertia, k, damp)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(x)) or np.max(np.abs(x[:nb][hinge])) > math.pi:
            return X, n
        X[n + 1] = x
    return X, u.shape[0]


@njit(cache=True)
def _tips(Q, d, c, tip_len):
    """Tip positions (T, 2) m of the coordinates Q (T, B)."""
    out = np.empty((Q.shape[0], 2))
    for n in range(Q.shape[0]):
        alpha, P, _ = _kinematics(Q[n], d, c)
        last = Q.shape[1] - 1
        out[n, 0] = P[last, 0] + tip_len * math.cos(alpha[last])
        out[n, 1] = P[last, 1] + tip_len * math.sin(alpha[last])
    return out


@dataclass(frozen=True)
class _Body:
    offset: float  # from the parent's joint to this body's joint, along the parent's x, m
    com: float  # from this body's joint to its centre of mass, m
    mass: float  # kg
    inertia: float  # about the centre of mass, kg m²
    stiffness: float  # of this body's joint, N m/rad (0: an actuated joint)
    damping: float  # N m s/rad


def _link_bodies(link, segments: int, zeta: float, offset: float, j_root: float, m_tip: float,
                 j_tip: float) -> list[_Body]:
    """The N + 1 bodies of one link: the clamped root half segment (with the hub inertia),
    N − 1 full segments and the tip half segment (with the tip mass and inertia)."""
    dl = link.length / segments
    k = link.EI / dl
    w1 = clamped_free_root(1) ** 2 * math.sqrt(link.EI / (link.rho * link.length**4))
    beta = 2.0 * zeta / w1
    bodies = [_Body(offset, dl / 4, link.rho * dl / 2, link.rho * (dl / 2) ** 3 / 12 + j_root, 0.0, 0.0)]
    for i in range(1, segments + 1):
        seg = dl / 2 if i == segments else dl
        m, cx, izz = link.rho * seg, seg / 2, link.rho * seg**3 / 12
        if i == segments and m_tip > 0:  # the tip mass at the segment's end, about the joint COM
            mt = m + m_tip
            cc = (m * cx + m_tip * seg) / mt
            izz, m, cx = izz + m * (cx - cc) ** 2 + m_tip * (seg - cc) ** 2, mt, cc
        bodies.append(_Body(dl / 2 if i == 1 else dl, cx, m, izz + (j_tip if i == segments else 0.0), k, beta * k))
    return bodies


class HingeChain:
    """The arm as a planar hinge chain with ``segments`` rigid segments per link.

    Args:
        params: the arm (its ``n_modes``, ``mode_basis`` and ``damping_model`` are not used).
        segments: N per link, 2..MAX_CHAIN_SEGMENTS (default: the flexible feed-forward's).
    """

    def __init__(self, params: ArmParams, segments: int = DEFAULT_CHAIN_SEGMENTS):
        if not isinstance(params, ArmParams):
            raise ParameterError(f"HingeChain params must be an ArmParams, got {type(params).__name__}")
        self.segments = require_int("HingeChain.segments", segments, 2, MAX_CHAIN_SEGMENTS)
        self.params = params
        p = params
        l1, l2 = p.link1, p.link2
        bodies = _link_bodies(l1, segments, p.damping_ratio, 0.0, p.hub1_inertia, p.elbow_mass, p.elbow_inertia)
        bodies += _link_bodies(l2, segments, p.damping_ratio, l1.length / segments / 2, p.hub2_inertia,
                               p.payload_mass, p.payload_inertia)
        arr = lambda name: np.array([getattr(b, name) for b in bodies], dtype=float)  # noqa: E731
        self._d, self._c, self._m, self._I = arr("offset"), arr("com"), arr("mass"), arr("inertia")
        self._k, self._damp = arr("stiffness"), arr("damping")
        self._tip_len = l2.length / segments / 2
        #: Indices of θ1 and θ2 in q.
        self.joints = np.array([0, segments + 1])
        self.nq = len(bodies)

    def _args(self):
        return self._d, self._c, self._m, self._I, self._k, self._damp

    def rest(self, theta) -> np.ndarray:
        """The state x = [q; q̇] (2 nq,) at rest with straight links and joints θ (2,) rad."""
        x = np.zeros(2 * self.nq)
        x[self.joints] = theta
        return x

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), (nq, nq) kg m²."""
        return _mass_and_bias(np.asarray(q, dtype=float), np.zeros(self.nq), self._d, self._c, self._m, self._I)[0]

    @cached_property
    def stiffness(self) -> np.ndarray:
        """K = diag(k), (nq, nq) N m/rad (zero at the actuated joints)."""
        return np.diag(self._k)

    def accelerations(self, q, qd, tau) -> np.ndarray:
        """q̈ (nq,) rad/s² at (q, q̇) under generalized forces tau (nq,) N m (external loads
        included: a moment M on body b is M on every coordinate up to b's)."""
        x = np.concatenate([np.asarray(q, dtype=float), np.asarray(qd, dtype=float)])
        return _rates(x, np.asarray(tau, dtype=float), *self._args())[self.nq:]

    def rates(self, x, u) -> np.ndarray:
        """ẋ (2 nq,) at state x with joint torques u (2,) N m."""
        tau = np.zeros(self.nq)
        tau[self.joints] = u
        return _rates(np.asarray(x, dtype=float), tau, *self._args())

    @cached_property
    def fastest_rate(self) -> float:
        """Largest |λ| of the chain linearised at rest with its damping, 1/s: the stiffness-
        proportional damping makes the highest hinge modes overdamped and fast, and they,
        not the highest frequency, bound the RK4 step."""
        M = self.mass_matrix(np.zeros(self.nq))
        n = self.nq
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.linalg.solve(M, self.stiffness), -np.linalg.solve(M, np.diag(self._damp))]])
        return float(np.abs(np.linalg.eigvals(A)).max())

    def substeps(self, dt: float) -> int:
        """RK4 steps per period dt (s) that keep |λ|h ≤ 1.5 for every eigenvalue at rest
        (RK4's stability region reaches 2.78 on the real axis and 2.83 on the imaginary)."""
        return max(1, math.ceil(self.fastest_rate * dt / 1.5))

    def simulate(self, x0, u, dt: float, substeps: int | None = None) -> np.ndarray:
        """States (K + 1, 2 nq) from x0 under torques u (K, 2) N m, each held dt s (RK4 with
        ``substeps`` steps per period; None: :meth:`substeps`). Raises SimulationDiverged (the
        time from x0, s) when the state leaves finite values or a hinge turns beyond ±π."""
        u = np.ascontiguousarray(u, dtype=float).reshape(-1, 2)
        n = self.substeps(dt) if substeps is None else int(substeps)
        X, done = _simulate(np.asarray(x0, dtype=float), u, float(dt), n, self.joints, *self._args())
        if done < u.shape[0]:
            raise SimulationDiverged(done * dt, f"the hinge chain's state left finite values or a hinge turned "
                                                f"beyond ±π (period {done} of {u.shape[0]} from its start)")
        return X

    def tip(self, Q) -> np.ndarray:
        """Tip positions (T, 2) m of coordinates Q (T, nq) (or one (nq,) -> (1, 2))."""
        return _tips(np.atleast_2d(np.asarray(Q, dtype=float)), self._d, self._c, self._tip_len)

    def sensors(self, X) -> np.ndarray:
        """The plants' six sensors (T, 6) of states X (T, 2 nq): tip x, y (m), θ1, θ2 (rad),
        their rates (rad/s)."""
        X = np.atleast_2d(X)
        return np.hstack([self.tip(X[:, :self.nq]), X[:, self.joints], X[:, self.nq + self.joints]])

    def linearize(self, x, u, eps: float = 1e-6):
        """(A (2nq, 2nq), B (2nq, 2)) of ẋ = f(x, u) at (x, u), by central differences."""
        x = np.asarray(x, dtype=float)
        n = x.size
        A = np.empty((n, n))
        for i in range(n):
            dx = np.zeros(n)
            dx[i] = eps
            A[:, i] = (self.rates(x + dx, u) - self.rates(x - dx, u)) / (2 * eps)
        B = np.empty((n, 2))
        for j in range(2):
            du = np.zeros(2)
            du[j] = eps
            B[:, j] = (self.rates(x, u + du) - self.rates(x, u - du)) / (2 * eps)
        return A, B

    def tip_jacobian(self, q, eps: float = 1e-7) -> np.ndarray:
        """∂tip/∂q (2, nq) m/rad at q, by central differences."""
        q = np.asarray(q, dtype=float)
        J = np.empty((2, self.nq))
        for i in range(self.nq):
            dq = np.zeros(self.nq)
            dq[i] = eps
            J[:, i] = (self.tip(q + dq)[0] - self.tip(q - dq)[0]) / (2 * eps)
        return J

    def natural_frequencies(self, theta=(0.0, 0.0)) -> np.ndarray:
        """Undamped frequencies (rad/s) at rest with joints θ (rad) and straight links,
        the two rigid-body modes dropped; ascending."""
        M = self.mass_matrix(self.rest(theta)[:self.nq])
        w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, self.stiffness)).real)
        return np.sqrt(w2[w2 > 1e-9 * max(1.0, w2.max())])

    def energy(self, x) -> float:
        """Kinetic plus spring energy at state x, J."""
        q, qd = np.asarray(x[:self.nq]), np.asarray(x[self.nq:])
        return float(0.5 * qd @ self.mass_matrix(q) @ qd + 0.5 * q @ (self._k * q))
