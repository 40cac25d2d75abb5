r"""Time integration of the reduced model (paper, Eqs. boundcond, eq:oss_elastica00).

The mass moves in the sleeve frame (x, y relative to the exit) under

    m (x'' + u_g'') = -N_x - c (x' + u_g'),      m y'' = -N_y - m g - c y',
    c = 2 zeta sqrt(3 m B / ell^3),              u_g = u_amp cos(omega t + phase),

(with lumping='rayleigh' the lateral equation and c use m_L + (33/140) gamma ell instead of m; with
lumping='elastica' the tip carries the rod's configuration-dependent mass matrix, :mod:`reduced.lumping`;
``damper_mass='paper'`` sizes c with m_L + gamma L whatever the rule),

where N = (N_x, N_y) is the exact configurational elastica force for the current tip position
(:mod:`reduced.elastica`): the DAE is a 2-DOF ODE once the algebraic part is solved by the alpha table.
The production integrator is a compiled fixed-step RK4 (``steps_per_period`` steps per drive period,
subdivided where the local lateral frequency sqrt(3B/(m ell^3)) would make a step too long), sampled on a
fixed grid so Poincare sections at k/f, (k+1/4)/f and (k+1/2)/f fall on samples. Terminal events:
injection (ell < ``injection_length``), ejection (ell > L), a folded rod beyond the family's range
(tip direction > 1.70 rad) or a non-finite state (diverged).

:func:`simulate_direct` integrates the same equations with scipy's DOP853 and a direct root solve of
the paper's algebraic system in every right-hand side: the verification baseline.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numba import njit

from . import elastica
from .asymptotics import asymptotics
from .detent import DRAG_AT, DRAG_POINTS_MAX, DRAG_ROW, THETA_RATE_AT, TONES_AT
from .parameters import ParameterError, SystemParameters
from .results import SimulationResult

__all__ = [
    "TipInitialState", "simulate", "simulate_direct", "counterphase_initial_state", "initial_from_ell_theta",
    "hold_and_release", "INJECTION_LENGTH", "STATUS_MESSAGES", "energy", "family_ell", "MAX_SAMPLES",
]

#: Default injection threshold [m]: below 1 cm the rod is taken as fully injected (the paper's ell -> 0,
#: where the force ~ B/ell^2 is singular). A rod falling in at ~3 m/s crosses the last centimetre in
#: ~3.5 ms; the integrator sub-steps so that it moves at most a quarter of this length per sub-step.
INJECTION_LENGTH = 0.01

#: Largest RK4 step in units of the local lateral period / (2 pi): h sqrt(3B/(m ell^3)) <= 0.05.
#: Near resonance (the sustained states) the drive step 2 pi / steps_per_period is already below it;
#: steps are subdivided only at short external lengths. RK4's energy error per step ~ (omega h)^6 / 144.
MAX_STEP_PHASE = 0.1

# status codes of the compiled kernel
_RUNNING, _INJECTED, _EJECTED, _FOLDED, _NONFINITE = 0, 1, 2, 3, 4
STATUS_MESSAGES = {
    _RUNNING: "sustained: the rod stayed suspended for the whole run",
    _INJECTED: "injected: external length fell below the injection length",
    _EJECTED: "ejected: external length exceeded the rod length L",
    _FOLDED: "diverged: tip direction beyond the configurational family (rod folded over, alpha > 1.70 rad)",
    _NONFINITE: "diverged: non-finite state",
}
_OUTCOME = {_RUNNING: "sustained", _INJECTED: "injected", _EJECTED: "ejected", _FOLDED: "diverged",
            _NONFINITE: "diverged"}

#: LLVM fast-math flags for the kernel: everything but 'nnan'/'ninf', so the non-finite guard still works.
_FASTMATH = {"contract", "afn", "reassoc", "nsz", "arcp"}

# state layout
X, Y, VX, VY = 0, 1, 2, 3


@dataclass(frozen=True)
class TipInitialState:
    """Tip state relative to the sleeve exit at the start of a run (phase of the drive = ``phase``).

    x, y [m]; vx, vy [m/s] (relative to the sleeve); phase [rad] of u_g = u_amp cos(omega t + phase).
    """

    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0
    phase: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.vx, self.vy])


# ---------------------------------------------------------------------------------------------------
# compiled kernel
# ---------------------------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def _cell(a, d_alpha, n):
    """Table cell i and local coordinate t in [0, 1] of alpha = a."""
    q = a / d_alpha
    i = int(q)
    if i >= n - 1:
        i = n - 2
    return i, q - i


@njit(cache=True, inline="always")
def _hermite(values, slopes, d_alpha, i, t, col):
    """Cubic Hermite value of column ``col`` in cell i at local coordinate t."""
    t2 = t * t
    t3 = t2 * t
    return ((2 * t3 - 3 * t2 + 1) * values[i, col] + (t3 - 2 * t2 + t) * d_alpha * slopes[i, col]
            + (-2 * t3 + 3 * t2) * values[i + 1, col] + (t3 - t2) * d_alpha * slopes[i + 1, col])


@njit(cache=True, inline="always")
def _hermite_slope(values, slopes, d_alpha, i, t, col):
    """d/d alpha of the cubic Hermite interpolant of column ``col`` in cell i."""
    t2 = t * t
    return ((6 * t2 - 6 * t) * values[i, col] / d_alpha + (3 * t2 - 4 * t + 1) * slopes[i, col]
            + (-6 * t2 + 6 * t) * values[i + 1, col] / d_alpha + (3 * t2 - 2 * t) * slopes[i + 1, col])


@njit(cache=True, fastmath=_FASTMATH)
def _force(x, y, B, values, slopes, d_alpha, alpha_max):
    """Configurational tip force N, external length ell and status for the tip at (x, y)."""
    r = math.sqrt(x * x + y * y)
    a = math.atan2(abs(x), y)
    if not (a <= alpha_max) or r <= 0.0:
        return 0.0, 0.0, r, _FOLDED
    i, t = _cell(a, d_alpha, values.shape[0])
    fx = _hermite(values, slopes, d_alpha, i, t, 0)
    fy = _hermite(values, slopes, d_alpha, i, t, 1)
    rho = _hermite(values, slopes, d_alpha, i, t, 2)
    s = B / (r * r)
    if x < 0.0:
        fx = -fx
    return s * fx, s * fy, r / rho, _RUNNING


# ---- the flare extension (reduced.flare) ----

@njit(cache=True, fastmath=_FASTMATH)
def _flare_family(x, y, values, slopes, d_alpha, alpha_max):
    """The family through a tip at (x >= 0, y) of a clamp frame: (N_x / B, N_y / B) [1/m^2], free length
    [m], base curvature [1/m], status."""
    r = math.sqrt(x * x + y * y)
    a = math.atan2(x, y)
    if not (0.0 <= a <= alpha_max) or r <= 0.0:     # a < 0: the tip lies inside the frame's tangent
        return 0.0, 0.0, r, 0.0, _FOLDED
    i, t = _cell(a, d_alpha, values.shape[0])
    s = 1.0 / (r * r)
    ell = r / _hermite(values, slopes, d_alpha, i, t, 2)
    return (s * _hermite(values, slopes, d_alpha, i, t, 0), s * _hermite(values, slopes, d_alpha, i, t, 1), ell,
            _hermite(values, slopes, d_alpha, i, t, 4) / ell, _RUNNING)


@njit(cache=True, fastmath=_FASTMATH)
def _leaving_at(z, ax, y, a, c, values, slopes, d_alpha, alpha_max):
    """The free part leaving the flare at height z (tip at (ax >= 0, y)): (base curvature - flare curvature,
    N_x / B, N_y / B in the sleeve frame, free length, status)."""
    st = z / c
    ct = math.sqrt(max(1.0 - st * st, 1e-300))
    g = a * (1.0 - ct)
    phi = math.atan(a * st / (c * ct))
    kappa_flare = a * c / (a * a * st * st + c * c * ct * ct) ** 1.5
    cp, sp = math.cos(phi), math.sin(phi)
    dx, dy = ax - g, y - z
    fx, fy, ell, kappa, status = _flare_family(dx * cp - dy * sp, dx * sp + dy * cp, values, slopes, d_alpha, alpha_max)
    return kappa - kappa_flare, fx * cp + fy * sp, -fx * sp + fy * cp, ell, status


#: 8-point Gauss-Legendre nodes and weights on [-1, 1] (the wrapped arc's length, :func:`_wrapped_excess`).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


@njit(cache=True, fastmath=_FASTMATH)
def _wrapped_excess(z, a, c):
    """The flare's arc from its vertex to height z less z [m]: the integral of sqrt(1 + g'^2) - 1 with
    g' = (a / c) s / sqrt(1 - s^2), s = z' / c (8-point Gauss-Legendre; 5e-6 m at the default flare's largest
    wrap, 3.4e-3 m at 0.19 m up a flare 0.5 m tall)."""
    out = 0.0
    for k in range(_GL_X.shape[0]):
        st = 0.5 * z * (_GL_X[k] + 1.0) / c
        gp = a * st / (c * math.sqrt(max(1.0 - st * st, 1e-300)))
        out += _GL_W[k] * (math.sqrt(1.0 + gp * gp) - 1.0)
    return 0.5 * z * out


@njit(cache=True, fastmath=_FASTMATH)
def _flare_force(x, y, B, fl, values, slopes, d_alpha, alpha_max):
    """Tip force (N_x, N_y) [N], external length ell [m] and status with the rod wrapping the flare ``fl``
    (R_f, c); the same returns as ``reduced.dynamics._force``."""
    c = fl[1]
    a = c * c / fl[0]
    ax = abs(x)
    res, fx, fy, ell_free, status = _leaving_at(0.0, ax, y, a, c, values, slopes, d_alpha, alpha_max)
    z_star = 0.0
    if status == _RUNNING and res > 0.0:
        # wrapped: the separation height z*, where the free part's base curvature is the flare's. Above z* the
        # residual is negative or, on a tall flare whose tangent has turned past the tip, the free part has no
        # family member at all: both count as "above". Bracket by doubling from c / 1024, then bisect.
        lo, hi = 0.0, c / 1024.0
        while True:
            res_hi, fx, fy, ell_free, status = _leaving_at(hi, ax, y, a, c, values, slopes, d_alpha, alpha_max)
            if status != _RUNNING or res_hi <= 0.0:
                break
            if hi >= 0.999 * c:
                return 0.0, 0.0, 0.0, _FOLDED        # wraps past the flare's top: outside the model
            lo, hi = hi, min(2.0 * hi, 0.999 * c)
        hi_fails = status != _RUNNING
        for _ in range(60):
            if hi - lo < 1e-10:
                break
            mid = 0.5 * (lo + hi)
            r_mid, fx, fy, ell_free, status = _leaving_at(mid, ax, y, a, c, values, slopes, d_alpha, alpha_max)
            if status == _RUNNING and r_mid > 0.0:
                lo = mid
            else:
                hi, hi_fails = mid, status != _RUNNING
        if hi_fails:
            return 0.0, 0.0, 0.0, _FOLDED            # the family ends before the rod leaves the flare
        z_star = 0.5 * (lo + hi)
        res, fx, fy, ell_free, status = _leaving_at(z_star, ax, y, a, c, values, slopes, d_alpha, alpha_max)
    if status != _RUNNING:
        return 0.0, 0.0, ell_free, status
    if x < 0.0:
        fx = -fx
    ell_wrapped = z_star + _wrapped_excess(z_star, a, c) if z_star > 0.0 else 0.0
    return B * fx, B * fy, ell_wrapped + ell_free, _RUNNING


@njit(cache=True, fastmath=_FASTMATH)
def _tip_force(x, y, B, values, slopes, d_alpha, alpha_max, fl):
    """The paper's sharp exit (fl[0] == 0) or the rod wrapping the flare fl = (R_f, c)."""
    if fl[0] > 0.0:
        return _flare_force(x, y, B, fl, values, slopes, d_alpha, alpha_max)
    return _force(x, y, B, values, slopes, d_alpha, alpha_max)


@njit(cache=True, fastmath=_FASTMATH)
def _ell_gradient(x, y, values, slopes, d_alpha):
    """(d ell/dx, d ell/dy) of ell = r / rho(alpha), alpha = atan2(|x|, y)."""
    r = math.sqrt(x * x + y * y)
    i, t = _cell(math.atan2(abs(x), y), d_alpha, values.shape[0])
    rho = _hermite(values, slopes, d_alpha, i, t, 2)
    drho = _hermite_slope(values, slopes, d_alpha, i, t, 2)
    sg = 1.0 if x >= 0.0 else -1.0
    lx = x / (r * rho) - drho * sg * y / (r * rho * rho)
    ly = y / (r * rho) + drho * abs(x) / (r * rho * rho)
    return lx, ly


@njit(cache=True, fastmath=_FASTMATH)
def _theta_rate_force(z, C, values, slopes, d_alpha):
    """-C theta_L' grad theta_L [N] at the state z: theta_L = theta(alpha), alpha = atan2(|x|, y), so
    grad theta_L = theta_alpha (sg y, -|x|) / r^2 (sg the sign of x; its square drops out)."""
    x, y = z[0], z[1]
    r2 = x * x + y * y
    i, t = _cell(math.atan2(abs(x), y), d_alpha, values.shape[0])
    th_a = _hermite_slope(values, slopes, d_alpha, i, t, 3)
    sg = 1.0 if x >= 0.0 else -1.0
    ax, ay = th_a * sg * y / r2, -th_a * abs(x) / r2
    rate = ax * z[2] + ay * z[3]
    return -C * rate * ax, -C * rate * ay


@njit(cache=True)
def _detent_amplitude(det, th):
    """Relative detent amplitude scale * pp(theta) / 2, log-log interpolation in the table of ``det``."""
    n = 4
    if th <= det[3]:
        pp = det[3 + n]
    elif th >= det[3 + n - 1]:
        pp = det[3 + 2 * n - 1]
    else:
        j = 0
        while th > det[3 + j + 1]:
            j += 1
        ta, tb = det[3 + j], det[3 + j + 1]
        pa, pb = det[3 + n + j], det[3 + n + j + 1]
        w = (math.log(th) - math.log(ta)) / (math.log(tb) - math.log(ta))
        pp = math.exp(math.log(pa) + w * (math.log(pb) - math.log(pa)))
    return 0.5 * det[1] * pp


@njit(cache=True)
def _drag_row(det, base, th):
    """The drag of the table row at ``base`` at |theta_L| = ``th``: linear in theta_L, held at the row's ends."""
    n = int(det[base + 1])
    t0 = base + 2
    d0 = base + 2 + DRAG_POINTS_MAX
    if th <= det[t0]:
        return det[d0]
    if th >= det[t0 + n - 1]:
        return det[d0 + n - 1]
    j = 0
    while th > det[t0 + j + 1]:
        j += 1
    w = (th - det[t0 + j]) / (det[t0 + j + 1] - det[t0 + j])
    return det[d0 + j] + w * (det[d0 + j + 1] - det[d0 + j])


@njit(cache=True)
def _exit_drag(det, ell, th):
    """The exit drag D(ell, theta_L) [N s/m] of ``det`` (reduced.detent): its table where it has one (linear
    in ell between rows, held beyond the first and last), else max(drag + drag_theta2 theta_L^2, 0)."""
    nr = int(det[DRAG_AT])
    if nr == 0:
        return max(det[11] + det[12] * th * th, 0.0)
    first = DRAG_AT + 1
    last = first + (nr - 1) * DRAG_ROW
    if nr == 1 or ell <= det[first]:
        return _drag_row(det, first, th)
    if ell >= det[last]:
        return _drag_row(det, last, th)
    a = first
    while ell > det[a + DRAG_ROW]:
        a += DRAG_ROW
    b = a + DRAG_ROW
    w = (ell - det[a]) / (det[b] - det[a])
    return (1.0 - w) * _drag_row(det, a, th) + w * _drag_row(det, b, th)


@njit(cache=True, fastmath=_FASTMATH)
def _rhs(t, z, m, m_lat0, m_lat1, c_m0, c_m1, B, g, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max,
         det, fl):
    """Accelerations. m: axial mass and weight; lateral mass m_lat0 + m_lat1 ell; damper mass c_m0 + c_m1 ell.

    With m_lat1 != 0 ('rayleigh') the equations are Lagrange's for T = m_lat(ell) X'^2 / 2 + m y'^2 / 2
    (X' = x' + u_g' the absolute lateral velocity), so energy is conserved without drive and damping.
    """
    nx, ny, ell, st = _tip_force(z[0], z[1], B, values, slopes, d_alpha, alpha_max, fl)
    m_lat = m_lat0 + m_lat1 * ell
    c = 2.0 * zeta * math.sqrt(3.0 * (c_m0 + c_m1 * ell) * B / (ell * ell * ell)) if ell > 0.0 else 0.0
    wt = omega * t + phase
    u_dot = -u_amp * omega * math.sin(wt)
    u_ddot = -u_amp * omega * omega * math.cos(wt)
    vX = z[2] + u_dot
    fx = -nx - c * vX
    fy = -ny - c * z[3]
    if det[0] > 0.0 and st == _RUNNING:
        # cell detent (reduced.detent): the axial force M^2/(2B) modulated with period ds in ell
        i, tt = _cell(math.atan2(abs(z[0]), z[1]), d_alpha, values.shape[0])
        th = abs(_hermite(values, slopes, d_alpha, i, tt, 3))
        if det[1] != 0.0:
            mom = B * _hermite(values, slopes, d_alpha, i, tt, 4) / ell
            fe = 0.5 * mom * mom / B
            fy += -fe * _detent_amplitude(det, th) * math.sin(2.0 * math.pi * ell / det[0] + det[2])
        if det[11] != 0.0 or det[12] != 0.0 or det[DRAG_AT] > 0.0:
            # exit drag on the family's sliding rate (reduced.detent), never negative: a passive exit
            # cannot feed energy in where the fitted quadratic in theta_L crosses zero
            gx, gy = _ell_gradient(z[0], z[1], values, slopes, d_alpha)
            fy += -_exit_drag(det, ell, th) * (gx * z[2] + gy * z[3])
        if det[THETA_RATE_AT] > 0.0:
            # the exit's bending-rate damping (reduced.detent): Rayleigh C theta_L'^2 / 2, theta_L = theta(alpha)
            fx_t, fy_t = _theta_rate_force(z, det[THETA_RATE_AT], values, slopes, d_alpha)
            fx += fx_t
            fy += fy_t
        # prescribed axial tones (reduced.detent.broadband): a_k sin(w_k t + phi_k)
        k = TONES_AT
        while k + 2 < det.shape[0]:
            fy += det[k] * math.sin(det[k + 1] * t + det[k + 2])
            k += 3
    if m_lat1 != 0.0 and st == _RUNNING:
        lx, ly = _ell_gradient(z[0], z[1], values, slopes, d_alpha)
        ell_dot = lx * z[2] + ly * z[3]
        fx += -m_lat1 * ell_dot * vX + 0.5 * m_lat1 * vX * vX * lx
        fy += 0.5 * m_lat1 * vX * vX * ly
    return z[2], z[3], fx / m_lat - u_ddot, fy / m - g, ell, st


@njit(cache=True, fastmath=_FASTMATH)
def _integrate(z0, t0, dt, n_steps, sample_every, m, m_lat0, m_lat1, c_m0, c_m1, B, g, zeta, L, u_amp, omega, phase, ell_inject,
               max_phase, values, slopes, d_alpha, alpha_max, out_t, out_z, out_ell, det, fl):
    """RK4 from t0 for n_steps of dt; writes samples every ``sample_every`` steps.

    Each step is subdivided so that h sqrt(3B/(m_lat ell^3)) <= max_phase and |y'| h <= ell_inject / 4
    (a falling rod cannot jump over the injection length); events are checked after every sub-step and
    their time interpolated linearly in ell. Returns (n_samples, status, t_event, z_final, t_final).
    """
    z = z0.copy()
    k1 = np.empty(4)
    k2 = np.empty(4)
    k3 = np.empty(4)
    k4 = np.empty(4)
    tmp = np.empty(4)
    _, _, ell, st = _tip_force(z[0], z[1], B, values, slopes, d_alpha, alpha_max, fl)
    out_t[0] = t0
    out_z[0, :] = z
    out_ell[0] = ell
    ns = 1
    if st != _RUNNING:
        return ns, st, t0, z, t0
    for step in range(n_steps):
        w_n = math.sqrt(3.0 * B / ((m_lat0 + m_lat1 * ell) * ell * ell * ell)) if ell > 0.0 else 1e30
        fall = abs(z[3])      # axial speed: how fast ell can run out through the injection length
        n_sub = max(1.0, math.ceil(w_n * dt / max_phase), math.ceil(4.0 * fall * dt / ell_inject))
        n_sub = int(min(n_sub, 100000.0))
        h = dt / n_sub
        for sub in range(n_sub):
            ts = t0 + step * dt + sub * h
            ell_prev = ell
            a0, a1, a2, a3, _, s1 = _rhs(ts, z, m, m_lat0, m_lat1, c_m0, c_m1, B, g, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max, det, fl)
            k1[0] = a0; k1[1] = a1; k1[2] = a2; k1[3] = a3
            for j in range(4):
                tmp[j] = z[j] + 0.5 * h * k1[j]
            a0, a1, a2, a3, _, s2 = _rhs(ts + 0.5 * h, tmp, m, m_lat0, m_lat1, c_m0, c_m1, B, g, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max, det, fl)
            k2[0] = a0; k2[1] = a1; k2[2] = a2; k2[3] = a3
            for j in range(4):
                tmp[j] = z[j] + 0.5 * h * k2[j]
            a0, a1, a2, a3, _, s3 = _rhs(ts + 0.5 * h, tmp, m, m_lat0, m_lat1, c_m0, c_m1, B, g, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max, det, fl)
            k3[0] = a0; k3[1] = a1; k3[2] = a2; k3[3] = a3
            for j in range(4):
                tmp[j] = z[j] + h * k3[j]
            a0, a1, a2, a3, _, s4 = _rhs(ts + h, tmp, m, m_lat0, m_lat1, c_m0, c_m1, B, g, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max, det, fl)
            k4[0] = a0; k4[1] = a1; k4[2] = a2; k4[3] = a3
            if s1 + s2 + s3 + s4 != 0:
                return ns, _FOLDED, ts, z, ts       # z: the last valid state, at ts
            for j in range(4):
                z[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            te = ts + h
            for j in range(4):
                if not math.isfinite(z[j]):
                    return ns, _NONFINITE, te, z, te
            _, _, ell, st = _tip_force(z[0], z[1], B, values, slopes, d_alpha, alpha_max, fl)
            if st != _RUNNING:
                return ns, st, te, z, te
            if ell < ell_inject:
                frac = (ell_prev - ell_inject) / (ell_prev - ell) if ell_prev != ell else 1.0
                return ns, _INJECTED, ts + frac * h, z, te
            if ell > L:
                frac = (L - ell_prev) / (ell - ell_prev) if ell_prev != ell else 1.0
                return ns, _EJECTED, ts + frac * h, z, te
        if (step + 1) % sample_every == 0:
            out_t[ns] = t0 + (step + 1) * dt
            out_z[ns, :] = z
            out_ell[ns] = ell
            ns += 1
    return ns, _RUNNING, math.nan, z, t0 + n_steps * dt


# ---------------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------------

def _table_arrays():
    tab = elastica.table()
    return tab.values, tab.slopes, tab.d_alpha, tab.alpha_max


def observables(params: SystemParameters, z, ell):
    """theta_tip [rad], exit moment M [N m] and bending energy [J] on samples (one table pass)."""
    values, slopes, d_alpha, _ = _table_arrays()
    x, y = z[:, X], z[:, Y]
    q = np.clip(np.arctan2(np.abs(x), y) / d_alpha, 0, values.shape[0] - 1 - 1e-9)
    i = q.astype(int)
    t = q - i
    t2, t3 = t * t, t * t * t
    h = (2 * t3 - 3 * t2 + 1, (t3 - 2 * t2 + t) * d_alpha, -2 * t3 + 3 * t2, (t3 - t2) * d_alpha)
    cols = slice(3, 6)    # theta_tip, moment, energy
    v = (h[0][:, None] * values[i, cols] + h[1][:, None] * slopes[i, cols]
         + h[2][:, None] * values[i + 1, cols] + h[3][:, None] * slopes[i + 1, cols])
    sgn = np.where(x < 0.0, -1.0, 1.0)
    B = params.bending_stiffness
    return sgn * v[:, 0], sgn * B * v[:, 1] / ell, B * v[:, 2] / ell


def family_ell(x, y) -> np.ndarray:
    """External length [m] of the configurational elastica through the tip (x, y) [m] (arrays): the
    length the reduced model assigns to a tip position, ell = r / rho(alpha). Applied to another engine's
    tip, ``ell - family_ell(x_tip, y_tip)`` is the arc length that engine's rod spends differently from
    the configurational shape (e.g. wrapped on a curved exit)."""
    values, slopes, d_alpha, _ = _table_arrays()
    x, y = np.asarray(x, float), np.asarray(y, float)
    q = np.clip(np.arctan2(np.abs(x), y) / d_alpha, 0, values.shape[0] - 1 - 1e-9)
    i = q.astype(int)
    t = q - i
    t2, t3 = t * t, t * t * t
    rho = ((2 * t3 - 3 * t2 + 1) * values[i, 2] + (t3 - 2 * t2 + t) * d_alpha * slopes[i, 2]
           + (-2 * t3 + 3 * t2) * values[i + 1, 2] + (t3 - t2) * d_alpha * slopes[i + 1, 2])
    return np.hypot(x, y) / rho


def energy(params: SystemParameters, t, z, ell, phase: float = 0.0, bending=None):
    """Total mechanical energy [J] in the absolute frame: kinetic + gravity + bending."""
    if bending is None:
        bending = observables(params, z, ell)[2]
    if params.lumping == "elastica":
        from . import lumping

        return lumping.energy(params, t, z, ell, phase, bending)
    u_dot = -params.u_amp * params.omega * np.sin(params.omega * t + phase)
    m0, m1 = params.lateral_mass_coefficients
    kinetic = 0.5 * (m0 + m1 * ell) * (z[:, VX] + u_dot) ** 2 + 0.5 * params.mass * z[:, VY] ** 2
    return kinetic + params.mass * params.weight_gravity * z[:, Y] + bending


#: Most output samples one run may return. Memory, not time, sets it: the kernel writes 6 float64 columns
#: (t, x, y, vx, vy, ell; 48 B per sample) and the result with its observables peaks at ~240 B per sample
#: (tracemalloc, 2e6 samples of System B), so 2e7 samples peak near 5 GB. A longer run needs a smaller
#: ``samples_per_period`` (or continuation with :func:`final_state`).
MAX_SAMPLES = 2e7


def _check_duration(duration: float, freq: float, samples_per_period: int) -> None:
    """Raise ParameterError unless 0 < duration and the run's output fits :data:`MAX_SAMPLES` samples.

    Checked before anything is allocated: ``simulate(p, 1e9)`` would otherwise ask for terabytes.
    """
    if not (math.isfinite(duration) and duration > 0):
        raise ParameterError(f"duration = {duration!r} s must be finite and > 0")
    if samples_per_period < 1:
        raise ParameterError(f"samples_per_period = {samples_per_period} must be >= 1")
    n_samples = duration * freq * samples_per_period      # float: no overflow for absurd durations
    if n_samples > MAX_SAMPLES:
        d_max = MAX_SAMPLES / (freq * samples_per_period)
        raise ParameterError(
            f"duration = {duration!r} s would give {n_samples:.3g} output samples (freq = {freq:.4g} Hz, "
            f"samples_per_period = {samples_per_period}), above the cap MAX_SAMPLES = {MAX_SAMPLES:.0e} "
            f"(~240 B of memory per sample); duration must lie in (0, {d_max:.4g}] s at these settings: "
            "lower samples_per_period or continue a run from final_state(result)")


def _check_run_args(duration: float, steps_per_period: int, samples_per_period: int, freq: float) -> None:
    _check_duration(duration, freq, samples_per_period)
    if steps_per_period < 8:
        raise ParameterError(f"steps_per_period = {steps_per_period} must be >= 8")
    if steps_per_period % samples_per_period:
        raise ParameterError(
            f"samples_per_period = {samples_per_period} must divide steps_per_period = {steps_per_period}")


def simulate(params: SystemParameters, duration: float, initial: Optional[TipInitialState] = None, *,
             steps_per_period: int = 100, samples_per_period: int = 100,
             injection_length: float = INJECTION_LENGTH, t_start: float = 0.0,
             max_step_phase: float = MAX_STEP_PHASE, detent=None, flare=None) -> SimulationResult:
    """Integrate the reduced model for ``duration`` seconds.

    Parameters
    ----------
    params : SystemParameters
    duration : float
        Simulated time [s]; rounded up to whole steps.
    initial : TipInitialState, optional
        Start; default :func:`counterphase_initial_state` (the asymptotic stable twin solution).
    steps_per_period : int
        RK4 steps per drive period 1/freq (subdivided automatically at short external lengths).
    samples_per_period : int
        Output samples per period; must divide ``steps_per_period``. With a multiple of 4 the samples
        include t = k/f, (k+1/4)/f, (k+1/2)/f.
    injection_length : float
        ell [m] below which the rod counts as injected.
    t_start : float
        Time [s] of the first sample (the drive phase at t_start is ``initial.phase``).
    max_step_phase : float
        Largest step times the local lateral frequency sqrt(3B/(m ell^3)); steps are subdivided to
        respect it (only at short external lengths, far below resonance).
    detent : reduced.detent.Detent, optional
        The cell detent of a chain's exit, an extension of the paper's model (default: none).
    flare : reduced.flare.Flare, optional
        A curved exit the rod wraps (the MuJoCo guide's flare), an extension of the paper's model (default:
        none, the sharp exit). ``ell`` is then measured from the flare's vertex; the other observables
        (theta_tip, moment, energy) are the sharp-exit family's at the same tip.

    Returns
    -------
    SimulationResult with extra observables ``vx_tip``, ``vy_tip`` [m/s], ``moment`` [N m] (exit bending
    moment M), ``eshelby_from_moment`` [N] (configurational force M^2/(2B)) and ``energy`` [J]; metadata
    ``initial`` and ``final_state`` (dicts of :class:`TipInitialState`, see :func:`final_state`).

    Raises
    ------
    ParameterError
        For duration <= 0, or a duration whose output would exceed :data:`MAX_SAMPLES` samples
        (duration > MAX_SAMPLES / (freq samples_per_period)); for steps_per_period < 8 or a
        samples_per_period that does not divide it.
    """
    _check_run_args(duration, steps_per_period, samples_per_period, params.freq)
    if initial is None:
        initial = counterphase_initial_state(params)
    values, slopes, d_alpha, alpha_max = _table_arrays()
    dt = params.period / steps_per_period
    n_steps = int(math.ceil(duration / dt - 1e-9))
    every = steps_per_period // samples_per_period
    n_out = n_steps // every + 2
    out_t = np.empty(n_out)
    out_z = np.empty((n_out, 4))
    out_ell = np.empty(n_out)
    z0 = initial.as_array().astype(float)
    from .detent import OFF
    det = OFF if detent is None else detent.as_array()
    if detent is not None and detent.tones:
        # the kernel's clock starts at 0: the tones' phases at t_start, so that a continued run (a protocol's
        # next step) carries on the same force
        det[TONES_AT + 2::3] += det[TONES_AT + 1::3] * t_start
    from . import flare as _flare
    fl = _flare.OFF if flare is None else flare.as_array()
    # the kernel's drive is u_amp cos(omega (t - t_start) + phase)
    wall = time.perf_counter()
    if params.lumping == "elastica":
        from . import lumping

        if detent is not None or flare is not None:
            raise ParameterError("detent and flare are not implemented with lumping='elastica' (its own kernel, "
                                 "reduced.lumping); use lumping='rayleigh' or neither")
        ns, status, t_event, z_final, t_final = lumping.integrate(
            params, z0, dt, n_steps, every, initial.phase, injection_length, max_step_phase, out_t, out_z, out_ell)
    else:
        ns, status, t_event, z_final, t_final = _integrate(
            z0, 0.0, dt, n_steps, every, params.mass, *params.lateral_mass_coefficients,
            *params.damper_mass_coefficients, params.bending_stiffness, params.weight_gravity, params.zeta,
            params.rod_length, params.u_amp, params.omega, initial.phase, injection_length, max_step_phase,
            values, slopes, d_alpha, alpha_max, out_t, out_z, out_ell, det, fl)
    wall = time.perf_counter() - wall
    t_rel = out_t[:ns].copy()
    z = out_z[:ns].copy()
    ell = out_ell[:ns].copy()
    theta, moment, bending = observables(params, z, ell)
    u = params.u_amp * np.cos(params.omega * t_rel + initial.phase)
    e = energy(params, t_rel, z, ell, initial.phase, bending)
    t = t_rel + t_start
    final = TipInitialState(*map(float, z_final), phase=float((initial.phase + params.omega * t_final) % (2 * math.pi)))
    return SimulationResult(
        t=t, ell=ell, theta_tip=theta, x_tip=z[:, X], y_tip=z[:, Y], u_sleeve=u,
        outcome=_OUTCOME[status], message=STATUS_MESSAGES[status],
        t_event=None if status == _RUNNING else float(t_event + t_start),
        params=params, engine="reduced",
        extra={"vx_tip": z[:, VX], "vy_tip": z[:, VY], "moment": moment,
               "eshelby_from_moment": moment ** 2 / (2 * params.bending_stiffness), "energy": e},
        metadata={"integrator": "RK4 fixed step (compiled), alpha-table elastica", "timestep": dt,
                  "versions": _versions(),
                  "steps_per_period": steps_per_period, "samples_per_period": samples_per_period,
                  "injection_length": injection_length, "wall_time": wall,
                  "initial": initial.__dict__, "final_state": final.__dict__,
                  "detent": None if detent is None else {
                      **detent.to_dict(), **({"tones_rms": detent.tones_rms()} if detent.tones else {})},
                  "flare": None if flare is None else {"radius": flare.radius, "height": flare.height}},
    )


def _versions() -> dict:
    import numba
    import scipy
    from importlib import metadata

    try:
        pkg = metadata.version("sliding-sleeve")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        pkg = "unknown"
    return {"sliding-sleeve": pkg, "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__}


def final_state(result: SimulationResult) -> TipInitialState:
    """The state at the end of a run, to continue from (phase of the drive included)."""
    return TipInitialState(**result.metadata["final_state"])


def initial_from_ell_theta(ell: float, theta_tip: float, phase: float = 0.0) -> TipInitialState:
    """A tip at rest (relative to the sleeve) in the configurational state (ell, theta_tip)."""
    x, y = elastica.state_from_ell_theta(ell, theta_tip)
    return TipInitialState(x, y, 0.0, 0.0, phase)


def counterphase_initial_state(params: SystemParameters) -> TipInitialState:
    """Start on the asymptotic counter-phase twin solution, mapped through the exact elastica.

    At t = 0 (u_g = +u_amp): theta_L = eps_theta^- (< 0), ell = ell_m^- (1 - eps_ell), both at rest.
    """
    a = asymptotics(params.mass, params.bending_stiffness, params.freq, params.u_amp, params.weight_gravity)
    ell0 = a.ell_m_minus * (1.0 - a.eps_ell_minus)
    if not ell0 < params.rod_length:
        raise ParameterError(
            f"freq = {params.freq:.4g} Hz: the asymptotic counter-phase start needs ell = {ell0:.3f} m, longer "
            f"than the rod (L = {params.rod_length} m); raise freq or rod_length, or start otherwise")
    if not abs(a.eps_theta_minus) < elastica.THETA_TIP_MAX:
        raise ParameterError(
            f"freq = {params.freq:.4g} Hz: the asymptotic start's tip rotation {a.eps_theta_minus:.3f} rad is "
            f"beyond the configurational family (|theta_L| < {elastica.THETA_TIP_MAX} rad)")
    return initial_from_ell_theta(ell0, a.eps_theta_minus)


#: Largest tip rotation a hold-and-release start may put the rod at [rad].
HOLD_THETA_MAX = 1.5


def hold_and_release(params: SystemParameters, ell_hold: float) -> TipInitialState:
    """Hold the external length fixed at ``ell_hold`` [m] (a clamped cantilever with tip mass driven by
    the sleeve) in its forced steady state, and release it at a whole period (u_g = u_amp).

    The held rod is taken as the linear clamped oscillator m x'' + c x' + 3B/ell^3 x = -m u_g'' - c u_g'.
    Its periodic steady state is solved exactly (complex amplitude X; x = Re X, x' = Re(i omega X) at
    phase 0), so no hold transient has to be integrated; the tip is put on the configurational family at
    that lateral offset with zero axial velocity. Raises ParameterError when the held amplitude would
    exceed theta_L = 1.5 rad (too close to resonance). The MuJoCo engine holds its chain dynamically.
    """
    if not (0.0 < ell_hold < params.rod_length):
        raise ParameterError(f"ell_hold = {ell_hold!r} m must lie in (0, L = {params.rod_length})")
    m, B, w = params.mass, params.bending_stiffness, params.omega
    k = 3.0 * B / ell_hold ** 3
    c = 2.0 * params.zeta * math.sqrt(3.0 * m * B / ell_hold ** 3)
    # forcing: -m u'' - c u' with u = U e^{i w t}: (m w^2 - i w c) U
    amp = (m * w ** 2 - 1j * w * c) * params.u_amp / (k - m * w ** 2 + 1j * w * c)
    x0 = float(amp.real)
    vx0 = float((1j * w * amp).real)
    # configurational tip position with this lateral offset and external length ell_hold
    from scipy.optimize import brentq

    if x0 == 0.0:
        return TipInitialState(0.0, ell_hold, 0.0, 0.0, 0.0)
    x_max = elastica.state_from_ell_theta(ell_hold, HOLD_THETA_MAX)[0]
    if abs(amp) > x_max:
        raise ParameterError(
            f"ell_hold = {ell_hold:.4g} m is too close to resonance (ell_c = "
            f"{(3 * B / (m * w ** 2)) ** (1 / 3):.4g} m): the held cantilever's steady amplitude "
            f"{abs(amp):.3g} m exceeds the {x_max:.3g} m reached at theta_L = {HOLD_THETA_MAX} rad")
    th = brentq(lambda th: elastica.state_from_ell_theta(ell_hold, th)[0] - abs(x0), 1e-12, HOLD_THETA_MAX)
    x, y = elastica.state_from_ell_theta(ell_hold, math.copysign(th, x0))
    return TipInitialState(x, y, vx0, 0.0, 0.0)


#: Central-difference step [m] of the direct baseline's d ell/d(x, y) (lumping='rayleigh').
_GRAD_STEP = 1e-6


def _direct_ell_gradient(x: float, y: float, bending_stiffness: float, guess=None) -> tuple:
    """(d ell/dx, d ell/dy) [-] at the tip (x, y) [m] by central differences of the direct solve.

    Each of the four solves of :func:`reduced.elastica.solve_tip_direct` is warm-started at ``guess``
    (the centre's (ell, theta_L, beta)). Step :data:`_GRAD_STEP` = 1e-6 m: at the exp130 counter-phase
    start the truncation error is ~1e-12 and the round-off ~2e-11 (1e-7 m gave 1e-9 from round-off,
    1e-5 m 1e-10 from truncation). The table's analytic gradient is not used, so the baseline stays
    independent of the table.
    """
    h = _GRAD_STEP
    ell = [elastica.solve_tip_direct(x + dx, y + dy, bending_stiffness, guess)[0].ell
           for dx, dy in ((h, 0.0), (-h, 0.0), (0.0, h), (0.0, -h))]
    return (ell[0] - ell[1]) / (2 * h), (ell[2] - ell[3]) / (2 * h)


def simulate_direct(params: SystemParameters, duration: float, initial: Optional[TipInitialState] = None, *,
                    rtol: float = 1e-10, atol: float = 1e-13, samples_per_period: int = 100,
                    injection_length: float = INJECTION_LENGTH) -> SimulationResult:
    """Baseline: DOP853 with a direct solve of the paper's algebraic system in every right-hand side.

    No table and no use of k^2 = 1/2: :func:`reduced.elastica.solve_tip_direct` (fsolve, warm-started)
    is called at each evaluation. Slow (~10^4 x the compiled kernel); for verification and benchmarks.
    Same equations as the compiled kernel, including, with lumping='rayleigh' (lateral mass
    m_lat0 + m_lat1 ell), the Lagrange terms of the length-dependent lateral inertia.

    Parameters
    ----------
    params : SystemParameters
    duration : float
        Simulated time [s]; rounded to whole samples.
    initial : TipInitialState, optional
        Start; default :func:`counterphase_initial_state`.
    rtol, atol : float
        DOP853 tolerances (relative; absolute in m and m/s).
    samples_per_period : int
        Output samples per drive period 1/freq (>= 1).
    injection_length : float
        ell [m] below which the rod counts as injected.

    Returns
    -------
    SimulationResult with extra ``vx_tip``, ``vy_tip`` [m/s] and metadata ``initial`` and ``final_state``
    (the state at the last sample, or at the injection/ejection event), so :func:`final_state` continues it.

    Raises
    ------
    ParameterError
        For duration <= 0 or one whose output would exceed :data:`MAX_SAMPLES` samples.
    """
    from scipy.integrate import solve_ivp

    _check_duration(duration, params.freq, samples_per_period)
    if params.lumping == "elastica":
        raise ParameterError("lumping='elastica' has no direct baseline (simulate_direct integrates the "
                             "scalar-mass rules); use simulate")
    if initial is None:
        initial = counterphase_initial_state(params)
    m, B, g, zeta = params.mass, params.bending_stiffness, params.weight_gravity, params.zeta
    w, U, ph = params.omega, params.u_amp, initial.phase
    m_lat0, m_lat1 = params.lateral_mass_coefficients
    c_m0, c_m1 = params.damper_mass_coefficients
    guess = [None]

    def solve(x, y):
        st, z = elastica.solve_tip_direct(x, y, B, guess[0])
        guess[0] = z
        return st

    def rhs(t, s):
        st = solve(s[0], s[1])
        m_lat = m_lat0 + m_lat1 * st.ell
        c = 2.0 * zeta * math.sqrt(3.0 * (c_m0 + c_m1 * st.ell) * B / st.ell ** 3)
        u_dot = -U * w * math.sin(w * t + ph)
        u_ddot = -U * w * w * math.cos(w * t + ph)
        vX = s[2] + u_dot                     # absolute lateral velocity X'
        fx = -st.force_x - c * vX
        fy = -st.force_y - c * s[3]
        if m_lat1 != 0.0:
            # Lagrange's equations for T = m_lat(ell) X'^2/2 + m y'^2/2 (as the kernel's _rhs)
            lx, ly = _direct_ell_gradient(s[0], s[1], B, guess[0])
            ell_dot = lx * s[2] + ly * s[3]
            fx += -m_lat1 * ell_dot * vX + 0.5 * m_lat1 * vX * vX * lx
            fy += 0.5 * m_lat1 * vX * vX * ly
        return [s[2], s[3], fx / m_lat - u_ddot, fy / m - g]

    def inject(t, s):
        return solve(s[0], s[1]).ell - injection_length
    inject.terminal, inject.direction = True, -1

    def eject(t, s):
        return solve(s[0], s[1]).ell - params.rod_length
    eject.terminal, eject.direction = True, 1

    n = int(round(duration * params.freq * samples_per_period))
    t_eval = np.arange(n + 1) / (params.freq * samples_per_period)
    wall = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), initial.as_array(), method="DOP853", t_eval=t_eval,
                    events=(inject, eject), rtol=rtol, atol=atol)
    wall = time.perf_counter() - wall
    z = sol.y.T
    states = [elastica.solve_tip_direct(x, y, B)[0] for x, y in z[:, :2]]
    ell = np.array([s.ell for s in states])
    theta = np.array([s.theta_tip for s in states])
    t_final, z_final = float(sol.t[-1]), sol.y[:, -1]      # last sample, unless an event ended the run
    if sol.status == 1 and len(sol.t_events[0]):
        outcome, msg, te = "injected", STATUS_MESSAGES[_INJECTED], float(sol.t_events[0][0])
        t_final, z_final = te, sol.y_events[0][0]
    elif sol.status == 1:
        outcome, msg, te = "ejected", STATUS_MESSAGES[_EJECTED], float(sol.t_events[1][0])
        t_final, z_final = te, sol.y_events[1][0]
    elif sol.status < 0:
        outcome, msg, te = "diverged", f"diverged: {sol.message}", float(sol.t[-1])
    else:
        outcome, msg, te = "sustained", STATUS_MESSAGES[_RUNNING], None
    final = TipInitialState(*map(float, z_final), phase=float((ph + w * t_final) % (2 * math.pi)))
    return SimulationResult(
        t=sol.t, ell=ell, theta_tip=theta, x_tip=z[:, X], y_tip=z[:, Y],
        u_sleeve=U * np.cos(w * sol.t + ph), outcome=outcome, message=msg, t_event=te, params=params,
        engine="reduced", extra={"vx_tip": z[:, VX], "vy_tip": z[:, VY]},
        metadata={"integrator": f"DOP853 rtol={rtol} + direct algebraic solve", "wall_time": wall,
                  "nfev": int(sol.nfev), "initial": initial.__dict__, "final_state": final.__dict__})
