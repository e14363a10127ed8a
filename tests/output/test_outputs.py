"""What users see: progress and --quiet, a legible video frame, study plots, provenance,
mediapy reading what the package writes, help with defaults."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from cli_runner import flexarm

from flexarm_mj import RunSpec, paper_spec, simulate
from flexarm_mj.output.render import LEGEND, TRACE_RGBA, caption_lines, render_frames


def cli(*args, timeout=300):
    return flexarm(*args, env={"FLEXARM_PROGRESS_DELAY": "0"})  # every stage shows its bar, however short


# ------------------------------------------------------------------------ progress
def test_long_stages_report_progress_and_quiet_is_silent():
    r = cli("design", "--grid", "20")
    assert r.returncode == 0, r.stderr
    assert "γ_min curve (Fig. 3)" in r.stderr and "distance curve (Fig. 4)" in r.stderr
    q = cli("design", "--grid", "20", "--quiet")
    assert q.returncode == 0 and q.stderr == ""


def test_render_reports_its_stages(tmp_path):
    r = cli("render", "--plant", "model8", "--controller", "ff", "--duration", "0.5", "--settle", "0", "--fps", "60",
            "--size", "64x48", "--out", str(tmp_path / "a.gif"))
    assert r.returncode == 0, r.stderr
    assert "rendering ff" in r.stderr
    q = cli("render", "--plant", "model8", "--controller", "ff", "--duration", "0.5", "--settle", "0", "--fps", "60",
            "--size", "64x48", "--out", str(tmp_path / "b.gif"), "--quiet")
    assert q.returncode == 0 and q.stderr == "" and q.stdout == ""


# ------------------------------------------------------------------------ the video
@pytest.fixture(scope="module")
def run():
    return simulate(RunSpec(plant="mujoco", controller="scheduled", settle=0.0))


def _luminance(img):
    return (0.2126 * img[..., 0] + 0.7152 * img[..., 1] + 0.0722 * img[..., 2]) / 255.0


def test_the_arm_contrasts_with_the_floor_more_than_anything_drawn_over_it(run):
    """Pixels that change when the arm is drawn (mask) are the arm; their luminance
    against the floor beneath them must differ by at least 0.35 (of 1), and the rigid
    ghost's by less than the arm's."""
    import mujoco

    from flexarm_mj.model.params import seed_params
    from flexarm_mj.output.render import _Scene

    sc = _Scene(seed_params(), 10, 320, 240)
    i = int(np.searchsorted(run.t, 3.0))
    line = (run.tip_ref[0], run.tip_ref[-1])
    trace = run.sensors[: i + 1 : 50, :2]
    full = sc.frame(run.q[i], trace, line, run.theta_ref[i]).astype(float)
    no_ghost = sc.frame(run.q[i], trace, line, None).astype(float)
    arm_geoms = [g for g in range(sc.model.ngeom) if sc.model.geom(g).name not in ("floor", "base")]
    saved = sc.model.geom_rgba[arm_geoms].copy()
    sc.model.geom_rgba[arm_geoms, 3] = 0.0
    no_arm = sc.frame(run.q[i], trace, line, None).astype(float)
    sc.model.geom_rgba[arm_geoms] = saved
    sc.renderer.close()
    mujoco.mj_forward(sc.model, sc.data)
    arm = np.abs(no_ghost - no_arm).sum(axis=2) > 30
    ghost = (np.abs(full - no_ghost).sum(axis=2) > 3) & ~arm
    assert arm.sum() > 200 and ghost.sum() > 50
    c_arm = float(np.mean(np.abs(_luminance(no_ghost)[arm] - _luminance(no_arm)[arm])))
    c_ghost = float(np.mean(np.abs(_luminance(full)[ghost] - _luminance(no_ghost)[ghost])))
    assert c_arm >= 0.35 and c_ghost < c_arm, (c_arm, c_ghost)


def test_a_frame_has_its_legend_and_a_caption_that_names_the_panel(run):
    f = render_frames(run, times=[3.0], size=(640, 480))[0]
    h = f.shape[0]
    legend = f[int(0.6 * h):, : int(0.45 * f.shape[1])].astype(int)
    red = np.array([int(255 * c) for c in TRACE_RGBA[:3]])
    assert (np.abs(legend - red).sum(axis=2) < 40).sum() > 20  # the tip-trace swatch
    assert [name for name, _ in LEGEND] == ["flexible arm", "reference line", "tip trace", "rigid arm at the reference"]
    text = " ".join(t for t, _ in caption_lines(run, 100))
    assert "mujoco" in text and "design robust" in text and "scheduled" in text and "rigid feed-forward" in text
    assert "DIVERGED" not in text


@pytest.mark.parametrize("px", [8, 18, 41])
def test_caption_text_from_cached_glyphs_is_pils_pixel_for_pixel(px):
    """The caption's changing lines are composed from glyphs PIL rasterised once (PIL
    rasterises a whole string per call: 0.4 of the 0.6 ms a frame's caption took); the
    pixels must be what ImageDraw.text draws: pen advances, glyphs laid over one another
    where they overlap (at 8 px), the colour's blend, and text running off the edge."""
    from PIL import Image, ImageDraw

    from flexarm_mj.output.render import _font, _glyphs

    base = np.full((3 * px, 420, 3), 255, np.uint8)
    base[:, ::7] = (90, 120, 200)  # a background that is not plain white
    for text, rgb, xy in (("t =  1.23 s   tip error =   12.3 mm", (20, 20, 20), (6, px // 2)),
                          ("DIVERGED at 0.554 s: AV To Wa fi ü", (200, 20, 20), (3, 1)),
                          ("off the edge →→→ " * 4, (0, 90, 0), (-5, px)), ("", (0, 0, 0), (0, 0))):
        img = Image.fromarray(base.copy())
        ImageDraw.Draw(img).text(xy, text, fill=rgb, font=_font(px))
        got = base.copy()
        _glyphs(px).draw(got, xy, text, rgb)
        assert np.array_equal(got, np.asarray(img)), (px, text)


def test_a_diverged_panel_is_labelled():
    d = simulate(RunSpec(plant="mujoco", controller="lti-65", design=paper_spec(), settle=0.0))
    assert not d.stable
    lines = caption_lines(d, d.t.size - 1)
    assert lines[1][0].startswith(f"DIVERGED at {d.diverged_at:.2f} s") and lines[1][1][0] > 150
    f = render_frames(d, times=[3.0], size=(320, 240))[0]  # after the end: the last frame, labelled
    top = f[:30].astype(int)
    assert ((top[..., 0] > 150) & (top[..., 1] < 80) & (top[..., 2] < 80)).sum() > 10  # red text


@pytest.mark.long
def test_mediapy_reads_what_the_package_writes(tmp_path, run):
    from flexarm_mj.output.render import write_video

    frames = render_frames(run, times=np.arange(8) * 0.1, size=(96, 64))
    path = write_video(tmp_path / "clip.mp4", frames, fps=10)
    code = textwrap.dedent(f"""
        import flexarm_mj, mediapy  # the package first, as a user's script does
        v = mediapy.read_video({str(path)!r})
        print(v.shape, v.metadata.fps)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["(8,", "64,", "96,", "3)", "10.0"]


# --------------------------------------------------------------------- saved data
def test_json_outputs_carry_version_parameters_and_command():
    r = cli("modes", "--json", "--param", "payload_mass=0.2")
    d = json.loads(r.stdout)
    assert d["params"]["payload_mass"] == 0.2 and d["version"]
    assert d["provenance"]["command"].startswith("flexarm modes --json --param payload_mass=0.2")
    p = json.loads(cli("plant", "--json").stdout)
    assert all(z[1] == 0.0 for z in p["zeros"] if abs(z[1]) < 1e-3)  # real zeros print real
    assert p["zero_tolerance"] == 1e-6


def test_the_arithmetic_recorded_is_the_machines_whatever_the_process_imported():
    """provenance's ``arithmetic`` decides whether recorded numbers must agree bit for bit
    (tests/simulation/test_loop_controller.py). Its first version listed the BLAS builds loaded so far:
    a reproduce process, which had imported slycot (and its own OpenBLAS), listed three, a
    test process two. Its second listed the kernels of every build loaded: after a test had
    imported cvxpy, SCS's OpenBLAS 0.3.15 added a kernel name of its own ("Zen" beside the
    others' "Haswell" on an AMD EPYC), so the test failed or passed by test order."""
    import control  # noqa: F401 - and with it slycot's own OpenBLAS
    import cvxpy  # noqa: F401 - and with it the solvers' own BLAS builds

    from flexarm_mj.storage.provenance import arithmetic, provenance

    code = "import json; from flexarm_mj.storage.provenance import arithmetic; print(json.dumps(arithmetic()))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    here = arithmetic()
    assert json.loads(r.stdout) == here == provenance()["arithmetic"]
    assert here["blas"] and here["cpu"] and here["numba"]


def test_study_plots_group_by_the_other_dimension_and_label_units(tmp_path):
    from flexarm_mj.studies import StudySpec, sweep

    spec = StudySpec.from_dict({"name": "plots", "plants": ["model8"], "controllers": ["ff"],
                                "dimensions": {"payload_mass": {"grid": [0.0, 0.1]}, "duration": {"grid": [0.5, 4.0]}}})
    sweep(spec, tmp_path, workers=1, progress=False)
    assert (tmp_path / "error_vs_payload_mass_model8.png").stat().st_size > 0
    from flexarm_mj.studies.results import _label

    assert _label("payload_mass") == "payload mass at link 2's tip, kg (payload_mass)"
    prov = json.loads((tmp_path / "provenance.json").read_text())
    assert prov["flexarm_mj"] and prov["study"] == "plots"


def test_a_sweep_without_figures_writes_the_tables_and_report_draws_the_figures_later(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "nofig"\nplants = ["model8"]\ncontrollers = ["ff"]\n'
                    '[dimensions.payload_mass]\ngrid = [0.0, 0.1]\n[dimensions.duration]\ngrid = [0.5]\n')
    out = tmp_path / "out"
    r = cli("sweep", str(spec), "--out", str(out), "--workers", "1", "--no-figures", "--quiet")
    assert r.returncode == 0, r.stderr
    assert (out / "summary.csv").exists() and (out / "runs.csv").exists() and not list(out.glob("*.png"))
    assert "plots" not in r.stdout and f"flexarm report {out}" in r.stdout  # what it wrote, and how to draw them
    r = cli("report", str(out))
    assert r.returncode == 0, r.stderr
    assert (out / "error_vs_payload_mass_model8.png").stat().st_size > 0


def test_a_flexible_feedforward_panel_says_so_and_shows_the_pre_actuation():
    r = simulate(RunSpec(plant="model8", controller="ff", feedforward="flexible", settle=0.0))
    assert r.t[0] < 0
    assert "flexible feed-forward" in " ".join(t for t, _ in caption_lines(r, 0))
    frames = render_frames(r, fps=2, size=(64, 48))
    assert len(frames) == int((r.t[-1] - r.t[0]) * 2 + 1e-9) + 1  # from the start of the pre-actuation
