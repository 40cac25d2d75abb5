"""The run driver: :func:`run_mujoco` simulates the MuJoCo rod from a start and records the paper's observables.

Starts: (a) ``'reduced'`` a reduced-model tip state (shape and velocities from the exact elastica, by
default the settled reduced orbit at a quarter period), (b) ``'hold'`` hold-and-release, (c) a saved
state (:func:`mjsim.state.save_state`, a file or in memory). ``'auto'`` = (a) where the reduced model is
sustained, else (b). The pieces live in :mod:`mjsim.simulation` (stepping, guards, observables),
:mod:`mjsim.starts`, :mod:`mjsim.root` and :mod:`mjsim.state`; they are re-exported here.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional, Union

import mujoco
import numpy as np

from reduced import elastica
from reduced.engine import default_ell_hold, injection_length
from reduced.parameters import SystemParameters
from reduced.results import SimulationResult
from .builder import ModelSettings, build_model
from .root import ROOT_RELEASE_AHEAD, root_for, shorten_root
from .simulation import PENETRATION_LIMIT, Simulation
from .starts import SAMPLES_PER_PERIOD, reduced_orbit_state, run_settings, start_ell, trimmed_step
from .state import engine_state, load_engine_state, load_state, save_state

__all__ = ["Simulation", "RunSettings", "run_mujoco", "reduced_orbit_state", "save_state", "load_state", "root_for",
           "load_engine_state", "engine_state", "shorten_root", "start_ell", "run_settings", "PENETRATION_LIMIT"]


#: Seconds after a start from a reduced-model state during which the penetration guard allows
#: START_GRACE_LIMIT * H: the start's overlap with the flare (measured 0.53 mm at 1.5 Hz, ell = 0.59 m, in
#: the first step) is pushed out within a few steps; 10 ms is 100 steps at h = 1e-4 s.
START_GRACE = 0.01
#: Penetration allowed during the start grace [fraction of H]: below a node radius, so nothing tunnels.
START_GRACE_LIMIT = 0.5


@dataclass(frozen=True)
class RunSettings:
    """How a run is sampled and stopped.

    Parameters
    ----------
    samples_per_period : int
        Observables per drive period (the step is adjusted so that a period is a whole number of steps).
    injection_length : float or None
        ell [m] below which the run ends as injected; None = max(INJECTION_LENGTH, 2 ds).
    penetration_limit : float
        Largest node penetration into the guide [fraction of H] before the run ends as diverged.
    """

    samples_per_period: int = SAMPLES_PER_PERIOD
    injection_length: Optional[float] = None
    penetration_limit: float = PENETRATION_LIMIT

    def __post_init__(self) -> None:
        if not (isinstance(self.samples_per_period, (int, np.integer)) and 1 <= self.samples_per_period <= 10000):
            raise ValueError(f"samples_per_period = {self.samples_per_period!r} is outside [1, 10000]")
        if not (0.0 < self.penetration_limit <= 1.0):
            raise ValueError(f"penetration_limit = {self.penetration_limit!r} is outside (0, 1] (fraction of H)")


def _versions() -> dict:
    from reduced.dynamics import _versions as reduced_versions
    return {**reduced_versions(), "mujoco": mujoco.__version__}


def run_mujoco(params: SystemParameters, duration: float, start: Union[str, Path] = "auto", *,
               n_segments: int = 80, timestep: float = 1e-4, samples_per_period: int = SAMPLES_PER_PERIOD,
               settings: Optional[ModelSettings] = None, run: RunSettings = RunSettings(),
               initial=None, ell_hold: Optional[float] = None, hold_time: float = 4.0,
               settle_periods: int = 2000, state_out: Optional[Path] = None,
               model_out: Optional[Path] = None, progress: bool = False,
               sample_callback=None, saved: Optional[dict] = None,
               whole_periods: bool = False) -> SimulationResult:
    """Simulate the MuJoCo rod for ``duration`` seconds of the drive u_g = u_amp cos(2 pi freq t + phase).

    Parameters
    ----------
    params : SystemParameters
    duration : float
        Simulated time after the start (after the hold for ``start='hold'``) [s], > 0.
    start : {'auto', 'reduced', 'hold'} or path
        'reduced': start (a), on the reduced model's settled orbit (or on ``initial``, a
        ``reduced.dynamics.TipInitialState``); 'hold': start (b), hold ell = ``ell_hold`` for ``hold_time``
        seconds while the sleeve drives, then release at a whole period; a path: start (c), a state saved by
        :func:`save_state` (its model structure, with the physics of ``params``: continuation in a
        parameter); 'auto': (a) if the reduced model is sustained for these parameters, else (b).
    n_segments, timestep : int, float
        N and the MuJoCo step h [s] (ignored if ``settings`` is given); h is shortened so that a drive period
        is a whole number of samples and steps.
    samples_per_period : int
        Output samples per period.
    ell_hold : float, optional
        External length held in start (b) [m]; default: the asymptotic counter-phase ell_m^-, capped at 0.9 L.
    state_out : path, optional
        Save the final state here (to continue with start (c)).
    model_out : path, optional
        Write the compiled MJCF used by the run.
    sample_callback : callable(Simulation), optional
        Called at every output sample (after ``mj_forward``), e.g. to render frames (:mod:`mjsim.render`).
    saved : dict, optional
        A state as :func:`load_state` returns it (or an :class:`~reduced.engine.EngineState`'s MuJoCo
        payload), used as start (c) without a file; ``start`` is then ignored.
    whole_periods : bool
        Extend the run (by less than a period) so it ends at drive phase 0 (u_g = u_amp, u_g' = 0), where
        sweeps and protocols change the frequency or amplitude.

    Returns
    -------
    SimulationResult
        engine 'mujoco'; ``extra``: tracking_error, vx_tip, vy_tip, moment (exit bending moment M [N m]),
        axial_contact_force (measured configurational force: guide contact forces on the rod along the
        sleeve axis [N]), eshelby_from_moment (M^2/(2B) [N]), lateral_contact_force [N],
        exit_contact_height [m] (highest loaded guide contact above the flare vertex; nan if none),
        max_penetration [m], energy [J]; ``metadata``: wall_time, sim_time, n_segments, timestep, start, ...; ``final_state``:
        an :class:`~reduced.engine.EngineState` whose payload is the full MuJoCo state.
    """
    if not (isinstance(duration, (int, float)) and duration > 0 and math.isfinite(duration)):
        raise ValueError(f"duration = {duration!r} must be a positive number of seconds")
    if not (isinstance(samples_per_period, (int, np.integer)) and 1 <= samples_per_period <= 10000):
        raise ValueError(f"samples_per_period = {samples_per_period!r} is outside the allowed range [1, 10000]")
    # the same output cap as the reduced engine (a MuJoCo sample row holds ~20 observables)
    from reduced.dynamics import _check_duration
    _check_duration(duration, params.freq, int(samples_per_period))
    if saved is None and isinstance(start, str) and start not in ("auto", "reduced", "hold") \
            and not Path(start).exists():
        raise ValueError(f"start = {start!r} is neither 'auto', 'reduced', 'hold' nor an existing state file")
    if start == "hold" and not (math.isfinite(hold_time) and hold_time >= 0):
        raise ValueError(f"hold_time = {hold_time!r} s must be >= 0")
    if settings is None:
        settings = ModelSettings(n_segments=n_segments, timestep=timestep)
    spp = int(samples_per_period)
    nominal_h = settings.timestep      # the requested step, before trimming to whole samples per period
    steps_per_sample, h = trimmed_step(params, settings.timestep, spp)
    settings = settings.replace(timestep=h)
    start_info: dict = {}
    if saved is not None:
        start_used = "saved"
        start_info["file"] = saved.get("file")
    elif isinstance(start, Path) or (isinstance(start, str) and start not in ("auto", "reduced", "hold")):
        saved = load_state(start)
        start_used = "saved"
        start_info["file"] = str(start)
    elif start == "auto":
        if initial is None:
            initial, red = reduced_orbit_state(params, settle_periods)
            start_info["reduced_outcome"] = red.outcome
        start_used = "reduced" if initial is not None else "hold"
    else:
        start_used = start
        if start == "reduced" and initial is None:
            initial, red = reduced_orbit_state(params, settle_periods)
            if initial is None:
                raise ValueError(f"start = 'reduced' but the reduced model is {red.outcome} for these parameters")

    wall0 = time.perf_counter()
    if start_used == "saved":
        # the saved state fixes the model's structure (N, root, guide, ell0); the physics is ``params``,
        # so a state can be carried over to a rebuilt model with other masses (continuation)
        # trim the requested step (not the saved, already trimmed one: continuation would shrink it)
        steps_per_sample, h = trimmed_step(params, nominal_h, spp)
        built = build_model(params, saved["settings"].replace(timestep=h), ell=saved["ell0"])
        sim = Simulation(built, 0.0)
        sim.set_state(saved["state"])
        # keep the drive continuous when the frequency changes (continuation in freq): the new clock
        # starts where the new drive has the old drive's phase, omega' t' = omega t + phase
        old = saved["params"]
        if old.freq != params.freq or saved["phase"] != 0.0:
            sim.d.time = (old.omega * saved["time"] + saved["phase"]) / params.omega
        # (same drive: the saved clock is kept bit for bit; the runs are sensitive to 1-ulp changes)
        start_info.update({"saved_time": saved["time"], "saved_freq": old.freq})
    elif start_used == "reduced":
        ell_a = elastica.tip_state(initial.x, initial.y, params.bending_stiffness).ell
        settings = root_for(settings, params, ell_a)
        built = build_model(params, settings, ell=ell_a)
        sim = Simulation(built, 0.0)
        sim.set_reduced_state(initial.x, initial.y, initial.vx, initial.vy,
                              t_start=(initial.phase % (2 * math.pi)) / params.omega)
        start_info.update({"x_tip": initial.x, "y_tip": initial.y, "vx_tip": initial.vx, "vy_tip": initial.vy,
                           "phase": initial.phase, "ell": ell_a})
    else:
        if ell_hold is None:
            ell_hold = default_ell_hold(params)
        settings = root_for(settings, params, ell_hold)
        built = build_model(params, settings, ell=ell_hold)
        sim = Simulation(built, 0.0)
        sim._pen_limit = run.penetration_limit * params.rod_thickness   # the hold is guarded alike
        mujoco.mj_resetData(sim.m, sim.d)
        sim.d.qpos[built.sleeve_qpos] = params.u_amp
        sim.d.eq_active[built.hold_equality] = 1
        mujoco.mj_forward(sim.m, sim.d)
        n_hold = int(round(hold_time / params.period)) * spp * steps_per_sample
        ok = sim.step(n_hold)
        sim.d.eq_active[built.hold_equality] = 0
        start_info.update({"ell_hold": ell_hold, "hold_time": n_hold * h, "hold_ok": ok})
    sim._pen_limit = run.penetration_limit * params.rod_thickness
    sim.chunk = steps_per_sample          # the oscillator drive runs one output sample per mj_step call
    if start_used == "reduced":
        # the chain is put on the elastica clamped vertically at the vertex; where the elastica's exit
        # curvature exceeds the flare's 1/R_f (long ell, low f) its first nodes start up to ~H/4 inside the
        # flare and the first steps push them out: allow that overlap, then guard as usual
        sim.start_grace(START_GRACE, START_GRACE_LIMIT * params.rod_thickness)
    if model_out is not None:
        Path(model_out).parent.mkdir(parents=True, exist_ok=True)
        Path(model_out).write_text(built.xml())

    ds = built.ds          # from the built model: a saved start keeps its own N whatever n_segments says
    inj = run.injection_length if run.injection_length is not None else injection_length(ds)
    ejl = built.ell_cap
    root_history = [(0.0, int(built.settings.rigid_root_segments))]
    n_samples = int(math.ceil(duration / (steps_per_sample * h) - 1e-9))
    t0 = sim.d.time
    if whole_periods:
        # starts and saved states lie on the sample grid of the drive phase: round up to phase 0
        k_now = int(round(((params.omega * t0 + sim.phase) % (2 * math.pi)) / (2 * math.pi / spp)))
        n_samples += (spp - (k_now + n_samples) % spp) % spp
    rows = []
    mujoco.mj_forward(sim.m, sim.d)
    rows.append(sim.observe())
    if sample_callback is not None:
        sample_callback(sim)
    outcome, message, t_event = "sustained", "sustained: the rod stayed suspended for the whole run", None
    report_every = max(1, n_samples // 20)
    for k in range(n_samples):
        ok = sim.step(steps_per_sample) if sim.failure is None else False
        if ok:
            sim.failure = sim.tunnelled()
            ok = sim.failure is None
        if not ok:
            outcome, message, t_event = "diverged", sim.failure, sim.d.time
            break
        mujoco.mj_forward(sim.m, sim.d)
        obs = sim.observe()
        rows.append(obs)
        if sample_callback is not None:
            sample_callback(sim)
        if obs["ell"] > ejl - ROOT_RELEASE_AHEAD and built.settings.root_inner_length is not None \
                and built.settings.rigid_root_segments > 1:
            # the rod climbs toward the rigid root's top: give the root's top segments back to the chain
            sim = shorten_root(sim, obs["ell"] + max(built.settings.root_inner_length, 2 * ROOT_RELEASE_AHEAD))
            if sim.built is not built:
                built = sim.built
                ejl = built.ell_cap
                root_history.append((float(sim.d.time - t0), int(built.settings.rigid_root_segments)))
        if obs["ell"] < inj:
            outcome, t_event = "injected", sim.d.time
            message = f"injected: external length fell below {inj:.4g} m"
            break
        if obs["ell"] > ejl:
            t_event = sim.d.time
            if built.settings.rigid_root_segments > 1:   # a model limit, not the rod leaving the sleeve
                outcome = "diverged"
                message = (f"diverged: the rigid root reached the exit (ell > L - n_root ds - sigma ds_exit = {ejl:.4g} m); "
                           "rebuild with a shorter ModelSettings.rigid_root_segments")
            else:
                outcome = "ejected"
                message = f"ejected: external length exceeded L - ds = {ejl:.4g} m"
            break
        if progress and k % report_every == 0:
            print(f"  t = {sim.d.time - t0:8.3f} s  ell = {obs['ell']:.5f} m  wall = {time.perf_counter() - wall0:.1f} s",
                  flush=True)
    wall = time.perf_counter() - wall0
    if state_out is not None:
        save_state(sim, state_out)
    mujoco.mj_forward(sim.m, sim.d)
    final = engine_state(sim, origin={"start": start_used, **{k: v for k, v in start_info.items()
                                                             if isinstance(v, (str, int, float))}})
    cols = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    t = cols.pop("t")
    main = {k: cols.pop(k) for k in ("ell", "theta_tip", "x_tip", "y_tip", "u_sleeve")}
    meta = {
        "wall_time": wall, "sim_time": float(sim.d.time - t0), "n_segments": built.settings.n_segments,
        "timestep": h, "start": start_used, "start_info": start_info, "ds": built.ds,
        "integrator": built.settings.integrator, "solver": built.settings.solver,
        "hinge_damping": built.settings.hinge_damping, "guide": asdict(built.settings.guide),
        "injection_length": inj, "samples_per_period": spp, "phase": sim.phase,
        "mujoco_version": mujoco.__version__, "versions": _versions(), "damper": "xfrc_applied -c(ell) v_tip, c = 2 zeta sqrt(3 m B / ell^3)",
        "max_penetration": sim.max_penetration,
        "start_grace": [START_GRACE, START_GRACE_LIMIT] if start_used == "reduced" else None,
        "rigid_root_segments": built.settings.rigid_root_segments,
        "rigid_root_history": root_history,   # (t - t_start [s], n_root) at the start and at each release
        "ell_cap": built.ell_cap, "hinge_shift": built.settings.hinge_shift,
        "fine_band": built.settings.fine_band, "fine_factor": built.settings.fine_factor,
    }
    if built.settings.fine_band is not None:
        # a graded chain is fine only while the exit is in its band: how often it was not
        lo, hi = built.settings.fine_band
        meta["outside_band_fraction"] = float(np.mean((main["ell"] < lo) | (main["ell"] > hi)))
    return SimulationResult(t=t, **main, outcome=outcome, message=message, params=params, engine="mujoco",
                            t_event=None if t_event is None else float(t_event), extra=cols, metadata=meta,
                            final_state=final)
