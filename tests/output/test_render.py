"""Offscreen rendering (MUJOCO_GL=egl, set by the package unless the user chose one)."""

import os
import subprocess
import sys

import numpy as np
import pytest

import flexarm_mj  # noqa: F401  (selects the headless GL backend before mujoco is imported)
from flexarm_mj.design import DesignSpec
from flexarm_mj.output.render import render_frames, write_video
from flexarm_mj.simulation.runs import RunSpec, simulate


@pytest.fixture(scope="module")
def run():
    spec = DesignSpec()
    return simulate(RunSpec(plant="model8", controller="ff", settle=0.0, design=spec))


def test_frames_not_blank_trace_moves_and_deterministic(run):
    assert run.stable
    fr = render_frames(run, size=(320, 240), times=[0.0, 4.0, 4.0], ghost=False)
    assert fr[0].shape == (240, 320, 3) and fr[0].dtype == np.uint8
    assert fr[0].std() > 5  # not a blank image
    red = lambda f: (f[..., 0].astype(int) - f[..., 1] > 60) & (f[..., 0] > 120)  # noqa: E731
    assert red(fr[2]).sum() > red(fr[0]).sum()  # the red tip trace grows over the move
    assert np.array_equal(fr[1], fr[2])


def test_video_decodes_to_expected_frames(run, tmp_path):
    import imageio_ffmpeg
    import mediapy

    fr = render_frames(run, size=(160, 128), fps=5)
    path = write_video(tmp_path / "clip.mp4", fr, fps=5)
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    v = mediapy.read_video(path)
    assert v.shape == (len(fr), 128, 160, 3) and len(fr) == 21
    assert abs(v.metadata.fps - 5) < 1e-6
    gif = write_video(tmp_path / "clip.gif", fr[:3], fps=5)
    assert gif.stat().st_size > 0


def test_mujoco_imported_first_is_named_as_the_cause(tmp_path):
    """mujoco picks its GL backend when first imported; imported before the package (which
    sets MUJOCO_GL=egl), it loads its default, glfw, which has no display here. The error
    must say so, not claim that egl was tried."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    code = ("import mujoco\nfrom flexarm_mj.output.render import make_renderer\n"
            "make_renderer(mujoco.MjModel.from_xml_string('<mujoco/>'), 64, 48)\n")
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode != 0  # no display: glfw cannot open a context
    last = p.stderr.strip().splitlines()[-1]
    assert "RenderError" in last and "mujoco was imported before flexarm_mj" in last and "glfw" in last, last
    assert "Tried: egl" not in p.stderr


def _distance_to_polyline(points, vertices):
    """Distance (n,) of each point to the polyline through ``vertices`` (k, 2)."""
    a, b = vertices[:-1], vertices[1:]
    d = b - a
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0, 1)
    return np.hypot(*(rel - t[..., None] * d).transpose(2, 0, 1)).min(axis=1)


def test_the_simplified_trace_is_within_its_tolerance_of_every_sample():
    from flexarm_mj.output.render import simplified_polyline

    rng = np.random.default_rng(3)
    s = np.linspace(0, 1, 4001)
    pts = np.c_[s, 0.02 * np.sin(40 * s) * np.exp(-3 * s)] + 1e-4 * rng.standard_normal((s.size, 2))
    keep = simplified_polyline(pts, 1e-3)
    assert keep[0] == 0 and keep[-1] == s.size - 1 and np.all(np.diff(keep) > 0)
    assert 20 < keep.size < 400
    assert _distance_to_polyline(pts, pts[keep]).max() <= 1e-3
    for i in (0, 1, 777, 2500, 4000):  # what a frame draws: the kept vertices so far, then its sample
        prefix = pts[np.append(keep[: np.searchsorted(keep, i, side="right")], i)]
        assert _distance_to_polyline(pts[: i + 1], prefix).max() <= 2e-3
    assert simplified_polyline(np.c_[s, 2 * s], 1e-9).tolist() == [0, s.size - 1]  # a straight line: its ends


def test_the_simplified_trace_keeps_where_the_tip_turns_back():
    """Measured to the segment, not to its line: a tip that overshoots the line's end and
    comes back lies on the chord's line; distance to the line would drop the overshoot."""
    from flexarm_mj.output.render import simplified_polyline

    x = np.r_[np.linspace(0, 1.2, 121), np.linspace(1.2, 1.0, 21)[1:]]
    pts = np.c_[x, np.zeros_like(x)]
    keep = simplified_polyline(pts, 1e-3)
    assert 120 in keep and _distance_to_polyline(pts, pts[keep]).max() <= 1e-3


def test_two_runs_side_by_side_share_the_first_runs_frame_times(run, tmp_path):
    import imageio_ffmpeg
    import mediapy

    from flexarm_mj.output.render import frame_times, render_result

    longer = simulate(RunSpec(plant="model8", controller="ff", settle=1.0, design=DesignSpec()))
    path = render_result(longer, tmp_path / "pair.mp4", fps=5, size=(80, 64), other=run, labels=("a", "b"))
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    v = mediapy.read_video(path)
    assert v.shape == (frame_times(longer.t, 5).size, 64, 160, 3) and v.shape[0] == 26
    assert np.abs(v[-1, 16:, 80:].astype(int) - v[-2, 16:, 80:]).max() < 40  # the 4 s run held at its end
