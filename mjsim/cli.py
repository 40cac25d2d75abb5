"""The ``sleeve`` command line: both engines, sweeps, protocols, figures.

Every command validates its input and exits with status 2 and a one-line message naming the parameter
on bad input (never a traceback). ``--json`` prints one JSON object on stdout. Files written to
``--out`` carry the parameters that produced them. The MuJoCo engine is imported only when asked for.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from reduced.io import jsonable, write_json
from reduced.parameters import LUMPING_RULES, PRESETS, ParameterError, SystemParameters, get_preset

__all__ = ["main", "build_parser"]


class CLIError(Exception):
    """Bad command-line input: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage stays available through --help)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


# ---------------------------------------------------------------------------------------------------
# parameter handling
# ---------------------------------------------------------------------------------------------------

def _lumping(text: str):
    if text in LUMPING_RULES:
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--lumping must be one of {LUMPING_RULES} or a Delta m in kg, got {text!r}")


def _add_system_args(p: argparse.ArgumentParser, default_system: str = "B", freq: bool = True) -> None:
    g = p.add_argument_group("system (SI units; a preset, then overrides)")
    g.add_argument("--system", default=default_system, help=f"preset: one of {sorted(PRESETS)} (default {default_system})")
    g.add_argument("--mass", type=float, help="effective tip mass m [kg]; sets tip_mass = m and rod_mass = 0")
    g.add_argument("--tip-mass", type=float, help="m_L, lumped tip mass [kg]")
    g.add_argument("--rod-mass", type=float, help="gamma L, rod mass [kg]")
    g.add_argument("--lumping", type=_lumping,
                   help="Delta m rule: 'paper' (gamma L), 'none' (0), 'rayleigh' (split axial/lateral), 'elastica' "
                        "(the rod's inertia on the elastica's own shape, reduced/lumping.py) or a value in kg")
    g.add_argument("--bending-stiffness", type=float, help="B [N m^2]")
    g.add_argument("--rod-length", type=float, help="L [m]")
    g.add_argument("--zeta", type=float, help="zeta, tip damping ratio [-]")
    g.add_argument("--u-amp", type=float, help="bar u_g, sleeve amplitude [m]")
    g.add_argument("--gravity", type=float, help="g [m/s^2]")
    g.add_argument("--rod-weight", type=float,
                   help="w in [0, 1], fraction of the rod's weight applied (default 1, the physical rod; below 1 "
                        "the rod keeps its inertia: separates the rod's weight from its inertia)")
    if freq:
        g.add_argument("--freq", type=float, help="bar f, sleeve frequency [Hz]")


def _params(args) -> SystemParameters:
    over = {}
    for name in ("tip_mass", "rod_mass", "lumping", "bending_stiffness", "rod_length", "zeta", "u_amp", "gravity",
                 "rod_weight", "freq"):
        v = getattr(args, name, None)
        if v is not None:
            over[name] = v
    if getattr(args, "mass", None) is not None:
        if "tip_mass" in over or "rod_mass" in over or "lumping" in over:
            raise CLIError("--mass sets the effective mass directly; do not combine it with "
                           "--tip-mass/--rod-mass/--lumping")
        over["tip_mass"], over["rod_mass"] = args.mass, 0.0
        if not (math.isfinite(args.mass) and args.mass > 0):
            raise CLIError(f"--mass = {args.mass!r} kg must be > 0")
    return get_preset(args.system, **over)


def _positive(name, value, integer=False):
    if value is None or not math.isfinite(value) or value <= 0 or (integer and int(value) != value):
        kind = "a positive integer" if integer else "a positive number"
        raise CLIError(f"{name} = {value!r} must be {kind}")


def _emit(args, payload: dict, lines: list[str]) -> None:
    if getattr(args, "json", False):
        print(json.dumps(jsonable(payload), allow_nan=False))
    else:
        for line in lines:
            print(line)


def _out_dir(args, required: bool = False):
    """The --out directory (or --resume's), created and checked for writing before any work is done."""
    resume = getattr(args, "resume", None)
    if resume is not None:
        if not (Path(resume) / "manifest.json").is_file():
            raise CLIError(f"--resume = {resume!r} holds no study (no manifest.json): start one with --out DIR")
        args.out = resume
    if not getattr(args, "out", None):
        if required:
            raise CLIError("--out DIR is required")
        return None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CLIError(f"--out = {args.out!r} is an existing file, not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".sleeve-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise CLIError(f"--out = {args.out!r} is not a writable directory ({e.strerror or e})")
    return out


#: The engines the CLI offers, by name: "module:class" (imported only when chosen, so the reduced
#: engine never loads MuJoCo).
ENGINES = {"reduced": "reduced.engine:ReducedEngine", "mujoco": "mjsim.engine:MujocoEngine"}


def _add_engine_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("engine")
    g.add_argument("--engine", choices=tuple(ENGINES), default="reduced", help="which engine runs (default reduced)")
    g.add_argument("--steps-per-period", type=int, default=100, help="reduced engine: RK4 steps per period (>= 8)")
    g.add_argument("--n-segments", type=int, default=80, help="mujoco engine: capsules N, ds = L/N (8-640)")
    g.add_argument("--timestep", type=float, default=1e-4, help="mujoco engine: time step h [s] (1e-6 to 5e-4)")
    g.add_argument("--fine-band", metavar="ELL_LO,ELL_HI", help="mujoco engine: graded chain, the rod that passes "
                   "the exit while the external length ell [m] is in this band gets segments of ds / --fine-factor")
    g.add_argument("--fine-factor", type=int, default=2, help="mujoco engine: band segments per ds (2-8, default 2)")
    g.add_argument("--drive", choices=("oscillator", "servo"), default="oscillator",
                   help="mujoco engine: sleeve drive, a free oscillator re-phased every sample (default, fast) or "
                        "the per-step PD servo (previous default)")
    g.add_argument("--hinge-shift", type=float, default=0.0, help="mujoco engine: hinges moved this fraction of the "
                   "exit's cell toward the tip, in [0, 1) (default 0; the chain's hinge phase)")


def _add_ensemble_over(p: argparse.ArgumentParser) -> None:
    from reduced.ensemble import ENSEMBLE_KINDS
    p.add_argument("--ensemble-over", choices=ENSEMBLE_KINDS, default="start",
                   help="what the --ensemble members differ in: start (tip 1e-9 m apart, default) or hinge-phase "
                        "(mujoco: member j's hinges shifted j/K of the exit's cell)")


def _add_rule_damper(p: argparse.ArgumentParser) -> None:
    from reduced.parameters import DAMPER_MASSES
    p.add_argument("--rule-damper", choices=DAMPER_MASSES, default="paper",
                   help="the lumping rules' tip damper: 'paper' (default) sizes it with m_L + gamma L, as the "
                        "chain's; 'rule' with each rule's lateral mass (stores written before this option)")


def _rule_damper_over(args, over: dict) -> None:
    """``over['rule_damper']`` where ``--rule-damper`` is not the default (configs' records stay as they were)."""
    if args.rule_damper != "paper":
        over["rule_damper"] = args.rule_damper


def _fine_band(text):
    """(ell_lo, ell_hi) [m] from '--fine-band LO,HI', or None."""
    if text is None:
        return None
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise CLIError(f"--fine-band = {text!r} must be two lengths in m, 'ELL_LO,ELL_HI' (e.g. 0.39,0.49)")
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise CLIError(f"--fine-band = {text!r} must satisfy 0 < ELL_LO < ELL_HI [m]")
    return lo, hi


def _engine(args):
    """The engine object for ``--engine`` and its numerics."""
    import importlib

    mod, cls = ENGINES[args.engine].split(":")
    Engine = getattr(importlib.import_module(mod), cls)
    if args.engine == "reduced":
        _positive("--steps-per-period", args.steps_per_period, integer=True)
        if args.steps_per_period < 8 or args.steps_per_period % 100 and 100 % args.steps_per_period:
            raise CLIError(f"--steps-per-period = {args.steps_per_period} must be >= 8 and a multiple of the "
                           "100 samples per period")
        return Engine(steps_per_period=args.steps_per_period)
    _positive("--n-segments", args.n_segments, integer=True)
    _positive("--timestep", args.timestep)
    band = _fine_band(getattr(args, "fine_band", None))
    try:
        Engine(n_segments=args.n_segments, timestep=args.timestep)        # the engine's own range checks
        from mjsim.builder import ModelSettings
        st = ModelSettings(n_segments=args.n_segments, timestep=args.timestep, fine_band=band,
                           fine_factor=getattr(args, "fine_factor", 2), drive=getattr(args, "drive", "oscillator"),
                           hinge_shift=getattr(args, "hinge_shift", 0.0))
        return Engine(n_segments=args.n_segments, timestep=args.timestep, settings=st)
    except ParameterError as e:
        raise CLIError(str(e).replace("n_segments", "--n-segments").replace("timestep", "--timestep")
                       .replace("fine_factor", "--fine-factor").replace("fine_band", "--fine-band")
                       .replace("hinge_shift", "--hinge-shift"))


def _add_start_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("start")
    g.add_argument("--start", default="auto", help=(
        "auto (reduced: counterphase; mujoco: orbit, or hold where the reduced model has no orbit) | orbit (the "
        "reduced model's settled orbit, both engines) | counterphase | hold | mass-continuation (from the light rod: "
        "mujoco settles each step and caches the state, reduced follows its orbit by Newton) | PATH of a saved MuJoCo state"))
    g.add_argument("--ell-hold", type=float, help="external length held by the hold start [m]")
    g.add_argument("--tip-offset", type=float, default=0.0,
                   help="lateral tip offset of the start [m] (rounding-level perturbations, e.g. 1e-9)")


def _start(args, engine, params):
    """The start object for ``--start`` (None: the engine's default)."""
    from reduced.engine import HoldStart, MassContinuationStart, OrbitStart, START_NAMES, orbit_tip_state, start_from_name

    name = args.start
    if not (math.isfinite(args.tip_offset) and abs(args.tip_offset) < 1e-3):
        raise CLIError(f"--tip-offset = {args.tip_offset!r} m must be finite and below 1 mm")
    if args.ell_hold is not None and not (0 < args.ell_hold < params.rod_length):
        raise CLIError(f"--ell-hold = {args.ell_hold!r} m must lie in (0, L = {params.rod_length})")
    if name == "reduced":               # the MuJoCo engine's older name for the orbit start
        name = "orbit"
    if name == "auto":
        if engine.name == "reduced":
            name = "counterphase"
        else:
            ini, _ = orbit_tip_state(params, OrbitStart())
            name = "orbit" if ini is not None else "hold"
    if name in START_NAMES:
        if name == "mass-continuation":
            return MassContinuationStart(tip_offset=args.tip_offset)
        if name == "hold":
            return HoldStart(ell_hold=args.ell_hold)
        return start_from_name(name, tip_offset=args.tip_offset)
    path = Path(name)
    if not (path.exists() or path.with_suffix(".npz").exists()):
        raise CLIError(f"--start = {name!r} is neither one of auto, {', '.join(START_NAMES)} nor an existing "
                       "saved-state file")
    from mjsim.state import load_engine_state
    return load_engine_state(path)


def _add_exec_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("execution")
    g.add_argument("--jobs", type=int, help="local worker processes (default: the cores available)")
    g.add_argument("--scheduler", help="Dask scheduler address tcp://HOST:PORT (default $SLEEVE_SCHEDULER); "
                                       "runs the tasks on that cluster instead of local processes")
    g.add_argument("--resume", metavar="DIR", help="continue the study (or ensemble) stored in DIR, which must exist: "
                   "finished tasks are read back, the rest run (overrides --out; the same as --out DIR on it)")


def _exec(args):
    if args.jobs is not None:
        _positive("--jobs", args.jobs, integer=True)
    sched = args.scheduler
    if sched is not None and not sched.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
        raise CLIError(f"--scheduler = {sched!r} must be an address such as tcp://HOST:8786")
    return {"jobs": args.jobs, "scheduler": sched}


def _show(args) -> bool:
    return not getattr(args, "json", False) and sys.stderr.isatty()


# ---------------------------------------------------------------------------------------------------
# commands
# ---------------------------------------------------------------------------------------------------

def cmd_asymptotics(args) -> int:
    from reduced.asymptotics import appendix_regimes, asymptotics

    p = _params(args)
    a = asymptotics(p.mass, p.bending_stiffness, p.freq, p.u_amp, p.weight_gravity)
    out = {"mass": p.mass, "bending_stiffness": p.bending_stiffness, "freq": p.freq, "u_amp": p.u_amp,
           "gravity": p.gravity, **a.to_dict(), "ratio_minus_plus": a.ell_m_minus / a.ell_m_plus,
           "appendix": appendix_regimes(p.mass, p.bending_stiffness, p.freq, p.u_amp, p.weight_gravity)}
    _emit(args, out, [
        f"m = {p.mass:.6g} kg, B = {p.bending_stiffness:.6g} N m^2, f = {p.freq:.6g} Hz, u_amp = {p.u_amp:.6g} m",
        f"ell_c      = {a.ell_c:.6f} m   (clamped rod at resonance)",
        f"sigma      = {a.sigma:.6f}",
        f"rho+ / rho- = {a.rho_plus:.6f} / {a.rho_minus:.6f}",
        f"ell_m+     = {a.ell_m_plus:.6f} m   eps_theta+ = {a.eps_theta_plus:+.5f}  eps_ell+ = {a.eps_ell_plus:+.5f}",
        f"ell_m-     = {a.ell_m_minus:.6f} m   eps_theta- = {a.eps_theta_minus:+.5f}  eps_ell- = {a.eps_ell_minus:+.5f}",
        f"ell_m-/ell_m+ = {a.ell_m_minus / a.ell_m_plus:.4f}",
    ])
    return 0


def _run_figures(result, out: Path, average_periods: int) -> list:
    from reduced import plots

    figs = [plots.time_series(result, out / "time_series.png")]
    if result.outcome == "sustained" and result.t[-1] - result.t[0] >= 2 * average_periods / result.params.freq - 1e-9:
        figs.append(plots.time_series(result, out / "time_series_last.png", last_periods=10))
        figs.append(plots.phase_portraits(result, out / "phase_portraits.png", average_periods))
        figs.append(plots.spectra(result, out / "spectra.png", average_periods))
    return figs


def cmd_run(args) -> int:
    from reduced.analysis import classify

    p = _params(args)
    _positive("--duration", args.duration)
    _positive("--average-periods", args.average_periods, integer=True)
    _resume_needs_ensemble(args)
    out = _out_dir(args)
    engine = _engine(args)
    start = _start(args, engine, p)
    if args.ensemble is not None:
        return _run_ensemble(args, engine, p, start, out)
    kw = {}
    if engine.name == "mujoco":
        kw = dict(progress=_show(args), model_out=(out / "model.xml") if out else None)
    result = engine.run(p, args.duration, start, **kw)
    cls = classify(result.t, result.ell, p.freq, result.outcome, args.average_periods)
    summary = {"engine": engine.name, "outcome": result.outcome, "message": result.message,
               "t_event": result.t_event,
               "regime": cls.regime, "ell_mean": cls.ell_mean, "ell_min": cls.ell_min, "ell_max": cls.ell_max,
               "poincare_spread": cls.poincare_spread, "settled": cls.settled, "converging": cls.converging,
               "average_periods": cls.n_periods, "start": result.metadata.get("start"),
               "start_info": result.metadata.get("start_info"), "numerics": engine.describe(), "params": p.to_dict()}
    for key in ("wall_time", "sim_time", "n_segments", "timestep"):
        if key in result.metadata:
            summary[key] = result.metadata[key]
    summary.setdefault("sim_time", float(result.t[-1] - result.t[0]))
    if out:
        result.save(out / "run")
        files = [out / "run.npz", out / "run.json"]
        if engine.name == "mujoco" and result.final_state is not None:
            from mjsim.state import save_state
            files.append(save_state(result.final_state, out / "final_state"))
        files += _run_figures(result, out, args.average_periods)
        summary["files"] = [str(f) for f in files]
        write_json(out / "summary.json", summary)
    lines = [f"{engine.name}: {result.message}" + (f" at t = {result.t_event:.4f} s" if result.t_event else "")]
    if cls.regime in ("P", "QP"):
        lines.append(f"regime {cls.regime}: ell_mean = {cls.ell_mean:.6f} m, ell in [{cls.ell_min:.6f}, "
                     f"{cls.ell_max:.6f}] m over the last {cls.n_periods} periods")
    if out:
        lines.append(f"wrote {out}/")
    _emit(args, summary, lines)
    return 0


def _resume_needs_ensemble(args) -> None:
    if args.resume is not None and args.ensemble is None:
        raise CLIError("--resume continues an ensemble: give --ensemble K as when it started")


def _ensemble_members(args, out, engine) -> int:
    _positive("--ensemble", args.ensemble, integer=True)
    if out is None:
        raise CLIError("--ensemble needs --out DIR (the members' store; running again resumes it)")
    if args.ensemble_over == "hinge-phase" and engine.name != "mujoco":
        raise CLIError("--ensemble-over hinge-phase needs --engine mujoco (the reduced model has no hinges)")
    if args.ensemble_over == "hinge-phase" and getattr(args, "hinge_shift", 0.0):
        raise CLIError("--ensemble-over hinge-phase sets each member's hinge shift: leave --hinge-shift at 0")
    return int(args.ensemble)


def _run_ensemble(args, engine, p, start, out) -> int:
    from reduced.ensemble import run_ensemble

    k = _ensemble_members(args, out, engine)
    s = run_ensemble(engine, p, start, args.duration, k, out, average_periods=args.average_periods,
                     over=args.ensemble_over, progress=_show(args), **_exec(args))
    lm = s["ell_mean_survivors"]
    _emit(args, s, [f"{engine.name}: {s['sustained']} of {k} members sustained {args.duration:g} s; "
                    f"losses at {s['t_loss']['values']} s; ell_mean over survivors: median {lm['median']}, "
                    f"range {lm['min']}-{lm['max']} m", f"wrote {out}/ (ensemble.json, results.csv, survival.png)"])
    return 0


def cmd_sweep(args) -> int:
    from reduced import plots
    from reduced.sweep import frequency_grid, sweep

    p = _params(args)
    out = _out_dir(args)
    try:
        freqs = frequency_grid(args.freq_start, args.freq_stop, args.freq_step)
    except ParameterError as e:
        raise CLIError(str(e).replace("freq_step", "--freq-step").replace("freq_start", "--freq-start")
                       .replace("freq_stop", "--freq-stop"))
    if args.settle_periods < 0:
        raise CLIError(f"--settle-periods = {args.settle_periods} must be >= 0")
    _positive("--average-periods", args.average_periods, integer=True)
    engine = _engine(args)
    start = _start(args, engine, p.replace(freq=float(freqs[0])))
    res = sweep(p, freqs, settle_periods=args.settle_periods, average_periods=args.average_periods,
                stop_at_loss=not args.no_stop, progress=_show(args), engine=engine, initial=start)
    summary = {**res.summary(), "engine": engine.name, "numerics": engine.describe()}
    if out:
        res.save(out)
        write_json(out / "summary.json", summary)
        plots.bifurcation(res, out / "bifurcation.png", title=f"{args.system} ({engine.name} engine)")
    lines = [f"{pt.freq:8.3f} Hz  {pt.regime:2s}  ell_mean = {pt.ell_mean:.5f} m  [{pt.ell_min:.5f}, {pt.ell_max:.5f}]"
             for pt in res.points]
    lines.append(f"last sustained: {summary['last_sustained_freq']} Hz; lost at {summary['lost_at_freq']} Hz "
                 f"({summary['lost_outcome']}); regime changes: {summary['regime_changes']}")
    _emit(args, summary, lines)
    return 0


def cmd_protocol(args) -> int:
    from reduced.sweep import amplitude_protocol, frequency_protocol

    p = _params(args)
    _positive("--step-seconds", args.step_seconds)
    _positive("--hold-seconds", args.hold_seconds)
    _resume_needs_ensemble(args)
    out = _out_dir(args)
    engine = _engine(args)
    if args.kind == "amplitude":
        _positive("--u-step", args.u_step)
        if args.u_start is not None:
            _positive("--u-start", args.u_start)
        p0 = p.replace(u_amp=args.u_start) if args.u_start is not None else p
        start = _start(args, engine, p0)
        if args.ensemble is not None:
            return _protocol_ensemble(args, engine, p, start, out, u_start=args.u_start, u_step=args.u_step,
                                      step_seconds=args.step_seconds, hold_seconds=args.hold_seconds)
        res = amplitude_protocol(p, args.u_start, u_step=args.u_step, step_seconds=args.step_seconds,
                                 hold_seconds=args.hold_seconds, progress=_show(args), engine=engine, initial=start)
        crit_name, unit = "u_amp_critical", "m"
    else:
        if args.freq_stop is None:
            raise CLIError("protocol frequency needs --freq-stop [Hz] (the direction comes from --freq to --freq-stop)")
        _positive("--freq-step", args.freq_step)
        _positive("--freq-stop", args.freq_stop)
        start = _start(args, engine, p)
        if args.ensemble is not None:
            return _protocol_ensemble(args, engine, p, start, out, freq_stop=args.freq_stop, freq_step=args.freq_step,
                                      step_seconds=args.step_seconds, hold_seconds=args.hold_seconds)
        res = frequency_protocol(p, args.freq_stop, freq_step=args.freq_step, step_seconds=args.step_seconds,
                                 hold_seconds=args.hold_seconds, progress=_show(args), engine=engine, initial=start)
        crit_name, unit = "freq_critical", "Hz"
    summary = {**res.summary(), "numerics": engine.describe()}
    if out:
        write_json(out / "protocol.json", {**res.to_dict(), "numerics": engine.describe()})
    if res.outcome == "diverged":
        line = (f"protocol ({res.kind}, {engine.name}): diverged (a numerical failure, no {crit_name}) at "
                f"{res.end_value} {unit} after {res.t_end:.1f} s: {res.message}")
    else:
        line = (f"protocol ({res.kind}, {engine.name}): {res.outcome} at {crit_name} = "
                f"{res.critical_value} {unit} after {res.t_end:.1f} s")
    _emit(args, summary, [line])
    return 0


def _protocol_ensemble(args, engine, p, start, out, **kw) -> int:
    from reduced.ensemble import protocol_ensemble

    k = _ensemble_members(args, out, engine)
    s = protocol_ensemble(engine, p, args.kind, start, k, out, over=args.ensemble_over, progress=_show(args),
                          **_exec(args), **kw)
    crit = "freq_critical" if args.kind == "frequency" else "u_amp_critical"
    d = s[crit]
    failed = f"; {len(s['diverged_at'])} diverged (numerical failure, not counted) at {s['diverged_at']}" \
        if s["diverged_at"] else ""
    _emit(args, s, [f"protocol ({args.kind}, {engine.name}), {k} members: {crit} median {d['median']}, range "
                    f"{d['min']}-{d['max']} (values {d['values']}){failed}",
                    f"wrote {out}/ (ensemble.json, results.csv)"])
    return 0


def cmd_critical_curve(args) -> int:
    from reduced import plots
    from reduced.sweep import critical_curve, frequency_grid

    p = _params(args)
    out = _out_dir(args)
    for name in ("u_max", "u_step", "step_seconds", "hold_seconds"):
        _positive("--" + name.replace("_", "-"), getattr(args, name))
    _positive("--settle-periods", args.settle_periods, integer=True)
    _positive("--average-periods", args.average_periods, integer=True)
    if args.average_periods < 2:
        raise CLIError(f"--average-periods = {args.average_periods} must be >= 2")
    if args.u_max < args.u_start:
        raise CLIError(f"--u-max = {args.u_max} m must be >= --u-start = {args.u_start} m")
    try:
        freqs = frequency_grid(args.freq_start, args.freq_stop, args.freq_step)
    except ParameterError as e:
        raise CLIError(str(e).replace("freq_step", "--freq-step"))
    _positive("--u-start", args.u_start)
    engine = _engine(args)
    curve = critical_curve(p, freqs, u_start=args.u_start, u_max=args.u_max, settle_periods=args.settle_periods,
                           progress=_show(args), u_step=args.u_step, step_seconds=args.step_seconds,
                           hold_seconds=args.hold_seconds, engine=engine, average_periods=args.average_periods)
    summary = {**curve.summary(), "engine": engine.name, "numerics": engine.describe()}
    if out:
        curve.save(out)
        write_json(out / "summary.json", summary)
        plots.critical_curve_plot(curve, out / "critical_curve.png")
    _emit(args, summary, [f"{pt['freq']:7.3f} Hz  u_cr = {pt['u_amp_critical']}  (start {pt['start']} at "
                          f"{pt['u_amp_start']} m; {pt['outcome']})" for pt in summary["points"]])
    return 0


def cmd_crosscheck(args) -> int:
    """The main job: heights and island edges, MuJoCo against the reduced model (report.md, crosscheck.json)."""
    from mjsim.crosscheck import CrosscheckConfig, run_crosscheck

    out = _out_dir(args, required=True)
    ex = _exec(args)
    over = {}
    if args.ensemble is not None:
        _positive("--ensemble", args.ensemble, integer=True)
        over["ensemble"] = args.ensemble
    if args.ensemble_over != "start":
        over["ensemble_over"] = args.ensemble_over
    if args.n_segments is not None:
        _positive("--n-segments", args.n_segments, integer=True)
        over["n_segments"] = args.n_segments
    if args.timestep is not None:
        _positive("--timestep", args.timestep)
        over["timestep"] = args.timestep
    if args.fine_band is not None:
        over["fine_band"] = None if args.fine_band.strip().lower() == "none" else _fine_band(args.fine_band)
    if args.no_real_rod:
        over["real_rod"] = False
    if args.exit_shape != "ellipsoid":
        over["exit_shape"] = args.exit_shape
    if args.pull_ells is not None:
        text = args.pull_ells.strip().lower()
        try:
            over["pull_ells"] = () if text == "none" else tuple(float(x) for x in text.split(","))
        except ValueError:
            raise CLIError(f"--pull-ells = {args.pull_ells!r} must be lengths in m separated by commas, or 'none'")
    if args.pull_loads is not None:
        try:
            over["pull_loads"] = tuple(float(x) for x in args.pull_loads.split(","))
        except ValueError:
            raise CLIError(f"--pull-loads = {args.pull_loads!r} must be tip loads in N separated by commas")
    _rule_damper_over(args, over)
    try:
        cfg = CrosscheckConfig.quick_config(**over) if args.quick else CrosscheckConfig(**over)
        cfg.mujoco()
    except ParameterError as e:
        raise CLIError(str(e).replace("n_segments", "--n-segments").replace("timestep", "--timestep")
                       .replace("fine_band", "--fine-band").replace("ensemble", "--ensemble")
                       .replace("pull_ells", "--pull-ells").replace("pull_loads", "--pull-loads"))
    summary = run_crosscheck(cfg, out, progress=_show(args), report_only=args.report_only, **ex)
    lr = summary["light_rod"]
    lines = []
    for row in lr["heights"].values():
        d = row.get("ell_mean_rel_diff")
        r, m = row.get("reduced") or {}, row.get("mujoco") or {}
        lines.append(f"light rod {row['freq']:.2f} Hz: reduced {r.get('ell_mean') or r.get('outcome')}, mujoco "
                     f"{m.get('ell_mean') or m.get('outcome')}" + (f" ({d * 100:+.2f} %)" if d is not None else ""))
    for direction, ws in lr["edges"].items():
        for who, d in ws.items():
            lines.append(f"light rod edge {direction} ({who}): median {d['median']} Hz, range {d['min']}-{d['max']} "
                         f"over {d['n']}")
    for e in summary["execution"]:
        lines.append(f"tasks: {e['done']}/{e['tasks']} done, {e['failed']} failed, wall {e['wall']:.0f} s, "
                     f"speed-up {e['speedup'] or 0:.2f}x ({e['executor']})")
    if summary.get("missing_tasks"):
        lines.append(f"{len(summary['missing_tasks'])} task(s) not yet run (see report.md)")
    lines.append(f"wrote {out}/report.md, crosscheck.json, results.csv and figures")
    _emit(args, summary, lines)
    return 0


def cmd_bifurcation(args) -> int:
    """The main job: System B's bifurcation diagram, both branches, by continuation."""
    from reduced import plots
    from reduced.sweep import SweepResult, frequency_grid, sweep

    p = _params(args)
    out = Path(args.out)
    show = not args.json and sys.stderr.isatty()
    branches = {
        "high": (frequency_grid(args.high_start, args.high_stop, args.freq_step), args.settle_periods),
        "island_up": (frequency_grid(args.island_start, args.island_up_stop, args.freq_step), args.island_settle_periods),
        "island_down": (frequency_grid(args.island_start, args.island_down_stop, args.freq_step), args.island_settle_periods),
    }
    combined = SweepResult(params=p)
    summary = {"params": p.to_dict(), "branches": {}}
    for name, (freqs, settle) in branches.items():
        res = sweep(p, freqs, settle_periods=settle, progress=show)
        res.save(out / name)
        plots.bifurcation(res, out / name / "bifurcation.png", title=f"{args.system}: branch {name}")
        combined.points.extend(res.points)
        summary["branches"][name] = {k: v for k, v in res.summary().items() if k != "params"}
        if not args.json:
            s = summary["branches"][name]
            print(f"{name:12s}: last sustained {s['last_sustained_freq']} Hz, lost at {s['lost_at_freq']} Hz "
                  f"({s['lost_outcome']}), regime changes {s['regime_changes']}")
    for sub in ("high", "island"):
        pts = [q for q in combined.points if (q.freq > 10) == (sub == "high")]
        part = SweepResult(params=p, points=pts)
        plots.bifurcation(part, out / f"bifurcation_{sub}.png", title=f"System {args.system}, {sub} branch")
    write_json(out / "summary.json", summary)
    if args.json:
        print(json.dumps(jsonable(summary)))
    else:
        print(f"wrote {out}/ (bifurcation_high.png, bifurcation_island.png, per-branch sweep.csv and summary.json)")
    return 0


def cmd_fold(args) -> int:
    """Where the reduced model's sustained branch ends, and where a protocol loses the rod against that end."""
    import csv

    from reduced import plots
    from reduced.asymptotics import damped_fold_for
    from reduced.engine import OrbitStart
    from reduced.floquet import orbit_fold
    from reduced.passage import fold_normal_form
    from reduced.sweep import frequency_grid, frequency_protocol, loss_length

    p = _params(args)
    for name in ("freq_stop", "freq_step", "step_seconds", "resolution"):
        _positive("--" + name.replace("_", "-"), getattr(args, name))
    if args.freq_stop >= p.freq:
        raise CLIError(f"--freq-stop = {args.freq_stop!r} Hz must lie below --freq = {p.freq!r} Hz: the command "
                       "follows the branch down to its fold (going up it ends in a Neimark-Sacker bifurcation, "
                       "which `sleeve protocol` and the cross-check report)")
    if not (math.isfinite(args.hold_seconds) and args.hold_seconds >= 0):
        raise CLIError(f"--hold-seconds = {args.hold_seconds!r} s must be >= 0")
    out = _out_dir(args)
    fold = orbit_fold(p, args.freq_stop, resolution=args.resolution)
    try:
        hb = damped_fold_for(p)
    except ParameterError:
        hb = None
    nf = fold_normal_form(p, args.freq_stop, fold=fold) if fold.end == "fold" else None
    proto = frequency_protocol(p, args.freq_stop, freq_step=args.freq_step, step_seconds=args.step_seconds,
                               hold_seconds=args.hold_seconds, initial=OrbitStart(), progress=_show(args))
    rate = args.freq_step / args.step_seconds
    summary = {
        "params": p.to_dict(),
        "branch_end": {"freq": fold.freq, "resolution": fold.resolution, "ell_mean": fold.ell_mean,
                       "ell_max": fold.ell_max, "end": fold.end, "multiplier_moduli": fold.orbit.moduli.tolist()},
        "harmonic_balance": None if hb is None else {"freq": hb.freq, "ell": hb.ell,
                                                     "ell_closed_form": hb.ell_closed_form, "zeta_eff": hb.zeta_eff},
        "normal_form": None if nf is None else {
            "freq_fold": nf.freq_fold, "unfolding": nf.unfolding, "damping_rate": nf.damping_rate,
            "fit_residual": nf.fit_residual, "freqs": nf.freqs.tolist(), "slow_stiffness": nf.slow_stiffness.tolist()},
        "protocol": {"freq_start": p.freq, "freq_step": args.freq_step, "step_seconds": args.step_seconds,
                     "hold_seconds": args.hold_seconds, "rate": rate, "lost_at": proto.critical_value,
                     "outcome": proto.outcome, "loss_length": loss_length(proto.steps),
                     "normal_form_staircase_escape": None if nf is None else nf.staircase_escape(
                         frequency_grid(p.freq, args.freq_stop, args.freq_step), args.step_seconds),
                     "normal_form_ramp_escape": None if nf is None else nf.ramp_escape(rate, p.freq)},
        "units": ("freq [Hz], ell [m], unfolding A [1/(s^4 Hz)], damping_rate c [1/s], slow_stiffness k [1/s^2], "
                  "rate [Hz/s], seconds [s]"),
    }
    pr = summary["protocol"]
    lines = [f"branch from {p.freq:g} Hz toward {args.freq_stop:g} Hz ends at {fold.freq:.5f} Hz ({fold.end}, "
             f"within {2 * fold.resolution:.1e} Hz): mean ell {fold.ell_mean:.4f} m, largest {fold.ell_max:.4f} m"]
    if hb is not None:
        lines.append(f"harmonic balance (damped_fold): fold at {hb.freq:.5f} Hz, ell {hb.ell:.4f} m "
                     f"(zeta_eff {hb.zeta_eff:.5f})")
    if nf is not None:
        lines.append(f"normal form x'' + c x' = A (f - f_fold) - x^2: f_fold {nf.freq_fold:.5f} Hz, "
                     f"A = {nf.unfolding:.4g} 1/(s^4 Hz), c = {nf.damping_rate:.4g} 1/s (k^2 straight within "
                     f"{nf.fit_residual * 100:.1f} %)")
    lost = "not lost" if pr["lost_at"] is None else f"lost at {pr['lost_at']:g} Hz ({pr['outcome']})"
    lines.append(f"protocol (ii), {args.freq_step:g} Hz per {args.step_seconds:g} s from the orbit: {lost}"
                 + (f" after {pr['loss_length']:.4f} m" if pr["loss_length"] is not None else ""))
    if nf is not None:
        esc, ramp = pr["normal_form_staircase_escape"], pr["normal_form_ramp_escape"]
        lines.append("normal form: this staircase blows up " + ("never" if esc is None else f"in the step at {esc:g} Hz")
                     + ("" if ramp is None else f"; a ramp of the same rate ({rate:.3g} Hz/s) at {ramp:.4f} Hz"))
        if pr["lost_at"] is not None and pr["lost_at"] > fold.freq:
            lines.append("the protocol loses the rod before the branch ends: a step larger than the orbit's basin "
                         "survives (reduced.passage.step_threshold)")
    if out is not None:
        write_json(out / "summary.json", summary)
        with open(out / "branch.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["freq", "ell_mean"])
            w.writerows(fold.path)
        plots.fold_plot(fold, out / "fold.png", normal_form=nf, harmonic_balance=hb, protocol_loss=pr["lost_at"])
        lines.append(f"wrote {out}/ (summary.json, branch.csv, fold.png)")
    _emit(args, summary, lines)
    return 0


#: The cameras ``sleeve video`` and ``sleeve strobe`` offer ('auto' frames the recorded motion).
RENDER_CAMERAS = ("auto", "front", "exit_closeup")


def _add_render_args(p: argparse.ArgumentParser, *, width: int = 640, height: int = 480) -> None:
    """Flags shared by ``video`` and ``strobe`` (look of the frames, back end, numerics)."""
    g = p.add_argument_group("picture")
    g.add_argument("--width", type=int, default=width, help=f"frame width [px], 16-4096 (default {width})")
    g.add_argument("--height", type=int, default=height, help=f"frame height [px], 16-4096 (default {height})")
    g.add_argument("--camera", default="auto", choices=RENDER_CAMERAS,
                   help="auto: frames the recorded tip range and ell (default); front, exit_closeup: the fixed "
                        "cameras of models/sleeve.xml")
    g.add_argument("--rod-scale", type=float, default=3.0,
                   help="visual thickness of the rod over its real thickness H [-], 0.5-20 (default 3: the "
                        "2 mm strip is under two pixels otherwise)")
    g.add_argument("--no-trace", action="store_true", help="do not draw the tip's path (a green line)")
    g.add_argument("--no-hud", action="store_true", help="no heads-up text (t, f, u_g, ell, theta_tip, outcome)")
    g.add_argument("--ghost", choices=("none", "reduced"), default="none",
                   help="reduced: draw the reduced model's elastica at the same instant (translucent orange), "
                        "from a reduced run with the same parameters and start (orbit or counterphase)")
    g.add_argument("--quality", choices=("fast", "high"), default="fast",
                   help="fast: no shadows or multisampling (software rendering, default); high: shadows and "
                        "4x multisampling (for a GPU)")
    g.add_argument("--gl", choices=("auto", "egl", "osmesa"), default="auto",
                   help="OpenGL back end: auto = $MUJOCO_GL if set, else EGL, then OSMesa (default auto)")
    n = p.add_argument_group("MuJoCo numerics")
    n.add_argument("--n-segments", type=int, default=80, help="capsules N of the chain, ds = L/N, 8-640 (default 80)")
    n.add_argument("--timestep", type=float, default=1e-4, help="time step h [s], 1e-6 to 5e-4 (default 1e-4)")
    n.add_argument("--drive", choices=("oscillator", "servo"), default="oscillator",
                   help="sleeve drive: a free oscillator re-phased every sample (default) or the per-step PD servo")
    n.add_argument("--fine-band", metavar="ELL_LO,ELL_HI",
                   help="graded chain: the rod that passes the exit while ell [m] is in this band gets segments "
                        "of ds / --fine-factor")
    n.add_argument("--fine-factor", type=int, default=2, help="graded chain: band segments per ds [-], 2-8 (default 2)")


def _render_model_settings(args):
    """The MuJoCo model settings of the render commands (the same flags as the other MuJoCo commands);
    call after :func:`_render_backend` (mjsim.builder imports mujoco)."""
    from mjsim.builder import ModelSettings

    try:
        return ModelSettings(n_segments=args.n_segments, timestep=args.timestep, fine_band=_fine_band(args.fine_band),
                             fine_factor=args.fine_factor, drive=args.drive)
    except ParameterError as e:
        raise CLIError(str(e).replace("n_segments", "--n-segments").replace("timestep", "--timestep")
                       .replace("fine_factor", "--fine-factor").replace("fine_band", "--fine-band"))


def _render_settings(args, **kw):
    """RenderSettings from the shared flags (errors name the flag)."""
    from mjsim.render import RenderSettings

    for flag, v in (("--width", args.width), ("--height", args.height)):
        if not (16 <= v <= 4096):
            raise CLIError(f"{flag} = {v} px must lie in [16, 4096]")
    if not (math.isfinite(args.rod_scale) and 0.5 <= args.rod_scale <= 20):
        raise CLIError(f"--rod-scale = {args.rod_scale!r} must lie in [0.5, 20]")
    if not (isinstance(args.n_segments, int) and 8 <= args.n_segments <= 640):
        raise CLIError(f"--n-segments = {args.n_segments} must be an integer in [8, 640]")
    if not (math.isfinite(args.timestep) and 1e-6 <= args.timestep <= 5e-4):
        raise CLIError(f"--timestep = {args.timestep!r} s must lie in [1e-6, 5e-4]")
    _fine_band(args.fine_band)        # checked here; the model settings are made after mujoco's import
    if not (isinstance(args.fine_factor, int) and 2 <= args.fine_factor <= 8):
        raise CLIError(f"--fine-factor = {args.fine_factor} must be an integer in [2, 8]")
    return RenderSettings(width=args.width, height=args.height, camera=args.camera, rod_scale=args.rod_scale,
                          trace=not args.no_trace, hud=not args.no_hud,
                          ghost=None if args.ghost == "none" else args.ghost, quality=args.quality, **kw)


def _render_out(text: str, suffixes: tuple, flag: str = "--out") -> Path:
    """The output file, checked for its suffix and for writing before anything runs."""
    out = Path(text)
    if out.suffix.lower() not in suffixes:
        raise CLIError(f"{flag} = {text!r} must end in {' or '.join(suffixes)}")
    if out.is_dir():
        raise CLIError(f"{flag} = {text!r} is a directory, not a file")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        probe = out.parent / f".sleeve-write-test-{out.name}"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise CLIError(f"{flag} = {text!r} is not writable ({e.strerror or e})")
    return out


def _render_start(args, params):
    """The start (and a check that the ghost can share it)."""
    from mjsim.engine import MujocoEngine

    start = _start(args, MujocoEngine(n_segments=args.n_segments, timestep=args.timestep), params)
    name = getattr(start, "name", "state")
    if args.ghost == "reduced" and name not in ("orbit", "counterphase"):
        raise CLIError(f"--ghost reduced needs a start both engines share (--start orbit or counterphase; "
                       f"this one is {name!r})")
    return start


def _render_backend(args) -> str:
    """Choose the OpenGL back end before mujoco is imported (one line and exit 2 when none works)."""
    from mjsim.gl import RenderingUnavailable, select_backend

    try:
        return select_backend(args.gl)
    except RenderingUnavailable as e:
        raise CLIError(str(e))


def cmd_video(args) -> int:
    """Off-screen video of a MuJoCo run: framed camera, tip trace, heads-up data, optional reduced ghost."""
    p = _params(args)
    _positive("--duration", args.duration)
    if not (isinstance(args.fps, int) and 1 <= args.fps <= 240):
        raise CLIError(f"--fps = {args.fps} must be an integer in [1, 240]")
    if not (math.isfinite(args.slow_motion) and 0.01 <= args.slow_motion <= 1000):
        raise CLIError(f"--slow-motion = {args.slow_motion!r} must lie in [0.01, 1000]")
    if args.trace_length is not None and not (math.isfinite(args.trace_length) and args.trace_length > 0):
        raise CLIError(f"--trace-length = {args.trace_length!r} s must be > 0")
    out = _render_out(args.out, (".mp4", ".gif"))
    snapshot = _render_out(args.snapshot, (".png",), "--snapshot") if args.snapshot else None
    if out.suffix.lower() == ".mp4" and (args.width % 2 or args.height % 2):
        raise CLIError(f"--width and --height must be even for MP4 (got {args.width} x {args.height})")
    settings = _render_settings(args, fps=args.fps, slow_motion=args.slow_motion, trace_length=args.trace_length)
    frames = int(math.floor(args.duration * args.fps * args.slow_motion + 1e-9))
    if frames > 100000:
        raise CLIError(f"--duration x --fps x --slow-motion = {frames} frames; at most 100000")
    if frames < 1:
        raise CLIError(f"--duration = {args.duration} s is shorter than one frame (1/(fps x slow-motion) s)")
    backend = _render_backend(args)     # before anything imports mujoco
    start = _render_start(args, p)
    from mjsim.render import record_run, video_offsets, write_video

    rec = record_run(p, args.duration, start, frame_offsets=video_offsets(args.duration, settings),
                     n_segments=args.n_segments, timestep=args.timestep, settings=_render_model_settings(args),
                     ghost=settings.ghost, progress=_show(args))
    meta = write_video(rec, settings, out, progress=_show(args), snapshot=snapshot)
    r = rec.result
    summary = {"outcome": r.outcome, "message": r.message, **meta, "gl_backend": backend,
               "start": rec.info.get("start"), "wall_time": r.metadata.get("wall_time"),
               "ghost_outcome": None if rec.ghost is None else rec.ghost.outcome, "params": p.to_dict()}
    _emit(args, summary, [f"wrote {meta['video']}: {meta['frames']} frames {meta['width']}x{meta['height']} "
                          f"({meta['seconds_per_frame'] * 1e3:.0f} ms each to render, {backend}); run {r.outcome}"])
    return 0


def cmd_strobe(args) -> int:
    """Stroboscopic photo (superimposed exposures with the tip's path) of a run, or a gallery over frequencies."""
    p = _params(args)
    _positive("--duration", args.duration)
    if not (isinstance(args.periods, int) and 1 <= args.periods <= 1000):
        raise CLIError(f"--periods = {args.periods} must be an integer in [1, 1000]")
    if not (isinstance(args.exposures, int) and 2 <= args.exposures <= 200):
        raise CLIError(f"--exposures = {args.exposures} must be an integer in [2, 200] (per period)")
    freqs = [p.freq]
    if args.gallery:
        try:
            freqs = [float(f) for f in args.gallery.split(",") if f.strip()]
        except ValueError:
            raise CLIError(f"--gallery = {args.gallery!r} must be frequencies in Hz separated by commas, e.g. 2,2.5,3")
        if not (1 <= len(freqs) <= 12) or not all(math.isfinite(f) and f > 0 for f in freqs):
            raise CLIError(f"--gallery = {args.gallery!r} must list 1 to 12 positive frequencies [Hz]")
    plist = [p.replace(freq=f) for f in freqs] if args.gallery else [p]
    for q in plist:
        if args.periods * q.period > args.duration + 1e-9:
            raise CLIError(f"--periods = {args.periods} periods of {q.freq:g} Hz ({args.periods * q.period:.3g} s) "
                           f"do not fit in --duration = {args.duration} s")
    out = _render_out(args.out, (".png",))
    settings = _render_settings(args)
    backend = _render_backend(args)     # before anything imports mujoco
    starts = [_render_start(args, q) for q in plist]
    from mjsim.strobe import gallery_image, record_strobe, strobe_image, write_png

    recs = []
    for q, st in zip(plist, starts):
        recs.append(record_strobe(q, args.duration, st, periods=args.periods, exposures=args.exposures,
                                  n_segments=args.n_segments, timestep=args.timestep,
                                  settings=_render_model_settings(args), ghost=settings.ghost, progress=_show(args)))
    img = gallery_image(recs, settings) if args.gallery else strobe_image(recs[0], settings)
    write_png(img, out)
    panels = [{"freq": r.result.params.freq, "outcome": r.result.outcome, "message": r.result.message,
               "exposure_times": [float(t - r.t0) for t in r.frame_t],
               "ell_min": float(r.result.ell.min()), "ell_max": float(r.result.ell.max()),
               "camera_pose": r.info.get("camera_pose"),
               "ghost_outcome": None if r.ghost is None else r.ghost.outcome} for r in recs]
    summary = {"image": str(out), "width": int(img.shape[1]), "height": int(img.shape[0]), "gl_backend": backend,
               "periods": args.periods, "exposures_per_period": args.exposures, "camera": args.camera,
               "panels": panels, "params": p.to_dict()}
    _emit(args, summary, [f"wrote {out}: {len(recs)} panel(s), {img.shape[1]}x{img.shape[0]} px ({backend}); "
                          + ", ".join(f"{q['freq']:g} Hz {q['outcome']}" for q in panels)])
    return 0


def cmd_eshelby(args) -> int:
    from mjsim.validation import eshelby_static_for_rod as eshelby_static

    _positive("--ell", args.ell)
    _positive("--tip-force", args.tip_force)
    _positive("--n-segments", args.n_segments, integer=True)
    out = eshelby_static(args.ell, args.tip_force, n_segments=args.n_segments)
    _emit(args, out, [f"{k} = {v}" for k, v in out.items() if not isinstance(v, (list, dict))])
    return 0


def cmd_model(args) -> int:
    from mjsim.builder import ModelSettings, write_model

    p = _params(args)
    _positive("--n-segments", args.n_segments, integer=True)
    if args.ell is not None and not (0 < args.ell < p.rod_length):
        raise CLIError(f"--ell = {args.ell!r} m must lie in (0, L = {p.rod_length})")
    from mjsim.starts import run_settings, start_ell
    if args.ell is None:
        ell, start = start_ell(p)      # where `sleeve run --engine mujoco` would build it
    else:
        ell, start = args.ell, "given"
    st = run_settings(p, ModelSettings(n_segments=args.n_segments), ell)
    path = write_model(p, args.out, st, ell=ell)
    _emit(args, {"model": str(path), "n_segments": args.n_segments, "ell": ell, "start": start,
                 "rigid_root_segments": st.rigid_root_segments, "timestep": st.timestep, "params": p.to_dict()},
          [f"wrote {path} (ell = {ell:.4f} m at the {start} start, rigid root {st.rigid_root_segments} segments)"])
    return 0


# ---------------------------------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="sleeve", description=(
        "Elastic rod through an oscillating sliding sleeve (Koutsogiannakis et al. 2023): the reduced "
        "elastica model and a MuJoCo contact model. SI units throughout."))
    sub = ap.add_subparsers(dest="command", required=True)

    a = sub.add_parser("asymptotics", help="ell_c, sigma, rho+-, ell_m+-, eps_theta, eps_ell (section 3.2)")
    _add_system_args(a)
    a.add_argument("--json", action="store_true")
    a.set_defaults(func=cmd_asymptotics)

    r = sub.add_parser("run", help="one time history (either engine)")
    _add_engine_args(r)
    _add_system_args(r)
    _add_start_args(r)
    r.add_argument("--duration", type=float, default=60.0, help="simulated time [s] (default 60)")
    r.add_argument("--average-periods", type=int, default=60, help="periods in the analysis window (paper: 60)")
    r.add_argument("--ensemble", type=int, help="K members (needs --out): survival curve, ell_mean over survivors")
    _add_ensemble_over(r)
    _add_exec_args(r)
    r.add_argument("--out", help="output directory (data, figures, summary.json)")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=cmd_run)

    s = sub.add_parser("sweep", help="frequency sweep with continuation; bifurcation diagram (either engine)")
    _add_engine_args(s)
    _add_system_args(s, freq=False)
    _add_start_args(s)
    s.add_argument("--freq-start", type=float, required=True, help="first frequency [Hz]")
    s.add_argument("--freq-stop", type=float, required=True, help="last frequency [Hz]")
    s.add_argument("--freq-step", type=float, default=0.05, help="step magnitude [Hz] (> 0)")
    s.add_argument("--settle-periods", type=int, default=200)
    s.add_argument("--average-periods", type=int, default=60)
    s.add_argument("--no-stop", action="store_true", help="go on after a loss (restarting on the engine's default start)")
    s.add_argument("--out")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_sweep)

    pr = sub.add_parser("protocol", help="the experimental protocols of section 2")
    pr.add_argument("kind", choices=("frequency", "amplitude"))
    _add_engine_args(pr)
    _add_system_args(pr)
    _add_start_args(pr)
    pr.add_argument("--u-start", type=float, help="amplitude protocol: starting amplitude [m] (default --u-amp)")
    pr.add_argument("--u-step", type=float, default=1e-4, help="amplitude step [m] (paper: 0.1 mm)")
    pr.add_argument("--freq-stop", type=float, help="frequency protocol: frequency to step towards [Hz]")
    pr.add_argument("--freq-step", type=float, default=0.05, help="frequency step magnitude [Hz] (paper: 0.05)")
    pr.add_argument("--step-seconds", type=float, default=None, help="seconds per step (paper: 10 amplitude, 15 frequency)")
    pr.add_argument("--hold-seconds", type=float, default=60.0, help="initial hold [s] (paper: 60)")
    pr.add_argument("--ensemble", type=int, help="K members (needs --out): the critical value as a distribution")
    _add_ensemble_over(pr)
    _add_exec_args(pr)
    pr.add_argument("--out")
    pr.add_argument("--json", action="store_true")
    pr.set_defaults(func=cmd_protocol)

    c = sub.add_parser("critical-curve", help="u_amp,cr(f) from protocol-(i) runs (Fig. 3)")
    _add_engine_args(c)
    _add_system_args(c, default_system="exp130", freq=False)
    c.add_argument("--freq-start", type=float, default=2.5)
    c.add_argument("--freq-stop", type=float, default=17.0)
    c.add_argument("--freq-step", type=float, default=0.5)
    c.add_argument("--u-start", type=float, default=0.005, help="amplitude of the continuation sweep [m]")
    c.add_argument("--u-max", type=float, default=0.010, help="largest amplitude tried for a sustained start [m]")
    c.add_argument("--u-step", type=float, default=1e-4)
    c.add_argument("--step-seconds", type=float, default=10.0)
    c.add_argument("--hold-seconds", type=float, default=60.0)
    c.add_argument("--settle-periods", type=int, default=300)
    c.add_argument("--average-periods", type=int, default=60, help="periods averaged at each continuation point")
    c.add_argument("--out")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=cmd_critical_curve)

    x = sub.add_parser("crosscheck", help="main job: heights and island edges, MuJoCo against the reduced model")
    x.add_argument("--quick", action="store_true",
                   help="fewer frequencies, short runs, coarse protocol steps (minutes; thresholds not converged)")
    x.add_argument("--ensemble", type=int, help="MuJoCo members per protocol (default 4, quick 2)")
    _add_ensemble_over(x)
    x.add_argument("--n-segments", type=int, help="MuJoCo grid N, ds = L / N (default 80)")
    x.add_argument("--timestep", type=float, help="MuJoCo h [s] (default 5e-5; quick 1e-4)")
    x.add_argument("--fine-band", metavar="ELL_LO,ELL_HI|none",
                   help="MuJoCo graded chain: the rod that passes the exit while ell [m] is in this band gets "
                        "segments of ds / 2 (default 0.28,0.75; quick none); 'none': uniform")
    x.add_argument("--no-real-rod", action="store_true", help="light rod only")
    x.add_argument("--exit-shape", choices=("ellipsoid", "capsule", "mesh"), default="ellipsoid",
                   help="MuJoCo guide exit: box walls and a bounded ellipsoidal flare (default); each wall one "
                        "capsule whose rounded top is the lip (a third of the contacts' sliding drag, converged in ds; a "
                        "diagnostic: the 0.6 m lip touches the free rod up to 0.24 m above the exit and lifts the "
                        "orbit 3.6 %%); or each wall one convex mesh, its flat side the wall and its top the default's "
                        "bounded flare (0.4 of the default's drag, the default's reach)")
    x.add_argument("--pull-ells", metavar="ELL[,ELL...]|none",
                   help="external lengths [m] at which the chain's sliding drag is measured by pulling the bent rod "
                        "through the guide (default 0.44,0.65; quick 0.44); 'none': no pulls")
    x.add_argument("--pull-loads", metavar="P[,P...]",
                   help="dead tip loads [N] of those pulls at ell = 0.44 m, scaled as (0.44 / ell)^2 elsewhere: the "
                        "points of the drag table in theta_L (default 2,4,7,10,13: theta_L 0.13-0.69 rad; 2 to 8)")
    _add_rule_damper(x)
    x.add_argument("--report-only", action="store_true",
                   help="run nothing: write the report from the tasks --out already holds (a study in progress)")
    _add_exec_args(x)
    x.add_argument("--out", default="results/crosscheck",
                   help="study directory; running again on it resumes (finished tasks are kept)")
    x.add_argument("--json", action="store_true")
    x.set_defaults(func=cmd_crosscheck)

    b = sub.add_parser("bifurcation", help="System B's bifurcation diagram (reduced model, both branches)")
    _add_system_args(b, freq=False)
    b.add_argument("--high-start", type=float, default=32.0)
    b.add_argument("--high-stop", type=float, default=24.0)
    b.add_argument("--island-start", type=float, default=2.5)
    b.add_argument("--island-up-stop", type=float, default=4.5)
    b.add_argument("--island-down-stop", type=float, default=0.8)
    b.add_argument("--freq-step", type=float, default=0.05)
    b.add_argument("--settle-periods", type=int, default=500, help="high branch settle periods")
    b.add_argument("--island-settle-periods", type=int, default=1000, help="island settle periods (zeta=0.005 settles slowly)")
    b.add_argument("--out", default="results/bifurcation_B")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_bifurcation)

    fo = sub.add_parser("fold", help="where the sustained branch ends (Newton continuation, harmonic balance, normal "
                                     "form) and where protocol (ii) loses the rod against it (reduced model)",
                        description="Follow the reduced model's periodic orbit from --freq toward --freq-stop until "
                                    "the branch ends (a fold, or the rod's end), set the damped harmonic balance's "
                                    "fold and the fold's normal form beside it, and run protocol (ii) from the orbit "
                                    "to see where it loses the rod: beyond the fold by its rate, before it by its "
                                    "steps.")
    _add_system_args(fo)
    fo.add_argument("--freq-stop", type=float, default=0.8, help="lower limit of the continuation [Hz], below "
                                                                  "--freq (default 0.8)")
    fo.add_argument("--freq-step", type=float, default=0.05, help="the protocol's step [Hz] (default 0.05)")
    fo.add_argument("--step-seconds", type=float, default=15.0, help="the protocol's step duration [s] (default 15)")
    fo.add_argument("--hold-seconds", type=float, default=60.0, help="the protocol's hold at --freq [s] (default 60)")
    fo.add_argument("--resolution", type=float, default=2e-4,
                    help="smallest continuation step [Hz]; the branch ends within twice it (default 2e-4)")
    fo.add_argument("--out", default="results/fold", help="directory for summary.json, branch.csv, fold.png "
                                                          "(default results/fold)")
    fo.add_argument("--json", action="store_true")
    fo.set_defaults(func=cmd_fold)

    v = sub.add_parser("video", help="off-screen video of a MuJoCo run: traced tip, heads-up data, reduced ghost",
                       description="Simulate a MuJoCo run and render it headless (EGL, else OSMesa) to MP4 or GIF. "
                                   "Frames come from the recorded states every 1/(fps x slow-motion) s of simulated "
                                   "time; the 'auto' camera frames the recorded motion.")
    _add_system_args(v, default_system="exp130")
    _add_start_args(v)
    v.add_argument("--duration", type=float, default=10.0, help="simulated time [s] (default 10)")
    v.add_argument("--fps", type=int, default=30, help="video frames per second of video time [1/s], 1-240 (default 30)")
    v.add_argument("--slow-motion", type=float, default=1.0,
                   help="video seconds per simulated second [-], 0.01-1000 (default 1; 4 plays 4x slower)")
    v.add_argument("--trace-length", type=float,
                   help="simulated time the fading tip trace covers [s] (default two drive periods)")
    _add_render_args(v)
    v.add_argument("--out", default="results/sleeve.mp4", help="output file, .mp4 (H.264 via imageio-ffmpeg) or .gif "
                                                               "(default results/sleeve.mp4)")
    v.add_argument("--snapshot", help="also write the last frame to this .png (e.g. a still for a README)")
    v.add_argument("--json", action="store_true", help="print a JSON summary (frames, ms per frame, camera pose)")
    v.set_defaults(func=cmd_video)

    st = sub.add_parser("strobe", help="stroboscopic photo of a MuJoCo run (superimposed exposures, traced tip); "
                                       "--gallery for one panel per frequency",
                        description="Simulate a MuJoCo run and superimpose EXPOSURES frames per drive period over its "
                                    "last PERIODS periods (per-pixel minimum: dark rods on the light wall) with the "
                                    "tip's path in green, to a PNG. With --gallery, one panel per frequency through "
                                    "one shared camera.")
    _add_system_args(st, default_system="exp130")
    _add_start_args(st)
    st.add_argument("--duration", type=float, default=4.0,
                    help="simulated time of each run [s]; the exposures are its last --periods periods (default 4)")
    st.add_argument("--periods", type=int, default=1, help="drive periods superimposed, 1-1000 (default 1)")
    st.add_argument("--exposures", type=int, default=12, help="exposures per drive period, 2-200 (default 12)")
    st.add_argument("--gallery", help="frequencies [Hz] separated by commas, e.g. 2,2.5,3: one panel each "
                                      "(overrides --freq; each panel is a run of --duration s)")
    _add_render_args(st)
    st.add_argument("--out", default="results/strobe.png", help="output .png (default results/strobe.png)")
    st.add_argument("--json", action="store_true", help="print a JSON summary (panels, outcomes, exposure times)")
    st.set_defaults(func=cmd_strobe)

    e = sub.add_parser("eshelby", help="MuJoCo static check of the emergent configurational force")
    e.add_argument("--ell", type=float, default=0.4, help="external length [m]")
    e.add_argument("--tip-force", type=float, default=5.0, help="dead transverse tip load P [N]")
    e.add_argument("--n-segments", type=int, default=80)
    e.add_argument("--json", action="store_true")
    e.set_defaults(func=cmd_eshelby)

    mo = sub.add_parser("model", help="write the compiled MuJoCo model a run would use")
    _add_system_args(mo, default_system="exp130")
    mo.add_argument("--n-segments", type=int, default=80)
    mo.add_argument("--ell", type=float, help="external length at qpos = 0 [m] (default: where `sleeve run --engine mujoco` starts)")
    mo.add_argument("--out", default="model.xml")
    mo.add_argument("--json", action="store_true")
    mo.set_defaults(func=cmd_model)

    from mjsim import cli_studies      # `lumping`, `inertia` (they use this module's helpers)
    cli_studies.add_parsers(sub)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if getattr(args, "command", None) == "protocol" and args.step_seconds is None:
        args.step_seconds = 10.0 if args.kind == "amplitude" else 15.0
    try:
        return args.func(args)
    except (CLIError, ParameterError) as e:
        print(f"sleeve {args.command}: error: {e}", file=sys.stderr)
        return 2
    except ValueError as e:   # validation errors raised deeper (they name the parameter)
        print(f"sleeve {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:     # unreadable input, unwritable output, full disk
        where = f" ({e.filename})" if getattr(e, "filename", None) else ""
        print(f"sleeve {args.command}: error: {e.strerror or e}{where}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"sleeve {args.command}: error: out of memory; shorten --duration or coarsen the sampling",
              file=sys.stderr)
        return 2
    except (ArithmeticError, OverflowError) as e:   # e.g. --freq 1e-300
        print(f"sleeve {args.command}: error: the inputs are outside the range this model can evaluate ({e})",
              file=sys.stderr)
        return 2
    except BrokenPipeError:   # output piped into e.g. `head`
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    # `python -m mjsim.cli`: run the importable module's main, so the errors raised by modules that import
    # mjsim.cli (its CLIError) are the ones main catches
    from mjsim.cli import main as _main
    sys.exit(_main())
