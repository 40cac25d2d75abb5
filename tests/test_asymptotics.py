import math

import pytest

from reduced.asymptotics import (appendix_regimes, asymptotics, compressed_cantilever_stiffness, damped_fold,
                                 mean_configurational_force, rho_closed_form, rho_minus, rho_plus)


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


# --- the damped fold (the lower end of the counter-phase branch) ---------------------------------------------

B_EXP = 1.4363                                   # exp130's B [N m^2]


def test_the_compressed_cantilever_stiffness_has_its_limits():
    """3B/ell^3 without load, the Rayleigh-Ritz 3B/ell^3 - (6/5) P/ell to O(P^2), zero at the Euler load."""
    assert compressed_cantilever_stiffness(0.6, B_EXP, 0.0) == pytest.approx(3 * B_EXP / 0.6 ** 3, rel=1e-12)
    P = 1e-3
    assert compressed_cantilever_stiffness(0.6, B_EXP, P) == pytest.approx(3 * B_EXP / 0.6 ** 3 - 1.2 * P / 0.6,
                                                                             rel=1e-7)
    euler = math.pi ** 2 * B_EXP / (4 * 0.6 ** 2)
    assert compressed_cantilever_stiffness(0.6, B_EXP, 0.999 * euler) < 1e-2 * 3 * B_EXP / 0.6 ** 3
    assert compressed_cantilever_stiffness(0.6, B_EXP, 1.001 * euler) == 0.0


def test_without_the_geometric_stiffness_the_fold_is_the_closed_form():
    """Peak amplification 1/(2 zeta) at resonance: ell_fold = (3u/(4 zeta))^(1/2) (B/W)^(1/4) and
    w^2 = 3B/(m ell^3), to O(zeta^2) (1e-4 at zeta = 0.005; tolerance 1e-3)."""
    for m, u, zeta in ((0.197, 0.005, 0.005), (0.3, 0.0035, 0.01)):
        W = m * 9.81
        f = damped_fold(B_EXP, u, zeta, W, (m, 0.0), geometric=False)
        closed = math.sqrt(3 * u / (4 * zeta)) * (B_EXP / W) ** 0.25
        assert f.ell_closed_form == pytest.approx(closed, rel=1e-12)
        assert f.ell == pytest.approx(closed, rel=1e-3)
        assert 2 * math.pi * f.freq == pytest.approx(math.sqrt(3 * B_EXP / (m * f.ell ** 3)), rel=1e-3)
        # at the fold the mean configurational force peaks at the weight
        om = 2 * math.pi * f.freq
        kw = dict(bending_stiffness=B_EXP, u_amp=u, zeta=zeta, weight=W, lateral_mass=(m, 0.0),
                  damper_mass=(m, 0.0), geometric=False)
        assert mean_configurational_force(f.ell, om, **kw) == pytest.approx(W, rel=1e-8)
        assert mean_configurational_force(1.02 * f.ell, om, **kw) < W > mean_configurational_force(0.98 * f.ell, om, **kw)


def test_the_fold_length_depends_on_the_weight_and_zeta_eff_not_on_the_inertia():
    """With m_c proportional to m_lat the inertia only rescales the frequency (w^2 m stays): ell_fold is the
    same to the solver's tolerance, f_fold scales as m^(-1/2). A heavier damper mass shortens it through
    zeta_eff = zeta sqrt(m_c/m_lat), as a larger zeta does."""
    W = 0.13 * 9.81
    a, b = (damped_fold(B_EXP, 0.005, 0.005, W, (m, 0.0)) for m in (0.13, 0.197))
    assert b.ell == pytest.approx(a.ell, rel=1e-7)
    assert b.freq == pytest.approx(a.freq * math.sqrt(0.13 / 0.197), rel=1e-7)
    heavy_damper = damped_fold(B_EXP, 0.005, 0.005, W, (0.13, 0.0), (0.197, 0.0))
    same_zeta = damped_fold(B_EXP, 0.005, 0.005 * math.sqrt(0.197 / 0.13), W, (0.13, 0.0))
    assert heavy_damper.zeta_eff == pytest.approx(same_zeta.zeta_eff, rel=1e-12)
    assert heavy_damper.ell == pytest.approx(same_zeta.ell, rel=1e-6) and heavy_damper.ell < a.ell
    assert damped_fold(B_EXP, 0.005, 0.005, 2 * W, (0.13, 0.0)).ell < a.ell


def test_bad_fold_input_is_refused():
    with pytest.raises(ValueError, match="zeta"):
        damped_fold(B_EXP, 0.005, 0.0, 1.0, (0.2, 0.0))
    with pytest.raises(ValueError, match="ell_bounds"):
        damped_fold(B_EXP, 0.005, 0.005, 1.9, (0.2, 0.0), ell_bounds=(0.02, 0.3))
