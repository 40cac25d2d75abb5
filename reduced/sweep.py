r"""Frequency sweeps with continuation, and the two experimental protocols of section 2.

Continuation: each frequency starts from the previous point's final state, taken at a whole period
(u_g = u_amp, u_g' = 0 there, so the sleeve state is continuous when f or u_amp changes). The first point
starts on the asymptotic counter-phase solution mapped through the exact elastica. A sweep stops at the
first loss of sustained motion (injection, ejection or divergence) unless told otherwise.

Protocols (paper, section 2):
  (i) amplitude-controlled: fixed f, u_amp lowered by 0.1 mm every 10 s until injection -> u_amp,cr(f);
  (ii) frequency-controlled: fixed u_amp, f stepped by +-0.05 Hz every 15 s until injection -> f_cr.
Both start from a sustained state held for 60 s, as in the experiments. Changes happen at whole periods
(10 s and 15 s are rounded to whole periods of the current frequency). When the amplitude steps at
u_g = u_amp, the sleeve jumps by the step (0.1 mm); the absolute tip position is kept continuous
(:meth:`reduced.engine.EngineState.sleeve_jumped`).

Everything here runs on any :class:`reduced.engine.Engine` (``engine=``; default the reduced model) and
calls nothing but ``engine.run``.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from .analysis import classify
from .dynamics import TipInitialState
from .engine import Engine, EngineState, HoldStart, ReducedEngine, Start, default_ell_hold
from .parameters import ParameterError, SystemParameters

__all__ = ["SweepPoint", "SweepResult", "sweep", "frequency_grid", "loss_length", "LOSS_OUTCOMES", "critical_of",
           "end_of", "ProtocolResult", "amplitude_protocol", "frequency_protocol", "critical_curve", "CriticalCurve",
           "find_sustained_start"]


#: The last step of the amplitude protocol (u_amp = 0, no drive) lasts at least this long [s]: with
#: zeta = 0.005 the swing (and with it the configurational force) decays over ~1/(zeta omega) ~ 10 s.
ZERO_AMPLITUDE_SECONDS = 120.0


def _progress(iterable, total=None, desc="", enabled=True):
    if not enabled:
        return iterable
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return iterable
    return tqdm(iterable, total=total, desc=desc, leave=False, dynamic_ncols=True)


def frequency_grid(freq_start: float, freq_stop: float, freq_step: float) -> np.ndarray:
    """Frequencies from start towards stop by a step whose sign follows start -> stop; stop is included
    when the step divides the range, otherwise the grid ends at the last step before it.

    ``freq_step`` is a magnitude [Hz] and must be > 0.
    """
    if not (math.isfinite(freq_step) and freq_step > 0):
        raise ParameterError(f"freq_step = {freq_step!r} Hz must be > 0 (the direction comes from start and stop)")
    for name, v in (("freq_start", freq_start), ("freq_stop", freq_stop)):
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"{name} = {v!r} Hz must be > 0")
    n = int(math.floor(abs(freq_stop - freq_start) / freq_step + 1e-9))
    sign = 1.0 if freq_stop >= freq_start else -1.0
    return np.round(freq_start + sign * freq_step * np.arange(n + 1), 10)


@dataclass
class SweepPoint:
    freq: float               # [Hz]
    regime: str               # P / QP / IN / EJ / DV
    ell_mean: float           # ell_m^num [m]
    ell_min: float            # [m]
    ell_max: float            # [m]
    poincare_spread: float    # [-]
    period_multiple: int
    theta_tip_max: float      # max |theta_L| over the window [rad]
    outcome: str
    t_event: Optional[float]  # time of loss within this point [s]

    def row(self) -> dict:
        return asdict(self)


@dataclass
class SweepResult:
    params: SystemParameters
    points: list = field(default_factory=list)
    settle_periods: int = 0
    average_periods: int = 60
    final_states: list = field(default_factory=list)

    @property
    def freqs(self) -> np.ndarray:
        return np.array([p.freq for p in self.points])

    def column(self, name: str) -> np.ndarray:
        return np.array([getattr(p, name) for p in self.points], dtype=float)

    def summary(self) -> dict:
        sustained = [p for p in self.points if p.regime in ("P", "QP", "UN")]
        lost = next((p for p in self.points if p.outcome != "sustained"), None)
        changes = []
        for a, b in zip(self.points[:-1], self.points[1:]):
            if a.regime != b.regime:
                changes.append({"freq": b.freq, "from": a.regime, "to": b.regime})
        return {
            # the last sustained point before the first loss (or of the whole sweep if none is lost)
            "last_sustained_freq": next((q.freq for q in reversed(self.points[:self.points.index(lost)])), None)
            if lost is not None else (sustained[-1].freq if sustained else None),
            "lost_at_freq": lost.freq if lost else None,
            "lost_outcome": lost.outcome if lost else None,
            "regime_changes": changes,
            "n_points": len(self.points),
            "settle_periods": self.settle_periods,
            "average_periods": self.average_periods,
            "params": self.params.to_dict(),
        }

    def save(self, out_dir) -> dict:
        """Write ``sweep.csv`` (one row per frequency) and ``summary.json`` in ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "sweep.csv", "w", newline="") as fh:
            fields = list(SweepPoint.__dataclass_fields__)
            w = csv.DictWriter(fh, fieldnames=fields)
            w.writeheader()
            for p in self.points:
                w.writerow(p.row())
        summ = self.summary()
        (out / "summary.json").write_text(json.dumps(summ, indent=2))
        return summ


def _as_start(initial, params: SystemParameters):
    """Accept a bare TipInitialState (at clock 0) wherever a start is expected."""
    if isinstance(initial, TipInitialState):
        return EngineState("reduced", 0.0, initial.phase, initial.x, initial.y, initial.vx, initial.vy, params)
    return initial


def _engine(engine: Optional[Engine], steps_per_period: int) -> Engine:
    return engine if engine is not None else ReducedEngine(steps_per_period=steps_per_period)


def _point(engine, params, freq, state, settle_periods, average_periods):
    p = params.replace(freq=float(freq))
    n_per = settle_periods + average_periods
    res = engine.run(p, n_per / p.freq, state, whole_periods=True)
    cls = classify(res.t, res.ell, p.freq, res.outcome, average_periods)
    theta_max = float("nan")
    if res.outcome == "sustained":
        sel = res.t >= res.t[-1] - average_periods / p.freq - 1e-12
        theta_max = float(np.abs(res.theta_tip[sel]).max())
    pt = SweepPoint(float(freq), cls.regime, cls.ell_mean, cls.ell_min, cls.ell_max, cls.poincare_spread,
                    cls.period_multiple, theta_max, res.outcome, res.t_event)
    return pt, res


def sweep(params: SystemParameters, freqs: Sequence[float], *, settle_periods: int = 200,
          average_periods: int = 60, initial: Optional[Start] = None, stop_at_loss: bool = True,
          steps_per_period: int = 100, progress: bool = True,
          callback: Optional[Callable] = None, engine: Optional[Engine] = None) -> SweepResult:
    """Continuation sweep over ``freqs`` (in the given order).

    Parameters
    ----------
    params : SystemParameters
        The system; its ``freq`` is replaced point by point.
    freqs : sequence of float
        Drive frequencies [Hz], in sweep order (see :func:`frequency_grid`).
    settle_periods, average_periods : int
        Periods run before the analysis window, and periods in it (the paper's k = 60).
    initial : start, optional
        Start of the first point (:mod:`reduced.engine`; a bare TipInitialState is accepted); default:
        the engine's ``default_start`` at ``freqs[0]``.
    stop_at_loss : bool
        Stop at the first point that is not sustained.
    steps_per_period : int
        RK4 steps per period of the default reduced engine (ignored when ``engine`` is given).
    callback : callable(point, result), optional
        Called after every point (for logging or saving time histories).
    engine : Engine, optional
        Default :class:`reduced.engine.ReducedEngine`.
    """
    if settle_periods < 0 or average_periods < 2:
        raise ParameterError(f"settle_periods = {settle_periods} must be >= 0 and average_periods = "
                             f"{average_periods} >= 2")
    freqs = list(freqs)
    engine = _engine(engine, steps_per_period)
    state = _as_start(initial, params) if initial is not None else engine.default_start
    out = SweepResult(params=params, settle_periods=settle_periods, average_periods=average_periods)
    for f in _progress(freqs, total=len(freqs), desc=f"sweep ({engine.name})", enabled=progress):
        if state is None:
            state = engine.default_start
        try:
            pt, res = _point(engine, params, f, state, settle_periods, average_periods)
        except ParameterError as e:       # the engine's default start does not exist at this frequency
            if isinstance(state, EngineState):
                raise
            nan = float("nan")
            out.points.append(SweepPoint(float(f), "UN", nan, nan, nan, nan, 0, nan, f"no start: {e}", None))
            out.final_states.append(None)
            if stop_at_loss:
                break
            state = None
            continue
        out.points.append(pt)
        if callback is not None:
            callback(pt, res)
        if res.outcome != "sustained":
            if stop_at_loss:
                break
            state = None      # restart the next point on the engine's default start
            out.final_states.append(None)
        else:
            state = res.final_state
            out.final_states.append(state)
    return out


# ---------------------------------------------------------------------------------------------------
# protocols
# ---------------------------------------------------------------------------------------------------

def loss_length(steps) -> Optional[float]:
    """The longest step mean of ell over a protocol's sustained steps [m] (``ProtocolResult.steps``, or the
    same dicts read back from a store); None if no step was sustained. Going down in frequency ell grows as f
    falls and a collapse only lowers a step's mean, so this is the last settled length before the loss."""
    ells = [s["ell_mean"] for s in steps if s["outcome"] == "sustained" and s.get("ell_mean")]
    return max(ells) if ells else None


#: Outcomes that lose the rod. 'diverged' ends a run too, but by a numerical failure (a MuJoCo guard, a
#: folded reduced rod beyond its table): it says nothing about where the rod would have been lost.
LOSS_OUTCOMES = ("injected", "ejected")


def _recorded(row: dict) -> Optional[float]:
    """The critical-value field of a frequency or amplitude protocol row, whatever its outcome."""
    return row.get("freq_critical", row.get("u_amp_critical"))


def critical_of(row: dict) -> Optional[float]:
    """The critical value of a protocol row (``freq_critical`` or ``u_amp_critical``, from
    :meth:`ProtocolResult.summary` or :func:`reduced.tasks.protocol`, also as read back from an older store
    that recorded the value in force at a divergence): the value if the run lost the rod, else None."""
    return _recorded(row) if row.get("outcome") in LOSS_OUTCOMES else None


def end_of(row: dict) -> Optional[float]:
    """The value in force when a protocol row's run ended (a loss or a divergence); None if it was sustained
    to the protocol's last step."""
    if row.get("outcome") == "sustained":
        return None
    v = row.get("end_value")
    return v if v is not None else _recorded(row)


@dataclass
class ProtocolResult:
    """Outcome of one experimental protocol run."""

    kind: str                      # 'amplitude' or 'frequency'
    critical_value: Optional[float]  # u_amp,cr [m] or f_cr [Hz]: the value in force when the rod was lost
    #                                  (outcome in LOSS_OUTCOMES); None if sustained to the end or diverged
    outcome: str                   # outcome that ended it ('injected', 'ejected', 'diverged' or 'sustained' at the limit)
    t_end: float                   # [s]
    steps: list                    # per step: dict(value, ell_mean, ell_min, ell_max, outcome, periods, t_start)
    params: SystemParameters
    engine: str = "reduced"
    start: Optional[dict] = None   # the start's description (name, origin)
    end_value: Optional[float] = None  # the value in force when the run ended (a loss or a divergence)
    message: str = ""              # the last run's reason for its outcome (why a divergence happened)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["params"] = self.params.to_dict()
        return d

    @property
    def last_sustained_value(self) -> Optional[float]:
        """The value of the last step the rod was sustained through; None if it was lost in the hold."""
        return next((s["value"] for s in reversed(self.steps) if s["outcome"] == "sustained"), None)

    def summary(self) -> dict:
        """The keys every command prints (``freq_critical`` or ``u_amp_critical``)."""
        crit = "u_amp_critical" if self.kind == "amplitude" else "freq_critical"
        return {"kind": self.kind, crit: self.critical_value, "outcome": self.outcome, "t_end": self.t_end,
                "end_value": self.end_value, "message": self.message,
                "n_steps": len(self.steps), "engine": self.engine, "start": self.start,
                "last_sustained_value": self.last_sustained_value, "params": self.params.to_dict()}


#: Periods at the end of each protocol step over which its ell_mean/min/max are taken.
STEP_WINDOW_PERIODS = 10


def _run_steps(engine, params, values, setter, hold_seconds, step_seconds, initial, kind, progress, record=None):
    state = initial
    t = 0.0
    steps = []
    start_info = None
    for j, v in enumerate(_progress(values, total=len(values), desc=f"protocol ({kind}, {engine.name})",
                                    enabled=progress)):
        p_new = setter(params, v)
        if j > 0 and kind == "amplitude":
            # the sleeve jumps from u_old to u_new at phase 0: keep the absolute tip position continuous
            state = state.sleeve_jumped(steps[-1]["value"] - v)
        seconds = hold_seconds if j == 0 else step_seconds
        if kind == "amplitude" and v == 0.0 and j > 0:
            seconds = max(seconds, ZERO_AMPLITUDE_SECONDS)   # undriven: it falls, give it the time
        n_per = max(1, int(round(seconds * p_new.freq)))
        res = engine.run(p_new, n_per / p_new.freq, state, whole_periods=True)
        if start_info is None:
            start_info = res.metadata.get("start_info", {"start": res.metadata.get("start")})
        if record is not None:
            record(res)
        # seconds actually run (the first step may be longer by < 1 period: starts off phase 0 run up to it)
        ran = (res.t_event if res.t_event is not None else float(res.t[-1])) - float(res.t[0])
        row = {"value": float(v), "outcome": res.outcome, "periods": n_per, "seconds": ran, "t_start": t}
        sel = res.t >= res.t[-1] - min(n_per, STEP_WINDOW_PERIODS) / p_new.freq - 1e-12
        row.update(ell_mean=float(res.ell[sel].mean()), ell_min=float(res.ell[sel].min()),
                   ell_max=float(res.ell[sel].max()))
        steps.append(row)
        # protocol time; engines keep their own clocks (MuJoCo re-bases it when the frequency changes)
        t = t + ran
        if res.outcome != "sustained":
            lost = float(v) if res.outcome in LOSS_OUTCOMES else None
            return ProtocolResult(kind, lost, res.outcome, float(t), steps, params, engine.name, start_info,
                                  end_value=float(v), message=res.message)
        state = res.final_state
    return ProtocolResult(kind, None, "sustained", float(t), steps, params, engine.name, start_info,
                          message="sustained to the protocol's last step")


def amplitude_protocol(params: SystemParameters, u_start: Optional[float] = None, *, u_step: float = 1e-4,
                       step_seconds: float = 10.0, hold_seconds: float = 60.0,
                       initial: Optional[Start] = None, steps_per_period: int = 100,
                       progress: bool = True, record=None, engine: Optional[Engine] = None) -> ProtocolResult:
    """Protocol (i): at fixed ``params.freq``, lower u_amp from ``u_start`` [m] by ``u_step`` [m] every
    ``step_seconds`` until the rod is lost. ``critical_value`` is u_amp,cr [m].

    ``initial``: the start (default the engine's ``default_start``); ``engine``: default the reduced model
    with ``steps_per_period`` RK4 steps per period."""
    u0 = params.u_amp if u_start is None else u_start
    if not (math.isfinite(u_step) and u_step > 0):
        raise ParameterError(f"u_step = {u_step!r} m must be > 0")
    if not (math.isfinite(u0) and u0 > 0):
        raise ParameterError(f"u_start = {u0!r} m must be > 0")
    n = int(math.floor(u0 / u_step + 1e-9))
    # down to u_amp = 0 (no drive: the rod must fall), so a critical value always exists in principle
    values = [max(0.0, round(u0 - j * u_step, 12)) for j in range(n + 1)]
    if values[-1] > 0.0:
        values.append(0.0)
    _check_seconds(step_seconds, hold_seconds)
    engine = _engine(engine, steps_per_period)
    state = _as_start(initial, params) if initial is not None else engine.default_start
    return _run_steps(engine, params, values, lambda p, v: p.replace(u_amp=v), hold_seconds, step_seconds, state,
                      "amplitude", progress, record)


def _check_seconds(step_seconds: float, hold_seconds: float) -> None:
    for name, v in (("step_seconds", step_seconds), ("hold_seconds", hold_seconds)):
        if not (math.isfinite(v) and 0 < v <= 1e5):
            raise ParameterError(f"{name} = {v!r} s must lie in (0, 1e5]")


def frequency_protocol(params: SystemParameters, freq_stop: float, *, freq_start: Optional[float] = None,
                       freq_step: float = 0.05, step_seconds: float = 15.0, hold_seconds: float = 60.0,
                       initial: Optional[Start] = None, steps_per_period: int = 100,
                       progress: bool = True, record=None, engine: Optional[Engine] = None) -> ProtocolResult:
    """Protocol (ii): at fixed u_amp, step the frequency from ``freq_start`` towards ``freq_stop`` by
    ``freq_step`` [Hz] every ``step_seconds`` until the rod is lost. ``critical_value`` is f_cr [Hz].

    ``initial``: the start at ``freq_start`` (default the engine's ``default_start``); ``engine``: default
    the reduced model with ``steps_per_period`` RK4 steps per period."""
    f0 = params.freq if freq_start is None else freq_start
    values = list(frequency_grid(f0, freq_stop, freq_step))
    _check_seconds(step_seconds, hold_seconds)
    engine = _engine(engine, steps_per_period)
    state = _as_start(initial, params) if initial is not None else engine.default_start
    return _run_steps(engine, params, values, lambda p, v: p.replace(freq=float(v)), hold_seconds, step_seconds,
                      state, "frequency", progress, record)


@dataclass
class CriticalCurve:
    """u_amp,cr(f) from protocol-(i) runs (the paper's Fig. 3)."""

    freqs: np.ndarray            # [Hz]
    u_critical: np.ndarray       # [m]; nan where no sustained start was found
    u_starts: np.ndarray         # amplitude of the sustained start used [m] (nan if none)
    starts: list                 # 'continuation' / 'counterphase' / 'hold' / None
    outcomes: list
    u_start: float
    params: SystemParameters

    def save(self, out_dir) -> dict:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "critical_curve.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["freq", "u_amp_critical", "u_amp_start", "start", "outcome"])
            for row in zip(self.freqs, self.u_critical, self.u_starts, self.starts, self.outcomes):
                w.writerow(row)
        summ = self.summary()
        (out / "summary.json").write_text(json.dumps(summ, indent=2))
        return summ

    def summary(self) -> dict:
        fin = lambda u: None if not np.isfinite(u) else float(u)  # noqa: E731
        return {"u_start": self.u_start, "params": self.params.to_dict(),
                "points": [{"freq": float(f), "u_amp_critical": fin(u), "u_amp_start": fin(us), "start": st,
                            "outcome": o}
                           for f, u, us, st, o in zip(self.freqs, self.u_critical, self.u_starts, self.starts,
                                                      self.outcomes)]}


def find_sustained_start(params: SystemParameters, amplitudes: Sequence[float], *, settle_periods: int = 300,
                         candidates: Sequence[Optional[Start]] = (), engine: Optional[Engine] = None):
    """A state at a whole period on a sustained orbit at ``params.freq``, trying each amplitude [m] in
    turn with the given candidate states, then the engine's default start, then hold-and-release at
    ell_m^-. Returns (state, u_amp, start_name) or (None, nan, None)."""
    engine = _engine(engine, 100)
    for u in amplitudes:
        p = params.replace(u_amp=float(u))
        tries = [(_as_start(c, p), "continuation") for c in candidates if c is not None]
        tries.append((engine.default_start, getattr(engine.default_start, "name", "default")))
        try:
            tries.append((HoldStart(ell_hold=default_ell_hold(p)), "hold"))
        except ParameterError:
            pass
        for state, name in tries:
            try:
                res = engine.run(p, settle_periods / p.freq, state, whole_periods=True)
            except ParameterError:     # a start that cannot be built here (e.g. beyond the rod's length)
                continue
            if res.outcome == "sustained":
                return res.final_state, float(u), name
    return None, float("nan"), None


def critical_curve(params: SystemParameters, freqs: Sequence[float], *, u_start: float = 0.005,
                   u_max: float = 0.010, settle_periods: int = 300, continuation_step: float = 0.05,
                   progress: bool = True, engine: Optional[Engine] = None, average_periods: int = 60,
                   **protocol_kw) -> CriticalCurve:
    """Trace u_amp,cr(f) from protocol-(i) runs, one per frequency in ``freqs``.

    Each run needs a sustained start. A continuation sweep at ``u_start`` [m] on a ``continuation_step``
    grid spanning ``freqs`` (not stopping at losses) provides one where the orbit can be followed; where
    it cannot, :func:`find_sustained_start` tries amplitudes from ``u_start`` up to ``u_max`` (the rig's
    10 mm) with fresh starts. A start that is lost in the protocol's own hold was a transient: the next
    larger amplitude is tried. Frequencies with no sustained start get nan (the reduced model has no
    sustained motion there at any tried amplitude); that is a result, not a failure.
    """
    freqs = [float(f) for f in freqs]
    engine = _engine(engine, 100)
    p = params.replace(u_amp=u_start)
    lo, hi = min(freqs), max(freqs)
    fine = frequency_grid(lo, hi, continuation_step)
    cont = sweep(p, fine, settle_periods=settle_periods, average_periods=average_periods, stop_at_loss=False,
                 progress=progress, engine=engine)
    by_freq = {round(pt.freq, 6): st for pt, st in zip(cont.points, cont.final_states)}
    amplitudes = [u_start] + [u for u in (1.5 * u_start, 2.0 * u_start, u_max) if u_start < u <= u_max]
    u_cr, u_st, starts, outcomes = [], [], [], []
    for f in _progress(freqs, desc="critical curve", enabled=progress):
        pf = p.replace(freq=f)
        cand = by_freq.get(round(f, 6))
        remaining, transients, pr = list(amplitudes), [], None
        while remaining:
            state, u0, how = find_sustained_start(pf, remaining, settle_periods=settle_periods,
                                                  candidates=[cand], engine=engine)
            if state is None:
                break
            pr = amplitude_protocol(pf, u0, initial=state, progress=False, engine=engine, **protocol_kw)
            if pr.last_sustained_value is not None:
                break
            # lost in the protocol's own hold at u0: the start was a transient, not a sustained state
            transients.append(f"{how} at {u0:g} m: {pr.outcome} in the protocol's hold")
            remaining, pr = [u for u in remaining if u > u0 + 1e-12], None
        if pr is None:
            u_cr.append(float("nan")); u_st.append(float("nan")); starts.append(None)
            outcomes.append(f"no sustained start for u_amp in [{u_start}, {u_max}] m"
                            + (f" ({'; '.join(transients)})" if transients else ""))
            continue
        u_cr.append(pr.critical_value if pr.critical_value is not None else float("nan"))
        u_st.append(u0); starts.append(how); outcomes.append(pr.outcome)
    return CriticalCurve(np.array(freqs), np.array(u_cr, float), np.array(u_st, float), starts, outcomes,
                         u_start, params)
