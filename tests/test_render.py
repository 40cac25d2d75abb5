"""Off-screen rendering of a MuJoCo run (skips, with the reason, where no OpenGL back end is present)."""
import json
import os
import subprocess
import sys

import pytest


def test_video_of_a_short_run(tmp_path):
    out = tmp_path / "clip.mp4"
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    p = subprocess.run([sys.executable, "-m", "mjsim.cli", "video", "--tip-mass", "0.195", "--rod-mass", "0.002",
                        "--duration", "0.3", "--fps", "10", "--width", "160", "--height", "120",
                        "--n-segments", "40", "--out", str(out), "--json"],
                       capture_output=True, text=True, env=env, timeout=300)
    if p.returncode == 2 and "rendering is unavailable" in p.stderr:
        pytest.skip(p.stderr.strip())
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["frames"] >= 3 and out.stat().st_size > 1000
    import imageio.v2 as imageio
    frames = [f for f in imageio.get_reader(str(out))]
    assert frames[0].shape == (120, 160, 3)
    assert frames[0].std() > 1.0      # not a blank frame
