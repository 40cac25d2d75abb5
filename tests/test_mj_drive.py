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
