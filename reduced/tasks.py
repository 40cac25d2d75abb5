"""Engine-neutral task functions for :mod:`reduced.execution`: one run's height, one protocol run, one
ringdown, one exit-force fit.

Each takes an engine object (any :class:`reduced.engine.Engine`; the engines are small frozen
dataclasses, so they pickle to worker processes and Dask workers, which rebuild their models), the
parameters and a start, and returns a JSON-ready dict whose ``row`` is its line in ``results.csv``.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .analysis import classify
from .engine import Engine, Start
from .parameters import SystemParameters
from .sweep import amplitude_protocol, frequency_protocol

__all__ = ["height", "protocol", "ringdown", "exit_force", "window_ell", "SERIES_SAMPLES", "SERIES_EXTRAS"]

#: Samples kept of a height run's time series for figures (decimated evenly).
SERIES_SAMPLES = 4000
#: Observables kept beside t and ell where the engine records them.
SERIES_EXTRAS = ("theta_tip", "eshelby_from_moment", "axial_contact_force", "exit_contact_height")


def window_ell(res, freq: float, periods: int) -> dict:
    """ell_mean/min/max [m], the family length of the tip positions (:func:`reduced.dynamics.family_ell`)
    and the mean configurational forces [N] over the last ``periods`` periods."""
    from .dynamics import family_ell

    sel = res.t >= res.t[-1] - periods / freq - 1e-12
    out = {"ell_mean": float(res.ell[sel].mean()), "ell_min": float(res.ell[sel].min()),
           "ell_max": float(res.ell[sel].max()),
           # the length the reduced model's configurational family gives the run's own tip positions
           "ell_family_mean": float(family_ell(res.x_tip[sel], res.y_tip[sel]).mean())}
    for name in ("eshelby_from_moment", "axial_contact_force"):
        if name in res.extra:
            out[f"{name}_mean"] = float(np.mean(res.extra[name][sel]))
    return out


def height(engine: Engine, params: SystemParameters, start: Optional[Start], duration: float,
           average_periods: int, label: str = "") -> dict:
    """Run ``duration`` s from ``start``; ell statistics and regime over the last ``average_periods``.

    Returns
    -------
    dict with ``row`` (engine, label, freq, outcome, t_event, regime, ell_mean/min/max [m],
    poincare_spread, mean forces [N], wall [s], start; start_max_multiplier, the largest |mu| of the orbit a
    reduced mass-continuation start sat on) and ``series`` (t, ell decimated to <= 4000
    samples, for figures).
    """
    res = engine.run(params, duration, start, whole_periods=True)
    row = {"engine": engine.name, "label": label, "freq": params.freq, "u_amp": params.u_amp,
           "tip_mass": params.tip_mass, "rod_mass": params.rod_mass, "lumping": str(params.lumping),
           "outcome": res.outcome, "t_event": res.t_event, "start": res.metadata.get("start")}
    mu = (res.metadata.get("start_info") or {}).get("max_multiplier")
    if mu is not None:                     # a start on a Newton orbit: how stable that orbit is
        row["start_max_multiplier"] = mu
    if res.outcome == "sustained":
        n = min(average_periods, max(2, int(math.floor((res.t[-1] - res.t[0]) * params.freq)) - 1))
        cls = classify(res.t, res.ell, params.freq, res.outcome, n)
        row.update(regime=cls.regime, poincare_spread=cls.poincare_spread, average_periods=n,
                   **window_ell(res, params.freq, n))
    else:
        row.update(regime={"injected": "IN", "ejected": "EJ"}.get(res.outcome, "DV"))
    row["wall"] = res.metadata.get("wall_time")
    step = max(1, len(res.t) // SERIES_SAMPLES)
    series = {"t": res.t[::step], "ell": res.ell[::step]}
    for name in SERIES_EXTRAS:
        if name in res.extra:
            series[name] = res.extra[name][::step]
    return {"row": row, "series": series,
            "start_info": _scalars(res.metadata.get("start_info", {}))}


def protocol(engine: Engine, params: SystemParameters, kind: str, start: Optional[Start], label: str = "",
             **kw) -> dict:
    """One protocol run (``kind`` 'frequency' or 'amplitude'); ``kw`` go to the protocol function.

    Returns
    -------
    dict with ``row`` (engine, label, kind, critical value (None unless the rod was lost: a divergence is
    no edge), outcome, t_end, the value in force at the end, the end's message, last sustained value) and
    ``steps`` (per step: value, outcome, ell_mean/min/max).
    """
    if kind == "frequency":
        res = frequency_protocol(params, engine=engine, initial=start, progress=False, **kw)
        crit = "freq_critical"
    else:
        res = amplitude_protocol(params, engine=engine, initial=start, progress=False, **kw)
        crit = "u_amp_critical"
    s = res.summary()
    row = {"engine": engine.name, "label": label, "kind": kind, crit: res.critical_value, "outcome": res.outcome,
           "t_end": res.t_end, "end_value": res.end_value, "message": res.message,
           "last_sustained_value": s["last_sustained_value"], "n_steps": len(res.steps)}
    return {"row": row, "steps": res.steps, "start": _scalars(res.start or {})}


def _scalars(d: dict) -> dict:
    return {k: v for k, v in d.items() if isinstance(v, (int, float, str, bool)) or v is None}


def ringdown(engine: Engine, params: SystemParameters, duration: float, dy: float = 3e-3, label: str = "",
             start_zeta: Optional[float] = None) -> dict:
    """One ringdown (:func:`reduced.floquet.ringdown`): the fitted modulation and axial pairs beside the
    reduced model's multipliers. ``start_zeta``: the zeta of the orbit it starts from (default the run's).

    Returns
    -------
    dict with ``row`` (engine, label, freq, zeta, outcome, fitted and reduced moduli/rotations, fit rms,
    wall [s]) and ``strobe`` (ell [m] once per period).
    """
    import time

    from .floquet import ringdown as run_ringdown

    t0 = time.perf_counter()
    sp = None if start_zeta is None else params.replace(zeta=start_zeta)
    rd = run_ringdown(engine, params, duration, dy=dy, start_params=sp)
    row = {"label": label, "zeta": params.zeta, **rd.row(), "wall": time.perf_counter() - t0}
    return {"row": row, "strobe": rd.strobe}


def exit_force(engine: Engine, params: SystemParameters, duration: float, ds: float, dy: float = 3e-3,
               flare=None, skip: float = 2.0, label: str = "") -> dict:
    """One run from the reduced model's orbit with the tip moved by ``dy`` along the sleeve axis (the
    ringdown's start), and the fit of the axial force its tip feels beyond the reduced model's
    (:func:`reduced.detent.fit_exit_force`, cell length ``ds`` [m], against ``flare`` or the sharp exit).

    Returns
    -------
    dict with ``row`` (label, engine, freq, outcome, the fit's scalars, wall [s]) and ``fit``
    (:meth:`reduced.detent.ExitForceFit.to_dict`, or None when the run did not stay up).
    """
    import time

    from .detent import fit_exit_force
    from .floquet import perturbed_orbit_state

    t0 = time.perf_counter()
    state = perturbed_orbit_state(params, dy, origin="exit_force")
    res = engine.run(params, duration, state)
    row = {"label": label, "engine": engine.name, "freq": float(params.freq), "dy": float(dy), "outcome": res.outcome}
    fit = None
    if res.outcome == "sustained":
        f = fit_exit_force(res, params, ds, flare=flare, skip=skip)
        fit = f.to_dict()
        row.update({k: v for k, v in fit.items() if isinstance(v, (int, float))})
    row["wall"] = time.perf_counter() - t0
    return {"row": row, "fit": fit}
