import json

import pytest
from cli_runner import flexarm, flexarm_process

from flexarm_mj.apps.cli import main


def run(*args):
    return flexarm(*args)


def test_help_lists_subcommands():
    r = flexarm_process("--help")  # the real entry point, once
    assert r.returncode == 0
    for cmd in ("modes", "plant", "design", "simulate", "reproduce", "render", "bench"):
        assert cmd in r.stdout


def test_modes_json(capsys):
    assert main(["modes", "--json", "--n-modes", "2"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert abs(data["beam_clamped_free_rad_s"][0] - 10.742) < 1e-3 and len(data["arm_rad_s"]) == 4


def test_plant_json(capsys):
    assert main(["plant", "--theta2", "-65", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) >= {"poles", "zeros", "crossover_rad_s"} and 0.7 < data["crossover_rad_s"] < 1.4


@pytest.mark.parametrize("args,needle", [
    (["simulate", "--plant", "bogus"], "unknown plant 'bogus'; allowed: model8"),
    (["simulate", "--controller", "pid"], "unknown controller 'pid'; allowed: ff"),
    (["simulate", "--duration", "-1"], "--duration must be in [0.5, 60]"),
    (["reproduce", "--out", "/proc/forbidden/x"], "not writable"),
    (["plant", "--theta2", "10"], "outside the path's range"),
    (["render", "--size", "huge"], "WxH"),
])
def test_bad_input_exits_2_with_one_line(args, needle):
    r = run(*args)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0]


def test_design_json_keys(capsys):
    assert main(["design", "--grid", "12", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"theta2_deg", "gamma_min", "distance_from_first", "design_points_deg"} <= set(data)
    assert len(data["gamma_min"]) == 12 and data["design_points_deg"][0] == -90.0


def test_simulate_json(capsys):
    assert main(["simulate", "--plant", "model8", "--controller", "ff", "--duration", "1.0", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)
    assert {"rms_tip_error_m", "max_tip_error_m", "stable", "plant", "controller"} <= set(m)
