"""`sleeve inertia`: what else the reduced model leaves out, one factor at a time.

From the chain's default numerics (the *base*: walls and flare, tip radius of gyration 1 mm, contact
time constant 2e-4 s, no clearance, N = 80, h = 1e-4 s), each factor is changed alone:

* ``tip_gyration_radius``: the tip's rotary inertia J = m_L k^2 about the bending axis, which the paper
  neglects. The rig's mass is a pair of metal disks: k = r/sqrt(2) for disks of radius r spinning in
  the bending plane, ~r/2 for disks clamping the strip's faces. Scale: the tip's rotation theta_tip ~
  1.5 x_tip / ell makes J theta_tip'' / (m x_tip'' ell) ~ 1.5 k^2 / ell^2, 1.7e-3 for k = 14 mm at ell =
  0.42 m;
* ``sleeve``: the continuous frictionless walls against the rig's discrete rollers
  (:class:`mjsim.builder.GuideSettings` ``sleeve='rollers'``, radius and pitch as parameters, the rod
  colliding as capsules). A static check at the same ds (:func:`mjsim.validation.eshelby_static`,
  cell-averaged held axial force against -dPi/d ell and P sin theta_L) says how well the chain on rollers
  renders a smooth strip;
* ``contact_time_constant``: the guide's solref time constant (contact stiffness);
* ``clearance``: the gap between a straight rod and the guide;
* ``n_segments`` and ``timestep``: the convergence columns (ds = L/N and the discrete integrator's
  numerical damping zeta_num = pi f h, whose reduced counterpart, the reduced model with zeta + zeta_num,
  is reported beside it).

Both engines start from the same reduced-model state at each frequency
(:func:`mjsim.crosscheck.common_start`) for a light rod; a rod heavier than ``light_rod_mass`` starts
the chain from the mass continuation. The reduced model's ell_mean from the same start is the
prediction beside every row (it has none of these factors). With ``edges``, protocol (ii) runs up and
down from ``protocol_freq`` for every variant, ``edge_members`` times from starts 1 nm apart (the chain's
edges move by up to 0.2 Hz with rounding-level perturbations, so one run is one sample of a distribution);
``factors`` picks which factors run (the base always does).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from reduced.engine import MassContinuationStart, OrbitStart, ReducedEngine
from reduced.ensemble import perturbed
from reduced.execution import Task, run_or_read
from reduced.io import write_json, write_text_atomic
from reduced.parameters import ParameterError, SystemParameters, get_preset, require_positive
from reduced.sweep import critical_of, end_of

from .builder import ModelSettings
from .crosscheck import PERTURBATION, common_start, member_dist
from .engine import MujocoEngine

__all__ = ["InertiaConfig", "Variant", "run_inertia", "inertia_tasks", "write_inertia_report", "STATIC_TOL", "FACTORS"]

#: The factors of the study, in the order of its tables (the base is not one: it always runs).
FACTORS = ("tip_gyration_radius", "sleeve", "contact_time_constant", "clearance", "n_segments", "timestep")

#: A sleeve whose static cell-mean configurational force misses P sin theta_L by more than this renders a
#: smooth strip poorly: the walls and flare are within 0.21 % (benchmarks/bench_eshelby.txt); 2 % is ten
#: times that and below the height effects the study resolves.
STATIC_TOL = 0.02


@dataclass(frozen=True)
class Variant:
    """One model of the study: a factor, a value, its label and the chain's settings."""

    factor: str
    value: object
    label: str
    settings: ModelSettings

    @property
    def key(self) -> str:
        return f"{self.factor}={self.label}"


@dataclass(frozen=True)
class InertiaConfig:
    """Factors and numerics of ``sleeve inertia`` (SI units).

    Parameters
    ----------
    system, tip_mass, rod_mass : str, float, float
        The rod: a preset and its m_L, gamma L [kg] (default the light rod of the cross-check).
    u_amp, zeta : float
        bar u_g [m], zeta [-].
    freqs : tuple of float
        bar f of the height rows [Hz].
    height_seconds, average_periods : float, int
        Each run [s] and its averaging window [periods].
    n_segments, timestep : int, float
        The base chain's N and h [s].
    tip_gyration_radii : tuple of float
        k [m] (1 mm is the base; 10 mm ~ 20 mm disks clamping the faces, 14.1 mm ~ 20 mm disks in the
        bending plane, 20 and 30 mm bracket larger disks).
    roller_radius : float
        Roller radius [m] of the roller variants.
    roller_pitches : tuple of float
        Roller pitches [m]; one roller variant each.
    contact_time_constants : tuple of float
        Guide solref time constants [s] besides the base 2e-4 s (MuJoCo raises one below 2h to 2h).
    clearances : tuple of float
        Gaps [m] besides the base 0.
    refine_n_segments, refine_timestep : int, float
        The convergence variants (N and h).
    static_check : bool
        Run the static configurational-force check for the base and every roller variant.
    edges : bool
        Protocol (ii) up and down from ``protocol_freq`` for every variant (~300-500 simulated s each).
    edge_members : int
        Chain members per variant and direction, member j starting with its tip offset by
        j * PERTURBATION [m], the cross-check's (the reduced model's edges do not move with such offsets: one member).
    factors : tuple of str
        The factors that run (a subset of FACTORS); the base always runs.
    protocol_freq, freq_step, step_seconds, hold_seconds, freq_up_stop, freq_down_stop : float
        Protocol (ii) [Hz, Hz, s, s, Hz, Hz].
    light_rod_mass : float
        Rods up to this mass [kg] start from the reduced state; heavier ones from the mass continuation.
    """

    system: str = "B"
    tip_mass: float = 0.195
    rod_mass: float = 0.002
    u_amp: float = 0.005
    zeta: float = 0.005
    freqs: tuple = (2.0, 2.5, 3.0)
    height_seconds: float = 30.0
    average_periods: int = 40
    n_segments: int = 80
    timestep: float = 1e-4
    tip_gyration_radii: tuple = (0.001, 0.01, 0.0141, 0.02, 0.03)
    roller_radius: float = 0.004
    roller_pitches: tuple = (0.010, 0.016)
    contact_time_constants: tuple = (4e-4, 8e-4)
    clearances: tuple = (5e-5, 2e-4)
    refine_n_segments: int = 160
    refine_timestep: float = 5e-5
    static_check: bool = True
    edges: bool = False
    edge_members: int = 1
    factors: tuple = FACTORS
    protocol_freq: float = 2.5
    freq_step: float = 0.05
    step_seconds: float = 15.0
    hold_seconds: float = 60.0
    freq_up_stop: float = 4.5
    freq_down_stop: float = 0.8
    light_rod_mass: float = 0.002

    def __post_init__(self) -> None:
        require_positive(self, ("height_seconds", "timestep", "refine_timestep", "u_amp", "tip_mass", "roller_radius",
                     "freq_step", "step_seconds", "hold_seconds", "protocol_freq"))
        if not self.freqs:
            raise ParameterError("freqs must name at least one frequency [Hz]")
        for f in self.freqs:
            if not (math.isfinite(f) and 0.1 <= f <= 100):
                raise ParameterError(f"freqs: {f!r} Hz is outside [0.1, 100] Hz")
        if not (isinstance(self.average_periods, int) and self.average_periods >= 2):
            raise ParameterError(f"average_periods = {self.average_periods!r} must be an integer >= 2")
        if not (isinstance(self.edge_members, int) and 1 <= self.edge_members <= 64):
            raise ParameterError(f"edge_members = {self.edge_members!r} must be an integer in [1, 64]")
        unknown = [f for f in self.factors if f not in FACTORS]
        if unknown or len(set(self.factors)) != len(self.factors):
            raise ParameterError(f"factors = {', '.join(map(str, self.factors))!r} must be distinct names among "
                                 f"{', '.join(FACTORS)}")
        get_preset(self.system)                 # a known preset
        self.variants()                          # every variant's settings are valid

    @classmethod
    def tiny(cls, **over) -> "InertiaConfig":
        """A smoke-test grid (about a minute): one frequency, 2 s runs, one value per factor, no static check;
        protocols (with ``edges``) of 0.5 Hz steps every second after a 1 s hold."""
        base = dict(freqs=(2.5,), height_seconds=2.0, average_periods=3, tip_gyration_radii=(0.001, 0.02),
                    roller_pitches=(0.012,), contact_time_constants=(4e-4,), clearances=(), refine_n_segments=0,
                    refine_timestep=0.0001, static_check=False, freq_step=0.5, step_seconds=1.0, hold_seconds=1.0)
        base.update(over)
        return cls(**base)

    def params(self, freq: Optional[float] = None) -> SystemParameters:
        return get_preset(self.system, tip_mass=self.tip_mass, rod_mass=self.rod_mass, u_amp=self.u_amp,
                          zeta=self.zeta, freq=self.protocol_freq if freq is None else freq)

    def base_settings(self) -> ModelSettings:
        return ModelSettings(n_segments=self.n_segments, timestep=self.timestep)

    def variants(self) -> list:
        """The base first, then each chosen factor's other values."""
        b = self.base_settings()
        out = [Variant("base", None, "default", b)]
        out += [v for v in self._factor_variants(b) if v.factor in self.factors]
        return out

    def _factor_variants(self, b: ModelSettings) -> list:
        out = []
        for k in self.tip_gyration_radii:
            if abs(k - b.tip_gyration_radius) > 1e-12:
                out.append(Variant("tip_gyration_radius", k, f"{k * 1e3:g}mm", b.replace(tip_gyration_radius=k)))
        for pitch in self.roller_pitches:
            g = dataclasses.replace(b.guide, sleeve="rollers", roller_radius=self.roller_radius, roller_pitch=pitch,
                                    roller_count=max(2, int(math.ceil(0.1 / pitch))))
            out.append(Variant("sleeve", pitch, f"rollers-p{pitch * 1e3:g}mm", b.replace(collision="capsules", guide=g)))
        for tc in self.contact_time_constants:
            g = dataclasses.replace(b.guide, solref=(tc, b.guide.solref[1]))
            out.append(Variant("contact_time_constant", tc, f"{tc:g}s", b.replace(guide=g)))
        for c in self.clearances:
            out.append(Variant("clearance", c, f"{c * 1e3:g}mm", b.replace(guide=dataclasses.replace(b.guide, clearance=c))))
        if self.refine_n_segments and self.refine_n_segments != b.n_segments:
            out.append(Variant("n_segments", self.refine_n_segments, f"N{self.refine_n_segments}",
                               b.replace(n_segments=self.refine_n_segments)))
        if abs(self.refine_timestep - b.timestep) > 1e-15:
            out.append(Variant("timestep", self.refine_timestep, f"{self.refine_timestep:g}s",
                               b.replace(timestep=self.refine_timestep)))
        return out

    def light_rod(self) -> bool:
        """Whether the rod is light enough for both engines to share the reduced model's state."""
        return self.rod_mass <= self.light_rod_mass + 1e-12

    def edge_start(self, member: int = 0):
        """Edge member ``member``'s start for the chain: the reduced orbit at ``protocol_freq`` (light rod) or
        the mass continuation (heavier), its tip offset by member * PERTURBATION."""
        base = OrbitStart() if self.light_rod() else MassContinuationStart(light_rod_mass=self.light_rod_mass)
        return perturbed(base, member, PERTURBATION)

    def start_for(self, freq: float):
        """The start both engines use at ``freq``: the shared reduced state (light rod) or, for the chain of a
        heavier rod, the mass continuation (the reduced model then starts from its own orbit)."""
        if self.light_rod():
            st, how = common_start(self.params(), freq, self.protocol_freq)
            return st, st, how
        return MassContinuationStart(light_rod_mass=self.light_rod_mass), OrbitStart(), "mass continuation"

    def protocol_kw(self, direction: str) -> dict:
        return dict(freq_stop=self.freq_up_stop if direction == "up" else self.freq_down_stop,
                    freq_step=self.freq_step, step_seconds=self.step_seconds, hold_seconds=self.hold_seconds)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def static_task(settings: ModelSettings, ell: float = 0.4, tip_force: float = 5.0) -> dict:
    """The static configurational-force check of :func:`mjsim.validation.eshelby_static` with ``settings``'s
    guide and ds (exp130 strip shortened to ell + 0.15 m)."""
    from .validation import eshelby_static
    base = get_preset("exp130")
    L = ell + 0.15
    short = base.replace(rod_length=L, rod_mass=base.rod_density * L)
    ds = base.rod_length / settings.n_segments
    st = settings.replace(n_segments=max(4, int(round(L / ds))))
    r = eshelby_static(ell, tip_force, short, st)
    return {"row": {k: v for k, v in r.items() if not isinstance(v, (dict, list))}}


def inertia_tasks(cfg: InertiaConfig) -> list:
    tasks = []
    red = ReducedEngine()
    p0 = cfg.params()
    for f in cfg.freqs:
        st_mj, st_red, _ = cfg.start_for(f)
        p = p0.replace(freq=f)
        tasks.append(Task(f"reduced-f{f:.2f}", "reduced.tasks:height",
                          dict(engine=red, params=p, start=st_red, duration=cfg.height_seconds,
                               average_periods=cfg.average_periods, label="reduced")))
        for tag, h in (("h", cfg.timestep), ("h-refined", cfg.refine_timestep)):
            # the reduced counterpart of the integrator's damping: zeta + zeta_num, zeta_num = pi f h
            tasks.append(Task(f"reduced-zeta_num-{tag}-f{f:.2f}", "reduced.tasks:height",
                              dict(engine=red, params=p.replace(zeta=p.zeta + math.pi * f * h), start=st_red,
                                   duration=cfg.height_seconds, average_periods=cfg.average_periods,
                                   label=f"reduced zeta + pi f h, h = {h:g} s")))
    for v in cfg.variants():
        eng = MujocoEngine(n_segments=v.settings.n_segments, timestep=v.settings.timestep, settings=v.settings)
        for f in cfg.freqs:
            st_mj, _, _ = cfg.start_for(f)
            tasks.append(Task(f"mujoco-{v.key}-f{f:.2f}", "reduced.tasks:height",
                              dict(engine=eng, params=p0.replace(freq=f), start=st_mj, duration=cfg.height_seconds,
                                   average_periods=cfg.average_periods, label=v.key)))
        if cfg.edges:
            for direction in ("up", "down"):
                for j in range(cfg.edge_members):
                    tasks.append(Task(f"edge-{direction}-mujoco-{v.key}-k{j}", "reduced.tasks:protocol",
                                      dict(engine=eng, params=p0, kind="frequency", start=cfg.edge_start(j),
                                           label=v.key, **cfg.protocol_kw(direction))))
        if cfg.static_check and v.factor in ("base", "sleeve"):
            tasks.append(Task(f"static-{v.key}", "mjsim.inertia_study:static_task", dict(settings=v.settings)))
    if cfg.edges:
        for direction in ("up", "down"):
            tasks.append(Task(f"edge-{direction}-reduced", "reduced.tasks:protocol",
                              dict(engine=red, params=p0, kind="frequency", start=OrbitStart(), label="reduced",
                                   **cfg.protocol_kw(direction))))
    return tasks


def _edge_cell(row: dict):
    """A protocol row as the edge table shows it: f_cr [Hz] where the rod was lost, '> f' where it was still
    sustained at the protocol's end, 'diverged at f' where a numerical failure ended the run."""
    f = critical_of(row)
    if f is not None:
        return f
    if row.get("outcome") == "diverged":
        return f"diverged at {end_of(row)}"
    return f"> {row.get('last_sustained_value')}"


def _cells(rows: list) -> dict:
    """Each member's table cell, and the last frequency [Hz] of each member still sustained at its end."""
    return {"cells": [_edge_cell(r) for r in rows],
            "beyond": [float(r["last_sustained_value"]) for r in rows
                       if r.get("outcome") == "sustained" and r.get("last_sustained_value") is not None]}


def run_inertia(cfg: InertiaConfig, out_dir, *, jobs: Optional[int] = None, scheduler: Optional[str] = None,
                progress: bool = False, report_only: bool = False) -> dict:
    """Run (or resume) the study into ``out_dir``; write its report; return ``inertia.json``'s content."""
    out = Path(out_dir)
    r = run_or_read(inertia_tasks(cfg), out, report_only=report_only, jobs=jobs, scheduler=scheduler,
                    progress=progress, manifest={"study": "inertia", "config": cfg.to_dict()}, desc="inertia")
    s = write_inertia_report(cfg, out, r.outcomes, missing=r.missing, failed=r.failed)
    s["execution"] = r.execution
    write_json(out / "inertia.json", s)
    return s


def _val(outcomes, key):
    o = outcomes.get(key)
    return o.value if (o is not None and o.status == "done" and o.value) else None


def analyse(cfg: InertiaConfig, outcomes: dict) -> dict:
    rows = []
    red = {f: _val(outcomes, f"reduced-f{f:.2f}") for f in cfg.freqs}
    base = {f: _val(outcomes, f"mujoco-base=default-f{f:.2f}") for f in cfg.freqs}
    for v in cfg.variants():
        for f in cfg.freqs:
            r = _val(outcomes, f"mujoco-{v.key}-f{f:.2f}")
            row = {"factor": v.factor, "value": v.value, "label": v.label, "freq": f,
                   "outcome": "not run" if r is None else r["row"]["outcome"],
                   "ell_mean": None if r is None else r["row"].get("ell_mean"),
                   "ell_min": None if r is None else r["row"].get("ell_min"),
                   "ell_max": None if r is None else r["row"].get("ell_max"),
                   "poincare_spread": None if r is None else r["row"].get("poincare_spread"),
                   "wall": None if r is None else r["row"].get("wall")}
            e_red = red[f]["row"].get("ell_mean") if red[f] else None
            e_base = base[f]["row"].get("ell_mean") if base[f] else None
            row["ell_reduced"] = e_red
            row["rel_to_reduced"] = (row["ell_mean"] / e_red - 1.0) if (row["ell_mean"] and e_red) else None
            row["rel_to_base"] = (row["ell_mean"] / e_base - 1.0) if (row["ell_mean"] and e_base) else None
            if v.factor == "timestep" or v.factor == "base":
                tag = "h-refined" if v.factor == "timestep" else "h"
                z = _val(outcomes, f"reduced-zeta_num-{tag}-f{f:.2f}")
                row["ell_reduced_zeta_num"] = z["row"].get("ell_mean") if z else None
            row["ell_mean_text"] = f"{row['ell_mean']:.4f} m" if row["ell_mean"] else str(row["outcome"])
            rows.append(row)
    static = {}
    for v in cfg.variants():
        s = _val(outcomes, f"static-{v.key}")
        if s:
            static[v.key] = s["row"]
    edges = {}
    for v in cfg.variants():
        for direction in ("up", "down"):
            runs = [_val(outcomes, f"edge-{direction}-mujoco-{v.key}-k{j}") for j in range(cfg.edge_members)]
            rows_ = [r["row"] for r in runs if r]
            if rows_:
                edges.setdefault(v.key, {"factor": v.factor, "value": v.value, "label": v.label})[direction] = {
                    **member_dist(rows_), **_cells(rows_)}
    for direction in ("up", "down"):
        e = _val(outcomes, f"edge-{direction}-reduced")
        if e:
            edges.setdefault("reduced", {"factor": "reduced", "value": None, "label": "reduced"})[direction] = {
                **member_dist([e["row"]]), **_cells([e["row"]])}
    return {"rows": rows, "static": static, "edges": edges}


def _edge_text(d: Optional[dict]) -> str:
    """An edge cell of the report: the median and range of the members that lost the rod, and every member."""
    if not d:
        return "–"
    cells = ", ".join(f"{c:g}" if isinstance(c, float) else str(c) for c in d["cells"])
    if d["median"] is None:
        return cells
    if len(d["cells"]) == 1:
        return f"{d['median']:g}"
    return f"{d['median']:g} ({d['min']:g}–{d['max']:g}; {cells})"


def _shift_text(d: Optional[dict], base: Optional[dict]) -> str:
    """A variant's edge shift against the base: the difference of the medians [Hz], and whether the two sets of
    members are apart (their min-max ranges do not overlap) or overlap (a shift the members do not resolve)."""
    if not d or not base or d.get("median") is None or base.get("median") is None:
        return "–"
    apart = d["min"] > base["max"] or d["max"] < base["min"]
    return f"{d['median'] - base['median']:+.3f} ({'apart' if apart else 'overlap'})"


def write_inertia_report(cfg: InertiaConfig, out: Path, outcomes: dict, missing=None, failed=None) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    a = analyse(cfg, outcomes)
    figs = _figure(cfg, out, a) + _edge_figure(cfg, out, a["edges"])
    s = {"study": "inertia", "config": cfg.to_dict(), **a, "figures": figs, "missing_tasks": list(missing or []),
         "failed_tasks": dict(failed or {})}
    write_text_atomic(out / "report.md", _markdown(cfg, s))
    return s


def _pct(v):
    return "–" if v is None else f"{v * 100:+.2f} %"


def _markdown(cfg: InertiaConfig, s: dict) -> str:
    p = cfg.params()
    L = ["# `sleeve inertia`: what else the reduced model leaves out", "",
         f"Rod: m_L = {p.tip_mass * 1e3:g} g, gamma L = {p.rod_mass * 1e3:g} g, u = {p.u_amp * 1e3:g} mm, "
         f"zeta = {p.zeta}. Base chain: N = {cfg.n_segments}, h = {cfg.timestep:g} s, walls and flare, tip k = 1 mm, "
         f"contact time constant 2e-4 s, no clearance. Runs of {cfg.height_seconds:g} s, ell over the last "
         f"{cfg.average_periods} periods; both engines from the same start at each frequency.", "",
         "| factor | value | f [Hz] | chain ell_mean [m] | vs base | vs reduced | reduced [m] | strobe spread | outcome |",
         "|---|---|---|---|---|---|---|---|---|"]
    for r in s["rows"]:
        L.append(f"| {r['factor']} | {r['label']} | {r['freq']:.2f} | "
                 f"{'–' if r['ell_mean'] is None else format(r['ell_mean'], '.4f')} | {_pct(r['rel_to_base'])} | "
                 f"{_pct(r['rel_to_reduced'])} | {'–' if r['ell_reduced'] is None else format(r['ell_reduced'], '.4f')} | "
                 f"{'–' if r['poincare_spread'] is None else format(r['poincare_spread'], '.3f')} | {r['outcome']} |")
    z = [r for r in s["rows"] if r.get("ell_reduced_zeta_num") is not None]
    if z:
        L += ["", "## The integrator's damping, reduced counterpart", "",
              "The reduced model with zeta + pi f h (the discrete integrator's numerical damping, measured by free "
              "decay) beside the chain at that h:", "", "| h | f [Hz] | chain [m] | reduced, zeta + pi f h [m] |",
              "|---|---|---|---|"]
        for r in z:
            h = cfg.refine_timestep if r["factor"] == "timestep" else cfg.timestep
            L.append(f"| {h:g} s | {r['freq']:.2f} | {'–' if r['ell_mean'] is None else format(r['ell_mean'], '.4f')} | "
                     f"{r['ell_reduced_zeta_num']:.4f} |")
    if s["static"]:
        L += ["", "## Static check of each sleeve", "",
              "Cell-averaged held axial force of the static cantilever (ell = 0.4 m, P = 5 N, gravity off) against "
              "-dPi/d ell (energy) and against P sin theta_L (the continuous theory, M^2/(2B) at a sharp exit):", "",
              "| sleeve | force mean [N] | -dPi/d ell [N] | P sin theta_L [N] | mean vs theory | detent p-p |",
              "|---|---|---|---|---|---|"]
        bad = []
        for k, r in s["static"].items():
            L.append(f"| {k} | {r['force_mean']:.4f} | {r['force_energy']:.4f} | {r['force_exact']:.4f} | "
                     f"{_pct(r['mean_rel_error'])} | {r['detent_peak_to_peak_rel'] * 100:.0f} % |")
            if abs(r["mean_rel_error"]) > STATIC_TOL:
                bad.append(k)
        if bad:
            L += ["", f"**Not validated:** {', '.join(bad)} miss the continuous theory by more than "
                  f"{STATIC_TOL * 100:g} %, so their height rows measure the chain on that sleeve, not a smooth "
                  "strip on it."]
    if s["edges"]:
        L += ["", "## Island edges, protocol (ii)", "",
              f"From {cfg.protocol_freq:g} Hz after a {cfg.hold_seconds:g} s hold, {cfg.freq_step:g} Hz every "
              f"{cfg.step_seconds:g} s; the chain {cfg.edge_members} member(s) per model, starts "
              f"{PERTURBATION:g} m apart: median (min–max; each member) of the frequencies at which the rod "
              "was lost ('> f': still sustained at the protocol's end). The chain at the base numerics "
              f"(N = {cfg.n_segments}, h = {cfg.timestep:g} s) is not the converged chain of `sleeve crosscheck`: "
              "these edges measure what each factor moves, against the base. A shift is the difference of the medians; "
              "'overlap' says the variant's members and the base's overlap in range, so the shift is not resolved "
              "by these members; 'apart' says they do not.", "",
              "| model | up [Hz] | down [Hz] | up − base [Hz] | down − base [Hz] |", "|---|---|---|---|---|"]
        base = next((e for e in s["edges"].values() if e["factor"] == "base"), {})
        for k, e in s["edges"].items():
            shifts = [_shift_text(e.get(direction), base.get(direction)) if e["factor"] not in ("base", "reduced")
                      else "–"
                      for direction in ("up", "down")]
            L.append(f"| {k} | {_edge_text(e.get('up'))} | {_edge_text(e.get('down'))} | {shifts[0]} | {shifts[1]} |")
    if s["figures"]:
        L += ["", "## Figures", ""] + [f"![{f}]({f})" for f in s["figures"]]
    if s.get("missing_tasks"):
        L += ["", f"## Not yet run ({len(s['missing_tasks'])} tasks)", "", ", ".join(s["missing_tasks"])]
    if s.get("failed_tasks"):
        L += ["", "## Failed tasks", ""] + [f"- {k}: {v}" for k, v in s["failed_tasks"].items()]
    return "\n".join(L) + "\n"


def _figure(cfg: InertiaConfig, out: Path, a: dict) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    factors = [f for f in dict.fromkeys(r["factor"] for r in a["rows"]) if f != "base"]
    if not factors or not any(r["ell_mean"] for r in a["rows"]):
        return []
    fig, axes = plt.subplots(1, len(factors), figsize=(3.4 * len(factors), 3.6), squeeze=False, sharey=True)
    colors = plt.get_cmap("viridis")(np.linspace(0.1, 0.9, len(cfg.freqs)))
    for ax, fac in zip(axes[0], factors):
        labels = ["default"] + [r["label"] for r in a["rows"] if r["factor"] == fac and r["freq"] == cfg.freqs[0]]
        for c, f in zip(colors, cfg.freqs):
            base = [r for r in a["rows"] if r["factor"] == "base" and r["freq"] == f]
            rows = base + [r for r in a["rows"] if r["factor"] == fac and r["freq"] == f]
            y = [r["rel_to_reduced"] * 100 if r["rel_to_reduced"] is not None else np.nan for r in rows]
            ax.plot(range(len(rows)), y, "o-", color=c, label=f"{f:g} Hz")
        ax.axhline(0.0, color="tab:blue", lw=1)
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=35, ha="right", fontsize=7)
        ax.set_title(fac, fontsize=9)
    axes[0][0].set_ylabel("chain ell_mean / reduced - 1 [%]")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "sensitivity.png", dpi=120)
    plt.close(fig)
    return ["sensitivity.png"]


def _edge_figure(cfg: InertiaConfig, out: Path, edges: dict) -> list:
    """edges.png: each factor's island edges (every member, median and min-max over the members) beside the
    base's, a member still sustained at the protocol's end as an open triangle pointing past its last
    frequency, the reduced model's as a dashed line (dotted where still sustained); one row per direction."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chain = {k: e for k, e in edges.items() if k != "reduced"}
    if not any(e.get(d) for e in chain.values() for d in ("up", "down")):
        return []
    factors = [f for f in dict.fromkeys(e["factor"] for e in chain.values()) if f != "base"] or ["base"]
    fig, axes = plt.subplots(2, len(factors), figsize=(3.4 * len(factors), 5.6), squeeze=False, sharey="row")
    for col, fac in enumerate(factors):
        models = [e for e in chain.values() if e["factor"] == "base"]
        models += [e for e in chain.values() if e["factor"] == fac and fac != "base"]
        for row, direction in enumerate(("up", "down")):
            ax = axes[row][col]
            marker = "^" if direction == "up" else "v"
            for i, e in enumerate(models):
                d = e.get(direction) or {}
                lost = [f for f in d.get("values", []) if f is not None]
                ax.plot([i + 0.15] * len(lost), lost, ".", color="0.35", ms=5)
                ax.plot([i + 0.15] * len(d.get("beyond", [])), d.get("beyond", []), marker, mfc="none", color="0.35",
                        ms=6)
                if d.get("median") is not None:
                    ax.errorbar([i], [d["median"]], yerr=[[d["median"] - d["min"]], [d["max"] - d["median"]]],
                                fmt="o", color="tab:orange", capsize=3)
            red = edges.get("reduced", {}).get(direction) or {}
            if red.get("median") is not None:
                ax.axhline(red["median"], color="tab:blue", ls="--", lw=1, label="reduced model")
            for f in red.get("beyond", []):
                ax.axhline(f, color="tab:blue", ls=":", lw=1, label="reduced model: still sustained")
            ax.set_xticks(range(len(models)))
            ax.set_xticklabels([e["label"] for e in models], rotation=35, ha="right", fontsize=7)
            if row == 0:
                ax.set_title(fac, fontsize=9)
        for row in (0, 1):
            axes[row][col].set_xlim(-0.5, len(models) - 0.5)
    axes[0][0].set_ylabel("upper edge (protocol up) [Hz]")
    axes[1][0].set_ylabel("lower edge (protocol down) [Hz]")
    if edges.get("reduced"):
        axes[0][0].legend(fontsize=7)
    fig.suptitle(f"chain: each member (grey dots, beside), median and range (orange)\nover {cfg.edge_members} member(s); "
                 f"open triangles: still sustained at the protocol's end", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "edges.png", dpi=120)
    plt.close(fig)
    return ["edges.png"]
