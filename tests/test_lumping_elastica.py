"""lumping='elastica': the rod's inertia under the reduced model's own kinematics (reduced.lumping).

Validation against theory: in the small-deflection limit the derived lateral mass is Rayleigh's
(33/140) gamma ell of the cubic cantilever shape, the sleeve coupling its int phi = 3/8 gamma ell and the
axial mass the whole rod gamma L; the closed-form integrals agree with an independent quadrature of the
material-point velocities of ``elastica.rod_velocity``; Lagrange's equations conserve energy; the
exp130 run at 2.5 Hz reproduces the value recorded by benchmarks/bench_lumping_elastica.py.
"""
import math

import numpy as np
import pytest

from reduced import ParameterError, elastica, get_preset, lumping
from reduced.detent import Detent
from reduced.dynamics import TipInitialState, initial_from_ell_theta, simulate, simulate_direct
from reduced.engine import OrbitStart, ReducedEngine
from reduced.parameters import RAYLEIGH_FACTOR
from reduced.tasks import height

EXP130 = get_preset("exp130")

#: Relative departure of M_rod,xx from 33/140 gamma ell at theta_L = 0.01 rad: the O(theta_L^2) correction,
#: measured 3.8e-4 (2.2 theta_L^2 from the shape's G_xx, 1.6 theta_L^2 from the rod sliding in the sleeve,
#: (L - ell)(d ell/dx)^2); the bound leaves a factor 2.6 and still fails for any other constant (1/4 or
#: 0.23, the nearest other lumpings, are 6e-2 and 2e-2 away). The drive and axial terms depart by 6e-5.
SMALL_THETA, SMALL_TOL = 0.01, 1e-3
#: Closed forms (five-point differences in the family parameter, Gauss-Legendre in xi) against central
#: differences of rod_shape along the tip velocity (step 1e-7 m), relative to gamma L: measured <= 5e-10,
#: the rounding of the second (each tip_state is a root solve to 1e-15, divided by the 1e-7 m step).
DIFFERENCE_TOL = 1e-8
#: ell_mean [m] of exp130 at 2.5 Hz under 'elastica' as benchmarks/bench_lumping_elastica.txt records it
#: (OrbitStart, 40 s, last 60 periods). The orbit is periodic (Poincare spread 4e-10 m), so the run
#: reproduces it to ~1e-10 m on one machine; 1e-5 m leaves room for other compilers' rounding and is 5 to
#: 300 times below the terms of the derivation in bench section 4 (the u_g'^2 force, 2e-4 m; the drive
#: coupling, 1.5e-4 m; the mass matrix, 3e-3 to 1.2e-2 m; the rod's weight, 1.4e-3 m), all but the
#: large-deflection change of the drive coupling (< 5e-5 m).
ELL_MEAN_2_5HZ, ELL_TOL = 0.491167, 1e-5


def test_small_deflection_limit_is_rayleigh():
    """theta_L -> 0: M_rod,xx -> 33/140 gamma ell, p_rod,x -> 3/8 gamma ell, M_rod,yy -> gamma L, and the
    approach is quadratic (twice theta_L gives four times the departure)."""
    ell = 0.5
    dev = []
    for theta in (SMALL_THETA, 2 * SMALL_THETA):
        x, y = elastica.state_from_ell_theta(ell, theta)
        ri = lumping.rod_inertia(EXP130, x, y)
        assert ri.ell == pytest.approx(ell, rel=1e-12)
        rayleigh = RAYLEIGH_FACTOR * EXP130.rod_density * ell
        assert ri.rayleigh_delta_mass == pytest.approx(rayleigh)
        dev.append(ri.lateral_delta_mass / rayleigh - 1.0)
        assert abs(dev[-1]) < 4 * SMALL_TOL
        assert ri.drive_coupling[0] == pytest.approx(3 / 8 * EXP130.rod_density * ell, rel=4 * SMALL_TOL)
        assert ri.mass_matrix[1, 1] == pytest.approx(EXP130.rod_mass, rel=4 * SMALL_TOL)
    assert 0.0 < dev[0] < SMALL_TOL
    assert dev[1] / dev[0] == pytest.approx(4.0, rel=0.05)
    # extrapolated to theta_L = 0 the lateral mass is 33/140 to 1e-6
    assert abs((4 * dev[0] - dev[1]) / 3) < 1e-6
    # the table holds the exact limit at alpha = 0
    c, _ = lumping._columns_at(np.array([0.0]), np.array([ell]))
    for name, value in lumping.SMALL_DEFLECTION.items():
        assert c[name][0] == pytest.approx(value, abs=1e-12)


@pytest.mark.parametrize("theta", [0.3, -0.6, 1.0])
def test_closed_forms_match_material_point_velocities(theta):
    """M_rod and p_rod from the closed forms = an independent quadrature of rod_velocity (both sides of x)."""
    x, y = elastica.state_from_ell_theta(0.48, theta)
    ri = lumping.rod_inertia(EXP130, x, y)
    M, p = lumping.rod_inertia_by_differences(EXP130, x, y)
    scale = EXP130.rod_mass
    assert np.max(np.abs(ri.mass_matrix - M)) < DIFFERENCE_TOL * scale
    assert np.max(np.abs(ri.drive_coupling - p)) < DIFFERENCE_TOL * scale
    assert np.sign(ri.mass_matrix[0, 1]) == np.sign(theta)     # the mirror: cross term odd in x
    # the table the kernel reads agrees with the closed forms
    c, ell = lumping._columns_at(np.array([x]), np.array([y]))
    gam, L = EXP130.rod_density, EXP130.rod_length
    Mxx = gam * (ell[0] * c["G_xx"][0] + (L - ell[0]) * c["g_x"][0] ** 2)
    assert Mxx == pytest.approx(ri.mass_matrix[0, 0], rel=1e-9)


def test_orbit_mass_on_a_small_swing_at_fixed_length_is_rayleigh():
    """A tip swinging on its fixed-ell arc (theta_L = 0.01 sin(omega t)): all of its kinetic energy is swing,
    nothing slides, and the swing mass is 33/140 gamma ell (to the O(theta_L^2) correction of SMALL_TOL)."""
    ell, omega = 0.5, 2 * math.pi * 2.5
    t = np.arange(400) / 400 / 2.5
    h = 1e-6

    def tip(tt):
        return np.array([elastica.state_from_ell_theta(ell, 0.01 * math.sin(omega * s)) for s in tt]).T

    x, y = tip(t)
    vx, vy = (tip(t + h) - tip(t - h)) / (2 * h)
    o = lumping.orbit_mass(EXP130.replace(freq=2.5), t, x, y, vx, vy)
    rayleigh = RAYLEIGH_FACTOR * EXP130.rod_density * ell
    assert o.swing_rayleigh == pytest.approx(rayleigh, rel=1e-9)
    assert o.swing_delta_mass == pytest.approx(rayleigh, rel=SMALL_TOL)
    assert o.swing_energy_share == pytest.approx(1.0, abs=1e-8)
    assert o.sliding_speed_rms < 1e-8
    assert o.ell_mean == pytest.approx(ell, rel=1e-9)


@pytest.mark.parametrize("rod_weight", [1.0, 0.3])
def test_elastica_lagrangian_conserves_energy(rod_weight):
    """zeta = 0, u_amp = 0: T(q, q') with the configuration-dependent M(q) + bending + tip and rod weight is a
    first integral of the kernel (RK4 error ~h^4: measured 1.4e-9 relative at 400 steps per period). With
    rod_weight = 0.3 the kernel's rod weight and the energy's V_rod must scale together (a kernel that
    kept the whole weight drifts by ~1e-2 of the energy)."""
    p = EXP130.replace(lumping="elastica", zeta=0.0, u_amp=0.0, rod_weight=rod_weight)
    ini = initial_from_ell_theta(0.45, 0.6)
    r = simulate(p, 2.0, TipInitialState(ini.x, ini.y, 0.3, 0.5), steps_per_period=400)
    e = r.extra["energy"]
    assert r.outcome == "sustained" and np.ptp(r.ell) > 0.1 and np.max(np.abs(r.theta_tip)) > 0.6
    assert np.max(np.abs(e - e[0])) < 1e-8 * abs(e[0])


def test_small_oscillation_frequency_and_massless_limit():
    """About the straight rod the lateral frequency is Rayleigh's sqrt(3B/((m_L + 33/140 gamma ell) ell^3));
    with a massless rod 'elastica' integrates the paper's equations (another kernel: equal to rounding)."""
    p = EXP130.replace(lumping="elastica", gravity=0.0, u_amp=0.0, zeta=0.0)
    ell, x0 = 0.45, 1e-5
    r = simulate(p, 2.0, TipInitialState(x0, math.sqrt(ell ** 2 - x0 ** 2)), steps_per_period=2000,
                 samples_per_period=2000)
    x = r.x_tip
    up = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = r.t[up] - x[up] * (r.t[up + 1] - r.t[up]) / (x[up + 1] - x[up])
    expect = 2 * math.pi * math.sqrt(p.lateral_mass(ell) * ell ** 3 / (3 * p.bending_stiffness))
    assert np.mean(np.diff(tc)) == pytest.approx(expect, rel=1e-6)
    q = get_preset("B")
    a = simulate(q, 2.0)
    b = simulate(q.replace(lumping="elastica", rod_mass=0.0), 2.0)
    assert b.outcome == a.outcome == "sustained"
    assert np.max(np.abs(a.ell - b.ell)) < 1e-12     # measured 9e-16 m


def test_elastica_option_validates_its_inputs():
    p = EXP130.replace(lumping="elastica")
    assert p.mass == pytest.approx(0.197) and p.axial_mass == pytest.approx(0.197)
    assert p.lateral_mass(0.5) == pytest.approx(0.130 + RAYLEIGH_FACTOR * 0.067 / 0.8 * 0.5)
    with pytest.raises(ParameterError, match="tip_mass must be > 0 with lumping='elastica'"):
        EXP130.replace(lumping="elastica", tip_mass=0.0)
    with pytest.raises(ParameterError, match="lumping = 'elastic' is not one of .*'elastica'"):
        EXP130.replace(lumping="elastic")
    with pytest.raises(ParameterError, match="detent and flare are not implemented with lumping='elastica'"):
        simulate(p, 0.1, detent=Detent(ds=0.01))
    with pytest.raises(ParameterError, match="lumping='elastica' has no direct baseline"):
        simulate_direct(p, 0.1)


def test_exp130_sustained_at_2_5_hz_at_the_benchmarked_height():
    """The cross-check's height run (OrbitStart, 40 s, last 60 periods) under 'elastica' for exp130 at 2.5 Hz
    is sustained and periodic at the benchmark's ell_mean (chain 0.4936 m: -0.49 %; rayleigh 0.4843 m)."""
    row = height(ReducedEngine(), EXP130.replace(freq=2.5, lumping="elastica"), OrbitStart(), 40.0, 60)["row"]
    assert row["outcome"] == "sustained" and row["regime"] == "P"
    assert row["ell_mean"] == pytest.approx(ELL_MEAN_2_5HZ, abs=ELL_TOL)
