"""Stroboscopic photos (issue 10): the strobe PNG shows the green trace along the recorded tip path over
its exposure window, and a gallery has one panel per frequency. Through the CLI with the back end it
chooses (EGL, else OSMesa); skipped, with the reason, where neither makes a context."""
import json

import numpy as np

from test_render import FOUND, LIGHT_ROD, TINY, fraction_found, is_green, project, require_any_backend, run_cli


def _tip_world(duration: float):
    """The light rod's tip in the world [m] from a run without rendering (same parameters and start as the
    CLI's: N = 40, the reduced orbit): the sleeve exit is the sleeve body's origin, at (u_sleeve, 0, 0)."""
    from reduced.engine import OrbitStart
    from reduced.parameters import get_preset
    from mjsim.engine import MujocoEngine

    p = get_preset("exp130", tip_mass=0.195, rod_mass=0.002, freq=2.5)
    r = MujocoEngine(n_segments=40).run(p, duration, OrbitStart())
    return r.t - r.t[0], np.column_stack([r.u_sleeve + r.x_tip, np.zeros(r.t.size), r.y_tip])


def test_strobe_png_traces_the_recorded_tip_path(tmp_path):
    require_any_backend()
    out = tmp_path / "strobe.png"
    p = run_cli(["strobe", *LIGHT_ROD, *TINY, "--duration", "0.45", "--periods", "1", "--exposures", "6",
                 "--out", str(out), "--json"])
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["gl_backend"] in ("egl", "osmesa") and (d["width"], d["height"]) == (160, 120)
    panel = d["panels"][0]
    assert panel["outcome"] == "sustained" and len(panel["exposure_times"]) == 6
    import imageio.v2 as imageio
    img = imageio.imread(str(out))
    assert img.shape == (120, 160, 3) and img.std() > 5
    t, tip = _tip_world(0.45)
    a, b = panel["exposure_times"][0], panel["exposure_times"][-1]
    sel = (t >= a - 1e-9) & (t <= b + 1e-9)
    px = project(tip[sel], panel["camera_pose"], 160, 120)
    assert fraction_found(is_green(img), px) >= FOUND


def test_gallery_has_one_panel_per_frequency(tmp_path):
    require_any_backend()
    out = tmp_path / "gallery.png"
    p = run_cli(["strobe", *LIGHT_ROD, *TINY, "--duration", "0.45", "--exposures", "4", "--gallery", "2.5,3",
                 "--out", str(out), "--json"])
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert [q["freq"] for q in d["panels"]] == [2.5, 3.0]
    # one camera for all panels, so the heights compare across them
    assert d["panels"][0]["camera_pose"] == d["panels"][1]["camera_pose"]
    import imageio.v2 as imageio
    img = imageio.imread(str(out))
    assert img.shape == (120, 2 * 160 + 3, 3)
    for k in range(2):
        assert is_green(img[:, k * 163:k * 163 + 160]).sum() > 20
