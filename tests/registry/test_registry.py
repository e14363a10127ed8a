"""One registry of typed names: round trips, refusals that list the choices, design points by
magnitude, plugins from entry points."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from flexarm_mj import (
    ControllerSpec,
    DesignSpec,
    ParameterError,
    PlantSpec,
    RunSpec,
    controller_names,
    parse_controller,
    parse_plant,
    plant_names,
)
from flexarm_mj.constants import PAPER_POINTS_DEG

ROOT = Path(__file__).resolve().parents[2]


# ------------------------------------------------------------------------- registry
def test_every_registered_name_round_trips():
    for name in controller_names() + controller_names((-80.0, -50.0)):
        assert str(parse_controller(name)) == name
    for name in plant_names() + ("model16", "model20"):
        assert str(parse_plant(name)) == name
    assert parse_controller("lti-65") == ControllerSpec("lti", 65)
    assert parse_plant("model12") == PlantSpec("model", 2)


@pytest.mark.parametrize("bad,needle", [("pid", "allowed: ff, lti-90, lti-65, lti-36, naive"),
                                        ("lti", "needs a design point"), ("lti-x", "whole number"),
                                        ("scheduled-65", "allowed:")])
def test_unknown_controller_names_the_choices(bad, needle):
    with pytest.raises(ParameterError, match=re.escape(needle)):
        parse_controller(bad)


@pytest.mark.parametrize("bad", ["model9", "model40", "model", "sim"])
def test_unknown_plant_names_the_choices(bad):
    with pytest.raises(ParameterError, match="allowed: model8, model12, mujoco"):
        parse_plant(bad)


def test_missing_design_point_is_an_error_listing_the_points():
    design = DesignSpec(points_deg=(-90.0, -50.0))
    with pytest.raises(ParameterError, match=r"no point at theta2 = -65 deg; its points: lti-90 \(-90 deg\), "
                                             r"lti-50 \(-50 deg\)"):
        RunSpec(controller="lti-65", design=design)
    RunSpec(controller="lti-50", design=design)  # the point it has is fine


def test_scheme_lists_come_from_the_registry_only():
    """No module but the registry spells out the list of built-in schemes."""
    for f in (ROOT / "flexarm_mj").rglob("*.py"):
        if f.name == "registry.py":
            continue
        src = f.read_text()
        assert not re.search(r'"lti-\d+"\s*,\s*"lti-\d+"', src), f
        assert not re.search(r'\(\s*"ff"\s*,\s*"lti', src), f


def test_points_are_named_by_magnitude():
    assert controller_names(PAPER_POINTS_DEG)[1:4] == ("lti-90", "lti-65", "lti-36")


def test_an_installed_packages_entry_point_plugin_is_loaded_once(tmp_path):
    """A package that declares an entry point in the group ``flexarm_mj.plugins`` registers
    its controller on load_plugins(); the installed packages' metadata is read once per
    process (every study run and every StudySpec loads the plugins)."""
    (tmp_path / "ep_plugin.py").write_text(textwrap.dedent('''
        from flexarm_mj import register_controller
        register_controller("ep_ff", "flexarm_mj.controllers.builtin:make_feedforward")
    '''))
    dist = tmp_path / "ep_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: ep-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[flexarm_mj.plugins]\nep = ep_plugin\n")
    code = textwrap.dedent('''
        import importlib.metadata as md
        reads = []
        real = md.entry_points
        md.entry_points = lambda **kw: reads.append(kw) or real(**kw)
        from flexarm_mj.registry import controller_names, load_plugins
        first, second = load_plugins(), load_plugins()
        print(first, second, "ep_ff" in controller_names(), len(reads))
    ''')
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["['ep_plugin']", "[]", "True", "1"]
