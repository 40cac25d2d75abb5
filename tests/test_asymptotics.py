import math

import pytest

from reduced.asymptotics import appendix_regimes, asymptotics, rho_closed_form, rho_minus, rho_plus


def test_paper_example_ratio():
    """Section 3.2: m = 0.2 kg, B = 1.5 N m^2, omega = 10 pi, u_amp = 5 mm gives ell_m^- ~ 1.056 ell_m^+."""
    a = asymptotics(0.2, 1.5, 5.0, 0.005)
    assert a.ell_m_minus / a.ell_m_plus == pytest.approx(1.056, abs=5e-4)   # paper prints 3 decimals
    assert a.ell_m_plus < a.ell_c < a.ell_m_minus
    assert a.eps_theta_plus > 0 > a.eps_theta_minus


@pytest.mark.parametrize("sigma", [1e-4, 0.05, 0.5, 0.99, 1.5, 10.0])
def test_rho_roots_solve_the_cubics(sigma):
    rp, rm = rho_plus(sigma), rho_minus(sigma)
    assert rp ** 3 + 3 * sigma * rp - 2 == pytest.approx(0, abs=1e-12 * max(1, rp ** 3))
    assert rm ** 3 - 3 * sigma * rm - 2 == pytest.approx(0, abs=1e-12 * max(1, rm ** 3))
    assert rp < 2 ** (1 / 3) < rm
    # rho^- is the largest positive root
    assert all(r.real <= rm + 1e-12 for r in _cubic_roots(-3 * sigma, -2))


def _cubic_roots(p, q):
    import numpy as np
    return np.roots([1, 0, p, q])


@pytest.mark.parametrize("sigma", [0.01, 0.3, 0.9])
def test_printed_closed_form_agrees_below_sigma_one(sigma):
    assert rho_closed_form(sigma, +1).real == pytest.approx(rho_plus(sigma), rel=1e-12)
    assert rho_closed_form(sigma, -1).real == pytest.approx(rho_minus(sigma), rel=1e-12)


def test_limit_of_vanishing_amplitude_is_clamped_resonance():
    a = asymptotics(0.197, 1.4363, 2.5, 1e-9)
    assert a.ell_m_plus == pytest.approx(a.ell_c, rel=1e-6)
    assert a.ell_m_minus == pytest.approx(a.ell_c, rel=1e-6)
    assert a.ell_c == pytest.approx((3 * 1.4363 / (0.197 * (5 * math.pi) ** 2)) ** (1 / 3), rel=1e-14)


def test_twin_solutions_satisfy_the_dimensional_equation():
    """Eq. (univcur_nodis): 2 (m w^2 l^3 / B - 3) -+ 3 u l w^2 sqrt(m/(g B)) = 0 for ell_m^+-."""
    m, B, f, u, g = 0.1, 1.4363, 30.0, 0.005, 9.81
    a = asymptotics(m, B, f, u, g)
    w = 2 * math.pi * f
    for ell, sgn in ((a.ell_m_plus, +1), (a.ell_m_minus, -1)):
        lhs = 2 * (m * w ** 2 * ell ** 3 / B - 3) + sgn * 3 * u * ell * w ** 2 * math.sqrt(m / (g * B))
        assert lhs == pytest.approx(0, abs=1e-10)
        # Eq. (twin2): U_m = 2 |3 - p Om^2| sqrt(p) / (3 p Om^2)
        p = m * g * ell ** 2 / B
        Om = w * math.sqrt(ell / g)
        assert u / ell == pytest.approx(2 * abs(3 - p * Om ** 2) * math.sqrt(p) / (3 * p * Om ** 2), rel=1e-10)


def test_appendix_regimes_match_their_dimensionless_forms():
    m, B, f, u, g = 0.2, 1.5, 5.0, 0.005, 9.81
    r = appendix_regimes(m, B, f, u, g)
    w = 2 * math.pi * f
    ell = r["small_eps_ell"]["ell_m"]
    p = m * g * ell ** 2 / B
    Om = w * math.sqrt(ell / g)
    assert Om == pytest.approx(0.5 * math.sqrt(15 / (2 * p)), rel=1e-12)       # Eq. (twin3)
    assert r["small_eps_ell"]["u_amp"] / ell == pytest.approx(2 * math.sqrt(p) / 5, rel=1e-12)
    ell = r["large_eps_ell"]["ell_m"]
    p = m * g * ell ** 2 / B
    Om = w * math.sqrt(ell / g)
    assert u / ell == pytest.approx(2 / (math.sqrt(p) * Om ** 2), rel=1e-12)    # Eq. (Uandeps_1)
    assert r["large_eps_ell"]["eps_ell"] == pytest.approx(1 / (4 * Om ** 2), rel=1e-12)


def test_bad_input():
    with pytest.raises(ValueError, match="bending_stiffness"):
        asymptotics(0.2, -1.0, 5.0, 0.005)
