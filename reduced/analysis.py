r"""Analysis on plain (t, signal) arrays, shared by both engines (paper, section 4 and Eq. lak).

* :func:`period_averages` - ell_a^(k) = f \int_{t_k}^{t_k + 1/f} ell dt (Eq. lak);
* :func:`window_stats` - ell_m^num, ell_min^num, ell_max^num over the last k = 60 whole periods;
* :func:`poincare` - stroboscopic samples at t = (k + phase)/f (the paper uses phase 0, 1/4, 1/2);
* :func:`spectrum` - one-sided amplitude spectrum against f / f_bar over whole periods;
* :func:`classify` - P / QP / IN / EJ (DV for a diverged run).

Samples need not be uniform: values at section times are linearly interpolated, which is exact when
the section times are sample times (the reduced engine samples on such a grid).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["period_averages", "window_stats", "poincare", "spectrum", "classify", "Classification",
           "PERIODIC_SPREAD_TOL", "REGIMES"]

#: Regime labels: periodic, quasi-periodic, injected, ejected, diverged (numerical failure), and
#: undetermined (sustained, but the record is too short to tell P from QP).
REGIMES = ("P", "QP", "IN", "EJ", "DV", "UN")

#: A sustained run is periodic (period 1 or a small multiple n <= 4 of the drive period) when the
#: stroboscopic samples ell((k n + j)/f) spread by less than this fraction of ell_mean. Settled periodic
#: orbits of the reduced model spread by < 1e-7; quasi-periodic ones by > 1e-3, so any value in between
#: separates them; 1e-5 leaves room for slowly decaying transients (zeta = 0.005 decays as
#: exp(-zeta omega t): 1e-3 -> 1e-5 takes ~150 periods).
PERIODIC_SPREAD_TOL = 1e-5

#: A sustained run whose stroboscopic spread is still above the tolerance is converging to a periodic
#: orbit when the spread decays geometrically over three equal windows (ending at 1/3, 2/3 and the end
#: of the record): each window's spread below this fraction of the previous one, and the decay not
#: slowing down (ratio growth <= CONTRACTION_SLOWING). A transient onto a torus (quasi-periodic) slows
#: down as it nears the torus; a periodic attractor keeps its contraction rate. zeta = 0.005 at 2.5 Hz
#: contracts by ~0.5 per 90 periods, so a 260-period run qualifies and a 60-period one does not.
CONTRACTION_RATIO = 0.7
CONTRACTION_SLOWING = 0.15

#: Fewer stroboscopic samples than this in the window: regime 'UN' (undetermined).
MIN_STROBE_SAMPLES = 8


def _whole_period_window(t, freq, n_periods):
    """Start and end times of the last ``n_periods`` whole drive periods inside [t[0], t[-1]]."""
    T = 1.0 / freq
    k_end = math.floor(t[-1] * freq + 1e-9)
    k_start = max(math.ceil(t[0] * freq - 1e-9), k_end - n_periods)
    if k_end <= k_start:
        raise ValueError(f"the signal covers less than one whole period of 1/freq = {T:.4g} s")
    return k_start * T, k_end * T, k_end - k_start


def period_averages(t, signal, freq):
    """Period averages ell_a^(k) (Eq. lak) over every whole period t_k = k/f in the record.

    Returns
    -------
    t_k : ndarray, start of each period [s]; avg : ndarray, the averages (same unit as ``signal``).
    """
    t = np.asarray(t, float)
    x = np.asarray(signal, float)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * np.diff(t))])
    k0 = math.ceil(t[0] * freq - 1e-9)
    k1 = math.floor(t[-1] * freq + 1e-9)
    edges = np.arange(k0, k1 + 1) / freq
    if len(edges) < 2:
        return np.empty(0), np.empty(0)
    c = np.interp(edges, t, cum)
    return edges[:-1], np.diff(c) * freq


def window_stats(t, ell, freq, n_periods: int = 60) -> dict:
    """ell_m^num, ell_min^num, ell_max^num over the last ``n_periods`` whole periods [m].

    Returns a dict with ``ell_mean``, ``ell_min``, ``ell_max``, ``t0``, ``n_periods`` (periods used).
    """
    t = np.asarray(t, float)
    ell = np.asarray(ell, float)
    t0, t1, n = _whole_period_window(t, freq, n_periods)
    sel = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    tt, ee = t[sel], ell[sel]
    mean = np.trapezoid(ee, tt) / (tt[-1] - tt[0])
    return {"ell_mean": float(mean), "ell_min": float(ee.min()), "ell_max": float(ee.max()),
            "t0": float(t0), "n_periods": int(n)}


def poincare(t, signal, freq, phase: float = 0.0, n_periods: int | None = None):
    """Stroboscopic samples of ``signal`` at t = (k + phase)/f, k integer, within the record.

    ``phase`` is a fraction of the period (0, 0.25, 0.5 in the paper). ``n_periods`` keeps the last ones.
    Returns (t_k, values).
    """
    t = np.asarray(t, float)
    k0 = math.ceil(t[0] * freq - phase - 1e-9)
    k1 = math.floor(t[-1] * freq - phase + 1e-9)
    k = np.arange(k0, k1 + 1)
    if n_periods is not None:
        k = k[-n_periods:]
    tk = (k + phase) / freq
    return tk, np.interp(tk, t, np.asarray(signal, float))


def spectrum(t, signal, freq, n_periods: int | None = None):
    """One-sided amplitude spectrum of ``signal`` (mean removed) over the last whole periods.

    Returns (f / f_bar, amplitude). With a whole number of periods, lines of a periodic response fall on
    integer multiples of 1/n_periods in f / f_bar exactly (no window needed).
    """
    t = np.asarray(t, float)
    x = np.asarray(signal, float)
    total = math.floor((t[-1] - t[0]) * freq + 1e-9)
    n_p = total if n_periods is None else min(total, n_periods)
    t0, t1, n_p = _whole_period_window(t, freq, n_p)
    dt = np.median(np.diff(t))
    n = int(round((t1 - t0) / dt))
    tu = t0 + np.arange(n) * (t1 - t0) / n
    xu = np.interp(tu, t, x)
    xu = xu - xu.mean()
    amp = np.abs(np.fft.rfft(xu)) * 2.0 / n
    f = np.fft.rfftfreq(n, d=(t1 - t0) / n) / freq
    return f, amp


@dataclass(frozen=True)
class Classification:
    """Regime of one run and the numbers that decided it."""

    regime: str                # one of REGIMES
    ell_mean: float            # [m] over the analysis window (the last periods before a loss for IN/EJ)
    ell_min: float             # [m]
    ell_max: float             # [m]
    poincare_spread: float     # (max - min) of ell(k/f) / ell_mean over the window [-]
    period_multiple: int       # n of a period-n orbit (0 if quasi-periodic, undetermined or lost)
    n_periods: int             # whole periods analysed
    converging: bool = False   # P by geometric contraction of the spread, not yet below the tolerance
    settled: bool = False      # spread below the tolerance (a settled periodic orbit)

    def to_dict(self) -> dict:
        return asdict(self)


def _geometric_contraction(whole, n):
    """True if the stroboscopic spread decays geometrically over three windows of n samples."""
    if len(whole) < 3 * n or n < 2:
        return False
    third = len(whole) // 3
    s = [np.ptp(whole[end - n:end]) for end in (third, 2 * third, len(whole))]
    if s[0] <= 0.0 or s[1] <= 0.0:
        return False
    r1, r2 = s[1] / s[0], s[2] / s[1]
    return r1 < CONTRACTION_RATIO and r2 < CONTRACTION_RATIO and r2 <= r1 + CONTRACTION_SLOWING


def classify(t, ell, freq, outcome: str, n_periods: int = 60, tol: float = PERIODIC_SPREAD_TOL) -> Classification:
    """P / QP / IN / EJ / DV / UN from the outcome and the stroboscopic spread of ell over the window.

    Periodic means period n <= 4 of the drive: the spread of ell((k n + j)/f) over each residue j is
    below ``tol`` ell_mean (``settled``), or the period-1 spread decays geometrically over the record
    (``converging``, see :data:`CONTRACTION_RATIO`). The reported ``poincare_spread`` is the period-1 one.
    A sustained record with fewer than :data:`MIN_STROBE_SAMPLES` periods is 'UN'.
    """
    nan = float("nan")
    lost = {"injected": "IN", "ejected": "EJ", "diverged": "DV"}
    if outcome in lost:
        try:
            st = window_stats(t, ell, freq, n_periods)
            return Classification(lost[outcome], st["ell_mean"], st["ell_min"], st["ell_max"], nan, 0, st["n_periods"])
        except ValueError:
            return Classification(lost[outcome], nan, nan, nan, nan, 0, 0)
    try:
        st = window_stats(t, ell, freq, n_periods)
    except ValueError:
        return Classification("UN", nan, nan, nan, nan, 0, 0)
    _, strobe = poincare(t, ell, freq, 0.0, st["n_periods"])
    if len(strobe) < MIN_STROBE_SAMPLES:
        return Classification("UN", st["ell_mean"], st["ell_min"], st["ell_max"],
                              float(np.ptp(strobe) / st["ell_mean"]), 0, st["n_periods"])
    spread1 = float(np.ptp(strobe) / st["ell_mean"])
    multiple = 0
    for n in (1, 2, 3, 4):
        if len(strobe) < 3 * n:
            break
        if max(np.ptp(strobe[j::n]) for j in range(n)) < tol * st["ell_mean"]:
            multiple = n
            break
    settled = bool(multiple)
    converging = False
    if not multiple:
        _, whole = poincare(t, ell, freq, 0.0)
        if _geometric_contraction(whole, len(strobe)):
            multiple, converging = 1, True
    return Classification("P" if multiple else "QP", st["ell_mean"], st["ell_min"], st["ell_max"],
                          spread1, multiple, st["n_periods"], converging, settled)
