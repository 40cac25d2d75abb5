import numpy as np
import pytest

from reduced.analysis import classify, period_averages, poincare, spectrum, window_stats

F = 2.0


def _grid(periods, per=100):
    return np.arange(periods * per + 1) / (F * per)


def test_period_average_of_a_shifted_sinusoid():
    t = _grid(100)
    ell = 0.4 + 0.01 * np.cos(2 * np.pi * 2 * F * t + 0.3)
    tk, la = period_averages(t, ell, F)
    assert len(la) == 100
    assert np.allclose(la, 0.4, atol=1e-12)   # trapezoid is exact for trigonometric polynomials on a period


def test_window_stats_and_poincare():
    t = _grid(80)
    ell = 0.3 + 0.02 * np.cos(2 * np.pi * F * t)
    st = window_stats(t, ell, F, 60)
    assert st["n_periods"] == 60
    assert st["ell_mean"] == pytest.approx(0.3, abs=1e-12)
    assert st["ell_max"] == pytest.approx(0.32) and st["ell_min"] == pytest.approx(0.28)
    tk, v = poincare(t, ell, F, 0.25)
    assert np.allclose(v, 0.3, atol=1e-12)


def test_spectrum_lines():
    t = _grid(64, 64)
    x = np.cos(2 * np.pi * 2 * F * t) + 0.1 * np.cos(2 * np.pi * 3 * F * t)
    f, a = spectrum(t, x, F)
    assert f[np.argmax(a)] == pytest.approx(2.0)
    assert a[np.argmin(abs(f - 3.0))] == pytest.approx(0.1, rel=1e-6)


def test_classification():
    t = _grid(300)
    per = 0.4 + 0.01 * np.cos(2 * np.pi * F * t)
    qp = per + 0.002 * np.cos(2 * np.pi * np.sqrt(2) * F * t)
    p2 = per + 0.002 * np.cos(np.pi * F * t)
    assert classify(t, per, F, "sustained").regime == "P"
    c = classify(t, qp, F, "sustained")
    assert c.regime == "QP" and c.poincare_spread > 1e-3
    c2 = classify(t, p2, F, "sustained")
    assert c2.regime == "P" and c2.period_multiple == 2
    # a decaying transient converges to a periodic orbit
    dec = per + 0.01 * np.exp(-t / 20) * np.cos(2 * np.pi * 0.7 * F * t)
    c3 = classify(t, dec, F, "sustained")
    assert c3.regime == "P" and c3.converging
    assert classify(t, per, F, "injected").regime == "IN"
    assert classify(t, per, F, "ejected").regime == "EJ"
    assert classify(t[:10], per[:10], F, "diverged").regime == "DV"
    # too short to tell: undetermined
    assert classify(t[:500], per[:500], F, "sustained").regime == "UN"


def test_transient_onto_a_torus_is_not_periodic():
    """A persistent quasi-periodic component plus a decaying transient must stay QP (the spread decays,
    but the decay slows down as the torus is reached)."""
    t = _grid(900)
    torus = 0.4 + 0.01 * np.cos(2 * np.pi * F * t) + 0.002 * np.cos(2 * np.pi * np.sqrt(2) * F * t)
    x = torus + 0.02 * np.exp(-t / 60) * np.cos(2 * np.pi * 0.37 * F * t)
    c = classify(t, x, F, "sustained")
    assert c.regime == "QP" and not c.converging
