"""The flexible arm's stable inversion (flexarm_mj.model.inversion) and the flexible
feed-forward in runs: the must-holds of the feed-forward issue, each a test."""

import math
from dataclasses import replace

import numpy as np
import pytest

from flexarm_mj.design import ArmDesign, DesignSpec
from flexarm_mj.errors import NumericalError, ParameterError
from flexarm_mj.model.arm import AssumedModesArm
from flexarm_mj.model.inversion import InversionSettings, flexible_nominal, stable_inversion, zero_dynamics_rates
from flexarm_mj.model.linearize import frozen_matrices, linearize, motion_matrices
from flexarm_mj.model.params import seed_params
from flexarm_mj.model.trajectory import ReferenceMotion, TipLine
from flexarm_mj.plants.analytic import AnalyticPlant
from flexarm_mj.simulation.runs import RunSpec, simulate, with_duration

FREE = InversionSettings(torque_limits=None)

#: The assumed-modes stable inverse alone (what these tests are about): no hinge chain, no adaptation.
AM_INVERSE = {"feedforward_chain": 0, "adapt": None}


@pytest.fixture(scope="module")
def nominal4():
    """The default 4 s move's inverse on the design model (1 mode per link)."""
    return stable_inversion(seed_params(), TipLine(), FREE)


def open_loop_error(nom, params, dt, settle=1.0):
    """(times, tip error) of the nominal's torque applied open loop to the analytic arm."""
    plant = AnalyticPlant(params, dt)
    plant.reset(nom.q[0])
    times = nom.t_start + np.arange(int(round((nom.line.duration + settle - nom.t_start) / dt)) + 1) * dt
    S = nom.sample(times)
    err = np.empty(times.size)
    for k in range(times.size):
        s = plant.sensors()
        err[k] = math.hypot(*(s[:2] - S["tip"][k]))
        plant.step(S["u"][k])
    return times, err


def rms(a):
    return float(np.sqrt(np.mean(np.asarray(a) ** 2)))


def rms_after(times, err):
    return rms(err[times >= 0])


def test_batch_dynamics_equal_the_scalar_model():
    rng = np.random.default_rng(3)
    for n in (1, 2):
        arm = AssumedModesArm(seed_params(n))
        q, qd, qdd = (rng.normal(size=(4, arm.nq)) * s for s in (0.2, 1.0, 1.0))
        R = arm.inverse_dynamics_batch(q, qd, qdd)
        for i in range(4):
            M, C = arm._mass_and_velocity_terms(q[i], qd[i])
            np.testing.assert_allclose(R[i], M @ qdd[i] + C + arm.D @ qd[i] + arm.K @ q[i], atol=1e-12)
            np.testing.assert_allclose(arm.tip_positions(q)[i], arm.tip_position(q[i]), atol=1e-14)


def test_the_force_jacobians_are_the_complex_step_derivatives_of_the_forces():
    """AssumedModesArm.force_jacobians_batch (∂τ/∂q̈ = M, ∂τ/∂q̇ and ∂τ/∂q in closed form, the
    latter through the f_k's Hessians) against complex steps of inverse_dynamics_batch, every
    row."""
    rng = np.random.default_rng(4)
    for n in (1, 2):
        arm = AssumedModesArm(seed_params(n))
        q, qd, qdd = (rng.normal(size=(3, arm.nq)) * s for s in (0.2, 1.0, 1.0))
        got = arm.force_jacobians_batch(q, qd, qdd)
        for which, J in enumerate(got):
            for m in range(arm.nq):
                x = [a.astype(complex) for a in (q, qd, qdd)]
                x[which][:, m] += 1e-30j
                col = arm.inverse_dynamics_batch(*x).imag / 1e-30
                np.testing.assert_allclose(J[:, :, m], col, rtol=1e-12, atol=1e-12 * np.abs(col).max())


def test_the_banded_newton_jacobian_is_the_residuals_complex_step_jacobian():
    """The collocation's banded Jacobian (tip rows by complex step, flexible rows from the
    force Jacobians and the central differences) against the dense Jacobian of its residual
    by complex step, one unknown at a time, on a short grid: equal entries inside the band,
    and the residual has none outside it."""
    from flexarm_mj.model.inversion import _Collocation

    rng = np.random.default_rng(8)
    for n in (1, 2):
        arm = AssumedModesArm(seed_params(n))
        N, h = 10, 5e-3
        col = _Collocation(arm, np.arange(N + 1) * h, h)
        Q = rng.normal(size=(N + 1, arm.nq)) * 0.1
        tip_d = rng.normal(size=(N + 1, 2))
        size, bw = (N + 1) * arm.nq, col.bw
        dense = np.empty((size, size))
        for u in range(size):
            P = Q.astype(complex)
            P.reshape(-1)[u] += 1e-30j
            dense[:, u] = col.residual(P, tip_d).imag.ravel() / 1e-30
        r, c = np.indices(dense.shape)
        band = np.abs(r - c) <= bw
        assert not np.any(dense[~band])
        ab = col.jacobian(Q)
        np.testing.assert_allclose(ab[2 * bw + r[band] - c[band], c[band]], dense[band], rtol=1e-12,
                                   atol=1e-12 * np.abs(dense).max())


def test_zero_dynamics_are_hyperbolic_and_set_the_windows(nominal4):
    z = zero_dynamics_rates(seed_params(), np.radians([0.0, -65.0]))
    assert z[0] == pytest.approx(27.43, abs=0.01)  # the slowest zero, 1/s
    assert nominal4.zero_rate == pytest.approx(z[0], rel=1e-3)
    assert nominal4.pre_s == pytest.approx(math.log(1e6) / z[0], abs=1e-3)


def test_exact_nonlinear_inverse_tracks_the_line_on_its_model():
    """Where the nonlinear inverse exists (a 12 s move), its torque applied open loop to
    the model it was computed on reproduces the line to 1e-3 mm RMS."""
    s = replace(FREE, control_dt=5e-3, substeps=1, method="nonlinear")
    nom = stable_inversion(seed_params(), TipLine(duration=12.0), s)
    assert nom.residual < s.tol and nom.iterations <= 10
    t, e = open_loop_error(nom, seed_params(), 5e-3)
    assert rms_after(t, e) < 1e-6


def test_linear_inverse_on_the_nonlinear_model_to_the_stated_tolerance():
    """The first-order inverse (method "linear") leaves the neglected second-order terms:
    3.1 mm RMS for the 4 s move (README), falling like T⁻⁴ (0.16 mm at 8 s); the rigid
    feed-forward leaves 58 mm."""
    lin = replace(FREE, method="linear")
    nom4 = stable_inversion(seed_params(), TipLine(), lin)
    assert nom4.iterations == 1 and nom4.stopped == "one step"
    t, e = open_loop_error(nom4, seed_params(), 1e-3)
    r4 = rms_after(t, e)
    assert 2.5e-3 < r4 < 3.5e-3
    nom8 = stable_inversion(seed_params(), TipLine(duration=8.0), lin)
    t8, e8 = open_loop_error(nom8, seed_params(), 1e-3)
    r8 = rms_after(t8, e8)
    assert r8 < 0.2e-3 and r4 / r8 > 12  # T⁻⁴ would be 16
    rigid = simulate(RunSpec(plant="model8", controller="ff")).metrics()["rms_tip_error_m"]
    assert rigid > 10 * r4


def test_iterative_inverse_tracks_the_line_on_its_model_to_a_hundredth_of_a_millimetre(nominal4):
    """Bayo's iteration (the default) removes the second-order terms the linear inverse
    leaves: the 4 s move's torque, open loop on model8, keeps the tip within 0.05 mm RMS
    of the line (0.008 measured; target 0.5 mm), and the iteration stops at its smallest
    residual: one step further the residual grows (no exact inverse: the decoupling
    singularity), so asking for more iterations returns the same nominal."""
    nom = nominal4
    assert nom.settings.method == "iterative" and nom.stopped == "smallest residual" and 2 <= nom.iterations <= 10
    t, e = open_loop_error(nom, seed_params(), 1e-3)
    assert rms_after(t, e) < 5e-5 and e.max() < 1.5e-4
    lin = stable_inversion(seed_params(), TipLine(), replace(FREE, method="linear"))
    assert nom.residual < 0.05 * lin.residual
    capped = stable_inversion(seed_params(), TipLine(), replace(FREE, max_iter=nom.iterations - 1))
    assert capped.stopped == "max_iter" and capped.residual > nom.residual
    more = stable_inversion(seed_params(), TipLine(), replace(FREE, max_iter=50))
    np.testing.assert_array_equal(more.u_grid, nom.u_grid)
    # where the exact inverse exists (8 s), the iteration converges to it
    nom8 = stable_inversion(seed_params(), TipLine(duration=8.0), replace(FREE, tol=1e-8))
    assert nom8.stopped == "converged" and nom8.residual < 1e-8
    t8, e8 = open_loop_error(nom8, seed_params(), 1e-3)
    assert rms_after(t8, e8) < 1e-6


def test_nominal_starts_and_ends_at_rest_and_its_torque_is_smooth(nominal4):
    nom = nominal4
    assert np.all(nom.q[0, 2:] == 0) and np.all(nom.q[-1, 2:] == 0)
    assert nom.start_rate < 1e-5 and np.max(np.abs(nom.qd[-2])) < 1e-5  # rad/s (decay 1e-6)
    peak = np.abs(nom.u_grid).max()
    assert np.all(np.abs(nom.u_grid[[0, -1]]) < 1e-5 * peak)  # no step at the window ends
    assert np.abs(np.diff(nom.u_grid, axis=0)).max() < 0.03 * peak  # no step anywhere
    # the truncated bell's acceleration jump becomes a torque step: the check above can fail
    cut = stable_inversion(seed_params(), TipLine(speed_profile="truncated"), FREE)
    assert np.abs(np.diff(cut.u_grid, axis=0)).max() > 0.5 * np.abs(cut.u_grid).max()
    # the tip holds still during the pre-actuation on the model
    t, e = open_loop_error(nom, seed_params(), 1e-3)
    assert e[t < 0].max() < 1e-6


def test_rigid_inverse_recovered_as_the_links_stiffen():
    p = seed_params()
    gaps = []
    for f in (1e2, 1e4):
        ps = replace(p, link1=replace(p.link1, EI=p.link1.EI * f), link2=replace(p.link2, EI=p.link2.EI * f))
        nom = stable_inversion(ps, TipLine(), FREE)
        rigid = ReferenceMotion(ps, TipLine()).sample(nom.t)
        gaps.append(np.abs(nom.u_grid - rigid["u"]).max() / np.abs(rigid["u"]).max())
        theta = ReferenceMotion(ps, TipLine()).sample(np.clip(nom.t, 0, 4))["theta"]
        assert np.abs(nom.q[:, :2] - theta).max() < 0.2 / f  # rad; 1.0e-3 at 1e2, 1.0e-5 at 1e4
    assert gaps[1] < 2e-3 and gaps[0] / gaps[1] > 10  # ∝ 1/EI


def test_move_too_fast_for_the_actuators_is_refused_before_running(monkeypatch):
    import flexarm_mj.simulation.runs as runs

    def no_plant(spec):
        raise AssertionError("a plant was built")

    monkeypatch.setattr(runs, "make_plant", no_plant)
    spec = with_duration(RunSpec(plant="mujoco", controller="ff", feedforward="flexible", **AM_INVERSE), 0.5)
    with pytest.raises(ParameterError, match=r"t = -?\d+\.\d+ s .*joint [12]"):
        runs.simulate(spec)


def test_inverse_is_shared_read_only_and_its_limits_checked_on_every_call():
    """stable_inversion is computed once per process for equal arguments: a run's nominal is
    the user's (same arrays, read-only), and the torque limits of a call are checked even
    when the unlimited inverse is already cached. (Every object compared is made in this
    test: another test may clear the process's cache, clear_inverse_cache, in between.)"""
    mine = stable_inversion(seed_params(), TipLine(), FREE)
    assert flexible_nominal(seed_params(), TipLine()).q is mine.q
    with pytest.raises(ValueError, match="read-only"):
        mine.u_grid[0, 0] = 1.0
    fast = TipLine(duration=0.5)
    free = stable_inversion(seed_params(), fast, FREE)  # cached without limits
    with pytest.raises(ParameterError, match=r"joint [12]"):
        stable_inversion(seed_params(), fast)  # the default limits
    limited = stable_inversion(seed_params(), TipLine(), replace(FREE, torque_limits=(50.0, 20.0)))
    assert limited.settings.torque_limits == (50.0, 20.0) and limited.q is mine.q
    assert free.settings.torque_limits is None


def test_nonlinear_inverse_stops_at_the_decoupling_singularity(nominal4):
    """The 4 s move bends link 1 by ~10 cm; J M⁻¹ B changes sign along it, and the
    nonlinear method says so instead of returning a wrong answer."""
    arm = AssumedModesArm(seed_params())

    def det(q):
        return np.linalg.det(arm.tip_jacobian(q) @ np.linalg.solve(arm.mass_matrix(q), arm.B))

    d = np.array([det(q) for q in nominal4.q[::50]])
    assert det(nominal4.q[0]) == pytest.approx(-0.0210, abs=2e-4) and d.max() > 0
    assert 0.08 < nominal4.max_deflection()[0] < 0.12
    with pytest.raises(NumericalError, match="decoupling"):
        stable_inversion(seed_params(), TipLine(), replace(FREE, control_dt=5e-3, substeps=1, method="nonlinear",
                                                           max_iter=8))


def test_linearization_along_the_flexible_nominal_matches_finite_differences(nominal4):
    arm = AssumedModesArm(seed_params())
    nq = arm.nq
    for t in (0.8, 2.0, 3.1):
        q, qd, qdd, u = nominal4.state(t)
        assert np.abs(q[2:]).max() > 1e-3 and np.abs(qd).max() > 0.05  # bent and moving
        lin = linearize(arm, q, qd, u, qdd_nominal=qdd)
        x = np.concatenate([q, qd])

        def f(x, u=u):
            return np.concatenate([x[nq:], arm.forward_dynamics(x[:nq], x[nq:], u)])

        h = 1e-6
        A = np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(2 * nq)])
        B = np.column_stack([(f(x, u + h * e) - f(x, u - h * e)) / (2 * h) for e in np.eye(2)])
        np.testing.assert_allclose(lin.A, A, rtol=1e-5, atol=1e-5 * np.abs(A).max())
        np.testing.assert_allclose(lin.B, B, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(lin.W[nq:], f(x)[nq:] - qdd, atol=1e-2 * np.abs(qdd).max())


def test_motion_linearization_at_rest_is_the_frozen_family():
    arm = AssumedModesArm(seed_params())
    ref = ReferenceMotion(seed_params())

    class AtRest:  # a nominal that stands still at each path configuration
        def state(self, t):
            q = np.zeros(arm.nq)
            q[:2] = ref.joints(t)[0]
            return q, np.zeros(arm.nq), np.zeros(arm.nq), np.zeros(2)

    for deg in (-80.0, -50.0):
        th = math.radians(deg)
        for a, b in zip(motion_matrices(arm, AtRest(), th, "both", ref), frozen_matrices(arm, th, "both", ref)):
            np.testing.assert_allclose(a, b, atol=1e-6 * np.abs(b).max())


def test_design_on_plants_along_the_motion_changes_gamma_min():
    rest, motion = ArmDesign(DesignSpec()), ArmDesign(DesignSpec(linearization="motion"))
    th = math.radians(-65.0)
    from flexarm_mj.robust import gamma_min

    g0, g1 = gamma_min(rest.shaped(th)), gamma_min(motion.shaped(th))
    assert abs(g1 - g0) > 0.05 and 1 < g1 < 10
    with pytest.raises(ParameterError, match="linearization"):
        DesignSpec(linearization="moving")


def test_compiled_nominal_sample_is_numpys_interpolation_bit_for_bit():
    """FlexibleNominal.sample is compiled (a controller may call it every tick); it must give
    exactly what np.interp of each column gives (left/right: end values for q, zero for the
    rates), and the tick torque of the period a time starts, zero outside the window."""
    nom = flexible_nominal(seed_params(), TipLine())
    dt = nom.settings.control_dt
    rng = np.random.default_rng(3)
    t = np.concatenate([np.arange(-600, 4700) * dt, rng.uniform(-1.0, 5.5, 5000), nom.t[::7], [nom.t[0], nom.t[-1]]])
    got = nom.sample(t)
    col = lambda a, j, **kw: np.interp(t, nom.t, a[:, j], **kw)  # noqa: E731
    want_q = np.column_stack([col(nom.q, j) for j in range(nom.q.shape[1])])
    want_qd = np.column_stack([col(nom.qd, j, left=0.0, right=0.0) for j in range(2)])
    want_qdd = np.column_stack([col(nom.qdd, j, left=0.0, right=0.0) for j in range(2)])
    k = np.rint((t - nom.t_start) / dt).astype(int)
    inside = (k >= 0) & (k < nom._tick_u.shape[0])
    want_u = np.zeros((t.size, 2))
    want_u[inside] = nom._tick_u[k[inside]]
    for name, want in (("q", want_q), ("theta_d", want_qd), ("theta_dd", want_qdd), ("u", want_u)):
        assert np.array_equal(got[name], want), name
    assert np.array_equal(got["theta"], want_q[:, :2]) and np.array_equal(got["tip"], nom.line.tip(t)[0])
    assert nom.sample(0.25)["q"].shape == (1, nom.q.shape[1])  # a scalar is one time


def test_flexible_feedforward_run_starts_before_the_move_and_is_reproducible():
    spec = RunSpec(plant="model8", controller="ff", feedforward="flexible", **AM_INVERSE, settle=0.5)
    a, b = simulate(spec), simulate(spec)
    assert a.t[0] == pytest.approx(-a.meta["inverse"]["pre_s"]) and a.t[0] < -0.4
    assert a.metrics() == b.metrics()
    m = a.metrics()
    assert m["rms_tip_error_m"] < 3.5e-3 and m["max_tip_error_pre_m"] < 1e-5
    assert a.meta["feedforward"] == "flexible" and spec.to_dict()["feedforward"] == "flexible"
    # the record names the inverse's method (a store never mixes methods); rigid runs' keys are as before
    assert spec.to_dict()["feedforward_method"] == "iterative"
    assert "feedforward_method" not in RunSpec(plant="model8", controller="ff").to_dict()
    # the feedback acts on deviations from the flexible nominal's joint angles, not the rigid ones
    fb = simulate(RunSpec(plant="model8", controller="scheduled", feedforward="flexible", **AM_INVERSE, settle=0.5))
    assert fb.stable and np.abs(fb.theta_ref - ReferenceMotion(seed_params()).sample(fb.t)["theta"]).max() > 1e-3


def test_run_spec_refuses_bad_feedforward_values():
    with pytest.raises(ParameterError, match="feedforward must be one of"):
        RunSpec(feedforward="exact")
    with pytest.raises(ParameterError, match="feedforward_modes"):
        RunSpec(feedforward="flexible", feedforward_modes=9)
    with pytest.raises(ParameterError, match="RunSpec.feedforward_basis must be one of"):
        RunSpec(feedforward="flexible", feedforward_modes=2, feedforward_basis="pinned")
    with pytest.raises(ParameterError, match=r"'static-correction' needs feedforward_modes in 2\.\.8.*got 1 mode"):
        RunSpec(feedforward="flexible", feedforward_basis="static-correction")  # the design model's 1 mode
    sc2 = seed_params(2, mode_basis="static-correction")
    with pytest.raises(ParameterError, match="'static-correction' .the design model's. needs feedforward_modes"):
        RunSpec(feedforward="flexible", feedforward_modes=1, design=DesignSpec(params=sc2))
    with pytest.raises(ParameterError, match="RunSpec.plant model8 has 1 mode per link; .*'static-correction' needs 2"):
        RunSpec(plant="model8", plant_params=sc2)
    with pytest.raises(ParameterError, match="method"):
        InversionSettings(method="fast")


def test_the_flexible_inverse_is_computed_on_the_design_models_basis_unless_told(monkeypatch):
    from flexarm_mj.controllers.builtin import nominal_motion

    monkeypatch.setattr("flexarm_mj.model.inversion.flexible_nominal", lambda params, line, dt: params)
    sc2 = DesignSpec(params=seed_params(2, mode_basis="static-correction"))
    assert nominal_motion(sc2, "flexible") == sc2.params
    assert nominal_motion(sc2, "flexible", basis="clamped-free") == seed_params(2)
    assert nominal_motion(DesignSpec(), "flexible", 2, basis="static-correction") == sc2.params
    assert nominal_motion(DesignSpec(), "flexible") == seed_params()


def test_smooth_profile_starts_and_ends_with_zero_acceleration():
    for prof in ("smooth", "truncated"):
        line = TipLine(speed_profile=prof)
        t = np.linspace(0.0, line.duration, 200001)
        s, sd, sdd = line.profile(t)
        assert s[0] == 0 and s[-1] == pytest.approx(1.0, abs=1e-12) and np.all(sd >= 0)
        assert np.trapezoid(sd, t) == pytest.approx(1.0, abs=1e-9)
        np.testing.assert_allclose(np.gradient(sd, t)[1:-1], sdd[1:-1], atol=1e-6)
        edge = abs(line.profile(np.array([1e-9]))[2][0])
        assert (edge < 1e-6) if prof == "smooth" else (edge > 0.01)
    with pytest.raises(ParameterError, match="speed_profile"):
        TipLine(speed_profile="cubic")


def test_a_study_runs_both_feedforwards_side_by_side(tmp_path):
    from flexarm_mj.studies import StudySpec, sweep

    spec = StudySpec.from_dict({"name": "ff_both", "plants": ["model8"], "controllers": ["ff"],
                                "feedforwards": ["rigid", "flexible"], "dimensions": {"duration": {"grid": [6.0]}}})
    rows = sweep(spec, tmp_path, workers=1, progress=False, figures=False)
    by = {r["feedforward"]: r for r in rows}
    assert set(by) == {"rigid", "flexible"} and all(r["status"] == "stable" for r in rows)
    assert by["flexible"]["rms_tip_error_m"] < 0.1 * by["rigid"]["rms_tip_error_m"]
    assert "model8,ff+flexible," in (tmp_path / "summary.csv").read_text()
    from flexarm_mj.studies.runner import expand_runs

    # the inverse's basis reaches every flexible run of a study, and its key
    sc = StudySpec.from_dict({"name": "ff_sc", "plants": ["model8"], "controllers": ["ff"], "feedforwards": ["flexible"],
                              "feedforward_modes": 2, "feedforward_basis": "static-correction"})
    (job,) = expand_runs(sc)
    assert job.run.feedforward_basis == "static-correction"
    assert job.key != replace(job, run=replace(job.run, feedforward_basis="clamped-free")).key
    assert sc.to_dict()["feedforward_basis"] == "static-correction" and "feedforward_basis" not in spec.to_dict()
    for bad, msg in (({"feedforwards": ["exact"]}, "feedforwards"), ({"feedforward_modes": 9}, "feedforward_modes"),
                     ({"feedforward_basis": "static-correction"}, "feedforward_basis 'static-correction' needs"),
                     ({"design": {"linearization": "x"}}, "design.linearization")):
        with pytest.raises(ParameterError, match=msg):
            StudySpec.from_dict({"name": "bad", **bad})


def test_cli_runs_the_flexible_feedforward_and_refuses_a_move_too_fast(capsys):
    import json

    from flexarm_mj.apps.cli import main

    assert main(["simulate", "--ff", "flexible", "--ff-chain", "0", "--adapt", "none", "--controller", "ff",
                 "--settle", "0.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["run"]["feedforward"] == "flexible" and out["rms_tip_error_m"] < 5e-3
    assert main(["simulate", "--ff", "flexible", "--controller", "ff", "--duration", "0.5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "joint" in err[0] and "t = " in err[0]


def test_decoupling_matrix_tends_to_singular_as_modes_are_added():
    """The tip's instantaneous response to the torques, J M⁻¹ B at rest, loses a direction
    as the assumed-modes model approaches the continuous beams (why the exact nonlinear
    inverse of the truncated model is fragile)."""
    sv = []
    for n in (1, 2, 3, 4):
        arm = AssumedModesArm(seed_params(n))
        q = np.zeros(arm.nq)
        q[1] = math.radians(-65.0)
        sv.append(np.linalg.svd(arm.tip_jacobian(q) @ np.linalg.solve(arm.mass_matrix(q), arm.B))[1][-1])
    assert all(b < 0.2 * a for a, b in zip(sv, sv[1:])) and sv[-1] < 1e-5 < sv[0]  # 8.2e-3 ... 1.3e-6


def _feedforward_benchmark():
    """scripts/bench_feedforward.py as a module (what the README's flexible-ff blocks come from)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "bench_feedforward.py"
    spec = importlib.util.spec_from_file_location("bench_feedforward", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_feedforward_benchmark_times_computed_inverses_not_the_cache():
    """Found regenerating the README: once inverses were cached per process, the benchmark's
    best-of-3 timed the cache (0.00 s for the 4 s inverse). Its timing now computes afresh:
    every repeat returns a new nominal, with its own compute time."""
    bench = _feedforward_benchmark()
    settings = InversionSettings(torque_limits=None, method="linear")
    stable_inversion(seed_params(), TipLine(), settings)  # in the cache before the benchmark
    best, nominals = bench.inverse_time(seed_params(), TipLine(), settings, repeat=2)
    assert len({id(n) for n in nominals}) == 2 and best >= 0.5 * min(n.compute_s for n in nominals) > 0


def test_the_mujoco_chains_decoupling_matrix_is_singular_like_the_continuous_beams():
    """README ("What stops it"): MuJoCo's hinge chain, like the assumed-modes model as modes
    are added, has a tip that does not respond at once to the torques in one direction:
    σ_min(J M⁻¹ B) at rest is 3.3e-5 with 2 segments per link and rounding-level (4e-16)
    with the default 10."""
    from flexarm_mj.analysis.feedforward import chain_decoupling_sv

    sv = chain_decoupling_sv(seed_params(), segments=(2, 10))
    assert sv[2] > 1e-6 and sv[10] < 1e-12


def test_the_slope_the_modes_miss_at_link_1s_tip_is_most_of_the_elbow_angles_error_on_mujoco():
    """README ("What stops it"): on MuJoCo under the flexible feed-forward alone (model8
    inverse, 4 s move) the elbow angle departs from the nominal's by about 20 mrad RMS, and
    mostly by the tip slope the clamped-free modes miss under the elbow motor's reaction:
    adding (l/EI − the modes' static tip compliance)·u2 to the nominal θ2 halves it."""
    r = simulate(RunSpec(plant="mujoco", controller="ff", feedforward="flexible", **AM_INVERSE))
    k = r.t >= 0
    modal, beam = AssumedModesArm(seed_params()).link1_tip_moment_compliance()
    dev = r.sensors[k, 3] - r.theta_ref[k, 1]
    corrected = dev - (beam - modal) * r.torque[k, 1]
    assert rms(dev) > 0.015 and rms(corrected) < 0.5 * rms(dev)


def test_the_static_correction_inverse_tracks_its_own_model_and_starts_at_rest():
    """The inverse is the same method on any basis: on the 2-mode model whose last mode is
    the static correction, its torque, open loop on that model, keeps the tip within
    0.5 mm RMS of the line (0.44 measured; 0.43 with two clamped-free modes) and the
    pre-actuation leaves the tip still."""
    p = seed_params(2, mode_basis="static-correction")
    nom = stable_inversion(p, TipLine(), FREE)
    assert nom.params.mode_basis == "static-correction" and nom.start_rate < 1e-5
    t, e = open_loop_error(nom, p, 1e-3)
    assert rms_after(t, e) < 5e-4 and e[t < 0].max() < 1e-6


def test_the_static_correction_removes_most_of_the_elbow_angles_error_on_mujoco():
    """README ("What stops it"): the same 2-mode inverse with the last clamped-free mode
    replaced by the static correction (link 1's tip slope under the elbow torque as the
    beam's) more than halves the elbow angle's RMS deviation from the nominal on MuJoCo
    under the feed-forward alone (11.9 -> 5.5 mrad measured), and the tip's error falls
    with it (2.41 -> 2.09 mm)."""
    out = {}
    for basis in ("clamped-free", "static-correction"):
        r = simulate(RunSpec(plant="mujoco", controller="ff", feedforward="flexible", **AM_INVERSE, feedforward_modes=2,
                             feedforward_basis=basis))
        k = r.t >= 0
        out[basis] = rms(r.sensors[k, 3] - r.theta_ref[k, 1]), rms(np.hypot(*(r.sensors[k, :2] - r.tip_ref[k]).T))
    (elbow_cf, tip_cf), (elbow_sc, tip_sc) = out["clamped-free"], out["static-correction"]
    assert elbow_sc < 0.5 * elbow_cf and tip_sc < tip_cf
