"""Reduced model of an elastic rod through an oscillating sliding sleeve.

Koutsogiannakis, Misseroni, Bigoni & Dal Corso (2023), JMPS, sections 3-4: a massless elastica outside
a frictionless sleeve, a tip mass m, the configurational (Eshelby) force M^2/(2B) at the sleeve exit and a
viscous tip damper. This package depends on numpy, scipy and numba only; it never imports mujoco.
"""
from .parameters import SystemParameters, PRESETS, get_preset, ParameterError
from .results import SimulationResult, OUTCOMES

__all__ = ["SystemParameters", "PRESETS", "get_preset", "ParameterError", "SimulationResult", "OUTCOMES"]
