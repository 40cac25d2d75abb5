"""Off-screen videos of MuJoCo runs (EGL or OSMesa; no display needed).

MuJoCo picks its OpenGL back end from ``MUJOCO_GL`` when it is first imported: set it (``egl`` with
Mesa or an NVIDIA driver, ``osmesa`` with Debian's libosmesa6) before importing mujoco or this module;
the ``sleeve video`` command does it for you. Frames are rendered while the run is simulated (every
output sample whose time has reached the next frame time), with shadows, reflections and
multisampling off: on a 2-core CPU with Mesa those dominate the cost of a frame.
"""
from __future__ import annotations

import math
import os
import time
from pathlib import Path

__all__ = ["render_run", "FRAME_DEFAULTS"]

#: Default video settings: frames per second, size [px], camera name in models/sleeve.xml.
FRAME_DEFAULTS = {"fps": 30, "width": 640, "height": 480, "camera": "front"}


def _fast_visuals(model) -> None:
    """Turn off the expensive visual effects (shadows, reflections, multisampling)."""
    model.vis.quality.shadowsize = 0
    model.vis.quality.offsamples = 0
    for i in range(model.nlight):
        model.light_castshadow[i] = 0
    model.mat_reflectance[:] = 0.0


def render_run(params, duration: float, path, *, fps: int = 30, width: int = 640, height: int = 480,
               camera: str = "front", start="auto", n_segments: int = 80, progress: bool = False, **run_kw):
    """Simulate a MuJoCo run and write it as a video.

    Parameters
    ----------
    params : reduced.parameters.SystemParameters
    duration : float
        Simulated time [s].
    path : path-like
        Output file (.mp4 through imageio's ffmpeg plugin, or .gif).
    fps, width, height : int
        Frames per second of simulated time, frame size [px].
    camera : str
        A camera of models/sleeve.xml ('front', 'exit_closeup').
    start, n_segments, **run_kw
        Passed to :func:`mjsim.simulate.run_mujoco`.

    Returns
    -------
    (SimulationResult, dict): the run, and video metadata (frames, seconds per frame, back end).
    """
    import imageio.v2 as imageio
    import mujoco

    from .simulate import run_mujoco

    for name, v in (("fps", fps), ("width", width), ("height", height)):
        if not (isinstance(v, int) and 0 < v <= 8192):
            raise ValueError(f"{name} = {v!r} must be an integer in [1, 8192]")
    from .starts import SAMPLES_PER_PERIOD

    period = 1.0 / params.freq
    # keep the run's own sampling (and so its time step and trajectory) unless the video needs more
    # samples than it has: then a multiple of 4 giving at least one sample per frame
    if fps * period > SAMPLES_PER_PERIOD:
        run_kw.setdefault("samples_per_period", 4 * math.ceil(fps * period / 4))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {"renderer": None, "writer": None, "next": None, "frames": 0, "render_s": 0.0}

    def on_sample(sim):
        t = sim.d.time
        if state["renderer"] is None:
            _fast_visuals(sim.m)
            sim.m.vis.global_.offwidth = max(sim.m.vis.global_.offwidth, width)
            sim.m.vis.global_.offheight = max(sim.m.vis.global_.offheight, height)
            state["renderer"] = mujoco.Renderer(sim.m, height, width)
            state["writer"] = imageio.get_writer(str(path), fps=fps, macro_block_size=2) if path.suffix != ".gif" else \
                imageio.get_writer(str(path), duration=1.0 / fps)
            state["next"] = t
        if t + 1e-12 < state["next"]:
            return
        t0 = time.perf_counter()
        cam = mujoco.mj_name2id(sim.m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cam < 0:
            raise ValueError(f"camera = {camera!r} is not a camera of the model")
        state["renderer"].update_scene(sim.d, camera=cam)
        state["writer"].append_data(state["renderer"].render())
        state["render_s"] += time.perf_counter() - t0
        state["frames"] += 1
        state["next"] += 1.0 / fps

    try:
        result = run_mujoco(params, duration, start, n_segments=n_segments, progress=progress,
                            sample_callback=on_sample, **run_kw)
    finally:
        if state["writer"] is not None:
            state["writer"].close()
        if state["renderer"] is not None:
            state["renderer"].close()
    meta = {"video": str(path), "frames": state["frames"], "fps": fps, "width": width, "height": height,
            "camera": camera, "gl_backend": os.environ.get("MUJOCO_GL", "default"),
            "seconds_per_frame": state["render_s"] / max(1, state["frames"])}
    return result, meta
