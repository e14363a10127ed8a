import math

import numpy as np
import pytest

from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.params import seed_params
from flexarm_mj.model.rigid import RigidArm
from flexarm_mj.model.trajectory import ReferenceMotion, TipLine, inverse_kinematics

REF = ReferenceMotion(seed_params())


def test_fk_of_ik_reproduces_line():
    t = np.linspace(0, REF.line.duration, 301)
    S = REF.sample(t)
    tip = np.array([REF.rigid.tip_position(th) for th in S["theta"]])
    assert np.max(np.abs(tip - S["tip"])) < 1e-12


def test_profile_starts_and_ends_at_rest_and_is_analytic():
    line = TipLine()
    s, sd, sdd = line.profile(np.array([0.0, line.duration]))
    np.testing.assert_allclose(s, [0, 1], atol=1e-15)
    np.testing.assert_allclose(sd, [0, 0], atol=1e-15)
    t = np.linspace(0.1, 3.9, 50)
    h = 1e-6
    s1, sd1, sdd1 = line.profile(t)
    np.testing.assert_allclose(sd1, (line.profile(t + h)[0] - line.profile(t - h)[0]) / (2 * h), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(sdd1, (line.profile(t + h)[1] - line.profile(t - h)[1]) / (2 * h), rtol=1e-5, atol=1e-8)


def test_joint_angle_ranges_of_default_line():
    t = np.linspace(0, REF.line.duration, 4001)
    th = np.degrees(REF.sample(t)["theta"])
    assert abs(th[0, 1] + 90) < 1e-9 and abs(th[-1, 1] + 36.4) < 0.02
    assert abs(th[0, 0]) < 1e-9 and abs(th[-1, 0] - 18.2) < 0.01
    assert abs(th[:, 1].min() + 90.16) < 0.01
    lo, hi = np.degrees(REF.theta2_range)
    assert abs(lo + 90) < 1e-9 and abs(hi + 36.39) < 0.01


def test_joint_derivatives_match_finite_differences():
    h = 1e-6
    for t in (0.7, 2.0, 3.3):
        th, thd, thdd = REF.joints(t)
        np.testing.assert_allclose(thd, (REF.joints(t + h)[0] - REF.joints(t - h)[0]) / (2 * h), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(thdd, (REF.joints(t + h)[1] - REF.joints(t - h)[1]) / (2 * h), rtol=1e-5, atol=1e-8)


def test_configuration_at_theta2_is_on_the_line():
    for th2 in np.radians([-90, -80, -65, -50, -36.39]):
        th = REF.configuration_at_theta2(th2)
        p = REF.rigid.tip_position(th)
        d = REF.line.delta
        cross = (p - REF.line.p0)[0] * d[1] - (p - REF.line.p0)[1] * d[0]
        assert abs(cross) < 1e-12 and th[1] == th2
    with pytest.raises(ValueError, match=r"outside the path's range \[-90.0000, -36.3897\]"):
        REF.configuration_at_theta2(math.radians(-20))


def test_workspace_errors_name_the_point():
    with pytest.raises(ValueError, match=r"\(2.5, 0\)"):
        inverse_kinematics((2.5, 0.0), 1.0, 1.0)
    with pytest.raises(ValueError, match="end"):
        ReferenceMotion(seed_params(), TipLine(end=(2.1, 0.0)))
    with pytest.raises(ValueError, match="duration"):
        TipLine(duration=-1)


def test_rigid_arm_follows_reference_under_feedforward():
    from scipy.integrate import solve_ivp

    rigid = RigidArm(seed_params())
    th0 = REF.joints(0.0)[0]

    def rhs(t, x):
        return np.concatenate([x[2:], rigid.forward_dynamics(x[:2], x[2:], REF.feedforward(t))])

    T = REF.line.duration
    sol = solve_ivp(rhs, (0, T), np.concatenate([th0, [0, 0]]), method="DOP853", rtol=1e-12, atol=1e-13,
                    t_eval=np.linspace(0, T, 81))
    tip = np.array([rigid.tip_position(x[:2]) for x in sol.y.T])
    assert np.max(np.linalg.norm(tip - REF.line.tip(sol.t)[0], axis=1)) < 1e-6


def test_flexible_arm_deviates_under_rigid_feedforward():
    from flexarm_mj.model.simulate_open import simulate_open_loop

    arm = AssumedModesArm(seed_params())
    q0 = np.zeros(arm.nq)
    q0[:2] = REF.joints(0.0)[0]
    r = simulate_open_loop(arm, REF.feedforward, REF.line.duration, q0, dt_out=0.01, rtol=1e-8, atol=1e-10)
    err = np.linalg.norm(r.tip - REF.line.tip(r.t)[0], axis=1)
    # Measured: max 8.3 cm for the default 4 s move (README); the flexible arm lags.
    assert 0.02 < err.max() < 0.2


def test_compiled_sample_agrees_with_the_rigid_arms_own_kinematics_and_dynamics():
    """The compiled reference against independent code: inverse_kinematics for θ, the tip
    Jacobian of RigidArm.tip_position (complex step) for θ̇, RigidArm.inverse_dynamics for u;
    θ̈ is checked against finite differences in test_joint_derivatives_match_finite_differences."""
    t = np.linspace(-0.3, REF.line.duration + 0.3, 41)
    S = REF.sample(t)
    p, pd, _ = REF.line.tip(t)
    rg = REF.rigid
    for i in range(t.size):
        th = S["theta"][i]
        np.testing.assert_allclose(th, inverse_kinematics(p[i], rg.l1, rg.l2), atol=1e-14)
        J = np.column_stack([rg.tip_position(th + 1e-30j * e).imag / 1e-30 for e in np.eye(2)])
        np.testing.assert_allclose(J @ S["theta_d"][i], pd[i], atol=1e-13)
        np.testing.assert_allclose(S["u"][i], rg.inverse_dynamics(th, S["theta_d"][i], S["theta_dd"][i]), atol=1e-13)
        np.testing.assert_array_equal(REF.feedforward(t[i]), S["u"][i])
    assert REF.sample(1.0)["u"].shape == (1, 2)  # a scalar is one time
