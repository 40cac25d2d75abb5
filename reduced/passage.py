"""Passage through the damper's fold: where a frequency protocol loses the rod, against where the orbit ends.

Going down in frequency the reduced model's periodic orbit ends in a fold (:func:`reduced.floquet.orbit_fold`,
:func:`reduced.asymptotics.damped_fold`). Its slow mode is the modulation pair of Floquet multipliers: weakly
damped, with a modulus per period that the linear damper keeps nearly fixed along the branch, and a rotation
that goes to zero at the fold. So the fold is that of a damped oscillator, not of a first-order system:

    x'' + c x' = A (f - f_fold) - x^2        (orbits for f > f_fold; x a coordinate along the slow mode)

The stable orbit is x* = sqrt(A (f - f_fold)) with stiffness k = 2 x*, so k^2 = 4 A (f - f_fold): straight in f.
:func:`fold_normal_form` measures the slow pair's k = lambda_1 lambda_2 and c = -(lambda_1 + lambda_2)
(lambda = f ln mu, per second) on orbits next to the fold and fits k^2; A, c and f_fold are all a protocol
needs (any rescaling of x leaves them). With f = f_fold - r t, t = T tau and T = (A r)^(-1/5) the equation
becomes xi'' + c T xi' = -tau - xi^2, which blows up r^(4/5) A^(-1/5) tau*(c T) past the fold: an inertial
passage, which tends to the first-order law 2.33811 r^(2/3) (A/c^2)^(-1/3) (the first zero of Ai) only when
c T >> 1. :meth:`FoldNormalForm.escape` integrates the normal form under any protocol f(t) from rest on the
stable orbit to its blow-up; ``benchmarks/bench_passage.txt`` sets it beside where the reduced model's ell
leaves the orbit and where the rod is injected.

The normal form holds near the fold only. A protocol's large steps lose the rod well above the fold: a sudden
step moves the orbit farther than that orbit's basin reaches. :func:`step_threshold` measures, from a settled
orbit, the smallest single step that loses the rod.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from .floquet import FloquetResult, OrbitFold, next_orbit, orbit_fold
from .parameters import ParameterError, SystemParameters, check_positive

__all__ = ["FoldNormalForm", "continue_orbit", "fold_normal_form", "slow_pair", "step_threshold"]


def slow_pair(orbit: FloquetResult) -> tuple:
    """(k [1/s^2], c [1/s]) of the orbit's slow pair as the oscillator lambda^2 + c lambda + k = 0, lambda =
    f ln(mu): the modulation pair (:meth:`~reduced.floquet.FloquetResult.modulation`) while both pairs are
    complex; next to the fold, where the modulation pair has split onto the real axis, its two real
    multipliers."""
    mus = orbit.multipliers
    real = [float(m.real) for m in mus if abs(m.imag) <= 1e-12 * max(1.0, abs(m))]
    if not real:
        modulus, rotation = orbit.modulation()
        lam = complex(math.log(modulus), 2.0 * math.pi * rotation) * orbit.freq
        return float(abs(lam) ** 2), float(-2.0 * lam.real)
    if len(real) < 2 or any(m <= 0.0 for m in real):
        raise ParameterError(f"the orbit at {orbit.freq} Hz has no slow pair of the damped fold: multipliers {mus}")
    m1, m2 = sorted(real, key=lambda m: abs(1.0 - m))[:2]
    l1, l2 = math.log(m1) * orbit.freq, math.log(m2) * orbit.freq
    return l1 * l2, -(l1 + l2)


def _bisect(lost: Callable[[float], bool], hi: float, tol: float) -> float:
    """The smallest step in (0, hi] with ``lost(step)`` true, to ``tol`` (``lost(hi)`` must be true)."""
    lo = 0.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if lost(mid):
            hi = mid
        else:
            lo = mid
    return hi


@dataclass(frozen=True)
class FoldNormalForm:
    """The damped saddle-node x'' + c x' = A delta - x^2 of the orbit branch's end, measured on the reduced
    model; delta = f - freq_fold on the orbits' side, negative beyond the fold.

    Attributes
    ----------
    freq_fold : float
        f_fold [Hz] from the fit (k = 0 there); ``fold.freq`` is the last orbit the continuation found.
    unfolding : float
        A [1/(s^4 Hz)]: a quarter of the slope of k^2 against f.
    damping_rate : float
        c [1/s]: the slow pair's damping at the orbit nearest the fold.
    direction : float
        -1 where the branch ends going down in frequency (orbits above f_fold), +1 going up.
    freqs, slow_stiffness : ndarray
        The orbits used [Hz] and their slow pair's k [1/s^2].
    fit_residual : float
        Largest |k^2 / fit - 1| over those orbits: how straight k^2(f) is.
    fold : OrbitFold
        The continuation that located the branch's end.
    """

    freq_fold: float
    unfolding: float
    damping_rate: float
    direction: float
    freqs: np.ndarray
    slow_stiffness: np.ndarray
    fit_residual: float
    fold: Optional[OrbitFold]

    def _delta(self, freq: float) -> float:
        return -self.direction * (freq - self.freq_fold)

    def equilibrium(self, freq: float) -> float:
        """x* of the stable orbit at ``freq`` [Hz] (in the normal form's units; 0 at and beyond the fold)."""
        return math.sqrt(max(self.unfolding * self._delta(freq), 0.0))

    def time_scale(self, rate: float) -> float:
        """T = (A r)^(-1/5) [s] of a ramp of ``rate`` [Hz/s]."""
        check_positive("rate", rate, "Hz/s")
        return (self.unfolding * rate) ** -0.2

    def escape(self, freq_of_time: Callable[[float], float], t_end: float, *, freq_start: Optional[float] = None,
               breaks: Sequence[float] = (), blow_up: float = 1e4) -> Optional[float]:
        """Time [s] at which the normal form, started at rest on the stable orbit of ``freq_of_time(0)`` (or of
        ``freq_start``), blows up: x passes -``blow_up`` x*(start), from where x ~ -6/(t* - t)^2 reaches -inf
        within sqrt(6 / (blow_up x*)) s. None if it does not within ``t_end`` [s]. ``freq_of_time`` must be
        smooth between the times in ``breaks`` (a staircase's steps); each piece is integrated on its own and
        sees only its own frequencies."""
        from scipy.integrate import solve_ivp

        check_positive("t_end", t_end, "s")
        if not (math.isfinite(blow_up) and blow_up > 1.0):
            raise ParameterError(f"blow_up = {blow_up!r} must be a finite number > 1")
        f0 = freq_of_time(0.0) if freq_start is None else freq_start
        x0 = self.equilibrium(f0)
        if x0 <= 0.0:
            raise ParameterError(f"freq_start = {f0} Hz lies at or beyond the fold ({self.freq_fold:.5f} Hz)")
        A, c = self.unfolding, self.damping_rate

        def gone(t, y):
            return y[0] + blow_up * x0
        gone.terminal = True
        edges = [0.0] + sorted(b for b in breaks if 0.0 < b < t_end) + [t_end]
        y = [x0, 0.0]
        for t0, t1 in zip(edges[:-1], edges[1:]):
            first, last = t0 + 1e-9 * (t1 - t0), t1 - 1e-9 * (t1 - t0)

            def rhs(t, y, first=first, last=last):
                f = freq_of_time(min(max(t, first), last))
                return [y[1], A * self._delta(f) - y[0] * y[0] - c * y[1]]
            sol = solve_ivp(rhs, (t0, t1), y, events=gone, rtol=1e-9, atol=1e-12 * x0)
            if sol.t_events[0].size:
                return float(sol.t_events[0][0])
            y = sol.y[:, -1]
        return None

    def ramp_escape(self, rate: float, freq_start: float) -> Optional[float]:
        """The frequency [Hz] at which a ramp of ``rate`` [Hz/s] from rest on the orbit at ``freq_start`` blows
        up (followed until it is twice its start's distance plus 1 Hz past the fold). A start close to the
        fold is not adiabatic: the ramp's onset sets the slow mode ringing."""
        self.time_scale(rate)
        span = 2.0 * abs(freq_start - self.freq_fold) + 1.0
        t = self.escape(lambda t: freq_start + self.direction * rate * t, span / rate)
        return None if t is None else freq_start + self.direction * rate * t

    def step_threshold(self, freq: float, *, seconds: float = 150.0, tol: float = 1e-5) -> float:
        """The smallest single step [Hz] from rest on the orbit at ``freq`` after which the normal form blows up
        within ``seconds`` (the counterpart of :func:`step_threshold`), to ``tol`` [Hz]."""
        check_positive("seconds", seconds, "s")
        check_positive("tol", tol, "Hz")
        span = self._delta(freq)
        if span <= 0:
            raise ParameterError(f"freq = {freq} Hz lies at or beyond the fold ({self.freq_fold:.5f} Hz)")

        def lost(step: float) -> bool:
            target = freq + self.direction * step
            return self.escape(lambda t: target, seconds, freq_start=freq) is not None
        return _bisect(lost, span + tol, tol)

    def staircase_escape(self, freqs: Sequence[float], step_seconds: float) -> Optional[float]:
        """The step frequency [Hz] of a staircase (``freqs``, ``step_seconds`` each, from rest on the first
        one's orbit) during which the normal form blows up; None if it never does."""
        vals = [float(v) for v in freqs]
        check_positive("step_seconds", step_seconds, "s")
        if not vals:
            raise ParameterError("freqs must hold at least one frequency")

        def index(t: float) -> int:
            return min(int(t // step_seconds), len(vals) - 1)
        t = self.escape(lambda t: vals[index(t)], step_seconds * len(vals),
                        breaks=[step_seconds * j for j in range(1, len(vals))])
        return None if t is None else vals[index(t)]


def continue_orbit(params: SystemParameters, orbit: FloquetResult, freq: float, *,
                   max_step: float = 0.01) -> FloquetResult:
    """The periodic orbit at ``freq`` [Hz] by Newton continuation from ``orbit`` (of ``params`` at
    ``orbit.freq``): steps of at most ``max_step`` [Hz], halved where :func:`reduced.floquet.next_orbit` finds
    none, which near a fold is where the orbit moves fastest. Raises ParameterError when the step falls below
    1e-5 Hz."""
    check_positive("freq", freq, "Hz")
    check_positive("max_step", max_step, "Hz")
    cur, step = orbit, min(0.002, max_step)
    sign = 1.0 if freq > orbit.freq else -1.0
    while sign * (freq - cur.freq) > 1e-9:
        nxt = next_orbit(params, cur, round(cur.freq + sign * min(step, abs(freq - cur.freq)), 9))
        if nxt is None:
            step *= 0.5
            if step < 1e-5:
                raise ParameterError(f"no orbit continuation from {cur.freq} Hz toward {freq} Hz")
            continue
        cur, step = nxt, min(1.5 * step, max_step)
    return cur


def fold_normal_form(params: SystemParameters, freq_stop: float, *, fold: Optional[OrbitFold] = None,
                     offsets: Sequence[float] = (0.0005, 0.001, 0.002, 0.004, 0.008),
                     resolution: float = 2e-4) -> FoldNormalForm:
    """Measure the damped saddle-node of the fold that ends the orbit branch from ``params.freq`` toward
    ``freq_stop``: the slow pair's k and c on orbits ``offsets`` [Hz] back from its last orbit, and the
    straight-line fit of k^2 against f.

    ``fold``: a finished :func:`reduced.floquet.orbit_fold` of the same branch (else one is run with
    ``resolution``). Raises ParameterError when the branch ends at the rod's end, when an orbit used is not
    stable or its slow pair not that of a damped fold (k > 0), or when the fitted fold lies farther from the
    last orbit than twice the continuation's resolution plus the first offset."""
    offs = sorted(float(o) for o in offsets)
    if len(offs) < 2 or offs[0] <= 0 or not all(math.isfinite(o) for o in offs):
        raise ParameterError(f"offsets = {offsets!r} Hz must be at least two finite numbers > 0")
    if fold is None:
        fold = orbit_fold(params, freq_stop, resolution=resolution)
    if fold.end != "fold":
        raise ParameterError(f"the branch from {params.freq} Hz ends at the rod's end ({fold.freq} Hz), not in a fold")
    first, last = fold.path[0][0], fold.path[-1][0]
    direction = (1.0 if last > first else -1.0) if len(fold.path) > 1 else (1.0 if freq_stop > params.freq else -1.0)
    orbits, prev = [], fold.orbit
    for o in offs:
        prev = continue_orbit(params, prev, round(fold.freq - direction * o, 9))
        orbits.append(prev)
    pairs = [slow_pair(r) for r in orbits]
    for r, (k, _) in zip(orbits, pairs):
        if k <= 0 or np.any(r.moduli >= 1.0):
            raise ParameterError(f"the orbit at {r.freq} Hz is not a stable orbit of a damped fold "
                                 f"(k = {k:.3g} 1/s^2, |mu| = {r.moduli})")
    freqs = np.array([r.freq for r in orbits])
    k = np.array([p[0] for p in pairs])
    slope, intercept = np.polyfit(freqs, k ** 2, 1)
    freq_fold = float(-intercept / slope)
    if abs(freq_fold - fold.freq) > 2.0 * fold.resolution + offs[0]:
        raise ParameterError(f"the fitted fold {freq_fold:.5f} Hz lies {abs(freq_fold - fold.freq):.2e} Hz from "
                             f"the last orbit {fold.freq:.5f} Hz: no saddle-node there")
    resid = float(np.max(np.abs(k ** 2 / (slope * freqs + intercept) - 1.0)))
    return FoldNormalForm(freq_fold=freq_fold, unfolding=float(abs(slope)) / 4.0, damping_rate=pairs[0][1],
                          direction=direction, freqs=freqs, slow_stiffness=k, fit_residual=resid, fold=fold)


def step_threshold(params: SystemParameters, state, freq_stop: float, *, seconds: float = 150.0,
                   tol: float = 5e-4) -> float:
    """The smallest single frequency step [Hz] toward ``freq_stop`` that loses the rod from the settled orbit
    ``state`` (a tip state (x, y, vx, vy) at drive phase 0 at ``params.freq``, or a
    :class:`~reduced.floquet.FloquetResult`), each trial run for ``seconds`` at the new frequency; bisection to
    ``tol`` [Hz]. Returns inf when even the step to ``freq_stop`` keeps the rod."""
    from .dynamics import TipInitialState, simulate

    z = np.asarray(getattr(state, "state", state), float)
    if z.shape != (4,) or not np.isfinite(z).all():
        raise ParameterError(f"state = {state!r} must be a finite tip state (x, y, vx, vy)")
    check_positive("seconds", seconds, "s")
    check_positive("tol", tol, "Hz")
    check_positive("freq_stop", freq_stop, "Hz")
    if freq_stop == params.freq:
        raise ParameterError(f"freq_stop = {freq_stop!r} Hz must differ from freq = {params.freq} Hz")
    span = abs(freq_stop - params.freq)
    sign = 1.0 if freq_stop > params.freq else -1.0

    def lost(step: float) -> bool:
        res = simulate(params.replace(freq=params.freq + sign * step), seconds, TipInitialState(*z, phase=0.0),
                       samples_per_period=4)
        return res.outcome != "sustained"

    return _bisect(lost, span, tol) if lost(span) else math.inf
