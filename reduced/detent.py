r"""The exit of a discrete chain beyond M^2/(2B): its cell detent and its drag, as an optional extension
of the reduced model.

A chain of hinged segments (ds long) through a rigid exit does not feel the configurational force
M^2/(2B) smoothly: the energy of a cell is released as each hinge crosses the exit, so the axial force
is periodic in the sliding coordinate ell with period ds and the right cell mean (NOTES; measured on the
MuJoCo chain by ``sleeve eshelby``, ``benchmarks/bench_eshelby.txt``). The extension models it as

    F_axial = M^2/(2B) [1 + a(theta_L) sin(2 pi ell / ds + psi)],    a = scale * pp(theta_L) / 2,

with pp the measured static peak-to-peak detent relative to the mean as a function of the tip rotation
(log-log interpolation between the measured points, clamped at their ends) and psi the phase of the
hinges relative to the exit (the chain's is not a free parameter, but it depends on where the hinges
sit; an ensemble over psi covers it). The amplitudes are static measurements, not fitted to any
dynamic result. The modulation acts along the sleeve axis only (sliding within a cell translates the
free shape along the axis).

The exit also dissipates: the guide's contacts are damped, and the axial force the chain measures along
its orbit carries a part proportional to the sliding rate (:func:`fit_exit_force`). The extension's drag

    F_drag = -D(ell, theta_L) d ell/dt,    D = max(drag + drag_theta2 theta_L^2, 0)  or  the table drag_table,

acts along the sleeve axis as the detent does (ell the configurational family's external length of the
tip position). The contacts also dissipate where the rod only turns in the exit without sliding; the extension's
bending-rate damping takes that as the Rayleigh function C theta_L'^2 / 2 of the family's tip rotation,

    F = -C theta_L' grad theta_L,    theta_L' = grad theta_L . (x', y'),

(theta_L a function of the tip's direction alpha alone on the self-similar family, so that grad theta_L =
(d theta_L / d alpha) grad alpha): it dissipates exactly C theta_L'^2 and acts across as well as along the
axis. The drag's quadratic coefficient is held at 0 where it would turn negative: the chain's measured
laws fall with theta_L and, fitted over theta_L <= 0.44 rad, cross zero near 0.5 rad, which the orbit's tip
reaches; a passive exit cannot feed energy in. The table takes the measured drag as it is: rows at external
lengths ell_j, each a list of (theta_L, D) points, linear in theta_L within a row and in ell between rows,
held at the table's ends (the pulled drag is not monotone in theta_L: it has a minimum near 0.45 rad,
``benchmarks/bench_drag_speed.txt``). Detent(scale=0, drag=...) is the drag alone.

For sensitivity studies the extension can also add a prescribed axial force at the tip,

    F_tones = sum_k a_k sin(2 pi f_k t + phi_k),

a stand-in for what a chain's exit does at frequencies far above the orbit's (contact and hinge
vibration: the part of the measured exit force that :func:`fit_exit_force` leaves). :func:`broadband`
makes equal-amplitude tones with random phases over a band, of a given rms. It is deterministic in t,
so the RK4 integration stays smooth; the step must resolve the highest tone.

What a fit's force law in the tip's position and rate misses on the slow (modulation) time scale, a force that
lags the motion, stays in its residual; :func:`slow_force` averages that residual over each drive period and
regresses it on the period-mean length and its rate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .parameters import ParameterError

__all__ = ["Detent", "ExitForceFit", "ExitForceSeries", "SlowForce", "fit_exit_force", "exit_force_series", "slow_force", "broadband", "RESIDUAL_BANDS", "CHAIN_DETENT_THETA", "CHAIN_DETENT_PP_DS10", "CHAIN_DETENT_PP_DS5", "CHAIN_DETENT_PP_DS2_5",
           "CHAIN_DETENT_TABLES", "N_TABLE", "DRAG_ROWS_MAX", "DRAG_POINTS_MAX"]

#: Tip rotations theta_L [rad] of the static detent measurements (tip loads 1.8, 5, 8.5, 12 N, ell = 0.4 m).
CHAIN_DETENT_THETA = (0.102, 0.273, 0.434, 0.566)
#: Peak-to-peak detent / cell mean at those rotations, ds = 10 mm, default guide (benchmarks/bench_eshelby.txt).
CHAIN_DETENT_PP_DS10 = (2.002, 0.485, 0.159, 0.081)
#: ds = 5 mm (N = 160), measured at 0.101, 0.272, 0.433, 0.566 rad (benchmarks/bench_eshelby.txt).
CHAIN_DETENT_PP_DS5 = (2.113, 0.288, 0.107, 0.052)
#: ds = 2.5 mm (N = 320), measured at 0.101, 0.271, 0.433, 0.566 rad. At 0.1 rad the sampled cell mean is
#: 13 % below P sin(theta_L) while the energy per cell is right to 0.2 %: the force comes partly in
#: snap-throughs between the 0.5 mm samples, so the true peak-to-peak there exceeds the sampled 1.662.
CHAIN_DETENT_PP_DS2_5 = (1.662, 0.0949, 0.0371, 0.0214)
#: (ds [m], table) of the measured chains; :meth:`Detent.for_chain` takes the nearest in log ds.
CHAIN_DETENT_TABLES = ((0.01, CHAIN_DETENT_PP_DS10), (0.005, CHAIN_DETENT_PP_DS5), (0.0025, CHAIN_DETENT_PP_DS2_5))
#: Cell-phase bins of :attr:`ExitForceFit.profile`.
PROFILE_BINS = 24
#: Frequency bands [Hz] in which :func:`fit_exit_force` reports what it leaves: the lowest four hold the
#: drive and the orbit's Floquet sidebands (what can excite its slow modes), the top two contact and hinge
#: vibration (None: up to the sampling's Nyquist frequency).
RESIDUAL_BANDS = ((0.2, 1.5), (1.5, 4.0), (4.0, 10.0), (10.0, 25.0), (25.0, 100.0), (100.0, None))
#: Table points the compiled kernel takes.
N_TABLE = 4
#: Rows (external lengths) and points per row (tip rotations) of a drag table the kernel takes.
DRAG_ROWS_MAX = 4
DRAG_POINTS_MAX = 8
#: Kernel layout: the bending-rate damping at THETA_RATE_AT; the drag table: [n_rows] at DRAG_AT, then per row [ell, n_points, theta_0..,
#: drag_0..] in DRAG_ROW slots; the tones follow at TONES_AT.
THETA_RATE_AT = 5 + 2 * N_TABLE
DRAG_AT = THETA_RATE_AT + 1
DRAG_ROW = 2 + 2 * DRAG_POINTS_MAX
TONES_AT = DRAG_AT + 1 + DRAG_ROWS_MAX * DRAG_ROW


@dataclass(frozen=True)
class Detent:
    """Cell detent of a chain's exit (see the module docstring).

    Parameters
    ----------
    ds : float
        Cell length [m] (the chain's segment length).
    psi : float
        Phase of the cell modulation at ell = 0 [rad].
    scale : float
        Factor on the measured amplitude [-] (1: the measurement; for sensitivity studies).
    theta_table, pp_table : tuple of float
        Tip rotations [rad] (increasing, > 0) and peak-to-peak detent / mean [-] (> 0) at them.
    drag : float
        Exit drag at theta_L = 0 [N s/m] (default 0: none).
    drag_theta2 : float
        Its change with the tip rotation [N s/(m rad^2)]: the drag is max(drag + drag_theta2 theta_L^2, 0)
        (a fit of a measured exit falls with theta_L and crosses zero near 0.5 rad).
    theta_rate_damping : float
        The exit's bending-rate damping C [N m s] (default 0: none): the dissipation C theta_L'^2 of the
        contacts that damp the rod's rotation where it leaves the guide, whether or not it slides.
    drag_table : tuple of (float, tuple of (float, float))
        The drag as a table instead (default none; drag and drag_theta2 must then be 0): rows
        (ell_j [m], ((theta_L [rad], D [N s/m]), ...)), ell_j increasing, at most DRAG_ROWS_MAX rows of 2 to
        DRAG_POINTS_MAX points with theta_L >= 0 increasing and D >= 0.
    tones : tuple of (float, float, float)
        Prescribed axial tip force, (amplitude a_k [N], frequency f_k [Hz], phase phi_k [rad]) per tone
        (default none; :func:`broadband`).
    """

    ds: float = 0.01
    psi: float = 0.0
    scale: float = 1.0
    theta_table: tuple = CHAIN_DETENT_THETA
    pp_table: tuple = CHAIN_DETENT_PP_DS10
    drag: float = 0.0
    drag_theta2: float = 0.0
    tones: tuple = ()
    drag_table: tuple = ()
    theta_rate_damping: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.ds) and 1e-4 <= self.ds <= 0.1):
            raise ParameterError(f"detent ds = {self.ds!r} m must lie in [1e-4, 0.1]")
        if not (math.isfinite(self.scale) and 0.0 <= self.scale <= 100.0):
            raise ParameterError(f"detent scale = {self.scale!r} must lie in [0, 100]")
        if not math.isfinite(self.psi):
            raise ParameterError(f"detent psi = {self.psi!r} rad must be finite")
        th, pp = tuple(self.theta_table), tuple(self.pp_table)
        if len(th) != N_TABLE or len(pp) != N_TABLE:
            raise ParameterError(f"detent tables need {N_TABLE} points each (theta_table, pp_table)")
        if not all(a > 0 for a in th) or any(b <= a for a, b in zip(th, th[1:])) or not all(p > 0 for p in pp):
            raise ParameterError("detent theta_table must be increasing and > 0 [rad], pp_table > 0")
        if not (math.isfinite(self.drag) and 0.0 <= self.drag <= 100.0):
            raise ParameterError(f"detent drag = {self.drag!r} N s/m must lie in [0, 100]")
        if not (math.isfinite(self.drag_theta2) and abs(self.drag_theta2) <= 100.0):
            raise ParameterError(f"detent drag_theta2 = {self.drag_theta2!r} N s/(m rad^2) must lie in [-100, 100]")
        if not (math.isfinite(self.theta_rate_damping) and 0.0 <= self.theta_rate_damping <= 1.0):
            raise ParameterError(f"detent theta_rate_damping = {self.theta_rate_damping!r} N m s must lie in [0, 1]")
        tones = tuple(tuple(float(x) for x in t) for t in self.tones)
        for t in tones:
            if len(t) != 3 or not all(math.isfinite(x) for x in t) or not (0.0 <= t[0] <= 100.0 and 0.0 < t[1] <= 1e4):
                raise ParameterError(f"detent tone {t!r} must be (amplitude in [0, 100] N, frequency in (0, 1e4] Hz, "
                                     "phase in rad)")
        object.__setattr__(self, "tones", tones)
        object.__setattr__(self, "drag_table", _check_drag_table(self.drag_table))
        if self.drag_table and (self.drag != 0.0 or self.drag_theta2 != 0.0):
            raise ParameterError("detent: give the drag either as drag/drag_theta2 or as drag_table, not both")

    @classmethod
    def for_chain(cls, ds: float, psi: float = 0.0, scale: float = 1.0) -> "Detent":
        """The chain's measured detent for segment length ``ds`` [m]: the table of the measured ds nearest
        in log ds (10, 5 or 2.5 mm; the default guide)."""
        if not (math.isfinite(ds) and ds > 0.0):
            raise ParameterError(f"detent ds = {ds!r} m must be positive")
        table = min(CHAIN_DETENT_TABLES, key=lambda row: abs(math.log(ds / row[0])))[1]
        return cls(ds=ds, psi=psi, scale=scale, pp_table=table)

    def relative_amplitude(self, theta_tip: float) -> float:
        """a(theta_L) = scale * pp / 2 [-] (log-log interpolation, clamped)."""
        return float(_amplitude(self.as_array(), abs(theta_tip)))

    def as_array(self) -> np.ndarray:
        """Kernel layout: [ds, scale, psi, theta_0..3, pp_0..3, drag, drag_theta2, theta_rate_damping], the drag table from
        DRAG_AT (its row count, then DRAG_ROWS_MAX rows of DRAG_ROW slots), then from TONES_AT a_k, 2 pi f_k,
        phi_k per tone."""
        table = np.zeros(TONES_AT - DRAG_AT)
        table[0] = len(self.drag_table)
        for r, (ell, pts) in enumerate(self.drag_table):
            row = table[1 + r * DRAG_ROW:]
            row[0], row[1] = ell, len(pts)
            row[2:2 + len(pts)] = [th for th, _ in pts]
            row[2 + DRAG_POINTS_MAX:2 + DRAG_POINTS_MAX + len(pts)] = [d for _, d in pts]
        return np.array([self.ds, self.scale, self.psi, *self.theta_table, *self.pp_table, self.drag,
                         self.drag_theta2, self.theta_rate_damping, *table, *(x for a, f, ph in self.tones for x in (a, 2 * math.pi * f, ph))],
                        dtype=float)

    def to_dict(self) -> dict:
        """The fields; ``tones``, ``drag_table`` and ``theta_rate_damping`` only where there are some (records
        of detents without them unchanged)."""
        import dataclasses
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for name in ("tones", "drag_table", "theta_rate_damping"):
            if not d[name]:
                d.pop(name)
        return d

    def tones_rms(self) -> float:
        """The rms of the prescribed axial force [N] (tones of distinct frequencies)."""
        return math.sqrt(sum(0.5 * a * a for a, _, _ in self.tones))

    def drag_at(self, theta_tip, ell=0.0):
        """The exit drag D(ell, theta_L) the kernel applies [N s/m] (``ell`` [m] matters for a table only):
        a float for scalars, an array for arrays (broadcast against each other)."""
        from .dynamics import _exit_drag
        det = self.as_array()
        th, el = np.broadcast_arrays(np.abs(np.asarray(theta_tip, float)), np.asarray(ell, float))
        out = np.array([_exit_drag(det, e, t) for t, e in zip(th.ravel(), el.ravel())]).reshape(th.shape)
        return float(out) if out.ndim == 0 else out


def _check_drag_table(table) -> tuple:
    """``table`` as nested tuples of floats, or ParameterError naming what is wrong."""
    rows = tuple((float(ell), tuple((float(th), float(d)) for th, d in pts)) for ell, pts in table)
    if len(rows) > DRAG_ROWS_MAX:
        raise ParameterError(f"detent drag_table has {len(rows)} rows; at most {DRAG_ROWS_MAX}")
    ells = [ell for ell, _ in rows]
    if not all(math.isfinite(e) and 0.0 < e <= 10.0 for e in ells) or any(b <= a for a, b in zip(ells, ells[1:])):
        raise ParameterError(f"detent drag_table rows' ell = {ells!r} m must be increasing in (0, 10] m")
    for ell, pts in rows:
        th = [p[0] for p in pts]
        if not 2 <= len(pts) <= DRAG_POINTS_MAX:
            raise ParameterError(f"detent drag_table row at ell = {ell:g} m needs 2 to {DRAG_POINTS_MAX} points, "
                                 f"has {len(pts)}")
        if not all(math.isfinite(t) and 0.0 <= t <= math.pi for t in th) or any(b <= a for a, b in zip(th, th[1:])):
            raise ParameterError(f"detent drag_table row at ell = {ell:g} m: theta_L = {th!r} rad must be "
                                 "increasing in [0, pi]")
        if not all(math.isfinite(d) and 0.0 <= d <= 100.0 for _, d in pts):
            raise ParameterError(f"detent drag_table row at ell = {ell:g} m: drags {[p[1] for p in pts]!r} N s/m "
                                 "must lie in [0, 100]")
    return rows


def broadband(rms: float, freq_lo: float, freq_hi: float, n_tones: int = 64, seed: int = 0) -> tuple:
    """``n_tones`` tones of equal amplitude, evenly spaced over [freq_lo, freq_hi] [Hz] with phases drawn
    from ``seed``, whose sum has the rms ``rms`` [N]: the ``tones`` of a :class:`Detent`."""
    if not (math.isfinite(rms) and rms >= 0.0):
        raise ParameterError(f"rms = {rms!r} N must be finite and >= 0")
    if not (0.0 < freq_lo < freq_hi and math.isfinite(freq_hi)):
        raise ParameterError(f"the band [{freq_lo!r}, {freq_hi!r}] Hz must satisfy 0 < freq_lo < freq_hi")
    if not (isinstance(n_tones, int) and 1 <= n_tones <= 4096):
        raise ParameterError(f"n_tones = {n_tones!r} must be an integer in [1, 4096]")
    a = rms * math.sqrt(2.0 / n_tones)
    freqs = np.linspace(freq_lo, freq_hi, n_tones)
    phases = np.random.default_rng(seed).uniform(0.0, 2 * math.pi, n_tones)
    return tuple((a, float(f), float(ph)) for f, ph in zip(freqs, phases))


#: The kernel's "no detent" array (ds = 0 switches it off).
OFF = np.zeros(TONES_AT)


def _amplitude(det, th):
    from .dynamics import _detent_amplitude
    return _detent_amplitude(det, th)


@dataclass(frozen=True)
class ExitForceFit:
    """The axial force an engine's tip feels beyond the reduced model's, fitted along a run
    (:func:`fit_exit_force`). Forces in N, drags in N s/m, phases in rad (the kernel's convention:
    the extension adds -fe a sin(2 pi ell/ds + psi) to the tip's axial force).

    Attributes
    ----------
    ds : float
        Cell length the ripple was fitted with [m].
    theta_bands : tuple of float
        Mean |theta_L| [rad] of the four quartiles of |theta_L| the ripple is fitted in.
    amplitude, amplitude_error : tuple of float
        Ripple amplitude a relative to M^2/(2B) in each quartile [-], and its standard error.
    phase : tuple of float
        The ripple's psi in each quartile [rad].
    psi : float
        One psi for all quartiles [rad]: the phase of the quartiles' ripples summed with weights
        sum(fe^2) (where the ripple carries force).
    drag, drag_theta2 : float
        The part proportional to d ell/dt: -(drag + drag_theta2 theta_L^2) d ell/dt; with standard errors
        ``drag_error``, ``drag_theta2_error``.
    smooth_rms : float
        Rms over the run of the fitted smooth part (a polynomial in ell and theta_L^2 times M^2/(2B)) [N].
    residual_rms, force_rms : float
        Rms of what the fit leaves, and of the fitted force itself [N].
    samples : int
    residual_bands : tuple of (float, float, float)
        What the fit leaves, by frequency: (f_lo [Hz], f_hi [Hz], rms [N]) for each of
        :data:`RESIDUAL_BANDS` (Hann-windowed periodogram; the bands' squares sum to the residual's variance
        less what lies below 0.2 Hz).
    profile : tuple of float
        What the fit leaves after its smooth part and drag, relative to M^2/(2B), averaged in PROFILE_BINS
        bins of the cell phase 2 pi ell/ds over the upper half of |theta_L| (where the ripple carries force):
        the measured ripple, to set beside the fitted sinusoid.
    """

    ds: float
    theta_bands: tuple
    amplitude: tuple
    amplitude_error: tuple
    phase: tuple
    psi: float
    drag: float
    drag_error: float
    drag_theta2: float
    drag_theta2_error: float
    smooth_rms: float
    residual_rms: float
    force_rms: float
    samples: int
    profile: tuple = ()
    residual_bands: tuple = ()

    def detent(self, psi: Optional[float] = None, scale: float = 1.0) -> "Detent":
        """The fitted exit as a :class:`Detent`: the ripple table at the quartiles' mean rotations, one psi
        (``psi``, default the fitted one), the drag (its theta_L = 0 value clamped at 0: an exit that feeds
        energy in at rest is outside the model)."""
        return Detent(ds=self.ds, psi=self.psi if psi is None else psi, scale=scale,
                      theta_table=tuple(self.theta_bands), pp_table=tuple(2.0 * a for a in self.amplitude),
                      drag=max(self.drag, 0.0), drag_theta2=self.drag_theta2)

    def residual_tones(self, below: float = 25.0, n_tones: int = 64, seed: int = 0) -> tuple:
        """What the fit leaves below ``below`` [Hz] as prescribed axial tones (:func:`broadband`, the
        ``tones`` of a :class:`Detent`): per band of :attr:`residual_bands` below ``below``, ``n_tones`` equal tones with its
        rms and phases from ``seed``. A force along the run that the fit's terms do not explain, fed back as
        a force of time alone; it carries the band's power, not its phases or its dependence on the state."""
        if not self.residual_bands:
            raise ParameterError("this fit has no residual_bands (a fit stored before they were recorded)")
        out = ()
        for j, (lo, hi, rms) in enumerate(self.residual_bands):
            if hi <= below and rms > 0.0:
                out += broadband(rms, lo, hi, n_tones, seed * len(self.residual_bands) + j)
        return out

    def to_dict(self) -> dict:
        d = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}
        d["residual_bands"] = [list(b) for b in self.residual_bands]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ExitForceFit":
        """The inverse of :meth:`to_dict` (e.g. a fit read back from a task store)."""
        out = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
        out["residual_bands"] = tuple(tuple(b) for b in d.get("residual_bands", ()))
        return cls(**out)


def _band_rms(signal: np.ndarray, dt: float) -> tuple:
    """(f_lo, f_hi, rms) of ``signal`` (sampled every ``dt`` s) in each of :data:`RESIDUAL_BANDS`, from its
    Hann-windowed periodogram scaled so that the bands' squares sum to the variance."""
    x = np.asarray(signal, float) - np.mean(signal)
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size))) ** 2
    freq = np.fft.rfftfreq(x.size, dt)
    spec[0] = 0.0
    total = spec.sum()
    var = float(x.var())
    out = []
    for lo, hi in RESIDUAL_BANDS:
        sel = (freq >= lo) & ((freq < hi) if hi is not None else (freq <= 0.5 / dt))
        hi = 0.5 / dt if hi is None else hi
        out.append((float(lo), float(hi), math.sqrt(var * spec[sel].sum() / total) if total > 0 else 0.0))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class ExitForceSeries:
    """The samples behind one :func:`fit_exit_force`: the engine's tip along its run, with the residual of
    the reduced model's axial tip equation before and after the fit. Arrays of equal length, one per sample
    kept (after ``skip``)."""
    t: np.ndarray                  # [s]
    ell: np.ndarray                # configurational family's external length of the tip (with the flare) [m]
    ell_dot: np.ndarray            # rate of the sharp exit's ell (the drag's rate) [m/s]
    theta_tip: np.ndarray          # tip rotation theta_L [rad]
    configurational_force: np.ndarray   # M^2/(2B) at the sharp exit [N]
    residual: np.ndarray           # R = m (y'' + g) + c y' - F_y [N]
    left: np.ndarray               # R minus the fitted smooth part, drag and ripple [N]
    freq: float                    # drive frequency f [Hz]
    ds: float                      # cell length [m]

    @property
    def dt(self) -> float:
        """Median sample spacing [s]."""
        return float(np.median(np.diff(self.t)))


@dataclass(frozen=True)
class SlowForce:
    """What the exit fit leaves, averaged over each drive period, regressed on the period-mean motion.

    The fit's force law is a function of the tip's instantaneous position and rate, so a force that lags the
    motion on the slow (modulation) time scale is left in its residual. Averaging over each period keeps the
    slow band; the regression <left>_n = a + b n - stiffness dell_n - drag <d ell/dt>_n (dell_n the period mean of
    the fit's ell, with the flare where it has one, about its mean; d ell/dt the sharp exit's sliding rate, the
    drag's own) gives that force's parts in phase with the period-mean length (a stiffness) and with its rate (a
    drag beyond the fit's instantaneous one; negative: it feeds the slow motion). Periods are whole periods of
    the samples from the series' first (sample means, the samples being evenly spaced). The errors are least
    squares' with independent periods, a lower bound where the residual is correlated from period to period.

    Attributes
    ----------
    stiffness, stiffness_error : float
        [N/m]
    drag, drag_error : float
        [N s/m]
    periods : int
        Whole drive periods averaged.
    ell_rate_rms : float
        Rms of the period-mean d ell/dt [m/s] (how much slow motion there was to measure against).
    ell_rms : float
        Rms of the period-mean ell about its mean [m].
    left_rms : float
        Rms of the period-mean residual [N].
    """

    stiffness: float
    stiffness_error: float
    drag: float
    drag_error: float
    periods: int
    ell_rate_rms: float
    ell_rms: float
    left_rms: float


def slow_force(series: ExitForceSeries) -> SlowForce:
    """:class:`SlowForce` of one fit's residual series. Raises ParameterError for fewer than 16 whole periods."""
    t = np.asarray(series.t, float)
    n = np.floor((t - t[0]) * series.freq + 1e-9).astype(int)
    counts = np.bincount(n)
    whole = np.flatnonzero(counts >= 0.9 * np.median(counts))
    whole = whole[whole < n.max()]                 # the last period is cut by the run's end
    if whole.size < 16:
        raise ParameterError(f"the series holds {whole.size} whole periods at {series.freq} Hz; the slow-band "
                             "regression needs at least 16")

    def per_period(x):
        return np.bincount(n, weights=np.asarray(x, float))[whole] / counts[whole]

    left, ell, rate = per_period(series.left), per_period(series.ell), per_period(series.ell_dot)
    dell = ell - ell.mean()
    k = whole.astype(float)
    X = np.column_stack([np.ones_like(k), k - k.mean(), -dell, -rate])
    coef, *_ = np.linalg.lstsq(X, left, rcond=None)
    res = left - X @ coef
    dof = max(len(left) - X.shape[1], 1)
    err = np.sqrt(np.diag(np.linalg.pinv(X.T @ X)) * float(res @ res) / dof)
    return SlowForce(float(coef[2]), float(err[2]), float(coef[3]), float(err[3]), int(whole.size),
                     float(np.sqrt(np.mean(rate ** 2))), float(np.sqrt(np.mean(dell ** 2))),
                     float(np.sqrt(np.mean((left - left.mean()) ** 2))))


def fit_exit_force(result, params, ds: float, *, flare=None, skip: float = 2.0) -> ExitForceFit:
    """Fit the axial force an engine's tip feels beyond the reduced model's, along ``result``.

    The residual of the reduced model's axial tip equation on the engine's own trajectory,

        R = m (y'' + g) + c(ell) y' - F_y(x, y),

    with F_y the reduced tip force at the engine's tip position (the sharp exit, or ``flare``), is what
    an extension of the reduced model must add for it to follow the engine. It is fitted by least squares as
    a smooth part fe P(ell, theta_L^2) (P of total degree 2), a constant, a drag
    -(drag + drag_theta2 theta_L^2) d ell/dt, and a cell ripple fe (s_b sin phi + c_b cos phi) in each
    quartile b of |theta_L| (phi = 2 pi ell / ds, fe = M^2/(2B)). The smooth part is a function of the
    tip position and the drag of its velocity, so they separate on any orbit whose position path is
    retraced (the ripple is periodic in ell, so it separates from both once ell spans a few cells).
    y'' comes from differentiating the sampled vy_tip (``result.extra``), so it needs ~100 samples per
    period or more.

    Parameters
    ----------
    result : SimulationResult
        A run of either engine with ``vy_tip`` in ``extra``.
    params : SystemParameters
        The reduced model's parameters for it (lumping 'paper', 'none' or an explicit Delta m).
    ds : float
        Cell length [m] of the ripple (the chain's segment length at the exit).
    flare : reduced.flare.Flare, optional
        Compare with the reduced model with this flare (its ell and tip force); default the sharp exit.
    skip : float
        Seconds at the start left out (the start's transient) [s].
    """
    return _fit(result, params, ds, flare, skip)[0]


def exit_force_series(result, params, ds: float, *, flare=None, skip: float = 2.0) -> ExitForceSeries:
    """The residual series of :func:`fit_exit_force` (same arguments), sample by sample, for analyses of
    what the fit leaves."""
    return _fit(result, params, ds, flare, skip)[1]


def _fit(result, params, ds, flare, skip) -> tuple:
    from . import dynamics as dyn
    from .flare import OFF as FLARE_OFF

    if not (math.isfinite(ds) and 1e-4 <= ds <= 0.1):
        raise ParameterError(f"ds = {ds!r} m must lie in [1e-4, 0.1]")
    if isinstance(params.lumping, str) and params.lumping not in ("paper", "none"):
        raise ParameterError(f"lumping = {params.lumping!r}: the fit takes 'paper', 'none' or an explicit "
                             "Delta m (a constant lateral mass)")
    if "vy_tip" not in result.extra:
        raise ParameterError("the result has no vy_tip in extra (the fit needs the tip velocity)")
    if not (math.isfinite(skip) and skip >= 0.0):
        raise ParameterError(f"skip = {skip!r} s must be >= 0")
    keep = result.t >= result.t[0] + skip
    t = np.asarray(result.t)[keep]
    x, y = np.asarray(result.x_tip)[keep], np.asarray(result.y_tip)[keep]
    vx, vy = np.asarray(result.extra["vx_tip"])[keep], np.asarray(result.extra["vy_tip"])[keep]
    if t.size < 400:
        raise ParameterError(f"{t.size} samples after skip = {skip} s: the fit needs at least 400")
    values, slopes, d_alpha, alpha_max = dyn._table_arrays()
    fl = FLARE_OFF if flare is None else flare.as_array()
    B, m, g = params.bending_stiffness, params.axial_mass, params.weight_gravity
    n = t.size
    fy, ell_k, ell_dot = (np.empty(n) for _ in range(3))
    for k in range(n):
        _, ny, ell_k[k], st = dyn._tip_force(x[k], y[k], B, values, slopes, d_alpha, alpha_max, fl)
        if st != dyn._RUNNING:
            raise ParameterError(f"t = {t[k]:.4f} s: the tip position is outside the reduced model's family")
        fy[k] = -ny
        gx, gy = dyn._ell_gradient(x[k], y[k], values, slopes, d_alpha)
        ell_dot[k] = gx * vx[k] + gy * vy[k]
    ell0 = dyn.family_ell(x, y)          # the sharp exit's ell, which sets the moment and the drag's rate
    z = np.column_stack([x, y, vx, vy])
    theta, moment, _ = dyn.observables(params, z, ell0)
    fe = moment ** 2 / (2.0 * B)
    c = 2.0 * params.zeta * np.sqrt(3.0 * params.lateral_mass(0.0) * B / ell_k ** 3)
    resid = m * (np.gradient(vy, t) + g) + c * vy - fy
    q = theta ** 2
    xi = (ell0 - ell0.mean()) / 0.01
    smooth = [fe * xi ** i * q ** j for i in range(3) for j in range(3 - i)] + [np.ones(n)]
    drag = [ell_dot, ell_dot * q]
    th = np.abs(theta)
    edges = np.quantile(th, [0.0, 0.25, 0.5, 0.75, 1.0])
    band = np.clip(np.searchsorted(edges[1:-1], th, side="right"), 0, 3)
    phi = 2.0 * math.pi * ell_k / ds
    ripple = []
    for b in range(4):
        w = (band == b) * fe
        ripple += [w * np.sin(phi), w * np.cos(phi)]
    X = np.column_stack(smooth + drag + ripple)
    coef, *_ = np.linalg.lstsq(X, resid, rcond=None)
    left = resid - X @ coef
    cov = np.linalg.pinv(X.T @ X) * left.var()
    err = np.sqrt(np.diag(cov))
    ns, nd = len(smooth), len(smooth) + 2
    amp, amp_err, phase, centres = [], [], [], []
    sum_s = sum_c = 0.0
    for b in range(4):
        s1, c1 = coef[nd + 2 * b], coef[nd + 2 * b + 1]
        amp.append(float(math.hypot(s1, c1)))
        amp_err.append(float(math.hypot(err[nd + 2 * b], err[nd + 2 * b + 1]) / math.sqrt(2.0)))
        phase.append(float(math.atan2(-c1, -s1)))
        centres.append(float(th[band == b].mean()))
        wb = float(np.sum(fe[band == b] ** 2))
        sum_s, sum_c = sum_s + wb * s1, sum_c + wb * c1
    upper = band >= 2
    keep_ripple = resid - X[:, :nd] @ coef[:nd]
    bins = np.floor(np.mod(phi[upper], 2.0 * math.pi) / (2.0 * math.pi) * PROFILE_BINS).astype(int)
    rel = keep_ripple[upper] / fe[upper]
    profile = tuple(float(rel[bins == k].mean()) if np.any(bins == k) else math.nan for k in range(PROFILE_BINS))
    centres = np.maximum.accumulate(np.maximum(centres, 1e-3)) + 1e-6 * np.arange(4)
    series = ExitForceSeries(t=t, ell=ell_k, ell_dot=ell_dot, theta_tip=theta, configurational_force=fe,
                             residual=resid, left=left, freq=float(params.freq), ds=float(ds))
    return ExitForceFit(residual_bands=_band_rms(left, series.dt),
        ds=float(ds), theta_bands=tuple(float(v) for v in centres), amplitude=tuple(amp),
        amplitude_error=tuple(amp_err), phase=tuple(phase), psi=float(math.atan2(-sum_c, -sum_s)),
        drag=float(-coef[ns]), drag_error=float(err[ns]), drag_theta2=float(-coef[ns + 1]),
        drag_theta2_error=float(err[ns + 1]),
        smooth_rms=float(np.std(np.column_stack(smooth) @ coef[:ns])), residual_rms=float(left.std()),
        force_rms=float(np.sqrt(np.mean(resid ** 2))), samples=int(n), profile=profile), series
