"""The arm's geometry from the command line and in studies: a tip line of one's own on every
command that runs a motion, checked against the arm; ``flexarm modes`` needs no line."""

import json

from flexarm_mj.apps.cli import main


def test_modes_takes_an_arm_the_default_line_does_not_fit_and_flags_modes_off_by_a_percent(capsys):
    """0.5 m links cannot reach the default line (1, -1)-(1.9, 0); the modes need no line."""
    args = ["modes", "--json", "--param", "link1.length=0.5", "--param", "link2.length=0.5", "--n-modes", "2"]
    assert main(args) == 0
    captured = capsys.readouterr()
    d = json.loads(captured.out)
    diff = d["model_vs_mujoco"]["relative_difference"]
    assert len(diff) == 4 and abs(diff[0]) < 0.01
    flagged = [k for k, v in enumerate(diff) if abs(v) > 0.01]
    assert captured.err.count("warning:") == len(flagged)


def test_a_line_of_ones_own_runs_and_a_line_out_of_reach_is_refused_in_one_line(capsys):
    short = ["--param", "link1.length=0.5", "--param", "link2.length=0.5"]
    assert main(["simulate", "--controller", "ff", "--settle", "0.1", "--json", *short,
                 "--line-start", "0.5,-0.5", "--line-end", "0.9,0.1"]) == 0
    run = json.loads(capsys.readouterr().out)["run"]
    assert run["design"]["line"]["start"] == [0.5, -0.5] and run["design"]["line"]["end"] == [0.9, 0.1]
    assert main(["simulate", "--controller", "ff", *short]) == 2
    assert "workspace" in capsys.readouterr().err
    assert main(["design", "--line-end", "1.9"]) == 2
    assert "--line-end must be a point X,Y" in capsys.readouterr().err


def test_study_dimensions_move_the_line():
    from flexarm_mj.simulation.runs import RunSpec
    from flexarm_mj.studies.parameters import PARAMETERS

    spec = PARAMETERS["line_end_y"].apply(PARAMETERS["line_start_x"].apply(RunSpec(), 1.1), 0.2)
    assert spec.design.line.start == (1.1, -1.0) and spec.design.line.end == (1.9, 0.2)


def test_reproduce_takes_the_line_and_the_chain_from_the_command_line(monkeypatch, tmp_path):
    from flexarm_mj.apps import reproduce as app

    seen = {}
    monkeypatch.setattr(app, "reproduce", lambda out, **kw: seen.update(kw) or {"runs": []})
    # not --quiet: main() would switch the bars off for the rest of this process (other tests assert on them)
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--line-end", "1.8,0.1", "--ff-chain", "6"]) == 0
    assert seen["line"].end == (1.8, 0.1) and seen["line"].start == (1.0, -1.0) and seen["feedforward_chain"] == 6
