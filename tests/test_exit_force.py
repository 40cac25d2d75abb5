"""The exit drag of reduced.detent and the exit-force fit (reduced.detent.fit_exit_force), each against
something independent: Liouville's formula for the drag's place in the equations, and a reduced run with a
known exit for the fit (the kernel makes the force, the fit must find it)."""
import math

import numpy as np
import pytest
from scipy.integrate import simpson

from reduced import dynamics
from reduced.detent import Detent, fit_exit_force
from reduced.dynamics import TipInitialState, simulate
from reduced.engine import OrbitStart, orbit_tip_state
from reduced.floquet import periodic_orbit
from reduced.parameters import ParameterError, get_preset

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.25)
KNOWN = Detent(ds=0.005, psi=0.7, pp_table=(0.03,) * 4, drag=0.05, drag_theta2=0.1)


#: A drag table shaped as the chain's pulls are (falling to a minimum in theta_L, then rising; larger at the
#: longer row), its rows inside the 2.25 Hz orbit's ell range so that both interpolations act.
TABLE = Detent(ds=0.005, scale=0.0, drag_table=((0.45, ((0.1, 0.18), (0.25, 0.11), (0.4, 0.05), (0.6, 0.08))),
                                                (0.49, ((0.1, 0.20), (0.3, 0.15), (0.45, 0.07)))))


def _periodic_orbit_and_run(det):
    """The light rod's periodic orbit with ``det`` (the settled orbit's guess, the orbit, one period of it
    sampled 400 times)."""
    guess, _ = orbit_tip_state(LIGHT, OrbitStart(settle_periods=600, phase_fraction=0.0))
    r = periodic_orbit(LIGHT, guess, detent=det)
    run = simulate(LIGHT, LIGHT.period, TipInitialState(*r.state), steps_per_period=400, samples_per_period=400,
                   detent=det)
    return guess, r, run


@pytest.mark.parametrize("det", [Detent(ds=0.005, scale=0.0, drag=0.05, drag_theta2=0.1), TABLE],
                         ids=["quadratic", "table"])
def test_the_exit_drag_enters_the_trace_of_the_tip_equations(det):
    """With the drag -D(ell, theta) d ell/dt on the axial force, the trace of the tip equations is
    -c/m_lat - c/m - D (d ell/dy)/m, so det(dP/dz) = exp of its integral over the orbit; D's own dependence on
    the position does not enter the trace. Simpson on 400 samples against the monodromy's central
    differences: ~1e-8 apart; 1e-6 leaves room (a table evaluated at the wrong ell or theta_L is off by
    percents)."""
    guess, r, run = _periodic_orbit_and_run(det)
    m, B = LIGHT.mass, LIGHT.bending_stiffness
    values, slopes, d_alpha, _ = dynamics._table_arrays()
    gy = np.array([dynamics._ell_gradient(x, y, values, slopes, d_alpha)[1] for x, y in zip(run.x_tip, run.y_tip)])
    c = 2.0 * LIGHT.zeta * np.sqrt(3.0 * m * B / run.ell ** 3)
    trace = -2.0 * c / m - det.drag_at(run.theta_tip, run.ell) * gy / m
    assert math.log(abs(np.prod(r.multipliers))) == pytest.approx(simpson(trace, x=run.t), rel=1e-6)
    # and the drag damps: the multipliers' product shrinks against the plain orbit's
    plain = periodic_orbit(LIGHT, guess)
    assert abs(np.prod(r.multipliers)) < abs(np.prod(plain.multipliers))


def test_zero_drag_and_zero_ripple_are_the_paper_model_bit_for_bit():
    a = simulate(LIGHT, 2.0)
    b = simulate(LIGHT, 2.0, detent=Detent(ds=0.005, scale=0.0, drag=0.0, drag_theta2=0.0))
    np.testing.assert_array_equal(a.ell, b.ell)


def test_a_drag_law_below_zero_is_held_at_zero():
    """A passive exit cannot feed energy in: a law d_0 + d_2 theta_L^2 that is negative at every theta_L
    (d_0 = 0, d_2 < 0; unclamped it would pump the orbit) is no drag, the paper model bit for bit."""
    a = simulate(LIGHT, 2.0)
    b = simulate(LIGHT, 2.0, detent=Detent(ds=0.005, scale=0.0, drag=0.0, drag_theta2=-1.0))
    np.testing.assert_array_equal(a.ell, b.ell)


def test_a_drag_table_interpolates_its_points_and_holds_its_ends():
    """Linear in theta_L within a row, linear in ell between rows, held beyond the table's ends: checked at
    the points, at midpoints, and outside, against the numbers written out by hand."""
    assert TABLE.drag_at(0.25, 0.45) == pytest.approx(0.11, abs=1e-15)
    assert TABLE.drag_at(0.5, 0.45) == pytest.approx(0.065, abs=1e-15)           # between 0.05 and 0.08
    assert TABLE.drag_at(0.0, 0.30) == TABLE.drag_at(0.1, 0.45) == pytest.approx(0.18)   # held in theta and ell
    assert TABLE.drag_at(0.9, 0.60) == pytest.approx(0.07)                      # the long row's last point
    # halfway between the rows at theta_L = 0.3: (0.0833 + 0.15) / 2 (the short row at 0.3 rad is 0.11 - 0.06/3)
    assert TABLE.drag_at(-0.3, 0.47) == pytest.approx(0.5 * (0.11 - 0.06 / 3 + 0.15), abs=1e-12)


def test_a_flat_drag_table_is_the_constant_drag_bit_for_bit():
    """A one-row table of one value D everywhere is drag = D (the kernel's two branches agree exactly)."""
    a = simulate(LIGHT, 2.0, detent=Detent(ds=0.005, scale=0.0, drag=0.07))
    b = simulate(LIGHT, 2.0, detent=Detent(ds=0.005, scale=0.0, drag_table=((0.4, ((0.0, 0.07), (3.0, 0.07))),)))
    np.testing.assert_array_equal(a.ell, b.ell)
    c = simulate(LIGHT, 2.0, detent=TABLE)
    assert np.max(np.abs(c.ell - a.ell)) > 1e-5          # and a table that differs makes a different run


def test_a_drag_table_is_checked_on_the_way_in():
    for bad, match in [(((0.4, ((0.1, 0.1),)),), "2 to 8 points"),
                       (((0.4, ((0.3, 0.1), (0.2, 0.1))),), "increasing"),
                       (((0.4, ((0.1, 0.1), (0.2, -0.1))),), r"\[0, 100\]"),
                       (((0.5, ((0.1, 0.1), (0.2, 0.1))), (0.4, ((0.1, 0.1), (0.2, 0.1)))), "rows' ell"),
                       (tuple((0.1 * (k + 1), ((0.1, 0.1), (0.2, 0.1))) for k in range(5)), "at most 4")]:
        with pytest.raises(ParameterError, match=match):
            Detent(drag_table=bad)
    with pytest.raises(ParameterError, match="not both"):
        Detent(drag=0.1, drag_table=((0.4, ((0.1, 0.1), (0.2, 0.1))),))


def _run(detent):
    ini, _ = orbit_tip_state(LIGHT, OrbitStart(phase_fraction=0.25))
    ini = TipInitialState(ini.x, ini.y + 0.003, ini.vx, ini.vy, ini.phase)   # off the orbit: a ringdown
    return simulate(LIGHT, 20.0, ini, samples_per_period=400, steps_per_period=800, detent=detent)


def test_the_fit_finds_a_known_exit_in_a_reduced_run():
    """The kernel's ripple (a = 0.015, psi = 0.7 rad) and drag (0.05 + 0.1 theta^2 N s/m) are found from the
    trajectory alone. Measured: a within 1.2 %, psi within 0.005 rad, drags within 2e-4 relative; the
    bounds leave room for the differentiated velocity (the fit's residual, 2e-4 N)."""
    f = fit_exit_force(_run(KNOWN), LIGHT, 0.005)
    np.testing.assert_allclose(f.amplitude, 0.015, rtol=0.03)
    np.testing.assert_allclose(f.phase, 0.7, atol=0.02)
    assert f.psi == pytest.approx(0.7, abs=0.02)
    assert f.drag == pytest.approx(0.05, rel=0.01)
    assert f.drag_theta2 == pytest.approx(0.1, rel=0.02)
    assert f.residual_rms < 0.02 * f.force_rms
    d = f.detent()
    assert d.drag == f.drag and d.psi == f.psi and d.pp_table == tuple(2 * a for a in f.amplitude)


def test_the_fit_finds_nothing_in_the_plain_model():
    """No extension: every term is the differentiation's noise, under 1/15 of the known exit's."""
    f = fit_exit_force(_run(None), LIGHT, 0.005)
    assert max(f.amplitude) < 1e-3
    assert abs(f.drag) < 1e-3 and abs(f.drag_theta2) < 5e-3


def test_bad_fit_inputs_are_refused():
    r = _run(None)
    with pytest.raises(ParameterError, match="ds"):
        fit_exit_force(r, LIGHT, 0.0)
    with pytest.raises(ParameterError, match="lumping"):
        fit_exit_force(r, LIGHT.replace(lumping="rayleigh"), 0.005)
    with pytest.raises(ParameterError, match="samples"):
        fit_exit_force(r, LIGHT, 0.005, skip=19.9)
    with pytest.raises(ParameterError, match="skip"):
        fit_exit_force(r, LIGHT, 0.005, skip=-1.0)
    with pytest.raises(ParameterError, match="drag"):
        Detent(drag=-0.1)
    with pytest.raises(ParameterError, match="drag_theta2"):
        Detent(drag_theta2=math.inf)


def test_the_exit_force_task_runs_an_engine_from_the_ringdown_start():
    """reduced.tasks.exit_force on the reduced engine with the known exit: the row carries the fit, and the
    fit finds the kernel's psi and drag (same bounds as above)."""
    from reduced.engine import ReducedEngine
    from reduced.tasks import exit_force

    out = exit_force(ReducedEngine(samples_per_period=400, steps_per_period=800, detent=KNOWN), LIGHT, 20.0, 0.005,
                     label="known")
    row = out["row"]
    assert row["outcome"] == "sustained" and row["label"] == "known" and row["engine"] == "reduced"
    assert row["psi"] == pytest.approx(0.7, abs=0.02) and row["drag"] == pytest.approx(0.05, rel=0.01)
    assert len(out["fit"]["profile"]) == 24 and out["fit"]["samples"] == row["samples"]
    from reduced.detent import ExitForceFit
    assert ExitForceFit.from_dict(out["fit"]).to_dict() == out["fit"]      # what a store reads back


def test_the_chains_exit_has_a_cell_ripple_and_the_flare_explains_part_of_its_force():
    """The N = 80 chain (ds = 10 mm, h = 1e-4 s), 4 s from the ringdown start: its tip feels a cell ripple
    the reduced model has not (measured 2.7-3.5 % of M^2/(2B) in the upper quartiles of |theta_L|, 20x its
    standard error; the plain model's is under 0.02 %, test above), and the flare extension takes part of the
    residual force away (measured rms 0.098 N against 0.117 N with the sharp exit)."""
    from mjsim.engine import MujocoEngine
    from reduced.engine import EngineState
    from reduced.flare import Flare

    ini, _ = orbit_tip_state(LIGHT, OrbitStart(phase_fraction=0.25))
    start = EngineState("reduced", 0.0, ini.phase, ini.x, ini.y + 0.003, ini.vx, ini.vy, LIGHT)
    res = MujocoEngine(n_segments=80, timestep=1e-4, samples_per_period=400).run(LIGHT, 4.0, start)
    assert res.outcome == "sustained"
    flare = fit_exit_force(res, LIGHT, 0.01, flare=Flare(), skip=1.0)
    sharp = fit_exit_force(res, LIGHT, 0.01, skip=1.0)
    assert min(flare.amplitude[2:]) > 0.01
    assert all(a > 10 * e for a, e in zip(flare.amplitude[2:], flare.amplitude_error[2:]))
    assert flare.force_rms < 0.95 * sharp.force_rms


#: The baseline chain's fitted exit drag (5 mm band, h = 5e-5 s, contact time constant 2e-4 s, 2.25 Hz;
#: benchmarks/bench_dynamic_detent.txt): -(drag + drag_theta2 theta_L^2) ell' [N].
CHAIN_DRAG = dict(drag=0.100, drag_theta2=-0.367)


def test_the_measured_exit_drag_destabilises_the_modulation_pair_and_lowers_the_edge():
    """An axial drag at the exit makes the orbit's slow modulation less stable (benchmarks/bench_exit_drag.txt):
    the constant term alone takes |mu| at 2.5 Hz from 0.991 past 1 (measured 1.003), the fitted drag to 0.997
    (the chain's mean over hinge phases: 1.000); and protocol (ii) up from 2.5 Hz loses the rod at 3.1 Hz
    instead of 3.65 Hz. Bounds: half the measured shifts, so a drag of the wrong sign or none fails."""
    from reduced.engine import ReducedEngine
    from reduced.flare import Flare
    from reduced.floquet import floquet_scan
    from reduced.sweep import frequency_protocol

    p = LIGHT.replace(freq=2.5)
    mods = {}
    for name, det in (("none", None), ("drag", Detent(scale=0.0, **CHAIN_DRAG)),
                      ("constant", Detent(scale=0.0, drag=CHAIN_DRAG["drag"]))):
        scan = floquet_scan(p, [2.0, 2.25, 2.5], flare=Flare(), detent=det)
        assert scan[-1].freq == 2.5
        mods[name] = scan[-1].modulation()[0]
    assert mods["none"] < 0.992
    assert mods["drag"] - mods["none"] > 0.5 * (0.9969 - 0.9909)
    assert mods["constant"] - mods["none"] > 0.5 * (1.003 - 0.9909)

    def edge(det):
        r = frequency_protocol(p, 4.0, initial=OrbitStart(), progress=False,
                               engine=ReducedEngine(flare=Flare(), detent=det))
        return r.critical_value

    plain, dragged = edge(None), edge(Detent(scale=0.0, **CHAIN_DRAG))
    assert plain >= 3.6 and plain - dragged > 0.5 * (3.65 - 3.1)


def test_the_fit_reports_what_it_leaves_by_frequency_and_feeds_it_back_as_tones():
    """A prescribed axial force of 0.02 N rms in 4-10 Hz (64 tones, reduced.detent.broadband) is no term of
    the fit, so it is what the fit leaves: the 4-10 Hz band's rms recovers it (measured 0.0201 N; 10 %
    leaves room for what the fit's terms absorb of the response). The other bands stay under 0.15 of it
    (measured 0.0025 N in 1.5-4 Hz: the window's leakage of the tones at the band's 4 Hz edge, 1.6 % of the
    power), and residual_tones turns the bands below 25 Hz back into tones with the same rms. The series
    behind the fit (exit_force_series) is the prescribed force sample by sample: correlation 0.9935 measured,
    0.98 required (the response the fit's terms absorb is what keeps it from 1)."""
    from reduced.detent import RESIDUAL_BANDS, ExitForceFit, broadband, exit_force_series

    tones = broadband(0.02, 4.0, 10.0, 64, seed=3)
    run = _run(Detent(ds=0.005, scale=0.0, tones=tones))
    f = fit_exit_force(run, LIGHT, 0.005)
    s = exit_force_series(run, LIGHT, 0.005)
    prescribed = sum(a * np.sin(2 * np.pi * freq * s.t + ph) for a, freq, ph in tones)
    arrays = (s.t, s.ell, s.ell_dot, s.theta_tip, s.configurational_force, s.residual, s.left)
    assert {a.size for a in arrays} == {f.samples}
    assert np.sqrt(np.mean(s.residual ** 2)) == pytest.approx(f.force_rms, rel=1e-12)   # before the fit
    assert np.std(s.left) < np.std(s.residual)
    assert np.corrcoef(prescribed, s.left)[0, 1] > 0.98
    rms = {(lo, hi): r for lo, hi, r in f.residual_bands}
    assert [b[:2] for b in f.residual_bands][:-1] == [b for b in RESIDUAL_BANDS][:-1]
    assert rms[(4.0, 10.0)] == pytest.approx(0.02, rel=0.1)
    assert max(r for band, r in rms.items() if band != (4.0, 10.0)) < 0.003
    fed = f.residual_tones(below=25.0, seed=1)
    assert len(fed) == 4 * 64 and max(freq for _, freq, _ in fed) <= 25.0
    band = [a for a, _, _ in fed[2 * 64:3 * 64]]                    # the third band's tones, 4-10 Hz
    assert math.sqrt(sum(a * a for a in band) / 2.0) == pytest.approx(rms[(4.0, 10.0)], rel=1e-12)
    assert ExitForceFit.from_dict(f.to_dict()) == f
    old = {k: v for k, v in f.to_dict().items() if k != "residual_bands"}       # a fit stored before the bands
    with pytest.raises(ParameterError, match="residual_bands"):
        ExitForceFit.from_dict(old).residual_tones()


def test_the_bending_rate_damping_dissipates_c_theta_rate_squared():
    """Undriven and undamped (u_amp = 0, zeta = 0), the rod's energy falls by exactly the integral of
    C theta_L'^2 over a free swing (theta_L' from the samples). Measured: 5e-4 apart, as far as the plain
    run's own energy drift (9e-7 J of 1.7e-3 J) and the differentiated theta_L allow; 3e-3. Without it the
    energy is conserved to that drift."""
    C = 2e-4                                                   # [N m s]
    p = LIGHT.replace(zeta=0.0, u_amp=0.0)
    ini, _ = orbit_tip_state(LIGHT, OrbitStart(phase_fraction=0.25))
    drop = {}
    for c in (0.0, C):
        r = simulate(p, 0.3, ini, samples_per_period=4000, steps_per_period=8000,
                     detent=Detent(scale=0.0, theta_rate_damping=c))
        assert r.outcome == "sustained"
        z = np.column_stack([r.x_tip, r.y_tip, r.extra["vx_tip"], r.extra["vy_tip"]])
        e = dynamics.energy(p, r.t, z, r.ell)
        drop[c] = (e[0] - e[-1], simpson(c * np.gradient(r.theta_tip, r.t, edge_order=2) ** 2, x=r.t))
    assert abs(drop[0.0][0]) < 2e-6
    assert drop[C][0] == pytest.approx(drop[C][1], rel=3e-3)
    assert drop[C][1] > 1e-3                                   # the swing turns the tip: something to dissipate


def test_the_bending_rate_damping_enters_the_trace_as_c_theta_alpha_squared():
    """-C theta_L' grad theta_L adds -C theta_alpha^2 (alpha_x^2 / m_lat + alpha_y^2 / m) to the trace of the
    tip equations (paper lumping: m_lat = m); Liouville's formula against the monodromy as for the drag
    (1e-6: the drag's test measured ~1e-8; the term moves the log of the product by ~1e-2)."""
    det = Detent(ds=0.005, scale=0.0, theta_rate_damping=3e-4)
    guess, r, run = _periodic_orbit_and_run(det)
    m, B = LIGHT.mass, LIGHT.bending_stiffness
    values, slopes, d_alpha, _ = dynamics._table_arrays()
    alpha = np.arctan2(np.abs(run.x_tip), run.y_tip)
    r2 = run.x_tip ** 2 + run.y_tip ** 2
    th_a = np.array([dynamics._hermite_slope(values, slopes, d_alpha, *dynamics._cell(a, d_alpha, values.shape[0]), 3)
                     for a in alpha])
    c = 2.0 * LIGHT.zeta * np.sqrt(3.0 * m * B / run.ell ** 3)
    trace = -2.0 * c / m - 3e-4 * th_a ** 2 * (run.y_tip ** 2 + run.x_tip ** 2) / r2 ** 2 / m
    assert math.log(abs(np.prod(r.multipliers))) == pytest.approx(simpson(trace, x=run.t), rel=1e-6)
    plain = periodic_orbit(LIGHT, guess)
    assert abs(np.prod(r.multipliers)) < abs(np.prod(plain.multipliers))


def test_zero_bending_rate_damping_is_the_paper_model_and_stays_out_of_records():
    a = simulate(LIGHT, 2.0)
    b = simulate(LIGHT, 2.0, detent=Detent(ds=0.005, scale=0.0, theta_rate_damping=0.0))
    np.testing.assert_array_equal(a.ell, b.ell)
    assert "theta_rate_damping" not in Detent().to_dict()
    assert Detent(theta_rate_damping=1e-5).to_dict()["theta_rate_damping"] == 1e-5
    with pytest.raises(ParameterError, match="theta_rate_damping"):
        Detent(theta_rate_damping=-1e-5)


def test_the_bending_rate_force_is_minus_c_theta_rate_times_the_gradient_of_signed_theta():
    """-C theta_L' grad theta_L against central differences of the signed theta_L(x, y) of the family
    (observables' theta_tip), on both sides of the axis: agree to 1e-6 relative (measured ~1e-8; the differences'
    step 1e-7 m against the table's smooth Hermite cells)."""
    values, slopes, d_alpha, _ = dynamics._table_arrays()
    C = 2e-5
    theta = lambda x, y: dynamics.observables(LIGHT, np.array([[x, y, 0.0, 0.0]]), np.array([0.4]))[0][0]
    rng = np.random.default_rng(3)
    for _ in range(20):
        alpha = rng.uniform(-1.2, 1.2)
        r = rng.uniform(0.3, 0.5)
        z = np.array([r * math.sin(alpha), r * math.cos(alpha), rng.normal(0, 0.5), rng.normal(0, 0.3)])
        e = 1e-7
        gx = (theta(z[0] + e, z[1]) - theta(z[0] - e, z[1])) / (2 * e)
        gy = (theta(z[0], z[1] + e) - theta(z[0], z[1] - e)) / (2 * e)
        rate = gx * z[2] + gy * z[3]
        fx, fy = dynamics._theta_rate_force(z, C, values, slopes, d_alpha)
        np.testing.assert_allclose([fx, fy], [-C * rate * gx, -C * rate * gy], rtol=1e-6, atol=1e-12 * C)


def test_the_slow_band_regression_finds_a_lagged_force_and_none_where_the_exit_is_instantaneous():
    """Positive control: a series whose residual holds -k dell - c d ell/dt of a slow (0.16 turns per period)
    motion, under the orbit's f and 2f swings, f and 2f forces and noise (only whole periods average them out), gives k and c back within 3 of its own errors, and those
    errors are under 5 % of them. Null control: a reduced ringdown with an instantaneous exit drag (KNOWN) goes
    through the fit and leaves no slow drag: |c| < 1e-3 N s/m, a fiftieth of the drag the fit removed
    (measured -1.6e-4 +- 2.8e-4)."""
    from reduced.detent import ExitForceSeries, exit_force_series, slow_force

    f, n_per = 2.75, 400
    t = np.arange(60 * n_per) / (f * n_per)
    w, ws = 2 * np.pi * f, 2 * np.pi * 0.16 * f
    slow, slow_rate = 5e-3 * np.cos(ws * t), -5e-3 * ws * np.sin(ws * t)
    ell = 0.46 + 0.01 * np.cos(2 * w * t) + 0.004 * np.cos(w * t) + slow      # the orbit's f and 2f swings
    rate = -0.02 * w * np.sin(2 * w * t) - 0.004 * w * np.sin(w * t) + slow_rate
    k, c = 0.8, -0.012                                          # [N/m], [N s/m]: c < 0 feeds the slow motion
    rng = np.random.default_rng(2)
    left = (-k * slow - c * slow_rate + 0.05 * np.sin(2 * w * t + 0.4) + 0.03 * np.sin(w * t + 1.1)
            + 2e-4 * rng.standard_normal(t.size))
    z = np.zeros_like(t)
    s = ExitForceSeries(t=t, ell=ell, ell_dot=rate, theta_tip=z, configurational_force=z, residual=left, left=left,
                        freq=f, ds=0.005)
    r = slow_force(s)
    assert r.periods == 59
    assert abs(r.stiffness - k) < 3 * r.stiffness_error < 0.05 * k
    assert abs(r.drag - c) < 3 * r.drag_error < 0.05 * abs(c)
    null = slow_force(exit_force_series(_run(KNOWN), LIGHT, 0.005))
    assert abs(null.drag) < 1e-3 and null.ell_rate_rms > 1e-3
    with pytest.raises(ParameterError, match="whole periods"):
        slow_force(ExitForceSeries(t=t[:10 * n_per], ell=ell[:10 * n_per], ell_dot=rate[:10 * n_per], theta_tip=z[:10 * n_per],
                                   configurational_force=z[:10 * n_per], residual=left[:10 * n_per],
                                   left=left[:10 * n_per], freq=f, ds=0.005))


def test_the_cell_ripple_is_trace_free_and_trades_damping_between_the_pairs():
    """The ripple is a force of the tip's position alone, so it leaves the trace of the tip equations (-2c/m)
    and with it the product of the multipliers as Liouville's formula gives it for its own orbit. Measured
    2.2e-5 apart, bound 1e-4: the monodromy's central differences err by h^2 times the ripple's curvature
    ((2 pi / ds)^2; a step ten times smaller brings it to 1e-6), where the smooth drag's test holds 1e-6. The
    ripple still moves the pairs: the modulation pair's modulus goes from 0.990 to 1.678 (the 1.5 % ripple at
    psi = 0.7 rad makes the orbit unstable) while the product stays within 1e-3 of the plain orbit's (the
    orbits' ell paths differ by the ripple's displacement): what one pair loses in damping the other gains."""
    ripple = Detent(ds=0.005, psi=0.7, pp_table=(0.03,) * 4)
    guess, r, run = _periodic_orbit_and_run(ripple)
    m, B = LIGHT.mass, LIGHT.bending_stiffness
    c = 2.0 * LIGHT.zeta * np.sqrt(3.0 * m * B / run.ell ** 3)
    assert math.log(abs(np.prod(r.multipliers))) == pytest.approx(simpson(-2.0 * c / m, x=run.t), rel=1e-4)
    plain = periodic_orbit(LIGHT, guess)
    assert abs(np.prod(r.multipliers)) == pytest.approx(abs(np.prod(plain.multipliers)), rel=1e-3)
    assert r.modulation()[0] > 1.5 and plain.modulation()[0] < 1.0
    assert (r.modulation()[0] - plain.modulation()[0]) * (r.axial()[0] - plain.axial()[0]) < 0
