r"""The cell detent of a discrete chain's exit, as an optional extension of the reduced model.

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
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .parameters import ParameterError

__all__ = ["Detent", "CHAIN_DETENT_THETA", "CHAIN_DETENT_PP_DS10", "CHAIN_DETENT_PP_DS5", "CHAIN_DETENT_PP_DS2_5",
           "CHAIN_DETENT_TABLES", "N_TABLE"]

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
#: Table points the compiled kernel takes.
N_TABLE = 4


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
    """

    ds: float = 0.01
    psi: float = 0.0
    scale: float = 1.0
    theta_table: tuple = CHAIN_DETENT_THETA
    pp_table: tuple = CHAIN_DETENT_PP_DS10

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
        """Kernel layout: [ds, scale, psi, theta_0..3, pp_0..3]."""
        return np.array([self.ds, self.scale, self.psi, *self.theta_table, *self.pp_table], dtype=float)


#: The kernel's "no detent" array (ds = 0 switches it off).
OFF = np.zeros(3 + 2 * N_TABLE)


def _amplitude(det, th):
    from .dynamics import _detent_amplitude
    return _detent_amplitude(det, th)
