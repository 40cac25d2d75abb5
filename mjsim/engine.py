"""The MuJoCo chain as a :class:`reduced.engine.Engine`, and the mass-continuation start.

:class:`MujocoEngine` runs :func:`mjsim.simulate.run_mujoco` from any start of :mod:`reduced.engine`:
the reduced orbit (default), the asymptotic counter-phase state, hold-and-release, a previous run's
:class:`~reduced.engine.EngineState` (its MuJoCo payload continues bit for bit; a reduced-engine state
puts the chain on the exact elastica through its tip) or :class:`~reduced.engine.MassContinuationStart`.

Mass continuation (:func:`mass_continuation`): the real rod (exp130: 67 g of rod under a 130 g tip) has
no sustained state reachable from the reduced orbit or from hold-and-release, but the light rod does.
Starting there, mass is moved from the tip to the rod in steps, each run for a settle time and checked
(sustained, and ell_mean not drifting between the last two windows of whole periods by more than
:data:`DRIFT_TOL`); a step that fails is retried from the last good state with half the increment and
twice the settle, as a numerical continuation shortens its step. The path is recorded.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from reduced.dynamics import TipInitialState, counterphase_initial_state
from reduced.engine import (CounterphaseStart, EngineState, HoldStart, MassContinuationStart, OrbitStart, Start,
                            mass_path, orbit_start, start_info_of)
from reduced.parameters import ParameterError, SystemParameters
from reduced.results import SimulationResult

from .builder import ModelSettings

__all__ = ["MujocoEngine", "mass_continuation", "MassContinuationFailed", "DRIFT_TOL", "cache_dir"]

#: Largest relative change of ell_mean between the two halves (whole periods) of a continuation step that
#: still counts as settled. The chain is quasi-periodic (strobe spread 0.15 at N = 80): one-period means of
#: the light rod just after its start differ by up to 6.8 % (measured), means over >= 3 periods by ~1-3 %;
#: a state that is being lost falls in within the step, which the outcome catches first.
DRIFT_TOL = 0.05


class MassContinuationFailed(RuntimeError):
    """No step of at least ``min_mass_step`` kept the state; carries the path taken. A physical outcome
    of the parameters, not a transient error: the execution layer does not retry it."""

    deterministic = True

    def __init__(self, message: str, path: list):
        super().__init__(message)
        self.path = path


def cache_dir() -> Path:
    """Where cached starts live: ``$SLEEVE_CACHE`` or ``~/.cache/sliding-sleeve``."""
    return Path(os.environ.get("SLEEVE_CACHE", Path.home() / ".cache" / "sliding-sleeve"))


@dataclass(frozen=True)
class MujocoEngine:
    """The MuJoCo chain (:mod:`mjsim.builder`, :func:`mjsim.simulate.run_mujoco`).

    Parameters
    ----------
    n_segments : int
        N, capsules over the rod length L (ds = L / N); ignored when continuing a MuJoCo state, whose
        model structure is kept.
    timestep : float
        Requested MuJoCo step h [s] (trimmed so a period is a whole number of samples and steps).
    samples_per_period : int
        Output samples per period.
    settings : ModelSettings, optional
        Full model settings (then ``n_segments`` and ``timestep`` come from it).
    """

    n_segments: int = 80
    timestep: float = 1e-4
    samples_per_period: int = 100
    settings: Optional[ModelSettings] = None
    name: str = field(default="mujoco", init=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.n_segments, (int, np.integer)) and 8 <= self.n_segments <= 640):
            raise ParameterError(f"n_segments = {self.n_segments!r} must be an integer in [8, 640]")
        if not (math.isfinite(self.timestep) and 1e-6 <= self.timestep <= 5e-4):
            raise ParameterError(f"timestep = {self.timestep!r} s must lie in [1e-6, 5e-4] (the discrete "
                                 "integrator's contacts need h <= their time constant 2e-4 s)")

    @property
    def default_start(self) -> Start:
        return OrbitStart()

    def model_settings(self) -> ModelSettings:
        if self.settings is not None:
            return self.settings
        return ModelSettings(n_segments=int(self.n_segments), timestep=float(self.timestep))

    def with_hinge_shift(self, sigma: float) -> "MujocoEngine":
        """The same engine with its chain's hinges moved sigma cells of the exit's ds toward the tip
        (:attr:`mjsim.builder.ModelSettings.hinge_shift`): one member of an ensemble over hinge phase."""
        import dataclasses
        return dataclasses.replace(self, settings=self.model_settings().replace(hinge_shift=float(sigma)))

    def describe(self) -> dict:
        st = self.model_settings()
        return {"engine": self.name, "n_segments": st.n_segments, "timestep": st.timestep,
                "samples_per_period": self.samples_per_period, "integrator": st.integrator,
                "solver": st.solver, "drive": st.drive, "fine_band": st.fine_band, "fine_factor": st.fine_factor,
                **({"hinge_shift": st.hinge_shift} if st.hinge_shift else {})}

    def run(self, params: SystemParameters, duration: float, start: Optional[Start] = None, *,
            whole_periods: bool = False, **run_kw) -> SimulationResult:
        """Simulate ``duration`` s from ``start`` (default :class:`~reduced.engine.OrbitStart`).
        ``run_kw`` go to :func:`mjsim.simulate.run_mujoco` (e.g. ``sample_callback``, ``state_out``)."""
        from .simulate import run_mujoco

        if start is None:
            start = self.default_start
        kw = dict(settings=self.model_settings(), samples_per_period=self.samples_per_period,
                  whole_periods=whole_periods, **run_kw)
        info: dict = {}
        if isinstance(start, MassContinuationStart):
            state, path, cached = mass_continuation(params, self, start)
            info = {"start": "mass-continuation", "cache": cached, "continuation_path": path}
            start = state
        if isinstance(start, EngineState):
            if start.payload is not None and start.engine == "mujoco":
                res = run_mujoco(params, duration, saved=start.payload, **kw)
            else:
                ini = TipInitialState(start.x_tip, start.y_tip, start.vx_tip, start.vy_tip, start.phase)
                res = run_mujoco(params, duration, "reduced", initial=ini, **kw)
            info = info or start_info_of(start)
        elif isinstance(start, OrbitStart):
            ini, info = orbit_start(params, start)
            res = run_mujoco(params, duration, "reduced", initial=ini, **kw)
        elif isinstance(start, CounterphaseStart):
            ini = counterphase_initial_state(params)
            if start.tip_offset:
                ini = TipInitialState(ini.x + start.tip_offset, ini.y, ini.vx, ini.vy, ini.phase)
            res = run_mujoco(params, duration, "reduced", initial=ini, **kw)
            info = {"start": "counterphase", "tip_offset": start.tip_offset}
        elif isinstance(start, HoldStart):
            res = run_mujoco(params, duration, "hold", ell_hold=start.ell_hold, hold_time=start.hold_time, **kw)
            info = {"start": "hold", **res.metadata.get("start_info", {})}
        else:
            raise ParameterError(f"start = {start!r} is not a start this engine knows")
        res.metadata["start"] = info.get("start")
        res.metadata["start_info"] = {**res.metadata.get("start_info", {}), **info}
        return res


# ---------------------------------------------------------------------------------------------------
# mass continuation
# ---------------------------------------------------------------------------------------------------

def _settled(res: SimulationResult, drift_tol: float = None) -> tuple[bool, float, str]:
    """(ok, ell_mean over the last window, reason) for one continuation step: sustained, and ell_mean over
    the last k whole periods within :data:`DRIFT_TOL` of the k before (k = half the periods run; a step
    shorter than two periods is judged by its outcome alone)."""
    if res.outcome != "sustained":
        return False, float("nan"), res.message
    f = res.params.freq
    n_per = int(math.floor((res.t[-1] - res.t[0]) * f + 1e-9))
    if n_per < 2:
        return True, float(res.ell.mean()), "settled (too short to judge drift)"
    k = max(1, n_per // 2)
    t_end = res.t[-1]
    last = res.ell[res.t > t_end - k / f + 1e-12]
    before = res.ell[(res.t > t_end - 2 * k / f + 1e-12) & (res.t <= t_end - k / f + 1e-12)]
    m3, m4 = float(before.mean()), float(last.mean())
    drift = abs(m4 - m3) / m4
    if drift > (DRIFT_TOL if drift_tol is None else drift_tol):
        return False, m4, f"drifting: ell_mean moved {drift * 100:.1f} % between the last two {k}-period windows"
    return True, m4, "settled"


def _cache_key(params: SystemParameters, engine: MujocoEngine, start: MassContinuationStart) -> str:
    from importlib import metadata
    try:
        ver = metadata.version("sliding-sleeve")
    except metadata.PackageNotFoundError:  # pragma: no cover
        ver = "unknown"
    st = engine.model_settings()
    blob = json.dumps({"params": params.to_dict(), "settings": st.to_dict(),
                       "samples_per_period": engine.samples_per_period,
                       "start": {k: v for k, v in dataclasses.asdict(start).items() if k != "cache"},
                       "version": ver}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def mass_continuation(params: SystemParameters, engine: MujocoEngine,
                      start: MassContinuationStart = MassContinuationStart(), *, progress: bool = False):
    """Reach ``params`` (its tip_mass and rod_mass) from the light-rod sustained state.

    Returns
    -------
    (EngineState, path, cache) : the settled state at the requested masses; the path taken (one dict per
    attempted step: rod_mass [kg], step [kg], settle [s], ok, ell_mean [m], reason); the cache file used
    or written (None without a cache).

    Raises
    ------
    MassContinuationFailed
        When a step of ``min_mass_step`` with the longest settle still loses the state.
    """
    from .state import load_engine_state, save_state

    target = params.rod_mass
    light, at = mass_path(params, start)
    cache_file = None
    if start.cache is not None:
        root = cache_dir() if start.cache == "auto" else Path(start.cache)
        cache_file = root / "mass-continuation" / f"{_cache_key(params, engine, start)}.npz"
        if cache_file.exists() and cache_file.with_suffix(".json").exists():
            st = load_engine_state(cache_file)
            meta = json.loads(cache_file.with_suffix(".json").read_text())
            path = meta.get("origin", {}).get("continuation_path", [])
            return dataclasses.replace(st, origin={**st.origin, "cache_hit": True}), path, str(cache_file)

    path: list = []
    # the light start settles twice as long: the chain leaves the reduced orbit's shape in its first periods
    res = engine.run(at(light), 2.0 * start.settle_seconds, OrbitStart(tip_offset=start.tip_offset))
    ok, ell, why = _settled(res, start.drift_tol)
    path.append({"rod_mass": light, "step": 0.0, "settle": 2.0 * start.settle_seconds, "ok": ok, "ell_mean": ell,
                 "reason": why})
    if not ok:
        raise MassContinuationFailed(f"mass continuation: the light rod ({light * 1e3:.1f} g) is not sustained "
                                     f"from the reduced orbit ({why})", path)
    good, rod = res.final_state, light
    step, settle = start.mass_step, start.settle_seconds
    while rod < target - 1e-12:
        nxt = min(target, rod + step)
        res = engine.run(at(nxt), settle, good)
        ok, ell, why = _settled(res, start.drift_tol)
        path.append({"rod_mass": nxt, "step": nxt - rod, "settle": settle, "ok": ok, "ell_mean": ell,
                     "reason": why})
        if progress:
            print(f"  mass continuation: rod {nxt * 1e3:6.2f} g  {'ok' if ok else 'lost'}  ell_mean {ell:.4f} m",
                  flush=True)
        if ok:
            good, rod = res.final_state, nxt
            continue
        step /= 2.0
        settle *= 2.0
        if step < start.min_mass_step - 1e-12:
            raise MassContinuationFailed(
                f"mass continuation lost the state at rod mass {nxt * 1e3:.2f} g (last good {rod * 1e3:.2f} g) "
                f"with steps down to {2 * step * 1e3:.2f} g", path)
    origin = {"start": "mass-continuation", "continuation_path": path, "cache_hit": False}
    good = dataclasses.replace(good, origin=origin)
    if cache_file is not None:
        save_state(good, cache_file)
    return good, path, None if cache_file is None else str(cache_file)
