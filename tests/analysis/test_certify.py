"""The rate-bounded certificate on an LPV system whose destabilizing rate is known, checked
against simulation; its split for block-triangular families; and on the arm (a 2 % bracket of
the recorded bound by default, both schemes' whole bisection heavy)."""

import functools
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from flexarm_mj.analysis.certify import lyapunov_rate_certificate, rate_certificate
from flexarm_mj.errors import ParameterError
from flexarm_mj.robust.lpv import RateLMI

A0 = np.array([[-1.0, 10.0], [0.0, -1.0]])
S = np.array([[0.0, -1.0], [1.0, 0.0]])


def rot(t):
    return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])


def a_of(theta):
    # Frozen-stable for every θ (eigenvalues −1, −1). With θ̇ = ω, z = R(θ)ᵀx obeys
    # ż = (A0 − ωS) z, unstable once ω(10 + ω) < −1: for ω < −0.1010 (exact root of
    # ω² + 10ω + 1 = 0), so no certificate may exceed 0.1010 rad/s.
    return rot(theta) @ A0 @ rot(theta).T


NU_CRIT = (10 - math.sqrt(96)) / 2  # 0.10102


def growth(rate, T):
    """‖x(T)‖ from x(0) = e1 with θ = rate·t: x = R(θ) z, ż = (A0 − rate·S) z (a_of's
    comment), so ‖x(T)‖ = ‖expm((A0 − rate·S) T) e1‖, R being a rotation."""
    return np.linalg.norm(expm((A0 - rate * S) * T)[:, 0])


def test_the_rotating_familys_growth_is_its_simulation():
    """The closed form of :func:`growth` against a direct simulation of ẋ = A(rate·t) x."""
    for rate, T in ((0.09, 30.0), (-0.2, 30.0)):
        sol = solve_ivp(lambda t, x, rate=rate: a_of(rate * t) @ x, (0, T), [1.0, 0.0], rtol=1e-10, atol=1e-12)
        assert growth(rate, T) == pytest.approx(np.linalg.norm(sol.y[:, -1]), rel=1e-6)


@functools.cache
def rotating_certificate():
    return rate_certificate(a_of, np.linspace(0, 2 * math.pi, 25), "rotating", nu_max=1.0, periodic=True)


@pytest.mark.xdist_group("rotating")  # with the split test: one worker computes the certificate once
def test_certificate_below_the_destabilizing_rate_and_checked_in_simulation():
    cert = rotating_certificate()
    assert not cert.quadratic
    assert 0.0 < cert.max_rate_rad_s <= NU_CRIT
    assert cert.dense_check < 0
    # Under the bound, both directions, over ten revolutions: the state decays.
    nu = 0.95 * cert.max_rate_rad_s
    for sgn in (1, -1):
        assert growth(sgn * nu, 20 * math.pi / nu) < 1e-3
    # A case that exceeds it: at −0.2 rad/s, ż = (A0 + 0.2 S) z grows as e^{0.38 t}.
    assert growth(-0.2, 20 * math.pi / 0.2) > 1e6


def test_fixed_p_certificate_is_sound_and_fast():
    cert = lyapunov_rate_certificate(a_of, np.linspace(0, 2 * math.pi, 25), "rotating")
    # P(0) = P(2π) by construction (same A), so it holds for all time: below the critical rate.
    assert 0.0 <= cert.max_rate_rad_s <= NU_CRIT and cert.wall_s < 5
    A1 = np.array([[-1.0, 3.0], [0.0, -1.0]])
    seen: list = []

    def counted(t):
        seen.append(float(t))
        return rot(t) @ A1 @ rot(t).T

    c3 = lyapunov_rate_certificate(lambda t: rot(t) @ A1 @ rot(t).T, np.linspace(0, 2 * math.pi, 25))
    assert 0.01 < c3.max_rate_rad_s <= (3 - math.sqrt(5)) / 2
    # from 3 nodes the grid is refined in rounds that revisit the segments they keep: each
    # θ's A is still evaluated once (the balancing's midpoint, a node here, aside)
    coarse = lyapunov_rate_certificate(counted, np.linspace(0, 2 * math.pi, 3))
    assert len(coarse.grid_deg) > 3 and len(seen) - len(set(seen)) <= 1


def test_quadratically_stable_family_certifies_any_rate():
    cert = rate_certificate(lambda th: np.array([[-1.0, 0.3 * math.sin(th)], [0.0, -2.0]]),
                            np.linspace(0, 3, 7), "diag")
    assert cert.quadratic and cert.max_rate_rad_s == math.inf


def triangular(theta):
    # [[rotating A0 (critical rate 0.101), coupling], [0, a quadratically stable block]]
    A = np.zeros((4, 4))
    A[:2, :2] = a_of(theta)
    A[:2, 2:] = [[1.0, 0.5 * math.cos(theta)], [0.0, 2.0]]
    A[2:, 2:] = [[-3.0, 0.4 * math.sin(theta)], [0.0, -2.0]]
    return A


@pytest.mark.xdist_group("rotating")
def test_split_certificate_of_a_block_triangular_family_is_sound_and_matches_its_blocks():
    grid = np.linspace(0, 2 * math.pi, 25)
    split = rate_certificate(triangular, grid, "split", nu_max=1.0, periodic=True, split=2)
    assert split.blocks == (2, 2) and not split.quadratic and split.dense_check < 0
    assert 0.0 < split.max_rate_rad_s <= NU_CRIT and split.undecided_rad_s == ()
    # The coupling does not change the rate: the top block alone, with the same decay
    # margin (α from the whole family: decay × its slowest frozen rate, 1 here as for A0).
    assert split.max_rate_rad_s == pytest.approx(rotating_certificate().max_rate_rad_s, rel=1e-12)
    # Unsplit, the problem is only weakly infeasible above the bound: P = diag(0, P22), P22
    # a constant Lyapunov matrix of the quadratically stable lower block, satisfies every
    # LMI with s = 0, so s* ≥ 0 at any rate (here 0.5 rad/s, five times the critical one),
    # while the upper block's own s* is clearly negative there.
    alpha = 0.2 * 1.0
    status, s_whole, _ = RateLMI(triangular, grid, alpha, periodic=True).margin(0.5)
    assert status.startswith("optimal") and s_whole > -1e-7
    status, s_top, _ = RateLMI(lambda t: triangular(t)[:2, :2], grid, alpha, periodic=True).margin(0.5)
    assert status.startswith("optimal") and s_top < -1e-4


def _phase_one_cvxpy(a_of_theta, grid, alpha, nu, periodic):
    """s* of the same phase-I problem written in cvxpy: the independent formulation of the
    conic data RateLMI assembles by hand."""
    import cvxpy as cp

    n = a_of_theta(grid[0]).shape[0]
    P = [cp.Variable((n, n), symmetric=True) for _ in grid]
    s = cp.Variable()
    cons = [p >> s * np.eye(n) for p in P] + [sum(cp.trace(p) for p in P) == len(P) * n]
    if periodic:
        cons.append(P[0] == P[-1])
    d = 1e-9 * max(1.0, float(np.ptp(grid)))
    for i in range(grid.size - 1):
        D = (P[i + 1] - P[i]) / (grid[i + 1] - grid[i])
        for th, Pe in ((grid[i] + d, P[i]), (0.5 * (grid[i] + grid[i + 1]), 0.5 * (P[i] + P[i + 1])),
                       (grid[i + 1] - d, P[i + 1])):
            A = a_of_theta(th)
            cons += [A.T @ Pe + Pe @ A + 2 * alpha * Pe + sgn * nu * D << -s * np.eye(n) for sgn in (1.0, -1.0)]
    cp.Problem(cp.Maximize(s), cons).solve(solver="CLARABEL")
    return float(s.value)


def test_phase_one_margin_equals_the_modelling_layers_and_its_p_satisfies_the_lmis():
    """RateLMI assembles Clarabel's svec data by hand: its s* must be cvxpy's for the same
    problem (same balanced coordinates, to the solvers' accuracy) where it certifies and
    where it refutes, periodic or not, and its P must satisfy every LMI with that margin."""
    A1 = np.array([[-1.0, 3.0], [0.0, -1.0]])  # rotating like A0, critical rate (3 − √5)/2

    def a1_of(theta):
        return rot(theta) @ A1 @ rot(theta).T

    grid = np.linspace(0, 2 * math.pi, 9)
    alpha = 0.2
    for periodic, nu, sign in ((True, 0.0, 1), (True, 0.2, -1), (False, 0.6, -1)):
        lmi = RateLMI(a1_of, grid, alpha, periodic=periodic)
        status, s, P = lmi.margin(nu)
        assert status == "optimal" and len(P) == grid.size and np.sign(s) == sign and abs(s) > 1e-3
        if periodic:
            assert np.array_equal(P[0], P[-1])
        ref = _phase_one_cvxpy(lambda th, lmi=lmi: lmi.Si @ a1_of(th) @ lmi.S, grid, alpha, nu, periodic)
        assert s == pytest.approx(ref, abs=1e-6)
        worst = -np.inf
        for i in range(grid.size - 1):
            D = (P[i + 1] - P[i]) / (grid[i + 1] - grid[i])
            for th, Pe in ((grid[i] + 1e-8, P[i]), (0.5 * (grid[i] + grid[i + 1]), 0.5 * (P[i] + P[i + 1])),
                           (grid[i + 1] - 1e-8, P[i + 1])):
                A = lmi.Si @ a1_of(th) @ lmi.S
                for sgn in (1.0, -1.0):
                    worst = max(worst, np.linalg.eigvalsh(A.T @ Pe + Pe @ A + 2 * alpha * Pe + sgn * nu * D)[-1])
        assert worst <= -s + 1e-6 and min(np.linalg.eigvalsh(p)[0] for p in P) >= s - 1e-6
        assert sum(np.trace(p) for p in P) == pytest.approx(grid.size * 2, rel=1e-6)


def test_bad_certificate_arguments_are_refused_before_any_solve():
    calls = []

    def counted(theta):
        calls.append(theta)
        return triangular(theta)

    grid = np.linspace(0, 1, 3)
    with pytest.raises(ParameterError, match="split must be an integer in 1..3"):
        rate_certificate(counted, grid, split=4)
    with pytest.raises(ParameterError, match="nu_min < nu_max"):
        rate_certificate(counted, grid, nu_min=2.0, nu_max=1.0)
    with pytest.raises(ParameterError, match="not block upper-triangular"):
        rate_certificate(lambda t: triangular(t).T, grid, split=2)
    assert len(calls) <= 2  # the shape and nothing else: no SDP was built


def _arm_family(scheme):
    from flexarm_mj.analysis.certify import certify_grid
    from flexarm_mj.controllers.builtin import controller_bank
    from flexarm_mj.design import DesignSpec

    bank = controller_bank(DesignSpec())
    grid = certify_grid(bank.design, 3)
    return bank, grid, bank.scheduler(scheme)


def test_arm_loops_separate_into_plant_and_estimation_error_for_the_scheduled_laws():
    from flexarm_mj.analysis.certify import loop_family, separated_family

    for scheme in ("scheduled", "naive"):
        bank, grid, sch = _arm_family(scheme)
        a_sep, k = separated_family(bank.design, sch, grid)
        a_of = loop_family(bank.design, sch)
        assert k == 12 and a_of(grid[0]).shape == (24, 24)
        for th in (grid[0], 0.5 * (grid[1] + grid[2]), grid[-1]):
            A, As = a_of(th), a_sep(th)
            assert np.abs(As[k:, :k]).max() < 1e-12 * np.abs(As).max()  # ė = (A_s + L C_s) e
            np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(As)), np.sort_complex(np.linalg.eigvals(A)),
                                       rtol=1e-8, atol=1e-8)
    bank, grid, sch = _arm_family("switching")  # the observer's model is a design point's, not θ's
    assert separated_family(bank.design, sch, grid) is None


@pytest.mark.long
def test_arm_certificate_brackets_the_recorded_bound():
    """The default design's scheduled loop: certified at 2 % under the bound recorded by the
    24-state SDP before the split (7.8125 rad/s, `flexarm certify --grid 3`, README), not at
    2 % over it; the estimation-error block is quadratically stable (a constant P certifies it
    with the whole loop's margin)."""
    from flexarm_mj.analysis.certify import separated_family

    bank, grid, sch = _arm_family("scheduled")
    a_sep, k = separated_family(bank.design, sch, grid)
    recorded = 7.8125
    cert = rate_certificate(a_sep, grid, "scheduled", nu_min=0.98 * recorded, nu_max=1.02 * recorded, tol=0.05,
                            split=k)
    assert cert.max_rate_rad_s == pytest.approx(0.98 * recorded) and cert.dense_check < 0
    assert cert.undecided_rad_s == () and cert.blocks == (12, 12)
    assert cert.block_rates_rad_s == (cert.max_rate_rad_s, math.inf)  # one P for every θ2: any rate


@pytest.mark.heavy
def test_arm_certificate_matches_the_recorded_bounds_and_covers_the_default_move(tmp_path):
    from flexarm_mj.analysis.certify import certify_design
    from flexarm_mj.design import DesignSpec

    res = certify_design(DesignSpec(), schemes=("scheduled", "naive"), grid_points=3, method="sdp", nu_max=10.0,
                         out=tmp_path)
    written = _strict_json(tmp_path / "certify.json")  # the estimation-error blocks' inf rates as null
    assert [r is None for r in written["schemes"]["scheduled"]["block_rates_rad_s"]] == [False, True]
    for scheme, recorded in (("scheduled", 7.81), ("naive", 7.97)):  # the 24-state SDP's, README
        c = res["schemes"][scheme]
        assert c["max_rate_rad_s"] == pytest.approx(recorded, rel=0.02) and c["undecided_rad_s"] == []
        assert c["max_rate_rad_s"] > res["move_rates_rad_s"]["4s"]


def _strict_json(path):
    """Parse a file as JSON proper: NaN and Infinity are not JSON (a JavaScript or jq reader
    refuses them), so they must not appear."""
    def refuse(name):
        raise ValueError(f"{path.name}: {name} is not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


@pytest.mark.long
def test_certify_json_is_strict_json(tmp_path):
    """`flexarm certify --out` wrote certify.json with NaN (the fixed-P method's dense check)
    and Infinity (a quadratically stable block's rate) until it used the store's sanitiser."""
    from flexarm_mj.analysis.certify import certify_design
    from flexarm_mj.design import DesignSpec

    certify_design(DesignSpec(), schemes=("naive",), grid_points=2, method="lyapunov", out=tmp_path)
    data = _strict_json(tmp_path / "certify.json")
    assert data["schemes"]["naive"]["dense_check"] is None and data["max_rate_rad_s"]["naive"] > 0


def test_the_lpv_sweep_integrates_a_triangle_wave_family_to_its_closed_form():
    """The compiled RK4 of lpv_response on A(θ) = −(c + θ) I, linear in θ as the grid
    interpolation assumes: ‖x(t)‖ = ‖x0‖ exp(−c t − ∫θ), θ rising at 0.5 rad/s over the
    range [0, 1] rad and falling back (the turn at t = 2 s)."""
    from flexarm_mj.analysis.certify import _triangle_sweep_rk4

    c, nu, span = 0.3, 0.5, 1.0
    As = np.array([-(c + th) * np.eye(2) for th in np.linspace(0.0, span, 5)])
    x0 = np.array([0.6, 0.8])
    norms = _triangle_sweep_rk4(As, span, nu, x0, 1e-3, 500, 8)  # ‖x‖ every 0.5 s up to 4 s
    t = np.arange(9) * 0.5
    theta_integral = np.where(t <= 2.0, nu * t**2 / 2, 2.0 - nu * (4.0 - t) ** 2 / 2)
    np.testing.assert_allclose(norms, np.exp(-c * t - theta_integral), rtol=1e-10)


def test_lpv_response_refuses_a_bad_horizon_before_any_work():
    from flexarm_mj.analysis.certify import lpv_response
    from flexarm_mj.design import DesignSpec

    with pytest.raises(ParameterError, match="duration must be a positive number of seconds, got -1.0"):
        lpv_response(DesignSpec(), "scheduled", [1.0], duration=-1.0)
    with pytest.raises(ParameterError, match="samples must be an integer >= 1, got 0"):
        lpv_response(DesignSpec(), "scheduled", [1.0], samples=0)


def test_arm_lpv_loop_decays_at_the_move_rate_and_at_the_certified_rate():
    """The default design's scheduled loop as an LPV system, θ2 swept back and forth: at the
    4 s move's peak rate (0.68 rad/s) and at 7.8 rad/s, just under the SDP certificate
    measured by `flexarm certify --method sdp --grid 3` (7.81 rad/s, README), the state
    decays; above it (50 rad/s) it decays too: the certificate is sufficient, not necessary."""
    from flexarm_mj.analysis.certify import lpv_response
    from flexarm_mj.design import DesignSpec

    res = lpv_response(DesignSpec(), "scheduled", [0.68, 7.8, 50.0], duration=20.0)
    for r in res:
        assert r["final_norm"] < 1e-4 and r["max_norm"] < 50
