"""The README's numbers are the run's: every generated block equals what
scripts/readme_numbers.py renders from scripts/readme/reproduce.json (which it extracted
from one `flexarm reproduce` run), and every benchmark block is present and filled."""

import importlib.util
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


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
        assert blocks.get(key), f"README block {key!r} is empty: run flexarm bench {key} --readme"
    for key in ("flexible-ff", "flexible-ff-loop", "flexible-ff-design"):
        assert blocks.get(key), f"README block {key!r} is empty: run python scripts/bench_feedforward.py --readme"
    for key, dim in (("motion", "duration"), ("ff-payload", "payload_mass"), ("ff-stiffness", "EI1_pct")):
        assert blocks.get(key), f"README block {key!r} is empty: run python scripts/motion_table.py DIR --dim {dim}"


def _audit_script():
    spec = importlib.util.spec_from_file_location("paper_audit", ROOT / "scripts" / "paper_audit.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_paper_audit_blocks_match_their_json():
    mod = _audit_script()
    blocks = _blocks((ROOT / "README.md").read_text())
    numbers = json.loads((ROOT / "scripts" / "readme" / "paper_audit.json").read_text())
    for key, body in mod.render(numbers).items():
        assert blocks.get(key) == body.strip(), f"README block {key!r} differs: rerun python scripts/paper_audit.py --readme"
    claims = json.loads((ROOT / "scripts" / "readme" / "unknown_arm.json").read_text())
    assert blocks.get("unknown-arm") == mod.render_claims(claims).strip(), \
        "README block 'unknown-arm' differs: rerun python scripts/paper_audit.py --claims DIR --readme"
    # the README's conclusion is the study's
    assert claims["all_hold"] == 0 and "No candidate in the box makes the statements true together" in \
        (ROOT / "README.md").read_text()


def test_damping_study_blocks_are_filled():
    blocks = _blocks((ROOT / "README.md").read_text())
    for key in ("damping-paper", "damping-robust"):
        assert blocks.get(key), f"README block {key!r} is empty: run python scripts/motion_table.py DIR " \
                                f"--dim damping_model --block {key} --readme"


def test_compare_reproduce_groups_the_differences_and_knows_the_arithmetic():
    spec = importlib.util.spec_from_file_location("compare_reproduce", ROOT / "scripts" / "compare_reproduce.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rec = json.loads((ROOT / "scripts" / "readme" / "reproduce.json").read_text())
    now = json.loads(json.dumps(rec))
    now["runs"]["robust/model12/naive+flexible"]["rms_tip_error_m"] *= 1 + 2e-4
    res = mod.compare(rec, now)
    assert res["same_arithmetic"] is True
    g = res["groups"]["flexible feed-forward, model12 and MuJoCo"]
    assert g["worst"] == "robust/model12/naive+flexible" and abs(g["max_rel"] - 2e-4) < 1e-12
    assert all(v["max_rel"] == 0.0 for k, v in res["groups"].items() if k != "flexible feed-forward, model12 and MuJoCo")
    assert sum(v["runs"] for v in res["groups"].values()) == sum(r["rms_tip_error_m"] is not None for r in rec["runs"].values())
    now["arithmetic"] = {**rec["arithmetic"], "cpu": "another"}
    assert mod.compare(rec, now)["same_arithmetic"] is False
    assert mod.compare({k: v for k, v in rec.items() if k != "arithmetic"}, now)["same_arithmetic"] is None


def test_the_layout_block_is_the_trees():
    spec = importlib.util.spec_from_file_location("readme_layout", ROOT / "scripts" / "readme_layout.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert _blocks((ROOT / "README.md").read_text()).get("layout") == mod.block().strip(), \
        "README block 'layout' differs from the tree: rerun python scripts/readme_layout.py --readme"


def test_the_contributing_guides_worked_example_runs(tmp_path):
    """docs/contributing.md adds a study dimension in one entry; its example, run as written,
    sweeps over it (and the entry is removed again)."""
    from flexarm_mj.studies.parameters import PARAMETERS

    text = (ROOT / "docs" / "contributing.md").read_text()
    (code,) = re.findall(r"```python\n(.*?)```", text, re.S)
    ns = {"OUT": tmp_path / "out"}
    try:
        exec(compile(code, "docs/contributing.md", "exec"), ns)  # noqa: S102
    finally:
        PARAMETERS.pop("payload_pct", None)
    rows = ns["rows"]
    masses = sorted(r["payload_pct"] for r in rows)
    assert masses == [-50.0, 100.0] and all(r["status"] == "stable" for r in rows)
    assert rows[0]["rms_tip_error_m"] != rows[1]["rms_tip_error_m"]  # the dimension changed the plant
