"""`sleeve critical-curves`: u_amp,cr(f) of the experimental rods, the chain against every lumping rule.

The paper's type (i) experiments (its Fig. 3) report critical amplitudes from 2.5 to 17 Hz for both rods,
while the reduced model under paper lumping sustains motion only inside a low-frequency island. This study
asks whether the chain's distributed inertia sustains what the reduced model cannot:

* the reduced model: :func:`reduced.sweep.critical_curve` for each rod and each rule in ``rules``
  (protocol (i), amplitude lowered by ``u_step`` every ``step_seconds`` from a sustained start found by
  continuation or fresh starts at amplitudes up to ``u_max``), on ``freqs``;
* the chain, at each of ``mujoco_freqs``: a sustained start is sought at each amplitude of ``u_starts``
  (mass continuation from the light rod's reduced orbit; then hold-and-release of the real rod at
  ell_m^-; then the reduced model's own settled orbit of the real rod under each rule of
  ``orbit_rules``, where that rule has one), each checked over ``settle_seconds``; from the first that
  holds, protocol (i) runs down. Each chain frequency of ``ds_check_freqs`` (default all) is run again
  at 2N, with its own starts: the row's convergence in ds.
  Where none holds, the row says so and what was tried: that is the answer at that frequency (the chain,
  like the reduced model, found nothing to sustain), not a missing value.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from reduced.engine import HoldStart, MassContinuationStart, OrbitStart, ReducedEngine, default_ell_hold
from reduced.execution import Task, run_or_read
from reduced.io import write_json, write_text_atomic
from reduced.parameters import (LUMPING_RULES, ParameterError, SystemParameters, check_rule_damper, get_preset,
                               require_positive, study_damper_mass)
from reduced.sweep import critical_of

from .engine import MujocoEngine
from .report import damper_note

__all__ = ["CriticalConfig", "run_critical", "critical_tasks", "reduced_curve_task", "mujoco_point_task"]


@dataclass(frozen=True)
class CriticalConfig:
    """Grid and numerics of ``sleeve critical-curves`` (SI units).

    Parameters
    ----------
    systems : tuple of str
        Presets of the rods (exp130, exp303: m_L = 130 / 303 g, gamma L = 67 g).
    rules : tuple of str
        Reduced-model lumping rules.
    rule_damper : {'paper', 'rule'}
        The rules' tip damper (``SystemParameters.damper_mass``): 'paper' (default) the chain's,
        m_c = m_L + gamma L; 'rule' each rule's own lateral mass (stores written before this option).
    freq_start, freq_stop, freq_step : float
        The reduced model's frequency grid [Hz].
    mujoco_freqs : tuple of float
        Frequencies at which the chain is probed [Hz].
    u_start, u_max, u_step : float
        Amplitude of the continuation sweep, the largest tried for a sustained start, protocol (i)'s step [m].
    u_starts : tuple of float
        Amplitudes at which the chain seeks a sustained start [m], in order.
    orbit_rules : tuple of str
        Lumping rules whose reduced orbit of the real rod the chain is started on (in order) when the mass
        continuation and the hold-and-release start fail at an amplitude: where a rule sustains motion that
        the chain's own routes do not reach, this asks whether the chain holds the rule's state.
    step_seconds, hold_seconds, settle_seconds : float
        Protocol (i)'s seconds per step and initial hold; the chain's start check [s].
    n_segments, timestep : int, float
        The chain's N and h [s].
    ds_check_freqs : tuple of float, optional
        Chain frequencies [Hz] that are run a second time at 2N (ds / 2), the rows' convergence column
        (default None: every one of ``mujoco_freqs``; () for none).
    mass_step, mass_settle_seconds : float
        The mass continuation's step [kg] and settle [s].
    """

    systems: tuple = ("exp130", "exp303")
    rules: tuple = ("none", "paper", "rayleigh", "elastica")
    rule_damper: str = "paper"
    freq_start: float = 2.5
    freq_stop: float = 17.0
    freq_step: float = 0.5
    mujoco_freqs: tuple = (2.5, 3.0, 5.0, 8.0, 10.5, 12.0, 17.0)
    u_start: float = 0.005
    u_max: float = 0.010
    u_step: float = 1e-4
    u_starts: tuple = (0.005, 0.0075, 0.010)
    orbit_rules: tuple = ("elastica", "rayleigh", "paper", "none")
    step_seconds: float = 10.0
    hold_seconds: float = 60.0
    settle_seconds: float = 10.0
    n_segments: int = 80
    timestep: float = 1e-4
    ds_check_freqs: Optional[tuple] = None
    mass_step: float = 0.010
    mass_settle_seconds: float = 5.0
    zeta: float = 0.005

    def __post_init__(self) -> None:
        check_rule_damper(self.rule_damper)
        require_positive(self, ("freq_start", "freq_stop", "freq_step", "u_start", "u_max", "u_step", "step_seconds",
                     "hold_seconds", "settle_seconds", "timestep", "mass_step", "mass_settle_seconds"))
        if self.freq_stop < self.freq_start:
            raise ParameterError(f"freq_stop = {self.freq_stop} Hz must be >= freq_start = {self.freq_start} Hz")
        if self.u_max < self.u_start:
            raise ParameterError(f"u_max = {self.u_max} m must be >= u_start = {self.u_start} m")
        for s in self.systems:
            get_preset(s)
        for name in ("rules", "orbit_rules"):
            for r in getattr(self, name):
                if r not in LUMPING_RULES:
                    raise ParameterError(f"{name}: {r!r} is not one of {LUMPING_RULES}")
        for f in self.mujoco_freqs:
            if not (math.isfinite(f) and 0.1 <= f <= 100):
                raise ParameterError(f"mujoco_freqs: {f!r} Hz is outside [0.1, 100] Hz")
        for f in self.checked_freqs():
            if not any(abs(f - g) < 1e-9 for g in self.mujoco_freqs):
                raise ParameterError(f"ds_check_freqs: {f!r} Hz is not one of mujoco_freqs {self.mujoco_freqs}")
        MujocoEngine(n_segments=self.n_segments, timestep=self.timestep)
        MujocoEngine(n_segments=2 * self.n_segments, timestep=self.timestep)

    @classmethod
    def tiny(cls, **over) -> "CriticalConfig":
        """Smoke test: exp130 only, two rules, 2.5-3.0 Hz, one chain frequency outside every island."""
        base = dict(systems=("exp130",), rules=("paper", "none"), freq_start=2.5, freq_stop=3.0, freq_step=0.5,
                    mujoco_freqs=(8.0,), u_starts=(0.010,), orbit_rules=("paper",), step_seconds=2.0, hold_seconds=4.0, settle_seconds=2.0,
                    u_step=1e-3, mass_settle_seconds=1.0, mass_step=0.067)
        base.update(over)
        return cls(**base)

    def checked_freqs(self) -> tuple:
        """The chain frequencies [Hz] rerun at 2N."""
        return tuple(self.mujoco_freqs) if self.ds_check_freqs is None else tuple(self.ds_check_freqs)

    def params(self, system: str, lumping="paper", freq: float = 2.5, u_amp: Optional[float] = None):
        return get_preset(system, lumping=lumping, freq=freq, zeta=self.zeta,
                          u_amp=self.u_start if u_amp is None else u_amp,
                          damper_mass=study_damper_mass(lumping, self.rule_damper))

    def freqs(self) -> tuple:
        from reduced.sweep import frequency_grid
        return tuple(float(f) for f in frequency_grid(self.freq_start, self.freq_stop, self.freq_step))

    def protocol_kw(self) -> dict:
        return dict(u_step=self.u_step, step_seconds=self.step_seconds, hold_seconds=self.hold_seconds)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def reduced_curve_task(params: SystemParameters, freqs: tuple, u_start: float, u_max: float, protocol_kw: dict) -> dict:
    """One reduced critical curve (:func:`reduced.sweep.critical_curve`); row per frequency in ``points``."""
    from reduced.sweep import critical_curve
    c = critical_curve(params, freqs, u_start=u_start, u_max=u_max, progress=False, engine=ReducedEngine(), **protocol_kw)
    return {"row": {"lumping": str(params.lumping), "tip_mass": params.tip_mass,
                    "n_sustained": int(np.isfinite(c.u_critical).sum()), "n_freqs": len(freqs)},
            "points": c.summary()["points"]}


def _start_attempts(p: SystemParameters, engine: MujocoEngine, mass_start: MassContinuationStart,
                    settle_seconds: float, orbit_rules: tuple):
    """(label, attempt) pairs in the order tried at one amplitude; attempt() -> (state or None, reason)."""
    from .engine import mass_continuation

    def continuation():
        return mass_continuation(p, engine, mass_start)[0], None

    def checked(params, start):
        res = engine.run(params, settle_seconds, start)
        return (res.final_state if res.outcome == "sustained" else None), res.outcome

    yield "mass-continuation", continuation
    yield "hold", lambda: checked(p, HoldStart(ell_hold=default_ell_hold(p)))
    for rule in orbit_rules:
        # the chain ignores the lumping (its rod has its own mass); the rule only picks the reduced orbit
        yield f"orbit-{rule}", lambda rule=rule: checked(p.replace(lumping=rule), OrbitStart())


def mujoco_point_task(params: SystemParameters, engine: MujocoEngine, u_starts: tuple, settle_seconds: float,
                      mass_start: MassContinuationStart, protocol_kw: dict, orbit_rules: tuple = ()) -> dict:
    """The chain's u_amp,cr at ``params.freq``: the first start over ``u_starts`` (mass continuation, then
    hold-and-release, then each rule's reduced orbit) that is sustained over ``settle_seconds`` and through
    the protocol's hold, then protocol (i) down from it. Row: u_amp_critical [m] (None: no start held)."""
    from reduced.tasks import protocol
    from .engine import MassContinuationFailed

    tried = []
    for u in u_starts:
        p = params.replace(u_amp=u)
        for label, attempt in _start_attempts(p, engine, mass_start, settle_seconds, orbit_rules):
            try:
                state, reason = attempt()
            except (MassContinuationFailed, ParameterError) as e:
                state, reason = None, str(e)[:200]
            tried.append({"u_amp": u, "start": label, "ok": state is not None,
                          **({"reason": reason} if reason else {})})
            if state is None:
                continue
            out = protocol(engine, p, "amplitude", state, label="chain", u_start=u, **protocol_kw)
            if out["row"]["last_sustained_value"] is None:
                # lost in the protocol's own hold at u: the start was a transient, not a sustained state
                tried[-1].update(ok=False, reason=f"{out['row']['outcome']} in the protocol's hold")
                continue
            out["row"].update(freq=params.freq, tip_mass=params.tip_mass, u_amp_start=u, start=label)
            out["tried"] = tried
            return out
    return {"row": {"engine": engine.name, "kind": "amplitude", "freq": params.freq, "tip_mass": params.tip_mass,
                    "u_amp_critical": None, "outcome": "no sustained start", "u_amp_start": None, "start": None},
            "tried": tried}


def _sys_key(s: str) -> str:
    return s.replace("_", "-")


def critical_tasks(cfg: CriticalConfig) -> list:
    tasks = []
    freqs = cfg.freqs()
    for s in cfg.systems:
        for rule in cfg.rules:
            tasks.append(Task(f"reduced-{_sys_key(s)}-{rule}", "mjsim.critical_study:reduced_curve_task",
                              dict(params=cfg.params(s, rule), freqs=freqs, u_start=cfg.u_start, u_max=cfg.u_max,
                                   protocol_kw=cfg.protocol_kw())))
    ms = MassContinuationStart(mass_step=cfg.mass_step, settle_seconds=cfg.mass_settle_seconds)
    for n, checks in ((cfg.n_segments, cfg.mujoco_freqs), (2 * cfg.n_segments, cfg.checked_freqs())):
        eng = MujocoEngine(n_segments=n, timestep=cfg.timestep)
        for s in cfg.systems:
            for f in checks:
                tasks.append(Task(_mujoco_key(cfg, s, f, n), "mjsim.critical_study:mujoco_point_task",
                                  dict(params=cfg.params(s, "paper", f), engine=eng, u_starts=tuple(cfg.u_starts),
                                       settle_seconds=cfg.settle_seconds, mass_start=ms, protocol_kw=cfg.protocol_kw(),
                                       orbit_rules=tuple(cfg.orbit_rules))))
    return tasks


def _mujoco_key(cfg: CriticalConfig, system: str, freq: float, n_segments: int) -> str:
    return f"mujoco-{_sys_key(system)}-f{freq:.2f}" + ("" if n_segments == cfg.n_segments else f"-N{n_segments}")


def run_critical(cfg: CriticalConfig, out_dir, *, jobs: Optional[int] = None, scheduler: Optional[str] = None,
                 progress: bool = False, report_only: bool = False) -> dict:
    out = Path(out_dir)
    r = run_or_read(critical_tasks(cfg), out, report_only=report_only, jobs=jobs, scheduler=scheduler,
                    progress=progress, manifest={"study": "critical-curves", "config": cfg.to_dict()},
                    desc="critical curves")
    s = _summary(cfg, r.outcomes)
    s.update(execution=r.execution, failed_tasks=r.failed, missing_tasks=r.missing)
    s["figures"] = _figure(cfg, out, s)
    write_text_atomic(out / "report.md", _markdown(cfg, s))
    write_json(out / "critical.json", s)
    return s


def _point(value: dict) -> dict:
    """What the summary keeps of one chain point task's result."""
    r = value["row"]
    # a run that diverged (a numerical failure) has no u_cr; its outcome column says so
    return {"u_amp_critical": critical_of(r), "outcome": r.get("outcome"),
            "u_amp_start": r.get("u_amp_start"), "start": r.get("start"), "tried": value.get("tried", [])}


def _summary(cfg: CriticalConfig, outcomes: dict) -> dict:
    red, mj = {}, {}
    for s in cfg.systems:
        for rule in cfg.rules:
            o = outcomes.get(f"reduced-{_sys_key(s)}-{rule}")
            if o is not None and o.status == "done":
                red.setdefault(s, {})[rule] = o.value["points"]
        for f in cfg.mujoco_freqs:
            o = outcomes.get(_mujoco_key(cfg, s, f, cfg.n_segments))
            if o is not None and o.status == "done":
                pt = {"freq": f, **_point(o.value)}
                c = outcomes.get(_mujoco_key(cfg, s, f, 2 * cfg.n_segments))
                if c is not None and c.status == "done":
                    pt["ds_check"] = {"n_segments": 2 * cfg.n_segments, **_point(c.value)}
                mj.setdefault(s, []).append(pt)
    # where the chain sustains at a frequency at which a rule has no sustained start (and the reverse)
    findings = []
    for s, pts in mj.items():
        for p in pts:
            chain_holds = p["u_amp_start"] is not None
            for rule, rp in red.get(s, {}).items():
                q = next((x for x in rp if abs(x["freq"] - p["freq"]) < 1e-9), None)
                if q is None:
                    continue
                rule_holds = q["u_amp_start"] is not None
                if chain_holds != rule_holds:
                    findings.append({"system": s, "freq": p["freq"], "rule": rule, "chain_sustains": chain_holds,
                                     "rule_sustains": rule_holds})
    return {"study": "critical-curves", "config": cfg.to_dict(), "reduced": red, "mujoco": mj, "disagreements": findings}


def _markdown(cfg: CriticalConfig, s: dict) -> str:
    L = ["# `sleeve critical-curves`: u_amp,cr(f), the chain against every lumping rule", "",
         f"Protocol (i): amplitude lowered by {cfg.u_step * 1e3:g} mm every {cfg.step_seconds:g} s after a "
         f"{cfg.hold_seconds:g} s hold, from a sustained start at up to {cfg.u_max * 1e3:g} mm. Chain: N = "
         f"{cfg.n_segments}, h = {cfg.timestep:g} s, starts sought at {', '.join(f'{u * 1e3:g}' for u in cfg.u_starts)} mm "
         "(mass continuation, then hold-and-release"
         + (f", then the reduced orbit under {', '.join(cfg.orbit_rules)}" if cfg.orbit_rules else "") + "). "
         + damper_note(cfg.rule_damper), ""]
    for sname in cfg.systems:
        L += [f"## {sname}", "", "Reduced model: frequencies with a sustained start, and u_cr there [mm]:", ""]
        for rule, pts in s["reduced"].get(sname, {}).items():
            held = [p for p in pts if p["u_amp_start"] is not None]
            txt = ", ".join(f"{p['freq']:g}: {'–' if p['u_amp_critical'] is None else format(p['u_amp_critical'] * 1e3, '.1f')}"
                            for p in held) or "none"
            L.append(f"- `{rule}`: {len(held)} of {len(pts)} frequencies: {txt}")
        L += ["", f"| chain f [Hz] | start | from u [mm] | u_cr [mm] | outcome | at 2N = {2 * cfg.n_segments}: u_cr [mm], "
              "outcome (start) | tried (N) |", "|---|---|---|---|---|---|---|"]
        for p in s["mujoco"].get(sname, []):
            tried = "; ".join(f"{t['start']} {t['u_amp'] * 1e3:g} mm: {'ok' if t['ok'] else 'no'}" for t in p["tried"])
            c = p.get("ds_check")
            conv = "not run" if c is None else \
                f"{_mm(c['u_amp_critical'])}, {c['outcome']} ({c['start'] or 'no start held'})"
            L.append(f"| {p['freq']:g} | {p['start'] or '–'} | {'–' if p['u_amp_start'] is None else format(p['u_amp_start'] * 1e3, 'g')} | "
                     f"{_mm(p['u_amp_critical'])} | {p['outcome']} | {conv} | {tried} |")
        L.append("")
    if s["disagreements"]:
        L += ["## Where the chain and a rule disagree on whether anything is sustained", ""]
        for d in s["disagreements"]:
            L.append(f"- {d['system']} at {d['freq']:g} Hz: chain {'sustains' if d['chain_sustains'] else 'finds nothing'}, "
                     f"`{d['rule']}` {'sustains' if d['rule_sustains'] else 'finds nothing'}")
    else:
        L += ["At every frequency the chain probed, it and every rule agree on whether a sustained state exists."]
    if s.get("figures"):
        L += ["", "## Figures", ""] + [f"![{f}]({f})" for f in s["figures"]]
    if s.get("missing_tasks"):
        L += ["", f"Not yet run: {', '.join(s['missing_tasks'])}"]
    if s.get("failed_tasks"):
        L += ["", "## Failed tasks", ""] + [f"- {k}: {v}" for k, v in s["failed_tasks"].items()]
    return "\n".join(L) + "\n"


def _mm(u: Optional[float]) -> str:
    return "–" if u is None else f"{u * 1e3:.1f}"


def _figure(cfg: CriticalConfig, out: Path, s: dict) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not s["reduced"] and not s["mujoco"]:
        return []
    out.mkdir(parents=True, exist_ok=True)
    colors = {"none": "tab:purple", "paper": "tab:blue", "rayleigh": "tab:green", "elastica": "tab:brown"}
    fig, axes = plt.subplots(1, len(cfg.systems), figsize=(5.5 * len(cfg.systems), 4), squeeze=False, sharey=True)
    for ax, sname in zip(axes[0], cfg.systems):
        for rule, pts in s["reduced"].get(sname, {}).items():
            f = np.array([p["freq"] for p in pts])
            u = np.array([np.nan if p["u_amp_critical"] is None else p["u_amp_critical"] * 1e3 for p in pts])
            ax.plot(f, u, "-", marker=".", color=colors.get(rule, "k"), label=f"reduced, {rule}")
        seen = set()
        for p in s["mujoco"].get(sname, []):
            held = p["u_amp_critical"] is not None
            lab = "chain" if held else "chain: no sustained start"
            ax.plot(p["freq"], p["u_amp_critical"] * 1e3 if held else cfg.u_max * 1e3, "o" if held else "x",
                    color="tab:red", ms=7, label=None if lab in seen else lab)
            seen.add(lab)
            c = p.get("ds_check")
            if c is not None and c["u_amp_critical"] is not None:
                lab = f"chain, 2N = {c['n_segments']}"
                ax.plot(p["freq"], c["u_amp_critical"] * 1e3, "s", mfc="none", color="tab:red", ms=9,
                        label=None if lab in seen else lab)
                seen.add(lab)
        ax.set_xlabel("bar f [Hz]")
        ax.set_title(sname)
        ax.set_ylim(0, cfg.u_max * 1e3 * 1.1)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("u_amp,cr [mm]")
    fig.tight_layout()
    fig.savefig(out / "critical_curves.png", dpi=120)
    plt.close(fig)
    return ["critical_curves.png"]
