import math

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from flexarm_mj.controllers.runtime import DiscreteSchedule
from flexarm_mj.scheduling import (
    DesignPoint,
    NaiveScheduler,
    PaperScheduler,
    SchedulingError,
    frozen_stability_report,
    lyapunov_similarity,
    spd_sqrt,
    spectral_abscissa,
    theorem1_interpolation,
)


def hurwitz(rng, n):
    A = rng.normal(size=(n, n))
    return A - (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.1, 1.0)) * np.eye(n)


def spd(rng, n):
    X = rng.normal(size=(n, n))
    return X @ X.T + 0.1 * np.eye(n)


def lqr_gain(A, B):
    X = sla.solve_continuous_are(A, B, np.eye(A.shape[0]), np.eye(B.shape[1]))
    return -B.T @ X


def kalman_gain(A, C):
    Z = sla.solve_continuous_are(A.T, C.T, np.eye(A.shape[0]), np.eye(C.shape[0]))
    return -Z @ C.T


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 6))
def test_theorem1_interpolation_is_hurwitz(seed, n):
    rng = np.random.default_rng(seed)
    A0, A1, Q = hurwitz(rng, n), hurwitz(rng, n), spd(rng, n)
    T1 = lyapunov_similarity(A0, A1, Q)
    for lam in np.linspace(0, 1, 41):
        assert spectral_abscissa(theorem1_interpolation(A0, A1, lam, T1=T1)) < 0


def random_point(rng, theta, n=4, m=2, p=2):
    A = rng.normal(size=(n, n))
    B, C = rng.normal(size=(n, m)), rng.normal(size=(p, n))
    return DesignPoint(theta, A, B, C, lqr_gain(A, B), kalman_gain(A, C))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), lam=st.floats(0.0, 1.0))
def test_theorem2_and_corollary_on_random_systems(seed, lam):
    rng = np.random.default_rng(seed)
    p0, p1 = random_point(rng, 0.0), random_point(rng, 1.0)
    Al, Bl, Cl = rng.normal(size=(4, 4)), rng.normal(size=(4, 2)), rng.normal(size=(2, 4))
    sch = PaperScheduler([p0, p1], lambda th: (Al, Bl, Cl), Q=spd(rng, 4), cond_limit=1e8)
    try:
        F, L = sch.gains(lam)
    except SchedulingError:
        assume(False)
    assert spectral_abscissa(Al + Bl @ F) < 0
    assert spectral_abscissa(Al + L @ Cl) < 0


def test_gains_equal_design_gains_at_design_points():
    rng = np.random.default_rng(5)
    pts = [random_point(rng, float(k)) for k in range(3)]
    fam = lambda th: (pts[int(round(th))].A, pts[int(round(th))].B, pts[int(round(th))].C)  # noqa: E731
    sch = PaperScheduler(pts, fam)
    for p in pts:
        F, L = sch.gains(p.theta)
        np.testing.assert_allclose(F, p.F, rtol=1e-8, atol=1e-9 * np.abs(p.F).max())
        np.testing.assert_allclose(L, p.L, rtol=1e-8, atol=1e-9 * np.abs(p.L).max())


def test_q_scaling_leaves_interpolation_unchanged():
    rng = np.random.default_rng(9)
    A0, A1, Q = hurwitz(rng, 5), hurwitz(rng, 5), spd(rng, 5)
    np.testing.assert_allclose(theorem1_interpolation(A0, A1, 0.4, Q), theorem1_interpolation(A0, A1, 0.4, 7.5 * Q),
                               rtol=1e-9, atol=1e-12)


def test_spd_sqrt_of_slightly_asymmetric_matrix():
    rng = np.random.default_rng(2)
    P = spd(rng, 6)
    P[0, 1] += 1e-13
    R, Ri = spd_sqrt(P)
    np.testing.assert_allclose(R @ R, 0.5 * (P + P.T), rtol=1e-10)
    np.testing.assert_allclose(R @ Ri, np.eye(6), atol=1e-10)


def test_constructed_case_naive_unstable_paper_stable():
    # A = 0, B = C = I: A + BF = F. F0, F1 Hurwitz, their average has eigenvalues 4 and −6.
    F0 = np.array([[-1.0, 10.0], [0.0, -1.0]])
    F1 = np.array([[-1.0, 0.0], [10.0, -1.0]])
    A, I = np.zeros((2, 2)), np.eye(2)
    pts = [DesignPoint(0.0, A, I, I, F0, F0), DesignPoint(1.0, A, I, I, F1, F1)]
    fam = lambda th: (A, I, I)  # noqa: E731
    grid = np.linspace(0, 1, 101)
    naive = frozen_stability_report(NaiveScheduler(pts, fam), grid, margins=False)
    paper = frozen_stability_report(PaperScheduler(pts, fam), grid, margins=False)
    assert not naive.stable and naive.abscissa.max() > 3
    assert paper.stable and np.all(paper.lyapunov < 0)


def test_singular_sylvester_is_an_error_naming_the_point():
    # B = 0 at the intermediate point: T_F = 0 (the remark after Theorem 2).
    rng = np.random.default_rng(4)
    pts = [random_point(rng, 0.0), random_point(rng, 1.0)]
    Z = np.zeros((4, 2))
    sch = PaperScheduler(pts, lambda th: (pts[0].A, Z, pts[0].C))
    with pytest.raises(SchedulingError, match=r"theta = 28.6479 deg.*cond\(T_F\)"):
        sch.gains(0.5)


def test_gain_table_error_is_small_and_reported():
    rng = np.random.default_rng(12)
    p0 = random_point(rng, 0.0)
    p1 = DesignPoint(1.0, p0.A * 1.1, p0.B, p0.C, lqr_gain(p0.A * 1.1, p0.B), kalman_gain(p0.A * 1.1, p0.C))
    fam = lambda th: ((1 - th) * p0.A + th * p1.A, p0.B, p0.C)  # noqa: E731
    m = p0.B.shape[1]
    identity = (np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), np.eye(m))
    tab = DiscreteSchedule(PaperScheduler([p0, p1], fam), identity, 1e-3, table=201)
    err = tab.table_error()
    assert 0 < max(err.values()) < 1e-3


# ------------------------------------------------------------------ on the arm
@pytest.fixture(scope="module")
def bank():
    from flexarm_mj.controllers.builtin import controller_bank
    from flexarm_mj.design import paper_spec

    return controller_bank(paper_spec())


def test_paper_law_frozen_stable_on_arm(bank):
    grid = np.linspace(*bank.design.ref.theta2_range, 500)
    rep = frozen_stability_report(bank.scheduler("scheduled"), grid, margins=False)
    assert rep.stable and rep.abscissa.max() < -1.0
    assert np.all(rep.lyapunov < 0)


def test_schedule_continuous_across_shared_design_point(bank):
    sch = bank.scheduler("scheduled")
    mid = bank.design.points[1]
    Fm, Lm = sch.gains(mid - 1e-9)
    Fp, Lp = sch.gains(mid + 1e-9)
    assert np.linalg.norm(Fm - Fp) < 1e-5 * np.linalg.norm(Fm)
    assert np.linalg.norm(Lm - Lp) < 1e-5 * np.linalg.norm(Lm)


def test_intermediate_margins_measured_for_every_scheme(bank):
    """The paper's open question, measured: the NCF margin between design points."""
    grid = np.radians(np.linspace(-90, -65, 11))
    res = {n: frozen_stability_report(bank.scheduler(n), grid) for n in ("scheduled", "naive", "switching")}
    for r in res.values():
        assert r.margin[0] == pytest.approx(r.margin[-1], rel=0.05)  # both design points ≈ 1/γ
        assert r.margin[0] > 0.2
    # Measured: the paper's law keeps frozen stability but its margin collapses to ~0.004
    # mid-interval; naive interpolation keeps ~0.11 (README, "Intermediate points").
    assert res["scheduled"].margin[1:-1].min() < 0.02 < res["naive"].margin[1:-1].min()
    _ = math


def test_robust_design_keeps_margin_between_design_points():
    from flexarm_mj.controllers.builtin import controller_bank
    from flexarm_mj.design import DesignSpec

    bank = controller_bank(DesignSpec())
    grid = np.radians(np.linspace(-90, -65, 11))
    rep = frozen_stability_report(bank.scheduler("scheduled"), grid)
    # Measured: min 0.15 between −90° and −65° against 1/γ ≈ 0.17 at the design points.
    assert rep.stable and rep.margin.min() > 0.5 * rep.margin[0]


@pytest.mark.long
def test_default_law_gains_continuous_with_bounded_rate():
    """The default (robust) design's scheduled gains along θ2: continuous, with a bounded
    rate. Measured by differences on grids of 271, 1081 and 4321 points: ‖dF/dθ2‖ ≤ 2.33 /rad
    and ‖dL/dθ2‖ → 895, 1050, 1108 /rad, converging to the one-sided derivative at −90°
    (≈ 1130 /rad, under 10 % of ‖L‖ per radian); the test states 1400 /rad."""
    from flexarm_mj.analysis.certify import schedule_profile
    from flexarm_mj.controllers.builtin import controller_bank
    from flexarm_mj.design import DesignSpec

    bank = controller_bank(DesignSpec())
    lo, hi = bank.design.ref.theta2_range
    prof = schedule_profile(bank, np.linspace(lo, hi, 1081))["scheduled"]
    fine = schedule_profile(bank, np.linspace(lo, hi, 4321))["scheduled"]
    assert fine["max_dF_per_rad"] < 2.8 and fine["max_dL_per_rad"] < 1400
    # Continuity: a four times finer grid finds rates within 10 % (a jump would grow 4x).
    assert fine["max_dF_per_rad"] < 1.1 * prof["max_dF_per_rad"]
    assert fine["max_dL_per_rad"] < 1.1 * prof["max_dL_per_rad"]


def test_shared_eigenvalue_is_reported_by_the_strict_check():
    # A_λ = A0 + B0 F0 − ... chosen so that A_λ and Ā_F share eigenvalues exactly: take the
    # intermediate plant equal to the closed loop at the first design point.
    rng = np.random.default_rng(21)
    p0, p1 = random_point(rng, 0.0), random_point(rng, 1.0)
    AF0 = p0.A + p0.B @ p0.F
    sch = PaperScheduler([p0, p1], lambda th: (AF0, p0.B, p0.C))
    with pytest.raises(SchedulingError, match="Eq. 32 has no unique solution at theta = 0.0000 deg"):
        sch.transforms(0.0, strict=True)
