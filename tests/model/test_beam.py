"""Clamped-free beam modes against tabulated values (Blevins, Formulas for Natural
Frequency and Mode Shape, Table 8-1) and the seed link's frequencies ω_j = (β_j l)² √(EI/(ρ l⁴)) from the paper's link data."""

import math

import numpy as np
import pytest

from flexarm_mj.model.beam import beam_frequencies, clamped_free_root, modal_data, modal_integrals_quadrature, mode_shape
from flexarm_mj.model.params import LinkParams

ROOTS = [1.87510407, 4.69409113, 7.85475744, 10.99554073]


@pytest.mark.parametrize("j,root", list(enumerate(ROOTS, start=1)))
def test_roots(j, root):
    b = clamped_free_root(j)
    assert abs(b - root) < 1e-8
    assert abs(math.cos(b) * math.cosh(b) + 1) < 1e-10 * math.cosh(b)


def test_seed_link_frequencies():
    w = beam_frequencies(LinkParams(), 3)
    np.testing.assert_allclose(w, [10.742, 67.316, 188.49], rtol=1e-4)


def test_modal_constants():
    link = LinkParams()
    md = modal_data(link, 4)
    np.testing.assert_allclose(md.tip, [2, -2, 2, -2], atol=1e-9)
    assert abs(md.tip_slope[0] * link.length - 2.7530) < 1e-4
    assert abs(md.int_phi[0] / link.length - 0.78299) < 1e-5
    np.testing.assert_allclose(np.diag(md.stiffness) * link.length**3 / link.EI, md.beta_l**4, rtol=1e-12)


def test_closed_forms_match_quadrature():
    for link in (LinkParams(), LinkParams(length=0.7, EI=3.0, rho=0.4)):
        md = modal_data(link, 4)
        qd = modal_integrals_quadrature(link, 4)
        for key in ("int_phi", "int_x_phi", "int_phi_phi", "stiffness"):
            np.testing.assert_allclose(getattr(md, key), qd[key], rtol=1e-9, atol=1e-9 * np.abs(qd[key]).max())


def test_derivatives_match_finite_differences():
    x = np.linspace(0.05, 0.95, 7)
    h = 1e-6
    for j in (1, 2, 3):
        d1 = (mode_shape(j, x + h) - mode_shape(j, x - h)) / (2 * h)
        np.testing.assert_allclose(mode_shape(j, x, derivative=1), d1, rtol=1e-6, atol=1e-6)
        d2 = (mode_shape(j, x + h, derivative=1) - mode_shape(j, x - h, derivative=1)) / (2 * h)
        np.testing.assert_allclose(mode_shape(j, x, derivative=2), d2, rtol=1e-6, atol=1e-5)
    assert mode_shape(1, 0.0) == 0.0 and mode_shape(1, 0.0, 1) == 0.0


@pytest.mark.parametrize("n", [2, 3, 4])
def test_static_correction_basis_has_the_beams_tip_moment_compliance_and_keeps_the_modes(n):
    """The static-correction basis (Dickens et al. 1997; beam module docstring): its closed
    forms equal quadrature of its shapes, it is mass-orthonormal with a diagonal stiffness
    (what the arm model relies on), the first n − 1 shapes are the clamped-free modes with
    their frequencies, and the tip slope per unit tip moment is the beam's l/EI (clamped-free
    modes: 0.61-0.90 of it with 1-4 modes)."""
    for link in (LinkParams(), LinkParams(length=0.7, EI=3.0, rho=0.4)):
        md = modal_data(link, n, "static-correction")
        qd = modal_integrals_quadrature(link, n, basis="static-correction")
        for key in ("int_phi", "int_x_phi", "int_phi_phi", "stiffness", "tip", "tip_slope"):
            np.testing.assert_allclose(getattr(md, key), qd[key], rtol=1e-9, atol=1e-9 * np.abs(qd[key]).max())
        cf = modal_data(link, n)
        np.testing.assert_allclose(md.omega[:-1], cf.omega[:-1], rtol=1e-14)
        x = np.linspace(0.0, link.length, 9)
        np.testing.assert_allclose(md.shapes(x)[:-1], cf.shapes(x)[:-1], rtol=0, atol=0)
        assert md.omega[-1] > cf.omega[-1]  # Rayleigh quotient of a shape outside the modes' span
        compliance = md.tip_slope @ np.linalg.solve(md.stiffness, md.tip_slope)
        assert compliance == pytest.approx(link.length / link.EI, rel=1e-12)
        assert cf.tip_slope @ np.linalg.solve(cf.stiffness, cf.tip_slope) < 0.91 * link.length / link.EI


def test_mode_bases_are_refused_before_any_work_when_unknown_or_too_small(capsys):
    from flexarm_mj.apps.cli import main
    from flexarm_mj.errors import ParameterError
    from flexarm_mj.model.params import seed_params

    for arg, msg in (("mode_basis=x", "mode_basis must be one of ('clamped-free', 'static-correction')"),
                     ("mode_basis=static-correction", "needs n_modes in 2..8")):
        assert main(["simulate", "--plant-param", arg]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0]

    with pytest.raises(ParameterError, match=r"mode_basis 'static-correction' needs n_modes in 2\.\.8"):
        seed_params(1, mode_basis="static-correction")
    with pytest.raises(ParameterError, match="mode_basis must be one of"):
        seed_params(2, mode_basis="free-free")
    with pytest.raises(ParameterError, match="needs n_modes >= 2"):
        modal_data(LinkParams(), 1, "static-correction")
