"""Off-screen videos of MuJoCo runs: recorded states, a framed camera, tip trace, HUD and the reduced ghost.

A video is made in two passes. :func:`record_run` simulates the run (``MujocoEngine.run`` with a
``sample_callback`` that only reads the state: the trajectory is bit for bit the one of a run without
rendering) and keeps the joint positions at the frame times (interpolated linearly between the two
output samples around each frame time; every joint of the chain is a scalar hinge or slide), the tip
and exit positions at every output sample and, with ``ghost='reduced'``, the reduced model's run from the
same parameters and start. :class:`FrameMaker` then poses a styled copy of the compiled model
(:mod:`mjsim.render_scene`) at each frame, adds the trace, the ghost (the reduced model's exact
elastica through its tip, :func:`reduced.elastica.rod_shape`) and the heads-up data
(:mod:`mjsim.overlay`). The camera 'auto' frames the recorded tip range and ell; 'front' and
'exit_closeup' are the cameras of models/sleeve.xml.

MuJoCo picks its OpenGL back end from ``MUJOCO_GL`` when it is first imported: choose it first
(:func:`mjsim.gl.select_backend`, EGL then OSMesa; the ``sleeve video`` and ``sleeve strobe`` commands do).
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

__all__ = ["RenderSettings", "Recording", "Ghost", "FrameMaker", "record_run", "auto_camera", "video_offsets",
           "write_video", "render_run", "FRAME_DEFAULTS", "GHOST_STARTS"]

#: Default video settings: frames per second, size [px], camera.
FRAME_DEFAULTS = {"fps": 30, "width": 640, "height": 480, "camera": "auto"}
#: Starts the reduced model's ghost can share with the MuJoCo run (both begin on the same tip state).
GHOST_STARTS = ("orbit", "counterphase")
#: Trace segments drawn per frame at most (older samples are thinned).
MAX_TRACE_SEGMENTS = 36
#: Segments of the ghost's elastica.
GHOST_SEGMENTS = 24


@dataclass(frozen=True)
class RenderSettings:
    """How frames look.

    Parameters
    ----------
    width, height : int
        Frame size [px], 16-4096 (even for MP4).
    fps : int
        Video frames per second of video time [1/s], 1-240.
    slow_motion : float
        Video seconds per simulated second [-], 0.01-1000 (frames are taken every 1/(fps slow_motion) s
        of simulated time).
    camera : str
        'auto' (frames the recorded motion), or a camera of models/sleeve.xml ('front', 'exit_closeup').
    rod_scale : float
        Visual thickness of the rod over its real thickness H [-], 0.5-20.
    trace : bool
        Draw the tip's path as a green line fading into the wall along its length.
    trace_length : float, optional
        Simulated time the trace covers [s] (default two drive periods), > 0.
    hud : bool
        Draw t, f, u_g, ell, theta_tip and the outcome into the frame.
    ghost : str, optional
        'reduced': the reduced model's rod at the same instant, translucent orange.
    quality : str
        'fast' (software rendering: no shadows, no multisampling) or 'high' (shadows, 4x multisampling).
    """

    width: int = 640
    height: int = 480
    fps: int = 30
    slow_motion: float = 1.0
    camera: str = "auto"
    rod_scale: float = 3.0
    trace: bool = True
    trace_length: Optional[float] = None
    hud: bool = True
    ghost: Optional[str] = None
    quality: str = "fast"

    def __post_init__(self) -> None:
        for name, lo, hi in (("width", 16, 4096), ("height", 16, 4096), ("fps", 1, 240)):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and lo <= v <= hi):
                raise ValueError(f"{name} = {v!r} must be an integer in [{lo}, {hi}]")
        if not (isinstance(self.slow_motion, (int, float)) and math.isfinite(self.slow_motion)
                and 0.01 <= self.slow_motion <= 1000):
            raise ValueError(f"slow_motion = {self.slow_motion!r} must lie in [0.01, 1000]")
        if not (isinstance(self.rod_scale, (int, float)) and math.isfinite(self.rod_scale) and 0.5 <= self.rod_scale <= 20):
            raise ValueError(f"rod_scale = {self.rod_scale!r} must lie in [0.5, 20]")
        if self.trace_length is not None and not (math.isfinite(self.trace_length) and self.trace_length > 0):
            raise ValueError(f"trace_length = {self.trace_length!r} s must be > 0")
        if self.ghost not in (None, "reduced"):
            raise ValueError(f"ghost = {self.ghost!r} must be None or 'reduced'")
        if self.quality not in ("fast", "high"):
            raise ValueError(f"quality = {self.quality!r} must be 'fast' or 'high'")
        if not isinstance(self.camera, str) or not self.camera:
            raise ValueError(f"camera = {self.camera!r} must be 'auto' or a camera name")

    @property
    def frame_interval(self) -> float:
        """Simulated time between frames [s]."""
        return 1.0 / (self.fps * self.slow_motion)


@dataclass
class Ghost:
    """The reduced model's run on the MuJoCo clock: tip relative to the exit [m] at times ``t`` [s]."""

    t: np.ndarray
    x_tip: np.ndarray
    y_tip: np.ndarray
    ell: np.ndarray
    outcome: str
    t_event: Optional[float]

    def at(self, t: float):
        """(x_tip, y_tip, ell) at time t, or None after the reduced run ended."""
        if t > self.t[-1] + 1e-9:
            return None
        return (float(np.interp(t, self.t, self.x_tip)), float(np.interp(t, self.t, self.y_tip)),
                float(np.interp(t, self.t, self.ell)))


@dataclass
class Recording:
    """What :func:`record_run` keeps of a run for rendering.

    Attributes
    ----------
    result : SimulationResult
        The MuJoCo run.
    models : list of BuiltModel
        The compiled models the run used (a new one at each release of the rigid root).
    t0 : float
        MuJoCo clock at the start [s]; frame and sample times are absolute on that clock.
    frame_t, frame_model, frame_qpos
        Time [s], index into ``models`` and joint positions of each recorded frame.
    sample_t, tip_world, exit_world
        Every output sample's time [s], tip and exit positions in the world [m].
    ghost : Ghost or None
    """

    result: object
    models: list
    t0: float
    frame_t: np.ndarray
    frame_model: np.ndarray
    frame_qpos: list
    sample_t: np.ndarray
    tip_world: np.ndarray
    exit_world: np.ndarray
    ghost: Optional[Ghost] = None
    info: dict = field(default_factory=dict)


def _start_name(start) -> str:
    return getattr(start, "name", type(start).__name__)


def record_run(params, duration: float, start=None, *, frame_offsets, n_segments: int = 80,
               timestep: float = 1e-4, settings=None, ghost: Optional[str] = None,
               progress: bool = False) -> Recording:
    """Simulate a MuJoCo run and keep what rendering needs.

    Parameters
    ----------
    params : SystemParameters
    duration : float
        Simulated time [s].
    start : reduced.engine Start or EngineState, optional
        The engines' start (default the reduced orbit, :class:`~reduced.engine.OrbitStart`).
    frame_offsets : array-like
        Frame times after the start [s], increasing; those after the run's end are dropped.
    n_segments, timestep : int, float
        MuJoCo N and requested step h [s] (:class:`~mjsim.engine.MujocoEngine`).
    settings : mjsim.builder.ModelSettings, optional
        Full model settings (drive, graded chain, ...); then N and h come from it.
    ghost : {None, 'reduced'}
        Also run the reduced model from the same start (an orbit or counterphase start).
    progress : bool
        A progress bar over simulated time (on stderr).
    """
    from reduced.engine import OrbitStart, ReducedEngine
    from .engine import MujocoEngine

    if start is None:
        start = OrbitStart()
    if ghost is not None and _start_name(start) not in GHOST_STARTS:
        raise ValueError(f"ghost = 'reduced' needs a start both engines share ({', '.join(GHOST_STARTS)}); "
                         f"got start = {_start_name(start)!r}")
    offsets = np.asarray(frame_offsets, dtype=float)
    if offsets.ndim != 1 or (offsets.size > 1 and np.any(np.diff(offsets) <= 0)):
        raise ValueError("frame_offsets must be an increasing 1-D sequence of times [s]")
    engine = MujocoEngine(n_segments=n_segments, timestep=timestep, settings=settings)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=round(float(duration), 3), desc="simulate", unit="s", dynamic_ncols=True, leave=False,
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s sim [{elapsed}<{remaining}]")
    st = {"t0": None, "prev": None, "k": 0, "built": [], "model_of": {}, "last_bar": 0.0}
    frames_t, frames_m, frames_q = [], [], []
    samples_t, tips, exits = [], [], []

    def on_sample(sim):
        # reads the state only: the run is the same with or without this callback
        d, b = sim.d, sim.built
        t = float(d.time)
        if st["t0"] is None:
            st["t0"] = t
        key = id(b)
        if key not in st["model_of"]:
            st["model_of"][key] = len(st["built"])
            st["built"].append(b)
        mi = st["model_of"][key]
        q = d.qpos.copy()
        samples_t.append(t)
        tips.append(d.xpos[b.tip_body].copy())
        exits.append(d.site_xpos[b.exit_site].copy())
        prev = st["prev"]
        k = st["k"]
        while k < offsets.size and st["t0"] + offsets[k] <= t + 1e-9:
            tf = st["t0"] + offsets[k]
            if prev is not None and prev[1] == mi and tf < t - 1e-12 and t > prev[0]:
                w = min(1.0, max(0.0, (tf - prev[0]) / (t - prev[0])))
                qf = prev[2] + w * (q - prev[2])
            else:      # at a sample (or across a rebuild of the model, where the state carries over)
                qf = q.copy()
            frames_t.append(tf)
            frames_m.append(mi)
            frames_q.append(qf)
            k += 1
        st["k"] = k
        st["prev"] = (t, mi, q)
        if bar is not None and t - st["t0"] - st["last_bar"] >= 0.01 * duration:
            bar.update(round(t - st["t0"] - st["last_bar"], 3))
            st["last_bar"] = t - st["t0"]

    try:
        result = engine.run(params, duration, start, sample_callback=on_sample)
    finally:
        if bar is not None:
            bar.close()
    t0 = st["t0"]
    gh = None
    if ghost == "reduced":
        red = ReducedEngine().run(params, duration, start)
        # both runs start on the same tip state at the same drive phase: the reduced clock starts at
        # red.t[0], the MuJoCo clock at t0
        gh = Ghost(np.asarray(red.t) - red.t[0] + t0, np.asarray(red.x_tip), np.asarray(red.y_tip),
                   np.asarray(red.ell), red.outcome,
                   None if red.t_event is None else float(red.t_event) - float(red.t[0]) + t0)
    return Recording(result=result, models=st["built"], t0=t0, frame_t=np.array(frames_t),
                     frame_model=np.array(frames_m, dtype=int), frame_qpos=frames_q,
                     sample_t=np.array(samples_t), tip_world=np.array(tips), exit_world=np.array(exits),
                     ghost=gh, info={"start": _start_name(start), "n_segments": n_segments})


def auto_camera(rec: Recording, settings: RenderSettings, t_from: Optional[float] = None,
                t_to: Optional[float] = None, recordings=None, left_reserve: float = 0.0,
                top_reserve: float = 0.0):
    """(position, fovy) of the 'auto' camera over the recorded samples in [t_from, t_to] (absolute times),
    or over several recordings (a gallery shares one camera); the reserves are fractions of the frame kept
    free of the motion for text (left, top)."""
    from .render_scene import frame_camera

    recs = recordings if recordings is not None else [rec]
    tips, exits, ells = [], [], []
    for r in recs:
        sel = np.ones(r.sample_t.size, dtype=bool)
        if t_from is not None:
            sel &= r.sample_t >= t_from - 1e-9
        if t_to is not None:
            sel &= r.sample_t <= t_to + 1e-9
        if not sel.any():
            sel[:] = True
        tips.append(r.tip_world[sel])
        exits.append(r.exit_world[sel])
        ells.append(np.max(r.result.ell))
        if r.ghost is not None:
            gx = r.ghost.x_tip + np.interp(r.ghost.t, r.sample_t, r.exit_world[:, 0])
            gz = r.ghost.y_tip + np.interp(r.ghost.t, r.sample_t, r.exit_world[:, 2])
            gsel = np.ones(gx.size, dtype=bool) if t_from is None else (r.ghost.t >= t_from - 1e-9)
            if t_to is not None:
                gsel &= r.ghost.t <= t_to + 1e-9
            if gsel.any():
                tips.append(np.column_stack([gx[gsel], np.full(gsel.sum(), r.tip_world[0, 1]), gz[gsel]]))
    tip = np.vstack(tips)
    ex = np.vstack(exits)
    below = max(0.05, 0.2 * max(ells))
    disk = float(recs[0].models[0].settings.tip_disk_radius)
    return frame_camera(tip, ex, settings.width / settings.height, below, extra_x=disk,
                        left_reserve=left_reserve, top_reserve=top_reserve)


#: RGBA the trace's oldest segments fade to: the wall's colour as it comes out of the lighting, divided by
#: the brighter shading of the emissive trace (a translucent fade would look right too, but sorted
#: transparent geoms cost llvmpipe about 0.4 ms each: more than the whole frame budget for a long trace).
TRACE_FADE_TO = (0.60, 0.60, 0.58, 1.0)


def _trace_colors(age: np.ndarray, length: float) -> np.ndarray:
    """Per-segment RGBA of the trace: green, fading into the wall over the trace length."""
    from .render_scene import COLORS

    green = np.array(COLORS["trace"], dtype=np.float32)
    end = np.array(TRACE_FADE_TO, dtype=np.float32)
    a = np.clip(1.0 - age / length, 0.0, 1.0)[:, None].astype(np.float32)
    c = end + (green - end) * a
    c[:, 3] = 1.0
    return c


class FrameMaker:
    """Renders recorded frames of one or several recordings with shared settings and camera."""

    def __init__(self, rec: Recording, settings: RenderSettings, camera_pos=None, camera_fovy=None):
        self.rec = rec
        self.s = settings
        self.camera_pos = camera_pos
        self.camera_fovy = camera_fovy
        self._look = None
        self._look_model = None
        p = rec.result.params
        self.trace_length = settings.trace_length if settings.trace_length is not None else 2.0 * p.period
        from .overlay import HUD
        self.hud = HUD(settings.width, settings.height) if settings.hud else None
        self.render_s = 0.0
        self.frames = 0

    def hud_reserve(self) -> float:
        """Fraction of the frame width the heads-up panel takes (0 without it)."""
        if self.hud is None:
            return 0.0
        g = self.rec.ghost
        return self.hud.reserve(self.hud_lines(float(self.rec.frame_t[0]), None if g is None else 0.5))

    def look(self, mi: int):
        from .render_scene import AUTO_FOVY, Look

        if self._look_model != mi:
            if self._look is not None:
                self._look.close()
            s = self.s
            self._look = Look(self.rec.models[mi], s.width, s.height, rod_scale=s.rod_scale, quality=s.quality,
                              camera=s.camera, camera_pos=self.camera_pos,
                              camera_fovy=self.camera_fovy if self.camera_fovy is not None else AUTO_FOVY)
            self._look_model = mi
        return self._look

    def camera_pose(self):
        """The camera of the frames (as MuJoCo computes it for the first recorded frame)."""
        lk = self.look(int(self.rec.frame_model[0]))
        lk.set_qpos(self.rec.frame_qpos[0])
        return lk.camera_pose()

    def ghost_points(self, lk, t: float):
        g = self.rec.ghost
        if g is None or self.s.ghost != "reduced":
            return None, None
        at = g.at(t)
        if at is None:
            return None, None
        from reduced.elastica import rod_shape

        x, y, ell = at
        sh = rod_shape(x, y, self.rec.result.params.bending_stiffness, n=GHOST_SEGMENTS + 1)
        ex = lk.exit
        pts = np.column_stack([ex[0] + sh["x"], np.full(sh["x"].size, ex[1]), ex[2] + sh["y"]])
        return pts, ell

    def trace_points(self, lk, t: float, t_from: Optional[float] = None, fade: bool = True,
                     t_to: Optional[float] = None):
        """Trace (points, colours) at frame time t: the last trace length, or [t_from, t_to] unfaded."""
        rec = self.rec
        lo = t - self.trace_length if t_from is None else t_from
        hi = t if t_to is None else t_to
        i0 = int(np.searchsorted(rec.sample_t, lo - 1e-9))
        i1 = int(np.searchsorted(rec.sample_t, hi + 1e-9))
        pts = rec.tip_world[i0:i1]
        ts = rec.sample_t[i0:i1]
        step = max(1, int(math.ceil(len(pts) / MAX_TRACE_SEGMENTS)))
        if step > 1:
            keep = np.r_[np.arange(0, len(pts) - 1, step), len(pts) - 1] if len(pts) else np.arange(0)
            pts, ts = pts[keep], ts[keep]
        if t_to is None:       # up to the frame's own (possibly interpolated) tip
            pts = np.vstack([pts, lk.tip[None, :]]) if len(pts) else lk.tip[None, :].copy()
            ts = np.r_[ts, t]
        if not fade:
            return pts, None
        return pts, _trace_colors(t - 0.5 * (ts[1:] + ts[:-1]), self.trace_length if t_from is None else t - lo)

    def hud_lines(self, t: float, ghost_ell=None) -> list:
        rec, r = self.rec, self.rec.result
        p = r.params
        ell = float(np.interp(t, r.t, r.ell))
        th = float(np.interp(t, r.t, r.theta_tip))
        ev = "" if r.t_event is None else f" at {r.t_event - rec.t0:.2f} s"
        g = rec.ghost if self.s.ghost == "reduced" else None
        if self.hud.compact:
            lines = [f"t = {t - rec.t0:.2f} s", f"\u2113 = {ell:.3f} m", f"{r.outcome}{ev}"]
            if g is not None and ghost_ell is not None:
                lines.insert(2, f"red. {ghost_ell:.3f} m")
            return lines
        lines = [f"t = {t - rec.t0:.3f} s" + (f"  (slow motion {self.s.slow_motion:g}\u00d7)"
                                               if self.s.slow_motion != 1 else ""),
                 f"f\u0304 = {p.freq:.2f} Hz   \u016b_g = {p.u_amp * 1e3:.2f} mm",
                 f"\u2113 = {ell:.4f} m", f"\u03b8_tip = {th:+.3f} rad",
                 f"MuJoCo N = {getattr(r, 'metadata', {}).get('n_segments', rec.info.get('n_segments'))}: {r.outcome}{ev}"]
        if g is not None:
            gev = "" if g.t_event is None else f" at {g.t_event - rec.t0:.2f} s"
            lines.append(f"reduced (orange): {g.outcome}{gev}")
            if ghost_ell is not None:
                lines.append(f"   \u2113 = {ghost_ell:.4f} m")
        return lines

    def frame(self, k: int, trace_from: Optional[float] = None, trace_to: Optional[float] = None,
              fade: bool = True, hud: bool = True, out: Optional[np.ndarray] = None) -> np.ndarray:
        """Frame ``k`` of the recording; the trace covers [trace_from, trace_to] (absolute times [s]) when
        given, else the trace length up to the frame."""
        t0 = time.perf_counter()
        rec = self.rec
        lk = self.look(int(rec.frame_model[k]))
        lk.set_qpos(rec.frame_qpos[k])
        t = float(rec.frame_t[k])
        mpp = lk.metres_per_pixel()
        trace = rgba = None
        if self.s.trace:
            trace, rgba = self.trace_points(lk, t, trace_from, fade, trace_to)
        gpts, gell = self.ghost_points(lk, t)
        img = lk.render(trace=trace, trace_rgba=rgba, trace_radius=max(1.5 * mpp, 4e-4), ghost=gpts,
                        ghost_radius=max(0.9 * lk.H_vis, 2.5 * mpp), out=out)
        if self.hud is not None and hud:
            self.hud.draw(img, self.hud_lines(t, gell))
        self.render_s += time.perf_counter() - t0
        self.frames += 1
        return img

    def close(self) -> None:
        if self._look is not None:
            self._look.close()
            self._look = None
            self._look_model = None


def _writer(path: Path, fps: int):
    import imageio.v2 as imageio

    if path.suffix.lower() == ".gif":
        return imageio.get_writer(str(path), mode="I", duration=1000.0 / fps, loop=0)
    return imageio.get_writer(str(path), fps=fps, codec="libx264", quality=7, macro_block_size=2,
                              ffmpeg_log_level="error")


def write_video(rec: Recording, settings: RenderSettings, path, progress: bool = False,
                snapshot=None) -> dict:
    """Render every recorded frame to ``path`` (.mp4 through imageio's ffmpeg plugin, or .gif); with
    ``snapshot`` (a .png path) also write the last frame as a still.

    Returns
    -------
    dict: video metadata (frames, seconds per frame of rendering and of encoding, camera pose, ...).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = len(rec.frame_t)
    if n == 0:
        raise ValueError("the run recorded no frames (duration shorter than one frame interval?)")
    fm = FrameMaker(rec, settings)
    if settings.camera == "auto":
        fm.camera_pos, fm.camera_fovy = auto_camera(rec, settings, left_reserve=fm.hud_reserve())
    pose = fm.camera_pose()
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n, desc="render", unit="frame", dynamic_ncols=True, leave=False)
    writer = _writer(path, settings.fps)
    enc = 0.0
    buf = np.empty((settings.height, settings.width, 3), dtype=np.uint8)
    try:
        for k in range(n):
            img = fm.frame(k, out=buf)
            t1 = time.perf_counter()
            writer.append_data(img)
            enc += time.perf_counter() - t1
            if bar is not None:
                bar.update(1)
    finally:
        writer.close()
        fm.close()
        if bar is not None:
            bar.close()
    if snapshot is not None:
        from PIL import Image
        Image.fromarray(buf).save(str(snapshot), optimize=True)
    return {"video": str(path), "snapshot": None if snapshot is None else str(snapshot), "frames": n, "fps": settings.fps, "slow_motion": settings.slow_motion,
            "width": settings.width, "height": settings.height, "camera": settings.camera,
            "camera_pose": pose.to_dict(), "trace": settings.trace, "trace_length": fm.trace_length,
            "hud": settings.hud, "ghost": settings.ghost, "quality": settings.quality,
            "rod_scale": settings.rod_scale, "gl_backend": os.environ.get("MUJOCO_GL", "default"),
            "seconds_per_frame": fm.render_s / n, "encode_seconds_per_frame": enc / n,
            "frame_interval": settings.frame_interval,
            # every frame's time after the start [s] (left out of very long videos' summaries)
            "frame_times": [float(t - rec.t0) for t in rec.frame_t] if n <= 2000 else None}


def video_offsets(duration: float, settings: RenderSettings) -> np.ndarray:
    """Frame times after the start [s]: every 1/(fps slow_motion) s, duration * fps * slow_motion frames."""
    n = int(math.floor(duration * settings.fps * settings.slow_motion + 1e-9))
    return np.arange(max(n, 1)) * settings.frame_interval


def render_run(params, duration: float, path, *, settings: Optional[RenderSettings] = None, start=None,
               n_segments: int = 80, timestep: float = 1e-4, progress: bool = False, **settings_kw):
    """Simulate a MuJoCo run and write it as a video.

    Parameters
    ----------
    params : reduced.parameters.SystemParameters
    duration : float
        Simulated time [s].
    path : path-like
        Output file (.mp4 or .gif).
    settings : RenderSettings, optional
        Or its fields as keywords (``fps=...``, ``width=...``, ``ghost='reduced'``, ...).
    start, n_segments, timestep
        As for :func:`record_run`.

    Returns
    -------
    (Recording, dict): the recording (its ``result`` is the run) and the video metadata.
    """
    settings = settings or RenderSettings(**settings_kw)
    rec = record_run(params, duration, start, frame_offsets=video_offsets(duration, settings),
                     n_segments=n_segments, timestep=timestep, ghost=settings.ghost, progress=progress)
    meta = write_video(rec, settings, path, progress=progress)
    return rec, meta
