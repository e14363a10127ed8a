"""The default combination, scheduled + flexible with default options (the hinge chain's
least-squares inverse for the arm identified on the plant), against the tracking targets of
the robust-tracking issue: ≤ 1.5 mm on MuJoCo at the nominal arm, never worse than its
feed-forward alone, and ≤ 10 mm, stable and unsaturated, at the corners of the payload × EI
box (measured 0.46 / 1.58 mm nominal, worst corner 1.3 mm: `flexarm bench tracking`)."""

from dataclasses import replace

import pytest

from flexarm_mj.simulation.runs import RunSpec, simulate

_EI = 1.4


def _corner(spec, payload, ei):
    return replace(spec, plant_params=spec.design.params.with_overrides(
        {"payload_mass": payload, "link1.EI": _EI * ei, "link2.EI": _EI * ei}))


@pytest.mark.long
def test_the_default_loop_tracks_mujoco_to_a_millimetre_and_a_half_and_beats_its_feedforward():
    loop = simulate(RunSpec(plant="mujoco", controller="scheduled", feedforward="flexible"))
    ff = simulate(RunSpec(plant="mujoco", controller="ff", feedforward="flexible"))
    assert loop.meta["adapt"]["identified"]["payload"] == pytest.approx(0.1, abs=0.01)
    e_loop, e_ff = loop.metrics()["rms_tip_error_m"], ff.metrics()["rms_tip_error_m"]
    assert e_loop <= 1.5e-3 and e_loop < e_ff


@pytest.mark.heavy
@pytest.mark.parametrize("payload,ei", [(0.05, 0.8), (0.05, 1.2), (0.2, 0.8), (0.2, 1.2)])
def test_the_default_loop_holds_every_corner_of_the_box_on_mujoco(payload, ei):
    m = simulate(_corner(RunSpec(plant="mujoco", controller="scheduled", feedforward="flexible"), payload, ei)).metrics()
    assert m["stable"] and m["saturated_fraction"] == 0.0 and m["rms_tip_error_m"] <= 10e-3


def test_the_report_leads_with_the_default_combination_on_every_plant():
    """reproduce's report: the headline table has one row per plant, the default combination
    first, beside its feed-forward alone and the rigid schemes."""
    from flexarm_mj.apps.reproduce import _headline_lines, _RunTable

    rows = [{"design": "robust", "plant": p, "controller": c, "feedforward": f, "stable": True,
             "rms_tip_error_m": 1e-3 * (i + 1)}
            for p in ("model8", "mujoco") for i, (c, f) in enumerate(
                [("scheduled", "flexible"), ("ff", "flexible"), ("scheduled", "rigid"), ("ff", "rigid")])]
    lines = _headline_lines(_RunTable(rows, (-90.0, -65.0, -36.0)))
    assert lines[0].startswith("## Headline")
    assert "| mujoco | 1.00 mm | 2.00 mm | 3.00 mm | 4.00 mm |" in lines
    assert not _headline_lines(_RunTable([r for r in rows if r["feedforward"] == "rigid"], (-65.0,)))


def test_reproduce_ends_its_log_with_the_headline():
    from flexarm_mj.apps.reproduce import _log_headline

    rows = [{"design": "robust", "plant": "mujoco", "controller": c, "feedforward": "flexible", "rms_tip_error_m": v}
            for c, v in (("scheduled", 4e-4), ("ff", 2.6e-3))]
    lines = []
    _log_headline(rows, lines.append)
    assert lines == ["headline, scheduled + flexible with the default options (robust design): "
                     "mujoco 0.40 mm (feed-forward alone 2.60 mm)"]
