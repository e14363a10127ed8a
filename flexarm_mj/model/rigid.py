"""The rigid two-link arm with the flexible arm's mass distribution (closed form).

M(θ) = [[a1 + 2 a3 cos θ2, a2 + a3 cos θ2], [a2 + a3 cos θ2, a2]],
C(θ, θ̇) = a3 sin θ2 [−(2 θ̇1 θ̇2 + θ̇2²), θ̇1²],

with a1 = I1 + I2 + m2 l1², a2 = I2, a3 = l1 s2, where I1 is link 1's inertia about
joint 1 (hub 1, beam, elbow motor mass and stator), I2 link 2's about joint 2 (elbow
rotor/hub, beam, payload), m2 link 2's total mass and s2 its first moment about joint 2.
"""

from __future__ import annotations

import numpy as np

from flexarm_mj.model.params import ArmParams

__all__ = ["RigidArm"]


class RigidArm:
    """Rigid planar 2R arm. Shapes: θ, θ̇, θ̈, τ are (2,)."""

    def __init__(self, params: ArmParams):
        p = params
        l1, l2 = p.link1.length, p.link2.length
        r1, r2 = p.link1.rho, p.link2.rho
        I1 = p.hub1_inertia + r1 * l1**3 / 3 + p.elbow_mass * l1**2 + p.elbow_inertia
        I2 = p.hub2_inertia + r2 * l2**3 / 3 + p.payload_mass * l2**2 + p.payload_inertia
        m2 = r2 * l2 + p.payload_mass
        s2 = r2 * l2**2 / 2 + p.payload_mass * l2
        self.params = params
        self.l1, self.l2 = l1, l2
        self.a1 = I1 + I2 + m2 * l1**2
        self.a2 = I2
        self.a3 = l1 * s2

    def mass_matrix(self, theta) -> np.ndarray:
        c2 = np.cos(theta[1])
        m12 = self.a2 + self.a3 * c2
        return np.array([[self.a1 + 2 * self.a3 * c2, m12], [m12, self.a2]])

    def velocity_terms(self, theta, theta_d) -> np.ndarray:
        h = self.a3 * np.sin(theta[1])
        return np.array([-h * (2 * theta_d[0] * theta_d[1] + theta_d[1] ** 2), h * theta_d[0] ** 2])

    def inverse_dynamics(self, theta, theta_d, theta_dd) -> np.ndarray:
        """Joint torques τ = M θ̈ + C, N m."""
        return self.mass_matrix(theta) @ theta_dd + self.velocity_terms(theta, theta_d)

    def forward_dynamics(self, theta, theta_d, tau) -> np.ndarray:
        return np.linalg.solve(self.mass_matrix(theta), tau - self.velocity_terms(theta, theta_d))

    def tip_position(self, theta) -> np.ndarray:
        t1, t12 = theta[0], theta[0] + theta[1]
        return np.array([self.l1 * np.cos(t1) + self.l2 * np.cos(t12),
                         self.l1 * np.sin(t1) + self.l2 * np.sin(t12)])
