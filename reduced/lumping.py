r"""The rod's own inertia under the reduced model's kinematics: lumping='elastica'.

The reduced model (paper, section 3) treats the external rod as the massless configurational elastica
through the tip (:mod:`reduced.elastica`). Giving that same kinematics to the rod's distributed mass
gamma yields its kinetic energy exactly, with no further assumption:

* material points are labelled by their arc distance sigma from the tip (fixed in time, inextensible);
* outside the sleeve (sigma < ell) a point sits at xi = 1 - sigma/ell of the shape
  r(s) = ell f(s/ell; alpha), where f is the dimensionless family shape and alpha = atan2(x_L, y_L)
  the tip direction that labels it; f(1; alpha) = (x_L, y_L) / ell and d f/d xi = (sin theta, cos theta);
* inside (sigma > ell) it slides with the rod, velocity (0, ell') relative to the sleeve.

Differentiating at fixed sigma (d xi/dt = (1 - xi) ell'/ell),

    r' = ell' a(xi) + ell alpha' b(xi),     a = f + (1 - xi) f_xi,     b = d f / d alpha,

so with w = (ell', ell alpha') and the sleeve velocity u_g' along x,

    T_rod = gamma/2 [ ell int_0^1 |r' + u_g' e_x|^2 d xi + (L - ell)(ell'^2 + u_g'^2) ]
          = 1/2 w^T (gamma [ell K + (L - ell) e_1 e_1^T]) w + u_g' gamma ell (P . w) + gamma L u_g'^2 / 2,

K = int [a b]^T [a b] d xi (2x2), P = (int a_x, int b_x). The tip velocity is q' = (x_L', y_L') = J w with
J = [a(1) | b(1)], so in the tip coordinates the reduced model integrates,

    T = 1/2 q'^T M(q) q' + u_g' p(q) . q' + (m_L + gamma L) u_g'^2 / 2,
    M = m_L I + gamma [ell G(alpha) + (L - ell) g g^T],     p = m_L e_x + gamma ell h(alpha),
    G = J^-T K J^-1,   g = J^-T e_1 = grad ell,   h = J^-T P   (dimensionless, functions of alpha only).

The u_g'^2 coefficient is constant, so unlike the 'rayleigh' rule's m_lat(ell) (X')^2/2 it exerts no
force. The rod's weight under the same kinematics is V_rod = w gamma g [ell^2 Y(alpha) - (L - ell)^2 / 2]
(w = ``rod_weight``, 1 for the physical rod),
Y = int f_y d xi. In the small-deflection limit (alpha -> 0, the cubic cantilever shape
phi = (3 xi^2 - xi^3)/2): G -> diag(33/140, 1) (Rayleigh's lateral mass and the whole rod axially),
g -> (0, 1), h -> (3/8, 0) (the sleeve drives the bent part with int phi = 3/8, not 33/140) and Y -> 1/2
(weight gamma L g). Lagrange's equations of T - V with the configurational elastic force are integrated
by :func:`integrate` (the same RK4 step rule and events as :mod:`reduced.dynamics`).

What it keeps from the reduced model: the rod's shape is quasi-static (the massless elastica; the rod's
own inertial and weight loads do not bend it), the exit is sharp and the sleeve frictionless. The damper
is the 'rayleigh' rule's, c = 2 zeta sqrt(3 (m_L + 33/140 gamma ell) B / ell^3) (or, with
``damper_mass='paper'``, the paper's m_L + gamma L in place of the bracket), so 'elastica' and 'rayleigh'
differ only in inertia and the rod's weight.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.interpolate import CubicSpline
from scipy.special import ellipj, ellipeinc, ellipkinc

from . import elastica
from .dynamics import (_EJECTED, _FASTMATH, _FOLDED, _INJECTED, _NONFINITE, _RUNNING, _cell, _force, _hermite,
                       _hermite_slope)
from .parameters import RAYLEIGH_FACTOR, SystemParameters

__all__ = [
    "InertiaColumns", "InertiaTable", "inertia_columns", "inertia_table", "RodInertia", "rod_inertia",
    "rod_inertia_by_differences", "OrbitMass", "orbit_mass", "integrate", "kinetic_energy", "energy",
    "SMALL_DEFLECTION", "QUADRATURE_NODES",
]

#: Gauss-Legendre nodes in xi for the integrals over the external rod. The shape is analytic in xi (the
#: curvature vanishes linearly at the tip): 24 or 96 nodes move the columns by < 1e-11.
QUADRATURE_NODES = 48

#: Small-deflection limits of the columns (cubic cantilever shape phi = (3 xi^2 - xi^3)/2).
SMALL_DEFLECTION = {"G_xx": 33.0 / 140.0, "G_xy": 0.0, "G_yy": 1.0, "g_x": 0.0, "g_y": 1.0,
                    "h_x": 3.0 / 8.0, "h_y": 0.0, "height": 0.5}

_M = elastica.ELLIPTIC_PARAMETER
_K = math.sqrt(_M)
#: Step in the family parameter u of the five-point differences d f/d u. Columns are accurate to 2e-12 for
#: u <= 2 (theta_L < 2.3 rad), 1e-10 at u = 2.5 and 1e-8 at the table's end (u = 2.7, where d alpha/du -> 0
#: at the family's turning point). The step is smooth enough for the table's slopes: central differences
#: at 1e-5 left 1e-10 of noise, which the slopes turned into a 5e-8 energy drift.
_DU = 2e-3
_RAYLEIGH = RAYLEIGH_FACTOR

#: Smallest u the table evaluates the closed forms at (alpha = 2.7e-4 rad); below it the shape's
#: differences cancel (relative error 4e-6 at u = 1e-4) and the table takes the exact limit at alpha = 0.
_U_MIN = 0.02


def _shape(u, xi):
    """Dimensionless shape f = r/ell and tip rotation along xi = s/ell for family parameters u.

    u : (n,) array, 0 < u < 2.75; xi : (q,) array in [0, 1]. Returns fx, fy, theta with shape (n, q).
    Same closed forms as :func:`reduced.elastica.rod_shape` (x >= 0 side), divided by ell.
    """
    u = np.asarray(u, float)[:, None]
    xi = np.asarray(xi, float)[None, :]
    psi0 = 0.5 * np.pi - u
    beta = 2.0 * np.arcsin(_K * np.sin(psi0))
    F0 = ellipkinc(psi0, _M)
    D = elastica._KM - F0
    _, _, _, psi = ellipj(F0 + D * xi, _M)
    phi = 2.0 * np.arcsin(_K * np.sin(psi))
    Ic = (2.0 * (ellipeinc(psi, _M) - ellipeinc(psi0, _M)) - (ellipkinc(psi, _M) - F0)) / D
    Is = 2.0 * _K * (np.cos(psi0) - np.cos(psi)) / D
    return np.cos(beta) * Is - np.sin(beta) * Ic, np.cos(beta) * Ic + np.sin(beta) * Is, phi - beta


@dataclass(frozen=True)
class InertiaColumns:
    """Dimensionless inertia of the family, per family parameter u (arrays, x_L >= 0 side).

    M_rod = gamma [ell G + (L - ell) g g^T] [kg] in the tip coordinates (x_L, y_L); p_rod = gamma ell h
    [kg] couples the sleeve velocity u_g' to the tip velocity; V_rod = gamma g_grav [ell^2 height -
    (L - ell)^2 / 2] [J] is the rod's weight potential (module docstring).
    """

    u: np.ndarray
    alpha: np.ndarray       # tip direction [rad]
    theta_tip: np.ndarray   # theta_L [rad]
    G_xx: np.ndarray
    G_xy: np.ndarray
    G_yy: np.ndarray
    g_x: np.ndarray         # d ell / d x_L [-]
    g_y: np.ndarray         # d ell / d y_L [-]
    h_x: np.ndarray
    h_y: np.ndarray
    height: np.ndarray      # Y = int f_y d xi [-]


def inertia_columns(u, nodes: int = QUADRATURE_NODES) -> InertiaColumns:
    """The dimensionless integrals G, g, h, Y at family parameters ``u`` (array, 0 < u < 2.75).

    b = d f/d alpha = (d f/d u) / (d alpha/d u) by five-point differences in u (step 2e-3).
    """
    u = np.atleast_1d(np.asarray(u, float))
    x_n, w_n = np.polynomial.legendre.leggauss(nodes)
    xi = 0.5 * (x_n + 1.0)
    wq = 0.5 * w_n
    xi_all = np.concatenate([xi, [1.0]])           # last column: the tip
    fx, fy, th = _shape(u, xi_all)
    stencil = {}
    for k in (-2, -1, 1, 2):
        sx, sy, _ = _shape(u + k * _DU, xi_all)
        stencil[k] = (sx, sy, np.arctan2(sx[:, -1], sy[:, -1]))

    def d_du(j):
        return (stencil[-2][j] - 8.0 * stencil[-1][j] + 8.0 * stencil[1][j] - stencil[2][j]) / (12.0 * _DU)

    da_du = d_du(2)
    bx = d_du(0) / da_du[:, None]
    by = d_du(1) / da_du[:, None]
    one_minus = 1.0 - xi_all[None, :]
    ax = fx + one_minus * np.sin(th)
    ay = fy + one_minus * np.cos(th)
    q = slice(0, nodes)
    K11 = (wq * (ax[:, q] ** 2 + ay[:, q] ** 2)).sum(1)
    K12 = (wq * (ax[:, q] * bx[:, q] + ay[:, q] * by[:, q])).sum(1)
    K22 = (wq * (bx[:, q] ** 2 + by[:, q] ** 2)).sum(1)
    P1 = (wq * ax[:, q]).sum(1)
    P2 = (wq * bx[:, q]).sum(1)
    Y = (wq * fy[:, q]).sum(1)
    # J = [a(1) | b(1)] maps w = (ell', ell alpha') to the tip velocity; Jinv rows give grad ell etc.
    J11, J21 = ax[:, -1], ay[:, -1]
    J12, J22 = bx[:, -1], by[:, -1]
    det = J11 * J22 - J12 * J21
    # Jinv = [[J22, -J12], [-J21, J11]] / det; g = Jinv^T e1, h = Jinv^T P, G = Jinv^T K Jinv
    i11, i12, i21, i22 = J22 / det, -J12 / det, -J21 / det, J11 / det
    G_xx = i11 * (K11 * i11 + K12 * i21) + i21 * (K12 * i11 + K22 * i21)
    G_xy = i11 * (K11 * i12 + K12 * i22) + i21 * (K12 * i12 + K22 * i22)
    G_yy = i12 * (K11 * i12 + K12 * i22) + i22 * (K12 * i12 + K22 * i22)
    return InertiaColumns(
        u=u, alpha=np.arctan2(fx[:, -1], fy[:, -1]), theta_tip=th[:, -1], G_xx=G_xx, G_xy=G_xy, G_yy=G_yy,
        g_x=i11, g_y=i12, h_x=i11 * P1 + i21 * P2, h_y=i12 * P1 + i22 * P2, height=Y)


@dataclass(frozen=True)
class InertiaTable:
    """Uniform table in alpha in [0, ALPHA_MAX] (cubic-Hermite data, as :class:`reduced.elastica.Table`).

    ``values[i]`` and ``slopes[i]`` (d/d alpha) hold the columns :attr:`COLUMNS` (x_L >= 0 side).
    """

    alpha_max: float
    d_alpha: float
    values: np.ndarray
    slopes: np.ndarray

    COLUMNS = ("G_xx", "G_xy", "G_yy", "g_x", "g_y", "h_x", "h_y", "height")
    #: parity under the mirror x -> -x (alpha -> -alpha): True for odd columns
    ODD = (False, True, False, True, False, False, True, False)


@functools.lru_cache(maxsize=None)
def inertia_table(n: int = 4097) -> InertiaTable:
    """Build (once) the alpha table of the inertia columns on the grid of :func:`reduced.elastica.table`."""
    u = np.sqrt(np.linspace(_U_MIN ** 2, 2.75 ** 2, 3001))
    cols = inertia_columns(u)
    stop = int(np.argmax(cols.alpha >= elastica.ALPHA_MAX + 0.01)) + 1
    alpha = np.concatenate([[0.0], cols.alpha[:stop]])
    grid = np.linspace(0.0, elastica.ALPHA_MAX, n)
    values = np.empty((n, len(InertiaTable.COLUMNS)))
    slopes = np.empty_like(values)
    a_ext = np.concatenate([-alpha[:0:-1], alpha])
    for j, name in enumerate(InertiaTable.COLUMNS):
        y = np.concatenate([[SMALL_DEFLECTION[name]], getattr(cols, name)[:stop]])
        sign = -1.0 if InertiaTable.ODD[j] else 1.0
        spline = CubicSpline(a_ext, np.concatenate([sign * y[:0:-1], y]))
        values[:, j] = spline(grid)
        slopes[:, j] = spline(grid, 1)
    return InertiaTable(alpha_max=elastica.ALPHA_MAX, d_alpha=grid[1] - grid[0], values=values, slopes=slopes)


# ---------------------------------------------------------------------------------------------------
# the mass matrix at one tip position
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RodInertia:
    """Inertia of the whole rod (external elastica + the part in the sleeve) at one tip position.

    Attributes
    ----------
    ell : float
        External length [m].
    theta_tip : float
        theta_L [rad].
    mass_matrix : ndarray (2, 2)
        M_rod [kg]: T_rod = q'^T M_rod q' / 2 + u_g' p_rod . q' + gamma L u_g'^2 / 2, q = (x_L, y_L).
    drive_coupling : ndarray (2,)
        p_rod [kg].
    lateral_delta_mass : float
        M_rod[0, 0] [kg], the rod's share of the lateral inertia (Rayleigh: 33/140 gamma ell).
    rayleigh_delta_mass : float
        (33/140) gamma ell [kg] at this ell, for comparison.
    """

    ell: float
    theta_tip: float
    mass_matrix: np.ndarray
    drive_coupling: np.ndarray
    lateral_delta_mass: float
    rayleigh_delta_mass: float


def rod_inertia(params: SystemParameters, x_tip: float, y_tip: float) -> RodInertia:
    """M_rod and p_rod [kg] at the tip (x_tip, y_tip) [m] from the closed forms (no table)."""
    st = elastica.tip_state(x_tip, y_tip, params.bending_stiffness)
    gam, L, ell = params.rod_density, params.rod_length, st.ell
    if st.u == 0.0:
        c = {k: np.array([v]) for k, v in SMALL_DEFLECTION.items()}
    else:
        cols = inertia_columns(np.array([st.u]))
        c = {k: getattr(cols, k) for k in SMALL_DEFLECTION}
    sg = st.side
    G = np.array([[c["G_xx"][0], sg * c["G_xy"][0]], [sg * c["G_xy"][0], c["G_yy"][0]]])
    g = np.array([sg * c["g_x"][0], c["g_y"][0]])
    h = np.array([c["h_x"][0], sg * c["h_y"][0]])
    M = gam * (ell * G + (L - ell) * np.outer(g, g))
    return RodInertia(ell=ell, theta_tip=st.theta_tip, mass_matrix=M, drive_coupling=gam * ell * h,
                      lateral_delta_mass=float(M[0, 0]), rayleigh_delta_mass=RAYLEIGH_FACTOR * gam * ell)


def rod_inertia_by_differences(params: SystemParameters, x_tip: float, y_tip: float, nodes: int = 64,
                               h: float = 1e-7) -> tuple:
    """Independent check of :func:`rod_inertia`: (M_rod, p_rod) [kg] from the material-point velocities of
    :func:`reduced.elastica.rod_velocity` (central differences of ``rod_shape`` along unit tip velocities,
    tip step ``h`` [m]), integrated over the external rod by Gauss-Legendre in sigma and exactly inside."""
    ell = elastica.tip_state(x_tip, y_tip, params.bending_stiffness).ell
    x_n, w_n = np.polynomial.legendre.leggauss(nodes)
    sigma = 0.5 * ell * (x_n + 1.0)
    w = 0.5 * ell * w_n
    vel = []
    for vx, vy in ((1.0, 0.0), (0.0, 1.0)):
        ux, uy, ell_dot = elastica.rod_velocity(x_tip, y_tip, vx, vy, sigma, h=h)
        vel.append((ux, uy, ell_dot))
    gam, L = params.rod_density, params.rod_length
    M = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            ext = np.sum(w * (vel[i][0] * vel[j][0] + vel[i][1] * vel[j][1]))
            M[i, j] = gam * (ext + (L - ell) * vel[i][2] * vel[j][2])
    p = np.array([gam * np.sum(w * vel[i][0]) for i in range(2)])
    return M, p


# ---------------------------------------------------------------------------------------------------
# effective lateral mass along an orbit
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class OrbitMass:
    """Effective rod masses along a sampled orbit [kg] (whole periods, uniform samples).

    The tip velocity splits into sliding and swinging, v = ell' f1 + c s. Here f1 = r_L/ell is the
    direction at fixed alpha, and s is the unit tangent of the fixed-ell arc (perpendicular to grad ell).
    Masses "along the swing" weight s^T M s by c^2, and masses "lateral" weight by x'^2.

    Attributes
    ----------
    swing_delta_mass : float
        < s^T M_rod s c^2 > / < c^2 >: the rod's inertia along the tip's fixed-ell arc. On a sustained orbit
        this arc carries nearly all of the tip's kinetic energy (see ``swing_energy_share``).
    swing_delta_mass_split : float
        The same for the 'rayleigh' split, M_rod = diag(33/140 gamma ell, gamma L). It loads the swing's
        vertical component with the whole rod, although the rod does not slide when ell is constant.
    swing_rayleigh : float
        < 33/140 gamma ell c^2 > / < c^2 >.
    swing_energy_share : float
        < c^2 > / < |v|^2 > [-].
    sliding_speed_rms : float
        sqrt < ell'^2 > [m/s].
    lateral_delta_mass : float
        < q'^T M_rod q' - gamma L y'^2 > / < x'^2 >: the lateral Delta m that, with an axial mass gamma L,
        has the rod's mean kinetic energy on this orbit. It is the sum of the next three terms.
    lateral_diagonal_mass : float
        < M_rod,xx x'^2 > / < x'^2 >.
    cross_term : float
        < 2 M_rod,xy x' y' > / < x'^2 >.
    axial_term : float
        < (M_rod,yy - gamma L) y'^2 > / < x'^2 >.
    drive_delta_mass : float
        < p_rod,x u_g'' x' > / < u_g'' x' >: the rod's share of the mass the sleeve's acceleration drives,
        weighted by the power it feeds. The scalar rules use their lateral mass here; the shape gives
        3/8 gamma ell at small deflection.
    rayleigh_delta_mass : float
        < 33/140 gamma ell x'^2 > / < x'^2 >.
    theta_tip_max : float
        max |theta_L| on the orbit [rad].
    ell_mean : float
        Mean external length [m].
    """

    swing_delta_mass: float
    swing_delta_mass_split: float
    swing_rayleigh: float
    swing_energy_share: float
    sliding_speed_rms: float
    lateral_delta_mass: float
    lateral_diagonal_mass: float
    cross_term: float
    axial_term: float
    drive_delta_mass: float
    rayleigh_delta_mass: float
    theta_tip_max: float
    ell_mean: float


def _columns_at(x, y):
    """Table columns at tip positions (arrays), signed for the side of x; returns dict and ell."""
    tab = inertia_table()
    from .dynamics import family_ell

    x, y = np.asarray(x, float), np.asarray(y, float)
    q = np.clip(np.arctan2(np.abs(x), y) / tab.d_alpha, 0, tab.values.shape[0] - 1 - 1e-9)
    i = q.astype(int)
    t = q - i
    t2, t3 = t * t, t * t * t
    hv = (2 * t3 - 3 * t2 + 1, (t3 - 2 * t2 + t) * tab.d_alpha, -2 * t3 + 3 * t2, (t3 - t2) * tab.d_alpha)
    v = (hv[0][:, None] * tab.values[i] + hv[1][:, None] * tab.slopes[i]
         + hv[2][:, None] * tab.values[i + 1] + hv[3][:, None] * tab.slopes[i + 1])
    sg = np.where(x < 0.0, -1.0, 1.0)
    out = {}
    for j, name in enumerate(InertiaTable.COLUMNS):
        out[name] = v[:, j] * (sg if InertiaTable.ODD[j] else 1.0)
    return out, family_ell(x, y)


def kinetic_energy(params: SystemParameters, x, y, vx, vy, u_dot):
    """Kinetic energy [J] of tip mass and rod under the elastica kinematics (arrays; u_dot = u_g' [m/s])."""
    c, ell = _columns_at(x, y)
    gam, L, mL = params.rod_density, params.rod_length, params.tip_mass
    Mxx = mL + gam * (ell * c["G_xx"] + (L - ell) * c["g_x"] ** 2)
    Mxy = gam * (ell * c["G_xy"] + (L - ell) * c["g_x"] * c["g_y"])
    Myy = mL + gam * (ell * c["G_yy"] + (L - ell) * c["g_y"] ** 2)
    px = mL + gam * ell * c["h_x"]
    py = gam * ell * c["h_y"]
    return (0.5 * (Mxx * vx * vx + 2 * Mxy * vx * vy + Myy * vy * vy) + u_dot * (px * vx + py * vy)
            + 0.5 * (mL + params.rod_mass) * u_dot ** 2)


def energy(params: SystemParameters, t, z, ell, phase: float, bending):
    """Total mechanical energy [J] (absolute frame): kinetic + weight of tip and rod + bending."""
    c, _ = _columns_at(z[:, 0], z[:, 1])
    u_dot = -params.u_amp * params.omega * np.sin(params.omega * t + phase)
    kin = kinetic_energy(params, z[:, 0], z[:, 1], z[:, 2], z[:, 3], u_dot)
    L = params.rod_length
    v_rod = params.rod_weight * params.rod_density * params.gravity * (ell * ell * c["height"] - 0.5 * (L - ell) ** 2)
    return kin + params.tip_mass * params.gravity * z[:, 1] + v_rod + bending


def orbit_mass(params: SystemParameters, t, x, y, vx, vy, phase: float = 0.0) -> OrbitMass:
    """Effective rod masses along an orbit given by samples (t [s], tip x, y [m], vx, vy [m/s]).

    The weighting is Rayleigh's. The frequency of an oscillation is set by the ratio of its mean potential
    to its mean kinetic energy, and that ratio is stationary in the shape of the motion. A mass with the
    same mean kinetic energy on the (nearly right) orbit therefore gives the same frequency to first
    order. Pass samples over whole periods, uniform in t. ``phase`` is the drive phase at t = 0
    (u_g = u_amp cos(omega t + phase)).
    """
    c, ell = _columns_at(x, y)
    gam, L = params.rod_density, params.rod_length
    x, y = np.asarray(x, float), np.asarray(y, float)
    vx, vy = np.asarray(vx, float), np.asarray(vy, float)
    Mxx = gam * (ell * c["G_xx"] + (L - ell) * c["g_x"] ** 2)
    Mxy = gam * (ell * c["G_xy"] + (L - ell) * c["g_x"] * c["g_y"])
    Myy = gam * (ell * c["G_yy"] + (L - ell) * c["g_y"] ** 2)
    quad = Mxx * vx * vx + 2 * Mxy * vx * vy + Myy * vy * vy
    vx2 = np.mean(vx * vx)
    u_dd = -params.u_amp * params.omega ** 2 * np.cos(params.omega * np.asarray(t) + phase)
    px = gam * ell * c["h_x"]
    # swing: the unit tangent of the fixed-ell arc, s = (g_y, -g_x)/|g|; grad ell . (r_L/ell) = 1
    gn = np.hypot(c["g_x"], c["g_y"])
    sx, sy = c["g_y"] / gn, -c["g_x"] / gn
    ell_dot = c["g_x"] * vx + c["g_y"] * vy
    swing = (vx - ell_dot * x / ell) * sx + (vy - ell_dot * y / ell) * sy
    w = swing * swing
    s_el = Mxx * sx * sx + 2 * Mxy * sx * sy + Myy * sy * sy
    s_split = RAYLEIGH_FACTOR * gam * ell * sx * sx + params.rod_mass * sy * sy
    th = elastica.table()
    return OrbitMass(
        swing_delta_mass=float(np.mean(s_el * w) / np.mean(w)),
        swing_delta_mass_split=float(np.mean(s_split * w) / np.mean(w)),
        swing_rayleigh=float(np.mean(RAYLEIGH_FACTOR * gam * ell * w) / np.mean(w)),
        swing_energy_share=float(np.mean(w) / np.mean(vx * vx + vy * vy)),
        sliding_speed_rms=float(np.sqrt(np.mean(ell_dot ** 2))),
        lateral_delta_mass=float(np.mean(quad - params.rod_mass * vy * vy) / vx2),
        lateral_diagonal_mass=float(np.mean(Mxx * vx * vx) / vx2),
        cross_term=float(np.mean(2 * Mxy * vx * vy) / vx2),
        axial_term=float(np.mean((Myy - params.rod_mass) * vy * vy) / vx2),
        drive_delta_mass=float(np.mean(px * u_dd * vx) / np.mean(u_dd * vx)),
        rayleigh_delta_mass=float(np.mean(RAYLEIGH_FACTOR * gam * ell * vx * vx) / vx2),
        theta_tip_max=float(np.max(np.abs(np.interp(np.arctan2(np.abs(x), y),
                                                     np.linspace(0, th.alpha_max, th.values.shape[0]),
                                                     th.values[:, 3])))),
        ell_mean=float(np.mean(ell)))


# ---------------------------------------------------------------------------------------------------
# compiled kernel: Lagrange's equations of the elastica inertia
# ---------------------------------------------------------------------------------------------------

@njit(cache=True, fastmath=_FASTMATH)
def _rhs(t, z, mL, gam, L, B, grav, grav_rod, c_m0, c_m1, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max, iv, isl):
    """Accelerations of the tip under M(q) q'' = F (module docstring), evaluated on the x >= 0 side.

    Lagrange: M q'' + M' q' - 1/2 grad(q'^T M q') + u_g'' p + u_g' W q' = -grad V - c v + elastic,
    with M' = sum_k d_k M q'_k and W_ij = d_j p_i - d_i p_j (a gyroscopic term of the moving sleeve).
    """
    nx, ny, ell, st = _force(z[0], z[1], B, values, slopes, d_alpha, alpha_max)
    if st != _RUNNING:
        return z[2], z[3], 0.0, 0.0, ell, st
    sg = 1.0 if z[0] >= 0.0 else -1.0
    x = abs(z[0])
    y = z[1]
    vx = sg * z[2]
    vy = z[3]
    nxa = sg * nx
    wt = omega * t + phase
    ud = -sg * u_amp * omega * math.sin(wt)
    udd = -sg * u_amp * omega * omega * math.cos(wt)
    r2 = x * x + y * y
    i, tt = _cell(math.atan2(x, y), d_alpha, iv.shape[0])
    Gxx = _hermite(iv, isl, d_alpha, i, tt, 0)
    Gxy = _hermite(iv, isl, d_alpha, i, tt, 1)
    Gyy = _hermite(iv, isl, d_alpha, i, tt, 2)
    gx = _hermite(iv, isl, d_alpha, i, tt, 3)
    gy = _hermite(iv, isl, d_alpha, i, tt, 4)
    hx = _hermite(iv, isl, d_alpha, i, tt, 5)
    hy = _hermite(iv, isl, d_alpha, i, tt, 6)
    Yh = _hermite(iv, isl, d_alpha, i, tt, 7)
    dGxx = _hermite_slope(iv, isl, d_alpha, i, tt, 0)
    dGxy = _hermite_slope(iv, isl, d_alpha, i, tt, 1)
    dGyy = _hermite_slope(iv, isl, d_alpha, i, tt, 2)
    dgx = _hermite_slope(iv, isl, d_alpha, i, tt, 3)
    dgy = _hermite_slope(iv, isl, d_alpha, i, tt, 4)
    dhx = _hermite_slope(iv, isl, d_alpha, i, tt, 5)
    dhy = _hermite_slope(iv, isl, d_alpha, i, tt, 6)
    dYh = _hermite_slope(iv, isl, d_alpha, i, tt, 7)
    ax = y / r2            # d alpha / dx
    ay = -x / r2           # d alpha / dy
    Lm = L - ell
    Mxx = mL + gam * (ell * Gxx + Lm * gx * gx)
    Mxy = gam * (ell * Gxy + Lm * gx * gy)
    Myy = mL + gam * (ell * Gyy + Lm * gy * gy)
    # d M / d ell at fixed alpha, d M / d alpha at fixed ell
    lxx = gam * (Gxx - gx * gx)
    lxy = gam * (Gxy - gx * gy)
    lyy = gam * (Gyy - gy * gy)
    axx = gam * (ell * dGxx + 2.0 * Lm * gx * dgx)
    axy = gam * (ell * dGxy + Lm * (dgx * gy + gx * dgy))
    ayy = gam * (ell * dGyy + 2.0 * Lm * gy * dgy)
    ell_dot = gx * vx + gy * vy
    alpha_dot = ax * vx + ay * vy
    qxx = vx * vx
    qxy = 2.0 * vx * vy
    qyy = vy * vy
    # 1/2 d_k (q'^T M q') for k = x, y
    half_x = 0.5 * ((lxx * qxx + lxy * qxy + lyy * qyy) * gx + (axx * qxx + axy * qxy + ayy * qyy) * ax)
    half_y = 0.5 * ((lxx * qxx + lxy * qxy + lyy * qyy) * gy + (axx * qxx + axy * qxy + ayy * qyy) * ay)
    Cx = (lxx * ell_dot + axx * alpha_dot) * vx + (lxy * ell_dot + axy * alpha_dot) * vy - half_x
    Cy = (lxy * ell_dot + axy * alpha_dot) * vx + (lyy * ell_dot + ayy * alpha_dot) * vy - half_y
    px = mL + gam * ell * hx
    py = gam * ell * hy
    Wxy = gam * (hx * gy + ell * dhx * ay - hy * gx - ell * dhy * ax)     # d_y p_x - d_x p_y
    hgt = 2.0 * ell * Yh + Lm
    dVx = gam * grav_rod * (hgt * gx + ell * ell * dYh * ax)
    dVy = gam * grav_rod * (hgt * gy + ell * ell * dYh * ay)
    c = 2.0 * zeta * math.sqrt(3.0 * (c_m0 + c_m1 * ell) * B / (ell * ell * ell)) if ell > 0.0 else 0.0
    Fx = -nxa - c * (vx + ud) - udd * px - Cx - ud * Wxy * vy - dVx
    Fy = -ny - mL * grav - c * vy - udd * py - Cy + ud * Wxy * vx - dVy
    det = Mxx * Myy - Mxy * Mxy
    acc_x = (Myy * Fx - Mxy * Fy) / det
    acc_y = (Mxx * Fy - Mxy * Fx) / det
    return z[2], z[3], sg * acc_x, acc_y, ell, st


@njit(cache=True, fastmath=_FASTMATH)
def _integrate(z0, t0, dt, n_steps, sample_every, mL, gam, B, g, g_rod, c_m0, c_m1, zeta, L, u_amp, omega, phase, ell_inject,
               max_phase, values, slopes, d_alpha, alpha_max, iv, isl, out_t, out_z, out_ell):
    """RK4 as :func:`reduced.dynamics._integrate` (same sub-step rule with the lateral frequency of
    m_L + 33/140 gamma ell, the smallest lateral inertia on the family; same events), on :func:`_rhs`."""
    z = z0.copy()
    k1 = np.empty(4)
    k2 = np.empty(4)
    k3 = np.empty(4)
    k4 = np.empty(4)
    tmp = np.empty(4)
    _, _, ell, st = _force(z[0], z[1], B, values, slopes, d_alpha, alpha_max)
    out_t[0] = t0
    out_z[0, :] = z
    out_ell[0] = ell
    ns = 1
    if st != _RUNNING:
        return ns, st, t0, z, t0
    for step in range(n_steps):
        w_n = math.sqrt(3.0 * B / ((mL + _RAYLEIGH * gam * ell) * ell * ell * ell)) if ell > 0.0 else 1e30
        fall = abs(z[3])
        n_sub = max(1.0, math.ceil(w_n * dt / max_phase), math.ceil(4.0 * fall * dt / ell_inject))
        n_sub = int(min(n_sub, 100000.0))
        h = dt / n_sub
        for sub in range(n_sub):
            ts = t0 + step * dt + sub * h
            ell_prev = ell
            a0, a1, a2, a3, _, s1 = _rhs(ts, z, mL, gam, L, B, g, g_rod, c_m0, c_m1, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max, iv, isl)
            k1[0] = a0; k1[1] = a1; k1[2] = a2; k1[3] = a3
            for j in range(4):
                tmp[j] = z[j] + 0.5 * h * k1[j]
            a0, a1, a2, a3, _, s2 = _rhs(ts + 0.5 * h, tmp, mL, gam, L, B, g, g_rod, c_m0, c_m1, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max, iv, isl)
            k2[0] = a0; k2[1] = a1; k2[2] = a2; k2[3] = a3
            for j in range(4):
                tmp[j] = z[j] + 0.5 * h * k2[j]
            a0, a1, a2, a3, _, s3 = _rhs(ts + 0.5 * h, tmp, mL, gam, L, B, g, g_rod, c_m0, c_m1, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max, iv, isl)
            k3[0] = a0; k3[1] = a1; k3[2] = a2; k3[3] = a3
            for j in range(4):
                tmp[j] = z[j] + h * k3[j]
            a0, a1, a2, a3, _, s4 = _rhs(ts + h, tmp, mL, gam, L, B, g, g_rod, c_m0, c_m1, zeta, u_amp, omega, phase, values, slopes, d_alpha, alpha_max, iv, isl)
            k4[0] = a0; k4[1] = a1; k4[2] = a2; k4[3] = a3
            if s1 + s2 + s3 + s4 != 0:
                return ns, _FOLDED, ts, z, ts
            for j in range(4):
                z[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            te = ts + h
            for j in range(4):
                if not math.isfinite(z[j]):
                    return ns, _NONFINITE, te, z, te
            _, _, ell, st = _force(z[0], z[1], B, values, slopes, d_alpha, alpha_max)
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


def integrate(params: SystemParameters, z0, dt, n_steps, sample_every, phase, injection_length, max_step_phase,
              out_t, out_z, out_ell):
    """Run the 'elastica' kernel (called by :func:`reduced.dynamics.simulate`; same outputs as its kernel)."""
    tab = elastica.table()
    it = inertia_table(tab.values.shape[0])
    return _integrate(z0, 0.0, dt, n_steps, sample_every, params.tip_mass, params.rod_density,
                      params.bending_stiffness, params.gravity, params.rod_weight * params.gravity,
                      *params.damper_mass_coefficients, params.zeta,
                      params.rod_length, params.u_amp,
                      params.omega, phase, injection_length, max_step_phase, tab.values, tab.slopes, tab.d_alpha,
                      tab.alpha_max, it.values, it.slopes, out_t, out_z, out_ell)
