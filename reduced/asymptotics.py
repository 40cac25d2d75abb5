r"""Asymptotic periodic solutions of section 3.2 and Appendix A.

Small rotations, zeta = 0, regime |eps_ell| ~ eps_theta^2 (Eqs. twin2, univcur_nodis, cubicone, ellm):

    ell_c = (3 B / (m omega^2))^(1/3)                  clamped rod at resonance,
    sigma = u_amp / (3 sqrt g) (3/2)^(1/3) (m omega^8 / B)^(1/6),
    rho^3 - 2 +- 3 sigma rho = 0,   ell_m^+- = rho^+- ell_c / 2^(1/3),
    eps_theta = +- sqrt(p_m),  p_m = m g ell_m^2 / B,  eps_ell = (15 - 8 p_m Omega_m^2) / (60 Omega_m^2).

rho^+ (in phase, ell_m^+ < ell_c) solves rho^3 + 3 sigma rho - 2 = 0; rho^- (counter-phase, the stable
branch, ell_m^- > ell_c) is the largest positive root of rho^3 - 3 sigma rho - 2 = 0. The printed closed
form (Eq. ellm) for rho^- needs complex arithmetic once sigma > 1, so roots are taken in real form here.

With damping the counter-phase branch ends going down in frequency (:func:`damped_fold`). In the damped
linear theory the tip's lateral deflection Delta relative to the sleeve answers the drive as a base-excited
oscillator with the lateral mass m_lat, the stiffness k(ell) of a cantilever under the weight W and the
tip damper c = 2 zeta sqrt(3 m_c B / ell^3) on the absolute velocity,

    Delta = u_amp sqrt((m_lat w^2)^2 + (c w)^2) / sqrt((k - m_lat w^2)^2 + (c w)^2),
    k = W mu / (tan(mu ell) - mu ell),  mu = sqrt(W / B)        (-> 3 B / ell^3 as W -> 0),

and the exit moment (k ell + W) Delta gives the mean configurational force
F(ell, w) = (k ell + W)^2 Delta^2 / (4 B), which must equal W. F peaks near resonance at
~ 9 B u_amp^2 / (16 zeta_eff^2 ell^4) (zeta_eff = zeta sqrt(m_c / m_lat)), so below the frequency where
max_ell F = W no orbit exists: a fold at

    ell_fold ~ (3 u_amp / (4 zeta_eff))^(1/2) (B / W)^(1/4),   w_fold^2 ~ 3 B / (m_lat ell_fold^3)

without the geometric stiffness and to O(zeta^2). The fold's length depends on the weight, zeta_eff and
u_amp, not on the inertia, which sets only its frequency.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Optional

import numpy as np

__all__ = ["Asymptotics", "asymptotics", "rho_plus", "rho_minus", "rho_closed_form", "clamped_resonance_length",
           "appendix_regimes", "DampedFold", "damped_fold", "damped_fold_for", "mean_configurational_force",
           "compressed_cantilever_stiffness"]

_CBRT2 = 2.0 ** (1.0 / 3.0)


def clamped_resonance_length(mass: float, bending_stiffness: float, omega: float) -> float:
    """ell_c [m]: length of the clamped rod with tip mass m at resonance with omega [rad/s]."""
    return (3.0 * bending_stiffness / (mass * omega ** 2)) ** (1.0 / 3.0)


def sigma_parameter(mass: float, bending_stiffness: float, omega: float, u_amp: float, gravity: float) -> float:
    """sigma [-], the dimensionless sleeve amplitude of Eq. (cubicone)."""
    return (u_amp / (3.0 * math.sqrt(gravity)) * 1.5 ** (1.0 / 3.0)
            * (mass * omega ** 8 / bending_stiffness) ** (1.0 / 6.0))


def rho_plus(sigma: float) -> float:
    """Positive root of rho^3 + 3 sigma rho - 2 = 0 (unique, since the cubic is monotone)."""
    s = math.sqrt(1.0 + sigma ** 3)
    return math.cbrt(1.0 + s) - sigma / math.cbrt(1.0 + s)


def rho_minus(sigma: float) -> float:
    """Largest positive root of rho^3 - 3 sigma rho - 2 = 0 (Cardano or trigonometric form)."""
    disc = 1.0 - sigma ** 3
    if disc >= 0.0:
        s = math.sqrt(disc)
        return math.cbrt(1.0 + s) + sigma / math.cbrt(1.0 + s)
    # three real roots: rho = 2 sqrt(sigma) cos(acos(1/sigma^1.5)/3)
    return 2.0 * math.sqrt(sigma) * math.cos(math.acos(sigma ** -1.5) / 3.0)


def rho_closed_form(sigma: float, sign: int) -> complex:
    """The paper's Eq. (ellm) as printed, in complex arithmetic (sign=+1: rho^+, -1: rho^-)."""
    s = (1.0 + sign * sigma ** 3 + 0j) ** 0.5
    c = (1.0 + s) ** (1.0 / 3.0)
    return (c * c - sign * sigma) / c


@dataclass(frozen=True)
class Asymptotics:
    """Asymptotic twin solutions for one (m, B, omega, u_amp, g). Lengths in m, angles in rad."""

    ell_c: float
    sigma: float
    rho_plus: float
    rho_minus: float
    ell_m_plus: float
    ell_m_minus: float
    p_m_plus: float
    p_m_minus: float
    Omega_m_plus: float
    Omega_m_minus: float
    eps_theta_plus: float     # > 0: in phase with u_g
    eps_theta_minus: float    # < 0: counter-phase
    eps_ell_plus: float
    eps_ell_minus: float

    def to_dict(self) -> dict:
        return asdict(self)


def asymptotics(mass: float, bending_stiffness: float, freq: float, u_amp: float, gravity: float = 9.81) -> Asymptotics:
    """Twin asymptotic periodic solutions (Eqs. twin2, ellm) for effective mass m [kg], B [N m^2],
    freq [Hz], u_amp [m], g [m/s^2]."""
    for name, v in (("mass", mass), ("bending_stiffness", bending_stiffness), ("freq", freq), ("gravity", gravity)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} must be a finite number > 0")
    if not (math.isfinite(u_amp) and u_amp >= 0):
        raise ValueError(f"u_amp = {u_amp!r} must be a finite number >= 0")
    omega = 2.0 * math.pi * freq
    ell_c = clamped_resonance_length(mass, bending_stiffness, omega)
    sig = sigma_parameter(mass, bending_stiffness, omega, u_amp, gravity)
    rp, rm = rho_plus(sig), rho_minus(sig)
    out = {}
    for tag, rho, sgn in (("plus", rp, 1.0), ("minus", rm, -1.0)):
        ell_m = rho * ell_c / _CBRT2
        p_m = mass * gravity * ell_m ** 2 / bending_stiffness
        Om = omega * math.sqrt(ell_m / gravity)
        out[f"ell_m_{tag}"] = ell_m
        out[f"p_m_{tag}"] = p_m
        out[f"Omega_m_{tag}"] = Om
        out[f"eps_theta_{tag}"] = sgn * math.sqrt(p_m)
        out[f"eps_ell_{tag}"] = (15.0 - 8.0 * p_m * Om ** 2) / (60.0 * Om ** 2)
    return Asymptotics(ell_c=ell_c, sigma=sig, rho_plus=rp, rho_minus=rm, **out)


def appendix_regimes(mass: float, bending_stiffness: float, freq: float, u_amp: float, gravity: float = 9.81) -> dict:
    """The two other asymptotic regimes of Appendix A.

    |eps_ell| >> eps_theta^2: ell_m = 2 sqrt(g B / m) / (omega^2 u_amp), eps_ell = u_amp sqrt(m g / B) / 8.
    The paper prints ell_m = 2 sqrt(B/m) / (omega^2 u_amp), which is not a length: its own dimensionless
    form U_m = 2 / (sqrt(p_m) Omega_m^2) (Eq. Uandeps_1) gives the factor sqrt(g) used here (and then
    eps_ell = 1/(4 Omega_m^2) reproduces the printed eps_ell).
    |eps_ell| << eps_theta^2: ell_m = (15 B / (m omega^2))^(1/3) / 2, reached only at the amplitude
    u_amp* = (9 / (5 omega^4))^(1/3) (B/m)^(1/6) sqrt(g) / 2.
    """
    omega = 2.0 * math.pi * freq
    B, m, g = bending_stiffness, mass, gravity
    return {
        "large_eps_ell": {
            "ell_m": 2.0 / (omega ** 2 * u_amp) * math.sqrt(g * B / m) if u_amp > 0 else math.inf,
            "eps_ell": u_amp / 8.0 * math.sqrt(m * g / B),
        },
        "small_eps_ell": {
            "ell_m": 0.5 * (15.0 * B / (m * omega ** 2)) ** (1.0 / 3.0),
            "u_amp": 0.5 * (9.0 / (5.0 * omega ** 4)) ** (1.0 / 3.0) * (B / m) ** (1.0 / 6.0) * math.sqrt(g),
        },
    }


def compressed_cantilever_stiffness(ell: float, bending_stiffness: float, compression: float) -> float:
    """Lateral tip stiffness [N/m] of a clamped-free rod of length ``ell`` [m] and bending stiffness B [N m^2]
    under a dead compressive tip load P [N] (linear theory): P mu / (tan(mu ell) - mu ell), mu = sqrt(P/B);
    3 B / ell^3 at P = 0. Zero or negative past the Euler load pi^2 B / (4 ell^2)."""
    if compression <= 0.0:
        return 3.0 * bending_stiffness / ell ** 3
    mu = math.sqrt(compression / bending_stiffness)
    a = mu * ell
    if a >= 0.5 * math.pi:
        return 0.0
    if a < 1e-3:            # series: 3B/ell^3 - (6/5) P/ell, exact to O(a^4)
        return 3.0 * bending_stiffness / ell ** 3 - 1.2 * compression / ell
    return compression * mu / (math.tan(a) - a)


def mean_configurational_force(ell: float, omega: float, *, bending_stiffness: float, u_amp: float, zeta: float,
                               weight: float, lateral_mass: tuple, damper_mass: tuple,
                               geometric: bool = True) -> float:
    """Mean configurational force [N] of the damped linear theory at external length ``ell`` [m] and drive
    omega [rad/s]: (k ell + W)^2 Delta^2 / (4 B) (module docstring). ``lateral_mass`` and ``damper_mass``
    are (m0 [kg], m1 [kg/m]) with m(ell) = m0 + m1 ell; ``geometric=False`` drops the weight's geometric
    stiffness and its moment (k = 3 B / ell^3, moment k ell Delta)."""
    B = bending_stiffness
    m = lateral_mass[0] + lateral_mass[1] * ell
    m_c = damper_mass[0] + damper_mass[1] * ell
    P = weight if geometric else 0.0
    k = compressed_cantilever_stiffness(ell, B, P)
    c = 2.0 * zeta * math.sqrt(3.0 * m_c * B / ell ** 3)
    delta = u_amp * math.hypot(m * omega ** 2, c * omega) / math.hypot(k - m * omega ** 2, c * omega)
    return (k * ell + P) ** 2 * delta ** 2 / (4.0 * B)


@dataclass(frozen=True)
class DampedFold:
    """The fold that ends the damped counter-phase branch going down in frequency (:func:`damped_fold`).

    Attributes
    ----------
    freq : float
        f_fold [Hz]: below it the mean configurational force cannot balance the weight at any length.
    ell : float
        ell_fold [m]: the length at which it fails (where F(ell, w_fold) peaks).
    ell_closed_form : float
        (3 u_amp / (4 zeta_eff))^(1/2) (B/W)^(1/4) [m] with zeta_eff at ``ell`` (no geometric stiffness).
    zeta_eff : float
        zeta sqrt(m_c / m_lat) at ``ell`` [-]: the damper's ratio to the lateral oscillator's critical damping.
    geometric : bool
        Whether the weight's geometric stiffness and moment were included.
    """

    freq: float
    ell: float
    ell_closed_form: float
    zeta_eff: float
    geometric: bool

    def to_dict(self) -> dict:
        return asdict(self)


def damped_fold(bending_stiffness: float, u_amp: float, zeta: float, weight: float, lateral_mass: tuple,
                damper_mass: Optional[tuple] = None, *, geometric: bool = True,
                ell_bounds: tuple = (0.02, 5.0)) -> DampedFold:
    """The damped harmonic balance's fold (module docstring) for B [N m^2], u_amp [m], zeta [-], the weight
    W [N] and the lateral and damper masses (m0 [kg], m1 [kg/m]; the damper's defaults to the lateral).

    Solves max over ell in ``ell_bounds`` of F(ell, w) = W for w by bisection on the peak (F's peak grows
    with w on the branch's side of the resonance). Raises ValueError for non-positive inputs or when the
    fold lies outside the bounds."""
    from scipy.optimize import brentq, minimize_scalar

    for name, v in (("bending_stiffness", bending_stiffness), ("u_amp", u_amp), ("zeta", zeta), ("weight", weight)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} must be a finite number > 0")
    damper_mass = lateral_mass if damper_mass is None else damper_mass
    kw = dict(bending_stiffness=bending_stiffness, u_amp=u_amp, zeta=zeta, weight=weight,
              lateral_mass=lateral_mass, damper_mass=damper_mass, geometric=geometric)
    lo, hi = ell_bounds

    def peak(omega: float) -> tuple:
        # F has one resonant peak near ell_c(omega); bracket it on a log grid first, then refine
        grid = np.geomspace(lo, hi, 400)
        vals = [mean_configurational_force(e, omega, **kw) for e in grid]
        i = int(np.argmax(vals))
        a, b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        r = minimize_scalar(lambda e: -mean_configurational_force(e, omega, **kw), bounds=(a, b), method="bounded",
                            options={"xatol": 1e-10})
        return -r.fun, float(r.x)

    # the resonance of the longest and the shortest admissible rod bound the fold's frequency
    m_hi = lateral_mass[0] + lateral_mass[1] * hi
    m_lo = lateral_mass[0] + lateral_mass[1] * lo
    w_lo = 0.5 * math.sqrt(3.0 * bending_stiffness / (m_hi * hi ** 3))
    w_hi = 2.0 * math.sqrt(3.0 * bending_stiffness / (m_lo * lo ** 3))
    g = lambda omega: peak(omega)[0] - weight       # noqa: E731
    if g(w_lo) >= 0.0 or g(w_hi) <= 0.0:
        raise ValueError(f"the fold lies outside ell_bounds = {ell_bounds!r} m")
    omega = brentq(g, w_lo, w_hi, xtol=1e-12, rtol=1e-12)
    ell = peak(omega)[1]
    if not (1.001 * lo < ell < 0.999 * hi):
        raise ValueError(f"the fold lies outside ell_bounds = {ell_bounds!r} m (F peaks at their edge, {ell:.4g} m)")
    m_lat = lateral_mass[0] + lateral_mass[1] * ell
    m_c = damper_mass[0] + damper_mass[1] * ell
    zeta_eff = zeta * math.sqrt(m_c / m_lat)
    closed = math.sqrt(3.0 * u_amp / (4.0 * zeta_eff)) * (bending_stiffness / weight) ** 0.25
    return DampedFold(freq=omega / (2.0 * math.pi), ell=ell, ell_closed_form=closed, zeta_eff=zeta_eff,
                      geometric=geometric)


def damped_fold_for(params, *, geometric: bool = True) -> DampedFold:
    """:func:`damped_fold` for a :class:`~reduced.parameters.SystemParameters`: its lateral and damper masses
    (for 'elastica' the small-rotation limit of its mass matrix, the Rayleigh mass), weight m g_w, B, zeta
    and u_amp. The frequency in ``params`` is not used."""
    return damped_fold(params.bending_stiffness, params.u_amp, params.zeta, params.mass * params.weight_gravity,
                       params.lateral_mass_coefficients, params.damper_mass_coefficients, geometric=geometric)
