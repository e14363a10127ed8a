"""A study's worst case per scheme (worst.json, worst.md and the figure against each
dimension), and the adapted flexible feed-forward as a study feed-forward."""

import json

import pytest

from flexarm_mj.constants import DEFAULT_ADAPT
from flexarm_mj.simulation.runs import RunSpec, study_feedforward, with_study_feedforward
from flexarm_mj.studies.results import Layout, worst_cases, worst_markdown, write_outputs
from flexarm_mj.studies.runner import expand_runs
from flexarm_mj.studies.spec import StudySpec


def _row(i, plant, ctrl, ff, payload, damping, rms, status="stable"):
    return {"id": f"{plant}/{ctrl}/{i}", "key": f"{i:064x}", "plant": plant, "controller": ctrl, "feedforward": ff,
            "payload_mass": payload, "damping_model": damping, "stable": status == "stable",
            "status": status, "rms_tip_error_m": rms, "max_tip_error_m": None if rms is None else 2 * rms}


_ROWS = [_row(0, "mujoco", "scheduled", "flexible", 0.05, "modal", 0.002),
         _row(1, "mujoco", "scheduled", "flexible", 0.2, "modal", 0.009),
         _row(2, "mujoco", "scheduled", "flexible", 0.2, "stiffness", 0.004),
         _row(3, "mujoco", "scheduled", "flexible+adapt", 0.2, "modal", 0.003),
         _row(4, "mujoco", "ff", "rigid", 0.05, "modal", None, status="diverged"),
         _row(5, "mujoco", "ff", "rigid", 0.2, "modal", 0.3)]


def test_the_worst_case_is_the_largest_stable_error_and_where_it_was():
    worst = {w["controller"]: w for w in worst_cases(_ROWS, ("payload_mass", "damping_model"))}
    w = worst["scheduled+flexible"]
    assert w["worst_rms_tip_error_m"] == 0.009 and w["worst_at"] == {"payload_mass": 0.2, "damping_model": "modal"}
    assert w["runs"] == 3 and w["not_stable"] == 0
    assert worst["ff"]["not_stable"] == 1 and worst["ff"]["worst_rms_tip_error_m"] == 0.3
    assert worst["scheduled+flexible+adapt"]["worst_rms_tip_error_m"] == 0.003
    md = worst_markdown(list(worst.values()), "box")
    assert "| scheduled+flexible | 9 |" in md and "| ff | 300 (1 of 2 not stable) |" in md


def test_write_outputs_writes_the_worst_cases_and_their_figure(tmp_path):
    """Also with labels that have no rows yet (ff+flexible here): the stability map once
    failed on them (an empty mask is not boolean)."""
    layout = Layout("box", ("mujoco",), ("ff", "scheduled"), ("rigid", "flexible", "flexible+adapt"),
                    ("payload_mass", "damping_model"), 0)
    write_outputs(_ROWS, layout, tmp_path)
    assert json.loads((tmp_path / "worst.json").read_text())[0]["plant"] == "mujoco"
    assert (tmp_path / "worst.md").read_text().startswith("*box: worst tip RMS")
    assert (tmp_path / "worst_vs_dimensions_mujoco.png").stat().st_size > 10_000
    assert (tmp_path / "stability_map_mujoco.png").is_file()


def test_the_adapted_feedforward_of_a_study_is_the_runs_adapt():
    run = with_study_feedforward(RunSpec(), "flexible+adapt")
    assert (run.feedforward, run.adapt) == ("flexible", DEFAULT_ADAPT)
    assert study_feedforward(run) == "flexible+adapt"
    assert study_feedforward(with_study_feedforward(run, "rigid")) == "rigid"
    spec = StudySpec(name="s", plants=("model8",), controllers=("scheduled",),
                     feedforwards=("rigid", "flexible+adapt"))
    runs = expand_runs(spec)
    assert [r.run.adapt for r in runs] == [None, DEFAULT_ADAPT]
    assert [r.id.split("/")[1] for r in runs] == ["scheduled", "scheduled+flexible+adapt"]
    with pytest.raises(Exception, match="feedforwards"):
        StudySpec(name="s", feedforwards=("rigid+adapt",))
