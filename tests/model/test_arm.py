"""Invariants of the assumed-modes arm: M SPD, Christoffel form of C, energy balance,
rigid limit, Rayleigh–Ritz convergence, clamped beam with tip mass."""

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.params import LinkParams, seed_params
from flexarm_mj.model.simulate_open import simulate_open_loop


@functools.cache
def _arm(n: int) -> AssumedModesArm:
    """The seed arm with n modes per link, built when a test first asks (not while the
    module is collected, by every worker)."""
    return AssumedModesArm(seed_params(n))


@settings(max_examples=40, deadline=None)
@given(n=st.sampled_from([1, 2, 3]), seed=st.integers(0, 2**31 - 1))
def test_mass_matrix_spd(n, seed):
    arm = _arm(n)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, arm.nq)
    q[2:] = rng.normal(scale=0.1, size=arm.nq - 2)
    M = arm.mass_matrix(q)
    np.testing.assert_allclose(M, M.T, atol=1e-14)
    assert np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize("n", [1, 2])
def test_velocity_terms_match_christoffel_from_finite_differences(n):
    arm = _arm(n)
    rng = np.random.default_rng(7)
    q = rng.normal(scale=0.3, size=arm.nq)
    qd = rng.normal(size=arm.nq)
    h = 1e-6
    nq = arm.nq
    dM = [(arm.mass_matrix(q + h * e) - arm.mass_matrix(q - h * e)) / (2 * h) for e in np.eye(nq)]
    C_fd = np.array([sum(0.5 * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * qd[j] * qd[k]
                         for j in range(nq) for k in range(nq)) for i in range(nq)])
    np.testing.assert_allclose(arm.velocity_terms(q, qd), C_fd, rtol=1e-7, atol=1e-7 * np.abs(C_fd).max())


@pytest.mark.parametrize("basis", ["clamped-free", "static-correction"])
def test_energy_conserved_without_damping(basis):
    arm = AssumedModesArm(seed_params(2, damping_ratio=0.0, mode_basis=basis))
    q0 = np.zeros(arm.nq)
    q0[1] = -1.2
    q0[2:] = [0.04, -0.01, 0.03, 0.005]
    qd0 = np.zeros(arm.nq)
    qd0[0] = 0.3
    r = simulate_open_loop(arm, lambda t: np.zeros(2), 5.0, q0, qd0, dt_out=0.01)
    assert np.max(np.abs(r.energy / r.energy[0] - 1)) < 1e-6


def test_energy_balance_with_damping_and_input():
    arm = _arm(1)
    u = lambda t: np.array([0.3 * math.sin(2 * t), -0.1 * math.cos(3 * t)])  # noqa: E731
    q0 = np.zeros(arm.nq)
    q0[1] = -1.0
    q0[2] = 0.02
    r = simulate_open_loop(arm, u, 2.0, q0, dt_out=1e-3)
    power = np.array([v @ arm.B @ u(t) - v @ arm.D @ v for t, v in zip(r.t, r.qd)])
    dE = np.gradient(r.energy, r.t)
    inner = slice(5, -5)
    assert np.max(np.abs(dE[inner] - power[inner])) < 1e-4 * np.max(np.abs(power))


def rigid_mass_matrix(p, theta2):
    """Independent rigid 2R arm: link 1 = hub + rod + elbow mass/stator; link 2 = hub 2 + rod
    + payload. Mass matrix by summing point/rod contributions directly."""
    l1, l2, r1, r2 = p.link1.length, p.link2.length, p.link1.rho, p.link2.rho
    # Link 2 treated as a rod from the elbow with density r2 plus tip mass; its kinetic
    # energy about joint 1 via the parallel-axis pieces.
    m2 = r2 * l2 + p.payload_mass
    c2 = (r2 * l2 * l2 / 2 + p.payload_mass * l2)  # first moment about the elbow
    I2 = r2 * l2**3 / 3 + p.payload_mass * l2**2 + p.hub2_inertia + p.payload_inertia
    I1 = p.hub1_inertia + r1 * l1**3 / 3 + p.elbow_mass * l1**2 + p.elbow_inertia
    cs = math.cos(theta2)
    M11 = I1 + I2 + m2 * l1**2 + 2 * l1 * c2 * cs
    M12 = I2 + l1 * c2 * cs
    return np.array([[M11, M12], [M12, I2]])


@pytest.mark.parametrize("theta2", [-1.5, -0.7, 0.4, 2.0])
def test_rigid_limit_joint_block(theta2):
    p = seed_params(2, payload_inertia=0.01, elbow_inertia=0.02)
    arm = AssumedModesArm(p)
    q = np.zeros(arm.nq)
    q[1] = theta2
    np.testing.assert_allclose(arm.mass_matrix(q)[:2, :2], rigid_mass_matrix(p, theta2), rtol=1e-12)


def test_rayleigh_ritz_monotone_convergence():
    w = [AssumedModesArm(seed_params(n)).natural_frequencies(-1.2)[0] for n in (1, 2, 3, 4)]
    assert all(b <= a + 1e-12 for a, b in zip(w, w[1:]))
    assert abs(w[3] - w[2]) / w[3] < 1e-3


def test_clamped_beam_with_tip_mass():
    m = 0.3
    link = LinkParams()
    p = seed_params(3, hub1_inertia=1e9, elbow_mass=m, hub2_inertia=0.0, payload_mass=0.0,
                    link2=LinkParams(rho=1e-6, EI=1e6))
    w = AssumedModesArm(p).natural_frequencies(-1.0)
    ratio = m / (link.rho * link.length)
    f = lambda b: 1 + math.cos(b) * math.cosh(b) + ratio * b * (math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b))  # noqa: E731
    b = brentq(f, 0.5, 1.875)
    exact = b**2 * math.sqrt(link.EI / (link.rho * link.length**4))
    lowest = min(w)
    assert exact * (1 - 1e-6) <= lowest <= exact * 1.005  # Rayleigh–Ritz: from above (to rounding)


def test_tip_jacobian_matches_finite_differences():
    arm = _arm(2)
    rng = np.random.default_rng(3)
    q = rng.normal(scale=0.3, size=arm.nq)
    h = 1e-6
    J = np.array([(arm.tip_position(q + h * e) - arm.tip_position(q - h * e)) / (2 * h) for e in np.eye(arm.nq)]).T
    np.testing.assert_allclose(arm.tip_jacobian(q), J, atol=1e-8)


def test_forward_dynamics_speed_smoke():
    arm = _arm(1)
    a = arm.forward_dynamics(np.array([0, -1.0, 0.01, 0.0]), np.array([0.1, 0.2, 0, 0]), [0.1, 0.0])
    assert a.shape == (4,) and np.all(np.isfinite(a))


@pytest.mark.parametrize("n", [1, 2, 3])
def test_closed_form_structure_equals_direct_assembly(n):
    """M = M0 + Σ f_k(q) B_k and its derivatives against the direct per-link assembly
    differentiated by complex step (with every lumped body nonzero)."""
    arm = AssumedModesArm(seed_params(n, payload_mass=0.2, elbow_inertia=0.01, payload_inertia=0.003))
    rng = np.random.default_rng(10 + n)
    for _ in range(5):
        q = rng.normal(size=arm.nq) * 0.5
        M, dM = arm.mass_matrix_derivatives(q)
        Mc, dMc = arm.mass_matrix_derivatives_complex_step(q)
        np.testing.assert_allclose(M, Mc, atol=1e-12 * np.abs(Mc).max())
        np.testing.assert_allclose(dM, dMc, atol=1e-11 * max(1.0, np.abs(dMc).max()))


def test_compiled_dynamics_invert_the_batch_model_and_rk4_is_classical():
    """The compiled kernels (flexarm_mj.model.kernels) against each other: forward dynamics
    (a Cholesky solve of M q̈ = B u − C − D q̇ − K q) inverts inverse_dynamics_batch (the
    same M and C assembled into forces), and the compiled RK4 equals four forward-dynamics
    stages combined in Python. M and C themselves are checked against the direct assembly
    (test_closed_form_structure_equals_direct_assembly) and against Christoffel symbols from
    finite differences."""
    rng = np.random.default_rng(11)
    for n in (1, 2, 3):
        arm = AssumedModesArm(seed_params(n))
        for _ in range(5):
            q, qd = rng.normal(size=arm.nq) * 0.3, rng.normal(size=arm.nq)
            u = rng.normal(size=2)
            qdd = arm.forward_dynamics(q, qd, u)
            tau = arm.inverse_dynamics_batch(q[None], qd[None], qdd[None])[0]
            scale = np.abs(arm.K @ q).max() + np.abs(arm.D @ qd).max() + 1.0  # N m of the largest terms
            np.testing.assert_allclose(tau, np.concatenate([u, np.zeros(arm.nq - 2)]), atol=1e-13 * scale)
            h = 1e-3
            k1 = arm.forward_dynamics(q, qd, u)
            k2 = arm.forward_dynamics(q + h / 2 * qd, qd + h / 2 * k1, u)
            k3 = arm.forward_dynamics(q + h / 2 * (qd + h / 2 * k1), qd + h / 2 * k2, u)
            k4 = arm.forward_dynamics(q + h * (qd + h / 2 * k2), qd + h * k3, u)
            qn, vn = arm.rk4(q, qd, u, h, 1)
            np.testing.assert_allclose(vn, qd + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), rtol=1e-13, atol=1e-13)
            np.testing.assert_allclose(qn, q + h / 6 * (qd + 2 * (qd + h / 2 * k1) + 2 * (qd + h / 2 * k2)
                                                        + (qd + h * k3)), rtol=1e-13, atol=1e-15)
    bad = AssumedModesArm(seed_params())
    assert np.all(np.isnan(bad.forward_dynamics(np.full(bad.nq, np.nan), np.zeros(bad.nq), [0.0, 0.0])))


def test_analytic_plant_stops_at_its_limits_with_when_and_why():
    """The compiled state check of the analytic plant: a link bent past the small-deflection
    limit, a joint too fast, a non-finite state: each a SimulationDiverged naming it."""
    import pytest

    from flexarm_mj.errors import SimulationDiverged
    from flexarm_mj.plants.analytic import MAX_DEFLECTION_M, MAX_RATE, AnalyticPlant

    plant = AnalyticPlant(seed_params())
    tip1 = plant.arm.modes[0].tip[0]
    cases = ((np.array([0, -1.2, 1.01 * MAX_DEFLECTION_M / tip1, 0]), np.zeros(4), r"link 1 tip deflection 0\.505 m"),
             (np.array([0, -1.2, 0, 0]), np.array([0, 1.5 * MAX_RATE, 0, 0]), "joint 2 rate"),
             (np.array([0, -1.2, 0, 0]), np.array([np.nan, 0, 0, 0]), "non-finite state"))
    for q0, qd0, why in cases:
        plant.reset(q0, qd0)
        with pytest.raises(SimulationDiverged, match=why) as exc:
            plant.step([0.0, 0.0])
        assert exc.value.time == pytest.approx(plant.control_dt)
    plant.reset(np.array([0, -1.2, 0, 0]))
    plant.step([0.0, 0.0])  # at rest: no divergence
    np.testing.assert_allclose(plant.sensors()[:2], plant.arm.tip_positions(plant.q[None])[0], atol=1e-15)


def test_the_modes_carry_a_tip_moment_on_link_1_only_through_a_slowly_converging_series():
    """Clamped-free modes have no curvature at the free end: the static tip slope of link 1
    under a moment at its tip (the elbow motor's reaction), from the retained modes,
    approaches the beam's l/EI from below and monotonically (a Ritz solution on nested
    bases), and slowly: after four modes the part still missing is over a fifth of what one
    mode misses."""
    vals = [AssumedModesArm(seed_params(n)).link1_tip_moment_compliance() for n in (1, 2, 3, 4)]
    modal, exact = np.array([v[0] for v in vals]), vals[0][1]
    assert exact == pytest.approx(1.0 / 1.4)  # l/EI of the seed's link: 1 m, EI = 1.4 N m²
    assert np.all(np.diff(modal) > 0) and modal[-1] < exact
    missing = exact - modal
    assert missing[-1] > 0.2 * missing[0]


def test_the_static_correction_basis_carries_link_1s_tip_moment_as_the_beam_does():
    """With the last mode replaced by the static correction (ArmParams.mode_basis), link 1's
    tip slope per unit tip moment is the beam's l/EI for every n, where the clamped-free
    modes miss 39 % of it with one mode and 20 % with two; the arm's lowest coupled
    frequency moves by under 0.2 % (4.671 -> 4.676 rad/s at θ2 = −63°, 2 modes)."""
    for n in (2, 3, 4):
        modal, beam = AssumedModesArm(seed_params(n, mode_basis="static-correction")).link1_tip_moment_compliance()
        assert modal == pytest.approx(beam, rel=1e-12)
    w_cf = _arm(2).natural_frequencies(math.radians(-63))
    w_sc = AssumedModesArm(seed_params(2, mode_basis="static-correction")).natural_frequencies(math.radians(-63))
    assert w_sc[0] == pytest.approx(w_cf[0], rel=2e-3) and w_sc[1] == pytest.approx(w_cf[1], rel=3e-3)
    # `flexarm modes` on such an arm: its 1-mode model can only be the clamped-free one
    from flexarm_mj.analysis.paper_audit import coupled_modes

    one, two = coupled_modes(seed_params(2, mode_basis="static-correction"), math.radians(-63), 2, mujoco=False)
    assert one["plant"] == "model8" and one["omega_rad_s"] == pytest.approx(list(_arm(1).damped_modes(
        *_at_theta2(-63))[0]), rel=1e-12)
    assert two["omega_rad_s"][2] > 1.1 * _arm(2).damped_modes(*_at_theta2(-63))[0][2]


def _at_theta2(deg):
    """(θ2, θ1) rad of the reference path's configuration at θ2 = deg (the argument order of
    damped_modes)."""
    from flexarm_mj.model.trajectory import ReferenceMotion

    th1, th2 = ReferenceMotion(seed_params()).configuration_at_theta2(math.radians(deg))
    return th2, th1
