"""The reduced model's inverse problem: the uniform Delta m that reproduces a measured height.

With an explicit ``lumping = Delta m`` [kg] the reduced model's tip mass is m = m_L + Delta m. Its
suspended height falls monotonically as m grows (ell_c ~ m^(-1/3), section 3.2), so the Delta m with
which its ell_mean matches a target (a MuJoCo run's, an experiment's) is a root of a monotone function,
found by bisection. :func:`height_of_delta_mass` evaluates that function; :func:`best_fit_delta_mass`
solves it.
"""
from __future__ import annotations

import math
from typing import Optional

from .engine import OrbitStart, ReducedEngine
from .parameters import ParameterError, SystemParameters

__all__ = ["height_of_delta_mass", "best_fit_delta_mass"]


def height_of_delta_mass(params: SystemParameters, delta_mass: float, duration: float, average_periods: int) -> float:
    """The reduced model's ell_mean [m] at ``params`` with lumping = ``delta_mass`` [kg], from its settled
    orbit (:class:`~reduced.engine.OrbitStart`), over the last ``average_periods`` of a ``duration`` s
    run; nan where it has no sustained orbit."""
    from .tasks import height

    p = params.replace(lumping=float(delta_mass))
    try:
        r = height(ReducedEngine(), p, OrbitStart(), duration, average_periods)["row"]
    except ParameterError:          # no orbit from the counter-phase start at this mass
        return math.nan
    return r.get("ell_mean", math.nan) if r["outcome"] == "sustained" else math.nan


def best_fit_delta_mass(params: SystemParameters, ell_target: float, *, duration: float, average_periods: int,
                        dm_max: Optional[float] = None, tol: float = 1e-6, max_iter: int = 40) -> Optional[float]:
    """The uniform Delta m [kg] in [0, ``dm_max``] whose reduced ell_mean equals ``ell_target`` [m].

    Parameters
    ----------
    params : SystemParameters
        Everything but the lumping (m_L = ``params.tip_mass``, f, u, zeta, ...).
    ell_target : float
        Height to reproduce [m].
    duration, average_periods : float, int
        Length of each reduced run [s] and its averaging window (as the target's own run).
    dm_max : float, optional
        Upper end of the bracket [kg] (default m_L + 2 gamma L).
    tol : float
        Stop when |ell_mean - ell_target| < tol [m] (the reduced model's periodic ell_mean is reproducible
        to ~1e-9 m, so 1e-6 m is set by the target, not by the solver).

    Returns
    -------
    float or None: None when the target lies outside what the bracket gives (e.g. a height above the
    Delta m = 0 rod's) or the reduced model has no sustained orbit somewhere in the bracket.
    """
    if not (math.isfinite(ell_target) and ell_target > 0):
        return None
    lo = 0.0
    hi = params.tip_mass + 2.0 * params.rod_mass if dm_max is None else float(dm_max)

    def err(dm):
        return height_of_delta_mass(params, dm, duration, average_periods) - ell_target

    e_lo, e_hi = err(lo), err(hi)
    if not (math.isfinite(e_lo) and math.isfinite(e_hi)) or e_lo * e_hi > 0:
        return None
    for _ in range(max_iter):
        mid = 0.5 * (lo + hi)
        e = err(mid)
        if not math.isfinite(e):
            return None
        if abs(e) < tol:
            return mid
        if (e < 0) == (e_lo < 0):
            lo, e_lo = mid, e
        else:
            hi = mid
    return 0.5 * (lo + hi)
