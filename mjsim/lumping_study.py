"""`sleeve lumping`: which Delta m rule does the chain, with its real distributed mass, support?

The paper lumps the rod's mass into the tip, m = m_L + Delta m with Delta m = gamma L. The MuJoCo chain
carries the mass where it is. Over a grid of rod masses gamma L, tip masses m_L, amplitudes bar u_g and
frequencies inside each configuration's island, this study runs

* the chain from the mass-continuation start (:func:`mjsim.engine.mass_continuation`, the light rod's
  sustained state with mass moved from the tip into the rod), ``height_seconds`` s, ell statistics over
  the last ``average_periods`` periods;
* the reduced model under each rule of ``rules`` (``none``: Delta m = 0; ``paper``: gamma L;
  ``rayleigh``: 33/140 gamma ell laterally; ``elastica``: the rod's inertia on the elastica's shape) from its
  settled orbit;
* per chain row, the uniform Delta m with which the reduced model reproduces the chain's ell_mean
  (:func:`reduced.fit.best_fit_delta_mass`) and the reduced curve ell_mean(Delta m) at ``fit_samples``
  gamma L, from which the report also fits the chain's ell_mean corrected for the light-rod bias (the
  chain's ell_mean over the reduced model's at gamma L = 2 g, same m_L, f, u): that bias (~+0.7-0.9 %,
  mostly the flare wrap and the integrator's damping, :func:`mjsim.crosscheck.error_budget`) has nothing
  to do with the rod's mass, yet a raw fit converts it into a smaller Delta m, since ell ~ m^(-1/3);
* the island's edges by protocol (ii) from the middle frequency of each amplitude: the reduced model
  under every rule for every configuration, the chain for the configurations in ``mujoco_edges``;
* the chain at 2N for the configurations in ``ds_check`` (the rows' convergence column).

The chain's tip damper uses the ``paper`` lateral mass m_L + gamma L in its c(ell) (the parameters of
every chain row carry ``lumping='paper'``), as in the cross-check; the rules get the same damper unless
``rule_damper='rule'``. The uniform-Delta-m fits keep the tip model's own damper, m_L + Delta m.

Tasks go through :func:`reduced.execution.run_tasks` (resumable store, local processes or Dask);
:func:`write_lumping_report` writes ``report.md``, ``lumping.json`` and the figures.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from reduced.engine import MassContinuationStart, OrbitStart, ReducedEngine
from reduced.ensemble import distribution
from reduced.execution import Task, run_or_read
from reduced.io import write_json, write_text_atomic
from reduced.parameters import (LUMPING_RULES, RAYLEIGH_FACTOR, ParameterError, SystemParameters, check_rule_damper,
                               get_preset, require_positive, study_damper_mass)
from reduced.sweep import critical_of, end_of

from .crosscheck import PERTURBATION, CrosscheckConfig
from .engine import MujocoEngine
from .report import damper_note

__all__ = ["LumpingConfig", "run_lumping", "lumping_tasks", "write_lumping_report", "mujoco_cell", "reduced_cell"]


#: the edge tables' name for the chain at the cross-check's converged numerics (``converged_edge_members``)
CONVERGED_WHO = "mujoco_converged"


@dataclass(frozen=True)
class LumpingConfig:
    """The grid and numerics of ``sleeve lumping`` (SI units).

    Parameters
    ----------
    tip_masses : tuple of float
        m_L [kg] (the paper's 130 and 303 g).
    rod_masses : tuple of float
        gamma L [kg]; default 2 g (the light-rod limit) and 0.25, 0.5, 1, 2 x the rig's 67 g.
    u_amps : tuple of float
        bar u_g [m] (the paper's experimental 5 and 3.5 mm).
    freqs : tuple of tuples of float
        bar f [Hz], one tuple per entry of ``u_amps``; inside the islands of both engines (the reduced
        model's orbits exist over about 1.5-3.25 Hz at 5 mm and 2.0-4.0 Hz at 3.5 mm for these masses;
        the chain's light-rod island at 5 mm is about 1.45-2.95 Hz).
    rules : tuple of str
        Reduced-model lumping rules compared with the chain.
    rule_damper : {'paper', 'rule'}
        The rules' tip damper (``SystemParameters.damper_mass``): 'paper' (default) the chain's,
        m_c = m_L + gamma L, so the rules differ from the chain only in inertia and weight; 'rule' each
        rule's own lateral mass (stores written before this option; see ``mjsim.crosscheck``).
    height_seconds, average_periods : float, int
        Length of every height run [s] and its averaging window [periods].
    n_segments, timestep : int, float
        The chain's N and h [s].
    mass_step, mass_settle_seconds, mass_drift_tol, light_rod_mass : float
        The mass continuation's largest step [kg], settle per step [s], drift tolerance [-] and start [kg].
    ds_check : tuple of (m_L, gamma L)
        Configurations rerun at 2N at the middle frequency of the first amplitude.
    reduced_edges : bool
        Protocol (ii) edges of the reduced model under every rule, every configuration.
    mujoco_edges : tuple of (m_L, gamma L, u)
        Configurations whose chain edges are measured (one member per direction: ~300-500 simulated s each).
    converged_edge_members : int
        Chain members per direction for each of ``mujoco_edges`` at the cross-check's converged numerics (the
        graded chain, 5 mm where the rod passes the exit over ell = 0.28-0.75 m, h = 5e-5 s:
        ``mjsim.crosscheck.CONVERGED_*``), their mass continuations starting 1e-9 m apart at the tip
        (default 0: none; each member is a mass continuation and a protocol, 20-40 min on one core, as the
        cross-check's protocol members).
    freq_step, step_seconds, hold_seconds, freq_up_stop, freq_down_stop : float
        Protocol (ii) [Hz, s, s, Hz, Hz].
    fit_samples : tuple of float
        Delta m / gamma L at which each chain row's reduced curve ell_mean(Delta m) is sampled.
    system : str
        Preset giving B, L, the cross-section and g.
    zeta : float
        Tip damping ratio [-].
    """

    tip_masses: tuple = (0.130, 0.303)
    rod_masses: tuple = (0.002, 0.01675, 0.0335, 0.067, 0.134)
    u_amps: tuple = (0.005, 0.0035)
    freqs: tuple = ((2.0, 2.3, 2.6), (2.5, 2.8, 3.1))
    rules: tuple = ("none", "paper", "rayleigh", "elastica")
    rule_damper: str = "paper"
    height_seconds: float = 30.0
    average_periods: int = 40
    n_segments: int = 80
    timestep: float = 1e-4
    mass_step: float = 0.010
    mass_settle_seconds: float = 5.0
    mass_drift_tol: float = 0.05
    light_rod_mass: float = 0.002
    ds_check: tuple = ((0.130, 0.067), (0.303, 0.067))
    reduced_edges: bool = True
    mujoco_edges: tuple = ((0.130, 0.067, 0.005), (0.303, 0.067, 0.005))
    converged_edge_members: int = 0
    freq_step: float = 0.05
    step_seconds: float = 15.0
    hold_seconds: float = 60.0
    freq_up_stop: float = 4.5
    freq_down_stop: float = 0.8
    fit_samples: tuple = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5)
    system: str = "exp130"
    zeta: float = 0.005

    def __post_init__(self) -> None:
        require_positive(self, ("height_seconds", "timestep", "mass_step", "mass_settle_seconds", "mass_drift_tol",
                                "light_rod_mass", "freq_step", "step_seconds", "hold_seconds"))
        check_rule_damper(self.rule_damper)
        if not self.tip_masses or not self.rod_masses or not self.u_amps:
            raise ParameterError("tip_masses, rod_masses and u_amps must each name at least one value")
        for name in ("tip_masses", "rod_masses", "u_amps"):
            bad = [v for v in getattr(self, name) if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0)]
            if bad:
                raise ParameterError(f"{name}: {bad[0]!r} must be > 0")
        for v in self.u_amps:
            if v > 0.02:
                raise ParameterError(f"u_amps: {v} m is outside (0, 0.02] m (the rig reaches 10 mm)")
        if len(self.freqs) != len(self.u_amps) or any(not fs for fs in self.freqs):
            raise ParameterError(f"freqs must give one non-empty tuple of frequencies per amplitude "
                                 f"({len(self.u_amps)} amplitudes, {len(self.freqs)} tuples)")
        for fs in self.freqs:
            for f in fs:
                if not (math.isfinite(f) and 0.1 <= f <= 100):
                    raise ParameterError(f"freqs: {f!r} Hz is outside [0.1, 100] Hz")
        for r in self.rules:
            if r not in LUMPING_RULES:
                raise ParameterError(f"rules: {r!r} is not one of {LUMPING_RULES}")
        if not (isinstance(self.average_periods, int) and self.average_periods >= 2):
            raise ParameterError(f"average_periods = {self.average_periods!r} must be an integer >= 2")
        if min(self.rod_masses) < self.light_rod_mass - 1e-12:
            raise ParameterError(f"rod_masses: {min(self.rod_masses)} kg is below light_rod_mass = "
                                 f"{self.light_rod_mass} kg, where the mass continuation starts")
        if not (isinstance(self.converged_edge_members, int) and 0 <= self.converged_edge_members <= 64):
            raise ParameterError(f"converged_edge_members = {self.converged_edge_members!r} must be an integer in [0, 64]")
        if self.converged_edge_members and not self.mujoco_edges:
            raise ParameterError("converged_edge_members needs mujoco_edges (the configurations whose edges it measures)")
        if not (self.freq_down_stop < self.freq_up_stop):
            raise ParameterError("freq_down_stop must be < freq_up_stop [Hz]")
        MujocoEngine(n_segments=self.n_segments, timestep=self.timestep)   # validates N and h

    @classmethod
    def tiny(cls, **over) -> "LumpingConfig":
        """A grid small enough for the test suite (about a minute): one light tip, 2 and 6 g of rod,
        one amplitude and frequency, 3 s runs, reduced edges only, no ds check."""
        base = dict(tip_masses=(0.195,), rod_masses=(0.002, 0.006), u_amps=(0.005,), freqs=((2.5,),),
                    height_seconds=3.0, average_periods=4, mass_step=0.004, mass_settle_seconds=1.5,
                    ds_check=(), mujoco_edges=(), freq_step=0.25, step_seconds=2.0, hold_seconds=4.0,
                    fit_samples=(0.0, 0.5, 1.0, 1.5), rules=("none", "paper", "rayleigh"))
        base.update(over)
        return cls(**base)

    def params(self, tip_mass: float, rod_mass: float, u_amp: float, freq: float,
               lumping="paper") -> SystemParameters:
        return get_preset(self.system, tip_mass=tip_mass, rod_mass=rod_mass, u_amp=u_amp, freq=freq, zeta=self.zeta,
                          lumping=lumping, damper_mass=study_damper_mass(lumping, self.rule_damper))

    def mujoco(self, n_segments: Optional[int] = None) -> MujocoEngine:
        return MujocoEngine(n_segments=n_segments or self.n_segments, timestep=self.timestep)

    def converged_mujoco(self) -> MujocoEngine:
        """The chain at the cross-check's converged numerics (its default guide, as this study's)."""
        return CrosscheckConfig().mujoco()

    def mass_start(self, member: int = 0) -> MassContinuationStart:
        """The mass continuation's start; ``member`` k > 0 moves the light rod's tip k * 1e-9 m
        (``mjsim.crosscheck.PERTURBATION``), as the cross-check's members."""
        return MassContinuationStart(light_rod_mass=self.light_rod_mass, mass_step=self.mass_step,
                                     settle_seconds=self.mass_settle_seconds, drift_tol=self.mass_drift_tol,
                                     tip_offset=member * PERTURBATION)

    def reduced_fallback(self) -> MassContinuationStart:
        """The reduced model's start where its settled orbit start falls in: its orbit followed by Newton
        from the light rod over the chain's path and steps (the chain's settle settings do not apply)."""
        return MassContinuationStart(light_rod_mass=self.light_rod_mass, mass_step=self.mass_step,
                                     min_mass_step=min(self.mass_step, 0.0025), cache=None)

    def protocol_kw(self, direction: str) -> dict:
        return dict(freq_stop=self.freq_up_stop if direction == "up" else self.freq_down_stop,
                    freq_step=self.freq_step, step_seconds=self.step_seconds, hold_seconds=self.hold_seconds)

    def configurations(self):
        """(m_L, gamma L, u, freqs) for every configuration, in the study's order."""
        for u, fs in zip(self.u_amps, self.freqs):
            for m in self.tip_masses:
                for r in self.rod_masses:
                    yield m, r, u, tuple(fs)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# ---------------------------------------------------------------------------------------------------
# task functions (run in workers: parameters in, JSON-ready dicts out)
# ---------------------------------------------------------------------------------------------------

def mujoco_cell(params: SystemParameters, engine: MujocoEngine, start: MassContinuationStart, duration: float,
                average_periods: int, fit_samples: tuple = (), label: str = "") -> dict:
    """The chain at ``params`` from the mass continuation, its height, and the reduced model's fit to it.

    Row: the height statistics of :func:`reduced.tasks.height`, the continuation's steps and retries,
    ``best_fit_delta_mass`` [kg]; ``fit_curve``: [[Delta m, reduced ell_mean], ...] at ``fit_samples`` gamma L.
    A lost continuation is a row with outcome ``continuation-lost``, not an error."""
    from reduced.fit import best_fit_delta_mass, height_of_delta_mass
    from reduced.tasks import height
    from .engine import MassContinuationFailed, mass_continuation

    base = {"engine": engine.name, "label": label, "freq": params.freq, "u_amp": params.u_amp,
            "tip_mass": params.tip_mass, "rod_mass": params.rod_mass, "n_segments": engine.model_settings().n_segments}
    try:
        state, path, cache = mass_continuation(params, engine, start)
    except MassContinuationFailed as e:
        return {"row": {**base, "outcome": "continuation-lost", "reason": str(e), "continuation_steps": len(e.path)},
                "path": e.path}
    out = height(engine, params, state, duration, average_periods, label=label)
    row = {**out["row"], "n_segments": base["n_segments"], "continuation_steps": len(path),
           "continuation_retries": sum(not s["ok"] for s in path)}
    fit_curve = []
    if row["outcome"] == "sustained":
        row["best_fit_delta_mass"] = best_fit_delta_mass(params, row["ell_mean"], duration=duration,
                                                         average_periods=average_periods)
        for a in fit_samples:
            dm = a * params.rod_mass
            fit_curve.append([dm, height_of_delta_mass(params, dm, duration, average_periods)])
    step = max(1, len(out["series"]["t"]) // 1000)
    series = {k: v[::step] for k, v in out["series"].items() if k in ("t", "ell")}
    return {"row": row, "path": path, "fit_curve": fit_curve, "series": series, "cache": cache}


def _first_start(run, starts) -> tuple:
    """(run(start)'s output, the start's name) for the first of ``starts`` ((name, start) pairs) that does
    not raise ParameterError, or (None, the reasons joined) where every one does."""
    reasons = []
    for name, st in starts:
        try:
            return run(st), name
        except ParameterError as e:
            reasons.append(str(e))
    return None, "; ".join(reasons)


def _reduced_starts(fallback: Optional[MassContinuationStart]) -> list:
    """The reduced model's starts in the order tried: its settled orbit, then ``fallback`` if given."""
    return [(st.name, st) for st in (OrbitStart(), fallback) if st is not None]


def reduced_cell(params: SystemParameters, duration: float, average_periods: int, label: str = "",
                 fallback: Optional[MassContinuationStart] = None) -> dict:
    """The reduced model's height at ``params`` (its own lumping) from its settled orbit, or, where that start
    falls in and ``fallback`` is given, from its orbit followed in rod mass from the light rod
    (:func:`reduced.floquet.mass_continuation_orbit`, the chain's path); outcome ``no-orbit`` where neither
    finds one. The row's ``start`` says which."""
    from reduced.tasks import height
    out, why = _first_start(lambda st: height(ReducedEngine(), params, st, duration, average_periods, label=label),
                            _reduced_starts(fallback))
    if out is None:
        return {"row": {"engine": "reduced", "label": label, "freq": params.freq, "u_amp": params.u_amp,
                        "tip_mass": params.tip_mass, "rod_mass": params.rod_mass, "lumping": str(params.lumping),
                        "outcome": "no-orbit", "reason": why}}
    out.pop("series", None)
    return out


def edge_cell(params: SystemParameters, engine, direction: str, protocol_kw: dict,
              start: Optional[MassContinuationStart] = None, label: str = "",
              fallback: Optional[MassContinuationStart] = None) -> dict:
    """Protocol (ii) from ``params.freq``: the reduced model from its orbit (or, where that start falls in,
    from ``fallback``, its orbit followed in rod mass as in :func:`reduced_cell`), the chain from the mass
    continuation (``start``). Row: freq_critical [Hz] (None: still sustained at the protocol's end)."""
    from reduced.tasks import protocol
    from .engine import MassContinuationFailed, mass_continuation

    base = {"engine": engine.name, "label": label, "direction": direction, "tip_mass": params.tip_mass,
            "rod_mass": params.rod_mass, "u_amp": params.u_amp, "freq_start": params.freq}
    if start is not None:
        try:
            st, _, _ = mass_continuation(params, engine, start)
        except MassContinuationFailed as e:
            return {"row": {**base, "outcome": "continuation-lost", "reason": str(e)}}
        starts = [("mass-continuation", st)]
    else:
        starts = _reduced_starts(fallback)
    out, name = _first_start(lambda st: protocol(engine, params, "frequency", st, label=label, **protocol_kw), starts)
    if out is None:
        return {"row": {**base, "outcome": "no-orbit", "reason": name}}
    out["row"] = {**base, "start": name, **out["row"]}
    return out


# ---------------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------------

def _g(x: float) -> str:
    return f"{x * 1e3:g}"


def _ckey(m, r, u) -> str:
    return f"m{_g(m)}-r{_g(r)}-u{_g(u)}"


def lumping_tasks(cfg: LumpingConfig) -> list:
    """Every task of the study, in its order: the reduced model's (minutes) first; then the chain at the
    first amplitude, its ds check and edges; then the chain at the other amplitudes; last the converged
    edge members (``converged_edge_members``), the most expensive."""
    mj, red = cfg.mujoco(), ReducedEngine()
    tasks = _reduced_tasks(cfg, red)
    later = []
    for m, r, u, fs in cfg.configurations():
        for f in fs:
            p = cfg.params(m, r, u, f)
            (tasks if u == cfg.u_amps[0] else later).append(
                Task(f"mujoco-{_ckey(m, r, u)}-f{f:.2f}", "mjsim.lumping_study:mujoco_cell",
                     dict(params=p, engine=mj, start=cfg.mass_start(), duration=cfg.height_seconds,
                          average_periods=cfg.average_periods, fit_samples=tuple(cfg.fit_samples), label="chain")))
    for (m, r) in cfg.ds_check:
        u, fs = cfg.u_amps[0], cfg.freqs[0]
        f = fs[len(fs) // 2]
        n2 = 2 * cfg.n_segments
        tasks.append(Task(f"mujoco-N{n2}-{_ckey(m, r, u)}-f{f:.2f}", "mjsim.lumping_study:mujoco_cell",
                          dict(params=cfg.params(m, r, u, f), engine=cfg.mujoco(n2), start=cfg.mass_start(),
                               duration=cfg.height_seconds, average_periods=cfg.average_periods, fit_samples=(),
                               label=f"chain N={n2}")))
    fine = cfg.converged_mujoco() if cfg.converged_edge_members else None
    converged = []
    for (m, r, u) in cfg.mujoco_edges:
        fs = cfg.freqs[list(cfg.u_amps).index(u)] if u in cfg.u_amps else cfg.freqs[0]
        p = cfg.params(m, r, u, fs[len(fs) // 2])
        for direction in ("up", "down"):
            tasks.append(Task(f"edge-{direction}-mujoco-{_ckey(m, r, u)}", "mjsim.lumping_study:edge_cell",
                              dict(params=p, engine=mj, direction=direction,
                                   protocol_kw=cfg.protocol_kw(direction), start=cfg.mass_start(), label="chain")))
            for j in range(cfg.converged_edge_members):
                converged.append(Task(f"edge-{direction}-{CONVERGED_WHO}-{_ckey(m, r, u)}-k{j}",
                                      "mjsim.lumping_study:edge_cell",
                                      dict(params=p, engine=fine, direction=direction,
                                           protocol_kw=cfg.protocol_kw(direction), start=cfg.mass_start(j),
                                           label="chain, converged numerics")))
    return tasks + later + converged


def _reduced_tasks(cfg: LumpingConfig, red: ReducedEngine) -> list:
    tasks = []
    for m, r, u, fs in cfg.configurations():
        for rule in cfg.rules:
            for f in fs:
                tasks.append(Task(f"reduced-{rule}-{_ckey(m, r, u)}-f{f:.2f}", "mjsim.lumping_study:reduced_cell",
                                  dict(params=cfg.params(m, r, u, f, rule), duration=cfg.height_seconds,
                                       average_periods=cfg.average_periods, label=rule,
                                       fallback=cfg.reduced_fallback())))
            if cfg.reduced_edges:
                f = fs[len(fs) // 2]
                for direction in ("up", "down"):
                    tasks.append(Task(f"edge-{direction}-reduced-{rule}-{_ckey(m, r, u)}",
                                      "mjsim.lumping_study:edge_cell",
                                      dict(params=cfg.params(m, r, u, f, rule), engine=red, direction=direction,
                                           protocol_kw=cfg.protocol_kw(direction), label=rule,
                                           fallback=cfg.reduced_fallback())))
    return tasks


def run_lumping(cfg: LumpingConfig, out_dir, *, jobs: Optional[int] = None, scheduler: Optional[str] = None,
                progress: bool = False, report_only: bool = False) -> dict:
    """Run (or resume) the study into ``out_dir``; write its report; return ``lumping.json``'s content.
    ``report_only``: run nothing, report what the store holds."""
    out = Path(out_dir)
    r = run_or_read(lumping_tasks(cfg), out, report_only=report_only, jobs=jobs, scheduler=scheduler,
                    progress=progress, manifest={"study": "lumping", "config": cfg.to_dict()}, desc="lumping")
    summary = write_lumping_report(cfg, out, r.outcomes, missing=r.missing, failed=r.failed)
    summary["execution"] = r.execution
    write_json(out / "lumping.json", summary)
    return summary


# ---------------------------------------------------------------------------------------------------
# analysis and report
# ---------------------------------------------------------------------------------------------------

def _row(outcomes: dict, key: str) -> Optional[dict]:
    o = outcomes.get(key)
    if o is None or o.status != "done" or not o.value:
        return None
    return o.value


def _interp_inverse(curve: list, target: float) -> Optional[float]:
    """Delta m at which the sampled, monotone reduced curve ell_mean(Delta m) reaches ``target`` (linear
    interpolation between samples); None outside the sampled range."""
    pts = [(dm, e) for dm, e in curve if e is not None and math.isfinite(e)]
    for (d0, e0), (d1, e1) in zip(pts, pts[1:]):
        if (e0 - target) * (e1 - target) <= 0 and e0 != e1:
            return d0 + (target - e0) * (d1 - d0) / (e1 - e0)
    return None


def analyse(cfg: LumpingConfig, outcomes: dict) -> dict:
    """Rows of the study (one per chain height), rule errors, edge tables and the statement of support."""
    rows = []
    for m, r, u, fs in cfg.configurations():
        for f in fs:
            ck = f"{_ckey(m, r, u)}-f{f:.2f}"
            mj = _row(outcomes, f"mujoco-{ck}")
            row = {"tip_mass": m, "rod_mass": r, "u_amp": u, "freq": f,
                   "mujoco_outcome": None if mj is None else mj["row"]["outcome"],
                   "mujoco_ell_mean": None, "rules": {}}
            if mj is None:
                row["mujoco_outcome"] = "missing" if f"mujoco-{ck}" not in outcomes else "failed"
            elif mj["row"]["outcome"] == "sustained":
                row.update(mujoco_ell_mean=mj["row"]["ell_mean"], mujoco_ell_min=mj["row"]["ell_min"],
                           mujoco_ell_max=mj["row"]["ell_max"], regime=mj["row"].get("regime"),
                           poincare_spread=mj["row"].get("poincare_spread"),
                           best_fit_delta_mass=mj["row"].get("best_fit_delta_mass"),
                           continuation_steps=mj["row"].get("continuation_steps"),
                           continuation_retries=mj["row"].get("continuation_retries"))
                # the classical first-mode share at the chain's own height
                row["rayleigh_delta_mass"] = RAYLEIGH_FACTOR * (r / get_preset(cfg.system).rod_length) * row["mujoco_ell_mean"]
            for rule in cfg.rules:
                rd = _row(outcomes, f"reduced-{rule}-{ck}")
                e = None if rd is None else rd["row"].get("ell_mean")
                row["rules"][rule] = {"ell_mean": e, "outcome": None if rd is None else rd["row"]["outcome"],
                                      "rel_error": (e / row["mujoco_ell_mean"] - 1.0)
                                      if (e is not None and row["mujoco_ell_mean"]) else None}
            row["fit_curve"] = [] if mj is None else mj.get("fit_curve", [])
            rows.append(row)
    # the light-rod bias of the chain at the same (m_L, u, f): ell_chain / ell_reduced at the lightest rod
    light = min(cfg.rod_masses)
    by = {(x["tip_mass"], x["rod_mass"], x["u_amp"], x["freq"]): x for x in rows}
    for x in rows:
        lx = by.get((x["tip_mass"], light, x["u_amp"], x["freq"]))
        ref = None if lx is None else lx["rules"].get("paper", {}).get("ell_mean")
        if lx is not None and ref is None:
            ref = next((v["ell_mean"] for v in lx["rules"].values() if v["ell_mean"]), None)
        x["light_bias"] = (lx["mujoco_ell_mean"] / ref - 1.0) if (lx and lx["mujoco_ell_mean"] and ref) else None
        x["best_fit_delta_mass_bias_corrected"] = None
        if x["mujoco_ell_mean"] and x["light_bias"] is not None and x["fit_curve"]:
            x["best_fit_delta_mass_bias_corrected"] = _interp_inverse(x["fit_curve"],
                                                                      x["mujoco_ell_mean"] / (1.0 + x["light_bias"]))
    stats = rule_error_stats(rows, cfg.rules, light)
    edges = {}
    for m, r, u, fs in cfg.configurations():
        ck = _ckey(m, r, u)
        e = {}
        for direction in ("up", "down"):
            for who in ["mujoco"] + [f"reduced-{x}" for x in cfg.rules]:
                v = _row(outcomes, f"edge-{direction}-{who}-{ck}")
                if v is not None:
                    e.setdefault(direction, {})[who] = _edge_run(v["row"])
            runs = [_row(outcomes, f"edge-{direction}-{CONVERGED_WHO}-{ck}-k{j}")
                    for j in range(cfg.converged_edge_members)]
            runs = [None if v is None else _edge_run(v["row"]) for v in runs]      # None: not run yet
            if any(runs):
                e.setdefault(direction, {})[CONVERGED_WHO] = {
                    **distribution([_edge_value(d) for d in runs]), "runs": runs,
                    "members": cfg.converged_edge_members,
                    "censored": sum(d is not None and d["outcome"] == "sustained" for d in runs)}
        if e:
            edges[ck] = {"tip_mass": m, "rod_mass": r, "u_amp": u, "freq_start": fs[len(fs) // 2], **e}
    shifts = edge_shifts(cfg, edges)
    ds = []
    for (m, r) in cfg.ds_check:
        u, fs = cfg.u_amps[0], cfg.freqs[0]
        f = fs[len(fs) // 2]
        v2 = _row(outcomes, f"mujoco-N{2 * cfg.n_segments}-{_ckey(m, r, u)}-f{f:.2f}")
        v1 = by.get((m, r, u, f))
        e2 = v2["row"].get("ell_mean") if v2 else None
        e1 = v1["mujoco_ell_mean"] if v1 else None
        ds.append({"tip_mass": m, "rod_mass": r, "u_amp": u, "freq": f, "ell_mean_N": e1, "ell_mean_2N": e2,
                   "outcome_2N": v2["row"]["outcome"] if v2 else None,
                   "rel_change": (e2 / e1 - 1.0) if (e1 and e2) else None})
    sustained = [s for s in stats if stats[s]["mean_abs"] is not None]
    best = min(sustained, key=lambda s: stats[s]["mean_abs"]) if sustained else None
    corr = [s for s in stats if stats[s]["mean_abs_bias_corrected"] is not None]
    best_corr = min(corr, key=lambda s: stats[s]["mean_abs_bias_corrected"]) if corr else None
    return {"rows": rows, "rule_errors": stats, "supported_rule": best, "supported_rule_bias_corrected": best_corr,
            "edges": edges, "edge_shifts": shifts, "ds_check": ds}


def rule_error_stats(rows: list, rules, light: float) -> dict:
    """Each rule's errors over the rows with a rod heavier than ``light`` [kg] (where the rules differ):
    n, mean, mean abs and max abs of reduced / chain - 1 in ell_mean, the same against the chain's height
    with its light-rod bias (same m_L, u, f) removed, and how many rows the rule loses where the chain
    holds. ``rows`` are :func:`analyse`'s (or ``lumping.json``'s)."""
    stats = {}
    for rule in rules:
        errs = [x["rules"][rule]["rel_error"] for x in rows
                if x["rod_mass"] > light and x["rules"][rule]["rel_error"] is not None]
        lost = [x for x in rows if x["rod_mass"] > light and x["mujoco_ell_mean"]
                and x["rules"][rule]["outcome"] not in (None, "sustained")]
        corr = [(1.0 + x["rules"][rule]["rel_error"]) * (1.0 + x["light_bias"]) - 1.0 for x in rows
                if x["rod_mass"] > light and x["rules"][rule]["rel_error"] is not None and x["light_bias"] is not None]
        stats[rule] = {"n": len(errs), "mean_abs": float(np.mean(np.abs(errs))) if errs else None,
                       "max_abs": float(np.max(np.abs(errs))) if errs else None,
                       "mean": float(np.mean(errs)) if errs else None,
                       "mean_bias_corrected": float(np.mean(corr)) if corr else None,
                       "mean_abs_bias_corrected": float(np.mean(np.abs(corr))) if corr else None,
                       "lost_where_chain_sustained": len(lost)}
    return stats


def _edge_run(row: dict) -> dict:
    """What the edge tables keep of one protocol run's row."""
    return {"freq_critical": critical_of(row), "end_value": end_of(row), "outcome": row.get("outcome"),
            "last_sustained": row.get("last_sustained_value"), "t_end": row.get("t_end")}


def _edge_value(d: Optional[dict]) -> Optional[float]:
    """An edge's f_cr [Hz], or None where there is none to compare (still sustained, lost in the hold)."""
    if d is None or d["freq_critical"] is None or d.get("last_sustained") is None:
        return None
    return float(d["freq_critical"])


def _complete_median(d: Optional[dict]) -> Optional[float]:
    """The converged members' median where every member lost the rod after the hold, else None."""
    if not d or d.get("median") is None or d.get("n") != d.get("members"):
        return None
    return d["median"]


def edge_shifts(cfg: LumpingConfig, edges: dict) -> list:
    """How far each rod mass moves each edge from the light rod's at the same (m_L, u): f_cr(gamma L) -
    f_cr(light) [Hz], for the chain and each rule. A shift compares each engine with itself, so the engines'
    common light-rod difference (the chain's island is narrower at any rod mass) cancels and what is left is
    the lumping's share. The converged members' shift (``CONVERGED_WHO``) is median to median, None unless
    every member of both configurations lost the rod after the hold (a median over part of the members,
    the rest censored or lost in the hold, is not the same statistic)."""
    out = []
    whos = ["mujoco"] + [f"reduced-{x}" for x in cfg.rules]
    for e in edges.values():
        if e["rod_mass"] <= cfg.light_rod_mass + 1e-12:
            continue
        light = edges.get(_ckey(e["tip_mass"], cfg.light_rod_mass, e["u_amp"]))
        if light is None:
            continue
        for direction in ("up", "down"):
            if direction not in e or direction not in light:
                continue
            sh = {}
            for who in whos:
                a, b = _edge_value(e[direction].get(who)), _edge_value(light[direction].get(who))
                sh[who] = None if a is None or b is None else a - b
            a, b = (_complete_median(d.get(CONVERGED_WHO)) for d in (e[direction], light[direction]))
            sh[CONVERGED_WHO] = None if a is None or b is None else a - b
            out.append({"tip_mass": e["tip_mass"], "rod_mass": e["rod_mass"], "u_amp": e["u_amp"],
                        "direction": direction, "shift": sh})
    return out


def write_lumping_report(cfg: LumpingConfig, out: Path, outcomes: dict, missing=None, failed=None) -> dict:
    """``report.md`` and figures from the store; returns the summary for ``lumping.json``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    a = analyse(cfg, outcomes)
    figs = _figures(cfg, out, a)
    summary = {"study": "lumping", "config": cfg.to_dict(), **a, "figures": figs,
               "missing_tasks": list(missing or []), "failed_tasks": dict(failed or {})}
    write_text_atomic(out / "report.md", _markdown(cfg, summary))
    return summary


def _edge_cell_text(d: Optional[dict]) -> str:
    """One run's edge as an edge table's cell: f_cr, '>' (sustained to the end), where it diverged, or
    that it was lost in the protocol's hold (before any step)."""
    if d is None:
        return "–"
    if d["freq_critical"] is None:
        if d["outcome"] == "diverged" and d.get("end_value") is not None:
            return f"diverged at {d['end_value']:.2f}"
        return ">" if d["outcome"] == "sustained" else str(d["outcome"])
    if d.get("last_sustained") is None and d.get("t_end") is not None:
        return f"{d['outcome']} in the hold ({d['t_end']:.0f} s)"
    return f"{d['freq_critical']:.2f}"


def _members_cell(d: Optional[dict]) -> str:
    """The members' edges as an edge table's cell: the median over the members that lost the rod after the
    hold, then each member in member order as :func:`_edge_cell_text` writes it ('–': not run yet; '>':
    sustained to the protocol's end, an edge beyond it that the median leaves out)."""
    if d is None:
        return "–"
    head = f"{d['median']:.3f}" if d["median"] is not None else "–"
    return f"{head} ({', '.join(_edge_cell_text(r) for r in d['runs'])})"


def _pct(v, nd=2):
    return "–" if v is None else f"{v * 100:+.{nd}f} %"


def _gram(v, nd=1):
    return "–" if v is None else f"{v * 1e3:.{nd}f}"


def _markdown(cfg: LumpingConfig, s: dict) -> str:
    L = ["# `sleeve lumping`: the Delta m rule the chain supports", "",
         f"Chain: N = {cfg.n_segments}, h = {cfg.timestep:g} s, mass continuation in steps of at most "
         f"{cfg.mass_step * 1e3:g} g settled {cfg.mass_settle_seconds:g} s; heights over the last "
         f"{cfg.average_periods} periods of {cfg.height_seconds:g} s runs; zeta = {cfg.zeta}. Reduced model from its "
         "settled orbit. Errors are reduced / chain - 1 in ell_mean. " + damper_note(cfg.rule_damper), ""]
    st = s["rule_errors"]
    light = min(cfg.rod_masses)
    L += ["## Which rule", "",
          f"Over the rows with gamma L > {light * 1e3:g} g where the chain is sustained:", "",
          "| rule | rows | mean error | mean abs error | max abs error | mean abs error, light-rod bias removed "
          "| reduced lost where the chain holds |",
          "|---|---|---|---|---|---|---|"]
    for rule, d in st.items():
        L.append(f"| {rule} | {d['n']} | {_pct(d['mean'])} | {_pct(d['mean_abs'])} | {_pct(d['max_abs'])} | "
                 f"{_pct(d['mean_abs_bias_corrected'])} | {d['lost_where_chain_sustained']} |")
    if s["supported_rule"]:
        L += ["", f"**The chain's heights support `{s['supported_rule']}`** (smallest mean absolute error); with the "
              f"chain's light-rod bias removed, `{s['supported_rule_bias_corrected']}`. The light-rod rows (the "
              "engines' common limit) measure the chain's own bias at each (m_L, u, f): it is in every row and is "
              "not a lumping effect."]
    # Delta m fits
    fits = [x for x in s["rows"] if x.get("best_fit_delta_mass") is not None and x["rod_mass"] > light]
    if fits:
        ratio = [x["best_fit_delta_mass"] / x["rayleigh_delta_mass"] for x in fits if x.get("rayleigh_delta_mass")]
        corr = [x["best_fit_delta_mass_bias_corrected"] / x["rayleigh_delta_mass"] for x in fits
                if x.get("best_fit_delta_mass_bias_corrected") is not None and x.get("rayleigh_delta_mass")]
        L += ["", "## The fitted Delta m against Rayleigh's 33/140 gamma ell", "",
              f"Raw fit / Rayleigh: median {np.median(ratio):.3f} (range {min(ratio):.3f}-{max(ratio):.3f}, "
              f"{len(ratio)} rows)." if ratio else "",
              (f"Fit to the chain's height divided by its light-rod bias / Rayleigh: median {np.median(corr):.3f} "
               f"(range {min(corr):.3f}-{max(corr):.3f}, {len(corr)} rows).") if corr else "",
              "", "A raw fit reads the chain's light-rod bias (a longer rod at any mass) as a lighter tip: "
              "ell ~ m^(-1/3), so a bias b lowers the fitted Delta m by about 3 b m. Removing the bias "
              "measured at the same (m_L, u, f) isolates the share of the rod's mass that the chain's "
              "swing actually carries."]
    # the table
    L += ["", "## Rows", "",
          "| m_L [g] | gamma L [g] | u [mm] | f [Hz] | chain ell_mean [m] | " +
          " | ".join(f"{r}" for r in cfg.rules) +
          " | fit Delta m [g] | fit, bias-corrected [g] | 33/140 gamma ell [g] | steps (retries) | ds |",
          "|---|---|---|---|---|" + "---|" * len(cfg.rules) + "---|---|---|---|---|"]
    ds_of = {(d["tip_mass"], d["rod_mass"], d["u_amp"], d["freq"]): d for d in s["ds_check"]}
    ds_by_tip = {d["tip_mass"]: d for d in s["ds_check"] if d["rel_change"] is not None}
    for x in s["rows"]:
        ch = f"{x['mujoco_ell_mean']:.4f}" if x["mujoco_ell_mean"] else f"{x['mujoco_outcome']}"
        cells = []
        for rule in cfg.rules:
            d = x["rules"][rule]
            if d["ell_mean"] is None:
                cells.append(str(d["outcome"]))
            else:
                cells.append(f"{d['ell_mean']:.4f} ({_pct(d['rel_error'], 1)})" if d["rel_error"] is not None
                             else f"{d['ell_mean']:.4f}")
        steps = (f"{x.get('continuation_steps')} ({x.get('continuation_retries')})"
                 if x.get("continuation_steps") is not None else "–")
        L.append(f"| {x['tip_mass'] * 1e3:g} | {x['rod_mass'] * 1e3:g} | {x['u_amp'] * 1e3:g} | {x['freq']:.2f} | {ch} | "
                 + " | ".join(cells) + f" | {_gram(x.get('best_fit_delta_mass'))} | "
                 f"{_gram(x.get('best_fit_delta_mass_bias_corrected'))} | {_gram(x.get('rayleigh_delta_mass'))} | {steps} | "
                 f"{_ds_text(cfg, x, ds_of, ds_by_tip)} |")
    if s["edges"]:
        L += ["", "## Island edges, protocol (ii)", "",
              "f_cr [Hz] from the middle frequency of each amplitude; '>' : still sustained at the protocol's end; 'in the hold': "
              "lost during the protocol's hold at the start frequency, before any step.", "",
              *([f"'chain, converged': the chain at the cross-check's converged numerics (5 mm where the rod passes "
                 f"the exit, h = 5e-5 s), median over the members that lost the rod after the hold (each member in brackets), "
                 f"{cfg.converged_edge_members} members 1e-9 m apart.", ""] if cfg.converged_edge_members else []),
              "| m_L [g] | gamma L [g] | u [mm] | from [Hz] | direction | "
              + " | ".join(["chain"] + (["chain, converged"] if cfg.converged_edge_members else []) + list(cfg.rules))
              + " |",
              "|---|---|---|---|---|" + "---|" * (1 + bool(cfg.converged_edge_members) + len(cfg.rules))]
        for e in s["edges"].values():
            for direction in ("up", "down"):
                if direction not in e:
                    continue
                whos = ["mujoco"] + ([CONVERGED_WHO] if cfg.converged_edge_members else []) + \
                    [f"reduced-{x}" for x in cfg.rules]
                cells = [_members_cell(e[direction].get(who)) if who == CONVERGED_WHO
                         else _edge_cell_text(e[direction].get(who)) for who in whos]
                L.append(f"| {e['tip_mass'] * 1e3:g} | {e['rod_mass'] * 1e3:g} | {e['u_amp'] * 1e3:g} | "
                         f"{e['freq_start']:.2f} | {direction} | " + " | ".join(cells) + " |")
    if s.get("edge_shifts"):
        L += ["", "## Edge shifts: what the rod's mass does to each edge", "",
              f"f_cr(gamma L) - f_cr({_g(cfg.light_rod_mass)} g) [Hz] at the same m_L and u, each engine against "
              "itself, so that the engines' common difference cancels; in brackets, the rule's shift minus the "
              "chain's" + (" (the converged members' median to median where both configurations have one, else "
                           "the study's N)" if cfg.converged_edge_members else "") + ".", "",
              "| m_L [g] | gamma L [g] | u [mm] | direction | "
              + " | ".join(["chain"] + (["chain, converged"] if cfg.converged_edge_members else []) + list(cfg.rules))
              + " |",
              "|---|---|---|---|" + "---|" * (1 + bool(cfg.converged_edge_members) + len(cfg.rules))]
        for d in s["edge_shifts"]:
            ch, cv = d["shift"].get("mujoco"), d["shift"].get(CONVERGED_WHO)
            cells = ["–" if ch is None else f"{ch:+.2f}"]
            if cfg.converged_edge_members:
                cells.append("–" if cv is None else f"{cv:+.3f}")
                ch = ch if cv is None else cv
            for rule in cfg.rules:
                v = d["shift"].get(f"reduced-{rule}")
                cells.append("–" if v is None else f"{v:+.2f}" + ("" if ch is None else f" ({v - ch:+.2f})"))
            L.append(f"| {d['tip_mass'] * 1e3:g} | {d['rod_mass'] * 1e3:g} | {d['u_amp'] * 1e3:g} | {d['direction']} | "
                     + " | ".join(cells) + " |")
    if s["ds_check"]:
        L += ["", "## Convergence in ds", "", "| m_L [g] | gamma L [g] | f [Hz] | ell_mean N [m] | ell_mean 2N [m] | change |",
              "|---|---|---|---|---|---|"]
        for d in s["ds_check"]:
            L.append(f"| {d['tip_mass'] * 1e3:g} | {d['rod_mass'] * 1e3:g} | {d['freq']:.2f} | "
                     f"{'–' if d['ell_mean_N'] is None else format(d['ell_mean_N'], '.4f')} | "
                     f"{'–' if d['ell_mean_2N'] is None else format(d['ell_mean_2N'], '.4f')} | {_pct(d['rel_change'])} |")
        L += ["", "Rows without their own 2N run rely on this check: a ds change well below the differences "
              "between the rules it separates."]
    if s["figures"]:
        L += ["", "## Figures", ""] + [f"![{f}]({f})" for f in s["figures"]]
    if s.get("missing_tasks"):
        L += ["", f"## Not yet run ({len(s['missing_tasks'])} tasks)", "", ", ".join(s["missing_tasks"])]
    if s.get("failed_tasks"):
        L += ["", "## Failed tasks", ""] + [f"- {k}: {v}" for k, v in s["failed_tasks"].items()]
    return "\n".join(L) + "\n"


def _ds_text(cfg: LumpingConfig, x: dict, ds_of: dict, ds_by_tip: dict) -> str:
    """The row's convergence in ds: its own 2N run, else the ds check of the same m_L."""
    own = ds_of.get((x["tip_mass"], x["rod_mass"], x["u_amp"], x["freq"]))
    if own is not None and own["rel_change"] is not None:
        return f"N = {cfg.n_segments}; 2N: {_pct(own['rel_change'])}"
    ref = ds_by_tip.get(x["tip_mass"])
    if ref is not None:
        return f"N = {cfg.n_segments} (2N check at {ref['rod_mass'] * 1e3:g} g, {ref['freq']:g} Hz: {_pct(ref['rel_change'])})"
    return f"N = {cfg.n_segments} only"


def _figures(cfg: LumpingConfig, out: Path, a: dict) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = []
    light = min(cfg.rod_masses)
    rows = [x for x in a["rows"] if x["rod_mass"] > light and (x.get("best_fit_delta_mass") is not None
                                                                or x.get("best_fit_delta_mass_bias_corrected") is not None)]
    if rows:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        fmin, fmax = min(x["freq"] for x in rows), max(x["freq"] for x in rows)
        cmap = plt.get_cmap("viridis")
        markers = {m: mk for m, mk in zip(cfg.tip_masses, "osD^v")}
        for x in rows:
            c = cmap(0.5 if fmax == fmin else (x["freq"] - fmin) / (fmax - fmin))
            gx = x["rod_mass"] / x["tip_mass"]
            if x.get("best_fit_delta_mass") is not None:
                ax.plot(gx, x["best_fit_delta_mass"] / x["rod_mass"], markers[x["tip_mass"]], mfc="none", mec=c)
            if x.get("best_fit_delta_mass_bias_corrected") is not None:
                ax.plot(gx, x["best_fit_delta_mass_bias_corrected"] / x["rod_mass"], markers[x["tip_mass"]], color=c)
            ax.plot(gx, x["rayleigh_delta_mass"] / x["rod_mass"], "x", color="0.4")
        ax.axhline(1.0, color="tab:blue", lw=1, label="paper: Delta m = gamma L")
        ax.plot([], [], "x", color="0.4", label="Rayleigh 33/140 gamma ell (chain's ell)")
        for m, mk in markers.items():
            ax.plot([], [], mk, color="k", mfc="none", label=f"m_L = {m * 1e3:g} g: raw fit (open), bias-corrected (filled)")
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(fmin, fmax))
        fig.colorbar(sm, ax=ax, label="bar f [Hz]")
        ax.set_xscale("log")
        ax.set_xlabel("gamma L / m_L [-]")
        ax.set_ylabel("best-fit Delta m / (gamma L) [-]")
        ax.set_title("Uniform Delta m that reproduces the chain's ell_mean")
        ax.legend(fontsize=7, loc="upper right")
        fig.tight_layout()
        fig.savefig(out / "delta_mass_fit.png", dpi=120)
        plt.close(fig)
        figs.append("delta_mass_fit.png")
    groups = sorted({(x["tip_mass"], x["u_amp"]) for x in a["rows"]})
    if groups:
        fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.8), squeeze=False)
        colors = {"none": "tab:purple", "paper": "tab:blue", "rayleigh": "tab:green", "elastica": "tab:brown"}
        for ax, (m, u) in zip(axes[0], groups):
            sel = [x for x in a["rows"] if x["tip_mass"] == m and x["u_amp"] == u]
            fs = sorted({x["freq"] for x in sel})
            for i, f in enumerate(fs):
                pts = sorted((x for x in sel if x["freq"] == f), key=lambda x: x["rod_mass"])
                ls = ["-", "--", ":", "-."][i % 4]
                g = [x["rod_mass"] * 1e3 for x in pts]
                ax.plot(g, [x["mujoco_ell_mean"] or np.nan for x in pts], "o" + ls, color="tab:red",
                        label="chain" if i == 0 else None, ms=4)
                for rule in cfg.rules:
                    ax.plot(g, [x["rules"][rule]["ell_mean"] or np.nan for x in pts], ls, color=colors.get(rule, "k"),
                            lw=1, label=rule if i == 0 else None)
            ax.set_xlabel("gamma L [g]")
            ax.set_ylabel("ell_mean [m]")
            ax.set_title(f"m_L = {m * 1e3:g} g, u = {u * 1e3:g} mm, f = {', '.join(f'{f:g}' for f in fs)} Hz", fontsize=8)
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "heights_vs_rod_mass.png", dpi=120)
        plt.close(fig)
        figs.append("heights_vs_rod_mass.png")
    return figs
