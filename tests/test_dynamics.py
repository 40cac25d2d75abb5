"""Reduced-model dynamics against closed forms, conservation laws and the direct-DAE baseline."""
import math
import time

import numpy as np
import pytest

from reduced import ParameterError, dynamics, get_preset
from reduced.asymptotics import asymptotics
from reduced.dynamics import (INJECTION_LENGTH, MAX_SAMPLES, TipInitialState, counterphase_initial_state,
                              final_state, hold_and_release, simulate, simulate_direct)


def test_energy_is_conserved_without_damping_and_drive():
    """zeta = 0, u_amp = 0: kinetic + gravity + bending energy is a first integral (the configurational
    force derives from the bending energy). 100 swing periods of a strongly bent, bouncing rod."""
    p = get_preset("B").replace(zeta=0.0, u_amp=0.0, freq=2.5)
    swing_period = 2 * math.pi * math.sqrt(p.mass * 0.4 ** 3 / (3 * p.bending_stiffness))
    r = simulate(p, 100 * swing_period, TipInitialState(0.05, 0.4), steps_per_period=200,
                 max_step_phase=0.03)
    assert r.outcome == "sustained"
    e = r.extra["energy"]
    # 1e-6 relative over 100 periods (the bound); measured 1.4e-7 with these steps
    assert np.max(np.abs(e - e[0])) < 1e-6 * abs(e[0])
    assert r.ell.min() < 0.15      # the test really swings through large rotations and lengths


def test_straight_rod_falls_in_at_free_fall_time():
    p = get_preset("B").replace(u_amp=0.0, zeta=0.0)   # the tip damper also acts axially
    ell0 = 0.43
    r = simulate(p, 2.0, TipInitialState(0.0, ell0))
    assert r.outcome == "injected"
    t_free = math.sqrt(2 * (ell0 - INJECTION_LENGTH) / p.gravity)
    assert r.t_event == pytest.approx(t_free, rel=1e-4)   # linear event interpolation, dt = 4 ms


def test_every_straight_drop_is_an_injection():
    """A falling rod must never jump over the injection length (it used to be reported as folded)."""
    p = get_preset("B").replace(u_amp=0.0, zeta=0.0)
    for ell0 in np.linspace(0.40, 0.45, 26):
        r = simulate(p, 2.0, TipInitialState(0.0, float(ell0)))
        assert r.outcome == "injected", ell0
        t_free = math.sqrt(2 * (ell0 - INJECTION_LENGTH) / p.gravity)
        assert r.t_event == pytest.approx(t_free, rel=1e-4)


def test_lateral_frequency_is_the_clamped_cantilevers():
    """Without gravity and with a tiny tip offset the mass oscillates at sqrt(3B/(m ell^3))."""
    p = get_preset("B").replace(gravity=0.0, u_amp=0.0, zeta=0.0)
    ell = 0.4
    x0 = 1e-5
    r = simulate(p, 3.0, TipInitialState(x0, math.sqrt(ell ** 2 - x0 ** 2)), steps_per_period=2000,
                 samples_per_period=2000)
    x = r.x_tip
    up = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = r.t[up] - x[up] * (r.t[up + 1] - r.t[up]) / (x[up + 1] - x[up])
    period = np.mean(np.diff(tc))
    expect = 2 * math.pi * math.sqrt(p.mass * ell ** 3 / (3 * p.bending_stiffness))
    # rotations ~4e-5 rad: nonlinear and axial corrections O(theta^2) ~ 1e-9
    assert period == pytest.approx(expect, rel=1e-6)


def test_production_kernel_converges_to_the_direct_dae_baseline():
    """Table + compiled RK4 against DOP853 (rtol 1e-12) with a root solve of the paper's general
    algebraic system in every right-hand side: the difference falls as h^4 (RK4) to ~1e-10 m."""
    p = get_preset("B")
    ini = counterphase_initial_state(p)
    slow = simulate_direct(p, 2 * p.period, ini, rtol=1e-12, atol=1e-14)
    assert slow.outcome == "sustained"
    errs = []
    for n in (100, 200, 400):
        fast = simulate(p, 2 * p.period, ini, steps_per_period=n)
        assert np.allclose(fast.t, slow.t)
        errs.append(np.max(np.abs(fast.ell - slow.ell)))
    assert errs[0] < 1e-6            # default step: 1.8e-7 m measured (4e-7 relative)
    assert errs[2] < 2e-9            # 6e-10 m measured
    for a, b in zip(errs[:-1], errs[1:]):
        assert 12 < a / b < 20       # fourth order: 16.0-17.3 measured


def test_deterministic():
    p = get_preset("A")
    a = simulate(p, 1.0)
    b = simulate(p, 1.0)
    for name in ("ell", "theta_tip", "x_tip", "y_tip"):
        assert np.array_equal(getattr(a, name), getattr(b, name))


def test_counterphase_start_settles_near_ell_m_minus_at_high_frequency():
    """Section 4: the asymptotic ell_m^- is an excellent estimate of the self-tuned length (System A)."""
    for f in (30.0, 32.0):
        p = get_preset("A").replace(freq=f)
        r = simulate(p, 300 / f)
        a = asymptotics(p.mass, p.bending_stiffness, f, p.u_amp)
        assert r.outcome == "sustained"
        mean = r.ell[-60 * 100:].mean()
        # small-rotation asymptotics (theta ~ 0.2 rad): 0.2 % measured
        assert mean == pytest.approx(a.ell_m_minus, rel=5e-3)
        assert abs(mean - a.ell_m_minus) < abs(mean - a.ell_m_plus)


def test_hold_and_release_starts_on_the_forced_steady_state():
    """The held cantilever's steady state: one period after release the lateral motion repeats."""
    p = get_preset("A").replace(u_amp=2e-4)
    ini = hold_and_release(p, 0.125)
    r = simulate(p, p.period, ini, steps_per_period=400)
    x = r.x_tip
    assert abs(ini.y - 0.125) < 1e-4
    # the release lets gravity act axially; lateral motion stays within 2 % of the held steady state
    assert abs(x[-1] - x[0]) < 0.02 * abs(x).max()


def test_whole_period_continuation_is_seamless():
    """Running 2 x N periods equals running N periods and continuing from the final state."""
    p = get_preset("A")
    full = simulate(p, 40 * p.period)
    half = simulate(p, 20 * p.period)
    rest = simulate(p, 20 * p.period, final_state(half))
    assert rest.ell[-1] == pytest.approx(full.ell[-1], rel=1e-12)


def test_ejection_is_detected():
    p = get_preset("A").replace(rod_length=0.2, u_amp=0.0, zeta=0.0)
    r = simulate(p, 2.0, TipInitialState(0.0, 0.15, 0.0, 2.0))   # thrown upwards at 2 m/s
    assert r.outcome == "ejected"
    assert r.t_event == pytest.approx((2.0 - math.sqrt(4.0 - 2 * 9.81 * 0.05)) / 9.81, rel=1e-4)


def test_hold_and_release_refuses_a_resonant_hold():
    from reduced import ParameterError
    from reduced.asymptotics import asymptotics

    p = get_preset("B")
    a = asymptotics(p.mass, p.bending_stiffness, p.freq, p.u_amp)
    with pytest.raises(ParameterError, match="ell_hold"):
        hold_and_release(p, a.ell_c * 1.0005)
    # at ell_m^- (above resonance) the held response is counter-phase, as on the sustained branch
    ini = hold_and_release(p, a.ell_m_minus)
    assert ini.x < 0


def test_rayleigh_lumping_lateral_frequency_and_limit():
    """lumping='rayleigh': lateral inertia m_L + (33/140) gamma ell, axial inertia and weight m_L + gamma L."""
    p = get_preset("exp130").replace(lumping="rayleigh", gravity=0.0, u_amp=0.0, zeta=0.0)
    ell, x0 = 0.45, 1e-5
    assert p.lateral_mass(ell) == pytest.approx(0.130 + 33 / 140 * 0.067 / 0.8 * ell)
    assert p.axial_mass == pytest.approx(0.197)
    r = simulate(p, 2.0, TipInitialState(x0, math.sqrt(ell ** 2 - x0 ** 2)), steps_per_period=2000,
                 samples_per_period=2000)
    x = r.x_tip
    up = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = r.t[up] - x[up] * (r.t[up + 1] - r.t[up]) / (x[up + 1] - x[up])
    expect = 2 * math.pi * math.sqrt(p.lateral_mass(ell) * ell ** 3 / (3 * p.bending_stiffness))
    assert np.mean(np.diff(tc)) == pytest.approx(expect, rel=1e-6)
    # with a massless rod the split model is the paper's model
    q = get_preset("B")
    a = simulate(q, 2.0)
    b = simulate(q.replace(lumping="rayleigh"), 2.0)
    assert np.array_equal(a.ell, b.ell)


def test_rayleigh_lumping_conserves_energy():
    """The split-mass equations are Lagrange's for T = m_lat(ell) X'^2/2 + m y'^2/2: energy is conserved."""
    p = get_preset("exp130").replace(lumping="rayleigh", zeta=0.0, u_amp=0.0, freq=2.5)
    r = simulate(p, 10.0, TipInitialState(0.08, 0.45), steps_per_period=200, max_step_phase=0.03)
    e = r.extra["energy"]
    assert r.outcome == "sustained" and r.ell.min() < 0.3
    assert np.max(np.abs(e - e[0])) < 1e-6 * abs(e[0])


def test_rayleigh_direct_baseline_has_the_length_dependent_inertia_terms(monkeypatch):
    """lumping='rayleigh' (m_lat = m_L + (33/140) gamma ell): the DOP853 baseline carries the kernel's
    Lagrange terms -m_lat1 ell' X' + m_lat1 X'^2 grad(ell)/2 (grad from the direct solve), so table + RK4
    converges to it as h^4, as for the paper lumping; without the terms it is off by millimetres."""
    p = get_preset("exp130", lumping="rayleigh", freq=2.5)
    assert p.lateral_mass_coefficients[1] > 0.0
    ini = counterphase_initial_state(p)
    slow = simulate_direct(p, p.period, ini, rtol=1e-12, atol=1e-14)
    assert slow.outcome == "sustained"
    errs, fast = [], {}
    for n in (100, 200, 400):
        fast[n] = simulate(p, p.period, ini, steps_per_period=n)
        assert np.allclose(fast[n].t, slow.t)
        errs.append(np.max(np.abs(fast[n].ell - slow.ell)))
    # RK4 error of the default step bounds the agreement: 3.1e-7 m measured (ell; x_tip 2.1e-7 m)
    tol = 1e-6
    assert errs[0] < tol
    assert np.max(np.abs(fast[100].x_tip - slow.x_tip)) < tol
    assert errs[2] < 3e-9            # 1.06e-9 m measured (800 steps: 6e-11 m, the baseline is finer)
    for a, b in zip(errs[:-1], errs[1:]):
        assert 12 < a / b < 20       # fourth order: 17.4, 16.8 measured
    # the same baseline with grad(ell) = 0, i.e. without the m_lat1 velocity terms: 7.9e-3 m measured
    monkeypatch.setattr(dynamics, "_direct_ell_gradient", lambda *args: (0.0, 0.0))
    bare = simulate_direct(p, p.period, ini)
    assert np.max(np.abs(fast[100].ell - bare.ell)) > 1e3 * tol


def test_direct_baseline_continues_from_its_final_state():
    """simulate_direct stores 'initial' and 'final_state' (drive phase included) like simulate: 0.75 + 0.75
    periods (a final phase of 3 pi/2, not a whole period) equal one run of 1.5 periods."""
    p = get_preset("B")
    full = simulate_direct(p, 1.5 * p.period)
    half = simulate_direct(p, 0.75 * p.period)
    assert half.metadata["initial"] == counterphase_initial_state(p).__dict__
    fs = final_state(half)
    assert (fs.x, fs.y, fs.vx, fs.vy) == (half.x_tip[-1], half.y_tip[-1], half.extra["vx_tip"][-1],
                                          half.extra["vy_tip"][-1])
    assert fs.phase == pytest.approx(1.5 * math.pi, abs=1e-12)
    rest = simulate_direct(p, 0.75 * p.period, fs)
    k = len(half.t) - 1
    # DOP853 rtol 1e-10 on differently placed steps: 2.5e-11 m measured over the continued run
    tol = 1e-9
    assert np.max(np.abs(rest.ell - full.ell[k:])) < tol
    assert np.max(np.abs(rest.x_tip - full.x_tip[k:])) < tol


def test_absurd_duration_is_refused_before_allocating():
    """simulate(p, 1e9) would allocate ~2.5e11 samples (terabytes): a ParameterError naming duration and
    its allowed range comes at once instead, from both integrators."""
    p = get_preset("B")
    wall = time.perf_counter()
    for run in (simulate, simulate_direct):
        with pytest.raises(ParameterError, match=r"duration = 1000000000\.0 s .*must lie in \(0, .*\] s"):
            run(p, 1e9)
    assert time.perf_counter() - wall < 1.0       # nothing integrated or allocated (measured ~1 ms)
    # the cap sits at MAX_SAMPLES output samples
    d_max = MAX_SAMPLES / (p.freq * 100)
    dynamics._check_duration(0.999 * d_max, p.freq, 100)
    with pytest.raises(ParameterError, match="duration"):
        dynamics._check_duration(1.001 * d_max, p.freq, 100)
    with pytest.raises(ParameterError, match="duration"):
        simulate_direct(p, -1.0)


def test_family_ell_of_the_reduced_tip_is_its_ell():
    """family_ell(x_tip, y_tip) is the reduced model's own ell map (same table): round-off only."""
    from reduced.dynamics import family_ell
    r = simulate(get_preset("B"), 4.0)
    assert np.abs(family_ell(r.x_tip, r.y_tip) - r.ell).max() < 1e-12


def test_rod_weight_is_the_weight_of_the_tip_model():
    """The tip model weighs m_L + w Delta m: the rod without its weight (w = 0) under 'rayleigh' is the same
    run as the whole rod under gravity g m_L / m (same inertia, same weight), from the start on."""
    from reduced import get_preset as _preset
    p = _preset("exp130", lumping="rayleigh")
    a = simulate(p.replace(rod_weight=0.0), 2.0)
    b = simulate(p.replace(gravity=p.gravity * p.tip_mass / p.mass), 2.0)
    assert a.outcome == b.outcome == "sustained"
    assert np.max(np.abs(a.ell - b.ell)) < 1e-12
    c = simulate(p, 2.0)
    assert np.max(np.abs(a.ell - c.ell)) > 1e-3     # the weight matters: not the same run as w = 1


def test_damper_mass_paper_is_the_paper_damper_under_rayleigh():
    """With damper_mass='paper' the 'rayleigh' rule keeps its inertia and takes the paper's damper
    c(ell) = 2 zeta sqrt(3 m B / ell^3), m = m_L + gamma L, instead of m_lat(ell): over 2 s (ell within
    0.44-0.5 m) it is the rule's damper with zeta scaled by sqrt(m / m_lat(0.45 m)) to a tenth of the
    difference the damper makes."""
    from reduced import get_preset as _preset
    p = _preset("exp130", lumping="rayleigh")
    a = simulate(p, 2.0)
    b = simulate(p.replace(damper_mass="paper"), 2.0)
    c = simulate(p.replace(zeta=p.zeta * math.sqrt(p.mass / p.lateral_mass(0.45))), 2.0)
    # the paper damper is stronger than the rule's by sqrt(m / m_lat) ~ 1.17 at ell ~ 0.45-0.5 m: the runs part
    assert np.max(np.abs(a.ell - b.ell)) > 1e-4
    # and a rule's damper scaled by that ratio at ell = 0.45 m follows the paper damper closely over 2 s
    assert np.max(np.abs(b.ell - c.ell)) < 0.1 * np.max(np.abs(a.ell - b.ell))
