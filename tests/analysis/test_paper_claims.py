"""The paper's claims made exact: output units and γ_min, Eq. 24, the damping of every
plant, the unknown-arm study.

Closed forms used (derived from the Riccati equations of Eq. 16; scalar plants):
- G = c/(s + a): X = √(a² + c²) − a, Z = X/c², so γ_min = √(1 + X²/c²);
- G = c/s: X = c, Z = 1/c, so γ_min = √2 whatever the unit c;
- Eq. 24 for G_n = 1/(s + a), G = k/(s + a): M_n = (s + a)/(s + √(a² + 1)), so
  Δ_N = (k − 1)/(s + √(a² + 1)) and ‖Δ_N‖∞ = |k − 1|/√(a² + 1);
- for G_n = 1/s, G = 1/s + d: Δ_N = d s/(s + 1), ‖Δ_N‖∞ = |d|.
"""

import math

import control
import numpy as np
import pytest

from flexarm_mj.design import ArmDesign, DesignSpec, paper_spec
from flexarm_mj.errors import ParameterError
from flexarm_mj.robust import epsilon_max_hankel, gamma_min, shape_plant
from flexarm_mj.robust.norms import ncf_additive_perturbation

s = control.tf("s")


# ------------------------------------------------------------------ output units and γ_min
@pytest.mark.parametrize("c", [1.0, 1000.0])
def test_gamma_min_scales_with_the_output_unit_as_the_riccati_formula_predicts(c):
    a = 2.0
    X = math.sqrt(a * a + c * c) - a
    assert abs(gamma_min(shape_plant(1 / (s + a), W2=np.array([[c]]))) - math.sqrt(1 + (X / c) ** 2)) < 1e-9
    assert abs(gamma_min(shape_plant(1 / s, W2=np.array([[c]]))) - math.sqrt(2)) < 1e-9


def test_arm_gamma_min_in_millimetres_is_the_metre_design_rescaled():
    th = math.radians(-90.0)
    metres = ArmDesign(paper_spec(gamma=None))
    mm = ArmDesign(paper_spec(gamma=None, tip_scale=1000.0))
    rescaled = shape_plant(metres.shaped(th), W2=np.diag([1000.0, 1000.0, 1.0, 1.0]))
    g = gamma_min(mm.shaped(th))
    assert abs(g - gamma_min(rescaled)) < 1e-6 * g
    assert abs(1 / g - epsilon_max_hankel(mm.shaped(th))) < 1e-6  # the Hankel form agrees
    # the audit behind the issue: ε_max = 0.0115 with the tip in mm (4.05 -> 86.7)
    assert abs(1 / g - 0.0115) < 1e-4 and gamma_min(metres.shaped(th)) < 4.1


@pytest.mark.parametrize("bad", [0.0, -1.0, 1e7, True, "mm"])
def test_output_scale_is_checked_at_the_boundary(bad):
    with pytest.raises(ParameterError, match=r"DesignSpec.tip_scale must be a number in \[1e-06, 1e\+06\]"):
        DesignSpec(tip_scale=bad)


def test_output_scale_is_part_of_the_run_record_only_when_set():
    from flexarm_mj.simulation.runs import design_dict

    assert "tip_scale" not in design_dict(DesignSpec())  # earlier records keep their keys
    assert design_dict(DesignSpec(tip_scale=1000.0))["tip_scale"] == 1000.0


def test_output_scaling_rows_report_gamma_and_margins_at_the_same_theta():
    from flexarm_mj.analysis.paper_audit import output_scaling_rows

    rows = output_scaling_rows(paper_spec(gamma=None), tip_scales=(1.0, 1000.0), outputs=("both",), n_grid=8)
    assert [r["tip_scale"] for r in rows] == [1.0, 1000.0]
    assert rows[1]["gamma_min_max"] > 10 * rows[0]["gamma_min_max"]
    assert 0 < rows[0]["margin_scheduled"] < rows[0]["margin_naive"] <= 1  # the collapse, tip in m
    for r in rows:
        assert 0 <= r["margin_naive"] <= 1 and r["gamma_min_min"] <= r["gamma_min_max"]
        if r["margin_scheduled"] is None:  # with the tip in mm the law's transforms do not exist
            assert "singular or badly conditioned" in r["law_error"]


# ------------------------------------------------------------------------------ Eq. 24
@pytest.mark.parametrize("a,k", [(2.0, 1.5), (0.5, 0.2)])
def test_eq24_matches_its_closed_form(a, k):
    assert abs(ncf_additive_perturbation(1 / (s + a), k / (s + a)) - abs(k - 1) / math.sqrt(a * a + 1)) < 1e-8


def test_eq24_through_a_shared_integrator_and_an_unbounded_case():
    assert abs(ncf_additive_perturbation(1 / s, 1 / s + 0.3) - 0.3) < 1e-8
    # ΔG = 1/s²: the nominal's single integrator cannot cancel it; Δ_N = 1/(s(s + 1)).
    assert ncf_additive_perturbation(1 / s, 1 / s + 1 / s**2) == math.inf


def test_eq24_on_the_arm_and_what_eq25_then_admits():
    d = ArmDesign(paper_spec())
    dn = d.delta_n(math.radians(-65.0))
    assert 550 < dn < 680  # the audit found ≈ 613: Eq. 25 read literally admits no point
    grid = d.theta2_grid(3)
    with pytest.raises(ParameterError, match="no neighbourhood is covered"):
        d.select_points(grid, delta_n=d.delta_n_curve(grid))
    assert ArmDesign(DesignSpec()).delta_n(math.radians(-65.0)) == math.inf  # integrating W_r


def test_selection_takes_another_distance_and_checks_its_arguments():
    d = ArmDesign(paper_spec())
    grid = d.theta2_grid(6)
    ncf = d.select_points(grid)
    gap = d.select_points(grid, metric="gap")
    assert gap.metric == "gap" and gap.points[0] == ncf.points[0]
    assert len(gap.points) <= len(ncf.points)  # on this family the gap is the smaller distance
    with pytest.raises(ParameterError, match="metric must be one of"):
        d.select_points(grid, metric="hausdorff")
    with pytest.raises(ParameterError, match="one per grid value"):
        d.select_points(grid, delta_n=[0.0, 0.1])


# ----------------------------------------------------------------------------- damping
def test_stiffness_damping_gives_the_analytic_and_mujoco_plants_the_same_modal_damping():
    from flexarm_mj.analysis.paper_audit import damping_rows

    rows = {(r["plant"], r["damping_model"]): r for r in damping_rows(n_modes=2)}
    mj = np.array(rows[("mujoco", "hinge (Kelvin-Voigt)")]["damping_ratio"])
    kv = np.array(rows[("model12", "stiffness")]["damping_ratio"])
    modal = np.array(rows[("model12", "modal")]["damping_ratio"])
    np.testing.assert_allclose(kv, mj, rtol=0.03)  # 10 segments: discretisation of a few %
    assert np.all(mj[2:] > 4 * modal[2:])  # the default model damps the 48/52 rad/s pair far less
    np.testing.assert_allclose(rows[("model8", "stiffness")]["damping_ratio"],
                               rows[("model8", "modal")]["damping_ratio"], rtol=0.05)  # first modes alike


def test_damping_model_is_checked_and_kept_out_of_old_records():
    from flexarm_mj.model.params import ArmParams, seed_params

    with pytest.raises(ParameterError, match="ArmParams.damping_model must be one of"):
        seed_params(damping_model="rayleigh")
    assert "damping_model" not in seed_params().to_dict()
    p = seed_params(damping_model="stiffness")
    assert ArmParams.from_dict(p.to_dict()) == p


def test_damping_model_is_a_study_dimension_of_names():
    from flexarm_mj.studies.spec import StudySpec

    spec = StudySpec.from_dict({"name": "d", "dimensions": {"damping_model": {"grid": ["modal", "stiffness"]}}})
    assert spec.dimensions[0].grid == ("modal", "stiffness")
    with pytest.raises(ParameterError, match="dimensions.damping_model.grid: 'viscous' is not one of"):
        StudySpec.from_dict({"name": "d", "dimensions": {"damping_model": {"grid": ["viscous"]}}})


def test_modes_command_reports_damping_on_every_plant(capsys):
    import json

    from flexarm_mj.apps.cli import main

    assert main(["modes", "--json", "--param", "damping_model=stiffness"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d["plants"]) == {"model8", "model12", "mujoco"}
    for p in d["plants"].values():
        assert len(p["damping_ratio"]) == len(p["omega_rad_s"]) >= 2 and all(0 < z < 1 for z in p["damping_ratio"])


# --------------------------------------------------------------------- unknown-arm study
def test_unknown_arm_study_runs_quick_and_names_what_holds_for_each_candidate(tmp_path):
    from pathlib import Path

    from flexarm_mj.studies.claims import STATEMENTS, claims_sweep, load_claims_spec

    spec = load_claims_spec(Path(__file__).resolve().parents[2] / "scripts" / "studies" / "unknown_arm.toml")
    rows = claims_sweep(spec, tmp_path, quick=True, workers=1, progress=False)
    assert len(rows) == spec.quick_samples and not any(r.get("exception") for r in rows)
    report = (tmp_path / "report.md").read_text()
    for what in STATEMENTS.values():
        assert what in report
    for r in rows:
        assert all(isinstance(r[f"holds_{k}"], bool) for k in STATEMENTS)
        assert r["n_hold"] == sum(r[f"holds_{k}"] for k in STATEMENTS)
        line = next(ln for ln in report.splitlines() if ln.startswith(f"| {r['candidate']} |"))
        for k in STATEMENTS:
            assert k in line  # each candidate's row names every statement, as holding or failing
    again = claims_sweep(spec, tmp_path, quick=True, workers=1, progress=False, intent="resume")
    assert [r["wall_s"] for r in again] == [r["wall_s"] for r in rows]  # nothing redone


def test_claims_on_this_projects_arm_match_the_readme():
    from flexarm_mj.studies.claims import evaluate_candidate

    r = evaluate_candidate({}, theta2_points=5, selection_points=8, simulate=False)
    assert r["holds_crossover_u1"] and all(1.0 < c < 1.1 for c in r["crossover_u1_rad_s"])  # 1.08, 1.05
    assert not r["holds_gamma_below_4_6"] and r["gamma_min_max"] > 28


@pytest.mark.parametrize("change,needle", [({"kind": "study"}, "kind must be \"claims\""),
                                           ({"box": {"hub1_inertia": {"low": -1, "high": 1}}},
                                            r"box.hub1_inertia.low: -1 is outside the allowed range \[0, inf\) \(hub 1 inertia, kg m²\)"),
                                           ({"box": {"hub1_inertia": {"low": 0, "high": 1, "scale": "log"}}},
                                            "log scale needs low > 0"),
                                           ({"tolerances": {"gamma": 0.5}}, "tolerances.gamma must be")])
def test_claims_spec_refuses_bad_input_in_one_line(change, needle):
    from flexarm_mj.studies.claims import ClaimsSpec

    data = {"kind": "claims", "name": "x", "box": {"hub1_inertia": {"low": 0.1, "high": 1.0}}, **change}
    with pytest.raises(ParameterError, match=needle):
        ClaimsSpec.from_dict(data)


def test_sweep_points_a_claims_spec_to_its_command():
    from pathlib import Path

    from flexarm_mj.studies import load_spec

    with pytest.raises(ParameterError, match="is a claims study.*flexarm claims"):
        load_spec(Path(__file__).resolve().parents[2] / "scripts" / "studies" / "unknown_arm.toml")
