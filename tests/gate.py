"""A plugin controller that holds a study at one of its runs, for the tests that need a
study in a known state in a real process (a second writer, SIGKILL, SIGINT)."""

from __future__ import annotations

from pathlib import Path

GATE_PLUGIN = """
import os, time
from flexarm_mj import BaseController, register_controller


class Gated(BaseController):
    \"\"\"The rigid feed-forward. With FLEXARM_TEST_GATE=DIR and FLEXARM_TEST_GATE_AT=N set,
    its N-th construction writes DIR/held and waits (600 s at most) for DIR/go.\"\"\"

    def __init__(self, ctx):
        super().__init__(ctx.control_dt)
        self.ref = ctx.reference
        gate = os.environ.get("FLEXARM_TEST_GATE")
        if gate:
            built = os.path.join(gate, "built")
            with open(built, "a") as f:
                f.write("x")
            if os.path.getsize(built) == int(os.environ["FLEXARM_TEST_GATE_AT"]):
                open(os.path.join(gate, "held"), "w").close()
                deadline = time.time() + 600
                while not os.path.exists(os.path.join(gate, "go")) and time.time() < deadline:
                    time.sleep(0.01)

    def __call__(self, t, s):
        return self.ref.sample([t])["u"][0]


register_controller("gated", Gated)
"""


def write_gate_plugin(folder: Path) -> None:
    """gate_plugin.py in ``folder``: a controller "gated" that holds a study at one of its
    runs (the writer and kill tests, in real processes)."""
    (folder / "gate_plugin.py").write_text(GATE_PLUGIN)
