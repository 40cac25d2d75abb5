r"""Elastica of the external rod with the configurational balance (paper, Eqs. geout-oss_elastica2).

Conventions (derived here; the paper's printed signs of beta are not self-consistent, see NOTES):

* relative frame x-y attached to the sleeve exit, y up along the sleeve, x horizontal; arc length s
  from the exit, tangent (x', y') = (sin theta, cos theta), so a positive tip rotation gives x > 0;
* N = (N_x, N_y) = R (sin beta, -cos beta) is the force the tip mass applies to the rod (Eq. boundcond);
* the elastica B theta'' + N_x cos theta - N_y sin theta = 0 becomes the pendulum
  B phi'' = -R sin phi in phi = theta + beta, with phi(0) = beta (clamped at the exit) and phi'(ell) = 0;
* the exit moment is M = B theta'(0) = N_x y_L - N_y x_L.

The first integral B phi'^2 / 2 = R (cos phi - cos phi_L) evaluated at the exit, together with the
configurational balance N_y = -M^2/(2B) (Eq. interfacial), gives R cos phi_L = 0: the tip force is
perpendicular to the tip tangent, phi_L = +-pi/2, and the elliptic parameter is fixed, m = k^2 = 1/2.
The configurational states are then a one-parameter family. We parametrise it by
u = pi/2 - psi_0 in [0, pi), where sin(beta/2) = k sin(psi_0), and with D = K(m) - F(psi_0|m),
Delta E = E(m) - E(psi_0|m):

    ell sqrt(R/B) = D,             theta_L = pi/2 - beta,
    x_L / ell = cos(beta) C - sin(beta) A,    y_L / ell = cos(beta) A + sin(beta) C,
    A = 2 Delta E / D - 1,   C = 2 k cos(psi_0) / D,   M ell / B = sqrt(2) D cos(psi_0),
    U ell / B = D (2 Delta E - D)   (bending energy of the external rod).

The tip direction alpha = atan2(x_L, y_L) is monotone in u up to alpha = 1.7378 rad (theta_L = 2.98 rad),
so a tip position (x_L, y_L) fixes the state: alpha gives u, then ell = |r_L| / rho(alpha). Tabulated
in alpha this reduces the paper's DAE to a 2-DOF ODE for the tip (see :mod:`reduced.dynamics`).

scipy.special's elliptic integrals take the parameter m = k^2, not the modulus k.

:func:`solve_tip_direct` solves the paper's algebraic system for general k (no use of k^2 = 1/2) and is
kept as the verification baseline; :func:`shoot` integrates the elastica ODE itself.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.special import ellipe, ellipeinc, ellipj, ellipk, ellipkinc

__all__ = [
    "ELLIPTIC_PARAMETER", "ALPHA_MAX", "family", "table", "tip_state", "rod_shape", "rod_velocity",
    "solve_tip_direct", "shoot", "TipState", "state_from_ell_theta",
]

#: Largest tip rotation of the family with a monotone tip direction [rad] (alpha = 1.7378 rad there).
THETA_TIP_MAX = 2.98

#: m = k^2 of the configurational family (k = sin(pi/4)).
ELLIPTIC_PARAMETER = 0.5
_K = math.sqrt(ELLIPTIC_PARAMETER)
_KM = float(ellipk(ELLIPTIC_PARAMETER))
_EM = float(ellipe(ELLIPTIC_PARAMETER))


def family(u):
    """Dimensionless configurational family at parameter ``u`` (array-like, 0 < u < pi).

    Returns a dict of arrays: ``beta``, ``theta_tip``, ``D`` (= ell sqrt(R/B)), ``xn``, ``yn``
    (tip position / ell), ``alpha`` (tip direction from the sleeve axis), ``rho`` (|r_L| / ell),
    ``moment`` (M ell / B), ``energy`` (U ell / B), ``psi0``.
    """
    u = np.asarray(u, dtype=float)
    psi0 = 0.5 * np.pi - u
    beta = 2.0 * np.arcsin(_K * np.sin(psi0))
    D = _KM - ellipkinc(psi0, ELLIPTIC_PARAMETER)
    dE = _EM - ellipeinc(psi0, ELLIPTIC_PARAMETER)
    A = 2.0 * dE / D - 1.0
    C = 2.0 * _K * np.cos(psi0) / D
    xn = np.cos(beta) * C - np.sin(beta) * A
    yn = np.cos(beta) * A + np.sin(beta) * C
    return {
        "u": u, "psi0": psi0, "beta": beta, "theta_tip": 0.5 * np.pi - beta, "D": D,
        "xn": xn, "yn": yn, "alpha": np.arctan2(xn, yn), "rho": np.hypot(xn, yn),
        "moment": math.sqrt(2.0) * D * np.cos(psi0), "energy": D * (2.0 * dE - D),
    }


@dataclass(frozen=True)
class Table:
    """Uniform table in the tip direction alpha in [0, ALPHA_TABLE] for the compiled kernel.

    ``values[i]`` and ``slopes[i]`` (d/d alpha) hold, per column: fx, fy (tip force N = B/r^2 (fx, fy)
    with r = |r_L|), rho (|r_L|/ell), theta_tip, moment (M ell / B), energy (U ell / B).
    """

    alpha_max: float
    d_alpha: float
    values: np.ndarray
    slopes: np.ndarray

    COLUMNS = ("fx", "fy", "rho", "theta_tip", "moment", "energy")


#: The family's tip direction is monotone up to 1.7378 rad (theta_L ~ 2.98 rad); states beyond are
#: treated as a folded rod (outcome 'diverged'). The table stops a little short of the turning point.
ALPHA_MAX = 1.70


@functools.lru_cache(maxsize=None)
def table(n: int = 4097) -> Table:
    """Build (once) the alpha table with cubic-Hermite data, accurate to ~1e-12."""
    # u ~ sqrt(alpha) near 0; a grid uniform in u^2 samples alpha nearly uniformly.
    u = np.sqrt(np.linspace(0.0, 2.75 ** 2, 40001))[1:]
    f = family(u)
    stop = int(np.argmax(f["alpha"] >= ALPHA_MAX + 0.01)) + 1
    f = {k: v[:stop] for k, v in f.items()}
    alpha = np.concatenate([[0.0], f["alpha"]])
    r2 = f["rho"] ** 2
    cols = {
        "fx": np.concatenate([[0.0], f["D"] ** 2 * np.sin(f["beta"]) * r2]),
        "fy": np.concatenate([[0.0], -(f["D"] ** 2) * np.cos(f["beta"]) * r2]),
        "rho": np.concatenate([[1.0], f["rho"]]),
        "theta_tip": np.concatenate([[0.0], f["theta_tip"]]),
        "moment": np.concatenate([[0.0], f["moment"]]),
        "energy": np.concatenate([[0.0], f["energy"]]),
    }
    grid = np.linspace(0.0, ALPHA_MAX, n)
    values = np.empty((n, len(Table.COLUMNS)))
    slopes = np.empty_like(values)
    # Odd/even extension about alpha = 0 so the splines see the symmetry (fx, theta, moment odd).
    odd = {"fx": True, "fy": False, "rho": False, "theta_tip": True, "moment": True, "energy": False}
    for j, name in enumerate(Table.COLUMNS):
        y = cols[name]
        a_ext = np.concatenate([-alpha[:0:-1], alpha])
        y_ext = np.concatenate([(-1.0 if odd[name] else 1.0) * y[:0:-1], y])
        spline = CubicSpline(a_ext, y_ext)
        values[:, j] = spline(grid)
        slopes[:, j] = spline(grid, 1)
    return Table(alpha_max=ALPHA_MAX, d_alpha=grid[1] - grid[0], values=values, slopes=slopes)


def _u_of_alpha(alpha: float) -> float:
    """Invert the family: the u whose tip direction is alpha (0 <= alpha <= 1.7378)."""
    from scipy.optimize import brentq

    if alpha <= 0.0:
        return 0.0
    if alpha > 1.7377:
        raise ValueError(f"tip direction alpha = {alpha:.4f} rad is beyond the family's range [0, 1.7377]")
    return brentq(lambda u: float(family(u)["alpha"]) - alpha, 1e-12, 2.7334, xtol=1e-15, rtol=1e-15)


@dataclass(frozen=True)
class TipState:
    """Exact configurational state of the external rod for a given tip position (SI units)."""

    ell: float          # external length ell [m]
    theta_tip: float    # tip rotation theta_L [rad]
    beta: float         # force inclination beta [rad] (signed with the side of the tip)
    force_x: float      # N_x [N], force the mass applies to the rod tip
    force_y: float      # N_y [N]
    moment: float       # exit bending moment M = B theta'(0) [N m]
    energy: float       # bending energy of the external rod [J]
    u: float            # family parameter u = pi/2 - psi_0 [-]
    side: float         # +1 if x_L >= 0, -1 otherwise (mirror symmetry)


def tip_state(x_tip: float, y_tip: float, bending_stiffness: float) -> TipState:
    """Exact state (root solve on the closed forms) for the tip at (x_tip, y_tip) relative to the exit."""
    side = 1.0 if x_tip >= 0.0 else -1.0
    r = math.hypot(x_tip, y_tip)
    alpha = math.atan2(abs(x_tip), y_tip)
    B = bending_stiffness
    if alpha == 0.0:
        return TipState(r, 0.0, side * 0.5 * math.pi, 0.0, 0.0, 0.0, 0.0, 0.0, side)
    u = _u_of_alpha(alpha)
    f = family(u)
    ell = r / float(f["rho"])
    R = B * float(f["D"]) ** 2 / ell ** 2
    beta = float(f["beta"])
    return TipState(
        ell=ell, theta_tip=side * float(f["theta_tip"]), beta=side * beta,
        force_x=side * R * math.sin(beta), force_y=-R * math.cos(beta),
        moment=side * B * float(f["moment"]) / ell, energy=B * float(f["energy"]) / ell, u=u, side=side)


def state_from_ell_theta(ell: float, theta_tip: float) -> tuple[float, float]:
    """Tip position (x_L, y_L) [m] of the configurational state with external length ``ell`` and tip
    rotation ``theta_tip`` (|theta_tip| < 2.98 rad)."""
    from scipy.optimize import brentq

    th = abs(theta_tip)
    if not (ell > 0 and th < THETA_TIP_MAX):
        raise ValueError(f"(ell, theta_tip) = ({ell!r} m, {theta_tip!r} rad) is outside the configurational "
                         f"family (ell > 0, |theta_tip| < {THETA_TIP_MAX} rad)")
    if th == 0.0:
        return 0.0, ell
    u = brentq(lambda u: float(family(u)["theta_tip"]) - th, 1e-14, 2.7334, xtol=1e-15, rtol=1e-15)  # theta(2.7334) = 2.9834
    f = family(u)
    return math.copysign(float(f["xn"]) * ell, theta_tip), float(f["yn"]) * ell


def rod_shape(x_tip: float, y_tip: float, bending_stiffness: float = 1.0, s=None, n: int = 101):
    """Whole external rod for a tip at (x_tip, y_tip).

    Parameters
    ----------
    x_tip, y_tip : float
        Tip position relative to the sleeve exit [m].
    bending_stiffness : float
        B [N m^2]; the shape does not depend on it (only the forces do).
    s : array-like, optional
        Arc lengths from the exit at which to evaluate [m], within [0, ell]. Default: ``n`` points.

    Returns
    -------
    dict with ``s`` [m], ``theta`` [rad], ``x``, ``y`` [m] (relative to the exit), ``ell`` [m],
    and ``curvature`` theta' [1/m].
    """
    st = tip_state(x_tip, y_tip, bending_stiffness)
    ell = st.ell
    s = np.linspace(0.0, ell, n) if s is None else np.asarray(s, dtype=float)
    if st.u == 0.0:
        z = np.zeros_like(s)
        return {"s": s, "theta": z, "x": z.copy(), "y": s.copy(), "ell": ell, "curvature": z.copy()}
    m = ELLIPTIC_PARAMETER
    psi0 = 0.5 * np.pi - st.u
    beta = abs(st.beta)
    D = _KM - float(ellipkinc(psi0, m))
    lam = D / ell                               # sqrt(R/B) [1/m]
    F0 = float(ellipkinc(psi0, m))
    _, _, dn, psi = ellipj(F0 + lam * s, m)     # amplitude psi(s)
    phi = 2.0 * np.arcsin(_K * np.sin(psi))
    theta = phi - beta
    Ic = (2.0 * (ellipeinc(psi, m) - ellipeinc(psi0, m)) - (ellipkinc(psi, m) - F0)) / lam
    Is = 2.0 * _K * (np.cos(psi0) - np.cos(psi)) / lam
    x = np.cos(beta) * Is - np.sin(beta) * Ic
    y = np.cos(beta) * Ic + np.sin(beta) * Is
    curvature = lam * np.sqrt(2.0 * np.clip(np.cos(phi), 0.0, None))
    sg = st.side
    return {"s": s, "theta": sg * theta, "x": sg * x, "y": y, "ell": ell, "curvature": sg * curvature}


def rod_velocity(x_tip: float, y_tip: float, vx_tip: float, vy_tip: float, sigma, *, h: float = 1e-6):
    """Velocity of material points of the external rod (massless-rod kinematics).

    Material points are labelled by their arc distance ``sigma`` [m] from the tip (fixed in time).
    The shape follows the tip quasi-statically, so the velocity is the derivative of the
    configurational shape along the tip velocity (central difference with tip displacement ``h`` [m]).

    Returns
    -------
    vx, vy : ndarray [m/s], relative to the sleeve; and ``ell_dot`` [m/s], the sliding speed.
    """
    sigma = np.asarray(sigma, dtype=float)
    speed = math.hypot(vx_tip, vy_tip)
    if speed == 0.0:
        z = np.zeros_like(sigma)
        return z, z.copy(), 0.0
    dt = h / speed
    out = []
    for sgn in (1.0, -1.0):
        xt, yt = x_tip + sgn * vx_tip * dt, y_tip + sgn * vy_tip * dt
        ell = tip_state(xt, yt, 1.0).ell
        s_exit = ell - sigma                  # < 0: the point is inside the (straight) sleeve
        sh = rod_shape(xt, yt, 1.0, s=np.clip(s_exit, 0.0, ell))
        inside = s_exit < 0.0
        out.append((np.where(inside, 0.0, sh["x"]), np.where(inside, s_exit, sh["y"]), ell))
    vx = (out[0][0] - out[1][0]) / (2 * dt)
    vy = (out[0][1] - out[1][1]) / (2 * dt)
    return vx, vy, (out[0][2] - out[1][2]) / (2 * dt)


# ---------------------------------------------------------------------------------------------------
# Verification baselines: the paper's general algebraic system, and shooting on the elastica ODE.
# ---------------------------------------------------------------------------------------------------

def _general_elastica(ell: float, theta_tip: float, beta: float, B: float):
    """Tip position, force and moment of the elastica with a tip force at angle beta, any modulus.

    phi = theta + beta runs monotonically from beta to phi_L = theta_tip + beta with phi'(ell) = 0;
    k = sin(phi_L / 2), sin(psi_0) = sin(beta/2)/k. Returns (x_L, y_L, N_x, N_y, M).
    """
    phiL = theta_tip + beta
    k = math.sin(0.5 * phiL)
    m = k * k
    sarg = math.sin(0.5 * beta) / k
    sarg = max(-1.0, min(1.0, sarg))
    psi0 = math.asin(sarg)
    D = float(ellipk(m) - ellipkinc(psi0, m))
    dE = float(ellipe(m) - ellipeinc(psi0, m))
    R = B * D * D / (ell * ell)
    lam = D / ell
    Ic = (2.0 * dE - D) / lam
    Is = 2.0 * k * math.cos(psi0) / lam
    x = math.cos(beta) * Is - math.sin(beta) * Ic
    y = math.cos(beta) * Ic + math.sin(beta) * Is
    Nx, Ny = R * math.sin(beta), -R * math.cos(beta)
    M = math.sqrt(max(0.0, 2.0 * B * R * (math.cos(beta) - math.cos(phiL))))
    return x, y, Nx, Ny, M


def solve_tip_direct(x_tip: float, y_tip: float, bending_stiffness: float, guess=None):
    """Solve the paper's DAE algebraic part directly for (ell, theta_L, beta), for any elliptic modulus.

    Three equations: x_L(ell, theta_L, beta) = x_tip, y_L(...) = y_tip, and the configurational balance
    N_y = -M^2/(2B). Nothing here assumes k^2 = 1/2; it is the verification baseline of the reduction.

    Returns
    -------
    TipState, and the converged (ell, theta_L, beta) for warm starts.
    """
    from scipy.optimize import fsolve

    B = bending_stiffness
    side = 1.0 if x_tip >= 0.0 else -1.0
    xa = abs(x_tip)
    r = math.hypot(xa, y_tip)
    if guess is None:
        th0 = min(2.5, 1.5 * math.atan2(xa, y_tip)) + 1e-9
        guess = (r, th0, 0.5 * math.pi - th0)

    def eqs(z):
        ell, th, be = z
        x, y, Nx, Ny, M = _general_elastica(ell, th, be, B)
        R = math.hypot(Nx, Ny)
        return [(x - xa) / r, (y - y_tip) / r, (Ny + M * M / (2 * B)) / R]

    z, info, ier, msg = fsolve(eqs, guess, full_output=True, xtol=1e-13)
    if ier != 1 and np.max(np.abs(info["fvec"])) > 1e-11:
        raise RuntimeError(f"direct elastica solve failed at tip ({x_tip}, {y_tip}): {msg}")
    ell, th, be = z
    x, y, Nx, Ny, M = _general_elastica(ell, th, be, B)
    st = TipState(ell=ell, theta_tip=side * th, beta=side * be, force_x=side * Nx, force_y=Ny,
                  moment=side * M, energy=float("nan"), u=float("nan"), side=side)
    return st, tuple(z)


def shoot(ell: float, force_x: float, force_y: float, bending_stiffness: float, moment_guess: float,
          rtol: float = 1e-13):
    """Solve B theta'' + N_x cos theta - N_y sin theta = 0, theta(0) = 0, theta'(ell) = 0 by shooting.

    Independent of every closed form: integrates the ODE (DOP853) and finds the exit curvature by a
    bracketed root search near ``moment_guess``/B. Returns dict with theta_tip, x_tip, y_tip, moment.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    B = bending_stiffness

    def rhs(s, z):
        th, dth, x, y = z
        return [dth, (-force_x * math.cos(th) + force_y * math.sin(th)) / B, math.sin(th), math.cos(th)]

    def end(k0):
        sol = solve_ivp(rhs, (0.0, ell), [0.0, k0, 0.0, 0.0], method="DOP853", rtol=rtol, atol=1e-15)
        return sol.y[:, -1]

    k0 = moment_guess / B
    for width in (0.05, 0.2, 0.5):
        lo, hi = (1.0 - width) * k0, (1.0 + width) * k0
        if end(lo)[1] * end(hi)[1] < 0.0:
            break
    k_star = brentq(lambda k: end(k)[1], lo, hi, xtol=1e-15, rtol=1e-15)
    th, _, x, y = end(k_star)
    return {"theta_tip": th, "x_tip": x, "y_tip": y, "moment": B * k_star}
