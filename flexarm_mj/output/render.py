"""Offscreen video of tip trajectories, drawn by MuJoCo's Renderer on the hinge-chain model.

The reference line, the achieved tip trace and (optionally) the undeformed rigid arm at
the reference configuration are scene geoms added to the MuJoCo scene, not painted on the
image; only the caption (time, tip error) is drawn on the finished frame.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from flexarm_mj.errors import ParameterError, RenderError
from flexarm_mj.model.params import ArmParams, seed_params
from flexarm_mj.simulation.loop import LoopResult

__all__ = ["RenderError", "make_renderer", "render_frames", "render_result", "write_video"]


def make_renderer(model, width: int, height: int):
    """mujoco.Renderer, or a RenderError naming the backend tried and how to choose one."""
    import mujoco

    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:
        backend = os.environ.get("MUJOCO_GL", "(unset)")
        raise RenderError(
            f"could not create an offscreen OpenGL context with MUJOCO_GL={backend} ({exc}). "
            "Tried: " + backend + ". Choose a backend before starting Python: MUJOCO_GL=egl (GPU-less EGL, "
            "the default here), MUJOCO_GL=osmesa (software, needs libosmesa), or MUJOCO_GL=glfw (needs a display)."
        ) from exc


def _add_segment(scene, a, b, width, rgba):
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                        np.asarray(rgba, dtype=np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.asarray(a, float), np.asarray(b, float))
    scene.ngeom += 1


def _caption(frame: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    img = Image.fromarray(frame)
    d = ImageDraw.Draw(img)
    d.rectangle([0, 0, img.width, 22], fill=(255, 255, 255))
    d.text((8, 5), text, fill=(20, 20, 20))
    return np.asarray(img)


class _Scene:
    def __init__(self, params: ArmParams, segments: int, width: int, height: int):
        import mujoco

        from flexarm_mj.plants.mjcf import build_scene_model
        from flexarm_mj.plants.mujoco import MujocoPlant

        self.model = build_scene_model(params, segments)
        self.data = mujoco.MjData(self.model)
        self.plant = MujocoPlant(params, segments, model=self.model, control_dt=self.model.opt.timestep)
        self.renderer = make_renderer(self.model, width, height)
        self.l1, self.l2 = params.link1.length, params.link2.length

    def qpos(self, q):
        q = np.asarray(q, dtype=float)
        return q if q.size == self.model.nq else self.plant.qpos_from_modes(q)

    def frame(self, q, trace, line, ghost_theta=None) -> np.ndarray:
        import mujoco

        self.data.qpos[:] = self.qpos(q)
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera="overview")
        sc = self.renderer.scene
        z = 0.03
        _add_segment(sc, [*line[0], z], [*line[1], z], 0.006, [0.1, 0.6, 0.1, 0.9])
        for a, b in zip(trace[:-1], trace[1:]):
            _add_segment(sc, [*a, z + 0.005], [*b, z + 0.005], 0.008, [0.85, 0.1, 0.1, 1.0])
        if ghost_theta is not None:
            t1, t2 = ghost_theta
            e = np.array([self.l1 * np.cos(t1), self.l1 * np.sin(t1)])
            tip = e + self.l2 * np.array([np.cos(t1 + t2), np.sin(t1 + t2)])
            _add_segment(sc, [0, 0, -0.01], [*e, -0.01], 0.01, [0.2, 0.2, 0.9, 0.25])
            _add_segment(sc, [*e, -0.01], [*tip, -0.01], 0.01, [0.2, 0.2, 0.9, 0.25])
        return self.renderer.render().copy()


def render_frames(result: LoopResult, params: ArmParams | None = None, segments: int = 10,
                  fps: int = 30, size=(640, 480), ghost: bool = True, times=None, caption: str = "") -> list:
    """Frames (H, W, 3) uint8 of a recorded run at ``fps`` (or at the given times, s).

    The run may come from any plant: assumed-modes coordinates are shown through the MuJoCo
    model's kinematics (hinge angles on the modal deflection); MuJoCo runs use their qpos.
    """
    if result.q is None:
        raise ParameterError("the run has no recorded configuration (LoopResult.q is None)")
    params = params or seed_params()
    w, h = size
    sc = _Scene(params, segments, w, h)
    t = result.t
    times = np.arange(0.0, t[-1] + 1e-9, 1.0 / fps) if times is None else np.asarray(times, float)
    idx = np.clip(np.searchsorted(t, times - 1e-9), 0, t.size - 1)
    line = (result.tip_ref[0], result.tip_ref[-1]) if result.tip_ref.size else ((0, 0), (0, 0))
    tip = result.sensors[:, :2]
    err = result.tip_error
    stride = max(1, t.size // 400)
    frames = []
    for i in idx:
        trace = tip[: i + 1 : stride] if i >= stride else tip[: i + 1]
        if trace.shape[0] < 2:
            trace = np.vstack([tip[0], tip[i]])
        f = sc.frame(result.q[i], trace, line, result.theta_ref[i] if ghost else None)
        label = f"{caption + '  ' if caption else ''}t = {t[i]:5.2f} s   tip error = {1000 * err[i]:6.1f} mm"
        frames.append(_caption(f, label))
    sc.renderer.close()
    return frames


def write_video(path, frames, fps: int = 30) -> Path:
    """MP4 (H.264) or, when the name ends in .gif, GIF; ffmpeg from imageio-ffmpeg."""
    import imageio_ffmpeg
    import mediapy

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    if path.suffix.lower() == ".gif":
        mediapy.write_video(path, frames, fps=fps, codec="gif")
    else:
        mediapy.write_video(path, frames, fps=fps, codec="h264")
    return path


def render_result(result: LoopResult, path, params: ArmParams | None = None, segments: int = 10,
                  fps: int = 30, size=(640, 480), other: LoopResult | None = None,
                  labels=("", ""), ghost: bool = True, log=None) -> Path:
    """Render a run (or two side by side, frames aligned in time) to a video file."""
    import time

    t0 = time.perf_counter()
    frames = render_frames(result, params, segments, fps, size, ghost, caption=labels[0])
    if other is not None:
        times = np.arange(0.0, result.t[-1] + 1e-9, 1.0 / fps)
        frames2 = render_frames(other, params, segments, fps, size, ghost, times=times, caption=labels[1])
        frames = [np.concatenate([a, b], axis=1) for a, b in zip(frames, frames2)]
    out = write_video(path, frames, fps)
    if log:
        log(f"video: {out} ({len(frames)} frames, {size[0]}x{size[1]}, {time.perf_counter() - t0:.1f} s)")
    return out
