"""The cell-detent extension of the reduced model (reduced.detent): off means off, the amplitude law is
the measured table, and with the 10 mm chain's measured amplitude the light rod's upper island edge moves
from the paper model's 3.65 Hz to where the N = 80 chain loses it (2.60-2.95 Hz over perturbed starts).
At finer ds the model's edge returns towards 3.65 Hz and the chain's does not (benchmarks/bench_detent.txt,
bench_edge_convergence.txt), so this is the 10 mm chain's detent, not the cause of its edge."""
import math

import numpy as np
import pytest

from reduced.detent import (CHAIN_DETENT_PP_DS2_5, CHAIN_DETENT_PP_DS5, CHAIN_DETENT_PP_DS10, CHAIN_DETENT_THETA,
                            Detent)
from reduced.dynamics import simulate
from reduced.engine import OrbitStart, ReducedEngine
from reduced.parameters import ParameterError, get_preset
from reduced.sweep import frequency_protocol

LIGHT = get_preset("B", tip_mass=0.195, rod_mass=0.002)


def test_zero_amplitude_is_the_paper_model_bit_for_bit():
    a = simulate(LIGHT, 4.0)
    b = simulate(LIGHT, 4.0, detent=Detent(ds=0.01, scale=0.0))
    np.testing.assert_array_equal(a.ell, b.ell)


def test_amplitude_is_half_the_measured_peak_to_peak_interpolated_log_log():
    d = Detent()
    for th, pp in zip(CHAIN_DETENT_THETA, CHAIN_DETENT_PP_DS10):
        assert d.relative_amplitude(th) == pytest.approx(pp / 2, rel=1e-12)
    mid = math.sqrt(CHAIN_DETENT_THETA[1] * CHAIN_DETENT_THETA[2])       # geometric midpoint
    assert d.relative_amplitude(mid) == pytest.approx(math.sqrt(CHAIN_DETENT_PP_DS10[1] * CHAIN_DETENT_PP_DS10[2]) / 2,
                                                      rel=1e-12)
    assert d.relative_amplitude(0.01) == pytest.approx(CHAIN_DETENT_PP_DS10[0] / 2)   # clamped at the ends
    assert d.relative_amplitude(1.2) == pytest.approx(CHAIN_DETENT_PP_DS10[-1] / 2)
    with pytest.raises(ParameterError, match="ds"):
        Detent(ds=0.0)


def test_for_chain_takes_the_measured_table_nearest_in_log_ds():
    for ds, table in ((0.02, CHAIN_DETENT_PP_DS10), (0.008, CHAIN_DETENT_PP_DS10), (0.006, CHAIN_DETENT_PP_DS5),
                      (0.004, CHAIN_DETENT_PP_DS5), (0.003, CHAIN_DETENT_PP_DS2_5), (0.001, CHAIN_DETENT_PP_DS2_5)):
        d = Detent.for_chain(ds, psi=0.3)
        assert d.pp_table == table and d.ds == ds and d.psi == 0.3
    # the measured detent shrinks with ds at every rotation but the smallest (where it is ~2x the mean)
    assert all(a > b > c for a, b, c in zip(CHAIN_DETENT_PP_DS10[1:], CHAIN_DETENT_PP_DS5[1:], CHAIN_DETENT_PP_DS2_5[1:]))
    with pytest.raises(ParameterError, match="ds"):
        Detent.for_chain(0.0)


def test_the_10mm_detent_moves_the_upper_edge_to_the_10mm_chains():
    plain = frequency_protocol(LIGHT, 4.5, engine=ReducedEngine(), initial=OrbitStart(), progress=False)
    det = frequency_protocol(LIGHT, 4.5, engine=ReducedEngine(detent=Detent.for_chain(0.01)), initial=OrbitStart(),
                             progress=False)
    assert plain.critical_value >= 3.55
    # the chain: 2.75-2.95 Hz over five perturbed starts (N = 80); one 0.05 Hz step either side
    assert 2.70 <= det.critical_value <= 3.00, det.critical_value
    # and the orbit at 2.5 Hz becomes as wide as the chain's (0.398-0.484 m at N = 80; paper model 0.432-0.443)
    r = ReducedEngine(detent=Detent.for_chain(0.01)).run(LIGHT, 40.0, OrbitStart())
    sel = r.t > r.t[-1] - 16.0
    assert r.ell[sel].max() - r.ell[sel].min() > 0.06


def test_a_prescribed_axial_tone_gives_the_mass_dominated_response():
    """A tone a sin(w t + phi) far above the orbit's frequencies moves the tip along the sleeve axis by
    -a / (m w^2) sin(w t + phi) (m the axial mass): the elastica's stiffness, |k/m| < 320 1/s^2 on the
    light rod's orbit, corrects it by (w0/w)^2 < 2e-4 at 200 Hz, and it does not move the tip across.
    The odd part of two runs with the tone's sign flipped cancels the orbit, and a moving mean over one
    tone period takes off the switch-on drift. Tolerance 0.5 %: the stiffness term plus the RK4 error."""
    a, ft = 0.05, 200.0
    runs = [ReducedEngine(steps_per_period=8000, samples_per_period=8000,
                          detent=Detent(scale=0.0, tones=((a, ft, ph),))).run(LIGHT, 0.5, OrbitStart())
            for ph in (0.3, 0.3 + math.pi)]
    t = runs[0].t - runs[0].t[0]
    w = 2 * math.pi * ft
    n = int(round(1.0 / ft / (t[1] - t[0])))
    coef = {}
    for name in ("y_tip", "x_tip"):
        q = 0.5 * (getattr(runs[0], name) - getattr(runs[1], name))
        fast = (q - np.convolve(q, np.ones(n) / n, mode="same"))[n:-n]
        A = np.vstack([np.sin(w * t[n:-n] + 0.3), np.cos(w * t[n:-n] + 0.3)]).T
        coef[name] = np.linalg.lstsq(A, fast, rcond=None)[0]
    expected = -a / LIGHT.mass / w ** 2
    assert coef["y_tip"][0] == pytest.approx(expected, rel=5e-3)
    assert abs(coef["y_tip"][1]) < 1e-3 * abs(expected) and np.abs(coef["x_tip"]).max() < 1e-3 * abs(expected)


def test_tones_are_phase_continuous_across_a_continued_run_and_stay_out_of_old_records():
    from reduced.detent import broadband
    tones = broadband(0.05, 25.0, 100.0, n_tones=16, seed=3)
    det = Detent(scale=0.0, drag=0.09, tones=tones)
    assert det.tones_rms() == pytest.approx(0.05, rel=1e-12)
    eng = ReducedEngine(steps_per_period=2000, samples_per_period=2000, detent=det)
    whole = eng.run(LIGHT, 0.8, OrbitStart())
    half = eng.run(LIGHT, 0.37, OrbitStart())      # 0.37 s: not a multiple of every tone's period
    rest = eng.run(LIGHT, 0.43, half.final_state)
    # the continued run carries on the same force: the state after 0.8 s agrees to rounding (a restart at
    # phase 0 would differ by the tones' velocity kick, ~a/(m w) ~ 1e-3 m/s)
    assert rest.y_tip[-1] == pytest.approx(whole.y_tip[-1], abs=1e-9)
    assert rest.final_state.vy_tip == pytest.approx(whole.final_state.vy_tip, abs=1e-7)
    assert "tones" not in Detent(drag=0.1).to_dict() and len(det.to_dict()["tones"]) == 16
    with pytest.raises(ParameterError, match="tone"):
        Detent(tones=((0.1, -5.0, 0.0),))
    with pytest.raises(ParameterError, match="band"):
        broadband(0.05, 100.0, 25.0)
