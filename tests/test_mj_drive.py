"""The two sleeve drives: the heavy free oscillator re-phased every chunk (default) and the per-step servo."""
import math

import mujoco
import numpy as np
import pytest

from reduced import get_preset
from reduced.engine import OrbitStart
from mjsim.builder import ModelSettings, build_model
from mjsim.engine import MujocoEngine
from mjsim.simulation import Simulation

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.5)


def test_settings_reject_unknown_drive():
    with pytest.raises(ValueError, match="drive"):
        ModelSettings(drive="crank")
    with pytest.raises(ValueError, match="oscillator_mass"):
        ModelSettings(oscillator_mass=0.1)


def test_oscillator_tracks_the_drive_between_rephasings():
    """Between two re-phasings (one sample, 40 steps of 1e-4 s at 2.5 Hz) the discrete integrator damps the
    free oscillator by zeta_num = omega h / 2, so the sleeve lags u_g by at most zeta_num omega dt u_amp =
    2.5e-7 m; the rod's reaction adds ~F dt^2 / (2 M) ~ 1e-9 m. Bound: 5e-7 m (twice the estimate). The servo
    drive's PD loop lags by ~2e-5 m, which bounds it from the other side (the two are told apart)."""
    osc = MujocoEngine().run(LIGHT, 0.4, OrbitStart())
    servo = MujocoEngine(settings=ModelSettings(drive="servo")).run(LIGHT, 0.4, OrbitStart())
    assert osc.outcome == servo.outcome == "sustained"
    e_osc = np.abs(osc.extra["tracking_error"]).max()
    e_servo = np.abs(servo.extra["tracking_error"]).max()
    assert e_osc < 5e-7, e_osc
    assert e_servo > 10 * e_osc
    # same physics: the first 0.1 s of ell agree to the servo's tracking error times the rod's lateral gain
    # (measured 1.3e-5 m; a wrong drive phase or amplitude gives ~1e-3 m)
    n = int(0.1 * LIGHT.freq * 100)
    assert np.abs(osc.ell[:n] - servo.ell[:n]).max() < 5e-5


def test_rod_energy_leaves_out_the_oscillator_spring():
    """The heavy sleeve's spring and kinetic energy (~60 J at 5 mm) are the drive's, not the rod's: the same
    state gives the same rod energy under both drives (to rounding of those 60 J, 1e-12 J)."""
    energies = []
    for drive in ("oscillator", "servo"):
        b = build_model(LIGHT, ModelSettings(drive=drive), ell=0.44)
        sim = Simulation(b, 0.0)
        sim.set_reduced_state(0.05, 0.43, 0.1, 0.0, t_start=0.3 / LIGHT.freq)
        mujoco.mj_forward(sim.m, sim.d)
        energies.append(sim.rod_energy())
    assert energies[0] == pytest.approx(energies[1], abs=1e-9)


def test_oscillator_drive_has_no_velocity_feedback():
    """The speed-up rests on the oscillator model having no velocity-dependent actuator force (it would make
    the discrete integrator factor M - h D at every step): its actuators have zero gains and biases."""
    b = build_model(LIGHT, ModelSettings(), ell=0.44)
    assert np.all(b.model.actuator_gainprm[:, 0] == 0.0) and np.all(b.model.actuator_biasprm[:, :3] == 0.0)
    j = mujoco.mj_name2id(b.model, mujoco.mjtObj.mjOBJ_JOINT, "sleeve_slide")
    sleeve = b.model.jnt_bodyid[j]
    assert b.model.jnt_stiffness[j] == pytest.approx(b.model.body_mass[sleeve] * LIGHT.omega ** 2)
    assert math.isclose(b.model.body_mass[sleeve], ModelSettings().oscillator_mass)


# ---- graded chain ------------------------------------------------------------------------------------

def _held_static(settings, tip_force=2.0, ell=0.4):
    """Tip position [m] and exit contact force [N] of the rod held at ``ell`` (gravity off, sleeve still,
    dead transverse tip load), settled with hinge damping."""
    from mjsim.validation import _settle
    p = LIGHT.replace(gravity=0.0, u_amp=0.0, zeta=0.0)
    b = build_model(p, settings.replace(hinge_damping=0.05), ell=ell)
    sim = Simulation(b, damper=False, drive=False)
    sim.d.eq_active[b.hold_equality] = 1
    sim.tip_force = np.array([tip_force, 0.0, 0.0])
    mujoco.mj_forward(sim.m, sim.d)
    assert _settle(sim, 5.0, tol=1e-6)
    mujoco.mj_forward(sim.m, sim.d)
    o = sim.observe()
    return o["x_tip"], o["y_tip"], o["axial_contact_force"], b


def test_graded_chain_over_the_whole_rod_is_the_fine_uniform_chain():
    """A band over all of the rod above the root makes the graded N = 40 chain the uniform N = 80 one
    (same segments, masses and B / ds stiffnesses; only the hinge at the root's top, inside the straight
    walls, may differ): the held static shapes agree to the settle tolerance."""
    fine = ModelSettings(n_segments=80)
    graded = ModelSettings(n_segments=40, fine_band=(0.0001, 0.8 - 0.2 + 1e-9), fine_factor=2)
    xa, ya, fa, ba = _held_static(fine)
    xb, yb, fb, bb = _held_static(graded)
    assert ba.model.nv == bb.model.nv
    assert np.allclose(bb.node_s[-41:], ba.node_s[-41:], atol=1e-12)
    assert abs(xa - xb) < 1e-6 and abs(ya - yb) < 1e-6, (xa, xb, ya, yb)
    assert fb == pytest.approx(fa, rel=1e-3)


def test_graded_chain_band_cuts_only_the_rod_that_passes_the_exit():
    """With ell in (0.40, 0.48) m only the grid segments over s in [L - 0.48, L - 0.40] are halved; each
    hinge has B / ((a + b) / 2); the total mass is unchanged."""
    from mjsim.builder import segment_lengths
    L = LIGHT.rod_length
    lengths = np.array(segment_lengths(L, 80, (0.40, 0.48), 2))
    assert lengths.sum() == pytest.approx(L, abs=1e-12)
    s = np.cumsum(np.concatenate([[0.0], lengths]))
    mid = 0.5 * (s[1:] + s[:-1])
    fine = lengths < 0.0099
    assert np.all((mid[fine] > L - 0.48 - 0.01) & (mid[fine] < L - 0.40 + 0.01))
    assert fine.sum() >= 16
    b = build_model(LIGHT, ModelSettings(fine_band=(0.40, 0.48)), ell=0.44)
    u = build_model(LIGHT, ModelSettings(), ell=0.44)
    assert b.model.body_mass.sum() == pytest.approx(u.model.body_mass.sum(), rel=1e-12)
    k = np.array([b.model.jnt_stiffness[b.model.dof_jntid[i]] for i in b.hinge_dof])
    assert np.allclose(k, LIGHT.bending_stiffness / b.hinge_dual)
    assert b.hinge_dual.min() == pytest.approx(0.005) and b.hinge_dual.max() == pytest.approx(0.01)
    with pytest.raises(ValueError, match="fine_band"):
        ModelSettings(fine_band=(0.5, 0.4))
    with pytest.raises(ValueError, match="fine_factor"):
        ModelSettings(fine_band=(0.4, 0.5), fine_factor=1)


@pytest.mark.parametrize("flags, word", [(["--fine-band", "0.5,0.4"], "--fine-band"),
                                         (["--fine-band", "abc"], "--fine-band"),
                                         (["--fine-band", "0.4,0.5", "--fine-factor", "9"], "--fine-factor"),
                                         (["--drive", "crank"], "--drive")])
def test_cli_rejects_bad_chain_numerics(flags, word):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "mjsim.cli", "run", "--engine", "mujoco", "--duration", "0.1", *flags],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and word in r.stderr and "Traceback" not in r.stderr, r.stderr
