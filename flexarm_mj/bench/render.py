"""Benchmark: offscreen rendering speed at 640x480."""

import tempfile
import time
from pathlib import Path

import flexarm_mj  # noqa: E402,F401
from flexarm_mj.bench._common import report
from flexarm_mj.output.render import render_frames, write_video
from flexarm_mj.simulation.runs import RunSpec, simulate


def _raw_seconds(result, times, size) -> float:
    """Wall time, s, of MuJoCo's own Renderer (update_scene + render) on the same scene, the
    same Renderer that render_frames reuses (its 0.2 s OpenGL context is made once per
    process and size), at the poses of ``result``'s frames at ``times`` (s): what
    render_frames draws there, without its overlays and caption."""
    import os
    import threading

    import mujoco

    from flexarm_mj.model.params import seed_params
    from flexarm_mj.output.render import _cached_scene, frame_samples

    sc = _cached_scene(seed_params(), 10, *size, os.getpid(), threading.get_ident())
    poses = [sc.qpos(result.q[i]) for i in frame_samples(result.t, times=times)]
    t0 = time.perf_counter()
    for q in poses:
        sc.data.qpos[:] = q
        mujoco.mj_forward(sc.model, sc.data)
        sc.renderer.update_scene(sc.data, camera="overview")
        sc.renderer.render()
    return time.perf_counter() - t0


def project_and_raw(size=(640, 480), repeats: int = 5, chunk: int = 15):
    """(run, frames, render time s, raw fps): the project's frames of the feed-forward run on
    MuJoCo at 30 fps (render_frames), and MuJoCo's raw Renderer on the same scene at the
    same poses. The two alternate on chunks of ``chunk`` frames, ``repeats`` times, and
    each chunk counts at the best of its passes on each side: a whole pass of either varied
    by ±5 % on llvmpipe's threads over two cores, and the ratio of whole passes by more
    than the overlays cost; side by side on the same frames, moments apart, both are taken
    at their floor. Each project chunk is a whole render_frames call, so its once-per-video
    work (the trace's simplification, the caption's static parts) counts once per chunk."""
    from flexarm_mj.output.render import frame_times

    r = simulate(RunSpec(plant="mujoco", controller="ff", settle=1.0))
    frames = render_frames(r, fps=30, size=size)  # the video's frames (and warm caches)
    times = frame_times(r.t, 30)
    chunks = [times[i: i + chunk] for i in range(0, times.size, chunk)]
    own, raw = [float("inf")] * len(chunks), [float("inf")] * len(chunks)
    for _ in range(repeats):
        for k, c in enumerate(chunks):
            t0 = time.perf_counter()
            render_frames(r, times=c, size=size)
            own[k] = min(own[k], time.perf_counter() - t0)
            raw[k] = min(raw[k], _raw_seconds(r, c, size))
    return r, frames, sum(own), times.size / sum(raw)


def main():
    r, frames, t_r, raw = project_and_raw()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        write_video(Path(tmp) / "clip.mp4", frames, fps=30)
        t_w = time.perf_counter() - t0
    clip = r.t[-1]
    report("rendering (target: a 5 s clip at 30 fps in under a minute)", [
        ("frames rendered (640x480)", len(frames), ""),
        ("render time", t_r, "s"),
        ("frames per second", len(frames) / t_r, "fps"),
        ("H.264 encode time", t_w, "s"),
        (f"total for the {clip:.0f} s clip", t_r + t_w, "s"),
        ("raw mujoco.Renderer on the same scene at the same poses (update_scene + render)", raw, "fps"),
    ], [("total / 60 s target", (t_r + t_w) / 60.0), ("project's frames / raw renderer", len(frames) / t_r / raw)])


if __name__ == "__main__":
    main()
