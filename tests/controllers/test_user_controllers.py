"""A user's own controller on every plant, in reproduce, in a study and through the command
line with a plugin."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import flexarm_mj
from flexarm_mj import (
    BaseController,
    DesignSpec,
    RunSpec,
    register_controller,
    simulate,
    unregister,
)
from flexarm_mj.controllers import ControllerContext, controller_bank

ROOT = Path(__file__).resolve().parents[2]


# ------------------------------------------------------------ a user's own controller
class JointPD(BaseController):
    """Joint PD around the reference angles plus the rigid feed-forward torque; the rate
    error low-passed at 30 rad/s (the MuJoCo chain's fast modes destabilize a raw D term)."""

    def __init__(self, ctx: ControllerContext, kp=(5.0, 2.0), kd=(1.0, 0.3)):
        super().__init__(ctx.control_dt)
        self.ref, self.kp, self.kd = ctx.reference, np.asarray(kp), np.asarray(kd)
        self.reset()

    def reset(self):
        self.ed = np.zeros(2)

    def __call__(self, t, sensors):
        r = self.ref.sample(np.array([t]))
        self.ed += 30.0 * self.control_dt * (r["theta_d"][0] - sensors[4:6] - self.ed)
        return r["u"][0] + self.kp * (r["theta"][0] - sensors[2:4]) + self.kd * self.ed

    def metadata(self):
        return {"scheme": "joint PD", "kp": self.kp.tolist(), "kd": self.kd.tolist()}


@pytest.fixture(scope="module")
def pd():
    register_controller("pd_test", JointPD, description="joint PD + rigid feed-forward (test)")
    yield "pd_test"
    unregister("pd_test")


@pytest.mark.parametrize("plant", ["model8", "model12", "mujoco"])
def test_user_controller_runs_on_every_plant(pd, plant):
    res = simulate(RunSpec(plant=plant, controller=pd, settle=0.2))
    assert res.stable, res.reason
    assert res.meta["scheme"] == "joint PD" and res.meta["controller"] == pd
    assert res.t[-1] == pytest.approx(4.2)
    # the loop acts: the torque differs from the rigid feed-forward it adds to
    u_ff = flexarm_mj.ReferenceMotion(flexarm_mj.seed_params()).sample(res.t)["u"]
    assert np.max(np.abs(res.torque - u_ff)) > 1e-3


def test_reproduce_warms_its_designs_beside_a_registered_controller(pd):
    """Found by a test-order failure: with a user's controller registered in the process
    (``flexarm --plugin MOD reproduce``, or a test that registered one), reproduce's warm-up
    asked the design's bank for that controller's gain table and stopped ("not a built-in
    scheduling scheme") before any run."""
    from flexarm_mj.apps.reproduce import _warm

    _warm({"robust": DesignSpec()}, ("rigid",), None)
    bank = controller_bank(DesignSpec())
    assert pd not in bank._sched and {"scheduled", "naive", "lti-65"} <= set(bank._sched)


def test_user_controller_in_a_study_lands_in_the_same_tables(pd, tmp_path):
    from flexarm_mj.studies import StudySpec, sweep

    # model8: the tables are what is checked here; the user's controller on MuJoCo is
    # test_user_controller_runs_on_every_plant's
    spec = StudySpec.from_dict({"name": "pd_vs_ff", "plants": ["model8"], "controllers": [pd, "ff"],
                                "dimensions": {"payload_mass": {"grid": [0.1, 0.12]}}})
    rows = sweep(spec, tmp_path, workers=1, progress=False, figures=False)
    assert sorted({r["controller"] for r in rows}) == sorted([pd, "ff"]) and len(rows) == 4
    assert all(r["status"] == "stable" for r in rows)
    csv = (tmp_path / "summary.csv").read_text()
    assert f"model8,{pd}," in csv and "model8,ff," in csv


@pytest.mark.long
def test_user_controller_through_the_cli_render_with_a_plugin(tmp_path):
    """A plugin's controller rendered through the real command line; a run that needs no
    design (the rigid reference only) does not load python-control (half of the process's
    start-up before DesignSpec moved out of the design module)."""
    mod = tmp_path / "my_pd_plugin.py"
    loaded = tmp_path / "loaded.txt"
    mod.write_text(textwrap.dedent(f'''
        import atexit, sys
        import numpy as np
        from flexarm_mj import BaseController, register_controller

        atexit.register(lambda: open({str(loaded)!r}, "w").write(" ".join(sorted(
            m for m in ("control", "slycot", "mujoco", "matplotlib") if m in sys.modules))))

        class PD(BaseController):
            def __init__(self, ctx):
                super().__init__(ctx.control_dt)
                self.ref = ctx.reference

            def __call__(self, t, s):
                r = self.ref.sample(np.array([t]))
                return r["u"][0] + 30.0 * (r["theta"][0] - s[2:4]) + 5.0 * (r["theta_d"][0] - s[4:6])

        register_controller("mypd", PD)
    '''))
    out = tmp_path / "pd.gif"
    env = {**__import__("os").environ, "PYTHONPATH": str(tmp_path)}
    r = subprocess.run([sys.executable, "-m", "flexarm_mj.apps.cli", "--plugin", "my_pd_plugin", "render",
                        "--plant", "model8", "--controller", "mypd", "--duration", "0.5", "--settle", "0",
                        "--fps", "4", "--size", "64x48", "--out", str(out), "--json"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 0 and json.loads(r.stdout)["video"] == str(out)
    assert loaded.read_text() == "matplotlib mujoco"  # the renderer and the figure writer, no control stack
