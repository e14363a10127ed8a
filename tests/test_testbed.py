"""The open testbed: protocols, one registry of typed names, one run description, the
scheduling domain, arm parameters from the command line, the public API, the package."""

from __future__ import annotations

import ast
import inspect
import json
import re
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from cli_runner import flexarm

import flexarm_mj
from flexarm_mj import (
    BaseController,
    ControllerSpec,
    DesignSpec,
    FlexarmError,
    ParameterError,
    PlantSpec,
    RunSpec,
    controller_names,
    parse_controller,
    parse_plant,
    plant_names,
    register_controller,
    run_loop,
    simulate,
    unregister,
)
from flexarm_mj.constants import PAPER_POINTS_DEG
from flexarm_mj.controllers import ControllerContext, controller_bank

ROOT = Path(__file__).resolve().parents[1]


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


@pytest.mark.parametrize("bad", ["model9", "model24", "model", "sim"])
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


# ---------------------------------------------------------------- one run description
def test_controller_and_plant_with_different_periods_cannot_run():
    from flexarm_mj.plants import AnalyticPlant

    bank = controller_bank(DesignSpec(), 1e-3)
    plant = AnalyticPlant(flexarm_mj.seed_params(), control_dt=2e-3)
    with pytest.raises(ParameterError, match=r"controller control_dt = 0.001 s differs from the plant's "
                                             r"control_dt = 0.002 s"):
        run_loop(plant, bank.feedback("scheduled"), 1.0)


def test_a_run_builds_plant_and_controller_at_its_own_period():
    res = simulate(RunSpec(control_dt=2e-3, settle=0.0, design=DesignSpec(line=flexarm_mj.TipLine(duration=1.0))))
    assert np.allclose(np.diff(res.t), 2e-3) and res.meta["run"]["control_dt_s"] == 2e-3


def test_protocol_violations_are_refused_before_work():
    from flexarm_mj.plants import AnalyticPlant

    plant = AnalyticPlant(flexarm_mj.seed_params())
    with pytest.raises(ParameterError, match=r"does not implement the Controller protocol \(missing: control_dt"):
        run_loop(plant, lambda t, s: np.zeros(2), 0.1)


@pytest.mark.long
def test_exact_gains_track_the_default_move_to_its_end():
    exact = simulate(RunSpec(plant="model8", controller="scheduled", table=0))
    tab = simulate(RunSpec(plant="model8", controller="scheduled"))
    assert exact.stable and exact.t[-1] == pytest.approx(exact.meta["run"]["settle_s"] + 4.0)
    a, b = exact.metrics()["rms_tip_error_m"], tab.metrics()["rms_tip_error_m"]
    assert a == pytest.approx(b, rel=1e-3)


@pytest.mark.parametrize("design", ["robust", "paper"])
def test_exact_and_tabulated_gains_agree_over_the_whole_domain(design):
    """README: the 401-point table matches the exact law to 1e-3 (relative, 2-norm) for the
    continuously scheduled schemes everywhere between its nodes."""
    spec = DesignSpec() if design == "robust" else flexarm_mj.paper_spec()
    bank = controller_bank(spec)
    for name in ("scheduled", "naive"):
        err = bank.schedule(name).table_error()
        assert max(err.values()) < 1e-3, (name, err)
    d = bank.design
    s = bank.schedule("scheduled")
    outside = d.domain.hi + 0.01  # a measured θ2 beyond the path's end: both paths clamp alike
    for a, b in zip(s(outside), s.exact(outside)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_the_exact_path_keeps_the_last_theta2s_matrices_read_only():
    from flexarm_mj.controllers.runtime import DiscreteSchedule

    bank = controller_bank(DesignSpec())
    s = DiscreteSchedule(bank.scheduler("scheduled"), bank.design.W1_matrices, 1e-3, table=0, W2=bank.design.W2)
    hi = s.domain.hi
    first = s.exact(hi + 0.1)  # clamped to the domain's end: the same θ2 as the next call
    assert s.exact(hi) is first and not any(a.flags.writeable for a in first)
    fresh = DiscreteSchedule(bank.scheduler("scheduled"), bank.design.W1_matrices, 1e-3, table=0, W2=bank.design.W2)
    for a, b in zip(s.exact(s.domain.lo), fresh.exact(s.domain.lo)):  # another θ2: computed, not kept
        np.testing.assert_array_equal(a, b)


def test_designs_are_cached_by_what_they_depend_on():
    a = controller_bank(DesignSpec(), 1e-3, 401)
    assert controller_bank(DesignSpec(), 1e-3, 401) is a
    assert controller_bank(DesignSpec(), 2e-3, 401) is not a
    assert controller_bank(DesignSpec(), 2e-3, 401).design is a.design  # same design, other period


def test_report_prints_the_constants_from_their_module(tmp_path):
    from flexarm_mj import constants
    from flexarm_mj.apps.reproduce import _report

    specs = {tag: RunSpec(controller="ff", design=sp).to_dict()["design"]
             for tag, sp in (("paper", flexarm_mj.paper_spec()), ("robust", DesignSpec()))}
    info = {"gamma_min_at_paper_points": [4.0], "outputs": "both", "gamma_min_other_outputs": {},
            "design_points_deg": [-90.0], "gamma_used": [4.6]}
    frozen = {k: {"scheduled": {"max_abscissa": -1.0, "stable_everywhere": True,
                                "intervals": [{"min_margin": 0.1}]}} for k in specs}
    _report(tmp_path, specs, info, frozen, [], 1.0, True)
    text = (tmp_path / "report.md").read_text()
    lim = constants.TORQUE_LIMITS
    assert f"{constants.SETTLE_S:g} s of settling" in text and f"±{lim[0]:g} / ±{lim[1]:g} N m" in text
    assert f"{1 / constants.CONTROL_DT:g} Hz" in text


# ------------------------------------------------------------ parameters from the CLI
def _cli(*args, timeout=300):
    return flexarm(*args)


def test_param_changes_the_plant_and_is_recorded(tmp_path):
    base = ["simulate", "--controller", "ff", "--duration", "1", "--settle", "0", "--json"]
    r0, r1 = _cli(*base), _cli(*base, "--param", "payload_mass=0.5", "--out", str(tmp_path))
    assert r0.returncode == 0 and r1.returncode == 0, r1.stderr
    a, b = json.loads(r0.stdout), json.loads(r1.stdout)
    assert b["run"]["plant_params"]["payload_mass"] == 0.5 and b["run"]["design"]["params"]["payload_mass"] == 0.5
    assert a["run"]["plant_params"]["payload_mass"] == 0.1
    assert a["rms_tip_error_m"] != b["rms_tip_error_m"]
    npz = np.load(tmp_path / "run_model8_ff.npz")
    assert json.loads(str(npz["run"]))["run"]["plant_params"]["payload_mass"] == 0.5
    assert list(npz["sensor_names"])[:2] == ["tip_x", "tip_y"]


def test_plant_param_perturbs_the_plant_only():
    r = _cli("simulate", "--controller", "ff", "--duration", "1", "--settle", "0", "--json",
             "--plant-param", "link1.EI=2.0")
    assert r.returncode == 0, r.stderr
    run = json.loads(r.stdout)["run"]
    assert run["plant_params"]["link1"]["EI"] == 2.0 and run["design"]["params"]["link1"]["EI"] == 1.4


def test_params_file(tmp_path):
    f = tmp_path / "heavy.toml"
    f.write_text("payload_mass = 0.3\n[link2]\nEI = 1.2\n")
    r = _cli("modes", "--params", str(f), "--json")
    assert r.returncode == 0, r.stderr
    p = json.loads(r.stdout)["params"]
    assert p["payload_mass"] == 0.3 and p["link2"]["EI"] == 1.2


@pytest.mark.parametrize("arg,needle", [("nonsense=1", "unknown arm parameter 'nonsense'"),
                                        ("payload_mass=-1", "ArmParams.payload_mass must be a finite number in [0, inf) (kg)"),
                                        ("payload_mass", "expected NAME=VALUE")])
@pytest.mark.parametrize("cmd", ["simulate", "modes", "plant", "design", "certify", "render", "reproduce"])
def test_bad_param_exits_2_with_one_line(cmd, arg, needle, tmp_path, capsys):
    from flexarm_mj.apps.cli import main

    extra = ["--out", str(tmp_path / ("x.mp4" if cmd == "render" else "o"))] if cmd in ("render", "reproduce") else []
    assert main([cmd, "--param", arg, *extra]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], lines
    assert not (tmp_path / "o").exists()  # refused before any work


def test_negative_numbers_in_every_notation():
    r = _cli("plant", "--theta2", "-6.5e1", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["theta2_deg"] == -65.0


# -------------------------------------------------------------- errors and the package
def test_one_exception_hierarchy():
    from flexarm_mj.errors import NumericalError, RenderError, SimulationDiverged
    from flexarm_mj.robust import RiccatiError
    from flexarm_mj.scheduling import SchedulingError

    for cls in (ParameterError, NumericalError, SimulationDiverged, RenderError, RiccatiError, SchedulingError):
        assert issubclass(cls, FlexarmError)
    assert issubclass(ParameterError, ValueError) and issubclass(SchedulingError, ArithmeticError)


def test_cli_keeps_the_traceback_of_a_bug(monkeypatch, capsys):
    from flexarm_mj.apps import cli
    from flexarm_mj.apps.cli import modes

    def boom(args):
        raise KeyError("a bug")

    monkeypatch.setattr(modes, "run", boom)  # add_parser binds the module's function at call time
    with pytest.raises(KeyError):
        cli.main(["modes"])


def test_help_imports_no_heavy_library():
    code = ("import sys; from flexarm_mj.apps.cli import build_parser; build_parser().format_help(); "
            "print(sorted(m for m in ('scipy', 'control', 'mujoco', 'matplotlib') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


@pytest.mark.parametrize("argv,body", [
    (["sweep", "{spec}", "--out", "{out}"], 'name = "bad"\nseed = -1\n'),
    (["simulate", "--param", "link1.EI=-2"], None),
])
def test_bad_input_is_refused_before_the_numerical_stack_loads(tmp_path, argv, body):
    """A refusal costs no python-control, scipy, MuJoCo or matplotlib import (each layer's names
    load lazily), so a bad input comes back in a fraction of a second."""
    spec = tmp_path / "s.toml"
    if body is not None:
        spec.write_text(body)
    argv = [a.format(spec=spec, out=tmp_path / "o") for a in argv]
    code = ("import sys; from flexarm_mj.apps.cli import main; status = main(" + repr(argv) + "); "
            "print(status, sorted(m for m in ('scipy', 'control', 'mujoco', 'matplotlib') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "2 []", r.stdout + r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_help_shows_every_default():
    from flexarm_mj.apps.cli import build_parser

    sub = build_parser()._subparsers._group_actions[0].choices
    for name, sp in sub.items():
        for act in sp._actions:
            if act.option_strings and act.help is None:
                pytest.fail(f"{name} {act.option_strings} has no help line")
        assert "(default:" in sp.format_help() or name == "bench", name


def test_public_api_is_documented():
    missing = []
    for name in flexarm_mj.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(flexarm_mj, name)
        if isinstance(obj, (tuple, str)):
            continue
        if not inspect.getdoc(obj):
            missing.append(name)
        if inspect.isclass(obj):
            for m, v in vars(obj).items():
                if not m.startswith("_") and callable(v) and not inspect.getdoc(v):
                    missing.append(f"{name}.{m}")
    assert not missing, missing


@pytest.mark.long
def test_readme_python_snippets_run(tmp_path, monkeypatch):
    """The README's "Use it from Python" section, executed as written."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Use it from Python", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len(blocks) >= 3
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    try:
        for b in blocks:
            ast.parse(b)
            exec(compile(b, "README.md", "exec"), ns)  # noqa: S102
    finally:
        if "pd" in controller_names():  # the README registers it; leave the registry as it was
            unregister("pd")


def test_the_models_live_once_in_the_repository():
    """models/ is the one copy in the source tree (the wheel's is made from it at build
    time), and a checkout's package reads it."""
    import tomllib

    from flexarm_mj.plants.mjcf import MODELS_DIR

    assert not (ROOT / "flexarm_mj" / "models").exists()
    assert MODELS_DIR == ROOT / "models" and (MODELS_DIR / "scene.xml").is_file()
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.relative_to(ROOT).parent.parts) for p in (ROOT / "flexarm_mj").rglob("__init__.py")}
    assert listed == found | {"flexarm_mj.models"}  # every sub-package is shipped


@pytest.mark.long
def test_wheel_ships_the_models(tmp_path):
    """The wheel the project's build backend makes (what pip calls to install it; CI installs
    through pip itself) holds the MJCF models and no tests or scripts."""
    import tomllib

    backend = tomllib.loads((ROOT / "pyproject.toml").read_text())["build-system"]["build-backend"]
    code = f"import importlib; importlib.import_module({backend!r}).build_wheel({str(tmp_path)!r})"
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    wheel = zipfile.ZipFile(next(tmp_path.glob("flexarm_mj-*.whl")))
    names = wheel.namelist()
    for name in ("flexarm.xml", "scene.xml"):  # copied from models/ by the build
        assert wheel.read(f"flexarm_mj/models/{name}") == (ROOT / "models" / name).read_bytes()
    assert not any(n.startswith(("tests/", "scripts/")) for n in names)


def _source_files() -> list[str]:
    """The repository's files: git's list in a checkout, else every file of the tree but
    caches, builds and results."""
    r = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if r.returncode == 0 and r.stdout.strip():
        return r.stdout.split()
    skip = ("__pycache__", ".egg-info", "build", "dist", ".git", ".pytest_cache", ".ruff_cache", ".hypothesis")
    return [str(p.relative_to(ROOT)) for p in ROOT.rglob("*")
            if p.is_file() and not any(part.startswith("results") or part.endswith(skip) for part in p.parts)]


def test_repository_cites_only_files_it_has():
    tracked = _source_files()
    assert any(f.endswith("README.md") for f in tracked)
    cited = set()
    for f in tracked:
        if f.endswith((".py", ".md", ".toml")) and (ROOT / f).exists():
            src = (ROOT / f).read_text(errors="replace")
            assert "DESIGN" + ".md" not in src, f  # the architecture notes are not in the repository
            cited |= {m for m in re.findall(r"\b((?:scripts|tests|models|flexarm_mj)/[\w./-]+\.(?:py|toml|xml|png))",
                                            src) if not re.search(r"[*A-Z]{2,}|_X\.", m)}
    missing = sorted(c for c in cited if not (ROOT / c).exists())
    assert not missing, missing


def test_points_are_named_by_magnitude():
    assert controller_names(PAPER_POINTS_DEG)[1:4] == ("lti-90", "lti-65", "lti-36")




def test_layers_import_only_from_the_layers_before_them():
    """flexarm_mj.LAYERS: each layer imports (at module level or inside a function) only
    from itself and the layers listed before it; every module of the package is in a layer."""
    pkg = ROOT / "flexarm_mj"
    bad = []
    for f in pkg.rglob("*.py"):
        rel = f.relative_to(pkg)
        if rel.name == "__init__.py" and len(rel.parts) == 1:
            continue
        own = flexarm_mj.LAYERS.index(rel.parts[0].removesuffix(".py"))
        for node in ast.walk(ast.parse(f.read_text())):
            mods = ([a.name for a in node.names] if isinstance(node, ast.Import)
                    else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for m in mods:
                parts = m.split(".")
                if parts[0] != "flexarm_mj" or len(parts) < 2:
                    continue
                if flexarm_mj.LAYERS.index(parts[1]) > own:
                    bad.append(f"{rel} imports {m}")
    assert not bad, bad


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


def test_every_function_is_short_and_simple_enough_to_read_at_once():
    """No function of the package is longer than 60 lines or of cyclomatic complexity above
    15 (radon's count: branches, loops, boolean operators, comprehensions)."""
    from radon.complexity import cc_visit

    too_long, too_complex = [], []
    for f in sorted((ROOT / "flexarm_mj").rglob("*.py")):
        src = f.read_text()
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno >= 60:
                too_long.append(f"{f.relative_to(ROOT)}:{node.lineno} {node.name}")
        for block in cc_visit(src):
            for fn in [block, *getattr(block, "methods", [])]:
                if type(fn).__name__ == "Function" and fn.complexity > 15:
                    too_complex.append(f"{f.relative_to(ROOT)}:{fn.lineno} {fn.name} ({fn.complexity})")
    assert not too_long and not too_complex, (too_long, too_complex)
