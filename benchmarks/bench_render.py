"""Seconds per rendered frame at 640x480 and 1280x720: the defaults (trace and HUD on, 'fast' quality) and
with the trace, the reduced ghost and the HUD on; plus the bare scene (no trace, no HUD) for reference.

One light-rod run (0.195 + 0.002 kg, 2.5 Hz, N = 80, 1 s from the reduced orbit, recorded at 30 fps with
the ghost's reduced run) is rendered in every configuration through the same auto-framed camera. The
time is the render part only (posing the copy, user geoms, drawing, reading the pixels back, the HUD),
not the simulation and not the encoding, which are timed apart. MUJOCO_GL is chosen as the CLI does
(EGL, then OSMesa). Writes benchmarks/bench_render.txt. Issue 10's target: the default at 640x480 at or
under 30 ms per frame in software rendering.
"""
import os
import sys
import tempfile
import time
from pathlib import Path

from mjsim.gl import select_backend

BACKEND = select_backend("auto")

import mujoco  # noqa: E402  (after the back end is chosen)
import numpy as np  # noqa: E402

from mjsim.render import FrameMaker, RenderSettings, auto_camera, record_run, video_offsets, write_video  # noqa: E402
from reduced.engine import OrbitStart  # noqa: E402
from reduced.parameters import get_preset  # noqa: E402

LIGHT = get_preset("exp130", tip_mass=0.195, rod_mass=0.002, freq=2.5)
DURATION = 1.0
N = 80
#: Passes over the 30 frames per configuration; the median pass is reported (the machine is shared).
PASSES = 3
MODES = {
    "bare (no trace, no HUD)": dict(trace=False, hud=False),
    "defaults (trace + HUD)": dict(),
    "trace + ghost + HUD": dict(ghost="reduced"),
}
SIZES = ((640, 480), (1280, 720))


def gl_renderer() -> str:
    ctx = mujoco.GLContext(16, 16)
    ctx.make_current()
    from OpenGL import GL
    name = GL.glGetString(GL.GL_RENDERER).decode()
    ctx.free()
    return name


def time_frames(rec, settings) -> tuple:
    """(wall, CPU) seconds per frame, medians over the passes; CPU is the process's time over all its
    threads (llvmpipe's included): on a shared machine it moves less than the wall time."""
    fm = FrameMaker(rec, settings)
    fm.camera_pos, fm.camera_fovy = auto_camera(rec, settings, left_reserve=fm.hud_reserve())
    buf = np.empty((settings.height, settings.width, 3), dtype=np.uint8)
    n = len(rec.frame_t)
    fm.frame(0, out=buf)           # the renderer and the text caches are made here
    wall, cpu = [], []
    for _ in range(PASSES):
        t, c = time.perf_counter(), time.process_time()
        for k in range(n):
            fm.frame(k, out=buf)
        wall.append((time.perf_counter() - t) / n)
        cpu.append((time.process_time() - c) / n)
    fm.close()
    return float(np.median(wall)), float(np.median(cpu))


def main(out="benchmarks/bench_render.txt"):
    lines = [f"bench_render: {time.strftime('%Y-%m-%d %H:%M')}, python {sys.version.split()[0]}, "
             f"mujoco {mujoco.__version__}, MUJOCO_GL={BACKEND} ({gl_renderer()}), {os.cpu_count()} cores"]
    base = RenderSettings()
    t = time.perf_counter()
    rec = record_run(LIGHT, DURATION, OrbitStart(), frame_offsets=video_offsets(DURATION, base), n_segments=N,
                     ghost="reduced")
    sim = time.perf_counter() - t
    lines.append(f"run: light rod 2.5 Hz, N = {N}, {DURATION} s simulated, {len(rec.frame_t)} frames at 30 fps, "
                 f"outcome {rec.result.outcome}; simulation + recording + reduced ghost run {sim:.1f} s wall")
    lines.append(f"render part, ms per frame, wall (CPU of all threads), median of {PASSES} passes over "
                 f"{len(rec.frame_t)} frames; load average at the start {os.getloadavg()[0]:.2f}:")
    lines.append(f"  {'mode':28s}" + "".join(f"{f'{w}x{h}':>18s}" for w, h in SIZES))
    for name, kw in MODES.items():
        row = [time_frames(rec, RenderSettings(width=w, height=h, **kw)) for w, h in SIZES]
        lines.append(f"  {name:28s}" + "".join(f"{f'{1e3 * a:.1f} ({1e3 * c:.1f})':>18s}" for a, c in row))
        print(lines[-1], flush=True)
    with tempfile.TemporaryDirectory() as d:
        for w, h in SIZES:
            meta = write_video(rec, RenderSettings(width=w, height=h), Path(d) / "clip.mp4")
            lines.append(f"MP4 encode (libx264 via imageio-ffmpeg) at {w}x{h}: "
                         f"{1e3 * meta['encode_seconds_per_frame']:.1f} ms per frame")
    target, target_cpu = time_frames(rec, RenderSettings())
    lines.append(f"target: defaults at 640x480 <= 30 ms per frame in software rendering: {1e3 * target:.1f} ms wall "
                 f"({1e3 * target_cpu:.1f} ms CPU; {'met' if target <= 0.030 else 'NOT met'}; load average "
                 f"{os.getloadavg()[0]:.2f} at the end)")
    for ln in lines[-3:]:
        print(ln, flush=True)
    Path(out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
