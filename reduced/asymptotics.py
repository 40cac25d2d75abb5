r"""Asymptotic periodic solutions of section 3.2 and Appendix A.

Small rotations, zeta = 0, regime |eps_ell| ~ eps_theta^2 (Eqs. twin2, univcur_nodis, cubicone, ellm):

    ell_c = (3 B / (m omega^2))^(1/3)                  clamped rod at resonance,
    sigma = u_amp / (3 sqrt g) (3/2)^(1/3) (m omega^8 / B)^(1/6),
    rho^3 - 2 +- 3 sigma rho = 0,   ell_m^+- = rho^+- ell_c / 2^(1/3),
    eps_theta = +- sqrt(p_m),  p_m = m g ell_m^2 / B,  eps_ell = (15 - 8 p_m Omega_m^2) / (60 Omega_m^2).

rho^+ (in phase, ell_m^+ < ell_c) solves rho^3 + 3 sigma rho - 2 = 0; rho^- (counter-phase, the stable
branch, ell_m^- > ell_c) is the largest positive root of rho^3 - 3 sigma rho - 2 = 0. The printed closed
form (Eq. ellm) for rho^- needs complex arithmetic once sigma > 1, so roots are taken in real form here.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["Asymptotics", "asymptotics", "rho_plus", "rho_minus", "rho_closed_form", "clamped_resonance_length",
           "appendix_regimes"]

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
