"""Physical parameters of the sliding-sleeve system (SI units) and the paper's presets.

Symbols follow Koutsogiannakis et al. (2023), section 3: m_L (tip mass), gamma*L (rod mass),
m = m_L + Delta m (effective mass of the reduced model), B, L, g, zeta, u_g = u_amp cos(2 pi freq t).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Union

__all__ = ["ParameterError", "require_positive", "SystemParameters", "PRESETS", "get_preset", "LUMPING_RULES", "DAMPER_MASSES",
           "RAYLEIGH_FACTOR", "check_rule_damper", "study_damper_mass"]

LUMPING_RULES = ("paper", "none", "rayleigh", "elastica")
#: What sets the mass m_c of the tip damper c = 2 zeta sqrt(3 m_c B / ell^3) (SystemParameters.damper_mass).
DAMPER_MASSES = ("rule", "paper")

#: Rayleigh's equivalent lateral mass of a cantilever's own distributed mass, for the static deflection
#: shape under a tip load: (33/140) gamma ell (the classical first-mode lumping).
RAYLEIGH_FACTOR = 33.0 / 140.0


class ParameterError(ValueError):
    """A parameter outside its physical range; the message names the parameter and the range."""


def _check(name: str, value: float, low: float, high: float = math.inf, *, low_open: bool = True) -> None:
    ok = math.isfinite(value) and ((value > low) if low_open else (value >= low)) and value <= high
    if not ok:
        bracket = "(" if low_open else "["
        raise ParameterError(f"{name} = {value!r} is outside the allowed range {bracket}{low}, {high}]")


def check_positive(name: str, value, unit: str = "") -> None:
    """ParameterError naming ``name`` (and its ``unit``) unless ``value`` is a finite number > 0."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} = {value!r}{' ' + unit if unit else ''} must be a finite number > 0")


def require_positive(obj, names) -> None:
    """ParameterError naming the first field of ``names`` whose value on ``obj`` is not a finite number > 0
    (the study configurations' durations, steps and amplitudes)."""
    for name in names:
        check_positive(name, getattr(obj, name))


@dataclass(frozen=True)
class SystemParameters:
    """One sliding-sleeve system. All fields in SI units.

    Parameters
    ----------
    tip_mass : float
        m_L [kg], the lumped mass at the rod's free end (the experiment's pair of disks).
    rod_mass : float
        gamma*L [kg], the rod's own distributed mass.
    bending_stiffness : float
        B [N m^2].
    rod_length : float
        L [m], total rod length; the rod is ejected when the external length ell exceeds it.
    zeta : float
        zeta [-], dimensionless viscous damping of the tip, c = 2 zeta sqrt(3 m B / ell^3).
    u_amp : float
        u_amp, the paper's bar u_g [m], amplitude of the sleeve displacement u_g(t) = u_amp cos(2 pi freq t).
    freq : float
        freq, the paper's bar f [Hz], sleeve oscillation frequency.
    gravity : float
        g [m/s^2].
    lumping : {'paper', 'none', 'rayleigh', 'elastica'} or float
        How the reduced model's effective mass m = m_L + Delta m is formed: 'paper' lumps the whole rod
        (Delta m = gamma*L, as the paper does), 'none' ignores it (Delta m = 0), a float is an explicit
        Delta m [kg]. 'rayleigh' splits it: the whole rod slides with the tip, so the axial inertia and
        the weight carry m_L + gamma*L, but laterally the rod inside the sleeve rides with the sleeve and
        the bent part adds only (33/140) gamma*ell (Rayleigh), so the lateral inertia is
        m_L + (33/140) gamma*ell, varying with ell. 'elastica' gives the rod the reduced model's own
        kinematics (the configurational elastica outside, sliding inside): a configuration-dependent
        2x2 mass matrix, a drive coupling and the rod's weight potential (:mod:`reduced.lumping`); its
        ``mass`` is m_L + gamma*L (axial, straight rod) and its ``lateral_mass`` the small-deflection
        limit m_L + (33/140) gamma*ell, which also sets the damper as for 'rayleigh'.
    rod_width, rod_thickness : float
        Cross-section of the carbon-fibre strip [m] (Table 1); used by the MuJoCo engine only.
    rod_weight : float
        w [-] in [0, 1], the fraction of the rod's weight that gravity applies. 1 (default) is the physical
        rod; below 1 the rod keeps all its inertia and weighs w gamma L, which separates what the rod's
        weight does from what its inertia does (an attribution knob, in both engines: the reduced model
        weighs m_L + w Delta m; 'elastica' weighs the rod w gamma g along its shape; the chain's rod bodies
        get MuJoCo's gravity compensation 1 - w).
    damper_mass : {'rule', 'paper'}
        The mass in the tip damper c = 2 zeta sqrt(3 m_c B / ell^3). 'rule' (default): the rule's own
        lateral mass (m; m_L + (33/140) gamma ell for 'rayleigh' and 'elastica'). 'paper': the paper's lumped
        m_L + gamma L whatever the rule, so that rules (and the chain, whose damper follows the same
        field) that differ in inertia share one damping force law c(ell). Under lumping='paper' the two
        are the same damper, and records (``to_dict``) leave the field out.
    """

    tip_mass: float               # m_L [kg]
    rod_mass: float = 0.0         # gamma*L [kg]
    bending_stiffness: float = 1.4363   # B [N m^2]
    rod_length: float = 0.8       # L [m]
    zeta: float = 0.005           # zeta [-]
    u_amp: float = 0.005          # bar u_g [m]
    freq: float = 2.5             # bar f [Hz]
    gravity: float = 9.81         # g [m/s^2]
    lumping: Union[str, float] = "paper"   # Delta m rule
    rod_width: float = 25.33e-3   # strip width [m]
    rod_thickness: float = 2.04e-3  # strip thickness [m]
    rod_weight: float = 1.0       # w [-], fraction of the rod's weight applied
    damper_mass: str = "rule"     # mass m_c in the tip damper: the rule's lateral mass or the paper's m_L + gamma L

    def __post_init__(self) -> None:
        _check("tip_mass", self.tip_mass, 0.0, 1e3, low_open=False)
        _check("rod_mass", self.rod_mass, 0.0, 1e3, low_open=False)
        _check("bending_stiffness", self.bending_stiffness, 0.0, 1e6)
        _check("rod_length", self.rod_length, 0.0, 100.0)
        _check("zeta", self.zeta, 0.0, 10.0, low_open=False)
        _check("u_amp", self.u_amp, 0.0, 1.0, low_open=False)
        _check("freq", self.freq, 0.0, 1e4)
        _check("gravity", self.gravity, 0.0, 1e3, low_open=False)
        _check("rod_width", self.rod_width, 0.0, 1.0)
        _check("rod_thickness", self.rod_thickness, 0.0, 1.0)
        _check("rod_weight", self.rod_weight, 0.0, 1.0, low_open=False)
        if self.damper_mass not in DAMPER_MASSES:
            raise ParameterError(f"damper_mass = {self.damper_mass!r} is not one of {DAMPER_MASSES}")
        if isinstance(self.lumping, str):
            if self.lumping not in LUMPING_RULES:
                raise ParameterError(
                    f"lumping = {self.lumping!r} is not one of {LUMPING_RULES} or an explicit Delta m in kg")
        else:
            _check("lumping (explicit Delta m, kg)", float(self.lumping), 0.0, 1e3, low_open=False)
        if self.lumping in ("rayleigh", "elastica") and not self.tip_mass > 0.0:
            raise ParameterError(f"tip_mass must be > 0 with lumping={self.lumping!r} (the lateral mass is m_L + "
                                 "(33/140) gamma ell and vanishes at ell = 0)")
        if not self.mass > 0.0:
            raise ParameterError(
                f"effective mass m = tip_mass + Delta m = {self.mass!r} kg must be > 0 "
                "(give a positive tip_mass, or a rod_mass with lumping='paper')")

    # ---- derived quantities -------------------------------------------------------------------
    @property
    def delta_mass(self) -> float:
        """Delta m [kg], the share of rod mass lumped into the tip by the reduced model."""
        if self.lumping in ("paper", "rayleigh", "elastica"):
            return self.rod_mass
        if self.lumping == "none":
            return 0.0
        return float(self.lumping)

    @property
    def mass(self) -> float:
        """m = m_L + Delta m [kg], the reduced model's effective tip mass (axial and weight; for
        'rayleigh' the lateral inertia is :meth:`lateral_mass` instead)."""
        return self.tip_mass + self.delta_mass

    @property
    def weight_gravity(self) -> float:
        """g_w = g (m_L + w Delta m) / m [m/s^2]: the gravity that makes the effective mass m weigh
        m_L + w Delta m (= g for the physical rod, w = 1)."""
        if self.rod_weight == 1.0:
            return self.gravity
        return self.gravity * (self.tip_mass + self.rod_weight * self.delta_mass) / self.mass

    @property
    def axial_mass(self) -> float:
        """Mass carried axially and weighed by gravity [kg] (= ``mass``)."""
        return self.mass

    def lateral_mass(self, ell: float) -> float:
        """Lateral inertia of the tip [kg] at external length ``ell`` [m]."""
        if self.lumping in ("rayleigh", "elastica"):
            return self.tip_mass + RAYLEIGH_FACTOR * self.rod_density * ell
        return self.mass

    @property
    def lateral_mass_coefficients(self) -> tuple:
        """(m0, k) with lateral_mass(ell) = m0 + k ell [kg, kg/m]."""
        if self.lumping in ("rayleigh", "elastica"):
            return self.tip_mass, RAYLEIGH_FACTOR * self.rod_density
        return self.mass, 0.0

    @property
    def damper_mass_coefficients(self) -> tuple:
        """(m0, k) [kg, kg/m] with the tip damper's mass m_c(ell) = m0 + k ell (``damper_mass``)."""
        if self.damper_mass == "paper":
            return self.tip_mass + self.rod_mass, 0.0
        return self.lateral_mass_coefficients

    @property
    def rod_density(self) -> float:
        """gamma [kg/m], mass per unit length of the rod."""
        return self.rod_mass / self.rod_length

    @property
    def omega(self) -> float:
        """omega = 2 pi freq [rad/s]."""
        return 2.0 * math.pi * self.freq

    @property
    def period(self) -> float:
        """1/freq [s]."""
        return 1.0 / self.freq

    def replace(self, **changes) -> "SystemParameters":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        if self.rod_weight == 1.0:     # the physical rod: records (store fingerprints) stay as they were
            d.pop("rod_weight")
        if self.damper_mass == "rule" or self.lumping == "paper":     # the rule's own damper: records unchanged
            d.pop("damper_mass")
        d["mass"] = self.mass
        d["delta_mass"] = self.delta_mass
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "SystemParameters":
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})


#: The paper's systems. A and B are the reduced model's systems of section 4 (m is all tip mass);
#: exp130 / exp303 are the experimental rods of section 5 (m_L = 130 / 303 g, gamma*L = 67 g).
#: The paper prints "m = 0.1 g / 0.197 g" and "B = 1.4363 Nm": the units are kg and N m^2.
PRESETS: dict[str, SystemParameters] = {
    "A": SystemParameters(tip_mass=0.1, rod_mass=0.0, zeta=0.02, freq=30.0),
    "B": SystemParameters(tip_mass=0.197, rod_mass=0.0, zeta=0.005, freq=2.5),
    "exp130": SystemParameters(tip_mass=0.130, rod_mass=0.067, zeta=0.005, freq=2.5),
    "exp303": SystemParameters(tip_mass=0.303, rod_mass=0.067, zeta=0.005, freq=2.5),
}


def check_rule_damper(rule_damper: str) -> str:
    """``rule_damper`` if it names a damper mass (:data:`DAMPER_MASSES`), else a ParameterError naming it."""
    if rule_damper not in DAMPER_MASSES:
        raise ParameterError(f"rule_damper = {rule_damper!r} must be one of {', '.join(DAMPER_MASSES)}")
    return rule_damper


def study_damper_mass(lumping, rule_damper: str) -> str:
    """The ``damper_mass`` a study gives the reduced rule ``lumping`` when its rules' damper is
    ``rule_damper`` ('paper': the chain's m_L + gamma L; 'rule': each rule's lateral mass). Under 'paper'
    lumping both are the same damper and the answer is 'rule', so the chain's parameters (which run under
    'paper') keep their records, and a uniform-Delta-m fit made from them keeps the tip model's own damper."""
    return "rule" if lumping == "paper" else check_rule_damper(rule_damper)


def get_preset(name: str, **overrides) -> SystemParameters:
    """A named preset with optional field overrides."""
    if name not in PRESETS:
        raise ParameterError(f"system = {name!r} is not a known preset; choose one of {sorted(PRESETS)}")
    p = PRESETS[name]
    return p.replace(**overrides) if overrides else p
