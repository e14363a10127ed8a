"""A results folder is inert and its store trusts nothing it opens: the cases of an audit
of bad input, foreign files and faults, each reproduced here (they failed before the
fixes they name). Odd paths, links, FIFOs, foreign or newer databases, malformed rows,
corrupted key lists, plugins named by a stored spec, validation gaps, interrupted and
killed processes, controllers and plants that break their protocol, servers that bind
more than loopback."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from cli_runner import flexarm, flexarm_process

from flexarm_mj.errors import StoreError
from flexarm_mj.storage import read_owner
from flexarm_mj.studies import StudySpec, sweep

SPEC_TOML = ('name = "tiny"\nplants = ["model8"]\ncontrollers = ["ff"]\n'
             '[dimensions.payload_mass]\ngrid = [0.1, 0.2]\n[dimensions.duration]\ngrid = [0.5]\n')


def small(name="tiny", grid=(0.1, 0.2), **extra) -> StudySpec:
    return StudySpec.from_dict({"name": name, "plants": ["model8"], "controllers": ["ff"], **extra,
                                "dimensions": {"payload_mass": {"grid": list(grid)}, "duration": {"grid": [0.5]}}})


def run_small(out, **kw):
    return sweep(small(), out, workers=1, progress=False, figures=False, **kw)


def one_line(r, needle: str) -> str:
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and needle in lines[0], (r.returncode, r.stderr)
    return lines[0]


def spec_file(tmp_path, text=SPEC_TOML) -> Path:
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


# ------------------------------------------------------------- the path is the path
@pytest.mark.parametrize("names", [("run#1", "run#2"), ("a?x=1", "a?x=2"), ("p%41", "p%42"), ("sp ace", "sp ace2")])
def test_odd_folder_names_keep_their_stores_apart(tmp_path, names):
    """`run#1` and `run#2` both wrote `./run` (the SQLite URI was built without escaping);
    `%` gave a traceback."""
    a, b = (tmp_path / n for n in names)
    run_small(a)
    sweep(small(grid=(0.3,)), b, workers=1, progress=False, figures=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)
    assert read_owner(a)["finished_runs"] == 2 and read_owner(b)["finished_runs"] == 1
    rows = sweep(small(grid=(0.4,)), a, workers=1, progress=False, figures=False, intent="replace")
    assert [r["payload_mass"] for r in rows] == [0.4] and read_owner(b)["finished_runs"] == 1
    r = flexarm("report", str(a))
    assert r.returncode == 0, r.stderr


# --------------------------------------------------------- links and special files
def test_a_symlinked_lock_is_refused_and_its_target_untouched(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    out = tmp_path / "out"
    out.mkdir()
    (out / ".lock").symlink_to(target)
    r = flexarm("sweep", spec_file(tmp_path), "--out", out, "--workers", "1", "--quiet")
    one_line(r, "symbolic link")
    assert target.read_text() == "keep me" and not (out / "results.sqlite").exists()


def test_a_symlinked_database_is_refused_and_its_target_untouched(tmp_path):
    target = tmp_path / "elsewhere.sqlite"
    sqlite3.connect(target).execute("CREATE TABLE mine (x)").connection.commit()
    before = target.read_bytes()
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.sqlite").symlink_to(target)
    with pytest.raises(StoreError, match="symbolic link"):
        run_small(out)
    assert target.read_bytes() == before


def test_a_symlinked_wal_is_refused(tmp_path):
    out = tmp_path / "out"
    run_small(out)
    (out / "results.sqlite-wal").symlink_to(tmp_path / "nowhere")
    with pytest.raises(StoreError, match="results.sqlite-wal is a symbolic link"):
        run_small(out, intent="resume")
    assert not (tmp_path / "nowhere").exists()


def test_a_fifo_lock_is_refused_at_once(tmp_path):
    """A FIFO as .lock made every command hang in open()."""
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / ".lock")
    r = flexarm_process("sweep", spec_file(tmp_path), "--out", out, "--workers", "1", "--quiet", timeout=60)
    one_line(r, "is a FIFO")


def test_a_directory_as_lock_is_one_line(tmp_path):
    out = tmp_path / "out"
    (out / ".lock").mkdir(parents=True)
    r = flexarm("sweep", spec_file(tmp_path), "--out", out, "--workers", "1", "--quiet")
    one_line(r, "is a directory")


def test_derived_files_replace_a_link_instead_of_writing_through_it(tmp_path):
    out = tmp_path / "out"
    run_small(out)
    target = tmp_path / "target.csv"
    target.write_text("keep")
    (out / "runs.csv").unlink()
    (out / "runs.csv").symlink_to(target)
    run_small(out, intent="resume")
    assert target.read_text() == "keep" and not (out / "runs.csv").is_symlink()


def test_simulate_out_replaces_a_symlinked_npz_atomically(tmp_path):
    """simulate --out wrote its .npz through a symlink (np.savez on the final path)."""
    target = tmp_path / "target.npz"
    target.write_bytes(b"keep")
    out = tmp_path / "out"
    out.mkdir()
    (out / "run_model8_ff.npz").symlink_to(target)
    r = flexarm("simulate", "--controller", "ff", "--duration", "0.5", "--settle", "0", "--out", out)
    assert r.returncode == 0, r.stderr
    npz = out / "run_model8_ff.npz"
    assert target.read_bytes() == b"keep" and npz.is_file() and not npz.is_symlink()
    import numpy as np

    assert np.load(npz)["t"].size > 0


# ------------------------------------------------------- a store that is not ours
def _store_with(tmp_path, sql: str) -> Path:
    out = tmp_path / "out"
    run_small(out)
    con = sqlite3.connect(out / "results.sqlite")
    con.executescript(sql)
    con.commit()
    con.close()
    return out


def _untouched(folder: Path):
    before = (folder / "results.sqlite").read_bytes()
    yield
    assert (folder / "results.sqlite").read_bytes() == before


def test_an_unrelated_sqlite_file_is_refused_and_left_as_it_was(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    con = sqlite3.connect(out / "results.sqlite")
    con.execute("CREATE TABLE accounts (id INTEGER, balance REAL)")
    con.execute("INSERT INTO accounts VALUES (1, 10.0)")
    con.commit()
    con.close()
    before = (out / "results.sqlite").read_bytes()
    for intent in ("new", "resume", "replace"):
        with pytest.raises(StoreError, match="is not a flexarm_mj results store"):
            run_small(out, intent=intent)
    r = flexarm("report", out)
    one_line(r, "is not a flexarm_mj results store")
    assert (out / "results.sqlite").read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == ["results.sqlite"]


def test_a_non_database_file_is_refused_in_one_line(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.sqlite").write_bytes(b"not a database at all" * 100)
    r = flexarm("sweep", spec_file(tmp_path), "--out", out, "--workers", "1", "--quiet", "--resume")
    one_line(r, "results.sqlite")


def test_a_newer_schema_is_refused_not_rewritten(tmp_path):
    out = _store_with(tmp_path, "UPDATE meta SET value = '2' WHERE key = 'schema'")
    with pytest.raises(StoreError, match=r"newer flexarm_mj \(store schema 2; this version reads 1\)"):
        run_small(out, intent="resume")
    con = sqlite3.connect(out / "results.sqlite")
    assert con.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()[0] == "2"


@pytest.mark.parametrize("sql, needle", [
    ("UPDATE meta SET value = '{not json' WHERE key = 'owner'", "meta value 'owner' is malformed"),
    ("UPDATE meta SET value = '[1, 2]' WHERE key = 'owner'", "owner record is malformed"),
    ("UPDATE meta SET value = 'NaN' WHERE key = 'schema'", "meta value 'schema' is malformed"),
    ("UPDATE runs SET row = '{\"stable\": tru' WHERE seq = 1", "is malformed"),
    ("UPDATE runs SET row = '[]' WHERE seq = 1", "is not a JSON object"),
    ("UPDATE runs SET key = 'short' WHERE seq = 1", "is not a content hash"),
    ("ALTER TABLE runs ADD COLUMN extra TEXT", "table runs has columns"),
    ("CREATE TABLE other (x)", "is not a flexarm_mj results store"),
])
def test_a_malformed_store_is_refused_in_one_line_before_any_run(tmp_path, sql, needle):
    out = _store_with(tmp_path, sql)
    before = (out / "results.sqlite").read_bytes()
    spec = spec_file(tmp_path)
    for args in (("sweep", spec, "--out", out, "--workers", "1", "--quiet", "--resume"), ("report", out),
                 ("reproduce", "--quick", "--out", out, "--resume", "--quiet")):
        r = flexarm(*args)
        one_line(r, needle)
    assert (out / "results.sqlite").read_bytes() == before


def test_resume_reads_completeness_from_the_rows_not_a_stored_key_list(tmp_path):
    """A corrupted key list (the missing run's key replaced by a finished one's) made
    --resume declare an incomplete study complete."""
    out = tmp_path / "out"
    run_small(out)
    con = sqlite3.connect(out / "results.sqlite")
    gone = con.execute("SELECT key FROM runs WHERE seq = 2").fetchone()[0]
    kept = con.execute("SELECT key FROM runs WHERE seq = 1").fetchone()[0]
    con.execute("DELETE FROM runs WHERE key = ?", (gone,))
    rec = con.execute("SELECT value FROM meta WHERE key = 'job_keys'").fetchone()
    if rec is not None:  # the old store's cache: point it at finished runs only
        keys = json.loads(rec[0])
        keys["keys"] = [kept if k == gone else k for k in keys["keys"]]
        con.execute("UPDATE meta SET value = ? WHERE key = 'job_keys'", (json.dumps(keys),))
    con.commit()
    con.close()
    rows = run_small(out, intent="resume")
    assert len(rows) == 2 and {r["key"] for r in rows} == {gone, kept}


def test_temporaries_of_killed_writes_are_cleared_at_the_next_open(tmp_path):
    out = tmp_path / "out"
    run_small(out)
    stale = [out / ".runs.csv.k2j3h4g5.tmp.csv", out / ".summary.json.abcd_123.tmp.json"]
    for p in stale:
        p.write_bytes(b"")
    theirs = out / ".notes.tmp"  # not a name the package gives its temporaries: left alone
    theirs.write_text("x")
    run_small(out, intent="resume")
    assert not any(p.exists() for p in stale) and theirs.exists()


# ------------------------------------------------------------ reading runs no code
_MARKING_PLUGIN = """
import os
from pathlib import Path
from flexarm_mj import register_controller

Path(os.environ["FLEXARM_TEST_MARK"]).write_text("imported")
register_controller("marked", "flexarm_mj.controllers.builtin:make_feedforward")
"""


def test_report_draws_a_study_whose_plugin_is_gone_and_imports_nothing(tmp_path, monkeypatch):
    """`flexarm report DIR` imported every plugin the stored spec named: reading results
    ran code named by the folder."""
    plugins = tmp_path / "plugins"
    plugins.mkdir()
    (plugins / "marking_plugin.py").write_text(_MARKING_PLUGIN)
    mark = tmp_path / "mark"
    monkeypatch.syspath_prepend(str(plugins))
    monkeypatch.setenv("FLEXARM_TEST_MARK", str(mark))
    spec = spec_file(tmp_path, 'plugins = ["marking_plugin"]\n' + SPEC_TOML.replace('["ff"]', '["marked"]'))
    out = tmp_path / "out"
    r = flexarm("sweep", spec, "--out", out, "--workers", "1", "--no-figures")
    assert r.returncode == 0, r.stderr
    assert "importing marking_plugin" in r.stderr  # the CLI says which modules a spec imports
    mark.unlink()
    r = flexarm_process("report", out, env={"PYTHONPATH": "", "FLEXARM_TEST_MARK": str(mark)})
    assert r.returncode == 0, r.stderr
    assert not mark.exists() and (out / "error_vs_payload_mass_model8.png").stat().st_size > 0


# ------------------------------------------------------------- validation gaps
def test_a_spec_nested_thousands_deep_is_one_line(tmp_path):
    out = tmp_path / "out"
    deep = spec_file(tmp_path, 'name = "deep"\nx = ' + "[" * 5000 + "]" * 5000 + "\n")
    r = flexarm("sweep", deep, "--out", out, "--workers", "1")
    one_line(r, "nests tables or arrays too deeply")
    assert not out.exists()


def test_an_infinite_std_is_refused_before_the_folder_exists(tmp_path):
    out = tmp_path / "out"
    body = ('name = "inf"\nplants = ["model8"]\ncontrollers = ["ff"]\nsamples = 2\n'
            '[dimensions.payload_mass]\ndist = "normal"\nmean = 0.1\nstd = inf\n')
    r = flexarm("sweep", spec_file(tmp_path, body), "--out", out, "--workers", "1")
    one_line(r, "std must be a finite number >= 0, got inf")
    assert not out.exists()


@pytest.mark.parametrize("schemes", [",", "", "scheduled,,naive", "ff", "nonsense"])
def test_certify_refuses_empty_or_unknown_schemes_at_once_and_leaves_no_folder(tmp_path, schemes):
    out = tmp_path / "cert"
    t0 = time.perf_counter()
    r = flexarm("certify", "--schemes", schemes, "--out", out, "--method", "lyapunov")
    one_line(r, "--schemes")
    assert time.perf_counter() - t0 < 5 and not out.exists()


def test_a_refused_command_creates_no_output_folder(tmp_path):
    for args in (("design", "--grid", "1"), ("simulate", "--duration", "99"), ("certify", "--grid", "1")):
        out = tmp_path / args[0]
        r = flexarm(*args, "--out", out)
        assert r.returncode == 2 and not out.exists(), (args, r.stderr)
    with pytest.raises(Exception, match="schemes must name at least one"):
        from flexarm_mj import DesignSpec, certify_design

        certify_design(DesignSpec(), schemes=(), out=tmp_path / "py")
    assert not (tmp_path / "py").exists()


# --------------------------------------------------------------------- faults
def _held_sweep(tmp_path, at: int, workers: int = 1, extra=()):
    """A CLI sweep in its own session, held at its ``at``-th run by the gate plugin of
    tests/gate.py; returns (process, out, gate folder) once it is held."""
    from gate import write_gate_plugin

    write_gate_plugin(tmp_path)
    gate = tmp_path / "gate"
    gate.mkdir()
    spec = spec_file(tmp_path, 'plugins = ["gate_plugin"]\n' + SPEC_TOML.replace('["ff"]', '["gated"]')
                     .replace("grid = [0.1, 0.2]", "grid = [0.1, 0.2, 0.3, 0.4]"))
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "FLEXARM_TEST_GATE": str(gate), "FLEXARM_TEST_GATE_AT": str(at)}
    err = open(tmp_path / "stderr.txt", "w")
    # SIGINT's default disposition, as a terminal's process has it: a suite started in the
    # background by a non-interactive shell inherits SIGINT ignored, and so would the sweep.
    proc = subprocess.Popen([sys.executable, "-m", "flexarm_mj.apps.cli", "sweep", str(spec), "--out", str(out),
                             "--workers", str(workers), "--no-figures", "--quiet", *extra], env=env, stdout=subprocess.DEVNULL,
                            stderr=err, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while not (gate / "held").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    assert (gate / "held").exists(), (tmp_path / "stderr.txt").read_text()
    return proc, out, spec, env


@pytest.mark.parametrize("workers", [1, pytest.param(2, marks=pytest.mark.long)])
def test_sigint_is_one_line_and_the_store_resumes_with_nothing_lost(tmp_path, workers):
    """Ctrl-C (SIGINT to the process group) printed a 36-line traceback, and with Dask
    workers each worker's traceback too."""
    proc, out, spec, env = _held_sweep(tmp_path, at=3, workers=workers)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        code = proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("still running 60 s after SIGINT; stderr: " + (tmp_path / "stderr.txt").read_text()[-3000:])
    lines = [ln for ln in (tmp_path / "stderr.txt").read_text().splitlines() if ln.strip()]
    assert code == 130 and len(lines) == 1 and "interrupted" in lines[0] and "--resume" in lines[0], (code, lines)
    # serial: runs 1 and 2 finished; on two workers runs 1, 2 and 4 may be in flight or done
    assert read_owner(out)["finished_runs"] in ((2,) if workers == 1 else (0, 1, 2, 3))
    env.pop("FLEXARM_TEST_GATE")
    r = subprocess.run([sys.executable, "-m", "flexarm_mj.apps.cli", "sweep", str(spec), "--out", str(out),
                        "--workers", "1", "--resume", "--quiet", "--json"], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    con = sqlite3.connect(out / "results.sqlite")
    assert con.execute("SELECT COUNT(*), COUNT(DISTINCT key), MAX(seq) FROM runs").fetchone() == (4, 4, 4)


def test_the_workers_of_a_killed_parent_die_with_it(tmp_path):
    """SIGKILL of `flexarm report` left its forked figure workers blocked forever."""
    code = textwrap.dedent("""
        import time
        from flexarm_mj.processes import fork_pool
        pool = fork_pool(2)
        futs = [pool.submit(time.sleep, 600) for _ in range(2)]
        time.sleep(1.0)
        print(" ".join(str(p) for p in pool._processes), flush=True)
        time.sleep(600)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    children = [int(x) for x in proc.stdout.readline().split()]
    assert len(children) == 2
    proc.kill()
    proc.wait()
    deadline = time.time() + 10
    alive = children
    while alive and time.time() < deadline:
        alive = [c for c in children if _alive(c)]
        time.sleep(0.05)
    assert not alive


def test_a_forked_worker_leaves_sigint_to_its_parent():
    from flexarm_mj.processes import fork_pool

    with fork_pool(2) as pool:
        assert pool.submit(signal.getsignal, signal.SIGINT).result() == signal.SIG_IGN


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


_EXITING_PLUGIN = """
import os, sys
from flexarm_mj import BaseController, register_controller


class Exiting(BaseController):
    def __init__(self, ctx):
        super().__init__(ctx.control_dt)
        self.move = ctx.design.line.duration

    def __call__(self, t, s):
        if self.move > 0.55 and t > 0.01:
            os._exit(3) if self.move < 0.65 else sys.exit(4)
        return [0.0, 0.0]


register_controller("exiting", Exiting)
"""


@pytest.mark.parametrize("workers", [1, pytest.param(2, marks=pytest.mark.long)])
def test_a_run_that_ends_its_process_is_recorded_as_an_error(tmp_path, monkeypatch, workers):
    """A controller calling os._exit killed a serial study with no message."""
    (tmp_path / "exiting_plugin.py").write_text(_EXITING_PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    spec = StudySpec.from_dict({"name": "exits", "plants": ["model8"], "controllers": ["exiting"],
                                "plugins": ["exiting_plugin"],
                                "dimensions": {"duration": {"grid": [0.5, 0.6, 0.7]}}})
    rows = sweep(spec, tmp_path / "out", workers=workers, progress=False, figures=False)
    by = {r["duration"]: r for r in rows}
    assert by[0.5]["status"] != "error"
    assert by[0.6]["status"] == "error" and "os._exit(3)" in by[0.6]["exception"]
    assert by[0.7]["status"] == "error" and "sys.exit(4)" in by[0.7]["exception"]


# ------------------------------------------------------------------- outcomes
class _Returns:
    def __init__(self, value):
        self.control_dt, self.value = 1e-3, value

    def reset(self):
        """No state to reset: it returns the same value at every tick."""

    def metadata(self):
        return {}

    def __call__(self, t, s):
        return self.value


@pytest.mark.parametrize("value", [None, [1.0, 2.0, 3.0], "ab", np.zeros((2, 1))])
def test_a_controller_returning_no_torque_is_an_error_not_a_divergence(value):
    from flexarm_mj.errors import ProtocolError
    from flexarm_mj.model.params import seed_params
    from flexarm_mj.plants.analytic import AnalyticPlant
    from flexarm_mj.simulation.loop import run_loop

    plant = AnalyticPlant(seed_params(), control_dt=1e-3)
    with pytest.raises(ProtocolError, match=r"controller _Returns returned .* at t = 0.0000 s, not a torque"):
        run_loop(plant, _Returns(value), 0.01)


def test_a_plant_whose_sensors_turn_nan_has_diverged(tmp_path):
    from flexarm_mj.model.params import seed_params
    from flexarm_mj.model.trajectory import ReferenceMotion
    from flexarm_mj.plants.analytic import AnalyticPlant
    from flexarm_mj.simulation.loop import run_loop

    class NaNPlant(AnalyticPlant):
        def sensors(self):
            s = super().sensors()
            return s * np.nan if self.time > 0.005 else s

    ref = ReferenceMotion(seed_params())
    plant = NaNPlant(seed_params(), control_dt=1e-3)
    start = ref.sample([0.0])["theta"][0]
    for reference in (ref, None):
        plant.reset(np.r_[start, 0.0, 0.0])
        res = run_loop(plant, _Returns(np.zeros(2)), 0.02, reference=reference)
        assert not res.stable and "not finite" in res.reason and 0.005 < res.diverged_at < 0.008
        assert np.isfinite(res.metrics()["rms_tip_error_m"])


# -------------------------------------------------------------------- network
@pytest.mark.long
def test_a_local_cluster_listens_on_loopback_only():
    """A study's local cluster served its dashboard on 0.0.0.0."""
    import psutil

    from flexarm_mj.processes import dask_client

    client, cluster = dask_client(None, 2)
    try:
        me = psutil.Process()
        listening = [c.laddr for p in [me, *me.children(recursive=True)]
                     for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
    finally:
        client.close()
        cluster.close()
    assert listening and all(a.ip in ("127.0.0.1", "::1") for a in listening), listening


# ------------------------------------------------------------------------ fuzz
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_SPEC_KEYS = ["name", "plants", "controllers", "dimensions", "samples", "seed", "design", "plugins", "feedforwards",
              "feedforward_modes", "feedforward_basis", "kind", "grid", "dist", "low", "high", "mean", "std",
              "payload_mass", "duration", "EI1_pct", "damping_model", "segments", "weight", "outputs", "gamma"]
_WORDS = ["model8", "mujoco", "scheduled", "ff", "lti-65", "normal", "uniform", "robust", "seed", "tip", "rigid",
          "flexible", "modal", "static-correction", "x", ""]
_scalars = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True), st.booleans(), st.sampled_from(_WORDS),
                     st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=8))
_values = st.recursive(_scalars, lambda kids: st.one_of(st.lists(kids, max_size=4),
                                                        st.dictionaries(st.sampled_from(_SPEC_KEYS), kids, max_size=4)),
                       max_leaves=12)


def _toml_key(k: str) -> str:
    return json.dumps(k)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == float("inf") else "-inf" if v == -float("inf") else repr(v))
    if isinstance(v, (int, str)):
        return json.dumps(v) if isinstance(v, str) else str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


def _toml(doc: dict) -> str:
    return "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in doc.items())


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=st.dictionaries(st.sampled_from(_SPEC_KEYS), _values, max_size=8),
       junk=st.one_of(st.none(), st.binary(max_size=40)))
def test_fuzzed_specs_load_or_are_refused_in_one_line(tmp_path, doc, junk):
    """Whatever the spec file holds, the loader returns a StudySpec or raises one
    ParameterError line, and `flexarm sweep` refuses it with exit 2 and one line before
    any folder exists."""
    from flexarm_mj.errors import ParameterError
    from flexarm_mj.studies import load_spec

    path = tmp_path / "fuzz.toml"
    path.write_bytes(_toml(doc).encode() + (junk or b""))
    try:
        load_spec(path)
    except ParameterError as exc:
        assert str(exc) and "\n" not in str(exc).strip()
        out = tmp_path / "fuzz_out"
        one_line(flexarm("sweep", path, "--out", out, "--workers", "1", "--quiet"), "")
        assert not out.exists()


class _Reached(Exception):
    """The command got past its validation to its work."""


_WORK = ("flexarm_mj.analysis.paper_audit.coupled_modes", "flexarm_mj.model.linearize.frozen_plant",
         "flexarm_mj.controllers.builtin.arm_design", "flexarm_mj.simulation.runs.simulate",
         "flexarm_mj.apps.reproduce.reproduce", "flexarm_mj.studies.runner.sweep",
         "flexarm_mj.studies.claims.claims_sweep", "flexarm_mj.analysis.certify.certify_design",
         "flexarm_mj.studies.results.regenerate", "flexarm_mj.apps.reproduce.regenerate",
         "flexarm_mj.studies.claims.regenerate", "flexarm_mj.bench.run")


def _options():
    from flexarm_mj.apps.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "cmd")
    return {name: [(o, a.nargs == 0) for a in p._actions for o in a.option_strings if o not in ("-h", "--help")]
            for name, p in sub.choices.items()}


_JUNK = st.one_of(st.sampled_from(["-1", "0", "1e9", "nan", "inf", "-inf", "1x2", "", "3", "0.5", "model8", "mujoco",
                                   "scheduled", "lti-65", "a=b", "payload_mass=-1", "link1.EI=0", "n_modes=9",
                                   "10x10", "99999", ",", "eq24", "out.mp4", "x.gif"]),
                  st.integers(-10**9, 10**9).map(str), st.floats().map(str),
                  st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=10))


@st.composite
def _argv(draw):
    opts = _options()
    cmd = draw(st.sampled_from(sorted(opts)))
    argv = [cmd]
    if cmd in ("sweep", "claims", "report", "bench"):
        argv.append(draw(_JUNK))
    for opt, flag in draw(st.lists(st.sampled_from(opts[cmd]), max_size=4)) if opts[cmd] else []:
        argv += [opt] if flag else [opt, draw(_JUNK)]
    return argv


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=_argv())
@example(argv=["bench", "mujoco"])  # a valid benchmark ran for real: its stub named a function no longer called
def test_fuzzed_command_lines_are_refused_in_one_line_or_reach_their_work(tmp_path, argv):
    """Every generated command line either passes its validation (its work is stubbed
    here) or exits with status 2 and one line on stderr, with no traceback and no folder."""
    import contextlib
    import importlib
    from unittest import mock

    for target in _WORK:  # imported before any patch: a module imported under one would keep the stub
        importlib.import_module(target.rsplit(".", 1)[0])
    before = set(tmp_path.iterdir())
    with contextlib.ExitStack() as stack:
        for target in _WORK:
            stack.enter_context(mock.patch(target, side_effect=_Reached))
        try:
            r = flexarm(*argv, cwd=tmp_path)
        except _Reached:
            return
    assert r.returncode == 2, (argv, r.returncode, r.stderr[-2000:])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("flexarm: error: "), (argv, r.stderr[-2000:])
    assert set(tmp_path.iterdir()) == before, argv
