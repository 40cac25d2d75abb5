"""Off-screen videos of MuJoCo runs (issue 10's acceptance): a tiny clip decodes with the requested frame
count and size, changes from frame to frame, shows the green trace along the recorded tip path and the
reduced model's ghost along its rod; rendering leaves the trajectory bit for bit as it was; EGL and
OSMesa each render where present; bad input and a missing back end exit 2 with one line.

Everything that renders runs in a subprocess (MuJoCo reads MUJOCO_GL when first imported) and skips,
with the reason, where the back end cannot make a context. The helpers are shared with
tests/test_render_strobe.py.
"""
import json
import math
import os
import subprocess
import sys
from functools import lru_cache

import numpy as np
import pytest

#: The light rod of the cross-check (the reduced model's own limit): sustained from the reduced orbit.
LIGHT_ROD = ["--tip-mass", "0.195", "--rod-mass", "0.002", "--freq", "2.5"]
#: Clip size and chain of the tests: tiny, so a clip costs seconds.
TINY = ["--width", "160", "--height", "120", "--n-segments", "40"]
#: A projected point counts as found when a pixel of the colour lies within this many pixels of it: the
#: trace is drawn 25 mm in front of the tip (toward the camera), which moves its image by ~1 px here, and
#: MP4's chroma is sampled on 2 x 2 pixel blocks.
NEAR_PX = 2
#: Fraction of the projected points that must be found: measured 1.0 for the trace and the ghost (0.89
#: and 1.0 with no pixel of slack); the control frames without trace or ghost find their colour at 0.0.
FOUND = 0.8
ABSENT = 0.3


# ---- helpers (also used by test_render_strobe.py) -------------------------------------------------

@lru_cache(maxsize=None)
def backend_reason(backend: str):
    """None if MUJOCO_GL=backend makes an off-screen context here, else why not."""
    from mjsim.gl import probe
    return probe(backend)


def require_backend(backend: str) -> None:
    why = backend_reason(backend)
    if why is not None:
        pytest.skip(f"MUJOCO_GL={backend} cannot make an off-screen context here: {why}")


def require_any_backend() -> None:
    if all(backend_reason(b) is not None for b in ("egl", "osmesa")):
        pytest.skip("rendering is unavailable: neither MUJOCO_GL=egl nor osmesa makes a context here")


def run_cli(argv, backend=None, timeout=300):
    """``python -m mjsim.cli argv`` with MUJOCO_GL=backend (None: unset, the command chooses)."""
    env = dict(os.environ)
    env.pop("MUJOCO_GL", None)
    if backend is not None:
        env["MUJOCO_GL"] = backend
    return subprocess.run([sys.executable, "-m", "mjsim.cli", *argv], capture_output=True, text=True, env=env,
                          timeout=timeout)


def project(points, pose: dict, width: int, height: int) -> np.ndarray:
    """Pixel (column, row) of world points for a camera given as d.cam_xpos, d.cam_xmat, m.cam_fovy
    (cam_xmat's columns are the camera axes; it looks along its -z; image rows grow downward)."""
    R = np.asarray(pose["xmat"], dtype=float).reshape(3, 3)
    c = (np.atleast_2d(points) - np.asarray(pose["pos"])) @ R
    f = 0.5 * height / math.tan(math.radians(pose["fovy"]) / 2)
    return np.column_stack([0.5 * width + f * c[:, 0] / -c[:, 2], 0.5 * height - f * c[:, 1] / -c[:, 2]])


def is_green(img: np.ndarray) -> np.ndarray:
    """The trace's green: well above red and blue (the wall is grey, the rod blue, the disks brass)."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (g > r + 40) & (g > b + 40)


def is_orange(img: np.ndarray) -> np.ndarray:
    """The ghost's translucent orange over the grey wall or the blue rod: red above green above blue."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r > b + 40) & (r > g + 10)


def fraction_found(mask: np.ndarray, px: np.ndarray, near: int = NEAR_PX) -> float:
    """Fraction of the pixel positions ``px`` inside the image with a True pixel of ``mask`` nearby."""
    H, W = mask.shape
    hits = n = 0
    for x, y in px:
        c, r = int(round(x)), int(round(y))
        if not (0 <= c < W and 0 <= r < H):
            continue
        n += 1
        hits += bool(mask[max(0, r - near):r + near + 1, max(0, c - near):c + near + 1].any())
    assert n > 0, "no projected point falls inside the image"
    return hits / n


# ---- one tiny clip, rendered under EGL through the Python API ---------------------------------------

CLIP_SCRIPT = r"""
import json, sys
import numpy as np
import imageio.v2 as imageio
from reduced.elastica import rod_shape
from reduced.engine import OrbitStart, ReducedEngine
from reduced.parameters import get_preset
from mjsim.engine import MujocoEngine
from mjsim.render import FrameMaker, RenderSettings, render_run

out = sys.argv[1]
p = get_preset("exp130", tip_mass=0.195, rod_mass=0.002, freq=2.5)
dur, N = 0.5, 40
plain = MujocoEngine(n_segments=N).run(p, dur, OrbitStart())
s = RenderSettings(width=160, height=120, fps=20, ghost="reduced")
rec, meta = render_run(p, dur, out + "/clip.mp4", settings=s, start=OrbitStart(), n_segments=N)
r = rec.result
k = len(rec.frame_t) - 1
tf = rec.frame_t[k]
# control: the same last frame through the same camera, without the ghost
fm = FrameMaker(rec, RenderSettings(width=160, height=120, fps=20), meta["camera_pose"]["pos"],
                meta["camera_pose"]["fovy"])
imageio.imwrite(out + "/no_ghost.png", fm.frame(k))
fm.close()
fm = FrameMaker(rec, RenderSettings(width=160, height=120, fps=20, trace=False), meta["camera_pose"]["pos"],
                meta["camera_pose"]["fovy"])
imageio.imwrite(out + "/no_trace.png", fm.frame(k))
fm.close()
# the tip's recorded path over the last quarter second before the last frame
sel = (rec.sample_t >= tf - 0.25) & (rec.sample_t <= tf + 1e-9)
# the reduced rod at the last frame, from an independent reduced run and the exact elastica
red = ReducedEngine().run(p, dur, OrbitStart())
tau = tf - rec.t0
x = np.interp(tau, red.t - red.t[0], red.x_tip)
y = np.interp(tau, red.t - red.t[0], red.y_tip)
ex = np.array([np.interp(tf, rec.sample_t, rec.exit_world[:, i]) for i in range(3)])
sh = rod_shape(x, y, p.bending_stiffness, n=41)
keep = (sh["s"] > 0.15 * sh["ell"]) & (sh["s"] < 0.8 * sh["ell"])
ghost = np.column_stack([ex[0] + sh["x"][keep], np.full(keep.sum(), ex[1]), ex[2] + sh["y"][keep]])
print(json.dumps({
    "identical": bool(np.array_equal(plain.t, r.t) and np.array_equal(plain.ell, r.ell)
                      and np.array_equal(plain.x_tip, r.x_tip) and np.array_equal(plain.y_tip, r.y_tip)),
    "n_samples": int(r.t.size), "meta": {k_: meta[k_] for k_ in ("frames", "width", "height", "camera_pose",
                                                                 "seconds_per_frame", "gl_backend")},
    "tip_path": rec.tip_world[sel].tolist(), "ghost_rod": ghost.tolist()}))
"""


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    require_backend("egl")
    out = tmp_path_factory.mktemp("clip")
    env = dict(os.environ, MUJOCO_GL="egl")
    p = subprocess.run([sys.executable, "-c", CLIP_SCRIPT, str(out)], capture_output=True, text=True, env=env,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    d = json.loads(p.stdout.strip().splitlines()[-1])
    import imageio.v2 as imageio
    d["frames"] = [f for f in imageio.get_reader(str(out / "clip.mp4"))]
    d["no_ghost"] = imageio.imread(str(out / "no_ghost.png"))
    d["no_trace"] = imageio.imread(str(out / "no_trace.png"))
    return d


def test_rendering_leaves_the_trajectory_bit_identical(clip):
    assert clip["identical"] and clip["n_samples"] > 100


def test_mp4_decodes_with_the_requested_frame_count_and_size(clip):
    assert clip["meta"]["gl_backend"] == "egl"
    assert len(clip["frames"]) == clip["meta"]["frames"] == 10        # 0.5 s x 20 fps
    assert all(f.shape == (120, 160, 3) for f in clip["frames"])


def test_frames_change(clip):
    f = [x.astype(float) for x in clip["frames"]]
    assert min(np.abs(a - b).mean() for a, b in zip(f[:-1], f[1:])) > 0.2
    assert f[0].std() > 5.0


def test_green_trace_lies_along_the_recorded_tip_path(clip):
    px = project(np.array(clip["tip_path"]), clip["meta"]["camera_pose"], 160, 120)
    assert fraction_found(is_green(clip["frames"][-1]), px) >= FOUND
    assert fraction_found(is_green(clip["no_trace"]), px) <= ABSENT


def test_ghost_lies_along_the_reduced_rod(clip):
    px = project(np.array(clip["ghost_rod"]), clip["meta"]["camera_pose"], 160, 120)
    assert fraction_found(is_orange(clip["frames"][-1]), px) >= FOUND
    assert fraction_found(is_orange(clip["no_ghost"]), px) <= ABSENT



REBUILD_SCRIPT = r"""
import json, types
import numpy as np
import mujoco
from reduced.parameters import get_preset
from mjsim.builder import ModelSettings, build_model
from mjsim.render import FrameMaker, Recording, RenderSettings
from mjsim.root import shorten_root
from mjsim.simulation import Simulation

p = get_preset("exp130", tip_mass=0.195, rod_mass=0.002, freq=2.5)
sim = Simulation(build_model(p, ModelSettings(n_segments=40, rigid_root_segments=16), ell=0.44))
sim.set_reduced_state(0.06, 0.43)
new = shorten_root(sim, 0.55)          # the same state on a model with a shorter rigid root
assert new.built is not sim.built and new.m.nq != sim.m.nq
res = types.SimpleNamespace(params=p, t=np.array([0.0, 0.1]), ell=np.array([0.44, 0.44]),
                            theta_tip=np.zeros(2), outcome="sustained", t_event=None)
tip = sim.d.xpos[sim.built.tip_body].copy()
ex = sim.d.site_xpos[sim.built.exit_site].copy()
rec = Recording(result=res, models=[sim.built, new.built], t0=0.0, frame_t=np.array([0.0, 0.1]),
                frame_model=np.array([0, 1]), frame_qpos=[sim.d.qpos.copy(), new.d.qpos.copy()],
                sample_t=np.array([0.0, 0.1]), tip_world=np.array([tip, tip]), exit_world=np.array([ex, ex]))
fm = FrameMaker(rec, RenderSettings(width=160, height=120, hud=False, camera="front"))
a, b = fm.frame(0).astype(float), fm.frame(1).astype(float)
fm.close()
print(json.dumps({"diff": float(np.abs(a - b).mean()), "std": float(a.std())}))
"""


def test_frames_across_a_rebuilt_model_show_the_same_rod():
    """A run that releases its rigid root switches to a rebuilt model mid-video: the frames before and
    after show the same configuration (mean pixel difference below 0.5 of 255: measured 0.0)."""
    require_backend("egl")
    env = dict(os.environ, MUJOCO_GL="egl")
    p = subprocess.run([sys.executable, "-c", REBUILD_SCRIPT], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    d = json.loads(p.stdout.strip().splitlines()[-1])
    assert d["std"] > 5 and d["diff"] < 0.5

# ---- back ends ----------------------------------------------------------------------------------

def test_osmesa_renders_a_gif_in_slow_motion_and_high_quality(tmp_path):
    require_backend("osmesa")
    out, still = tmp_path / "clip.gif", tmp_path / "still.png"
    p = run_cli(["video", *LIGHT_ROD, *TINY, "--duration", "0.3", "--fps", "10", "--slow-motion", "2",
                 "--quality", "high", "--gl", "osmesa", "--out", str(out), "--snapshot", str(still), "--json"])
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["gl_backend"] == "osmesa" and d["quality"] == "high"
    assert d["frames"] == 6 and d["frame_times"][1] == pytest.approx(0.05)     # 0.3 s x 10 fps x 2
    import imageio.v2 as imageio
    frames = [f for f in imageio.get_reader(str(out))]
    assert len(frames) == 6 and frames[0].shape[:2] == (120, 160)
    assert imageio.imread(str(still)).shape == (120, 160, 3)


def test_no_working_back_end_is_one_line_and_exit_2(tmp_path):
    p = run_cli(["video", *LIGHT_ROD, *TINY, "--duration", "0.1", "--out", str(tmp_path / "x.mp4")],
                backend="no_such_backend")
    assert p.returncode == 2
    assert "rendering is unavailable" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_auto_tries_every_back_end_and_names_each():
    code = ("import os, sys; os.environ.pop('MUJOCO_GL', None)\n"
            "from mjsim.gl import RenderingUnavailable, select_backend\n"
            "try:\n    select_backend('auto', ('bogus_one', 'bogus_two'))\n"
            "except RenderingUnavailable as e:\n    print(e); sys.exit(3)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 3, p.stderr
    assert "MUJOCO_GL=bogus_one" in p.stdout and "MUJOCO_GL=bogus_two" in p.stdout and "libosmesa6" in p.stdout


# ---- command line ---------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, word", [
    (["video", "--width", "0"], "--width"),
    (["video", "--fps", "0"], "--fps"),
    (["video", "--slow-motion", "0"], "--slow-motion"),
    (["video", "--trace-length", "-1"], "--trace-length"),
    (["video", "--rod-scale", "100"], "--rod-scale"),
    (["video", "--n-segments", "4"], "--n-segments"),
    (["video", "--fine-band", "0.5,0.4"], "--fine-band"),
    (["video", "--fine-factor", "9"], "--fine-factor"),
    (["video", "--out", "clip.avi"], "--out"),
    (["video", "--width", "161", "--out", "clip.mp4"], "even"),
    (["video", "--out", "/proc/no_such_dir/clip.mp4"], "--out"),
    (["video", "--duration", "0.01", "--fps", "10"], "--duration"),
    (["strobe", "--periods", "0"], "--periods"),
    (["strobe", "--exposures", "1"], "--exposures"),
    (["strobe", "--duration", "1", "--periods", "10"], "--periods"),
    (["strobe", "--gallery", "2,abc"], "--gallery"),
    (["strobe", "--out", "strobe.jpg"], "--out"),
])
def test_bad_input_exits_2_with_one_line_naming_the_flag(capsys, tmp_path, argv, word):
    from mjsim.cli import main
    if not any(a.startswith("/") for a in argv) and "--out" not in argv:
        argv = argv + ["--out", str(tmp_path / ("x.mp4" if argv[0] == "video" else "x.png"))]
    elif "--out" in argv and not argv[argv.index("--out") + 1].startswith("/"):
        argv = argv[:argv.index("--out") + 1] + [str(tmp_path / argv[argv.index("--out") + 1])] + \
            argv[argv.index("--out") + 2:]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err, err


@pytest.mark.parametrize("kw, name", [
    (dict(width=8), "width"), (dict(fps=0), "fps"), (dict(slow_motion=0.0), "slow_motion"),
    (dict(rod_scale=50.0), "rod_scale"), (dict(trace_length=-1.0), "trace_length"),
    (dict(ghost="chain"), "ghost"), (dict(quality="ultra"), "quality"),
])
def test_render_settings_reject_bad_values_naming_the_field(kw, name):
    from mjsim.render import RenderSettings
    with pytest.raises(ValueError, match=name):
        RenderSettings(**kw)


#: The unit each flag's help must state.
UNITS = {"--width": "[px]", "--height": "[px]", "--duration": "[s]", "--fps": "[1/s]", "--slow-motion": "[-]",
         "--trace-length": "[s]", "--rod-scale": "[-]", "--timestep": "[s]", "--freq": "[Hz]",
         "--u-amp": "[m]", "--tip-mass": "[kg]", "--ell-hold": "[m]"}


@pytest.mark.parametrize("command", ["video", "strobe"])
def test_help_describes_every_flag_with_units(command):
    from mjsim.cli import build_parser
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    p = sub.choices[command]
    for a in p._actions:
        if a.option_strings and a.option_strings[0] != "-h":
            assert a.help and len(a.help) > 3, a.option_strings
            want = UNITS.get(a.option_strings[0])
            if want:
                assert want in a.help, (a.option_strings[0], a.help)
    text = p.format_help()
    for flag in ("--ghost", "--no-trace", "--no-hud", "--quality", "--gl", "--camera"):
        assert flag in text


def test_a_failed_probe_names_the_failure_not_the_destructors_complaint(monkeypatch):
    """mujoco's GLContext prints a second traceback from __del__ after a failed creation; the probe's
    reason is the first one's last line (here: the missing OSMesa library)."""
    import subprocess as sp

    from mjsim import gl

    stderr = ("Traceback (most recent call last):\n  File \"x\", line 1\n"
              "OpenGL.error.NullFunctionError: Attempt to call an undefined function OSMesaCreateContextExt\n"
              "Exception ignored in: <function GLContext.__del__ at 0x1>\nTraceback (most recent call last):\n"
              "AttributeError: 'GLContext' object has no attribute '_context'\n")
    monkeypatch.setattr(gl.subprocess, "run", lambda *a, **k: sp.CompletedProcess(a, 1, "", stderr))
    assert gl.probe("osmesa").startswith("OpenGL.error.NullFunctionError: Attempt to call an undefined function")
