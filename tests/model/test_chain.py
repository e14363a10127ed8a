"""The geometrically exact hinge chain (flexarm_mj.model.chain) against independent truth, and
its least-squares tip inverse (flexarm_mj.model.chain_inverse)."""

import math

import numpy as np
import pytest

from flexarm_mj.errors import ParameterError, SimulationDiverged
from flexarm_mj.model.chain import HingeChain
from flexarm_mj.model.params import seed_params


def test_frequencies_equal_the_mujoco_chains_at_the_same_resolution():
    """Same layout, independent code (Kane's equations here, MuJoCo's composite rigid body
    algorithm there): the coupled frequencies at rest agree to rounding."""
    import mujoco

    from flexarm_mj.plants import mjcf

    p = seed_params()
    model = mjcf.build_model(p, 10)
    qpos = np.zeros(model.nq)
    qpos[model.joint("theta2").qposadr[0]] = -1.0
    np.testing.assert_allclose(HingeChain(p, 10).natural_frequencies((0.0, -1.0)),
                               mjcf.rest_frequencies(model, qpos), rtol=1e-8)
    assert mujoco.MjData(model) is not None


def test_a_fine_chain_agrees_with_the_assumed_modes_arm_at_small_deflection():
    """At rest (small-deflection linearisation) the chain's first coupled frequencies approach
    the assumed-modes arm's with 4 modes per link (converged to < 0.1 % there): the midpoint
    layout's error is second order in 1/N."""
    from flexarm_mj.model.arm import AssumedModesArm

    theta2 = math.radians(-65)
    am = AssumedModesArm(seed_params(4)).natural_frequencies(theta2)[:3]
    errors = [np.max(np.abs(HingeChain(seed_params(), n).natural_frequencies((0.0, theta2))[:3] / am - 1))
              for n in (10, 20)]
    assert errors[1] < 5e-3 and errors[1] < 0.35 * errors[0]


def test_under_an_end_moment_link_2_bends_into_the_circle_of_curvature_m_over_ei():
    """The large-deflection closed form (a uniform curvature M/EI; the beam closes into a
    circle at M = 2πEI/L): at hinge angles M/k the dynamics are at rest under a tip moment M
    held by the two motors, and link 2's tip in the elbow frame lies on the circle (exactly
    closed at 2πEI/L: the midpoint layout's polygon is a sum of roots of unity)."""
    p = seed_params()
    n = 20
    chain = HingeChain(p, n)
    link = p.link2
    for moment in (0.5 * link.EI / link.length, math.pi * link.EI / link.length, 2 * math.pi * link.EI / link.length):
        phi = moment * (link.length / n) / link.EI
        q = np.zeros(chain.nq)
        q[1:n + 1] = p.link1.length / n * moment / p.link1.EI  # the moment passes through the held elbow
        q[n + 2:] = phi
        tau = np.full(chain.nq, moment)
        tau[chain.joints] -= moment  # the motors hold: net zero on θ1 and θ2
        assert np.abs(chain.accelerations(q, np.zeros(chain.nq), tau)).max() < 1e-8
        tip = _in_elbow_frame(chain, q, n)
        r = link.EI / moment
        circle = np.array([r * math.sin(link.length / r), r * (1 - math.cos(link.length / r))])
        assert np.linalg.norm(tip - circle) < 2e-3 * link.length
    assert np.linalg.norm(tip) < 1e-12  # closed


def _in_elbow_frame(chain, q, n):
    """Link 2's tip relative to the elbow, in link 2's root frame: θ1, link 1's hinges and θ2
    set to zero put the elbow at (l1, 0) with link 2's root along x."""
    q2 = q.copy()
    q2[:n + 2] = 0.0
    return chain.tip(q2)[0] - np.array([chain.params.link1.length, 0.0])


def test_energy_is_conserved_without_damping():
    """Undamped, unforced: kinetic + spring energy stays constant to RK4's accuracy over 5 s."""
    p = seed_params().with_(damping_ratio=0.0)
    chain = HingeChain(p, 6)
    x0 = chain.rest((0.3, -1.0))
    x0[chain.nq:] = np.random.default_rng(0).normal(size=chain.nq) * 0.5
    X = chain.simulate(x0, np.zeros((5000, 2)), 1e-3)
    e = [chain.energy(x) for x in X[::250]]
    assert max(abs(v - e[0]) for v in e) < 1e-4 * e[0]


def test_a_chain_that_turns_a_hinge_past_pi_stops_with_when_and_why():
    chain = HingeChain(seed_params(), 4)
    with pytest.raises(SimulationDiverged, match="hinge chain") as err:
        chain.simulate(chain.rest((0.0, 0.0)), np.tile([0.0, 40.0], (3000, 1)), 1e-3)
    assert 0 < err.value.time < 3.0


def test_bad_chain_parameters_are_refused_naming_them():
    with pytest.raises(ParameterError, match="HingeChain.segments"):
        HingeChain(seed_params(), 1)
    from flexarm_mj.simulation.runs import RunSpec

    with pytest.raises(ParameterError, match="RunSpec.feedforward_chain"):
        RunSpec(feedforward="flexible", feedforward_chain=1)
    with pytest.raises(ParameterError, match="feedforward_chain"):
        RunSpec(feedforward="rigid", feedforward_chain=6)


def test_the_flexible_feedforwards_defaults_resolve_per_feedforward():
    """adapt "auto" and feedforward_chain None: the identified chain inverse with the flexible
    feed-forward (started from 2 static-correction modes), nothing with the rigid one."""
    from flexarm_mj.constants import CHAIN_START_MODEL, DEFAULT_ADAPT, DEFAULT_CHAIN_SEGMENTS
    from flexarm_mj.simulation.runs import RunSpec, nominal

    flex, rigid = RunSpec(feedforward="flexible"), RunSpec()
    assert (flex.adapt, flex.feedforward_chain) == (DEFAULT_ADAPT, DEFAULT_CHAIN_SEGMENTS)
    start = nominal(flex).params
    assert (start.n_modes, start.mode_basis) == CHAIN_START_MODEL
    assert (rigid.adapt, rigid.feedforward_chain, rigid.feedforward_modes) == (None, 0, None)
    am = RunSpec(feedforward="flexible", feedforward_chain=0, adapt=None)
    assert "feedforward_chain" not in am.to_dict() and "adapt" not in am.to_dict()


@pytest.mark.long
def test_the_chain_inverse_tracks_the_chain_and_the_mujoco_arm():
    """Gauss-Newton from the assumed-modes inverse: the chain's own tip RMS falls below
    0.3 mm, a fifth of where it starts, and the MuJoCo arm (10 segments, not the chain's 6)
    follows the chain inverse's torque to less than half the assumed-modes inverse's error
    (measured 0.33 against 2.09 mm)."""
    from flexarm_mj.simulation.runs import RunSpec, nominal, simulate

    chain = RunSpec(plant="mujoco", controller="ff", feedforward="flexible", adapt=None)
    rec = nominal(chain).summary()["chain"]
    assert rec["tip_rms_by_step_m"][-1] < min(3e-4, 0.2 * rec["tip_rms_by_step_m"][0])
    modes = RunSpec(plant="mujoco", controller="ff", feedforward="flexible", adapt=None, feedforward_chain=0,
                    feedforward_modes=2, feedforward_basis="static-correction")
    e_chain, e_modes = (simulate(s).metrics()["rms_tip_error_m"] for s in (chain, modes))
    assert e_chain < 0.5 * e_modes


def test_the_estimator_in_the_chain_recovers_a_known_payload():
    """Output-error least squares with the chain as the model: the plant is the chain with
    twice the payload and EI × 0.9; the fit returns them."""
    from flexarm_mj.simulation.adaptive import PROBE_RECORD_S, _chain_probe, estimate

    model = seed_params()
    truth = model.with_overrides({"payload_mass": 0.2, "link1.EI": 0.9 * 1.4, "link2.EI": 0.9 * 1.4})
    q0 = np.array([0.3, -1.2, 0.0, 0.0])
    ticks = int(round(PROBE_RECORD_S / 1e-3)) + 1
    values, residual = estimate("payload+EI", _chain_probe(truth, 4, q0, 1e-3, ticks), model, q0, 1e-3, chain=4)
    np.testing.assert_allclose(values, [0.2, 0.9], rtol=1e-3)
    assert residual < 1e-8


def test_the_default_estimator_tells_the_links_stiffness_apart():
    """payload+links+hubs (the default adaptation): one link stiffer and the other softer than
    the model, which one factor on both cannot fit, and other hub inertias; the chain is the
    plant, so the fit returns them."""
    from flexarm_mj.constants import DEFAULT_ADAPT
    from flexarm_mj.simulation.adaptive import PROBE_RECORD_S, _chain_probe, estimate, unknown_names

    model = seed_params()
    truth = model.with_overrides({"payload_mass": 0.2, "link1.EI": 1.2 * 1.4, "link2.EI": 0.8 * 1.4,
                                  "hub1_inertia": 1.3 * model.hub1_inertia, "hub2_inertia": 0.7 * model.hub2_inertia})
    q0 = np.array([0.3, -1.2, 0.0, 0.0])
    ticks = int(round(PROBE_RECORD_S / 1e-3)) + 1
    assert unknown_names(DEFAULT_ADAPT) == ["payload", "EI1", "EI2", "hub1", "hub2"]
    values, _ = estimate(DEFAULT_ADAPT, _chain_probe(truth, 4, q0, 1e-3, ticks), model, q0, 1e-3, chain=4)
    np.testing.assert_allclose(values, [0.2, 1.2, 0.8, 1.3, 0.7], rtol=1e-3)


def test_time_scaling_a_move_onto_itself_is_the_identity():
    from dataclasses import replace as _replace

    from flexarm_mj.model.chain_inverse import ChainNominal, _time_scaled
    from flexarm_mj.model.inversion import flexible_nominal
    from flexarm_mj.model.trajectory import TipLine

    base = flexible_nominal(seed_params(), TipLine(), 1e-3)
    torque = np.random.default_rng(1).normal(size=base._tick_u.shape)
    kept = {f: getattr(base, f) for f in ("params", "line", "settings", "t", "q", "qd", "qdd", "u_grid", "pre_s",
                                          "post_s")}
    prev = ChainNominal(**kept, tick_torque=torque)
    np.testing.assert_allclose(_time_scaled(prev, base, 1e-3), torque, atol=1e-12)
    faster = flexible_nominal(seed_params(), _replace(TipLine(), duration=2.0), 1e-3)
    assert np.abs(_time_scaled(prev, faster, 1e-3)).max() == pytest.approx(4 * np.abs(torque).max(), rel=0.05)


@pytest.mark.long
def test_a_fast_move_continues_from_a_slower_ones_inverse():
    """The 1.5 s move: from the small-deflection start (0.4 m off on the chain) the least
    squares stall at 23 mm; continued from the 1.75 s move's inverse (itself from the 2 s
    one's) they reach 2 mm (measured 2.02)."""
    from flexarm_mj.model.chain_inverse import ChainInverseSettings, chain_nominal
    from flexarm_mj.model.trajectory import TipLine

    p = seed_params(2, mode_basis="static-correction")
    rec = chain_nominal(p, TipLine(duration=1.5), 1e-3).chain
    assert rec["continued_from_s"] == 1.75 and rec["tip_rms_by_step_m"][-1] < 5e-3
    direct = chain_nominal(p, TipLine(duration=1.5), 1e-3, ChainInverseSettings(continuation_from_s=0.0)).chain
    assert direct["continued_from_s"] is None and direct["tip_rms_by_step_m"][-1] > 4 * rec["tip_rms_by_step_m"][-1]
