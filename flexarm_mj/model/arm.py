"""The analytic assumed-modes model of the planar two-link flexible arm (Eq. 1).

Generalised coordinates (the README's conventions), n = ``params.n_modes`` modes per link:

    q = [θ1, θ2, η1,1..η1,n, η2,1..η2,n]           (rad, rad, m·(1/m) ... dimensionless)

θ2 is measured from the tangent at link 1's tip, so link 1's tip slope α1 = φ1'(l1)·η1
rotates link 2 (De Luca & Siciliano, IEEE TSMC 1991). Deflections are small: a point at
x on link i sits at (x, w_i(x)) in the link's root frame, w_i = Σ_j φ_ij(x) η_ij.

Equation of motion (horizontal plane, no gravity):

    M(q) q̈ + C(q, q̇) + D q̇ + K q = B u,     u = [u1, u2] joint torques (N m).

Kinetic energy is assembled per link from its *local* generalised velocity
ν = [v_x, v_y, ω, η̇] (root velocity in the link frame, frame angular rate, modal rates):
T_i = ½ νᵀ M_loc(η) ν with closed-form modal integrals, and ν = J(q) q̇. Hence
M(q) = Σ_i J_iᵀ M_loc,i J_i, depending on q only through θ2 + α1 and the η's.
C(q, q̇) = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q. For speed, M is also written as M0 + Σ_k f_k(q) B_k
with six scalar functions of (θ2 + α1, w1(l1), w2(l2), ∫w ...) and constant B_k, so M and
every ∂M/∂q_k cost one small product; the direct assembly, differentiated by complex step
(exact to rounding), is kept as the independent check.
"""

from __future__ import annotations

import math

import numpy as np

from flexarm_mj.model import kernels
from flexarm_mj.model.beam import ModalData, modal_data
from flexarm_mj.model.params import ArmParams

__all__ = ["AssumedModesArm"]

_H = 1e-30  # complex step; any tiny value gives the derivative exactly to rounding


def _rot(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


class AssumedModesArm:
    """Planar two-link arm, both links flexible, ``params.n_modes`` assumed modes per link.

    Shapes: nq = 2 + 2n coordinates; q, q̇ are (nq,); u is (2,).
    """

    def __init__(self, params: ArmParams):
        self.params = params
        n = params.n_modes
        self.n = n
        self.nq = 2 + 2 * n
        self.modes: tuple[ModalData, ModalData] = (
            modal_data(params.link1, n, params.mode_basis),
            modal_data(params.link2, n, params.mode_basis),
        )
        m1, m2 = self.modes
        nq = self.nq
        self.i_eta1 = slice(2, 2 + n)
        self.i_eta2 = slice(2 + n, 2 + 2 * n)

        # Stiffness and damping: ζ on each clamped-free mode (d = 2 ζ ω ρ l, "modal"), or
        # Kelvin-Voigt D = (2 ζ / ω_1) K per link ("stiffness", the MuJoCo plant's law).
        K = np.zeros((nq, nq))
        K[self.i_eta1, self.i_eta1] = m1.stiffness
        K[self.i_eta2, self.i_eta2] = m2.stiffness
        self.K = K
        D = np.zeros((nq, nq))
        z = params.damping_ratio
        for sl, md in ((self.i_eta1, m1), (self.i_eta2, m2)):
            if params.damping_model == "stiffness":
                D[sl, sl] = 2 * z / md.omega[0] * md.stiffness
            else:
                D[sl, sl] = np.diag(2 * z * md.omega * md.rho * md.length)
        self.D = D
        self.KD = np.hstack([K, D])  # (nq, 2 nq), for the state matrix [−M⁻¹K, −M⁻¹D]
        # Joint torques do work on θ1 and θ2 only (the elbow stator sits on link 1's tip).
        B = np.zeros((nq, 2))
        B[0, 0] = B[1, 1] = 1.0
        self.B = B

        self._loc1 = self._local_constant(m1, params.hub1_inertia, params.elbow_mass,
                                          params.elbow_inertia)
        self._loc2 = self._local_constant(m2, params.hub2_inertia, params.payload_mass,
                                          params.payload_inertia)
        # Link 1's local velocity is a fixed selection of q̇: ν1 = [0, 0, θ̇1, η̇1].
        J1 = np.zeros((3 + n, nq))
        J1[2, 0] = 1.0
        J1[3:, self.i_eta1] = np.eye(n)
        self._M1 = J1.T @ self._loc1 @ J1  # link 1's share of M; it has no q-dependence
        # except through ∫w1² (added in _mass) and the elbow mass's -w1(l) ω term (ditto).
        self._build_structure()

    # ------------------------------------------------------------------ kinetic energy
    def _local_constant(self, md: ModalData, j_root, m_tip, j_tip):
        """The η-independent part of M_loc for one link (beam + lumped bodies), (3+n, 3+n)."""
        n, rho, l = self.n, md.rho, md.length
        c, d, a, b = md.int_phi, md.int_x_phi, md.tip, md.tip_slope
        M = np.zeros((3 + n, 3 + n))
        M[0, 0] = M[1, 1] = rho * l + m_tip
        M[1, 2] = M[2, 1] = rho * l * l / 2 + m_tip * l
        M[2, 2] = rho * l**3 / 3 + m_tip * l * l + j_root + j_tip
        M[1, 3:] = M[3:, 1] = rho * c + m_tip * a
        M[2, 3:] = M[3:, 2] = rho * d + m_tip * l * a + j_tip * b
        M[3:, 3:] = rho * md.int_phi_phi + m_tip * np.outer(a, a) + j_tip * np.outer(b, b)
        return M

    def _mass(self, q):
        """M at a batch of (possibly complex) configurations q, shape (B, nq) -> (B, nq, nq)."""
        p = self.params
        m1, m2 = self.modes
        n, nq = self.n, self.nq
        q = np.atleast_2d(q)
        nb = q.shape[0]
        eta1, eta2 = q[:, self.i_eta1], q[:, self.i_eta2]
        w1l = eta1 @ m1.tip
        beta = q[:, 1] + eta1 @ m1.tip_slope
        w2l = eta2 @ m2.tip

        M = np.broadcast_to(self._M1, (nb, nq, nq)).astype(q.dtype)
        # Link 1: ∫ρ w1² ω² and the elbow mass's tangential -w1(l) ω term: a rotation about
        # the root with w1(l) off the axis adds m_e w1(l)² ω² (u_x = -ω w1(l)).
        M[:, 0, 0] += m1.rho * m1.length * np.einsum("bi,bi->b", eta1, eta1) + p.elbow_mass * w1l**2

        # Link 2: local velocity ν2 = J2 q̇ with J2 depending on β = θ2 + α1 and w1(l).
        cb, sb = np.cos(beta), np.sin(beta)
        ux = np.zeros((nb, nq), dtype=q.dtype)
        ux[:, 0] = -w1l
        uy = np.zeros((nb, nq), dtype=q.dtype)
        uy[:, 0] = m1.length
        uy[:, self.i_eta1] = m1.tip
        J2 = np.zeros((nb, 3 + n, nq), dtype=q.dtype)
        J2[:, 0] = cb[:, None] * ux + sb[:, None] * uy
        J2[:, 1] = -sb[:, None] * ux + cb[:, None] * uy
        J2[:, 2, 0] = J2[:, 2, 1] = 1.0
        J2[:, 2, self.i_eta1] = m1.tip_slope
        J2[:, 3:, self.i_eta2] = np.eye(n)

        L2 = np.broadcast_to(self._loc2, (nb, 3 + n, 3 + n)).astype(q.dtype)
        mp = p.payload_mass
        # η2-dependent entries of M_loc,2: beam -ρ(c·η2) v_x ω and ρ l |η2|² ω²; payload
        # at (l2, w2(l2)): -m_p w2(l2) v_x ω and m_p w2(l2)² ω².
        off = -(m2.rho * (eta2 @ m2.int_phi) + mp * w2l)
        L2[:, 0, 2] += off
        L2[:, 2, 0] += off
        L2[:, 2, 2] += m2.rho * m2.length * np.einsum("bi,bi->b", eta2, eta2) + mp * w2l**2
        M += np.einsum("bki,bkl,blj->bij", J2, L2, J2)
        return M

    def _build_structure(self) -> None:
        """M(q) = M0 + Σ_k f_k(q) B_k with six scalar functions f_k and constant symmetric
        B_k (the η-dependence of the link frames, written out), so that M and all ∂M/∂q_j
        cost one small matrix product each. Derived from the same local inertias as _mass;
        a test keeps the two equal."""
        p = self.params
        m1, m2 = self.modes
        nq = self.nq
        e0 = np.zeros(nq)
        e0[0] = 1.0
        ew = np.zeros(nq)  # link 2's frame rate: θ̇1 + θ̇2 + φ1'(l1)·η̇1
        ew[0] = ew[1] = 1.0
        ew[self.i_eta1] = m1.tip_slope
        uy = np.zeros(nq)  # y-velocity of link 2's root in link 1's tip frame (rigid part)
        uy[0] = m1.length
        uy[self.i_eta1] = m1.tip
        ry = (self._loc2[1, 2]) * ew  # link 2's v_y coupling row: ω part ...
        ry[self.i_eta2] += self._loc2[1, 3:]  # ... and η̇2 part
        sym = lambda a, b: np.outer(a, b) + np.outer(b, a)  # noqa: E731
        self._B = np.array([np.outer(e0, e0), sym(e0, ew), sym(e0, ry), sym(uy, ew), sym(uy, ry), np.outer(ew, ew)])
        self._Bflat = self._B.reshape(6, -1)
        doff = -(m2.rho * m2.int_phi + p.payload_mass * m2.tip)
        m12 = p.elbow_mass + m2.rho * m2.length + p.payload_mass
        vec = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
        #: (φ1(l1), φ1'(l1), φ2(l2), l1, l2): what kernels.tip_position, sensor_vector and
        #: state_check take after the state.
        self.tip_constants = (vec(m1.tip), vec(m1.tip_slope), vec(m2.tip), float(m1.length), float(m2.length))
        # The kernels' constants (kernels module docstring): the f_k's (a1, b1, a2, dof, masses)
        # first, then M0, B_k and [K D] once M0 is known (it is M at a q where every f_k is 0).
        structure = (*self.tip_constants[:3], vec(doff),
                     (float(m1.rho * m1.length), float(m2.rho * m2.length), float(p.payload_mass), float(m12)))
        q0 = np.zeros(nq)
        q0[1] = math.pi / 2  # η = 0 and cos β = 0: every f_k vanishes except f_4 = sin β · 0
        f0 = kernels.structure_functions(q0, *structure)[0]
        self._M0 = self._mass(q0[None])[0] - np.tensordot(f0, self._B, axes=1)
        self._kconst = (*structure, vec(self._M0), vec(self._B), vec(self.KD))

    def _f(self, q):
        """(f, ∂f/∂q) of _build_structure: shapes (6,), (nq, 6) (the compiled kernel)."""
        a1, b1, a2, dof, c2 = self._kconst[:5]
        return kernels.structure_functions(np.asarray(q, dtype=float), a1, b1, a2, dof, c2)

    def inverse_dynamics_batch(self, q, qd, qdd):
        """M(q) q̈ + C(q, q̇) + D q̇ + K q for a batch of states, shapes (B, nq) each (real, or
        complex for a complex step) -> (B, nq) generalised forces: the joint torques in
        columns 0-1, and the residual of the unactuated (flexible) equations in the others
        (compiled, kernels.inverse_dynamics)."""
        dtype = np.result_type(q, qd, qdd, float)
        q, qd, qdd = (np.ascontiguousarray(a, dtype=dtype) for a in (q, qd, qdd))
        return kernels.inverse_dynamics(q, qd, qdd, *self._kconst)

    def force_jacobians_batch(self, q, qd, qdd):
        """(∂τ/∂q, ∂τ/∂q̇, ∂τ/∂q̈) of :meth:`inverse_dynamics_batch` for a batch of real
        states (B, nq) each: (B, nq, nq) each (compiled, kernels.force_jacobians)."""
        q, qd, qdd = (np.ascontiguousarray(a, dtype=float) for a in (q, qd, qdd))
        return kernels.force_jacobians(q, qd, qdd, *self._kconst)

    def tip_positions(self, q):
        """Tip of link 2 for a batch q (B, nq), real or complex: (B, 2), m (the formula of
        :meth:`tip_position`, element-wise; the scalar one stays, at half the cost per call,
        for the plants' every tick; a test keeps the two equal)."""
        m1, m2 = self.modes
        eta1, eta2 = q[:, self.i_eta1], q[:, self.i_eta2]
        w1, w2 = eta1 @ m1.tip, eta2 @ m2.tip
        psi = q[:, 0] + q[:, 1] + eta1 @ m1.tip_slope
        c0, s0, cp, sp = np.cos(q[:, 0]), np.sin(q[:, 0]), np.cos(psi), np.sin(psi)
        l1, l2 = m1.length, m2.length
        return np.stack([c0 * l1 - s0 * w1 + cp * l2 - sp * w2, s0 * l1 + c0 * w1 + sp * l2 + cp * w2], axis=1)

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), kg m² / kg m / kg in the matching blocks, shape (nq, nq), symmetric PD
        (compiled, kernels.mass_matrix)."""
        return kernels.mass_matrix(np.asarray(q, dtype=float), *self._kconst[:7])

    def frozen_state_matrices(self, q):
        """(A, B) of the arm linearised at rest at q (nq,): A = [[0, I], [−M⁻¹K, −M⁻¹D]],
        (2 nq, 2 nq); B = [[0], [M⁻¹ B_u]], (2 nq, 2) (compiled, kernels.frozen_state_matrices)."""
        return kernels.frozen_state_matrices(np.asarray(q, dtype=float), *self._kconst)

    def mass_matrix_derivatives(self, q):
        """(M, dM) with dM[k] = ∂M/∂q_k, shapes (nq, nq) and (nq, nq, nq); dM[0] = 0."""
        q = np.asarray(q, dtype=float)
        _, df = self._f(q)
        nq = self.nq
        return self.mass_matrix(q), (df @ self._Bflat).reshape(nq, nq, nq)

    def mass_matrix_derivatives_complex_step(self, q):
        """The same (M, dM) by complex-step differentiation of the direct assembly _mass
        (exact to rounding); the independent check of the closed form."""
        q = np.asarray(q, dtype=float)
        nq = self.nq
        qs = np.repeat(q[None].astype(complex), nq - 1, axis=0)
        qs[np.arange(nq - 1), np.arange(1, nq)] += 1j * _H
        Mc = self._mass(qs)
        dM = np.zeros((nq, nq, nq))
        dM[1:] = Mc.imag / _H
        return Mc[0].real, dM

    def velocity_terms(self, q, qd) -> np.ndarray:
        """C(q, q̇) of Eq. 1 (Coriolis and centrifugal generalised forces), shape (nq,)."""
        return self._mass_and_velocity_terms(q, qd)[1]

    def _mass_and_velocity_terms(self, q, qd):
        # C = Ṁ q̇ − ½ ∂(q̇ᵀMq̇)/∂q with M = M0 + Σ f_k B_k (kernels.mass_and_velocity_terms)
        return kernels.mass_and_velocity_terms(np.asarray(q, dtype=float), np.asarray(qd, dtype=float),
                                               *self._kconst[:7])

    def forward_dynamics(self, q, qd, u) -> np.ndarray:
        """q̈ = M⁻¹(B u − C − D q̇ − K q), shape (nq,): compiled (kernels.forward_dynamics,
        Cholesky, M being symmetric positive definite); NaNs where M is not (a diverged
        state)."""
        return kernels.forward_dynamics(np.asarray(q, dtype=float), np.asarray(qd, dtype=float),
                                        np.asarray(u, dtype=float), *self._kconst)

    def rk4(self, q, qd, u, h: float, steps: int):
        """``steps`` classical Runge-Kutta steps of h s under the constant torque u (2,), N m,
        from (q, q̇) (nq,) each: the new (q, q̇) (compiled, kernels.rk4)."""
        return kernels.rk4(q, qd, np.asarray(u, dtype=float), float(h), int(steps), *self._kconst)

    # --------------------------------------------------------------- energy and output
    def energy(self, q, qd) -> float:
        """Total energy ½ q̇ᵀ M q̇ + ½ qᵀ K q, J."""
        qd = np.asarray(qd, dtype=float)
        q = np.asarray(q, dtype=float)
        return 0.5 * qd @ self.mass_matrix(q) @ qd + 0.5 * q @ self.K @ q

    def tip_position(self, q) -> np.ndarray:
        """Tip of link 2 in the base frame, [X_p, Y_p], m, shape (2,) (compiled:
        kernels.tip_position; the batch form is :meth:`tip_positions`)."""
        return np.array(kernels.tip_position(np.asarray(q, dtype=float), *self.tip_constants))

    def link1_tip_moment_compliance(self) -> tuple[float, float]:
        """Link 1's tip slope per unit moment applied at its tip, rad/(N m), as
        (this model's, the Euler–Bernoulli beam's): φ'(l)ᵀ K₁₁⁻¹ φ'(l) from the link's
        shapes (the static response to a tip moment M, whose generalised force is M φ'(l)),
        and l/EI. Clamped-free modes have no curvature at the free end, so they carry such a
        moment (the elbow motor's reaction on link 1, −u2) only through their series, which
        approaches l/EI from below and slowly as modes are added (the difference is the tip
        slope a truncated model misses); the "static-correction" basis has it exactly
        (:mod:`~flexarm_mj.model.beam`)."""
        b = self.modes[0].tip_slope
        K11 = self.K[self.i_eta1, self.i_eta1]
        link = self.params.link1
        return float(b @ np.linalg.solve(K11, b)), link.length / link.EI

    def tip_jacobian(self, q) -> np.ndarray:
        """∂y/∂q of the tip position, shape (2, nq) (compiled, kernels.tip_jacobian)."""
        return kernels.tip_jacobian(np.asarray(q, dtype=float), *self.tip_constants)

    def joint_positions(self, q) -> np.ndarray:
        """Base, elbow and tip positions, shape (3, 2), m."""
        q = np.asarray(q, dtype=float)
        m1 = self.modes[0]
        elbow = _rot(q[0]) @ np.array([m1.length, q[self.i_eta1] @ m1.tip])
        return np.array([[0.0, 0.0], elbow, self.tip_position(q)])

    # ------------------------------------------------------------ linear analysis at rest
    def natural_frequencies(self, theta2: float, theta1: float = 0.0) -> np.ndarray:
        """Undamped flexible natural frequencies at rest at (θ1, θ2), rad/s, shape (2n,).

        The joints are free (zero torque): two rigid-body modes at 0 are dropped.
        """
        q = np.zeros(self.nq)
        q[0], q[1] = theta1, theta2
        import scipy.linalg as sla

        # Symmetric-definite generalized problem K v = ω² M v: well conditioned even when a
        # hub inertia is huge (np.linalg.eigvals of M⁻¹K is not).
        w2 = sla.eigh(self.K, self.mass_matrix(q), eigvals_only=True)[2:]
        return np.sqrt(np.clip(w2, 0.0, None))

    def damped_modes(self, theta2: float, theta1: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Coupled-arm modes at rest at (θ1, θ2) with the damping: (ω_n rad/s, ζ), each
        shape (2n,), ascending in ω_n (:func:`damped_modes`)."""
        q = np.zeros(self.nq)
        q[0], q[1] = theta1, theta2
        return damped_modes(self.mass_matrix(q), self.K, self.D)


def damped_modes(M: np.ndarray, K: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies ω_n (rad/s) and damping ratios ζ of M q̈ + D q̇ + K q = 0, from
    the eigenvalues λ = −ζ ω_n ± j ω_n √(1 − ζ²) of its first-order form; the rigid-body
    (zero) modes dropped, one entry per oscillatory pair (overdamped modes give ζ ≥ 1),
    ascending in ω_n. M, K, D: (n, n)."""
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    lam = np.linalg.eigvals(A)
    scale = max(1.0, np.max(np.abs(lam)))
    lam = lam[(np.abs(lam) > 1e-7 * scale) & (lam.imag >= 0)]
    wn = np.abs(lam)
    zeta = -lam.real / wn
    order = np.argsort(wn)
    return wn[order], zeta[order]
