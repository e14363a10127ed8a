"""The README's numbers are the run's: every generated block equals what
scripts/readme_numbers.py renders from scripts/readme/reproduce.json (which it extracted
from one `flexarm reproduce` run), and every benchmark block is present and filled."""

import importlib.util
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("readme_numbers", ROOT / "scripts" / "readme_numbers.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _blocks(text: str) -> dict:
    return {k: v.strip() for k, v in re.findall(r"<!-- bench:([\w-]+) -->\n(.*?)<!-- /bench:\1 -->", text, re.S)}


def test_reproduce_numbers_in_the_readme_match_the_runs_json():
    mod = _script()
    numbers = json.loads((ROOT / "scripts" / "readme" / "reproduce.json").read_text())
    blocks = _blocks((ROOT / "README.md").read_text())
    for key, body in mod.render(numbers).items():
        assert blocks.get(key) == body.strip(), f"README block {key!r} differs from reproduce.json: rerun " \
                                                "python scripts/readme_numbers.py RESULTS"


def test_the_tip_rms_table_rounds_the_stored_errors():
    numbers = json.loads((ROOT / "scripts" / "readme" / "reproduce.json").read_text())
    table = _blocks((ROOT / "README.md").read_text())["tip-rms"]
    row = next(ln for ln in table.splitlines() if ln.startswith("| scheduled"))
    cells = [c.strip() for c in row.strip("|").split("|")][1:]
    run = numbers["runs"]["robust/mujoco/scheduled"]
    mm = 1000 * run["rms_tip_error_m"]
    assert abs(float(cells[5]) - mm) <= (0.005 if mm < 10 else 0.05)


def test_every_benchmark_block_is_filled():
    blocks = _blocks((ROOT / "README.md").read_text())
    for key in ("model", "design", "mujoco", "render", "sweep", "scheduling", "cli", "store", "reproduce"):
        assert blocks.get(key), f"README block {key!r} is empty: run python scripts/bench_{key}.py --readme"
    for key in ("flexible-ff", "flexible-ff-loop", "flexible-ff-design"):
        assert blocks.get(key), f"README block {key!r} is empty: run python scripts/bench_feedforward.py --readme"
    for key, dim in (("motion", "duration"), ("ff-payload", "payload_mass"), ("ff-stiffness", "EI1_pct")):
        assert blocks.get(key), f"README block {key!r} is empty: run python scripts/motion_table.py DIR --dim {dim}"
