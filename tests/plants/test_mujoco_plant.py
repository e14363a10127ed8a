"""The MuJoCo hinge-chain plant against Euler–Bernoulli and the assumed-modes model."""

import math

import mujoco
import numpy as np
import pytest

from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.linearize import frozen_plant
from flexarm_mj.model.params import LinkParams, seed_params
from flexarm_mj.model.trajectory import ReferenceMotion
from flexarm_mj.plants.base import SimulationDiverged
from flexarm_mj.plants.mjcf import MODELS_DIR, build_beam_spec, build_model, model_xml, rest_frequencies, scene_xml
from flexarm_mj.plants.mujoco import MujocoPlant

EB = np.array([10.742, 67.316, 188.49])  # Euler–Bernoulli clamped-free, seed link: (β_j l)² √(EI/(ρ l⁴))


def test_committed_xml_matches_generator():
    assert (MODELS_DIR / "flexarm.xml").read_text() == model_xml()
    assert (MODELS_DIR / "scene.xml").read_text() == scene_xml()
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "scene.xml"))
    assert m.ncam == 1 and m.nlight == 1 and m.nu == 2 and m.nsensor == 5
    for kind, n in ((mujoco.mjtObj.mjOBJ_BODY, m.nbody), (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
                    (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu), (mujoco.mjtObj.mjOBJ_SENSOR, m.nsensor)):
        for i in range(1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0, n):
            assert mujoco.mj_id2name(m, kind, i), f"unnamed {kind} {i}"


def test_clamped_link_frequencies_and_convergence():
    err10 = rest_frequencies(build_beam_spec(LinkParams(), 10).compile())[:3] / EB - 1
    err20 = rest_frequencies(build_beam_spec(LinkParams(), 20).compile())[:3] / EB - 1
    assert np.all(np.abs(err10) < [0.003, 0.01, 0.015])
    ratio = err10 / err20
    assert np.all((ratio > 3.5) & (ratio < 4.5))


@pytest.mark.parametrize("theta2_deg", [-90.0, -65.0, -36.39])
def test_mujoco_and_assumed_modes_frequencies_agree(theta2_deg):
    p = seed_params(4)
    ref = ReferenceMotion(p)
    t1, t2 = ref.configuration_at_theta2(math.radians(theta2_deg))
    m = build_model(p)
    q = np.zeros(m.nq)
    q[m.joint("theta1").qposadr[0]], q[m.joint("theta2").qposadr[0]] = t1, t2
    wm = rest_frequencies(m, q)[:2]
    wa = AssumedModesArm(p).natural_frequencies(t2, t1)[:2]
    np.testing.assert_allclose(wm, wa, rtol=0.02)


def test_linearization_matches_frozen_plant_below_second_mode():
    p = seed_params(4)
    ref = ReferenceMotion(p)
    th = math.radians(-65)
    P = frozen_plant(AssumedModesArm(p), th, "tip", ref)
    plant = MujocoPlant(p)
    q0 = np.zeros(10)
    q0[:2] = ref.configuration_at_theta2(th)
    plant.reset(q0)
    A, B = plant.linearization()
    C = np.hstack([plant.tip_jacobian(), np.zeros((2, plant.model.nv))])
    flex = np.sort(np.abs(P.poles()[np.abs(P.poles()) > 1e-6]))
    # Up to 20 rad/s (0.4 × the second flexible modes near 48 rad/s, whose damping differs:
    # stiffness-proportional in MuJoCo, ζ per mode in the model). Skip ±10 % around the
    # first two resonances, where a 0.1 % frequency shift moves the peak.
    w = np.logspace(-1, np.log10(20.0), 300)
    assert flex[4] > 40
    keep = np.all(np.abs(w[:, None] / flex[None, :4] - 1) > 0.1, axis=1)
    n = A.shape[0]
    for wi in w[keep]:
        Gm = C @ np.linalg.solve(1j * wi * np.eye(n) - A, B)
        Ga = P(1j * wi)
        # Stated tolerance: 2 % of the largest entry at each frequency (measured ≤ 1.6 %).
        assert np.max(np.abs(Gm - Ga)) < 0.02 * np.max(np.abs(Ga))


def test_analytic_model_predicts_mujoco_under_feedforward():
    from flexarm_mj.design import DesignSpec
    from flexarm_mj.model.trajectory import TipLine
    from flexarm_mj.simulation.runs import RunSpec, simulate

    spec = DesignSpec(line=TipLine(duration=8.0))
    r12 = simulate(RunSpec(plant="model12", controller="ff", settle=0.0, design=spec))
    rmj = simulate(RunSpec(plant="mujoco", controller="ff", settle=0.0, design=spec))
    gap = np.linalg.norm(r12.tip - rmj.tip, axis=1)
    dev = r12.tip_error
    # Stated tolerance, 8 s move: the tip paths differ by < 5 % of the deviation the
    # feed-forward leaves (measured 0.36 mm against 16.7 mm). For the 4 s move the gap is
    # 17 % (1.2 cm of 7.3 cm): geometric nonlinearity the small-deflection model lacks (README).
    assert gap.max() < 0.05 * dev.max()


def test_simulation_health_and_determinism():
    def run(seed):
        plant = MujocoPlant(seed_params())
        plant.reset(np.array([0.0, -1.2, 0.0, 0.0]))
        rng = np.random.default_rng(seed)
        out = []
        u = np.zeros(2)
        for k in range(2000):
            if k % 50 == 0:
                u = rng.uniform(-1, 1, 2) * np.array([5.0, 2.0])
            plant.step(u)
            out.append(plant.sensors())
        assert plant.data.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number == 0
        return np.array(out), plant.data.qpos.copy()

    a, qa = run(3)
    b, qb = run(3)
    assert np.array_equal(a, b) and np.array_equal(qa, qb)


def test_sensors_fresh_at_sample_instant():
    plant = MujocoPlant(seed_params())
    plant.reset(np.array([0.1, -1.0, 0.01, 0.0]))
    plant.step(np.array([2.0, -1.0]))
    d = plant.data
    s = plant.sensors()
    assert s[2] == d.qpos[plant._j1] and s[3] == d.qpos[plant._j2]
    assert np.allclose(s[:2], d.site_xpos[plant.model.site("tip").id][:2])


def test_divergence_is_an_error_not_numbers():
    # ω_max·dt ≈ 2.7 > 2 and no damping: MuJoCo's explicit joint stiffness blows up.
    plant = MujocoPlant(seed_params(damping_ratio=0.0), sim_dt=1e-3)
    plant.reset(np.array([0.0, -1.2, 0.02, 0.0]))
    with pytest.raises(SimulationDiverged, match=r"diverged at t = .* s"):
        for _ in range(2000):
            plant.step(np.zeros(2))


def test_non_integer_substeps_refused():
    with pytest.raises(ValueError, match="integer multiple"):
        MujocoPlant(seed_params(), control_dt=1.5e-4)


def test_the_loop_logs_each_ticks_configuration_from_the_live_view():
    """The loop copies MuJoCo's qpos through the plant's read-only ``q_view`` (no copy a
    tick): each logged row must be that tick's configuration, not the last one's."""
    from flexarm_mj.controllers.runtime import FeedForward
    from flexarm_mj.simulation.loop import run_loop

    ref = ReferenceMotion(seed_params())
    plant = MujocoPlant(control_dt=1e-3)
    plant.reset(np.r_[ref.joints(0.0)[0], 0.0, 0.0])
    with pytest.raises(ValueError):
        plant.q_view[0] = 1.0  # read-only: the loop's log cannot write MuJoCo's state
    res = run_loop(plant, FeedForward(ref, 1e-3), 0.2, reference=ref)
    assert np.array_equal(res.q[-1], plant.q)
    assert np.ptp(res.q[:, 0]) > 1e-4  # θ1 moves: the rows differ
    replay = MujocoPlant(control_dt=1e-3)
    replay.reset(np.r_[ref.joints(0.0)[0], 0.0, 0.0])
    for k in (0, 1, 57):  # the same torques on a fresh plant reach the logged rows
        while round(replay.time / 1e-3) < k:
            replay.step(res.torque[round(replay.time / 1e-3)])
        assert np.array_equal(res.q[k], replay.q)
