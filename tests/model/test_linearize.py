import math

import numpy as np
import pytest

from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.linearize import frozen_plant, linearize_along, nominal_state
from flexarm_mj.model.params import seed_params
from flexarm_mj.model.trajectory import ReferenceMotion


@pytest.mark.parametrize("n", [1, 2])
def test_jacobians_match_finite_differences_along_motion(n):
    arm = AssumedModesArm(seed_params(n))
    ref = ReferenceMotion(arm.params)
    rng = np.random.default_rng(n)
    nq = arm.nq
    for t in rng.uniform(0.2, 3.8, 3):
        q, qd, qdd, u = nominal_state(arm, ref, t)
        lin = linearize_along(arm, ref, t, outputs="both")
        x = np.concatenate([q, qd])

        def F(x, u):
            return np.concatenate([x[nq:], arm.forward_dynamics(x[:nq], x[nq:], u)])

        h = 1e-6
        A_fd = np.array([(F(x + h * e, u) - F(x - h * e, u)) / (2 * h) for e in np.eye(2 * nq)]).T
        B_fd = np.array([(F(x, u + h * e) - F(x, u - h * e)) / (2 * h) for e in np.eye(2)]).T
        scale = np.abs(lin.A).max()
        assert np.abs(A_fd - lin.A).max() < 1e-6 * scale
        np.testing.assert_allclose(lin.B, B_fd, atol=1e-6 * np.abs(lin.B).max())
        y = lambda x: np.concatenate([arm.tip_position(x[:nq]), x[:2]])  # noqa: E731
        C_fd = np.array([(y(x + h * e) - y(x - h * e)) / (2 * h) for e in np.eye(2 * nq)]).T
        np.testing.assert_allclose(lin.C, C_fd, atol=1e-8)
        np.testing.assert_allclose(lin.W[nq:], F(x, u)[nq:] - qdd, atol=1e-12)


def test_linear_model_predicts_small_torque_perturbation():
    from flexarm_mj.model.simulate_open import simulate_open_loop

    arm = AssumedModesArm(seed_params(1))
    ref = ReferenceMotion(arm.params)
    q0 = np.zeros(arm.nq)
    q0[:2] = ref.joints(0.0)[0]
    du = lambda t: np.array([0.01 * math.sin(3 * t), 0.005])  # noqa: E731
    T = 1.0
    base = simulate_open_loop(arm, ref.feedforward, T, q0, dt_out=1e-3, rtol=1e-11, atol=1e-13)
    pert = simulate_open_loop(arm, lambda t: ref.feedforward(t) + du(t), T, q0, dt_out=1e-3, rtol=1e-11, atol=1e-13)
    # Linearise about the base run (the actual nonlinear motion) and integrate δx.
    from flexarm_mj.model.linearize import linearize

    nq = arm.nq
    x = np.zeros(2 * nq)
    dt = 1e-3
    for k, t in enumerate(base.t[:-1]):
        lin = linearize(arm, base.q[k], base.qd[k], ref.feedforward(t))
        x = x + dt * (lin.A @ x + lin.B @ du(t + dt / 2))
    dq_nl = pert.q[-1] - base.q[-1]
    assert np.linalg.norm(x[:nq] - dq_nl) < 0.05 * np.linalg.norm(dq_nl)


def test_frozen_plant_poles_and_names():
    arm = AssumedModesArm(seed_params(2, damping_ratio=0.0))
    for th in (-90.0, -65.0, -36.4):
        P = frozen_plant(arm, math.radians(th))
        poles = P.poles()
        rigid = poles[np.abs(poles) < 1e-6]
        assert rigid.size == 4
        flex = np.sort(np.abs(poles[np.abs(poles) > 1e-6]))[::2]
        q = np.zeros(arm.nq)
        ref = ReferenceMotion(arm.params)
        q[:2] = ref.configuration_at_theta2(math.radians(th))
        np.testing.assert_allclose(flex, arm.natural_frequencies(q[1], q[0]), rtol=1e-9)
        assert P.output_labels == ["Xp", "Yp"] and P.input_labels == ["u1", "u2"]
    with pytest.raises(ValueError, match="outputs"):
        frozen_plant(arm, -1.0, outputs="elbow")


def test_crossover_calibration_near_one():
    from flexarm_mj.model.linearize import crossover_frequency

    arm = AssumedModesArm(seed_params())
    wc = crossover_frequency(frozen_plant(arm, math.radians(-65)), input_index=0)
    assert 0.7 < wc < 1.4


def test_crossover_of_first_order_lags_is_analytic():
    """|k/(jω + 1)| = 1 at ω = √(k² − 1): one column of a diagonal pair of lags, and the
    largest singular value over both inputs (the larger gain's crossover)."""
    import control

    from flexarm_mj.model.linearize import crossover_frequency

    P = control.ss(-np.eye(2), np.eye(2), np.diag([3.0, 5.0]), np.zeros((2, 2)))
    assert crossover_frequency(P, input_index=0) == pytest.approx(math.sqrt(8.0), rel=1e-9)
    assert crossover_frequency(P) == pytest.approx(math.sqrt(24.0), rel=1e-9)
    siso = control.ss([[-1.0]], [[1.0]], [[2.0]], [[0.0]])
    assert crossover_frequency(siso) == pytest.approx(math.sqrt(3.0), rel=1e-9)
