r"""The exit's axial drag, measured by pulling the bent rod through the guide at a constant speed, or by
shaking it axially as the orbit slides.

The chain's exit force fitted along a sustained orbit (:func:`reduced.detent.fit_exit_force`) holds a part
proportional to the sliding rate, -(d_0 + d_2 theta_L^2) d ell/dt, and that drag moves the reduced model's
upper island edge most of the way to the chain's (README, "the exit's axial drag"). Fitted on a quasi-periodic
trajectory it scatters by 20-50 % between starts 1 nm apart. This module measures the sliding drag alone,
without the orbit: gravity and the drive off, a dead transverse load P on the tip, the rod's axial position
prescribed through the equality ``rod_hold`` at a constant speed v out of the guide and then in through the
same window of external lengths. The guide's axial contact force averaged over the window (whole cells, so
the cell detent averages out) is F_out while ell grows and F_in while it shrinks; the static part is the
same both ways (P sin theta_L, exact for any frictionless guide: ``mjsim.validation``), so

    drag = (F_in - F_out) / (2 v)        [N s/m]

is the axial force per unit sliding rate that the guide adds; what is even in v cancels. The static force is
taken out sample by sample (F - P_eff sin theta_L, P_eff the tip load less the tip mass's lateral inertia), so
that a tip still ringing from the start does not enter.

:func:`exit_shake` prescribes instead ell(t) = ell + A sin(2 pi f t), the to-and-fro slide of a sustained orbit
(at twice its drive frequency), and fits the same residual's part that opposes d ell/dt. :func:`exit_bending_shake`
holds ell and swings the tip instead, so that the rod turns in the exit without sliding: what the guide's contacts
dissipate then is the exit's bending-rate damping, per unit theta_L'^2. :class:`DragTable`
carries the measured drags to the reduced model as they are, :class:`DragLaw` as d_0 + d_2 theta_L^2.

The same pulls give an energy check of the measurement: with material damping in the hinges
(``ModelSettings.hinge_damping`` c, each hinge's damper c k_j) the power the hinges dissipate,
sum_j c k_j q_j'^2, is part of what the pull works against, so drag >= P_hinge / v^2, with equality
where the contacts dissipate nothing.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Optional

import mujoco
import numpy as np

from reduced.detent import Detent
from reduced.parameters import ParameterError, SystemParameters, check_positive
from .builder import ModelSettings, build_model, segment_lengths
from .root import root_for
from .simulation import GUIDE_KINDS, ContactLedger, Simulation

__all__ = ["PullThrough", "AxialShake", "BendingShake", "DragLaw", "DragTable", "exit_pull_through", "exit_shake",
           "exit_bending_shake", "exit_ds_at", "cell_ripple", "settled_bent_rod", "PROFILE_EDGES"]

#: Lateral damping ratio of the tip while the bent rod settles before a pull (switched off for the pull).
SETTLE_ZETA = 0.5
#: Rod length pulled before the measured window, so that the speed is steady there [m per m/s of speed].
PRE_ROLL_TIME = 0.15
#: Drive cycles over which a shake's amplitude rises as a raised cosine before the measured cycles.
SHAKE_RAMP_CYCLES = 2
#: Edges of the contact heights above the exit [m] over which a pull resolves what the contacts dissipate
#: (``PullThrough.profile_drag``): 1 mm bins from 20 mm inside the walls to the flare's default top; contacts
#: outside fall in the end bins.
PROFILE_EDGES = np.round(np.arange(-0.020, 0.0505, 0.001), 6)
#: Least span of a pull's samples, in cells, over which its cell ripple is fitted (NaN below).
RIPPLE_SPAN = 0.9
#: Time over which the prescribed speed rises from 0 to v as a raised cosine [s]: about one period of the tip's
#: lateral mode (2.5 Hz at ell = 0.44 m), so that the start hardly rings it.
RAMP_TIME = 0.4


@dataclass(frozen=True)
class PullThrough:
    """One pull-through measurement (SI units).

    Attributes
    ----------
    ell : float
        Centre of the measured window of external lengths [m].
    window : float
        Width of the window [m] (``cells`` whole cells of the exit's ds).
    tip_force : float
        Dead transverse tip load P [N].
    speed : float
        Sliding speed |d ell/dt| [m/s].
    ds : float
        The chain's segment length where the rod passes the exit [m].
    force_out, force_in : float
        Mean axial guide force on the rod over the window while ell grows / shrinks [N].
    drag : float
        The drag [N s/m]: the difference of the two directions' mean residual F - P_eff sin theta_L, over
        2 speed (P_eff = P less the tip mass's lateral inertia, so that a ringing tip, whose load changes
        the static force, does not enter).
    drag_error : float
        Its standard error from the window's cells [N s/m]: the scatter of the drag cell by cell over
        sqrt(cells) (each cell holds a whole ripple period; NaN for one cell). It counts what varies from cell
        to cell (a ringing tip, contact chatter), not what a whole pull shares.
    drag_cells : tuple of float
        The drag cell by cell over the window, in increasing ell [N s/m] (their mean is ``drag``).
    drag_raw : float
        (force_in - force_out) / (2 speed) [N s/m]: the same without the static force taken out.
    theta_tip : float
        Mean tip rotation theta_L over the window (both directions) [rad].
    force_exact : float
        Mean P_eff sin theta_L over the window (both directions) [N].
    hinge_drag : float
        Mean power the hinges' dampers dissipate over the window, over speed^2 [N s/m] (0 without hinge
        damping).
    contact_drag : float
        Mean power the guide's contacts dissipate over the window (their work on the relative motion less the
        change of the energy in their penetration, :meth:`mjsim.simulation.Simulation.guide_contact_power`),
        over speed^2 [N s/m]: the drag's share that the contacts' damping takes, measured by energy rather
        than by force.
    speed_error : float
        Largest relative deviation of the measured d ell/dt from the prescribed speed in the window [-].
    profile_drag : tuple of float
        What the contacts dissipate over the window (``contact_drag``, their work less the change of the
        energy stored in their penetration) by the contact's height above the exit in the bins of
        PROFILE_EDGES, over speed^2 [N s/m per bin], both directions' mean; it sums to ``contact_drag``. A bin
        can be negative where the contacts there give back work that others took (a load passed on).
    kind_drag : tuple of float
        The same summed by the guide geom touched, in the order of :data:`mjsim.simulation.GUIDE_KINDS`.
    ripple : float
        Amplitude of the residual F - P_eff sin theta_L's first harmonic in ell over the cell ds [N], both
        directions' mean (:func:`cell_ripple`): the chain's cell detent as the pull meets it (NaN where the
        window's samples span less than RIPPLE_SPAN of a cell).
    """

    ell: float
    window: float
    tip_force: float
    speed: float
    ds: float
    force_out: float
    force_in: float
    drag: float
    drag_error: float
    drag_cells: tuple
    drag_raw: float
    theta_tip: float
    force_exact: float
    hinge_drag: float
    contact_drag: float
    speed_error: float
    profile_drag: tuple = ()
    kind_drag: tuple = ()
    ripple: float = math.nan

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class AxialShake:
    """The exit's drag under the orbit's own kind of axial motion (:func:`exit_shake`; SI units).

    Attributes
    ----------
    ell, tip_force, freq, amplitude : float
        Mean external length [m], dead transverse tip load P [N], frequency [Hz] and amplitude [m] of the
        prescribed ell(t) = ell + amplitude sin(2 pi freq t).
    ds : float
        The chain's segment length at the exit [m].
    cycles : int
        Cycles measured (after SHAKE_RAMP_CYCLES of ramp).
    drag : float
        The part of the guide's axial force less its static part (:func:`exit_shake`) that opposes d ell/dt
        [N s/m], fitted with a constant, a stiffness in ell and the cell ripple's first two harmonics.
    drag_error : float
        Its standard error: the scatter of the same fit cycle by cycle over sqrt(cycles) [N s/m].
    stiffness : float
        The in-phase part of what the static part leaves, d(F - static)/d ell [N/m] (without the tip's axial
        inertia in the static part it would be -m (2 pi freq)^2 (1 - cos theta_L): -18 N/m at 0.43 rad).
    theta_tip : float
        Mean tip rotation [rad].
    speed_rms : float
        rms of d ell/dt [m/s].
    hinge_drag : float
        Power the hinges' dampers dissipate over <ell'^2> [N s/m] (0 without hinge damping): the energy
        identity drag >= hinge_drag holds as for a pull.
    """

    ell: float
    tip_force: float
    freq: float
    amplitude: float
    ds: float
    cycles: int
    drag: float
    drag_error: float
    stiffness: float
    theta_tip: float
    speed_rms: float
    hinge_drag: float

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class BendingShake:
    """The exit's dissipation when the rod turns in it without sliding (:func:`exit_bending_shake`; SI units).

    Attributes
    ----------
    ell, tip_force, freq : float
        External length held [m], amplitude of the transverse tip load P(t) = P sin(2 pi freq t) [N] and its
        frequency [Hz].
    ds : float
        The chain's segment length at the exit [m].
    cycles : int
        Cycles measured (after SHAKE_RAMP_CYCLES of ramp).
    theta_amplitude : float
        Largest |theta_L| over the measured cycles [rad].
    theta_rate_rms : float
        rms of d theta_L/dt [rad/s].
    ell_rate_rms : float
        rms of d ell/dt [m/s] (the hold's compliance: the rod barely slides).
    contact_power : float
        Mean power the guide's contacts dissipate (their work less the change of the energy in their
        penetration, :meth:`mjsim.simulation.Simulation.guide_contact_power`) [W].
    contact_power_error : float
        Its standard error from the cycles' scatter [W].
    theta_rate_damping : float
        contact_power / <theta_L'^2> [N m s]: the C of the Rayleigh function C theta_L'^2 / 2 that would
        dissipate as much (reduced.detent's ``theta_rate_damping``); with a slide it counts the slide's
        dissipation too.
    slide_amplitude, slide_phase : float
        The prescribed slide ell(t) = ell + slide_amplitude sin(4 pi freq t + slide_phase) [m], [rad] (0: none).
    t, theta_tip, ell_samples, ell_rate : numpy.ndarray
        The measured cycles' samples: time from the swing's start [s], theta_L [rad], ell [m], d ell/dt [m/s]
        (so that any drag law D(theta_L) can be weighed on the same motion).
    """

    ell: float
    tip_force: float
    freq: float
    ds: float
    cycles: int
    theta_amplitude: float
    theta_rate_rms: float
    ell_rate_rms: float
    contact_power: float
    contact_power_error: float
    theta_rate_damping: float
    slide_amplitude: float = 0.0
    slide_phase: float = 0.0
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    theta_tip: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ell_samples: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ell_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def to_dict(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class DragLaw:
    """The sliding drag d_0 + d_2 theta_L^2 at one length, fitted over pulls at several tip loads.

    Attributes
    ----------
    drag : float
        d_0 [N s/m].
    drag_theta2 : float
        d_2 [N s/(m rad^2)].
    """

    drag: float
    drag_theta2: float

    @classmethod
    def fit(cls, points) -> "DragLaw":
        """Least squares in theta_L^2 over ``points``, (theta_L [rad], drag [N s/m]) pairs (at least two)."""
        th, dr = np.asarray(points, float).T
        d2, d0 = np.polyfit(th ** 2, dr, 1)
        return cls(float(d0), float(d2))

    def detent(self) -> Detent:
        """The law as the reduced model's exit: a drag without a cell ripple, d_0 clamped at 0 (as
        :meth:`reduced.detent.ExitForceFit.detent` clamps a fitted one)."""
        return Detent(scale=0.0, drag=max(self.drag, 0.0), drag_theta2=self.drag_theta2)


@dataclass(frozen=True)
class DragTable:
    """The sliding drag as measured: pulls at several lengths and tip loads, as the reduced model's table
    (:attr:`reduced.detent.Detent.drag_table`: linear in theta_L within a length's row, linear in ell between
    rows, held at the table's ends). Unlike :class:`DragLaw` it follows a drag that is not monotone in
    theta_L (the chain's falls to a minimum near 0.45 rad and rises beyond, ``benchmarks/bench_drag_speed.txt``).

    Attributes
    ----------
    rows : tuple of (float, tuple of (float, float))
        (ell [m], ((theta_L [rad], drag [N s/m]), ...)) per length, ell increasing, theta_L increasing.
    """

    rows: tuple

    @classmethod
    def from_points(cls, points: dict) -> "DragTable":
        """From {ell [m]: [(theta_L [rad], drag [N s/m]), ...]} (two points or more per length; lengths with
        fewer are left out). A pull whose measured drag comes out below 0 (the pulls scatter by about
        0.02 N s/m) is held at 0, as the kernel holds a law: a passive exit cannot feed energy in."""
        rows = []
        for ell in sorted(points):
            pts = sorted((abs(float(th)), max(float(d), 0.0)) for th, d in points[ell])
            if len(pts) >= 2:
                rows.append((float(ell), tuple(pts)))
        if not rows:
            raise ParameterError("a drag table needs at least one length with two pulls or more")
        return cls(tuple(rows))

    def detent(self) -> Detent:
        """The table as the reduced model's exit: a drag without a cell ripple."""
        return Detent(scale=0.0, drag_table=self.rows)

    def to_dict(self) -> dict:
        return {"rows": [[ell, [list(p) for p in pts]] for ell, pts in self.rows]}


def exit_ds_at(params: SystemParameters, settings: ModelSettings, ell: float) -> float:
    """The chain's segment length at the arc length that sits at the exit when the external length is ``ell`` [m]."""
    seg = np.asarray(segment_lengths(params.rod_length, settings.n_segments, settings.fine_band,
                                     settings.fine_factor))
    edges = np.concatenate(([0.0], np.cumsum(seg)))
    s = params.rod_length - ell
    k = int(np.clip(np.searchsorted(edges, s, side="right") - 1, 0, len(seg) - 1))
    return float(seg[k])


def _check_load(tip_force: float, settle_time: float, sample_every: int) -> None:
    check_positive("tip_force", tip_force, "N")
    check_positive("settle_time", settle_time, "s")
    if not (isinstance(sample_every, int) and sample_every >= 1):
        raise ParameterError(f"sample_every = {sample_every!r} must be an integer >= 1 (steps between samples)")
    if not tip_force <= 50.0:
        raise ParameterError(f"tip_force = {tip_force!r} N must lie in (0, 50] N")


def _check_ell(params: SystemParameters, ell: float, reach: float = 0.0, name: str = "") -> None:
    """ell [m], and ell -/+ ``reach`` [m] (the parameter ``name``'s oscillation about it), within [0.2, L - 0.15]
    m, or ParameterError."""
    if not (math.isfinite(ell) and 0.2 <= ell - reach and ell + reach <= params.rod_length - 0.15):
        with_reach = f" (with {name} {reach!r} m)" if reach else ""
        raise ParameterError(f"ell = {ell!r} m{with_reach} must stay in [0.2, {params.rod_length - 0.15:.3f}] m "
                             "(L - 0.15 m)")


def _check_cycles(freq: float, cycles: int) -> None:
    """A shake's frequency [Hz] in (0, 50] and its measured cycles (an integer >= 2), or ParameterError."""
    check_positive("freq", freq, "Hz")
    if not freq <= 50.0:
        raise ParameterError(f"freq = {freq!r} Hz must lie in (0, 50] Hz")
    if not (isinstance(cycles, int) and cycles >= 2):
        raise ParameterError(f"cycles = {cycles!r} must be an integer >= 2")


def cell_ripple(ell: np.ndarray, residual: np.ndarray, ds: float) -> float:
    """Amplitude of the first harmonic in ``ell`` of period ``ds`` in ``residual`` [its unit], by least squares
    on [1, ell - mean, cos, sin] (the line takes out a ringing tip's slow drift across the window). The samples
    must span at least RIPPLE_SPAN of a cell (a one-cell window's samples stop short of its ends)."""
    ell = np.asarray(ell, dtype=float)
    if ell.size < 8 or np.ptp(ell) < RIPPLE_SPAN * ds:
        raise ValueError(f"cell_ripple needs at least 8 samples over a whole cell ds = {ds!r} m")
    phase = 2.0 * math.pi * ell / ds
    basis = np.column_stack([np.ones_like(ell), ell - ell.mean(), np.cos(phase), np.sin(phase)])
    coef = np.linalg.lstsq(basis, np.asarray(residual, dtype=float), rcond=None)[0]
    return float(math.hypot(coef[2], coef[3]))


def _settled(params: SystemParameters, settings: ModelSettings, ell_start: float, reach: float, tip_force: float,
             settle_time: float):
    """The chain held by ``rod_hold`` at ``ell_start`` (its rigid root ``reach`` [m] long below the exit), settled
    under the dead tip load with a lateral tip damper that is then removed: (Simulation, the equality's id,
    the hinges' damping coefficients)."""
    st = root_for(settings.replace(root_inner_length=max(settings.root_inner_length or 0.0, reach)), params, ell_start)
    built = build_model(params, st, ell=ell_start, hold=True)
    sim = Simulation(built, damper=False, drive=False)
    m, d, b = sim.m, sim.d, sim.built
    eq = b.hold_equality
    d.eq_active[eq] = 1
    m.eq_data[eq, 0] = 0.0
    k_lat = 3.0 * params.bending_stiffness / ell_start ** 3
    c_lat = 2.0 * SETTLE_ZETA * math.sqrt(k_lat * params.tip_mass)
    for _ in range(int(round(settle_time / m.opt.timestep))):
        sim.tip_force = np.array([tip_force - c_lat * sim.observe_tip()["vx_tip"], 0.0, 0.0])
        if not sim.step(1):
            raise RuntimeError(f"the settling rod failed: {sim.failure}")
    sim.tip_force = np.array([tip_force, 0.0, 0.0])
    return sim, eq, m.dof_damping[b.hinge_dof].copy()


def settled_bent_rod(params: SystemParameters, settings: ModelSettings, ell: float, tip_force: float,
                     settle_time: float = 1.5) -> Simulation:
    """The chain held at ``ell`` [m] under the dead transverse tip load ``tip_force`` [N] and settled for
    ``settle_time`` [s], gravity, drive and tip damper off: the state a pull starts from, after ``mj_forward``
    (its guide contacts: :meth:`mjsim.simulation.Simulation.guide_contacts`)."""
    _check_load(tip_force, settle_time, 1)
    _check_ell(params, ell)
    sim, _, _ = _settled(params.replace(gravity=0.0, u_amp=0.0, zeta=0.0), settings, ell, 0.05, tip_force, settle_time)
    mujoco.mj_forward(sim.m, sim.d)
    return sim


def _pull(params: SystemParameters, settings: ModelSettings, ell_lo: float, ell_hi: float, tip_force: float,
          velocity: float, settle_time: float, sample_every: int, cells: int, profiled: bool = False) -> dict:
    """One pull through [ell_lo, ell_hi] (``cells`` cells) at the signed ``velocity`` [m/s]: window means, and
    the residual's mean in each cell; with ``profiled``, the contacts' dissipation by guide kind and height
    (zeros otherwise)."""
    pre = PRE_ROLL_TIME * abs(velocity) + 0.5 * RAMP_TIME * abs(velocity)
    ell_start = ell_lo - pre if velocity > 0 else ell_hi + pre
    # the rigid root stays below the exit over the whole pull
    sim, eq, hinge_c = _settled(params, settings, ell_start, abs(ell_hi - ell_lo) + 2.0 * pre + 0.05, tip_force,
                                settle_time)
    m, d, b = sim.m, sim.d, sim.built
    h = m.opt.timestep
    t0 = d.time
    rows = []
    n = 0
    last = None
    work = 0.0          # the guide contacts' work since the last sample [J]
    nb = len(PROFILE_EDGES) - 1
    pending = np.zeros((len(GUIDE_KINDS), nb))      # the same by guide kind and contact height
    profile = np.zeros((len(GUIDE_KINDS), nb))      # summed over the window's rows but its first
    stored_first = None                             # the energy stored in their penetration, as binned, at
    stored_last = None                              # the window's first and latest rows
    t_end = (abs(ell_hi - ell_lo) + 2.0 * pre) / abs(velocity) + RAMP_TIME
    # samples are taken from one sample interval before the window (the first one only starts the tip
    # acceleration's difference quotient)
    reach = 1.5 * abs(velocity) * sample_every * h
    while d.time - t0 < t_end:
        t = d.time + h - t0
        # prescribed axial position: the speed rises as a raised cosine over RAMP_TIME, then stays constant
        q = velocity * (0.5 * t - RAMP_TIME / (2 * math.pi) * math.sin(math.pi * t / RAMP_TIME) if t < RAMP_TIME
                        else t - 0.5 * RAMP_TIME)
        m.eq_data[eq, 0] = q
        v_before = d.qvel.copy()
        if not sim.step(1):
            raise RuntimeError(f"the pulled rod failed at ell = {sim.ell:.4f} m: {sim.failure}")
        if profiled:
            c = sim.guide_contacts(v_before)
            terms = c.force * c.rate * h
            work += float(np.sum(terms))
            stored = 0.5 * float(c.force @ c.depth)
            if terms.size:
                cell = c.kind * nb + np.clip(np.searchsorted(PROFILE_EDGES, c.height) - 1, 0, nb - 1)
                pending += np.bincount(cell, terms, minlength=pending.size).reshape(pending.shape)
        else:
            power, stored = sim.guide_contact_power(v_before)
            work += power * h
        n += 1
        if n % sample_every:
            continue
        ell = sim.ell
        step_work, work = work, 0.0
        step_profile, pending = pending, np.zeros_like(pending)
        if not (ell_lo - reach <= ell <= ell_hi + reach):
            last = None
            continue
        mujoco.mj_forward(m, d)
        o = sim.observe()
        # the tip's lateral load on the rod: P less the tip mass's inertia (the rod is quasi-static)
        vx, tx = o["vx_tip"], d.time
        p_eff = tip_force - (params.tip_mass * (vx - last[0]) / (tx - last[1]) if last is not None else 0.0)
        first = last is None
        last = (vx, tx)
        if first or not (ell_lo <= ell <= ell_hi):
            continue
        qd = d.qvel[b.hinge_dof]
        if profiled:
            if rows:
                profile -= step_profile
            stored_last = (np.bincount(cell, 0.5 * c.force * c.depth, minlength=profile.size).reshape(profile.shape)
                           if terms.size else np.zeros_like(profile))
            if not rows:
                stored_first = stored_last
        rows.append((ell, o["axial_contact_force"], o["theta_tip"], p_eff * math.sin(o["theta_tip"]),
                     float(np.sum(hinge_c * qd * qd)), float(d.qvel[b.slide_dof]), d.time, step_work, stored))
    if len(rows) < 20:
        raise RuntimeError(f"only {len(rows)} samples fell in the window [{ell_lo}, {ell_hi}] m")
    a = np.array(rows)
    # the contacts' dissipation over the window's samples: their work (each row's since the row before) less
    # the change of the energy stored in their penetration, per unit time
    dissipated = -float(np.sum(a[1:, 7])) - (a[-1, 8] - a[0, 8])
    contact_power = dissipated / (a[-1, 6] - a[0, 6])
    if profiled:
        profile = (profile - (stored_last - stored_first)) / (a[-1, 6] - a[0, 6])
    order = np.argsort(a[:, 0])
    a = a[order]
    ds = (ell_hi - ell_lo) / cells
    grid = np.linspace(ell_lo, ell_hi, 4 * len(a) + 1)
    # spatial means over the window (the samples are uniform in time, hence in ell at a steady speed)
    mean = lambda col: float(np.trapezoid(np.interp(grid, a[:, 0], a[:, col]), grid) / (ell_hi - ell_lo))
    # the same residual cell by cell (each a whole cell of the window)
    edges = np.linspace(ell_lo, ell_hi, cells + 1)
    per_cell = []
    for c_lo, c_hi in zip(edges, edges[1:]):
        g = np.linspace(c_lo, c_hi, 4 * len(a) // cells + 2)
        per_cell.append(float(np.trapezoid(np.interp(g, a[:, 0], a[:, 1] - a[:, 3]), g) / (c_hi - c_lo)))
    return {"force": mean(1), "theta": mean(2), "exact": mean(3), "residual": mean(1) - mean(3), "hinge_power": mean(4),
            "speed_error": float(np.max(np.abs(a[:, 5] / velocity - 1.0))), "cell_residuals": per_cell,
            "contact_power": contact_power, "profile": profile,
            "ripple": (cell_ripple(a[:, 0], a[:, 1] - a[:, 3], ds) if np.ptp(a[:, 0]) >= RIPPLE_SPAN * ds
                       else math.nan)}


def exit_pull_through(params: SystemParameters, settings: ModelSettings, ell: float, tip_force: float,
                      speed: float, *, cells: int = 4, settle_time: float = 1.5,
                      sample_every: int = 4, profile: bool = False) -> PullThrough:
    """Pull the bent rod out of and back into the guide through ``cells`` cells around ``ell`` (module doc).

    Parameters
    ----------
    params : SystemParameters
        The rod (its gravity, drive and tip damper are switched off here).
    settings : ModelSettings
        The chain's numerics and guide, as in a run.
    ell : float
        Centre of the window of external lengths [m], in [0.2, L - 0.15].
    tip_force : float
        Dead transverse tip load P [N], in (0, 50].
    speed : float
        Sliding speed [m/s], in (0, 1].
    cells : int
        Width of the window in cells of the exit's ds (at least 1).
    settle_time : float
        Time the bent rod settles at each start before it is pulled [s].
    sample_every : int
        Steps between samples.
    profile : bool
        Resolve the contacts' dissipation by guide kind and contact height (``PullThrough.profile_drag``,
        ``kind_drag``; empty without). It costs ~45 us a step (27 us for the total alone), most of a coarse
        chain's step: off by default.
    """
    _check_load(tip_force, settle_time, sample_every)
    check_positive("speed", speed, "m/s")
    if not speed <= 1.0:
        raise ParameterError(f"speed = {speed!r} m/s must lie in (0, 1] m/s")
    if not (isinstance(cells, int) and cells >= 1):
        raise ParameterError(f"cells = {cells!r} must be an integer >= 1")
    _check_ell(params, ell)
    p = params.replace(gravity=0.0, u_amp=0.0, zeta=0.0)
    ds = exit_ds_at(p, settings, ell)
    lo, hi = ell - 0.5 * cells * ds, ell + 0.5 * cells * ds
    out = _pull(p, settings, lo, hi, tip_force, +speed, settle_time, sample_every, cells, profile)
    back = _pull(p, settings, lo, hi, tip_force, -speed, settle_time, sample_every, cells, profile)
    per_cell = (np.array(back["cell_residuals"]) - np.array(out["cell_residuals"])) / (2.0 * speed)
    # the contacts' dissipation by kind and height: minus their work, both directions' mean, over v^2
    bins = 0.5 * (out["profile"] + back["profile"]) / speed ** 2
    return PullThrough(ell=ell, window=hi - lo, tip_force=tip_force, speed=speed, ds=ds,
                       force_out=out["force"], force_in=back["force"],
                       drag=(back["residual"] - out["residual"]) / (2.0 * speed),
                       drag_error=float(np.std(per_cell, ddof=1) / math.sqrt(cells)) if cells > 1 else math.nan,
                       drag_cells=tuple(float(x) for x in per_cell),
                       drag_raw=(back["force"] - out["force"]) / (2.0 * speed),
                       theta_tip=0.5 * (out["theta"] + back["theta"]), force_exact=0.5 * (out["exact"] + back["exact"]),
                       hinge_drag=0.5 * (out["hinge_power"] + back["hinge_power"]) / speed ** 2,
                       contact_drag=0.5 * (out["contact_power"] + back["contact_power"]) / speed ** 2,
                       speed_error=max(out["speed_error"], back["speed_error"]),
                       profile_drag=tuple(float(x) for x in bins.sum(axis=0)) if profile else (),
                       kind_drag=tuple(float(x) for x in bins.sum(axis=1)) if profile else (),
                       ripple=0.5 * (out["ripple"] + back["ripple"]))


def _shake_fit(a: np.ndarray, ds: float) -> np.ndarray:
    """Least squares of R = F - static part on [1, ell - mean, ell', cell ripple (2 harmonics)] over the samples
    ``a`` (columns t, ell, F, theta_L, static part, hinge power, ell'; :func:`exit_shake`); the coefficients."""
    ell, v = a[:, 1], a[:, 6]
    ph = 2.0 * math.pi * ell / ds
    X = np.column_stack([np.ones_like(ell), ell - ell.mean(), v, np.sin(ph), np.cos(ph), np.sin(2 * ph),
                         np.cos(2 * ph)])
    return np.linalg.lstsq(X, a[:, 2] - a[:, 4], rcond=None)[0]


def exit_shake(params: SystemParameters, settings: ModelSettings, ell: float, tip_force: float, freq: float,
               amplitude: float, *, cycles: int = 10, settle_time: float = 1.5, sample_every: int = 4) -> AxialShake:
    """The exit's drag under an axial oscillation like the orbit's: the bent rod under the dead tip load P,
    gravity and drive off, its axial position prescribed as ell(t) = ell + amplitude sin(2 pi freq t) through
    the equality ``rod_hold`` (the amplitude rising over SHAKE_RAMP_CYCLES cycles). The guide's axial contact
    force less its static part P_eff sin theta_L + P_y (cos theta_L - 1) (P_eff the load less the tip mass's
    lateral inertia, as in a pull, and P_y = -m y'' the tip mass's axial inertia, which a steady pull does not
    meet) is fitted over ``cycles`` cycles; its part opposing d ell/dt is the drag. A steady pull measures
    the drag at one speed and one direction at a time; the orbit slides to and fro at twice the drive
    frequency (``benchmarks/bench_drag_shake.txt`` compares the two).

    Parameters as :func:`exit_pull_through`, and ``freq`` [Hz] in (0, 50], ``amplitude`` [m] in (0, 0.05],
    ``cycles`` >= 2.
    """
    _check_load(tip_force, settle_time, sample_every)
    _check_cycles(freq, cycles)
    check_positive("amplitude", amplitude, "m")
    if not amplitude <= 0.05:
        raise ParameterError(f"amplitude = {amplitude!r} m must lie in (0, 0.05] m")
    _check_ell(params, ell, amplitude, "amplitude")
    p = params.replace(gravity=0.0, u_amp=0.0, zeta=0.0)
    ds = exit_ds_at(p, settings, ell)
    sim, eq, hinge_c = _settled(p, settings, ell, 2.0 * amplitude + 0.05, tip_force, settle_time)
    m, d, b = sim.m, sim.d, sim.built
    h = m.opt.timestep
    w = 2.0 * math.pi * freq
    t_ramp = SHAKE_RAMP_CYCLES / freq
    t_end = t_ramp + cycles / freq
    t0 = d.time
    rows, last, n = [], None, 0
    while d.time - t0 < t_end:
        t = d.time + h - t0
        env = 0.5 * (1.0 - math.cos(math.pi * t / t_ramp)) if t < t_ramp else 1.0
        m.eq_data[eq, 0] = amplitude * env * math.sin(w * t)
        if not sim.step(1):
            raise RuntimeError(f"the shaken rod failed at ell = {sim.ell:.4f} m: {sim.failure}")
        n += 1
        if n % sample_every:
            continue
        mujoco.mj_forward(m, d)
        o = sim.observe()
        vx, vy, tx = o["vx_tip"], o["vy_tip"], d.time
        # the tip's load on the rod less the tip mass's inertia, both components: the lateral P_eff and the
        # axial -m y'' (the rod slides to and fro under it); a frictionless exit's static axial force is then
        # P_eff sin theta_L + P_y (cos theta_L - 1) (the first integral of the free elastica)
        px = tip_force - (p.tip_mass * (vx - last[0]) / (tx - last[2]) if last is not None else 0.0)
        py = -(p.tip_mass * (vy - last[1]) / (tx - last[2]) if last is not None else 0.0)
        last = (vx, vy, tx)
        if d.time - t0 < t_ramp:
            continue
        qd = d.qvel[b.hinge_dof]
        th = o["theta_tip"]
        rows.append((d.time - t0 - t_ramp, sim.ell, o["axial_contact_force"], th,
                     px * math.sin(th) + py * (math.cos(th) - 1.0), float(np.sum(hinge_c * qd * qd)),
                     float(d.qvel[b.slide_dof])))
    a = np.array(rows)
    coef = _shake_fit(a, ds)
    k = np.minimum((a[:, 0] * freq).astype(int), cycles - 1)
    per_cycle = [-_shake_fit(a[k == j], ds)[2] for j in range(cycles)]
    v2 = float(np.mean(a[:, 6] ** 2))
    return AxialShake(ell=ell, tip_force=tip_force, freq=freq, amplitude=amplitude, ds=ds, cycles=cycles,
                      drag=float(-coef[2]), drag_error=float(np.std(per_cycle, ddof=1) / math.sqrt(cycles)),
                      stiffness=float(coef[1]), theta_tip=float(np.mean(a[:, 3])), speed_rms=math.sqrt(v2),
                      hinge_drag=float(np.mean(a[:, 5]) / v2))


def exit_bending_shake(params: SystemParameters, settings: ModelSettings, ell: float, tip_force: float, freq: float,
                       *, cycles: int = 6, settle_time: float = 1.0, sample_every: int = 4,
                       slide_amplitude: float = 0.0, slide_phase: float = 0.0) -> BendingShake:
    """The guide contacts' dissipation when the rod turns in the exit without sliding: the rod held at ``ell``
    by the equality ``rod_hold``, gravity, drive and tip damper off, settled straight, then swung both ways by
    the transverse tip load P(t) = tip_force env(t) sin(2 pi freq t) (env rising as a raised cosine over
    SHAKE_RAMP_CYCLES cycles), as the orbit swings its tip through theta_L = 0. Over ``cycles`` whole cycles the
    contacts' dissipated energy (:meth:`mjsim.simulation.Simulation.guide_contact_power`, less the change of the
    energy in their penetration) over the integral of theta_L'^2 is the bending-rate damping C.

    With ``slide_amplitude`` A > 0 the rod also slides as a sustained orbit does, at twice the swing's frequency:
    ell(t) = ell + A env(t) sin(4 pi freq t + slide_phase), so that the dissipation of sliding while the exit's
    bending reverses can be set against a steady pull's and against the swing's alone.

    Parameters as :func:`exit_shake`; ``tip_force`` [N] in (0, 50], ``freq`` [Hz] in (0, 50], ``cycles`` >= 2,
    ``slide_amplitude`` [m] in [0, 0.05], ``slide_phase`` [rad] finite.
    """
    _check_load(tip_force, settle_time, sample_every)
    _check_cycles(freq, cycles)
    if not (math.isfinite(slide_amplitude) and 0.0 <= slide_amplitude <= 0.05):
        raise ParameterError(f"slide_amplitude = {slide_amplitude!r} m must lie in [0, 0.05] m")
    if not math.isfinite(slide_phase):
        raise ParameterError(f"slide_phase = {slide_phase!r} rad must be finite")
    _check_ell(params, ell, slide_amplitude, "slide_amplitude")
    p = params.replace(gravity=0.0, u_amp=0.0, zeta=0.0)
    ds = exit_ds_at(p, settings, ell)
    # settled straight (no load): the swing starts from rest
    sim, eq, _ = _settled(p, settings, ell, 2.0 * slide_amplitude + 0.05, 0.0, settle_time)
    m, d = sim.m, sim.d
    h = m.opt.timestep
    w = 2.0 * math.pi * freq
    t_ramp = SHAKE_RAMP_CYCLES / freq
    t_end = t_ramp + cycles / freq
    t0 = d.time
    mujoco.mj_forward(m, d)
    ledger = ContactLedger(sim)
    n, rows = 0, []
    while d.time - t0 < t_end - 0.5 * h:
        t = d.time + h - t0
        env = 0.5 * (1.0 - math.cos(math.pi * t / t_ramp)) if t < t_ramp else 1.0
        sim.tip_force = np.array([tip_force * env * math.sin(w * t), 0.0, 0.0])
        if slide_amplitude:
            m.eq_data[eq, 0] = slide_amplitude * env * math.sin(2.0 * w * t + slide_phase)
        v_before = d.qvel.copy()
        if not sim.step(1):
            raise RuntimeError(f"the swung rod failed at ell = {sim.ell:.4f} m: {sim.failure}")
        ledger.add_step(v_before, h)
        n += 1
        if n % sample_every:
            continue
        mujoco.mj_forward(m, d)
        rows.append((d.time - t0, sim.ell, sim.observe()["theta_tip"], ledger.take()))
    a = np.array(rows)
    keep = a[:, 0] > t_ramp + 0.5 * sample_every * h
    t, ell_s, th, e = a[keep, 0], a[keep, 1], a[keep, 2], a[keep, 3]
    rate = np.gradient(a[:, 2], a[:, 0])[keep]
    ell_rate = np.gradient(a[:, 1], a[:, 0])[keep]
    dt = sample_every * h
    k = np.minimum(((t - t_ramp) * freq).astype(int), cycles - 1)
    per_cycle = np.array([e[k == j].sum() / (np.count_nonzero(k == j) * dt) for j in range(cycles)])
    power = float(e.sum() / (len(e) * dt))
    return BendingShake(ell=ell, tip_force=tip_force, freq=freq, ds=ds, cycles=cycles,
                        theta_amplitude=float(np.max(np.abs(th))), theta_rate_rms=float(np.sqrt(np.mean(rate ** 2))),
                        ell_rate_rms=float(np.sqrt(np.mean(ell_rate ** 2))), contact_power=power,
                        contact_power_error=float(np.std(per_cycle, ddof=1) / math.sqrt(cycles)),
                        theta_rate_damping=power / float(np.mean(rate ** 2)), slide_amplitude=slide_amplitude,
                        slide_phase=slide_phase, t=t, theta_tip=th, ell_samples=ell_s, ell_rate=ell_rate)
