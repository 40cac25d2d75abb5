"""The passage through the damper's fold (reduced.passage): the normal form against its own limits (the
first-order Airy law when overdamped, the inertial r^(4/5) scaling) and against the reduced model's protocols."""
import math

import pytest

from reduced.engine import OrbitStart
from reduced.floquet import FloquetResult, orbit_fold
from reduced.parameters import ParameterError, get_preset
from reduced.passage import FoldNormalForm, continue_orbit, fold_normal_form, slow_pair, step_threshold
from reduced.sweep import frequency_grid, frequency_protocol

import numpy as np

LIGHT = get_preset("B", tip_mass=0.195, rod_mass=0.002, u_amp=0.005, zeta=0.005, freq=1.5)
PAPER_RATE = 0.05 / 15.0     # [Hz/s]


@pytest.fixture(scope="module")
def light_fold():
    return fold_normal_form(LIGHT, 0.8)


def _form(unfolding, damping_rate, freq_fold=1.0, direction=-1.0):
    return FoldNormalForm(freq_fold=freq_fold, unfolding=unfolding, damping_rate=damping_rate, direction=direction,
                          freqs=np.zeros(0), slow_stiffness=np.zeros(0), fit_residual=0.0, fold=None)


def test_overdamped_the_normal_form_gives_the_first_order_airy_delay():
    """c x' ~ A delta - x^2 is the first-order saddle-node with alpha beta = A / c^2, whose ramp escape lies
    2.33811 r^(2/3) (A/c^2)^(-1/3) past the fold. At c = 30/s the inertia and the start 0.2 Hz above the fold
    leave about 1 % (r = 1e-3 Hz/s) and 0.4 % (1e-4); 2 % leaves room."""
    nf = _form(0.1, 30.0)
    for rate in (1e-3, 1e-4):
        delay = nf.freq_fold - nf.ramp_escape(rate, nf.freq_fold + 0.2)
        assert delay == pytest.approx(2.33811 * rate ** (2 / 3) * (0.1 / 30.0 ** 2) ** (-1 / 3), rel=0.02)


def test_undamped_the_delay_scales_as_the_rate_to_four_fifths():
    """x'' = A delta - x^2 has one time scale, T = (A r)^(-1/5), and frequencies scale as r T ~ r^(4/5): with
    the start scaled alike the two ramps are the same problem, so their delays are 10^0.8 apart to the
    integrator's tolerance; and the delay is A^(-1/5) at fixed r."""
    nf = _form(0.1, 0.0)
    d = [nf.freq_fold - nf.ramp_escape(r, nf.freq_fold + 0.2 * (r / 1e-3) ** 0.8) for r in (1e-3, 1e-4)]
    assert d[0] / d[1] == pytest.approx(10 ** 0.8, rel=1e-5)
    assert d[0] > 0
    stronger = _form(3.2, 0.0)      # 32 times A: the same ramp blows up 2 times closer to the fold
    d32 = stronger.freq_fold - stronger.ramp_escape(1e-3, stronger.freq_fold + 0.2 * 32 ** -0.2)
    assert d[0] / d32 == pytest.approx(2.0, rel=1e-5)


def test_a_branch_that_ends_going_up_mirrors_one_that_ends_going_down():
    down, up = _form(0.1, 0.03, direction=-1.0), _form(0.1, 0.03, direction=1.0)
    assert down.ramp_escape(1e-3, 1.2) - 1.0 == pytest.approx(1.0 - up.ramp_escape(1e-3, 0.8), rel=1e-6)
    assert down.step_threshold(1.1) == pytest.approx(up.step_threshold(0.9), abs=2e-5)
    assert down.staircase_escape([1.2, 1.15, 1.1, 1.05, 1.0, 0.95], 20.0) == 1.0
    assert up.staircase_escape([0.8, 0.85, 0.9, 0.95, 1.0, 1.05], 20.0) == 1.0


def test_the_light_rods_fold_is_a_damped_saddle_node(light_fold):
    """Next to the fold k^2 of the slow pair is straight in f (the normal form's k = 2 sqrt(A delta)) and ends
    where the continuation does. The slow pair's modulus per period is the linear damper's: the same at the
    fold and 0.13 Hz above it to 2e-4 (measured 1.2e-4), so its damping c is one number along the branch."""
    nf = light_fold
    assert nf.fit_residual < 0.05          # measured 3.4 % at the orbit nearest the fold, < 0.8 % elsewhere
    assert abs(nf.freq_fold - nf.fold.freq) < 2 * nf.fold.resolution
    assert np.all(np.diff(nf.slow_stiffness) > 0) and nf.damping_rate > 0
    above = continue_orbit(LIGHT, nf.fold.orbit, round(nf.fold.freq + 0.128, 6))
    assert above.modulation()[0] == pytest.approx(nf.fold.orbit.modulation()[0], abs=2e-4)


def test_a_ramp_loses_the_rod_where_the_normal_form_blows_up(light_fold):
    """One-period steps at 1/5 and 1/20 of the paper's rate lose the rod below the fold (an inertial passage),
    where the normal form blows up. Its x is the slow mode's coordinate, not ell: ell follows it down through
    the passage and the rod is injected about where x runs away. Terms beyond x^2 and that map are left out:
    measured 11 % and 9 % of the delay apart; 25 % leaves room, and a first-order model (2/3 power, its Airy
    constant) would be off by 4-5x."""
    nf = light_fold
    for k in (5, 20):
        rate = PAPER_RATE / k
        seconds = 1.0 / nf.freq_fold
        step = rate * seconds
        r = frequency_protocol(LIGHT, 0.8, freq_step=step, step_seconds=seconds, hold_seconds=60.0,
                               initial=OrbitStart(), progress=False)
        escape = nf.staircase_escape(frequency_grid(LIGHT.freq, 0.8, step), seconds)
        reduced_delay, form_delay = nf.fold.freq - r.critical_value, nf.fold.freq - escape
        assert r.outcome == "injected" and reduced_delay > 0
        assert form_delay == pytest.approx(reduced_delay, rel=0.25)


def test_a_settled_staircase_loses_the_rod_at_the_first_step_larger_than_its_threshold(light_fold):
    """From a settled orbit a single step larger than step_threshold loses the rod. The paper's 0.05 Hz steps,
    held 300 s (0.987^345: settled), keep the rod from 1.25 Hz and lose it from 1.20 Hz: at 1.15 Hz, 0.09 Hz
    above the fold, where the normal form's basin is more than twice as wide (its threshold at 1.20 Hz is
    2.3 times the reduced model's; it blows up only past the fold)."""
    nf = light_fold
    o125 = continue_orbit(LIGHT, nf.fold.orbit, 1.25)
    o120 = continue_orbit(LIGHT, o125, 1.20)
    threshold_120 = step_threshold(LIGHT.replace(freq=1.20), o120, 0.8)
    assert step_threshold(LIGHT.replace(freq=1.25), o125, 0.8) > 0.05 > threshold_120
    r = frequency_protocol(LIGHT, 0.8, freq_step=0.05, step_seconds=300.0, hold_seconds=60.0, initial=OrbitStart(),
                           progress=False)
    assert (r.critical_value, r.outcome) == (1.15, "injected")
    assert nf.step_threshold(1.20) > 2 * threshold_120


def test_the_slow_pair_of_a_real_pair_near_the_fold():
    """Two real multipliers mu_1, mu_2 are the oscillator lambda^2 + c lambda + k with lambda = f ln mu."""
    orb = FloquetResult(freq=2.0, state=np.zeros(4), multipliers=np.array([0.999, 0.97, 0.5 + 0.5j, 0.5 - 0.5j]),
                        residual=0.0, iterations=1)
    k, g = slow_pair(orb)
    l1, l2 = 2.0 * math.log(0.999), 2.0 * math.log(0.97)
    assert k == pytest.approx(l1 * l2) and g == pytest.approx(-(l1 + l2))


def test_bad_passage_input_is_refused(light_fold):
    nf = light_fold
    with pytest.raises(ParameterError, match="rate"):
        nf.time_scale(0.0)
    with pytest.raises(ParameterError, match="fold"):
        nf.step_threshold(nf.freq_fold - 0.01)
    with pytest.raises(ParameterError, match="tol"):
        nf.step_threshold(1.1, tol=0.0)
    with pytest.raises(ParameterError, match="offsets"):
        fold_normal_form(LIGHT, 0.8, fold=nf.fold, offsets=(0.001,))
    with pytest.raises(ParameterError, match="step_seconds"):
        nf.staircase_escape([1.2, 1.1], 0.0)
    with pytest.raises(ParameterError, match="blow_up"):
        nf.escape(lambda t: 1.1, 10.0, blow_up=0.5)
    with pytest.raises(ParameterError, match="seconds"):
        step_threshold(LIGHT, nf.fold.orbit, 0.8, seconds=-1.0)
    with pytest.raises(ParameterError, match="freq_stop"):
        step_threshold(LIGHT, nf.fold.orbit, LIGHT.freq)
    with pytest.raises(ParameterError, match="max_step"):
        continue_orbit(LIGHT, nf.fold.orbit, 1.1, max_step=0.0)
    with pytest.raises(ParameterError, match="resolution"):
        orbit_fold(LIGHT, 0.8, resolution=0.05)
