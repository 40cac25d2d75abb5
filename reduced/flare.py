"""A curved exit: the rod wrapping a bounded flare before it leaves the guide (an extension of the paper).

The paper's sleeve ends in a sharp exit: the free rod is clamped vertically at y = 0. The MuJoCo guide ends
in a flare, an ellipse of vertex radius R_f and height c (semi-axes a = c^2 / R_f across and c along the
sleeve; defaults of ``mjsim.builder.GuideSettings``). Through any frictionless guide
H = B theta'^2 / 2 + n.t is conserved and is zero along the whole rod, so the free part stays in the
paper's k^2 = 1/2 configurational family. Where the family's base curvature M/B exceeds the flare's 1/R_f,
the rod lies on the flare up to the height z* where the two curvatures are equal (the moment is continuous
at a frictionless separation) and leaves it there, clamped along the flare's tangent:

    free part = the family through the tip, in the frame at (g(z*), z*) rotated by phi(z*),
    ell       = arc(z*) + ell_free   (the wrapped arc exceeds z* by 5e-6 m on the default flare, 3.4e-3 m
                                   at 0.19 m up one 0.5 m tall),

with g(z) = a (1 - sqrt(1 - (z/c)^2)) the flare's offset from the wall and phi = atan g'. Below 1/R_f
nothing wraps and the model is the paper's. The tip force stays the family's, rotated with the frame.
The kernel is ``reduced.dynamics._flare_force``; ``ReducedEngine(flare=Flare())`` and
``simulate(..., flare=Flare())`` switch it on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .parameters import ParameterError

__all__ = ["Flare", "OFF"]

#: The kernel's "no flare" array (R_f = 0: the paper's sharp exit).
OFF = np.zeros(2)


@dataclass(frozen=True)
class Flare:
    """The exit flare of the MuJoCo guide in the reduced model.

    Parameters
    ----------
    radius : float
        R_f, radius of curvature at the vertex [m] (``GuideSettings.flare_radius``, default 0.6 m).
    height : float
        c, height of the flare above the vertex [m] (``GuideSettings.flare_height``, default 0.05 m).
    """

    radius: float = 0.6
    height: float = 0.05

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0.0):
            raise ParameterError(f"flare radius = {self.radius!r} m must be > 0")
        if not (math.isfinite(self.height) and 0.0 < self.height <= 0.5):
            raise ParameterError(f"flare height = {self.height!r} m must lie in (0, 0.5]")

    def as_array(self) -> np.ndarray:
        return np.array([self.radius, self.height], dtype=float)
