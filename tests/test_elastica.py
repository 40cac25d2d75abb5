"""Closed forms of the configurational elastica against independent solutions."""
import math

import numpy as np
import pytest

from reduced import elastica as el

B = 1.4363
#: closed forms vs a DOP853 shooting solution at rtol 1e-13: the issue asks for 1e-8 relative.
SHOOT_RTOL = 1e-8
THETAS = [0.01, 0.1, 0.3, 0.6, 1.0, 1.5, 2.2, 2.8]


@pytest.mark.parametrize("theta", THETAS)
def test_closed_forms_match_shooting(theta):
    ell = 0.4
    x, y = el.state_from_ell_theta(ell, theta)
    st = el.tip_state(x, y, B)
    assert st.ell == pytest.approx(ell, rel=1e-12)
    sh = el.shoot(st.ell, st.force_x, st.force_y, B, st.moment)
    assert abs(sh["x_tip"] - x) < SHOOT_RTOL * ell
    assert abs(sh["y_tip"] - y) < SHOOT_RTOL * ell
    assert sh["theta_tip"] == pytest.approx(theta, rel=SHOOT_RTOL)
    assert sh["moment"] == pytest.approx(st.moment, rel=SHOOT_RTOL)


@pytest.mark.parametrize("theta", THETAS)
def test_configurational_balance_and_perpendicular_tip_force(theta):
    x, y = el.state_from_ell_theta(0.3, theta)
    st = el.tip_state(x, y, B)
    # N_y = -M^2/(2B) (Eq. interfacial) and M = N_x y_L - N_y x_L
    assert st.force_y == pytest.approx(-st.moment ** 2 / (2 * B), rel=1e-12)
    assert st.moment == pytest.approx(st.force_x * y - st.force_y * x, rel=1e-12)
    # the tip force is perpendicular to the tip tangent (sin theta_L, cos theta_L)
    R = math.hypot(st.force_x, st.force_y)
    assert abs(st.force_x * math.sin(st.theta_tip) + st.force_y * math.cos(st.theta_tip)) < 1e-12 * R


@pytest.mark.parametrize("theta", [0.05, 0.4, 1.2, 2.0])
def test_direct_solve_of_the_papers_algebraic_system_agrees(theta):
    """The general-modulus solve (no k^2 = 1/2 assumed) lands on the same state, with k^2 = 1/2."""
    x, y = el.state_from_ell_theta(0.45, -theta)
    st = el.tip_state(x, y, B)
    d, (ell, th, be) = el.solve_tip_direct(x, y, B)
    assert d.ell == pytest.approx(st.ell, rel=1e-10)
    assert d.theta_tip == pytest.approx(st.theta_tip, rel=1e-9)
    assert d.force_x == pytest.approx(st.force_x, rel=1e-8)
    assert math.sin(0.5 * (th + be)) ** 2 == pytest.approx(0.5, rel=1e-10)


def test_small_rotation_limits():
    ell, theta = 0.4, 1e-3
    x, y = el.state_from_ell_theta(ell, theta)
    st = el.tip_state(x, y, B)
    # second-order expansions of section 3.2; relative error O(theta^2) ~ 1e-6
    assert x == pytest.approx(2.0 / 3.0 * ell * theta, rel=1e-5)
    assert y == pytest.approx(ell * (1 - 4.0 / 15.0 * theta ** 2), rel=1e-9)
    assert st.moment == pytest.approx(2 * B * theta / ell, rel=1e-5)
    assert st.force_x / x == pytest.approx(3 * B / ell ** 3, rel=1e-5)   # lateral stiffness


def test_force_is_the_gradient_of_the_bending_energy():
    """The reduced model is a point mass in the potential U(r) + m g y: N = grad U."""
    for x, y in [(0.02, 0.4), (0.12, 0.3), (0.25, 0.05), (-0.1, 0.35)]:
        st = el.tip_state(x, y, B)
        h = 1e-6
        ux = (el.tip_state(x + h, y, B).energy - el.tip_state(x - h, y, B).energy) / (2 * h)
        uy = (el.tip_state(x, y + h, B).energy - el.tip_state(x, y - h, B).energy) / (2 * h)
        # central differences with h = 1e-6 m on O(1) energies: ~1e-8 relative
        assert ux == pytest.approx(st.force_x, rel=1e-7)
        assert uy == pytest.approx(st.force_y, rel=1e-7)


def test_table_matches_exact_states():
    from reduced.dynamics import _force, _table_arrays

    v, s, d, am = _table_arrays()
    for x, y in [(1e-3, 0.4), (0.05, 0.4), (0.2, 0.2), (0.3, 0.02), (-0.08, 0.3)]:
        st = el.tip_state(x, y, B)
        nx, ny, ell, status = _force(x, y, B, v, s, d, am)
        assert status == 0
        # cubic Hermite on 4097 nodes of smooth functions: ~1e-12 measured (9e-12 worst of 300 random)
        assert nx == pytest.approx(st.force_x, rel=1e-10)
        assert ny == pytest.approx(st.force_y, rel=1e-10, abs=1e-12)
        assert ell == pytest.approx(st.ell, rel=1e-12)


def test_rod_shape_is_consistent():
    x, y = el.state_from_ell_theta(0.4, 0.9)
    sh = el.rod_shape(x, y, B, n=2001)
    assert sh["x"][-1] == pytest.approx(x, abs=1e-12) and sh["y"][-1] == pytest.approx(y, abs=1e-12)
    assert sh["theta"][0] == pytest.approx(0.0, abs=1e-12) and sh["theta"][-1] == pytest.approx(0.9, rel=1e-12)
    # inextensible: the polyline length equals ell; tangent = (sin theta, cos theta)
    seg = np.hypot(np.diff(sh["x"]), np.diff(sh["y"]))
    assert seg.sum() == pytest.approx(0.4, rel=1e-6)
    dx = np.gradient(sh["x"], sh["s"])
    assert np.max(np.abs(dx - np.sin(sh["theta"]))[1:-1]) < 1e-6
    # curvature vanishes at the free end and equals M/B at the exit
    st = el.tip_state(x, y, B)
    assert sh["curvature"][0] == pytest.approx(st.moment / B, rel=1e-10)
    assert abs(sh["curvature"][-1]) < 1e-6


def test_rod_velocity_tip_and_sliding():
    x, y = el.state_from_ell_theta(0.4, 0.5)
    vx, vy, ell_dot = el.rod_velocity(x, y, 0.3, -0.2, [0.0, 0.1, 0.39])
    assert vx[0] == pytest.approx(0.3, rel=1e-6) and vy[0] == pytest.approx(-0.2, rel=1e-6)
    # the material point at the exit moves along the sleeve axis at the sliding speed
    vxe, vye, _ = el.rod_velocity(x, y, 0.3, -0.2, [el.tip_state(x, y, B).ell])
    assert abs(vxe[0]) < 1e-5 and vye[0] == pytest.approx(ell_dot, rel=1e-5)


def _printed_balance_residual(theta):
    """Relative residual of the paper's printed Eq. (oss_elastica2) on an exact configurational state.

    The printed closed forms (elasticaintegration) reproduce our tip position only with the opposite sign
    of beta to the one in N_x = R sin beta (beta_p = -beta); with +beta, sigma is undefined (|arg| > 1).
    """
    from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

    x, y = el.state_from_ell_theta(0.4, theta)
    st = el.tip_state(x, y, B)
    bp = -st.beta
    k = math.sin((st.theta_tip - bp) / 2)
    m = k * k
    sig = -math.asin(math.sin(bp / 2) / k)
    D = ellipk(m) - ellipkinc(sig, m)
    dE = ellipe(m) - ellipeinc(sig, m)
    A1, A2 = -1 + 2 * dE / D, -2 * k * math.cos(sig) / D
    # the printed tip position formulas hold with beta_p ...
    assert 0.4 * (A1 * math.sin(bp) - A2 * math.cos(bp)) == pytest.approx(x, rel=1e-12)
    assert 0.4 * (A1 * math.cos(bp) + A2 * math.sin(bp)) == pytest.approx(y, rel=1e-12)
    lhs = math.cos(bp)
    rhs = 2 * ((2 * dE - D) * math.sin(bp) * math.cos(bp) + k * math.cos(sig) * math.cos(2 * bp)) ** 2
    return (rhs - lhs) / lhs


def test_printed_balance_is_not_the_configurational_balance():
    """NOTES: the printed balance is 6 % off at theta_L = 0.15 and 69 % at 0.6. On states that satisfy
    N_y = -M^2/(2B) to 1e-15 (test above) it is violated by that much, so it is not used here."""
    assert _printed_balance_residual(0.15) == pytest.approx(-0.0589, abs=1e-3)
    assert _printed_balance_residual(0.6) == pytest.approx(-0.695, abs=1e-3)
