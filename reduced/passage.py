"""Passage through the damper's fold: where a frequency protocol loses the rod, against where the orbit ends.

Going down in frequency the reduced model's periodic orbit ends in a fold (:func:`reduced.floquet.orbit_fold`,
:func:`reduced.asymptotics.damped_fold`). Its slow mode is the weakly damped modulation pair (|mu| = 0.987 per
period for the light rod, the same all along the branch: its damping is the linear damper's), whose rotation
goes to zero at the fold. So the fold is that of a damped oscillator, not of a first-order system:

    x'' + gamma x' = A (f - f_fold) - x^2        (orbits for f > f_fold; x a coordinate along the slow mode)

The stable orbit is x* = sqrt(A (f - f_fold)) with stiffness k = 2 x*, so k^2 = 4 A (f - f_fold): linear in f.
:func:`fold_normal_form` measures k = lambda_1 lambda_2 and gamma = -(lambda_1 + lambda_2) of the modulation
pair (lambda = f ln mu, per second) on orbits next to the fold and fits k^2; A, gamma and f_fold are all a ramp
needs (any rescaling of x leaves them). With f = f_fold - r t, t = T tau and T = (A r)^(-1/5) the equation
becomes xi'' + gamma T xi' = -tau - xi^2: the escape lies r^(4/5) A^(-1/5) tau*(gamma T) past the fold, an
inertial passage (it tends to the first-order r^(2/3) law only when gamma T >> 1).
:meth:`FoldNormalForm.escape` integrates the normal form under any protocol f(t) from the stable orbit.

The normal form holds near the fold only. A protocol's large steps lose the rod well above it: a sudden step
moves the orbit by more than the distance to the basin's edge. :func:`step_threshold` measures, from a settled
orbit, the smallest single step that loses the rod (``benchmarks/bench_passage.txt``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from .floquet import FloquetResult, OrbitFold, orbit_fold, periodic_orbit
from .parameters import ParameterError, SystemParameters

__all__ = ["FoldNormalForm", "continue_orbit", "fold_normal_form", "slow_pair", "step_threshold"]


def slow_pair(orbit: FloquetResult) -> tuple:
    """(k [1/s^2], gamma [1/s]) of the slow pair of multipliers, as the oscillator lambda^2 + gamma lambda + k = 0
    with lambda = f ln(mu): the complex pair that turns slower, or near the fold the two real multipliers
    closest to +1."""
    mus = sorted(orbit.multipliers, key=lambda m: abs(1.0 - m))[:2]
    lam = [complex(np.log(complex(m))) * orbit.freq for m in mus]
    return float((lam[0] * lam[1]).real), float(-(lam[0] + lam[1]).real)


@dataclass(frozen=True)
class FoldNormalForm:
    """The damped saddle-node x'' + gamma x' = A delta - x^2 of the orbit branch's end, measured on the reduced
    model; delta = (f - freq_fold) on the orbits' side (-delta beyond the fold).

    Attributes
    ----------
    freq_fold : float
        f_fold [Hz] from the fit (k = 0 there); ``fold.freq`` is the last orbit the continuation found.
    strength : float
        A [1/(s^4 Hz)]: a quarter of the slope of k^2 against f.
    gamma : float
        The slow pair's damping [1/s] at the orbit nearest the fold.
    direction : float
        -1 where the branch ends going down in frequency (orbits above f_fold), +1 going up.
    freqs, stiffness : ndarray
        The orbits used [Hz] and their slow pair's k [1/s^2].
    fit_residual : float
        Largest |k^2 - fit| relative to the largest k^2 used: how straight k^2(f) is.
    fold : OrbitFold
        The continuation that located the branch's end.
    """

    freq_fold: float
    strength: float
    gamma: float
    direction: float
    freqs: np.ndarray
    stiffness: np.ndarray
    fit_residual: float
    fold: OrbitFold

    def _delta(self, freq: float) -> float:
        return -self.direction * (freq - self.freq_fold)

    def equilibrium(self, freq: float) -> float:
        """x* of the stable orbit at ``freq`` [Hz] (in the normal form's units; 0 at and beyond the fold)."""
        return math.sqrt(max(self.strength * self._delta(freq), 0.0))

    def time_scale(self, rate: float) -> float:
        """T = (A r)^(-1/5) [s] of a ramp of ``rate`` [Hz/s]."""
        if not (math.isfinite(rate) and rate > 0):
            raise ParameterError(f"rate = {rate!r} Hz/s must be a finite number > 0")
        return (self.strength * rate) ** -0.2

    def escape(self, freq_of_time: Callable[[float], float], t_end: float, *, freq_start: Optional[float] = None,
               breaks: Sequence[float] = (), depth: float = 50.0) -> Optional[float]:
        """Time [s] at which the normal form, started at rest on the stable orbit of ``freq_of_time(0)`` (or of
        ``freq_start``), passes x = -``depth`` x*(start): the rod has left the fold's basin. None if it stays
        within ``t_end``. ``freq_of_time`` must be smooth between the times in ``breaks`` (a staircase's
        steps), where the integration restarts."""
        from scipy.integrate import solve_ivp

        f0 = freq_of_time(0.0) if freq_start is None else freq_start
        x0 = self.equilibrium(f0)
        if x0 <= 0.0:
            raise ParameterError(f"freq_start = {f0} Hz lies at or beyond the fold ({self.freq_fold:.5f} Hz)")
        A, g = self.strength, self.gamma

        def gone(t, y):
            return y[0] + depth * x0
        gone.terminal = True
        edges = [0.0] + sorted(b for b in breaks if 0.0 < b < t_end) + [t_end]
        y = [x0, 0.0]
        for t0, t1 in zip(edges[:-1], edges[1:]):
            last = t1 - 1e-9 * (t1 - t0)      # a step's own frequency up to its end, not the next one's

            def rhs(t, y, last=last):
                return [y[1], A * self._delta(freq_of_time(min(t, last))) - y[0] * y[0] - g * y[1]]
            sol = solve_ivp(rhs, (t0, t1), y, events=gone, rtol=1e-9, atol=1e-12 * max(x0, 1e-12))
            if sol.t_events[0].size:
                return float(sol.t_events[0][0])
            y = sol.y[:, -1]
        return None

    def ramp_escape(self, rate: float, freq_start: float) -> Optional[float]:
        """The frequency [Hz] at which a ramp of ``rate`` [Hz/s] from ``freq_start`` leaves the fold's basin."""
        self.time_scale(rate)
        span = abs(freq_start - self.freq_fold) + 1.0
        t = self.escape(lambda t: freq_start + self.direction * rate * t, span / rate)
        return None if t is None else freq_start + self.direction * rate * t

    def step_threshold(self, freq: float, *, seconds: float = 150.0, tol: float = 1e-5) -> float:
        """The smallest single step [Hz] from rest on the orbit at ``freq`` after which the normal form leaves
        the fold's basin within ``seconds`` (the counterpart of :func:`step_threshold`)."""
        span = self._delta(freq)
        if span <= 0:
            raise ParameterError(f"freq = {freq} Hz lies at or beyond the fold ({self.freq_fold:.5f} Hz)")
        lo, hi = 0.0, span + tol
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            target = freq + self.direction * mid
            if self.escape(lambda t: target, seconds, freq_start=freq) is not None:
                hi = mid
            else:
                lo = mid
        return hi

    def staircase_escape(self, freqs: Sequence[float], step_seconds: float) -> Optional[float]:
        """The step frequency [Hz] of a staircase (``freqs``, ``step_seconds`` each, from rest on the first
        one's orbit) during which the rod leaves the fold's basin; None if it never does."""
        vals = [float(v) for v in freqs]
        if not (math.isfinite(step_seconds) and step_seconds > 0):
            raise ParameterError(f"step_seconds = {step_seconds!r} s must be > 0")
        t = self.escape(lambda t: vals[min(int(t // step_seconds), len(vals) - 1)], step_seconds * len(vals),
                        breaks=[step_seconds * j for j in range(1, len(vals))])
        return None if t is None else vals[min(int(t // step_seconds), len(vals) - 1)]


def fold_normal_form(params: SystemParameters, freq_stop: float, *, fold: Optional[OrbitFold] = None,
                     offsets: Sequence[float] = (0.0005, 0.001, 0.002, 0.004, 0.008),
                     resolution: float = 2e-4) -> FoldNormalForm:
    """Measure the damped saddle-node of the fold that ends the orbit branch from ``params.freq`` toward
    ``freq_stop``: the slow pair's k and gamma on orbits ``offsets`` [Hz] back from its last orbit, and the
    straight-line fit of k^2 against f.

    ``fold``: a finished :func:`reduced.floquet.orbit_fold` of the same branch (else one is run with
    ``resolution``). Raises ParameterError when the branch ends at the rod's end, not in a fold."""
    offs = sorted(float(o) for o in offsets)
    if len(offs) < 2 or offs[0] <= 0 or not all(math.isfinite(o) for o in offs):
        raise ParameterError(f"offsets = {offsets!r} Hz must be at least two finite numbers > 0")
    if fold is None:
        fold = orbit_fold(params, freq_stop, resolution=resolution)
    if fold.end != "fold":
        raise ParameterError(f"the branch from {params.freq} Hz ends at the rod's end ({fold.freq} Hz), not in a fold")
    direction = 1.0 if freq_stop > params.freq else -1.0
    orbits, prev = [], fold.orbit
    for o in offs:
        prev = periodic_orbit(params.replace(freq=round(fold.freq - direction * o, 9)), prev.state)
        orbits.append(prev)
    freqs = np.array([r.freq for r in orbits])
    k = np.array([slow_pair(r)[0] for r in orbits])
    slope, intercept = np.polyfit(freqs, k ** 2, 1)
    resid = float(np.max(np.abs(k ** 2 - (slope * freqs + intercept))) / np.max(k ** 2))
    return FoldNormalForm(freq_fold=float(-intercept / slope), strength=float(abs(slope)) / 4.0,
                          gamma=slow_pair(orbits[0])[1], direction=direction, freqs=freqs, stiffness=k,
                          fit_residual=resid, fold=fold)


def continue_orbit(params: SystemParameters, orbit: FloquetResult, freq: float, *,
                   max_step: float = 0.01) -> FloquetResult:
    """The periodic orbit at ``freq`` [Hz] by Newton continuation from ``orbit`` (of ``params`` at
    ``orbit.freq``): steps of at most ``max_step`` [Hz], halved where Newton fails or jumps to another orbit
    (more than 5 cm away), which near a fold is where the orbit moves fastest. Raises ParameterError when the
    step falls below 1e-5 Hz."""
    if not (math.isfinite(freq) and freq > 0):
        raise ParameterError(f"freq = {freq!r} Hz must be a finite number > 0")
    cur, step = orbit, min(0.002, max_step)
    sign = 1.0 if freq > orbit.freq else -1.0
    while sign * (freq - cur.freq) > 1e-9:
        f = round(cur.freq + sign * min(step, abs(freq - cur.freq)), 9)
        try:
            nxt = periodic_orbit(params.replace(freq=f), cur.state)
        except ParameterError:
            nxt = None
        if nxt is None or float(np.hypot(*(nxt.state[:2] - cur.state[:2]))) > 0.05:
            step *= 0.5
            if step < 1e-5:
                raise ParameterError(f"no orbit continuation from {cur.freq} Hz toward {freq} Hz")
            continue
        cur, step = nxt, min(1.5 * step, max_step)
    return cur


def step_threshold(params: SystemParameters, state, freq_stop: float, *, seconds: float = 150.0,
                   tol: float = 5e-4) -> float:
    """The smallest single frequency step [Hz] toward ``freq_stop`` that loses the rod from the settled orbit
    ``state`` (a tip state (x, y, vx, vy) at drive phase 0 at ``params.freq``, e.g. a
    :class:`~reduced.floquet.FloquetResult`'s), each trial run for ``seconds`` at the new frequency; bisection
    to ``tol`` [Hz]. Returns the step to ``freq_stop`` itself when even that keeps the rod."""
    from .dynamics import TipInitialState, simulate

    z = np.asarray(getattr(state, "state", state), float)
    for name, v in (("seconds", seconds), ("tol", tol)):
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"{name} = {v!r} must be a finite number > 0")
    span = abs(freq_stop - params.freq)
    sign = 1.0 if freq_stop > params.freq else -1.0

    def lost(step: float) -> bool:
        res = simulate(params.replace(freq=params.freq + sign * step), seconds, TipInitialState(*z, phase=0.0),
                       samples_per_period=4)
        return res.outcome != "sustained"

    if not lost(span):
        return span
    lo, hi = 0.0, span
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if lost(mid):
            hi = mid
        else:
            lo = mid
    return hi
