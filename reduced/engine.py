"""One interface for both engines: :class:`Engine`, the starts it accepts, and the state it ends in.

An engine turns ``(params, duration, start)`` into a :class:`~reduced.results.SimulationResult` whose
``final_state`` (an :class:`EngineState`) the next run can start from. Sweeps, protocols and the
cross-check call only this interface, so they run unchanged on the reduced model
(:class:`ReducedEngine`) and on the MuJoCo chain (``mjsim.engine.MujocoEngine``, registered by the CLI;
this package never imports it).

Starts (all engines):

* :class:`OrbitStart` -- the reduced model's settled orbit: ``settle_periods`` periods from the
  asymptotic counter-phase start, plus ``phase_fraction`` of a period. Both engines start from the very
  same tip state, which matters: the reduced model's own island edges move by up to 0.15 Hz with the
  start's history (``benchmarks/paper_numbers.txt``).
* :class:`CounterphaseStart` -- the asymptotic counter-phase twin solution itself (the reduced CLI's
  historical default; the MuJoCo chain cannot start there at a large deflection).
* :class:`HoldStart` -- hold-and-release at ``ell_hold``.
* :class:`EngineState` -- continuation from a previous run's end (same or other engine: the tip state is
  engine-neutral; an engine's own ``payload`` carries everything else it needs).
* :class:`MassContinuationStart` -- reach the requested rod mass from the light-rod state (MuJoCo: settled steps;
  the reduced model: its orbit followed by Newton, :func:`reduced.floquet.mass_continuation_orbit`).

The drive is u_g = u_amp cos(omega t + phase0); a state records the clock ``time`` [s] and the drive
phase ``phase`` = (omega t + phase0) mod 2 pi [rad] at which it holds. When a run continues with another
frequency or amplitude, the engines keep the phase continuous (a whole-period end has phase 0, where
u_g = u_amp and u_g' = 0).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Optional, Protocol, Union, runtime_checkable

from .parameters import ParameterError, SystemParameters
from .results import SimulationResult

__all__ = ["Engine", "EngineState", "OrbitStart", "CounterphaseStart", "HoldStart", "MassContinuationStart", "mass_path",
           "Start", "ReducedEngine", "ORBIT_SETTLE_PERIODS", "START_NAMES", "start_from_name",
           "default_ell_hold", "injection_length", "orbit_tip_state", "orbit_start", "state_of", "start_info_of"]

#: Periods the reduced model settles from the counter-phase start before an :class:`OrbitStart` is taken:
#: with zeta = 0.005 the island's transient decays over ~1000-3000 periods (``reduced.analysis``).
ORBIT_SETTLE_PERIODS = 2000


@dataclass(frozen=True)
class EngineState:
    """The state at the end of a run, to start the next one from (engine-neutral part + payload).

    Attributes
    ----------
    engine : str
        Engine that produced it (``'reduced'``, ``'mujoco'``).
    time : float
        Clock at the state [s].
    phase : float
        Drive phase (omega t + phase0) mod 2 pi at the state [rad].
    x_tip, y_tip : float
        Tip position relative to the sleeve exit [m] (x lateral, y along the sleeve axis).
    vx_tip, vy_tip : float
        Tip velocity relative to the sleeve [m/s].
    params : SystemParameters
        The parameters of the run that ended here.
    payload : any
        The engine's full state (MuJoCo: integration state, model structure); None for the reduced engine,
        whose state is the tip state.
    origin : dict
        How the state was reached (start name, path, cache key, ...), carried into run metadata.
    """

    engine: str
    time: float
    phase: float
    x_tip: float
    y_tip: float
    vx_tip: float
    vy_tip: float
    params: SystemParameters
    payload: Any = None
    origin: dict = field(default_factory=dict, compare=False)

    def sleeve_jumped(self, du: float) -> "EngineState":
        """The state just after the sleeve jumped by ``-du`` [m] with the tip's absolute position kept (an
        amplitude step du = u_old - u_new at phase 0). A massless rod (no payload) follows at once:
        x_tip shifts by du. An engine with inertia carries its own state (payload) and lets its drive
        make the jump, so the state is returned unchanged."""
        if self.payload is not None:
            return self
        return dataclasses.replace(self, x_tip=self.x_tip + du)

    def header(self) -> dict:
        """JSON-ready description (no payload)."""
        return {"engine": self.engine, "time": self.time, "phase": self.phase, "x_tip": self.x_tip,
                "y_tip": self.y_tip, "vx_tip": self.vx_tip, "vy_tip": self.vy_tip,
                "params": self.params.to_dict(), "origin": self.origin}


@dataclass(frozen=True)
class OrbitStart:
    """Start on the reduced model's settled orbit (paper lumping unless ``params.lumping`` says otherwise).

    Parameters
    ----------
    settle_periods : int
        Periods integrated from the asymptotic counter-phase start.
    phase_fraction : float
        Extra fraction of a period: 0.25 puts the start where the rod is nearly straight and fastest (at a
        whole period the exit curvature can exceed the MuJoCo flare's 1/R).
    tip_offset : float
        Lateral offset added to the tip [m]: k * 1e-9 m gives an ensemble of rounding-level perturbed starts.
    """

    settle_periods: int = ORBIT_SETTLE_PERIODS
    phase_fraction: float = 0.25
    tip_offset: float = 0.0
    name: str = field(default="orbit", init=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.settle_periods, int) and self.settle_periods >= 0):
            raise ParameterError(f"settle_periods = {self.settle_periods!r} must be an integer >= 0")
        if not (0.0 <= self.phase_fraction < 1.0):
            raise ParameterError(f"phase_fraction = {self.phase_fraction!r} must lie in [0, 1)")
        if not (math.isfinite(self.tip_offset) and abs(self.tip_offset) < 1e-3):
            raise ParameterError(f"tip_offset = {self.tip_offset!r} m must be finite and below 1 mm")


@dataclass(frozen=True)
class CounterphaseStart:
    """Start at rest on the asymptotic counter-phase twin solution (paper, Eq. twin2) at phase 0."""

    tip_offset: float = 0.0
    name: str = field(default="counterphase", init=False)


@dataclass(frozen=True)
class HoldStart:
    """Hold the external length at ``ell_hold`` [m] (default: ell_m^-, capped at 0.9 L) while the sleeve
    drives, then release at a whole period. The reduced engine takes the held cantilever's exact steady
    state; MuJoCo holds its chain dynamically for ``hold_time`` [s]."""

    ell_hold: Optional[float] = None
    hold_time: float = 4.0
    name: str = field(default="hold", init=False)

    def __post_init__(self) -> None:
        if self.ell_hold is not None and not (math.isfinite(self.ell_hold) and self.ell_hold > 0):
            raise ParameterError(f"ell_hold = {self.ell_hold!r} m must be > 0")
        if not (math.isfinite(self.hold_time) and self.hold_time >= 0):
            raise ParameterError(f"hold_time = {self.hold_time!r} s must be >= 0")


@dataclass(frozen=True)
class MassContinuationStart:
    """Reach the requested rod mass by continuation from the light-rod sustained state.

    The run starts at ``light_rod_mass`` [kg] of rod (the tip carrying the rest of m_L + gamma L) on the
    reduced orbit, and moves mass from the tip to the rod in steps of at most ``mass_step`` [kg], each
    settled ``settle_seconds`` [s] (the light start twice that); a step that loses the state is retried from
    the last good state with half the increment and twice the settle, down to ``min_mass_step``. A step counts as settled when
    it stays sustained and its ell_mean moves by less than ``drift_tol`` (relative) between its last two
    windows of whole periods (``mjsim.engine.DRIFT_TOL``). ``cache`` (a directory, 'auto' for
    ``$SLEEVE_CACHE`` or ``~/.cache/sliding-sleeve``, or None) keeps the final state keyed by every
    parameter that shapes it. That is the chain's continuation (``mjsim.engine.mass_continuation``); the
    reduced model follows its orbit over the same path by Newton in the same steps and halvings
    (:func:`reduced.floquet.mass_continuation_orbit`: no settling, drift check or cache; the orbit reached
    must be stable). ``tip_offset`` [m] (below 1 mm) perturbs the chain's light start, and the reduced
    model's final orbit (Newton would remove an offset of the light one).
    """

    light_rod_mass: float = 0.002
    mass_step: float = 0.010
    min_mass_step: float = 0.0025
    settle_seconds: float = 5.0
    tip_offset: float = 0.0
    cache: Optional[str] = "auto"
    drift_tol: float = 0.05
    name: str = field(default="mass-continuation", init=False)

    def __post_init__(self) -> None:
        for n in ("light_rod_mass", "mass_step", "min_mass_step", "settle_seconds", "drift_tol"):
            v = getattr(self, n)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{n} = {v!r} must be > 0")
        if not (math.isfinite(self.tip_offset) and abs(self.tip_offset) < 1e-3):
            raise ParameterError(f"tip_offset = {self.tip_offset!r} m must be finite and below 1 mm")
        if self.min_mass_step > self.mass_step:
            raise ParameterError(f"min_mass_step = {self.min_mass_step} kg must be <= mass_step = {self.mass_step} kg")


def mass_path(params: SystemParameters, start: MassContinuationStart):
    """The path of a mass continuation to ``params``, for both engines: (light [kg], at), the first rod mass
    (``start.light_rod_mass``, or the target's rod if lighter) and ``at(rod)``, ``params`` with ``rod`` of
    rod and the tip carrying the rest of m_L + gamma L. ParameterError when the light rod leaves no tip."""
    total = params.tip_mass + params.rod_mass
    light = min(start.light_rod_mass, params.rod_mass)
    if total - light <= 0:
        raise ParameterError(f"light_rod_mass = {light} kg leaves no tip mass (m_L + gamma L = {total} kg)")

    def at(rod: float) -> SystemParameters:
        return params.replace(tip_mass=total - rod, rod_mass=rod)

    return light, at


Start = Union[OrbitStart, CounterphaseStart, HoldStart, MassContinuationStart, EngineState]

#: Start names accepted on the command line (a path to a saved state is the fifth form).
START_NAMES = ("orbit", "counterphase", "hold", "mass-continuation")


def start_from_name(name: str, *, ell_hold: Optional[float] = None, tip_offset: float = 0.0) -> Start:
    """The start object for a command-line name (a saved-state path is handled by the engine's loader)."""
    if name == "orbit":
        return OrbitStart(tip_offset=tip_offset)
    if name == "counterphase":
        return CounterphaseStart(tip_offset=tip_offset)
    if name == "hold":
        return HoldStart(ell_hold=ell_hold)
    if name == "mass-continuation":
        return MassContinuationStart(tip_offset=tip_offset)
    raise ParameterError(f"start = {name!r} is not one of {START_NAMES} (or a saved-state file)")


@runtime_checkable
class Engine(Protocol):
    """What sweeps, protocols and the cross-check need from an engine."""

    name: str
    default_start: Start

    def run(self, params: SystemParameters, duration: float, start: Optional[Start] = None, *,
            whole_periods: bool = False) -> SimulationResult:
        """Simulate ``duration`` seconds from ``start`` (None: ``default_start``); the result's
        ``final_state`` is an :class:`EngineState`. ``whole_periods``: extend the run by less than a
        period so that it ends at drive phase 0 (u_g = u_amp, u_g' = 0), where sweeps and protocols
        change the frequency or the amplitude."""
        ...

    def describe(self) -> dict:
        """The engine's numerics, for metadata and reports."""
        ...


def default_ell_hold(params: SystemParameters) -> float:
    """External length held by a hold-and-release start when none is given: the asymptotic counter-phase
    ell_m^-, capped at 0.9 L [m] (both engines)."""
    from .asymptotics import asymptotics

    a = asymptotics(params.mass, params.bending_stiffness, params.freq, params.u_amp, params.weight_gravity)
    return float(min(a.ell_m_minus, 0.9 * params.rod_length))


def injection_length(ds: float = 0.0) -> float:
    """External length below which a run counts as injected [m]: 1 cm (the paper's ell -> 0, where the
    force ~ B/ell^2 is singular), and for a chain of segments ds at least 2 ds (two segments outside are
    the least that can bend)."""
    from .dynamics import INJECTION_LENGTH

    return max(INJECTION_LENGTH, 2.0 * ds)


def orbit_start(params: SystemParameters, start: OrbitStart):
    """(TipInitialState, start metadata) of an :class:`OrbitStart`, for every engine; ParameterError
    when the reduced model has no sustained orbit there (try a hold-and-release start)."""
    ini, res = orbit_tip_state(params, start)
    if ini is None:
        raise ParameterError(f"start = 'orbit': the reduced model is {res.outcome} within {start.settle_periods} "
                             f"periods at freq = {params.freq} Hz, u_amp = {params.u_amp} m; no orbit to start on "
                             "(try 'hold')")
    return ini, {"start": "orbit", "settle_periods": start.settle_periods, "tip_offset": start.tip_offset}


def orbit_tip_state(params: SystemParameters, start: OrbitStart):
    """(TipInitialState or None, SimulationResult of the settling run) for an :class:`OrbitStart`."""
    from . import dynamics

    res = dynamics.simulate(params, (start.settle_periods + start.phase_fraction) * params.period)
    if res.outcome != "sustained":
        return None, res
    st = dynamics.final_state(res)
    if start.tip_offset:
        st = dynamics.TipInitialState(st.x + start.tip_offset, st.y, st.vx, st.vy, st.phase)
    return st, res


@dataclass(frozen=True)
class ReducedEngine:
    """The paper's reduced model through :func:`reduced.dynamics.simulate`.

    Parameters
    ----------
    steps_per_period : int
        RK4 steps per drive period.
    samples_per_period : int
        Output samples per period (must divide ``steps_per_period``).
    detent : reduced.detent.Detent, optional
        The cell detent of a chain's exit (an extension of the paper's model; default none).
    flare : reduced.flare.Flare, optional
        A curved exit that the rod wraps (the MuJoCo guide's flare; an extension; default none, the
        paper's sharp exit).
    """

    steps_per_period: int = 100
    samples_per_period: int = 100
    detent: Optional[Any] = None
    flare: Optional[Any] = None
    name: str = field(default="reduced", init=False)

    @property
    def default_start(self) -> Start:
        """The asymptotic counter-phase start (the reduced model's own; the cross-check passes
        :class:`OrbitStart` to both engines instead)."""
        return CounterphaseStart()

    def describe(self) -> dict:
        d = {"engine": self.name, "steps_per_period": self.steps_per_period,
             "samples_per_period": self.samples_per_period}
        if self.detent is not None:
            d["detent"] = {"ds": self.detent.ds, "psi": self.detent.psi, "scale": self.detent.scale}
        if self.flare is not None:
            d["flare"] = {"radius": self.flare.radius, "height": self.flare.height}
        return d

    def initial(self, params: SystemParameters, start: Optional[Start]):
        """(TipInitialState, t_start [s], start metadata) for ``start``."""
        from . import dynamics

        if start is None:
            start = self.default_start
        if isinstance(start, EngineState):
            ini = dynamics.TipInitialState(start.x_tip, start.y_tip, start.vx_tip, start.vy_tip, start.phase)
            return ini, start.time, start_info_of(start)
        if isinstance(start, OrbitStart):
            ini, info = orbit_start(params, start)
            return ini, 0.0, info
        if isinstance(start, CounterphaseStart):
            ini = dynamics.counterphase_initial_state(params)
            if start.tip_offset:
                ini = dynamics.TipInitialState(ini.x + start.tip_offset, ini.y, ini.vx, ini.vy, ini.phase)
            return ini, 0.0, {"start": "counterphase", "tip_offset": start.tip_offset}
        if isinstance(start, HoldStart):
            ell = start.ell_hold if start.ell_hold is not None else default_ell_hold(params)
            return dynamics.hold_and_release(params, ell), 0.0, {"start": "hold", "ell_hold": ell}
        if isinstance(start, MassContinuationStart):
            from .floquet import mass_continuation_orbit
            orbit, path = mass_continuation_orbit(params, start, steps_per_period=self.steps_per_period,
                                                  detent=self.detent, flare=self.flare)
            z = orbit.state
            ini = dynamics.TipInitialState(z[0] + start.tip_offset, z[1], z[2], z[3], 0.0)
            return ini, 0.0, {"start": "mass-continuation", "tip_offset": start.tip_offset,
                              "continuation_path": path, "max_multiplier": float(abs(orbit.multipliers[0]))}
        raise ParameterError(f"start = {start!r} is not a start this engine knows")

    def run(self, params: SystemParameters, duration: float, start: Optional[Start] = None, *,
            whole_periods: bool = False) -> SimulationResult:
        from . import dynamics

        ini, t0, info = self.initial(params, start)
        if whole_periods:
            duration += _to_phase_zero(ini.phase + params.omega * duration) / params.omega
        res = dynamics.simulate(params, duration, ini, steps_per_period=self.steps_per_period,
                                samples_per_period=self.samples_per_period, t_start=t0, detent=self.detent,
                                flare=self.flare)
        res.metadata["start"] = info.get("start")
        res.metadata["start_info"] = info
        res.final_state = state_of(res)
        return res


def start_info_of(state: EngineState) -> dict:
    """Run metadata for a start from ``state``: 'state', and where the state came from (its origin's
    scalar entries, prefixed ``state_``)."""
    info = {"start": "state", "state_engine": state.engine, "state_time": state.time}
    info.update({f"state_{k}": v for k, v in state.origin.items()
                 if isinstance(v, (int, float, str, bool)) or v is None})
    return info


def _to_phase_zero(phase: float) -> float:
    """Phase still to run [rad] from ``phase`` to the next multiple of 2 pi (0 within rounding)."""
    rest = (-phase) % (2.0 * math.pi)
    return 0.0 if rest < 1e-9 or rest > 2.0 * math.pi - 1e-9 else rest


def state_of(res: SimulationResult) -> EngineState:
    """The :class:`EngineState` at the end of a reduced-engine result."""
    fs = res.metadata["final_state"]
    t_end = float(res.t[-1]) if res.t_event is None else float(res.t_event)
    return EngineState("reduced", t_end, fs["phase"], fs["x"], fs["y"], fs["vx"], fs["vy"], res.params)
