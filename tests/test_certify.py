"""The rate-bounded certificate on an LPV system whose destabilizing rate is known, checked
against simulation; and on the arm (heavy)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexarm_mj.analysis.certify import lyapunov_rate_certificate, rate_certificate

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
    sol = solve_ivp(lambda t, x: a_of(rate * t) @ x, (0, T), [1.0, 0.0], rtol=1e-9, atol=1e-12)
    return np.linalg.norm(sol.y[:, -1])


def test_certificate_below_the_destabilizing_rate_and_checked_in_simulation():
    grid = np.linspace(0, 2 * math.pi, 25)
    cert = rate_certificate(a_of, grid, "rotating", nu_max=1.0, periodic=True)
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
    c3 = lyapunov_rate_certificate(lambda t: rot(t) @ A1 @ rot(t).T, np.linspace(0, 2 * math.pi, 25))
    assert 0.01 < c3.max_rate_rad_s <= (3 - math.sqrt(5)) / 2


def test_quadratically_stable_family_certifies_any_rate():
    cert = rate_certificate(lambda th: np.array([[-1.0, 0.3 * math.sin(th)], [0.0, -2.0]]),
                            np.linspace(0, 3, 7), "diag")
    assert cert.quadratic and cert.max_rate_rad_s == math.inf


@pytest.mark.heavy
def test_arm_certificate_covers_the_default_move_and_simulation_agrees():
    from flexarm_mj.analysis.certify import certify_design
    from flexarm_mj.design import DesignSpec

    res = certify_design(DesignSpec(), schemes=("scheduled",), grid_points=3, method="sdp", nu_max=10.0)
    nu = res["schemes"]["scheduled"]["max_rate_rad_s"]
    assert nu > res["move_rates_rad_s"]["4s"]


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
