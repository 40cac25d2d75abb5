"""Floquet multipliers of the reduced model's orbits (reduced.floquet), each against something independent:
Liouville's formula, the conservative limit, a direct simulation's regime, and the ringdown fit."""
import math

import numpy as np
import pytest

from reduced.analysis import classify
from reduced.dynamics import TipInitialState, simulate
from reduced.engine import OrbitStart, ReducedEngine, orbit_tip_state
from reduced.asymptotics import damped_fold_for
from reduced.floquet import (DampedRotation, StrobeLine, fit_strobe_modes, floquet_scan, neimark_sacker,
                             neimark_sacker_status, orbit_fold, periodic_orbit, ringdown, strobe_line)
from reduced.parameters import ParameterError, get_preset
from reduced.sweep import frequency_protocol

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002)


def _orbit(freq, zeta=0.005):
    p = LIGHT.replace(freq=freq)
    guess, _ = orbit_tip_state(p, OrbitStart(settle_periods=600, phase_fraction=0.0))
    return periodic_orbit(LIGHT.replace(freq=freq, zeta=zeta), guess)


def test_the_monodromy_determinant_is_liouvilles():
    """det(dP/dz) = exp(int_0^T trace dt), and the trace of the tip equations is -c(ell)/m_lat - c(ell)/m
    (the damper is the only velocity-dependent force; paper lumping: m_lat = m). The quadrature of c over
    the orbit (Simpson, 400 samples) and the central differences agree to ~1e-8; 1e-6 leaves room."""
    r = _orbit(2.5)
    p = LIGHT.replace(freq=2.5)
    run = simulate(p, p.period, TipInitialState(*r.state), steps_per_period=400, samples_per_period=400)
    m, B = p.mass, p.bending_stiffness
    c = 2.0 * p.zeta * np.sqrt(3.0 * m * B / run.ell ** 3)
    from scipy.integrate import simpson
    log_det = -2.0 * simpson(c, x=run.t) / m
    assert math.log(abs(np.prod(r.multipliers))) == pytest.approx(log_det, rel=1e-6)
    assert r.residual < 1e-10


def test_without_damping_the_orbit_is_elliptic():
    """zeta = 0: a periodically forced conservative system's multipliers lie on the unit circle (the map
    preserves volume and the orbit is elliptic); 1e-6 is the central differences' error, 1e5 x rounding."""
    r = _orbit(2.5, zeta=0.0)
    np.testing.assert_allclose(r.moduli, 1.0, atol=1e-6)


def test_the_pairs_are_followed_by_rotation_order_where_the_axial_pair_turns_slowly():
    """Going down, the axial pair's rotation falls through 0.3 per period near 1.4 Hz (0.36 at 1.6 Hz, 0.22
    at 1.2 Hz) while the modulation pair's stays below 0.11: naming the pairs by rotation order keeps each
    modulus continuous along the scan (0.05 Hz steps move either by < 5e-4, measured; the 2e-3 bound leaves
    room, and a swap of the pairs would jump by 0.04)."""
    scan = floquet_scan(LIGHT, list(np.round(np.arange(1.6, 1.19, -0.05), 3)))
    assert [r.freq for r in scan][-1] == pytest.approx(1.2)
    axial_rot = [r.axial()[1] for r in scan]
    assert axial_rot[0] > 0.3 > axial_rot[-1]
    for name in ("modulation", "axial"):
        moduli = np.array([getattr(r, name)()[0] for r in scan])
        assert np.abs(np.diff(moduli)).max() < 2e-3
    assert all(r.modulation()[1] < r.axial()[1] and r.axial()[0] < 0.95 < r.modulation()[0] for r in scan)


def test_the_neimark_sacker_point_separates_periodic_from_quasi_periodic_runs():
    """Below the frequency where the modulation pair leaves the unit circle a long run settles on a
    periodic orbit, above it on a torus (regime QP): the multipliers predict what direct simulation sees."""
    scan = floquet_scan(LIGHT, [3.1, 3.15, 3.2, 3.25, 3.3])
    f_ns = neimark_sacker(scan)
    assert f_ns is not None and 3.15 < f_ns < 3.3
    below, above = scan[1], scan[-1]       # 3.15 Hz (|mu| 0.998), 3.30 Hz (|mu| 1.002)
    assert below.modulation()[0] < 1.0 < above.modulation()[0]
    for r, regime in ((below, "P"), (above, "QP")):
        p = LIGHT.replace(freq=r.freq)
        run = simulate(p, 5000 * p.period, TipInitialState(*(r.state + [0.0, 1e-4, 0.0, 0.0])))
        assert run.outcome == "sustained"
        assert classify(run.t, run.ell, p.freq, run.outcome, 200).regime == regime


def test_a_ringdown_on_the_reduced_engine_measures_its_multipliers():
    """The stroboscopic fit recovers Newton's moduli and rotations (measured to ~1e-6; 1e-4 leaves room for
    the record's length): so on the chain it measures the same quantity."""
    rd = ringdown(ReducedEngine(), LIGHT.replace(freq=2.5), 80.0)
    row = rd.row()
    assert rd.outcome == "sustained"
    for name in ("modulation", "axial"):
        assert row[f"{name}_modulus"] == pytest.approx(row[f"reduced_{name}_modulus"], abs=1e-4)
        assert row[f"{name}_rotation"] == pytest.approx(row[f"reduced_{name}_rotation"], abs=1e-4)
    assert row["modulation_modulus"] < 1.0


def test_the_strobe_fit_recovers_synthetic_modes_and_refuses_short_records():
    k = np.arange(300)
    s = 0.43 + 2e-3 * 0.995 ** k * np.cos(2 * np.pi * 0.14 * k + 1.0) + 1e-3 * 0.95 ** k * np.cos(2 * np.pi * 0.46 * k)
    fit = fit_strobe_modes(s, (0.15, 0.45), skip=0)
    assert isinstance(fit.modes[0], DampedRotation)
    assert fit.modes[0].modulus == pytest.approx(0.995, abs=1e-9)
    assert fit.modes[0].rotation == pytest.approx(0.14, abs=1e-9)
    assert fit.modes[1].modulus == pytest.approx(0.95, abs=1e-9)
    assert fit.center == pytest.approx(0.43, abs=1e-12)
    with pytest.raises(ParameterError, match="strobe"):
        fit_strobe_modes(s[:50], (0.15, 0.45))


def test_the_strobe_line_tells_a_sustained_mode_from_noise_and_decay():
    """A saturating rotation keeps its line (rotation to the periodogram's refined peak, most of the power in
    it, envelope not decaying); white noise spreads its power; a decaying mode's envelope shrinks."""
    k = np.arange(220)
    rng = np.random.default_rng(0)
    nu = 0.16083                    # 0.38 of a bin off the periodogram's grid (2048 points): the nearest bin is 1.9e-4 off
    torus = 0.46 + 10e-3 * np.tanh(k / 60.0 + 0.2) * np.cos(2 * np.pi * nu * k + 0.3) + 2e-4 * rng.standard_normal(k.size)
    line = strobe_line(torus)
    assert isinstance(line, StrobeLine) and line.n_tail == 110
    assert line.rotation == pytest.approx(nu, abs=5e-5)     # the peak's refinement: 1.4e-5 measured, 1.9e-4 without it
    assert line.line_fraction > 0.9                                # noise 2 % of the line's amplitude
    assert line.growth > 2.0
    noise = strobe_line(0.46 + 1e-3 * rng.standard_normal(k.size))
    assert noise.line_fraction < 0.3     # the highest of ~55 bins with its neighbours: 0.12-0.25 over 20 seeds
    decay = strobe_line(0.46 + 3e-3 * 0.97 ** k * np.cos(2 * np.pi * 0.14 * k))
    assert decay.growth < 0.05                                     # 0.97^210 = 0.0017
    assert decay.rotation == pytest.approx(0.14, abs=3e-3)
    with pytest.raises(ParameterError, match="window"):
        strobe_line(torus, window=200)
    with pytest.raises(ParameterError, match="tail"):
        strobe_line(torus[:40])
    with pytest.raises(ParameterError, match="constant"):
        strobe_line(np.full(220, 0.46))


def test_bad_ringdown_and_orbit_inputs_are_refused():
    p = LIGHT.replace(freq=2.5)
    with pytest.raises(ParameterError, match="dy"):
        ringdown(ReducedEngine(), p, 80.0, dy=0.5)
    with pytest.raises(ParameterError, match="duration"):
        ringdown(ReducedEngine(), p, 5.0)
    with pytest.raises(ParameterError, match="guess"):
        periodic_orbit(p, [0.1, float("nan"), 0.0, 0.0])
    with pytest.raises(ParameterError, match="phase 0"):
        periodic_orbit(p, TipInitialState(-0.14, 0.41, 0.0, 0.0, phase=1.0))


def test_a_ringdown_runs_on_the_chain_and_finds_the_same_modulation_mode():
    """The engine-neutral ringdown on the MuJoCo chain (N = 80, 37 s): its slow rotation is the reduced
    model's modulation pair (measured 0.142 against 0.150 at 2.5 Hz; 0.02 is a fifth of the gap to the
    axial pair's 0.45), so the chain's fitted modulus is that mode's."""
    from mjsim.engine import MujocoEngine

    p = LIGHT.replace(freq=2.5)
    rd = ringdown(MujocoEngine(), p, 92 / p.freq)
    row = rd.row()
    assert rd.engine == "mujoco" and rd.outcome == "sustained" and len(rd.strobe) == 93
    assert row["modulation_rotation"] == pytest.approx(row["reduced_modulation_rotation"], abs=0.02)
    assert 0.9 < row["modulation_modulus"] < 1.1


def test_the_scan_status_says_why_a_scan_has_no_crossing():
    """Stand-ins with a modulation modulus: a crossing is interpolated; otherwise the status names the case,
    including a modulation pair that has turned into two real multipliers (a divergence: not a crossing)."""
    class R:
        def __init__(self, freq, mod, split=False):
            self.freq, self._mod = freq, mod
            self.multipliers = (np.array([2.33, 0.82 + 0.52j, 0.82 - 0.52j, 0.39]) if split else
                                np.array([mod * np.exp(0.6j), mod * np.exp(-0.6j), 0.9 * np.exp(2j), 0.9 * np.exp(-2j)]))

        def modulation(self):
            if len([m for m in self.multipliers if m.imag > 0]) != 2:
                raise ValueError("split")
            return self._mod, 0.1

    grid = (2.0, 2.5, 3.0)
    assert neimark_sacker_status([R(2.0, 0.98), R(2.5, 1.02)], grid) == (pytest.approx(2.25), "crossed")
    assert neimark_sacker_status([R(2.0, 0.98), R(2.5, 0.99)], grid) == (None, "none to 2.50 (scan ended)")
    assert neimark_sacker_status([R(2.0, 1.01)], grid) == (None, "<= 2.00 (past it at the scan's start)")
    assert neimark_sacker_status([], grid) == (None, "no orbit at 2.00 Hz")
    real = "the modulation pair is real at 2.50 Hz (largest real multiplier 2.330)"
    assert neimark_sacker_status([R(2.0, 0.98), R(2.5, 0, split=True), R(3.0, 1.2)], grid) == (
        None, f"none to 2.00 ({real})")
    assert neimark_sacker_status([R(2.5, 0, split=True)], grid) == (None, real)
    assert neimark_sacker([R(2.0, 0.98), R(2.5, 0, split=True), R(3.0, 1.2)]) is None


def test_going_down_the_orbit_ends_in_the_dampers_fold_which_the_harmonic_balance_predicts():
    """The branch ends where the damped harmonic balance says (reduced.asymptotics.damped_fold): the last
    orbit's mean ell within 0.5 % of it (measured 0.09 %: a linear theory with the weight's geometric
    stiffness, where ell swings by +-2.8 % along the orbit), f within 5 % (measured -3.2 %: the linear
    stiffness). It is a fold, not a failing solver: from that orbit's state the rod stays up 2 mHz above it
    and is lost 2 mHz below. Protocol (ii) at the paper's rate loses the rod >= 0.05 Hz above the fold (the
    slow mode lags the steps); 0.01 Hz per 60 s loses it within 0.02 Hz of it."""
    p = LIGHT.replace(freq=1.5)
    end = orbit_fold(p, 0.5)
    assert end.end == "fold" and end.resolution < 5e-4 and 1.05 < end.freq < 1.07
    hb = damped_fold_for(p)
    assert end.ell_mean == pytest.approx(hb.ell, rel=5e-3)
    assert end.freq == pytest.approx(hb.freq, rel=0.05)
    assert end.path[0][0] == 1.5 and all(a[1] < b[1] for a, b in zip(end.path, end.path[1:]))
    for df, outcome in ((+0.002, "sustained"), (-0.002, "injected")):
        q = p.replace(freq=end.freq + df)
        assert simulate(q, 300.0, TipInitialState(*end.orbit.state, phase=0.0)).outcome == outcome
    paper_rate = frequency_protocol(p, 0.8, initial=OrbitStart(), freq_step=0.05, step_seconds=15.0, hold_seconds=60.0)
    slow = frequency_protocol(p, 0.8, initial=OrbitStart(), freq_step=0.01, step_seconds=60.0, hold_seconds=60.0)
    assert paper_rate.critical_value - end.freq > 0.05
    assert abs(slow.critical_value - end.freq) < 0.02


def test_a_branch_that_reaches_the_rods_end_is_not_called_a_fold():
    """A 130 g tip without rod mass climbs to L = 0.8 m before its damper's fold (damped_fold: 0.817 m)."""
    p = LIGHT.replace(tip_mass=0.13, freq=1.5)
    end = orbit_fold(p, 0.5)
    assert end.end == "rod end" and p.rod_length - end.ell_max < 2e-3
    assert damped_fold_for(p).ell > p.rod_length


def test_the_fold_continuation_carries_the_exit_and_a_sliding_drag_moves_the_fold_down():
    """``orbit_fold`` follows the orbit of the reduced model with the exit the chain has (flare, drag): an
    axial drag at the exit lets the branch go further down. With the chain's 50 mm flare the fold is at
    1.059 Hz; a constant drag of 0.04 N s/m (the size of the mesh exit's pulled drag) moves it to 1.014 Hz
    and 0.1 N s/m to 0.939 Hz (measured at this resolution), about -1.2 Hz per N s/m. Bounds: the fold at
    1.05-1.07 Hz with the flare alone, and the drag's shift between -0.07 and -0.025 Hz, half to one and a
    half times the measured -0.046 Hz. The flare reaches every orbit of the path: at 1.5 Hz the rod wrapping
    it lifts ell_mean by +0.34 % over the orbit without it (reduced.flare; bounds +0.2 to +0.5 %)."""
    from reduced.detent import Detent
    from reduced.flare import Flare

    p = LIGHT.replace(freq=1.5)
    flare = Flare(0.6, 0.05)
    bare = orbit_fold(p, 0.5, resolution=0.005, flare=flare)
    drag = orbit_fold(p, 0.5, resolution=0.005, flare=flare, detent=Detent(scale=0.0, drag=0.04))
    sharp = orbit_fold(p, 0.5, resolution=0.02)
    assert bare.end == drag.end == "fold" and 1.05 < bare.freq < 1.07
    assert -0.07 < drag.freq - bare.freq < -0.025
    assert drag.ell_mean > bare.ell_mean
    assert bare.path[0][0] == sharp.path[0][0] == 1.5
    assert 0.002 < bare.path[0][1] / sharp.path[0][1] - 1.0 < 0.005


def test_bad_fold_continuation_input_is_refused():
    with pytest.raises(ParameterError, match="freq_stop"):
        orbit_fold(LIGHT.replace(freq=1.5), 1.5)
    with pytest.raises(ParameterError, match="step"):
        orbit_fold(LIGHT.replace(freq=1.5), 1.0, step=0.0)


def test_the_mass_continuation_finds_the_stable_orbit_that_the_settled_start_misses():
    """m_L = 130 g, gamma L = 134 g, 2.3 Hz under ``rayleigh`` (weight m_L + gamma L = 264 g, lateral mass
    about 149 g): 2000 periods from the counter-phase state fall in, yet the orbit exists and is stable. The
    continuation over the chain's path (rod 2 g -> 134 g, the tip 262 g -> 130 g) reaches it; checked
    against the damped harmonic balance, whose balance F(ell) = W has its two roots at 0.482-0.487 m (the
    orbit's mean within 2 % of them: the linear theory's stiffness, as the fold test's 0.09-3 %), |mu| < 1,
    and a 60 s run from it stays up within 0.2 % of the orbit's mean. Under ``paper`` (one mass throughout)
    the path keeps the parameters and the continuation returns the settled orbit (ell to 1e-6)."""
    from reduced.asymptotics import mean_configurational_force
    from reduced.engine import MassContinuationStart
    from reduced.floquet import FLOQUET_STEPS_PER_PERIOD, _orbit_ell, mass_continuation_orbit

    kw = dict(tip_mass=0.13, rod_mass=0.134, u_amp=0.005, freq=2.3, zeta=0.005, damper_mass="paper")
    p = get_preset("exp130", lumping="rayleigh", **kw)
    with pytest.raises(ParameterError, match="no orbit to start on"):
        ReducedEngine().run(p, 1.0, OrbitStart())
    orbit, path = mass_continuation_orbit(p, MassContinuationStart())
    assert path[0]["rod_mass"] == 0.002 and path[-1]["rod_mass"] == pytest.approx(0.134) and path[-1]["ok"]
    assert all(s["step"] <= 0.010 + 1e-12 for s in path)
    assert np.abs(orbit.multipliers).max() < 1.0
    mean, _ = _orbit_ell(p, orbit.state, FLOQUET_STEPS_PER_PERIOD)
    W = p.mass * p.weight_gravity
    ells = np.linspace(0.3, 0.7, 801)
    F = np.array([mean_configurational_force(e, p.omega, bending_stiffness=p.bending_stiffness, u_amp=p.u_amp,
                                             zeta=p.zeta, weight=W, lateral_mass=p.lateral_mass_coefficients,
                                             damper_mass=p.damper_mass_coefficients) for e in ells]) - W
    roots = ells[:-1][np.sign(F[:-1]) != np.sign(F[1:])]
    assert len(roots) == 2 and all(abs(mean / r - 1.0) < 0.02 for r in roots)
    run = ReducedEngine().run(p, 60.0, MassContinuationStart())
    assert run.outcome == "sustained" and run.metadata["start"] == "mass-continuation"
    assert float(np.mean(run.ell[len(run.ell) // 2:])) == pytest.approx(mean, rel=2e-3)
    q = get_preset("exp130", lumping="paper", **kw)
    a, _ = mass_continuation_orbit(q, MassContinuationStart())
    b = periodic_orbit(q, orbit_tip_state(q, OrbitStart(phase_fraction=0.0))[0])
    assert _orbit_ell(q, a.state, FLOQUET_STEPS_PER_PERIOD)[0] == pytest.approx(
        _orbit_ell(q, b.state, FLOQUET_STEPS_PER_PERIOD)[0], abs=1e-6)


def test_a_mass_continuation_without_a_light_orbit_is_refused():
    """Far outside the island the light rod has no orbit to continue from: ParameterError naming the start."""
    from reduced.engine import MassContinuationStart
    p = get_preset("exp130", tip_mass=0.13, rod_mass=0.067, u_amp=0.005, freq=8.0, lumping="rayleigh")
    with pytest.raises(ParameterError, match="mass-continuation"):
        ReducedEngine().run(p, 1.0, MassContinuationStart())


def test_the_mass_continuation_halves_a_failed_step_and_refuses_what_it_cannot_reach(monkeypatch):
    """The path: a step whose Newton fails is retried with half the increment (10 -> 5 g), the step never
    overshoots the target, a step below min_mass_step raises naming the masses, and an unstable orbit at
    the target (|mu| >= 1: the chain would not sit on it) raises. Under ``paper`` every step has the same
    parameters, so any failure here is the patched one."""
    import dataclasses
    import reduced.floquet as fq
    from reduced.engine import MassContinuationStart

    p = get_preset("exp130", tip_mass=0.13, rod_mass=0.03, u_amp=0.005, freq=2.3, lumping="paper")
    real = fq.periodic_orbit
    failed = []

    def once_at_12g(params, guess, **kw):
        if abs(params.rod_mass - 0.012) < 1e-9 and not failed:
            failed.append(params.rod_mass)
            raise ParameterError("patched failure")
        return real(params, guess, **kw)

    monkeypatch.setattr(fq, "periodic_orbit", once_at_12g)
    _, path = fq.mass_continuation_orbit(p, MassContinuationStart())
    masses = [round(s["rod_mass"] * 1e3, 6) for s in path]
    assert masses == [2.0, 12.0, 7.0, 12.0, 17.0, 22.0, 27.0, 30.0]
    assert [s["ok"] for s in path] == [True, False] + [True] * 6 and path[1]["reason"] == "patched failure"

    def never_past_12g(params, guess, **kw):
        if params.rod_mass > 0.012 + 1e-9:
            raise ParameterError("patched failure")
        return real(params, guess, **kw)

    monkeypatch.setattr(fq, "periodic_orbit", never_past_12g)
    with pytest.raises(ParameterError, match="lost between 12.00 and"):
        fq.mass_continuation_orbit(p, MassContinuationStart())

    def unstable_at_target(params, guess, **kw):
        o = real(params, guess, **kw)
        return dataclasses.replace(o, multipliers=o.multipliers * 1.05) if params.rod_mass == p.rod_mass else o

    monkeypatch.setattr(fq, "periodic_orbit", unstable_at_target)
    with pytest.raises(ParameterError, match="unstable"):
        fq.mass_continuation_orbit(p, MassContinuationStart())
    with pytest.raises(ParameterError, match="tip_offset"):
        MassContinuationStart(tip_offset=0.01)


def test_the_cli_runs_the_reduced_model_from_its_mass_continuation(capsys):
    """`sleeve run --engine reduced --start mass-continuation` (once a MuJoCo-only start) starts 130 g + 134 g
    under elastica on its orbit: a 5 s run is periodic from the first period (stroboscopic spread below
    1e-9 m; the counter-phase start's transient spreads by millimetres) at the orbit's 0.504 m."""
    import json
    from mjsim.cli import main
    argv = ["run", "--engine", "reduced", "--system", "exp130", "--tip-mass", "0.13", "--rod-mass", "0.134",
            "--lumping", "elastica", "--freq", "2.3", "--duration", "5", "--json"]
    assert main(argv + ["--start", "mass-continuation"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["outcome"] == "sustained" and out["start"] == "mass-continuation"
    assert out["poincare_spread"] < 1e-9 and 0.50 < out["ell_mean"] < 0.51
    assert main(argv + ["--start", "counterphase"]) == 0
    assert json.loads(capsys.readouterr().out)["poincare_spread"] > 1e-4
