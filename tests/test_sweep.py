"""Continuation sweeps and the experimental protocols on short, physically checkable cases."""
import numpy as np
import pytest

from reduced import ParameterError, get_preset
from reduced.dynamics import final_state, simulate
from reduced.sweep import amplitude_protocol, critical_curve, frequency_grid, frequency_protocol, sweep


def test_frequency_grid_direction_and_validation():
    assert np.allclose(frequency_grid(32, 31.8, 0.05), [32, 31.95, 31.9, 31.85, 31.8])
    assert np.allclose(frequency_grid(2.5, 2.6, 0.05), [2.5, 2.55, 2.6])
    assert len(frequency_grid(32, 26, 0.05)) == 121
    assert np.allclose(frequency_grid(26, 26.12, 0.05), [26, 26.05, 26.10])   # stop not on the grid
    assert np.allclose(frequency_grid(3, 3, 0.05), [3.0])
    with pytest.raises(ParameterError, match="freq_step"):
        frequency_grid(32, 26, -0.05)


def test_continuation_tracks_the_self_tuned_length():
    """Self-tuning: ell_m^num follows the asymptotic ell_m^- as f changes (System A, periodic range)."""
    from reduced.asymptotics import asymptotics

    p = get_preset("A")
    res = sweep(p, frequency_grid(32, 30, 0.5), settle_periods=200, progress=False)
    assert [q.regime for q in res.points] == ["P"] * 5
    for q in res.points:
        a = asymptotics(p.mass, p.bending_stiffness, q.freq, p.u_amp)
        assert q.ell_mean == pytest.approx(a.ell_m_minus, rel=5e-3)   # 0.1-0.2 % measured
    # lower frequency, longer rod (ell_c ~ f^(-2/3))
    assert np.all(np.diff([q.ell_mean for q in res.points]) > 0)


def test_continuation_state_is_the_final_state():
    p = get_preset("A").replace(freq=30.0)
    a = simulate(p, 50 * p.period)
    b = sweep(p, [30.0, 30.0], settle_periods=20, average_periods=30, progress=False)
    st = b.final_states[1]
    assert st.y_tip == pytest.approx(final_state(simulate(p, 100 * p.period)).y, rel=1e-12)
    assert a.outcome == "sustained"


def test_amplitude_protocol_finds_the_critical_amplitude():
    """Protocol (i) at 30 Hz, System A: lowering u_amp by 0.5 mm every 2 s ends in a loss at u_cr; every
    earlier step was sustained, and the amplitude steps keep the absolute tip position continuous."""
    p = get_preset("A").replace(freq=30.0, u_amp=0.005)
    pr = amplitude_protocol(p, 0.005, u_step=5e-4, step_seconds=2.0, hold_seconds=2.0, progress=False)
    assert pr.outcome in ("injected", "ejected")
    u_cr = pr.critical_value
    assert 0 < u_cr < 0.005
    assert pr.steps[-1]["value"] == pytest.approx(u_cr)
    assert all(s["outcome"] == "sustained" for s in pr.steps[:-1])


def test_amplitude_step_keeps_the_absolute_tip_position():
    from reduced.engine import CounterphaseStart, ReducedEngine
    from reduced.sweep import _run_steps
    p = get_preset("A").replace(freq=30.0)
    seen = []
    _run_steps(ReducedEngine(), p, [0.005, 0.004], lambda q, v: q.replace(u_amp=v), 1.0, 1.0, CounterphaseStart(),
               "amplitude", False, record=seen.append)
    a, b = seen
    # X = x + u_g continuous across the step (the sleeve jumps by -1 mm at u_g = u_amp)
    assert a.x_tip[-1] + a.u_sleeve[-1] == pytest.approx(b.x_tip[0] + b.u_sleeve[0], abs=1e-12)
    assert b.u_sleeve[0] == pytest.approx(0.004)


def test_frequency_protocol_steps_until_loss():
    p = get_preset("A").replace(freq=27.0)
    pr = frequency_protocol(p, 25.0, freq_step=0.25, step_seconds=1.0, hold_seconds=2.0, progress=False)
    assert pr.outcome in ("injected", "ejected")
    assert 25.0 <= pr.critical_value < 27.0
    values = [s["value"] for s in pr.steps]
    assert np.allclose(np.diff(values), -0.25)


def test_critical_curve_runs_protocols_from_sustained_starts():
    p = get_preset("A")
    curve = critical_curve(p, [31.0, 30.0], u_start=0.005, settle_periods=100, progress=False,
                           u_step=1e-3, step_seconds=3.0, hold_seconds=1.0)
    assert len(curve.freqs) == 2 and curve.starts == ["continuation", "continuation"]
    assert np.all((curve.u_critical >= 0) & (curve.u_critical < 0.005))


def test_critical_curve_does_not_report_a_start_lost_in_the_protocols_hold_as_u_cr(monkeypatch):
    """A start that survives its settle but is lost in the protocol's hold is a transient: the curve tries
    the next amplitude, and with none left reports no sustained start (not u_cr = the start's amplitude)."""
    import reduced.sweep as sw

    p = get_preset("A")
    real = sw.amplitude_protocol
    calls = []

    def lost_in_hold_at_5mm(params, u0, **kw):
        calls.append(u0)
        pr = real(params, u0, **kw)
        if u0 < 0.006:      # fake a loss in the hold: one step at u0, not sustained
            return sw.ProtocolResult("amplitude", u0, "ejected", 1.0,
                                     [dict(pr.steps[0], outcome="ejected")], params)
        return pr

    monkeypatch.setattr(sw, "amplitude_protocol", lost_in_hold_at_5mm)
    kw = dict(u_start=0.005, settle_periods=100, progress=False, u_step=1e-3, step_seconds=3.0, hold_seconds=1.0)
    curve = critical_curve(p, [31.0], u_max=0.0075, **kw)
    assert calls == [0.005, 0.0075] and curve.u_starts[0] == 0.0075 and curve.u_critical[0] < 0.0075
    calls.clear()
    curve = critical_curve(p, [31.0], u_max=0.005, **kw)
    assert calls == [0.005] and np.isnan(curve.u_critical[0]) and np.isnan(curve.u_starts[0])
    assert "in the protocol's hold" in curve.outcomes[0]


def test_going_down_the_tip_model_is_lost_at_a_length_set_by_the_weight_not_the_inertia():
    """Protocol (ii) down in the paper's tip model (m_L = 130 g, explicit Delta m, rod_weight w): at a 130 g
    weight, inertias of 130 and 197 g are lost after the same longest step mean (measured 0.7479 / 0.7491 m,
    while their edges part by 0.25 Hz); weighing 197 g shortens it to 0.661 m. Tolerances: 2 % where the
    lengths agree (one 0.05 Hz step moves a step mean by about 2 % there), and half of the weight's
    measured 12 %."""
    from reduced.engine import OrbitStart

    def loss(dm, w):
        p = get_preset("exp130", freq=2.5, u_amp=0.005, lumping=dm, rod_weight=w)
        r = frequency_protocol(p, 0.5, initial=OrbitStart(), progress=False)
        return max(s["ell_mean"] for s in r.steps if s["outcome"] == "sustained"), r.critical_value

    light, f_light = loss(0.0, 0.0)
    heavy_inertia, f_heavy = loss(0.067, 0.0)
    heavy_weight, _ = loss(0.067, 1.0)
    assert f_heavy < f_light - 0.1                                   # the inertia moves the edge ...
    assert heavy_inertia == pytest.approx(light, rel=0.02)           # ... not the length
    assert heavy_weight < light * (1 - 0.06)                         # the weight moves the length


def test_the_loss_length_is_the_longest_sustained_step_mean():
    from reduced.sweep import loss_length
    steps = [{"outcome": "sustained", "ell_mean": 0.60}, {"outcome": "sustained", "ell_mean": 0.70},
             {"outcome": "sustained", "ell_mean": 0.65}, {"outcome": "injected", "ell_mean": 0.90}]
    assert loss_length(steps) == 0.70
    assert loss_length(steps[-1:]) is None and loss_length([]) is None


class _FailingEngine:
    """The reduced engine, except that its ``fail_at``-th run ends 'diverged' (as a MuJoCo guard would)."""

    def __init__(self, fail_at: int):
        from reduced.engine import ReducedEngine
        self._engine, self.fail_at, self.calls = ReducedEngine(), fail_at, 0

    def __getattr__(self, name):
        return getattr(self._engine, name)

    def run(self, params, duration, start=None, **kw):
        import dataclasses
        res = self._engine.run(params, duration, start, **kw)
        self.calls += 1
        if self.calls == self.fail_at:
            res = dataclasses.replace(res, outcome="diverged", message="diverged: a test guard tripped")
        return res


def test_a_diverged_protocol_has_no_critical_value():
    """A run ended by a numerical failure loses no rod: no f_cr, but where and why it failed; the
    consumers that tabulate edges (crosscheck, ensembles) count it apart, also from rows stored before
    the distinction (whose freq_critical holds the value in force at the divergence)."""
    from types import SimpleNamespace

    from mjsim.crosscheck import _edges
    from reduced.engine import OrbitStart
    from reduced.sweep import critical_of, end_of
    from reduced.tasks import protocol

    p = get_preset("B").replace(freq=2.5)
    kw = dict(freq_stop=2.7, freq_step=0.05, step_seconds=2.0, hold_seconds=4.0)
    r = frequency_protocol(p, engine=_FailingEngine(3), initial=OrbitStart(), progress=False, **kw)
    assert (r.outcome, r.critical_value, r.end_value) == ("diverged", None, 2.6)
    assert r.message == "diverged: a test guard tripped"
    assert r.summary()["freq_critical"] is None and r.summary()["end_value"] == 2.6
    row = protocol(_FailingEngine(2), p, "frequency", OrbitStart(), **kw)["row"]
    assert (critical_of(row), end_of(row), row["message"]) == (None, 2.55, "diverged: a test guard tripped")
    lost = {"outcome": "injected", "freq_critical": 3.05, "end_value": 3.05}
    assert critical_of(lost) == end_of(lost) == 3.05
    assert end_of({"outcome": "sustained", "freq_critical": None}) is None
    old = {"outcome": "diverged", "freq_critical": 2.9}          # a row stored before end_value existed
    assert (critical_of(old), end_of(old)) == (None, 2.9)
    done = lambda row: SimpleNamespace(status="done", value={"row": row, "steps": []})
    e = _edges({"up-mujoco-k0": done(old), "up-mujoco-k1": done({"outcome": "injected", "freq_critical": 3.05}),
                "up-mujoco-k2": done({"outcome": "sustained", "freq_critical": None})}, "")["up"]["mujoco"]
    assert (e["n"], e["median"], e["censored"], e["diverged"]) == (1, 3.05, 1, [2.9])
    from mjsim.report import _edge_table
    table = []
    _edge_table(table, {"up": {"mujoco": e}}, "engine")
    assert "| up | mujoco | 1 (+1 sustained to the limit; +1 diverged, not counted) | 3.05 |" in "\n".join(table)
    assert "3.05, diverged at 2.90 |" in "\n".join(table)
