"""The NCF toolkit against published numbers and identities.

Sources: Skogestad & Postlethwaite, Multivariable Feedback Control (2nd ed.), Example 9.3
(γ_min ≈ 2.34); MathWorks ncfmargin documentation example (0.7069 and 0.0995)."""

import control
import numpy as np
import pytest

from flexarm_mj.robust import (
    RiccatiError,
    coprime_distance,
    epsilon_max_hankel,
    gamma_min,
    gap_metric,
    hinf_norm,
    left_ncf,
    ncf_margin,
    ncf_synthesis,
    nu_gap,
    right_ncf,
    shape_plant,
)

s = control.tf("s")


def random_plant(seed, n=4, m=2, p=2, proper=False, unstable=False):
    rng = np.random.default_rng(seed)
    while True:
        A = rng.normal(size=(n, n))
        if not unstable:
            A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
        elif np.max(np.linalg.eigvals(A).real) <= 0.1:
            continue
        B, C = rng.normal(size=(n, m)), rng.normal(size=(p, n))
        D = rng.normal(size=(p, m)) if proper else np.zeros((p, m))
        return control.ss(A, B, C, D)


@pytest.mark.parametrize("seed,proper,unstable", [(1, False, False), (2, True, False), (3, False, True), (4, True, True)])
def test_left_ncf_is_normalized_and_factors_the_plant(seed, proper, unstable):
    G = random_plant(seed, proper=proper, unstable=unstable)
    M, N = left_ncf(G)
    assert np.max(np.linalg.eigvals(M.A).real) < 0
    for w in np.logspace(-2, 2, 25):
        Mw, Nw, Gw = M(1j * w), N(1j * w), G(1j * w)
        np.testing.assert_allclose(Mw @ Mw.conj().T + Nw @ Nw.conj().T, np.eye(2), atol=1e-9)
        np.testing.assert_allclose(np.linalg.solve(Mw, Nw), Gw, rtol=1e-8, atol=1e-10)
    Mr, Nr = right_ncf(G)
    for w in (0.1, 1.0, 10.0):
        Mw, Nw = Mr(1j * w), Nr(1j * w)
        np.testing.assert_allclose(Mw.conj().T @ Mw + Nw.conj().T @ Nw, np.eye(2), atol=1e-9)
        np.testing.assert_allclose(Nw @ np.linalg.inv(Mw), G(1j * w), rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("seed", [5, 6, 7])
def test_epsilon_max_two_ways(seed):
    G = random_plant(seed, unstable=seed == 6)
    assert abs(epsilon_max_hankel(G) - 1 / gamma_min(G)) < 1e-8


def test_skogestad_example_9_3():
    G = 200 / ((10 * s + 1) * (0.05 * s + 1) ** 2)
    r = ncf_synthesis(G, W1=(s + 2) / s)
    assert abs(r.gamma_min - 2.34) < 0.005


def test_matlab_ncfmargin_example():
    P = 4 / (s - 0.001)
    assert abs(ncf_margin(P, 1, sign=-1) - 0.7069) < 1e-4
    assert abs(ncf_margin(P, 10, sign=-1) - 0.0995) < 1e-4


@pytest.mark.parametrize("seed", [11, 12])
def test_designed_controller_meets_eq10_independently(seed):
    G = random_plant(seed, n=3, unstable=seed == 12)
    W1 = control.append(control.ss(10 / (s + 0.1)), control.ss(10 / (s + 0.1)))
    r = ncf_synthesis(G, W1=W1, factor=1.2)
    # Independent: closed loop of the shaped plant and K∞, no formula that built K.
    b = ncf_margin(r.shaped, r.K_inf, sign=+1)
    assert b > 0 and 1 / b <= r.gamma * (1 + 1e-6)
    assert ncf_margin(G, r.K, sign=+1) > 0  # K = W1 K∞ stabilizes G
    assert np.max(np.linalg.eigvals(r.A + r.B @ r.F).real) < 0
    assert np.max(np.linalg.eigvals(r.A + r.L @ r.C).real) < 0


def test_observer_form_equals_eq14_state_space():
    G = random_plant(21, n=3)
    r = ncf_synthesis(G, factor=1.3)
    X, Z, g = r.X, r.Z, r.gamma
    n = r.A.shape[0]
    W = np.eye(n) + (X @ Z - g**2 * np.eye(n))
    Ahat = r.A + r.B @ r.F + g**2 * np.linalg.solve(W.T, Z @ r.C.T @ r.C)
    Bhat = -(g**2) * np.linalg.solve(W.T, Z @ r.C.T)
    K14 = control.ss(Ahat, Bhat, r.F, 0)
    for w in (0.01, 0.3, 3.0, 30.0):
        np.testing.assert_allclose(K14(1j * w), r.K_inf(1j * w), rtol=1e-9, atol=1e-12)


def test_gamma_below_gamma_min_is_an_error():
    G = 200 / ((10 * s + 1) * (0.05 * s + 1) ** 2)
    with pytest.raises(ValueError, match="gamma_min = 2.33"):
        ncf_synthesis(G, W1=(s + 2) / s, gamma=2.0)


def test_riccati_failure_names_equation():
    G = control.ss(np.diag([1.0, -1.0]), [[0.0], [1.0]], [[1.0, 1.0]], 0)  # mode +1 uncontrollable
    with pytest.raises(RiccatiError, match="control Riccati.*not stabilizable"):
        ncf_synthesis(G)


def test_gap_properties():
    rng = np.random.default_rng(0)
    for k in range(4):
        P1 = random_plant(100 + k, n=2, m=1, p=1)
        A, B, C, D = (np.asarray(m) for m in (P1.A, P1.B, P1.C, P1.D))
        P2 = control.ss(A + 0.3 * rng.normal(size=A.shape), B, C * (1 + 0.2 * rng.normal()), D)
        g, d12, d21 = gap_metric(P1, P2)
        nu = nu_gap(P1, P2)
        assert 0 <= nu <= g + 1e-6 <= 1 + 1e-6
        if g < 1 - 1e-3:  # Georgiou: the directed gaps agree when the gap is below 1
            assert abs(d12 - d21) < 1e-4
        assert abs(gap_metric(P2, P1)[0] - g) < 1e-6
        assert gap_metric(P1, P1)[0] < 1e-5 and nu_gap(P1, P1) < 1e-9


def test_gap_of_known_pair():
    # k/(s+1) with k = 1, 2: the chordal distance peaks at 1/3 (κ² = a/((1+a)(1+4a)), a = 1/2).
    g, _, _ = gap_metric(1 / (s + 1), 2 / (s + 1))
    assert abs(g - 1 / 3) < 1e-5
    assert abs(nu_gap(1 / (s + 1), 2 / (s + 1)) - 1 / 3) < 1e-6


def test_nu_gap_winding_condition():
    # A stable and an unstable pole at the same spot: chordal distance 1 at DC anyway,
    # and a winding-number failure for 1/(s−1) vs 1/(s+1) scaled small.
    assert nu_gap(0.1 / (s + 1), 0.1 / (s - 1)) == 1.0


def test_coprime_distance_zero_for_same_plant_and_hinf():
    G = random_plant(31)
    assert coprime_distance(G, G) < 1e-10
    assert abs(hinf_norm(1 / (s + 1)) - 1.0) < 1e-8
    assert hinf_norm(1 / s) == float("inf")


# --------------------------------------------------------------- shaped plants with D ≠ 0
# SLICOT Library documentation, routine SB10ID ("Positive feedback controller for a
# continuous-time system", loop shaping design), Program Data and Program Results: the
# shaped plant below with FACTOR = 1 (the optimal controller) gives NK = 5 and these
# controller matrices (printed to 4 decimals).
SB10ID_A = [[-1, 0, 4, 5, -3, -2], [-2, 4, -7, -2, 0, 3], [-6, 9, -5, 0, 2, -1],
            [-8, 4, 7, -1, -3, 0], [2, 5, 8, -9, 1, -4], [3, -5, 8, 0, 2, -6]]
SB10ID_B = [[-3, -4], [2, 0], [-5, -7], [4, -6], [-3, 9], [1, -2]]
SB10ID_C = [[1, -1, 2, -4, 0, -3], [-3, 0, 5, -1, 1, 1], [-7, 5, 0, -8, 2, -2]]
SB10ID_D = [[1, -2], [0, 4], [5, -3]]
SB10ID_AK = [[-39.0671, 9.9293, 22.2322, -27.4113, 43.8655],
             [-6.6117, 3.0006, 11.0878, -11.4130, 15.4269],
             [33.6805, -6.6934, -23.9953, 14.1438, -33.4358],
             [-32.3191, 9.7316, 25.4033, -24.0473, 42.0517],
             [-44.1655, 18.7767, 34.8873, -42.4369, 50.8437]]
SB10ID_BK = [[-10.2905, -16.5382, -10.9782], [-4.3598, -8.7525, -5.1447], [6.5962, 1.8975, 6.2316],
             [-9.8770, -14.7041, -11.8778], [-9.6726, -22.7309, -18.2692]]
SB10ID_CK = [[-0.6647, -0.0599, -1.0376, 0.5619, 1.7297], [-8.4202, 3.9573, 7.3094, -7.6283, 10.6768]]
SB10ID_DK = [[0.8466, 0.4979, -0.6993], [-1.2226, -4.8689, -4.5056]]


def _sb10id_plant():
    return control.ss(*(np.asarray(m, dtype=float) for m in (SB10ID_A, SB10ID_B, SB10ID_C, SB10ID_D)))


def test_ncf_synthesis_with_feedthrough_matches_slicot_sb10id():
    G = _sb10id_plant()
    published = control.ss(*(np.asarray(m, dtype=float) for m in (SB10ID_AK, SB10ID_BK, SB10ID_CK, SB10ID_DK)))
    r = ncf_synthesis(G, factor=1.0)
    assert r.L is None and not r.observer_form
    assert r.K_inf.nstates == 5  # the optimal controller loses a state, as SB10ID's NK = 5
    # Realizations differ by a similarity; the transfer matrix and D_k are coordinate-free.
    np.testing.assert_allclose(r.K_inf.D, SB10ID_DK, atol=1e-4)
    for w in (0.01, 0.3, 1.0, 7.3, 30.0, 1e3):
        Kw, Pw = r.K_inf(1j * w), published(1j * w)
        assert np.abs(Kw - Pw).max() <= 5e-4 * np.abs(Pw).max()
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(r.K_inf.A)),
                               np.sort_complex(np.linalg.eigvals(published.A)), rtol=5e-5)
    # γ_min: the published controller's own NCF margin is the optimum, 1/γ_min, which the
    # SLICOT page implies but does not print; both must agree.
    b_published = ncf_margin(G, published, sign=+1)
    assert abs(1 / b_published - r.gamma_min) < 2e-3 * r.gamma_min
    assert abs(epsilon_max_hankel(G) - 1 / r.gamma_min) < 1e-8


@pytest.mark.parametrize("factor", [1.05, 1.5])
def test_suboptimal_controller_with_feedthrough_meets_its_gamma(factor):
    G = _sb10id_plant()
    r = ncf_synthesis(G, factor=factor)
    assert r.observer_form is False and r.L is not None
    b = ncf_margin(G, r.K_inf, sign=+1)
    assert b > 0 and 1 / b <= r.gamma * (1 + 1e-6)
    assert 1 / b >= r.gamma_min * (1 - 1e-6)


def test_feedthrough_controller_reduces_to_eq17_for_d_zero():
    G = random_plant(31, n=3)
    r = ncf_synthesis(G, factor=1.2)
    assert r.observer_form
    np.testing.assert_allclose(r.K_inf.C, r.F)  # −BᵀX = F when D = 0
    # the optimal controller is the limit of the suboptimal ones
    r1 = ncf_synthesis(G, factor=1.0)
    r2 = ncf_synthesis(G, factor=1.0 + 1e-7)
    for w in (0.1, 1.0, 10.0):
        np.testing.assert_allclose(r1.K_inf(1j * w), r2.K_inf(1j * w), rtol=1e-4, atol=1e-8)


def test_shape_plant_with_feedthrough_matches_series_product():
    G = random_plant(41, proper=True)
    W1 = control.append(control.ss(3 / (s + 1)), control.ss((s + 2) / (s + 5)))
    W2 = control.append(control.ss((s + 4) / (s + 1)), control.ss([], [], [], [[2.0]]))
    Gs = shape_plant(G, W1, W2)
    ref = W2 * G * W1
    for w in (0.0, 0.5, 5.0, 50.0):
        np.testing.assert_allclose(Gs(1j * w), ref(1j * w), rtol=1e-10, atol=1e-12)


def test_scheduling_refuses_a_design_without_observer_form():
    from flexarm_mj.errors import ParameterError
    from flexarm_mj.scheduling.laws import DesignPoint

    with pytest.raises(ParameterError, match="observer form"):
        DesignPoint.from_synthesis(0.0, ncf_synthesis(_sb10id_plant(), factor=1.2))


def test_a_suboptimal_design_keeps_its_observer_form_when_xz_is_badly_scaled():
    """Found by the unknown-arm study: with the tip in mm, a heavy elbow and ζ = 0.075, XZ
    spans many decades and a rank test on W = (1 − γ²)I + XZ called γ = 1.1 γ_min optimal."""
    import math

    from flexarm_mj.design import ArmDesign, paper_spec
    from flexarm_mj.model.params import seed_params

    p = seed_params(hub1_inertia=0.0401, elbow_mass=1.2964, hub2_inertia=0.2832, payload_mass=0.6268,
                    payload_inertia=0.00797, damping_ratio=0.0745)
    d = ArmDesign(paper_spec(params=p, outputs="tip", tip_scale=982.94, gamma=None))
    for th in (-90.0, -65.0):
        r = d.synthesis(math.radians(th))
        assert r.observer_form and abs(r.gamma / r.gamma_min - 1.1) < 1e-12
