"""The paper's section-4 numbers by continuation with 0.05 Hz steps (benchmarks/paper_numbers.txt has
the sensitivity study behind the tolerances: settle time, step size, rod length)."""
import pytest

from reduced import get_preset
from reduced.sweep import frequency_grid, sweep

STEP = 0.05   # the paper's frequency step: agreement "within one step"


def _changes(res):
    return {(c["from"], c["to"]): c["freq"] for c in res.summary()["regime_changes"]}


def test_system_A_periodic_to_quasi_periodic_and_loss():
    res = sweep(get_preset("A"), frequency_grid(32, 26, STEP), settle_periods=200, progress=False)
    s = res.summary()
    # P -> QP: the Neimark-Sacker point lies between 28.15 (QP, saturated) and 28.20 Hz (P: converges
    # to a 1e-12 Poincare spread in 20000 periods); the paper reports ~28.20 Hz.
    assert abs(_changes(res)[("P", "QP")] - 28.20) <= STEP + 1e-9
    # Loss of sustained motion: the paper reports sustained motion for f > 26.45 Hz. Here the first lost point
    # is 26.35 Hz (last sustained 26.40; with 0.01 Hz steps the loss is at 26.39), robust to the settle time
    # (200-3000 periods), the step (100-400 per period) and L: a 0.06-0.10 Hz gap, i.e. two of the paper's
    # steps, that no numerical setting here closes (benchmarks/paper_numbers.txt). Whether the loss ends in
    # injection or ejection is a chaotic transient: it changes with the time step, so it is not asserted.
    assert 26.30 <= s["lost_at_freq"] <= 26.40
    assert abs(s["lost_at_freq"] - 26.45) <= 2 * STEP + 1e-9
    assert s["lost_outcome"] in ("injected", "ejected")


def test_system_B_high_branch_loss():
    res = sweep(get_preset("B"), frequency_grid(32, 24, STEP), settle_periods=200, progress=False)
    s = res.summary()
    # paper: sustained for f > 26.35 Hz; here lost at 26.30 Hz, last sustained 26.35 Hz
    assert abs(s["lost_at_freq"] - 26.35) <= STEP + 1e-9
    assert s["last_sustained_freq"] == pytest.approx(26.35)


def test_system_B_low_frequency_island():
    B = get_preset("B")
    up = sweep(B, frequency_grid(2.5, 4.5, STEP), settle_periods=1000, progress=False)
    regimes = {round(q.freq, 2): q.regime for q in up.points}
    assert regimes[2.5] == "P" and regimes[3.2] == "QP" and regimes[3.5] == "QP"
    # upper end of the island: paper 3.60 Hz (3.60-3.70 here depending on the settle time: 500-3000 periods)
    assert abs(up.summary()["lost_at_freq"] - 3.60) <= STEP + 1e-9
    down = sweep(B, frequency_grid(2.5, 0.8, STEP), settle_periods=1000, progress=False)
    # lower end: paper 1.11 Hz. Periodic to the end, lost without a QP stage (as the paper notes). The
    # threshold is set by the basin, not a bifurcation: 0.05 Hz steps lose it at 1.15, 0.01 Hz at 1.07.
    sd = down.summary()
    assert abs(sd["lost_at_freq"] - 1.11) <= STEP + 1e-9
    assert _changes(down) == {("P", "IN"): sd["lost_at_freq"]}
