"""The experimental collision window must not change the short-time dynamics."""
import numpy as np

import mjsim.simulate as S
from reduced import get_preset


def test_collision_window_matches_full_collision_over_one_second(monkeypatch):
    p = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002)
    runs = {}
    orig = S.Simulation.__init__
    for win in (False, True):
        def init(self, *a, _w=win, **k):
            k["collision_window"] = _w
            orig(self, *a, **k)
        monkeypatch.setattr(S.Simulation, "__init__", init)
        runs[win] = S.run_mujoco(p, 1.0, n_segments=40, settle_periods=300)
    assert runs[False].outcome == runs[True].outcome == "sustained"
    # the deep inner nodes carry no load: ell agrees to well under a node spacing (20 mm) over 1 s
    assert np.max(np.abs(runs[True].ell - runs[False].ell)) < 1e-3
