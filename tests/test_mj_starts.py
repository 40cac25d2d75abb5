"""MuJoCo starts: (a) from a reduced-model state, (b) hold-and-release, (c) a saved state; metadata."""
import math

import numpy as np
import pytest

from reduced import get_preset, elastica
from reduced.dynamics import initial_from_ell_theta
from mjsim.builder import ModelSettings, build_model
from mjsim.simulate import Simulation, run_mujoco

#: Tip placed by the chord chain vs the elastica: chords shorten the curve by ~kappa^2 ds^2 / 24 per
#: segment, 1e-6 m here; 0.5 mm covers the one-cell offset of nodes straddling the exit.
TIP_ATOL = 5e-4
#: Exit moment from the hinge angles vs the elastica's M (linear extrapolation over one cell).
MOMENT_RTOL = 0.02

LIGHT = get_preset("B", tip_mass=0.195, rod_mass=0.002)


def test_reduced_start_puts_the_chain_on_the_elastica():
    ini = initial_from_ell_theta(0.44, 0.4)
    st = elastica.tip_state(ini.x, ini.y, LIGHT.bending_stiffness)
    built = build_model(LIGHT, ModelSettings(n_segments=80), ell=st.ell)
    sim = Simulation(built)
    sim.set_reduced_state(ini.x, ini.y, 0.3, -0.05)
    o = sim.observe()
    assert o["x_tip"] == pytest.approx(ini.x, abs=TIP_ATOL)
    assert o["y_tip"] == pytest.approx(ini.y, abs=TIP_ATOL)
    assert o["ell"] == pytest.approx(st.ell, abs=1e-12)
    assert abs(o["moment"]) == pytest.approx(abs(st.moment), rel=MOMENT_RTOL)
    assert o["vx_tip"] == pytest.approx(0.3, rel=0.02)


def test_saved_state_continues_bitwise(tmp_path):
    kw = dict(n_segments=40, samples_per_period=20)
    a = run_mujoco(LIGHT, 0.1, start="hold", ell_hold=0.44, hold_time=0.4, state_out=tmp_path / "s", **kw)
    assert a.outcome == "sustained"
    b = run_mujoco(LIGHT, 0.1, start=tmp_path / "s.npz", **kw)
    assert b.metadata["start"] == "saved"
    assert b.t[0] == pytest.approx(a.t[-1], abs=1e-12)
    assert b.ell[0] == a.ell[-1] and b.x_tip[0] == a.x_tip[-1]


def test_run_metadata_for_the_cli():
    r = run_mujoco(LIGHT, 0.2, start="hold", ell_hold=0.44, hold_time=0.0, n_segments=40)
    for key in ("wall_time", "sim_time", "n_segments", "timestep", "start"):
        assert key in r.metadata
    assert r.engine == "mujoco" and r.outcome == "sustained"
    assert r.metadata["sim_time"] == pytest.approx(0.2, abs=1e-9)
    for key in ("axial_force", "moment", "eshelby_from_moment", "tracking_error", "max_penetration", "energy"):
        assert r.extra[key].shape == r.t.shape
