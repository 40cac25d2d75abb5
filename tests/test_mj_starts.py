"""MuJoCo starts: (a) from a reduced-model state, (b) hold-and-release, (c) a saved state; metadata."""

import numpy as np
import pytest

from reduced import get_preset, elastica
from reduced.dynamics import initial_from_ell_theta
from mjsim.builder import ModelSettings, build_model
from mjsim.simulate import Simulation, run_mujoco

#: Tip placed by the chord chain vs the elastica: chords shorten the curve by ~kappa^2 ds^2 / 24 per
#: segment, ~1e-6 m here (2e-6 m measured at N = 80); 10x margin.
TIP_ATOL = 2e-5
#: Exit moment from the hinge angles vs the elastica's M (linear extrapolation over one cell):
#: 1.4e-4 measured at N = 80.
MOMENT_RTOL = 2e-3
#: Node velocities from reduced.elastica.rod_velocity: ~1e-5 m/s measured.
VEL_ATOL = 1e-4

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
    assert o["moment"] == pytest.approx(st.moment, rel=MOMENT_RTOL)      # sign included
    assert o["vx_tip"] == pytest.approx(0.3, abs=VEL_ATOL)
    assert o["vy_tip"] == pytest.approx(-0.05, abs=VEL_ATOL)
    _, _, ell_dot = elastica.rod_velocity(ini.x, ini.y, 0.3, -0.05, [0.0])
    assert float(sim.d.qvel[sim.m.jnt_dofadr[sim.m.joint("rod_slide").id]]) == pytest.approx(ell_dot, abs=VEL_ATOL)


def test_saved_state_continues_bitwise(tmp_path):
    kw = dict(n_segments=40, samples_per_period=20)
    a = run_mujoco(LIGHT, 0.1, start="hold", ell_hold=0.44, hold_time=0.4, state_out=tmp_path / "s", **kw)
    assert a.outcome == "sustained"
    b = run_mujoco(LIGHT, 0.1, start=tmp_path / "s.npz", **kw)
    assert b.metadata["start"] == "saved"
    assert b.t[0] == pytest.approx(a.t[-1], abs=1e-12)
    # the continued run equals an uninterrupted one bit for bit
    whole = run_mujoco(LIGHT, 0.2, start="hold", ell_hold=0.44, hold_time=0.4, **kw)
    n = len(a.t)
    assert np.array_equal(whole.ell[n - 1:], b.ell) and np.array_equal(whole.x_tip[n - 1:], b.x_tip)


def test_run_metadata_for_the_cli():
    r = run_mujoco(LIGHT, 0.2, start="hold", ell_hold=0.44, hold_time=0.0, n_segments=40)
    for key in ("wall_time", "sim_time", "n_segments", "timestep", "start"):
        assert key in r.metadata
    assert r.engine == "mujoco" and r.outcome == "sustained"
    assert r.metadata["sim_time"] == pytest.approx(0.2, abs=1e-9)
    for key in ("axial_contact_force", "exit_contact_height", "moment", "eshelby_from_moment", "tracking_error", "max_penetration", "energy"):
        assert r.extra[key].shape == r.t.shape


def test_low_frequency_start_shortens_the_rigid_root():
    """At 1.5 Hz the start's ell (~0.63 m) is beyond the default root cap (0.75 L = 0.6 m)."""
    p = get_preset("exp130", freq=1.5)
    r = run_mujoco(p, 0.05, start="hold", hold_time=0.0, n_segments=40)
    assert r.outcome == "sustained" and r.ell[0] > 0.6


def test_bad_run_input_names_the_parameter():
    for kw, word in ((dict(samples_per_period=0), "samples_per_period"), (dict(start="reduce"), "start"),
                     (dict(start="hold", hold_time=-1.0), "hold_time")):
        with pytest.raises(ValueError, match=word):
            run_mujoco(LIGHT, 0.1, n_segments=40, **kw)


def test_start_overlap_at_long_ell_is_allowed_then_guarded():
    """At 1.5 Hz (ell = 0.59 m) the elastica start overlaps the flare by more than the H/4 guard in its first
    steps (measured 0.53-0.72 mm); the start grace lets it push out, and the run stays up."""
    from reduced.engine import OrbitStart
    from mjsim.engine import MujocoEngine
    from mjsim.simulate import START_GRACE, START_GRACE_LIMIT
    p = get_preset("B").replace(tip_mass=0.195, rod_mass=0.002, freq=1.5)
    r = MujocoEngine().run(p, 0.4, OrbitStart())
    assert r.outcome == "sustained", r.message
    assert 0.25 * p.rod_thickness < r.metadata["max_penetration"] <= START_GRACE_LIMIT * p.rod_thickness
    assert r.metadata["start_grace"] == [START_GRACE, START_GRACE_LIMIT]
