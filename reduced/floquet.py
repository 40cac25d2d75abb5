"""Floquet stability of the reduced model's periodic orbits, and the same multipliers measured on any engine.

A sustained periodic state is a fixed point z* of the period map P (the tip state (x, y, vx, vy) relative
to the sleeve, sampled at drive phase 0). Its Floquet multipliers are the eigenvalues of the monodromy
matrix dP/dz at z*. For the light rod they are two complex pairs:

* the **modulation pair** (the slower complex pair, rotation nu 0.05-0.20 per period over 1.1-3.4 Hz): the slow beat of the lateral oscillation
  against the drive and of ell with it, damped mostly by the lateral part of the tip damper;
* the **axial pair** (the faster one, nu 0.15-0.50): the tip bouncing along the rod in the configurational force's well,
  damped mostly by the axial part of the damper.

The paper (section 4) describes the loss of the sustained motion at the upper edge as periodic ->
quasi-periodic -> injection; here the first step is located exactly, as the frequency at which the
modulation pair leaves the unit circle (a Neimark-Sacker bifurcation, :func:`neimark_sacker`).

Two routes to the multipliers:

* :func:`periodic_orbit` (reduced model only): Newton on P(z) - z with a central-difference monodromy;
* :func:`ringdown` (any :class:`reduced.engine.Engine`): start on the reduced orbit with ``y_tip`` moved by
  ``dy``, record ell once per period and fit damped rotations to the stroboscopic sequence
  (:func:`fit_strobe_modes`). On the reduced model this reproduces :func:`periodic_orbit` (tested), so
  it measures the same quantity on the MuJoCo chain, whose state has no 4-vector to differentiate.

Where a ringdown does not decay, :func:`strobe_line` says what keeps it moving: the dominant line of the
strobe's late part (at the modulation pair's rotation: that mode, sustained) and its envelope.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .analysis import poincare
from .engine import Engine, EngineState, OrbitStart, mass_path, orbit_tip_state
from .parameters import ParameterError, SystemParameters, check_positive

__all__ = ["FloquetResult", "OrbitFold", "orbit_fold", "next_orbit", "mass_continuation_orbit", "periodic_orbit", "perturbed_orbit_state", "floquet_scan", "neimark_sacker", "neimark_sacker_status", "DampedRotation",
           "StrobeModes", "fit_strobe_modes", "StrobeLine", "strobe_line", "Ringdown", "ringdown"]

#: RK4 steps per period of the period map (the protocol runs use 100; 200 moves the multipliers by < 1e-5).
FLOQUET_STEPS_PER_PERIOD = 200
#: Central-difference steps of the monodromy: positions [m], velocities [m/s] (the map is smooth to
#: ~1e-12 in these units, so the truncation error ~h^2 stays below 1e-9 of the entries).
_FD_STEP = np.array([1e-7, 1e-7, 1e-5, 1e-5])


@dataclass(frozen=True)
class FloquetResult:
    """A periodic orbit of the reduced model and its Floquet multipliers.

    Attributes
    ----------
    freq : float
        Drive frequency f_bar [Hz].
    state : ndarray, shape (4,)
        Fixed point (x, y [m], vx, vy [m/s]) of the period map at drive phase 0.
    multipliers : ndarray of complex, shape (4,)
        Eigenvalues of the monodromy matrix, largest modulus first.
    residual : float
        |P(z*) - z*| in position [m] at the last Newton step.
    iterations : int
        Newton steps taken.
    """

    freq: float
    state: np.ndarray
    multipliers: np.ndarray
    residual: float
    iterations: int

    @property
    def moduli(self) -> np.ndarray:
        return np.abs(self.multipliers)

    @property
    def rotations(self) -> np.ndarray:
        """arg(mu) / 2 pi, in (-1/2, 1/2]: the fraction of a turn per drive period."""
        return np.angle(self.multipliers) / (2.0 * math.pi)

    def _pairs(self) -> list:
        """(modulus, rotation) of each complex pair (its member with arg > 0), slowest rotation first."""
        upper = [m for m in self.multipliers if m.imag > 0.0]
        if not _two_complex_pairs(self.multipliers):
            raise ValueError(f"expected two complex pairs of multipliers at {self.freq} Hz: {self.multipliers}")
        return sorted(((float(abs(m)), float(np.angle(m) / (2.0 * math.pi))) for m in upper), key=lambda p: p[1])

    def modulation(self) -> tuple:
        """(modulus, rotation) of the modulation pair: the complex pair that turns slower."""
        return self._pairs()[0]

    def axial(self) -> tuple:
        """(modulus, rotation) of the axial pair: the complex pair that turns faster."""
        return self._pairs()[1]


def _period_map(params: SystemParameters, z: np.ndarray, periods: int, steps_per_period: int, model_kw: dict):
    from .dynamics import TipInitialState, final_state, simulate

    # one sample per period: the map needs only the final state (the samples do not change the integration)
    res = simulate(params, periods / params.freq, TipInitialState(*z, phase=0.0), steps_per_period=steps_per_period,
                   samples_per_period=1, **model_kw)
    if res.outcome != "sustained":
        return None
    s = final_state(res)
    return np.array([s.x, s.y, s.vx, s.vy])


def periodic_orbit(params: SystemParameters, guess, *, steps_per_period: int = FLOQUET_STEPS_PER_PERIOD,
                   tol: float = 1e-12, max_iter: int = 25, detent=None, flare=None) -> FloquetResult:
    """Newton's method on P(z) - z from ``guess`` (a tip state (x, y, vx, vy) at drive phase 0, or a
    :class:`~reduced.dynamics.TipInitialState` there), with the monodromy by central differences.

    Converges to the period-1 orbit near the guess whether it is stable or not (beyond a Neimark-Sacker
    bifurcation the orbit persists, unstable, inside the quasi-periodic torus). ``detent`` and ``flare``
    are the model extensions of :func:`reduced.dynamics.simulate`. Raises ParameterError when the rod
    leaves the sleeve during a period map, J - I is singular or Newton does not converge.
    """
    if hasattr(guess, "as_array"):
        if abs(math.remainder(getattr(guess, "phase", 0.0), 2.0 * math.pi)) > 1e-9:
            raise ParameterError(f"guess.phase = {guess.phase!r}: the period map is taken at drive phase 0")
        guess = guess.as_array()
    z = np.array(guess, float)
    if z.shape != (4,) or not np.isfinite(z).all():
        raise ParameterError(f"guess = {guess!r} must be a finite tip state (x, y, vx, vy)")
    kw = {"detent": detent, "flare": flare}
    J = np.eye(4)
    res_pos = math.inf
    for it in range(1, max_iter + 1):
        pz = _period_map(params, z, 1, steps_per_period, kw)
        if pz is None:
            raise ParameterError(f"freq = {params.freq} Hz: the rod leaves the sleeve within a period from {z}")
        F = pz - z
        res_pos = float(np.hypot(F[0], F[1]))
        for k in range(4):
            dz = np.zeros(4)
            dz[k] = _FD_STEP[k]
            plus, minus = _period_map(params, z + dz, 1, steps_per_period, kw), _period_map(params, z - dz, 1,
                                                                                           steps_per_period, kw)
            if plus is None or minus is None:
                raise ParameterError(f"freq = {params.freq} Hz: the rod leaves the sleeve next to {z}")
            J[:, k] = (plus - minus) / (2.0 * _FD_STEP[k])
        try:
            step = np.linalg.solve(J - np.eye(4), -F)
        except np.linalg.LinAlgError as e:
            raise ParameterError(f"freq = {params.freq} Hz: singular monodromy at {z} (no isolated orbit; {e})")
        z = z + step
        if float(np.hypot(step[0], step[1])) < tol:
            break
    else:
        raise ParameterError(f"freq = {params.freq} Hz: Newton did not converge in {max_iter} steps "
                             f"(|P(z) - z| = {res_pos:.2e} m)")
    mu = np.linalg.eigvals(J)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    return FloquetResult(float(params.freq), z, mu, res_pos, it)


def floquet_scan(params: SystemParameters, freqs: Sequence[float], *, settle_periods: int = 300,
                 steps_per_period: int = FLOQUET_STEPS_PER_PERIOD, detent=None, flare=None,
                 guess=None) -> list:
    """:func:`periodic_orbit` along ``freqs``, each from the previous orbit settled for ``settle_periods``
    at the new frequency (from the counter-phase start for the first, unless ``guess`` is given). Stops
    at the first frequency where the rod leaves the sleeve while settling or Newton fails (the list then
    ends there): past the Neimark-Sacker point the settling run follows the growing torus, so the scan
    ends near the protocol's edge."""
    from .dynamics import counterphase_initial_state

    if guess is None:
        guess = counterphase_initial_state(params.replace(freq=float(freqs[0]))).as_array()
    z = np.asarray(guess, float)
    out = []
    kw = {"detent": detent, "flare": flare}
    for f in freqs:
        p = params.replace(freq=float(f))
        zs = _period_map(p, z, settle_periods, steps_per_period, kw) if settle_periods else z
        if zs is None:
            break
        try:
            r = periodic_orbit(p, zs, steps_per_period=steps_per_period, detent=detent, flare=flare)
        except ParameterError:
            break
        out.append(r)
        z = r.state
    return out


@dataclass(frozen=True)
class OrbitFold:
    """Where the reduced model's periodic orbit ends along a frequency continuation (:func:`orbit_fold`).

    Attributes
    ----------
    freq : float
        The last frequency [Hz] with a periodic orbit; the branch ends within ``resolution`` beyond it.
    resolution : float
        The step [Hz] below which the continuation stopped: the last step tried found no orbit at twice it,
        so the branch ends within 2 ``resolution`` beyond ``freq``.
    ell_mean, ell_max : float
        That orbit's mean and largest external length over one period [m].
    end : str
        'fold' where the branch ends inside the rod (going down: the damper's fold), 'rod end' where the last
        orbit comes within ``ROD_END_MARGIN`` of the rod's length L (the next one would eject the rod).
    orbit : FloquetResult
        That orbit and its multipliers (at a fold a real multiplier approaches +1).
    path : tuple
        (freq [Hz], ell_mean [m]) of every orbit on the way.
    """

    freq: float
    resolution: float
    ell_mean: float
    ell_max: float
    end: str
    orbit: FloquetResult
    path: tuple


#: An orbit whose largest ell comes within this of the rod's length L [m] ends the branch at the rod's end.
ROD_END_MARGIN = 2e-3
#: A Newton step of a continuation that moves the tip's phase-0 position by more than this [m] has jumped to
#: another orbit.
ORBIT_JUMP = 0.05


def _continuation_step(params: SystemParameters, orbit: FloquetResult, **kw) -> tuple:
    """(orbit of ``params`` by Newton from ``orbit``, None) or (None, why): Newton found none, or landed
    more than ``ORBIT_JUMP`` away (another orbit)."""
    try:
        nxt = periodic_orbit(params, orbit.state, **kw)
    except ParameterError as e:
        return None, str(e)
    if float(np.hypot(*(nxt.state[:2] - orbit.state[:2]))) > ORBIT_JUMP:
        return None, f"Newton jumped more than ORBIT_JUMP = {ORBIT_JUMP} m (another orbit)"
    return nxt, None


def next_orbit(params: SystemParameters, orbit: FloquetResult, freq: float, *,
               steps_per_period: int = FLOQUET_STEPS_PER_PERIOD, detent=None, flare=None) -> Optional[FloquetResult]:
    """One continuation step: the orbit of ``params`` at ``freq`` [Hz] by Newton from ``orbit``, or None where
    Newton finds none or lands more than ``ORBIT_JUMP`` away (another orbit)."""
    return _continuation_step(params.replace(freq=freq), orbit, steps_per_period=steps_per_period,
                              detent=detent, flare=flare)[0]


def mass_continuation_orbit(params: SystemParameters, start, *, steps_per_period: int = FLOQUET_STEPS_PER_PERIOD,
                            detent=None, flare=None) -> tuple:
    """The reduced model's orbit at ``params`` reached as the chain's mass continuation reaches its state:
    from the light rod (``start.light_rod_mass`` of rod, the tip carrying the rest of m_L + gamma L), whose
    orbit is the settled one of :class:`~reduced.engine.OrbitStart`, mass moves from the tip to the rod in
    steps of at most ``start.mass_step`` [kg], each orbit found by Newton (:func:`periodic_orbit`) from the
    last. A step whose Newton fails or jumps by more than ``ORBIT_JUMP`` to another orbit is retried with half
    the increment, down to ``start.min_mass_step``. ``start`` is a :class:`~reduced.engine.MassContinuationStart`;
    its settle and drift settings are the chain's and do not apply here (Newton needs no settling), and its
    ``tip_offset`` is the caller's to add to the final orbit (Newton would remove it from the light one).

    Newton follows an orbit whether it is stable or not; the chain follows what attracts. So the orbit
    reached must be stable: a final orbit with a multiplier of modulus >= 1 raises, where the chain would
    be on the torus around it or lost.

    Under a rule whose weight and lateral inertia differ (``rayleigh``, ``elastica``) the settled start from the
    asymptotic counter-phase state (one mass, the weight's) can fall outside the heavy rod's orbit's basin
    although that orbit exists and is stable; the continuation follows the orbit there from the light rod,
    where every rule coincides.

    Returns (FloquetResult at ``params``, path: one dict per attempted step with rod_mass [kg], step [kg], ok,
    max_multiplier, reason). Raises ParameterError when the light rod has no orbit, a step of
    ``min_mass_step`` fails, or the orbit reached is unstable.
    """
    target = params.rod_mass
    light, at = mass_path(params, start)
    ini, res = orbit_tip_state(at(light), OrbitStart(phase_fraction=0.0))
    if ini is None:
        raise ParameterError(f"start = 'mass-continuation': the reduced model at {light * 1e3:.1f} g of rod (where "
                             f"the continuation starts) is {res.outcome} within {OrbitStart().settle_periods} periods "
                             f"at freq = {params.freq} Hz, u_amp = {params.u_amp} m; no orbit to continue from")
    kw = dict(steps_per_period=steps_per_period, detent=detent, flare=flare)
    try:
        orbit = periodic_orbit(at(light), ini.as_array(), **kw)
    except ParameterError as e:
        raise ParameterError(f"start = 'mass-continuation': Newton finds no orbit at {light * 1e3:.1f} g of rod ({e})")
    path = [{"rod_mass": light, "step": 0.0, "ok": True, "max_multiplier": float(np.abs(orbit.multipliers[0])),
             "reason": "light rod"}]
    rod, step = light, start.mass_step
    while rod < target - 1e-12:
        step = min(step, target - rod)
        nxt = rod + step
        cand, why = _continuation_step(at(nxt), orbit, **kw)
        path.append({"rod_mass": nxt, "step": step, "ok": cand is not None,
                     "max_multiplier": None if cand is None else float(np.abs(cand.multipliers[0])),
                     "reason": why or "ok"})
        if cand is not None:
            orbit, rod = cand, nxt
            continue
        step /= 2.0
        if step < start.min_mass_step - 1e-12:
            raise ParameterError(f"start = 'mass-continuation': the reduced orbit is lost between {rod * 1e3:.2f} and "
                                 f"{nxt * 1e3:.2f} g of rod (step below min_mass_step = {start.min_mass_step} kg; {why})")
    mu = float(np.abs(orbit.multipliers[0]))
    if mu >= 1.0:
        raise ParameterError(f"start = 'mass-continuation': the reduced orbit reached at {target * 1e3:.1f} g of rod is "
                             f"unstable (|mu| = {mu:.4f} >= 1); no stable orbit to start on")
    return orbit, path


def _orbit_ell(params: SystemParameters, state: np.ndarray, steps_per_period: int, detent=None,
               flare=None) -> tuple:
    """(mean, max) of ell over one period of the orbit through ``state`` [m]."""
    from .dynamics import TipInitialState, simulate

    res = simulate(params, params.period, TipInitialState(*state, phase=0.0), steps_per_period=steps_per_period,
                   samples_per_period=steps_per_period, detent=detent, flare=flare)
    return float(np.mean(res.ell)), float(np.max(res.ell))


def orbit_fold(params: SystemParameters, freq_stop: float, *, step: float = 0.04, resolution: float = 5e-4,
               settle_periods: int = 300, steps_per_period: int = FLOQUET_STEPS_PER_PERIOD, detent=None,
               flare=None) -> OrbitFold:
    """Follow the periodic orbit from ``params.freq`` toward ``freq_stop`` [Hz] by Newton (each orbit the
    next one's guess), halving the step whenever Newton finds no orbit and growing it back by 1.5 after each
    orbit found, until the step is below ``resolution`` [Hz]: the end of the branch (going down, the damper's
    fold, :func:`reduced.asymptotics.damped_fold`). The first orbit is settled for ``settle_periods`` from the
    counter-phase start. ``detent`` and ``flare`` (:class:`~reduced.detent.Detent`, :class:`~reduced.flare.Flare`)
    give the exit a cell ripple, a drag or a flare, as in :func:`periodic_orbit`. Raises ParameterError when
    there is no orbit at ``params.freq`` or the branch reaches ``freq_stop`` (no end found)."""
    from .dynamics import counterphase_initial_state

    check_positive("step", step, "Hz")
    check_positive("resolution", resolution, "Hz")
    if resolution >= step:
        raise ParameterError(f"resolution = {resolution!r} Hz must be below the first step, {step!r} Hz")
    if not (math.isfinite(freq_stop) and freq_stop > 0 and freq_stop != params.freq):
        raise ParameterError(f"freq_stop = {freq_stop!r} Hz must be > 0 and differ from freq = {params.freq} Hz")
    exit_kw = {"detent": detent, "flare": flare}
    first = floquet_scan(params, [params.freq], settle_periods=settle_periods, steps_per_period=steps_per_period,
                         guess=counterphase_initial_state(params).as_array(), **exit_kw)
    if not first:
        raise ParameterError(f"freq = {params.freq} Hz: no periodic orbit to start the continuation from")
    last = first[0]
    max_step = step
    sign = 1.0 if freq_stop > params.freq else -1.0
    ell_mean, ell_max = _orbit_ell(params, last.state, steps_per_period, **exit_kw)
    path = [(last.freq, ell_mean)]
    while step >= resolution:
        f = round(last.freq + sign * step, 9)
        if sign * (f - freq_stop) > 0:
            raise ParameterError(f"the orbit continues to freq_stop = {freq_stop} Hz: no end of the branch found")
        nxt = next_orbit(params, last, f, steps_per_period=steps_per_period, **exit_kw)
        if nxt is None:
            step *= 0.5
            continue
        last = nxt
        ell_mean, ell_max = _orbit_ell(params.replace(freq=f), last.state, steps_per_period, **exit_kw)
        path.append((f, ell_mean))
        step = min(1.5 * step, max_step)
    end = "rod end" if params.rod_length - ell_max < ROD_END_MARGIN else "fold"
    return OrbitFold(freq=last.freq, resolution=step, ell_mean=ell_mean, ell_max=ell_max, end=end, orbit=last,
                     path=tuple(path))


def neimark_sacker(results: Sequence[FloquetResult]) -> Optional[float]:
    """The frequency [Hz] at which the modulation pair's modulus first crosses 1 along ``results`` (in
    their order), linearly interpolated; None if it stays inside the unit circle."""
    prev = None
    for r in _until_split(results):
        mod = r.modulation()[0]
        if mod >= 1.0:
            if prev is None:
                return r.freq
            (f0, m0) = prev
            return f0 + (1.0 - m0) * (r.freq - f0) / (mod - m0)
        prev = (r.freq, mod)
    return None


def neimark_sacker_status(results: Sequence[FloquetResult], freqs: Sequence[float]) -> tuple:
    """(crossing [Hz] or None, how the scan along ``freqs`` ended): 'crossed', or why it has no crossing
    (no orbit at its first frequency, past the crossing there already, or the scan ended before one)."""
    if not results:
        return None, f"no orbit at {float(freqs[0]):.2f} Hz"
    whole = _until_split(results)
    split = results[len(whole)] if len(whole) < len(results) else None
    if split is not None:
        real = max(abs(m) for m in split.multipliers if m.imag == 0.0)
        where = f"the modulation pair is real at {split.freq:.2f} Hz (largest real multiplier {real:.3f})"
    if not whole:
        return None, where
    if whole[0].modulation()[0] >= 1.0:
        return None, f"<= {whole[0].freq:.2f} (past it at the scan's start)"
    ns = neimark_sacker(whole)
    if ns is not None:
        return ns, "crossed"
    return None, f"none to {whole[-1].freq:.2f} " + (f"({where})" if split is not None else "(scan ended)")


def _two_complex_pairs(multipliers) -> bool:
    """Whether the four multipliers form two complex pairs (the modulation and the axial pair)."""
    return sum(1 for m in multipliers if m.imag > 0.0) == 2


def _until_split(results: Sequence[FloquetResult]) -> list:
    """The leading results whose multipliers form two complex pairs (a pair that turns real, past a fold or a
    divergence, ends a Neimark-Sacker scan)."""
    out = []
    for r in results:
        if not _two_complex_pairs(r.multipliers):
            break
        out.append(r)
    return out


@dataclass(frozen=True)
class DampedRotation:
    """One complex pair fitted to a stroboscopic sequence: s_k ~ A r^k cos(2 pi nu k + phi).

    modulus r [-] per drive period, rotation nu [turns per period], amplitude A [m]."""

    modulus: float
    rotation: float
    amplitude: float


@dataclass(frozen=True)
class StrobeModes:
    """Least-squares fit of c + sum of damped rotations to a stroboscopic sequence.

    Attributes
    ----------
    center : float
        Fixed point c [m].
    modes : tuple of DampedRotation
        In the order of the rotation guesses.
    rms : float
        Root-mean-square residual [m] (what the fit leaves: noise, other modes, saturation).
    n : int
        Samples fitted.
    """

    center: float
    modes: tuple
    rms: float
    n: int


def fit_strobe_modes(strobe, rotations: Sequence[float] = (0.15, 0.45), *, skip: int = 20,
                     modulus_bounds: tuple = (0.5, 1.2)) -> StrobeModes:
    """Fit s_k = c + sum_j A_j r_j^k cos(2 pi nu_j k + phi_j) to ``strobe[skip:]``.

    ``rotations`` are the starting guesses of nu_j (the reduced model's multipliers are good ones); each
    is bounded to +-40 % of its guess so the modes keep their identity. Several starting phases are
    tried; the best fit is returned. Raises ParameterError for fewer than 8 samples per parameter.
    """
    s = np.asarray(strobe, float)[skip:]
    n_par = 1 + 4 * len(rotations)
    if len(s) < 8 * n_par:
        raise ParameterError(f"strobe: {len(s)} samples after skip = {skip}; the fit of {len(rotations)} modes "
                             f"needs at least {8 * n_par}")
    from scipy.optimize import least_squares

    k = np.arange(len(s), dtype=float)

    def model(q):
        out = np.full_like(k, q[0])
        for j in range(len(rotations)):
            a, r, nu, ph = q[1 + 4 * j:5 + 4 * j]
            out += a * r ** k * np.cos(2.0 * math.pi * nu * k + ph)
        return out

    lo, hi = [-np.inf], [np.inf]
    for nu in rotations:
        lo += [0.0, modulus_bounds[0], 0.6 * nu, -4 * math.pi]
        hi += [np.inf, modulus_bounds[1], min(0.5, 1.4 * nu), 4 * math.pi]
    best = None
    spread = float(s.std()) or 1e-9
    for ph in (0.0, 2.0, 4.0):
        x0 = [float(s.mean())]
        for nu in rotations:
            x0 += [spread, 0.99, nu, ph]
        r = least_squares(lambda q: model(q) - s, x0, bounds=(lo, hi))
        if best is None or r.cost < best.cost:
            best = r
    q = best.x
    modes = tuple(DampedRotation(float(q[2 + 4 * j]), float(q[3 + 4 * j]), float(q[1 + 4 * j]))
                  for j in range(len(rotations)))
    return StrobeModes(float(q[0]), modes, float(math.sqrt(2.0 * best.cost / len(s))), len(s))


@dataclass(frozen=True)
class StrobeLine:
    """The dominant line of a stroboscopic sequence's late part, and its envelope over the whole run.

    A ringdown's strobe either decays to the fixed point or keeps moving. What keeps moving is told apart by
    this: a line at the modulation pair's rotation carrying most of the late power is that mode itself,
    sustained (a torus of the strobe map, or a mode too weakly damped to have decayed); a broad spectrum is not one
    mode; a line near rotation 0 is a slow drift of the fixed point.

    Attributes
    ----------
    rotation : float
        Rotation of the periodogram's peak over the tail [turns per period], in (0, 0.5].
    line_fraction : float
        Share of the tail's power (its mean and linear trend removed) within +-2/n_tail of the peak [-].
    envelope : tuple of float
        max - min of the strobe in consecutive windows of ``window`` periods, from the start [m].
    window : int
        Periods per envelope window.
    n_tail : int
        Samples in the tail.
    """

    rotation: float
    line_fraction: float
    envelope: tuple
    window: int
    n_tail: int

    @property
    def growth(self) -> float:
        """Last window's envelope over the first's [-] (below 1: decaying; about 1 or above: sustained or growing)."""
        return float(self.envelope[-1] / self.envelope[0]) if self.envelope[0] > 0 else math.inf


def strobe_line(strobe, *, window: int = 14, tail: float = 0.5) -> StrobeLine:
    """The dominant line of the last ``tail`` of ``strobe`` (a Hann-windowed periodogram of the detrended tail,
    zero-padded 16-fold, its peak refined by a parabola through the log power at the peak and its two neighbours)
    and the envelope of the whole sequence in windows of ``window`` periods (:class:`StrobeLine`). Raises
    ParameterError for a window outside [2, len / 2], a tail of fewer than 32 samples or a constant strobe."""
    s = np.asarray(strobe, float)
    if not (isinstance(window, (int, np.integer)) and 2 <= window <= len(s) // 2):
        raise ParameterError(f"window = {window!r} periods must be an integer in [2, {len(s) // 2}] "
                             f"(half the strobe's {len(s)} samples)")
    if not (math.isfinite(tail) and 0.0 < tail <= 1.0):
        raise ParameterError(f"tail = {tail!r} must lie in (0, 1] (the share of the strobe analysed)")
    h = s[len(s) - int(round(tail * len(s))):]
    if len(h) < 32:
        raise ParameterError(f"strobe: {len(h)} samples in the tail; the line needs at least 32")
    k = np.arange(len(h), dtype=float)
    h = h - np.polyval(np.polyfit(k, h, 1), k)
    n_fft = 16 * (1 << int(math.ceil(math.log2(len(h)))))
    power = np.abs(np.fft.rfft(h * np.hanning(len(h)), n_fft)) ** 2
    nu = np.fft.rfftfreq(n_fft)
    power[0] = 0.0
    if np.ptp(h) <= 1e-12 * max(float(np.abs(s).max()), 1e-300):      # rounding of the detrend only
        raise ParameterError("strobe: its tail is constant beyond a linear trend (no line to find)")
    j = int(np.argmax(power))
    peak = nu[j]
    if 0 < j < len(power) - 1:
        a, b, c = np.log(power[j - 1:j + 2] + 1e-300)
        if a - 2 * b + c < 0:
            peak += 0.5 * (a - c) / (a - 2 * b + c) * (nu[1] - nu[0])
    total = float(power.sum())
    near = np.abs(nu - nu[j]) <= 2.0 / len(h)
    env = tuple(float(s[i:i + window].max() - s[i:i + window].min()) for i in range(0, len(s) - window + 1, window))
    return StrobeLine(float(min(max(peak, 0.0), 0.5)), float(power[near].sum() / total),
                      env, int(window), int(len(h)))


@dataclass(frozen=True)
class Ringdown:
    """A ringdown run: the stroboscopic ell and the modes fitted to it.

    Attributes
    ----------
    engine : str
    freq : float
        f_bar [Hz].
    dy : float
        Axial offset of the start from the reduced orbit [m].
    outcome : str
        The run's outcome (a ringdown that is injected has no fit).
    strobe : ndarray
        ell [m] at t = t_0 + k / f_bar (the start's drive phase), k = 0, 1, ...
    fit : StrobeModes or None
    reference : FloquetResult or None
        The reduced model's multipliers at the same parameters, where its orbit exists.
    """

    engine: str
    freq: float
    dy: float
    outcome: str
    strobe: np.ndarray
    fit: Optional[StrobeModes]
    reference: Optional[FloquetResult]

    def row(self) -> dict:
        """Flat JSON-ready summary: the fitted and the reduced model's moduli and rotations."""
        out = {"engine": self.engine, "freq": self.freq, "dy": self.dy, "outcome": self.outcome,
               "periods": int(len(self.strobe))}
        if self.fit is not None:
            for name, m in zip(("modulation", "axial"), self.fit.modes):
                out[f"{name}_modulus"], out[f"{name}_rotation"] = m.modulus, m.rotation
                out[f"{name}_amplitude"] = m.amplitude
            out["fit_rms"], out["ell_center"] = self.fit.rms, self.fit.center
        if self.reference is not None:
            for name, (mod, rot) in (("modulation", self.reference.modulation()), ("axial", self.reference.axial())):
                out[f"reduced_{name}_modulus"], out[f"reduced_{name}_rotation"] = mod, rot
        return out


def perturbed_orbit_state(params: SystemParameters, dy: float, start: OrbitStart = OrbitStart(phase_fraction=0.25),
                          origin: str = "ringdown") -> EngineState:
    """The reduced model's settled orbit (``start``) with the tip moved by ``dy`` [m] along the sleeve axis,
    as an engine-neutral state any engine starts from (``origin`` names the start in its record). Raises
    ParameterError where the reduced model has no orbit at these parameters."""
    ini, settle = orbit_tip_state(params, start)
    if ini is None:
        raise ParameterError(f"freq = {params.freq} Hz: the reduced model has no orbit to start the {origin} on "
                             f"({settle.outcome})")
    return EngineState("reduced", 0.0, ini.phase, ini.x, ini.y + dy, ini.vx, ini.vy, params,
                       origin={"start": origin, "dy": dy})


def ringdown(engine: Engine, params: SystemParameters, duration: float, *, dy: float = 3e-3,
             start: OrbitStart = OrbitStart(phase_fraction=0.25), skip: int = 20,
             start_params: Optional[SystemParameters] = None) -> Ringdown:
    """Run ``engine`` for ``duration`` s from the reduced model's settled orbit (``start``) with the tip
    moved by ``dy`` along the sleeve axis, and fit the modulation and axial pairs to ell once per period.

    Both engines start from the same state, so the fitted moduli compare the engines' stability of the
    same orbit. The reduced model's own multipliers at these parameters ride along as ``reference``
    (Newton from its orbit at phase 0), and seed the fit's rotations. ``start_params`` (default
    ``params``) are the parameters whose orbit is the start: e.g. the default zeta for a run at zeta = 0,
    which has no settled orbit of its own.
    """
    if not (math.isfinite(dy) and abs(dy) <= 0.02):
        raise ParameterError(f"dy = {dy!r} m must lie in [-0.02, 0.02] (a perturbation of the orbit)")
    if not (math.isfinite(duration) and duration * params.freq >= 8 * 9 + skip):
        raise ParameterError(f"duration = {duration!r} s must cover at least {8 * 9 + skip} periods at "
                             f"{params.freq} Hz for the two-mode fit")
    sp = params if start_params is None else start_params
    if sp.replace(zeta=params.zeta, freq=params.freq) != params:
        raise ParameterError("start_params may differ from params only in zeta")
    if sp.freq != params.freq:
        raise ParameterError(f"start_params.freq = {sp.freq} Hz must equal params.freq = {params.freq} Hz")
    state = perturbed_orbit_state(sp, dy, start, origin="ringdown")
    reference = None
    try:
        whole, _ = orbit_tip_state(sp, OrbitStart(settle_periods=start.settle_periods, phase_fraction=0.0))
        reference = periodic_orbit(params, whole)
    except ParameterError:
        pass
    res = engine.run(params, duration, state)
    # once per period at the start's drive phase (engines differ in where their clock starts)
    _, strobe = poincare(res.t, res.ell, params.freq, math.fmod(res.t[0] * params.freq, 1.0))
    fit = None
    if res.outcome == "sustained":
        guesses = (0.15, 0.45)
        if reference is not None:
            guesses = (reference.modulation()[1], reference.axial()[1])
        fit = fit_strobe_modes(strobe, guesses, skip=skip)
    return Ringdown(engine.name, float(params.freq), float(dy), res.outcome, strobe, fit, reference)
