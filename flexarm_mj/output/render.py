"""Offscreen video of tip trajectories, drawn by MuJoCo's Renderer on the hinge-chain model.

The reference line, the achieved tip trace and (optionally) the undeformed rigid arm at
the reference configuration are scene geoms added to the MuJoCo scene, not painted on the
image; only the caption (time, tip error) is drawn on the finished frame.
"""

from __future__ import annotations

import functools
import math
import os
import sys
import threading
from pathlib import Path

import numpy as np

from flexarm_mj.errors import ParameterError, RenderError
from flexarm_mj.model.params import ArmParams, seed_params
from flexarm_mj.progress import progress
from flexarm_mj.simulation.loop import LoopResult

__all__ = ["RenderError", "make_renderer", "render_frames", "render_result", "write_video", "panel_label",
           "caption_lines", "LEGEND"]


def _backend_mujoco_loaded() -> str | None:
    """The MUJOCO_GL value mujoco read when its GL module was first imported (lower-case; ''
    when it was unset, which on Linux means glfw), or None when that is not known."""
    module = sys.modules.get("mujoco.rendering.classic.gl_context")
    chosen = getattr(module, "_MUJOCO_GL", None)
    return chosen if isinstance(chosen, str) else None


def make_renderer(model, width: int, height: int):
    """mujoco.Renderer, or a RenderError naming the backend MuJoCo loaded and how to choose one."""
    import mujoco

    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:
        backend = os.environ.get("MUJOCO_GL", "(unset)")
        loaded = _backend_mujoco_loaded()
        choose = ("MUJOCO_GL=egl (GPU-less EGL, the default here), MUJOCO_GL=osmesa (software, needs "
                  "libosmesa), or MUJOCO_GL=glfw (needs a display)")
        if loaded is not None and loaded != backend.lower().strip():
            raise RenderError(
                f"could not create an offscreen OpenGL context ({exc}): mujoco was imported before flexarm_mj "
                f"set MUJOCO_GL={backend}, and had already loaded the {loaded or 'glfw (its default)'} backend. "
                f"Import flexarm_mj before mujoco, or choose a backend before starting Python: {choose}."
            ) from exc
        raise RenderError(
            f"could not create an offscreen OpenGL context with MUJOCO_GL={backend} ({exc}). "
            f"Choose a backend before starting Python: {choose}."
        ) from exc


_ZERO3, _EYE9 = np.zeros(3), np.eye(3).ravel()  # mjv_initGeom's size, position, orientation


def _add_polyline(scene, points: np.ndarray, width, rgba, line: bool = False) -> None:
    """Segments between consecutive rows of ``points`` (k, 3), m: capsules (width: radius,
    m), or with ``line`` GL lines (width in px, unlit so that they keep their colour): the
    tip trace's segments cost the renderer almost nothing as lines, where as capsules they
    cut its frame rate by two thirds. One conversion of the colour and points for all."""
    import mujoco

    kind = mujoco.mjtGeom.mjGEOM_LINE if line else mujoco.mjtGeom.mjGEOM_CAPSULE
    color = np.asarray(rgba, dtype=np.float32)
    pts = np.ascontiguousarray(points, dtype=float)
    init, connect, geoms = mujoco.mjv_initGeom, mujoco.mjv_connector, scene.geoms
    for i in range(min(pts.shape[0] - 1, scene.maxgeom - scene.ngeom)):
        g = geoms[scene.ngeom]
        init(g, kind, _ZERO3, _ZERO3, _EYE9, color)
        connect(g, kind, width, pts[i], pts[i + 1])
        if line:
            g.emission = 1.0
        scene.ngeom += 1


def simplified_polyline(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices (k,), ascending, of the vertices the Ramer–Douglas–Peucker algorithm keeps of
    the polyline ``points`` (n, 2): every point lies within ``tolerance`` (the points' unit)
    of the segment between the kept vertices around it; the first and last are always kept."""
    pts = np.asarray(points, dtype=float)
    n = pts.shape[0]
    if n < 3:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        chord, rel = pts[b] - pts[a], pts[a + 1 : b] - pts[a]
        # distance to the segment, not to its line: a trace that runs back along itself
        # (the tip settling about the line's end) keeps its turning points
        along = np.clip(rel @ chord / max(float(chord @ chord), 1e-300), 0.0, 1.0)
        dist = np.hypot(*(rel - along[:, None] * chord).T)
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            m = a + 1 + k
            keep[m] = True
            stack += [(a, m), (m, b)]
    return np.flatnonzero(keep)


_TRACE_Z = 0.035  # m: the tip trace's height above the floor (the reference line 5 mm below it)

#: Scene colours of the overlays (RGBA): the reference line, the achieved tip trace, and the
#: undeformed rigid arm at the reference configuration ("ghost", faint on purpose: a pale
#: opaque line; all three opaque, since any transparent geom costs the renderer a sorted
#: second pass, 2 ms a frame on llvmpipe).
REFERENCE_RGBA = (0.10, 0.62, 0.18, 1.0)
TRACE_RGBA = (0.90, 0.12, 0.10, 1.0)
GHOST_RGBA = (0.62, 0.66, 0.86, 1.0)
_DIVERGED_RGB = (200, 20, 20)


@functools.lru_cache(maxsize=8)
def _font(px: int):
    """PIL's default font at px pixels, loaded once per size (not once per frame)."""
    from PIL import ImageFont

    return ImageFont.load_default(size=max(8, int(px)))


class _Glyphs:
    """One font's glyphs, rasterised by PIL once each, from which a line of text is
    composed on a frame with numpy. ``ImageDraw.text`` rasterises the whole string on
    every call (0.2–0.4 ms a caption line at 640 × 480, most of a frame's own drawing); the
    pen advances (PIL's, kerning included: the length of each character pair less that of
    its second), the glyphs' pixels and PIL's blend of a colour through them are the same,
    so the pixels are PIL's (tested)."""

    def __init__(self, font):
        self.font = font
        self._glyph: dict[str, tuple] = {}
        self._advance: dict[tuple[str, str], float] = {}

    def _raster(self, c: str) -> tuple:
        from PIL import Image, ImageDraw

        x0, y0, x1, y1 = self.font.getbbox(c)
        if x1 <= x0 or y1 <= y0:
            return 0, 0, None  # blank (a space)
        img = Image.new("L", (x1 - x0, y1 - y0))
        ImageDraw.Draw(img).text((-x0, -y0), c, fill=255, font=self.font)
        return x0, y0, np.asarray(img, dtype=np.uint16)

    def draw(self, image: np.ndarray, xy: tuple[int, int], text: str, rgb) -> None:
        """Draw ``text`` on ``image`` (H, W, 3) uint8 in place, its origin at ``xy`` (px)
        as for ``ImageDraw.text``, in colour ``rgb``."""
        h, w = image.shape[:2]
        mask = np.zeros((h, w), dtype=np.uint16)
        pen, prev, right = 0.0, "", -1  # right: the first column no glyph has reached yet
        for c in text:
            if prev:
                adv = self._advance.get((prev, c))
                if adv is None:
                    adv = self._advance[(prev, c)] = self.font.getlength(prev + c) - self.font.getlength(c)
                pen += adv
            prev = c
            g = self._glyph.get(c)
            if g is None:
                g = self._glyph[c] = self._raster(c)
            gx, gy, a = g
            if a is None:
                continue
            x, y = xy[0] + int(pen) + gx, xy[1] + gy
            if x < 0 or y < 0 or x + a.shape[1] > w or y + a.shape[0] > h:
                x0, y0 = max(x, 0), max(y, 0)
                a = a[y0 - y: max(min(y + a.shape[0], h) - y, 0), x0 - x: max(min(x + a.shape[1], w) - x, 0)]
                x, y = x0, y0
                if a.size == 0:
                    continue
            sub = mask[y: y + a.shape[0], x: x + a.shape[1]]
            if x >= right:
                sub[...] = a
            else:  # where glyphs overlap, PIL lays one over the other
                t = sub * (255 - a) + 128
                sub[...] = a + (((t >> 8) + t) >> 8)
            right = max(right, x + a.shape[1])
        rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
        if rows.size == 0:
            return
        box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        m = mask[box][..., None]
        bg = image[box].astype(np.uint16)
        # PIL's paste through an "L" mask: DIV255(bg (255 - m) + colour m), rounded as PIL does
        t = bg * (255 - m) + np.asarray(rgb, dtype=np.uint16) * m + 128
        image[box] = ((t >> 8) + t) >> 8


@functools.lru_cache(maxsize=8)
def _glyphs(px: int) -> _Glyphs:
    return _Glyphs(_font(px))


def _caption_layout(height: int) -> tuple[int, int]:
    """(text height px ≈ 1/26 of the frame height, at least 8; padding px)."""
    px = max(8, height // 26)
    return px, max(2, px // 3)


@functools.lru_cache(maxsize=8)
def _static_overlay(width: int, height: int, first: tuple, n_lines: int):
    """The parts of a caption that do not change from frame to frame, drawn once: the
    caption bar (white, ``n_lines`` lines tall) with its first line ``first`` = (text, rgb),
    and the legend box. Returns ((bar rows, bar pixels), (legend slice, legend pixels))."""
    from PIL import Image, ImageDraw

    px, pad = _caption_layout(height)
    img = Image.new("RGB", (width, height), (255, 255, 255))
    d = ImageDraw.Draw(img)
    d.text((pad * 2, pad), first[0], fill=first[1], font=_font(px))
    box = _legend(d, width, height, px)
    a = np.asarray(img)
    bar = min(height, pad + n_lines * (px + pad) + 1)
    (x0, y0, x1, y1) = box
    legend = (slice(y0, y1 + 1), slice(x0, x1 + 1))
    return (bar, a[:bar].copy()), (legend, a[legend].copy())


def _caption(frame: np.ndarray, lines: list[tuple[str, tuple]]) -> np.ndarray:
    """A caption bar on top (text height ≈ 1/26 of the frame height, at least 8 px), one
    (text, rgb) per line, and a legend of the overlays at the bottom left. The bar with its
    first line and the legend are drawn once per video (:func:`_static_overlay`); each frame
    copies them and draws only its other lines, on the bar alone. Draws on ``frame`` itself
    (the renderer's new array) and returns it."""
    h, w = frame.shape[:2]
    px, pad = _caption_layout(h)
    (bar, bar_px), (legend, legend_px) = _static_overlay(w, h, tuple(lines[0]), len(lines))
    frame[legend] = legend_px
    frame[:bar] = bar_px
    glyphs = _glyphs(px)
    for k, (text, rgb) in enumerate(lines[1:], start=1):
        glyphs.draw(frame[:bar], (pad * 2, pad + k * (px + pad)), text, rgb)
    return frame


LEGEND = (("flexible arm", tuple(int(255 * c) for c in (0.08, 0.16, 0.42))),
          ("reference line", tuple(int(255 * c) for c in REFERENCE_RGBA[:3])),
          ("tip trace", tuple(int(255 * c) for c in TRACE_RGBA[:3])),
          ("rigid arm at the reference", tuple(int(255 * c) for c in GHOST_RGBA[:3])))


def _legend(d, width: int, height: int, px: int) -> tuple[int, int, int, int]:
    """Draw the legend box at the bottom left; returns its (x0, y0, x1, y1), px."""
    lp = max(8, int(px * 0.8))
    font = _font(lp)
    pad = max(2, lp // 3)
    # wide enough for its longest name (a fixed width let "rigid arm at the reference" overflow)
    w = 4 * pad + 2 * lp + int(max(font.getlength(name) for name, _ in LEGEND)) + 1
    h = len(LEGEND) * (lp + pad) + pad
    x0, y0 = pad, height - h - pad
    d.rectangle([x0, y0, x0 + w, y0 + h], fill=(255, 255, 255), outline=(120, 120, 120))
    for k, (name, rgb) in enumerate(LEGEND):
        y = y0 + pad + k * (lp + pad) + lp // 2
        d.line([x0 + pad, y, x0 + pad + 2 * lp, y], fill=rgb, width=max(2, lp // 4))
        d.text((x0 + 3 * pad + 2 * lp, y - lp // 2), name, fill=(20, 20, 20), font=font)
    return x0, y0, x0 + w, y0 + h


def panel_label(result: LoopResult, label: str = "") -> str:
    """What a panel shows: plant, design, controller and feed-forward, from the run's
    record (``label`` replaces the controller's name when given)."""
    run = result.meta.get("run") or {}
    design = run.get("design", {})
    w = design.get("weight")
    weight = {"seed": "paper (W_s)", "none": "no loop shape"}.get(w, w or "?")
    ctrl = label or run.get("controller", "?")
    ff = run.get("feedforward") or result.meta.get("feedforward") or "rigid"
    return f"{run.get('plant', result.meta.get('plant', '?'))} · design {weight} · {ctrl} · {ff} feed-forward"


def caption_lines(result: LoopResult, i: int, label: str = "") -> list[tuple[str, tuple]]:
    """The caption of frame index ``i``: the panel's label, then time and tip error, or the
    divergence (time and reason) in red once the run has stopped."""
    t = result.t
    err = result.tip_error
    lines = [(panel_label(result, label), (20, 20, 20))]
    ended = result.diverged_at is not None and i >= t.size - 1
    if ended:
        lines.append((f"DIVERGED at {result.diverged_at:.2f} s: {result.reason[:60]}", _DIVERGED_RGB))
    else:
        lines.append((f"t = {t[i]:5.2f} s   tip error = {1000 * err[i]:6.1f} mm", (20, 20, 20)))
    return lines


class _Scene:
    def __init__(self, params: ArmParams, segments: int, width: int, height: int):
        import mujoco

        from flexarm_mj.plants.mjcf import build_scene_model
        from flexarm_mj.plants.mujoco import MujocoPlant

        self.model = build_scene_model(params, segments)
        self.data = mujoco.MjData(self.model)
        self.plant = MujocoPlant(params, segments, model=self.model, control_dt=self.model.opt.timestep)
        self.renderer = make_renderer(self.model, width, height)
        self.trace_px = max(2.0, height / 120)  # the trace's line width, px
        self.l1, self.l2 = params.link1.length, params.link2.length
        cam = self.model.camera("overview")  # looks straight down on the arm's plane
        fovy = math.radians(float(self.model.cam_fovy[cam.id]))
        self.m_per_px = 2.0 * (float(cam.pos[2]) - _TRACE_Z) * math.tan(fovy / 2) / height  # at the trace's height
        # the reference as a GL line as wide as the 12 mm capsule it was (a capsule cost the
        # frame 0.3 ms, a line 0.07 ms)
        self.reference_px = max(1.0, 0.012 / self.m_per_px)

    def qpos(self, q):
        q = np.asarray(q, dtype=float)
        return q if q.size == self.model.nq else self.plant.qpos_from_modes(q)

    def frame(self, q, trace, line, ghost_theta=None) -> np.ndarray:
        import mujoco

        self.data.qpos[:] = self.qpos(q)
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera="overview")
        sc = self.renderer.scene
        z = _TRACE_Z - 0.005
        _add_polyline(sc, np.array([[*line[0], z], [*line[1], z]]), self.reference_px, REFERENCE_RGBA, line=True)
        pts = np.empty((trace.shape[0], 3))
        pts[:, :2], pts[:, 2] = trace, _TRACE_Z
        _add_polyline(sc, pts, self.trace_px, TRACE_RGBA, line=True)
        if ghost_theta is not None:
            t1, t2 = ghost_theta
            e = np.array([self.l1 * np.cos(t1), self.l1 * np.sin(t1)])
            tip = e + self.l2 * np.array([np.cos(t1 + t2), np.sin(t1 + t2)])
            _add_polyline(sc, np.array([[0.0, 0.0, -0.01], [*e, -0.01], [*tip, -0.01]]), self.trace_px,
                          GHOST_RGBA, line=True)
        return self.renderer.render()  # a new array each call (MuJoCo's Renderer): no copy needed


@functools.lru_cache(maxsize=4)
def _cached_scene(params: ArmParams, segments: int, width: int, height: int, pid: int, thread: int) -> _Scene:
    """One scene and Renderer per arm, size, process and thread, kept for the next video (a
    Renderer's OpenGL context costs 0.2 s to make; it belongs to the process and thread that
    made it, hence the pid and thread in the key)."""
    return _Scene(params, segments, width, height)


def frame_times(t: np.ndarray, fps: int = 30) -> np.ndarray:
    """Times (k,), s, of a video's frames at ``fps`` over a run's sample times ``t`` (n,)."""
    return np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)


def frame_samples(t: np.ndarray, fps: int = 30, times=None) -> np.ndarray:
    """Indices (k,) into a run's sample times ``t`` (n,), s, of the frames of a video at
    ``fps`` (:func:`frame_times`), or at the given ``times`` (s): each frame shows the first
    sample at or after its time (the last one after the run's end)."""
    times = frame_times(t, fps) if times is None else np.asarray(times, float)
    return np.clip(np.searchsorted(t, times - 1e-9), 0, t.size - 1)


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
    sc = _cached_scene(params, segments, w, h, os.getpid(), threading.get_ident())
    t = result.t
    idx = frame_samples(t, fps, times)
    line = (result.tip_ref[0], result.tip_ref[-1]) if result.tip_ref.size else ((0, 0), (0, 0))
    tip = result.sensors[:, :2]
    # the whole trace simplified once, to a quarter of a pixel: each frame draws the kept
    # vertices up to its sample and then that sample (within half a pixel of every sample)
    keep = simplified_polyline(tip, sc.m_per_px / 4)
    frames = []
    for i in progress(idx, f"rendering {caption or 'frames'}", unit="frame"):
        trace = tip[np.append(keep[: np.searchsorted(keep, i, side="right")], i)]
        f = sc.frame(result.q[i], trace, line, result.theta_ref[i] if ghost else None)
        frames.append(_caption(f, caption_lines(result, int(i), caption)))
    return frames


def write_video(path, frames, fps: int = 30) -> Path:
    """MP4 (H.264) or, when the name ends in .gif, GIF; ffmpeg from imageio-ffmpeg. Written
    atomically (:func:`~flexarm_mj.storage.atomic_path`): a killed render leaves the previous
    file, and a link at ``path`` is replaced, not written through."""
    import imageio_ffmpeg
    import mediapy

    from flexarm_mj.storage import atomic_path

    path = Path(path)
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    with atomic_path(path) as tmp:
        mediapy.write_video(tmp, frames, fps=fps, codec="gif" if path.suffix.lower() == ".gif" else "h264")
    return path


def render_result(result: LoopResult, path, params: ArmParams | None = None, segments: int = 10,
                  fps: int = 30, size=(640, 480), other: LoopResult | None = None,
                  labels=("", ""), ghost: bool = True, log=None) -> Path:
    """Render a run (or two side by side, frames aligned in time) to a video file."""
    import time

    t0 = time.perf_counter()
    frames = render_frames(result, params, segments, fps, size, ghost, caption=labels[0])
    if other is not None:
        frames2 = render_frames(other, params, segments, fps, size, ghost, times=frame_times(result.t, fps),
                                caption=labels[1])
        frames = [np.concatenate([a, b], axis=1) for a, b in zip(frames, frames2)]
    out = write_video(path, frames, fps)
    if log:
        log(f"video: {out} ({len(frames)} frames, {size[0]}x{size[1]}, {time.perf_counter() - t0:.1f} s)")
    return out
