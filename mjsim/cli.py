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
                   help="Delta m rule: 'paper' (gamma L), 'none' (0), 'rayleigh' (split axial/lateral) or a value in kg")
    g.add_argument("--bending-stiffness", type=float, help="B [N m^2]")
    g.add_argument("--rod-length", type=float, help="L [m]")
    g.add_argument("--zeta", type=float, help="zeta, tip damping ratio [-]")
    g.add_argument("--u-amp", type=float, help="bar u_g, sleeve amplitude [m]")
    g.add_argument("--gravity", type=float, help="g [m/s^2]")
    if freq:
        g.add_argument("--freq", type=float, help="bar f, sleeve frequency [Hz]")


def _params(args) -> SystemParameters:
    over = {}
    for name in ("tip_mass", "rod_mass", "lumping", "bending_stiffness", "rod_length", "zeta", "u_amp", "gravity", "freq"):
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
        print(json.dumps(_finite(payload), default=_jsonable, allow_nan=False))
    else:
        for line in lines:
            print(line)


def _jsonable(o):
    try:
        import numpy as np
        if isinstance(o, (np.floating, np.integer)):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(o, Path):
        return str(o)
    raise TypeError(type(o))


def _finite(o):
    """Replace inf/nan by None recursively (JSON has no such numbers)."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    return o


def _out_dir(args):
    """The --out directory, refused early if it names an existing file."""
    if not getattr(args, "out", None):
        return None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CLIError(f"--out = {args.out!r} is an existing file, not a directory")
    return out


# ---------------------------------------------------------------------------------------------------
# commands
# ---------------------------------------------------------------------------------------------------

def cmd_asymptotics(args) -> int:
    from reduced.asymptotics import appendix_regimes, asymptotics

    p = _params(args)
    a = asymptotics(p.mass, p.bending_stiffness, p.freq, p.u_amp, p.gravity)
    out = {"mass": p.mass, "bending_stiffness": p.bending_stiffness, "freq": p.freq, "u_amp": p.u_amp,
           "gravity": p.gravity, **a.to_dict(), "ratio_minus_plus": a.ell_m_minus / a.ell_m_plus,
           "appendix": appendix_regimes(p.mass, p.bending_stiffness, p.freq, p.u_amp, p.gravity)}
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
    if result.outcome == "sustained" and result.t[-1] - result.t[0] >= 2 * average_periods / result.params.freq:
        figs.append(plots.time_series(result, out / "time_series_last.png", last_periods=10))
        figs.append(plots.phase_portraits(result, out / "phase_portraits.png", average_periods))
        figs.append(plots.spectra(result, out / "spectra.png", average_periods))
    return figs


def cmd_run(args) -> int:
    from reduced.analysis import classify

    p = _params(args)
    _positive("--duration", args.duration)
    _positive("--average-periods", args.average_periods, integer=True)
    out = _out_dir(args)
    if args.engine == "reduced":
        from reduced import dynamics

        start = args.start
        if start in ("auto", "counterphase"):
            initial, start_used = dynamics.counterphase_initial_state(p), "counterphase"
        elif start == "hold":
            ell_hold = args.ell_hold
            if ell_hold is None:
                from reduced.asymptotics import asymptotics
                ell_hold = min(asymptotics(p.mass, p.bending_stiffness, p.freq, p.u_amp, p.gravity).ell_m_minus,
                               0.9 * p.rod_length)
            initial, start_used = dynamics.hold_and_release(p, ell_hold), "hold"
        else:
            raise CLIError(f"--start = {start!r}: the reduced engine takes 'auto', 'counterphase' or 'hold'")
        result = dynamics.simulate(p, args.duration, initial, steps_per_period=args.steps_per_period)
        result.metadata["start"] = start_used
    else:
        from mjsim.simulate import run_mujoco

        start = args.start if args.start in ("auto", "reduced", "hold") else Path(args.start)
        if isinstance(start, Path) and not start.exists():
            raise CLIError(f"--start = {args.start!r} is neither 'auto', 'reduced', 'hold' nor an existing state file")
        _positive("--n-segments", args.n_segments, integer=True)
        _positive("--timestep", args.timestep)
        result = run_mujoco(p, args.duration, start, n_segments=args.n_segments, timestep=args.timestep,
                            ell_hold=args.ell_hold, progress=not args.json and sys.stderr.isatty(),
                            state_out=(out / "final_state") if out else None,
                            model_out=(out / "model.xml") if out else None)
    cls = classify(result.t, result.ell, p.freq, result.outcome, args.average_periods)
    summary = {"engine": args.engine, "outcome": result.outcome, "message": result.message,
               "t_event": result.t_event,
               "regime": cls.regime, "ell_mean": cls.ell_mean, "ell_min": cls.ell_min, "ell_max": cls.ell_max,
               "poincare_spread": cls.poincare_spread, "settled": cls.settled, "converging": cls.converging,
               "average_periods": cls.n_periods,
               "start": result.metadata.get("start"), "params": p.to_dict()}
    for key in ("wall_time", "sim_time", "n_segments", "timestep"):
        if key in result.metadata:
            summary[key] = result.metadata[key]
    summary.setdefault("sim_time", float(result.t[-1] - result.t[0]))
    summary = _finite(summary)
    if out:
        result.save(out / "run")
        figs = _run_figures(result, out, args.average_periods)
        summary["files"] = [str(out / "run.npz"), str(out / "run.json")] + [str(f) for f in figs]
        (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_jsonable))
    lines = [f"{args.engine}: {result.message}" + (f" at t = {result.t_event:.4f} s" if result.t_event else "")]
    if cls.regime in ("P", "QP"):
        lines.append(f"regime {cls.regime}: ell_mean = {cls.ell_mean:.6f} m, ell in [{cls.ell_min:.6f}, "
                     f"{cls.ell_max:.6f}] m over the last {cls.n_periods} periods")
    if out:
        lines.append(f"wrote {out}/")
    _emit(args, summary, lines)
    return 0


def _engine_reduced_only(args, what: str) -> None:
    if args.engine != "reduced":
        raise CLIError(f"--engine = {args.engine!r}: {what} runs on the reduced engine only "
                       "(a MuJoCo sweep costs hours; use 'sleeve run --engine mujoco' point by point)")


def cmd_sweep(args) -> int:
    from reduced import plots
    from reduced.sweep import frequency_grid, sweep

    _engine_reduced_only(args, "sweep")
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
    res = sweep(p, freqs, settle_periods=args.settle_periods, average_periods=args.average_periods,
                stop_at_loss=not args.no_stop, progress=not args.json and sys.stderr.isatty())
    summary = res.summary()
    if out:
        summary = res.save(out)
        plots.bifurcation(res, out / "bifurcation.png")
    lines = [f"{pt.freq:8.3f} Hz  {pt.regime:2s}  ell_mean = {pt.ell_mean:.5f} m  [{pt.ell_min:.5f}, {pt.ell_max:.5f}]"
             for pt in res.points]
    lines.append(f"last sustained: {summary['last_sustained_freq']} Hz; lost at {summary['lost_at_freq']} Hz "
                 f"({summary['lost_outcome']}); regime changes: {summary['regime_changes']}")
    _emit(args, summary, lines)
    return 0


def cmd_protocol(args) -> int:
    from reduced.sweep import amplitude_protocol, frequency_protocol

    _engine_reduced_only(args, "protocol")
    p = _params(args)
    _positive("--step-seconds", args.step_seconds)
    _positive("--hold-seconds", args.hold_seconds)
    show = not args.json and sys.stderr.isatty()
    if args.kind == "amplitude":
        _positive("--u-step", args.u_step)
        if args.u_start is not None:
            _positive("--u-start", args.u_start)
        res = amplitude_protocol(p, args.u_start, u_step=args.u_step, step_seconds=args.step_seconds,
                                 hold_seconds=args.hold_seconds, progress=show)
        crit_name, unit = "u_amp_critical", "m"
    else:
        if args.freq_stop is None:
            raise CLIError("protocol frequency needs --freq-stop [Hz] (the direction comes from --freq to --freq-stop)")
        _positive("--freq-step", args.freq_step)
        res = frequency_protocol(p, args.freq_stop, freq_step=args.freq_step, step_seconds=args.step_seconds,
                                 hold_seconds=args.hold_seconds, progress=show)
        crit_name, unit = "freq_critical", "Hz"
    summary = {"kind": res.kind, crit_name: res.critical_value, "outcome": res.outcome, "t_end": res.t_end,
               "n_steps": len(res.steps), "params": p.to_dict()}
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "protocol.json").write_text(json.dumps(res.to_dict(), indent=2, default=_jsonable))
    _emit(args, summary, [f"protocol ({res.kind}): {res.outcome} at {crit_name} = {res.critical_value} {unit} "
                          f"after {res.t_end:.1f} s"])
    return 0


def cmd_critical_curve(args) -> int:
    from reduced import plots
    from reduced.sweep import critical_curve, frequency_grid

    _engine_reduced_only(args, "critical-curve")
    p = _params(args)
    out = _out_dir(args)
    for name in ("u_max", "u_step", "step_seconds", "hold_seconds"):
        _positive("--" + name.replace("_", "-"), getattr(args, name))
    _positive("--settle-periods", args.settle_periods, integer=True)
    if args.u_max < args.u_start:
        raise CLIError(f"--u-max = {args.u_max} m must be >= --u-start = {args.u_start} m")
    try:
        freqs = frequency_grid(args.freq_start, args.freq_stop, args.freq_step)
    except ParameterError as e:
        raise CLIError(str(e).replace("freq_step", "--freq-step"))
    _positive("--u-start", args.u_start)
    curve = critical_curve(p, freqs, u_start=args.u_start, u_max=args.u_max, settle_periods=args.settle_periods,
                           progress=not args.json and sys.stderr.isatty(), u_step=args.u_step,
                           step_seconds=args.step_seconds, hold_seconds=args.hold_seconds)
    summary = curve.summary()
    if out:
        curve.save(out)
        plots.critical_curve_plot(curve, out / "critical_curve.png")
    _emit(args, summary, [f"{pt['freq']:7.3f} Hz  u_cr = {pt['u_amp_critical']}  (start {pt['start']} at "
                          f"{pt['u_amp_start']} m; {pt['outcome']})" for pt in summary["points"]])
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
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {out}/ (bifurcation_high.png, bifurcation_island.png, per-branch sweep.csv and summary.json)")
    return 0


def cmd_video(args) -> int:
    """Off-screen video of a MuJoCo run (EGL by default; MUJOCO_GL=osmesa for software OSMesa)."""
    import os

    p = _params(args)
    _positive("--duration", args.duration)
    for name in ("fps", "width", "height", "n_segments"):
        _positive("--" + name.replace("_", "-"), getattr(args, name), integer=True)
    if Path(args.out).suffix not in (".mp4", ".gif"):
        raise CLIError(f"--out = {args.out!r} must end in .mp4 or .gif")
    os.environ.setdefault("MUJOCO_GL", "egl")       # read by mujoco at its first import, which is below
    from mjsim.render import render_run

    try:
        result, meta = render_run(p, args.duration, args.out, fps=args.fps, width=args.width, height=args.height,
                                  camera=args.camera, start=args.start, n_segments=args.n_segments,
                                  progress=not args.json and sys.stderr.isatty())
    except Exception as e:  # an OpenGL context that cannot be made is an environment problem, not a bug
        if type(e).__name__ in ("FatalError", "ArgumentError") or "GL" in str(e) or "EGL" in str(e):
            raise CLIError(f"off-screen rendering is unavailable with MUJOCO_GL={os.environ.get('MUJOCO_GL')}"
                           f" ({type(e).__name__}: {e}); install libegl1/libegl-mesa0 or libosmesa6")
        raise
    summary = {"outcome": result.outcome, "message": result.message, **meta,
               "wall_time": result.metadata.get("wall_time"), "params": p.to_dict()}
    _emit(args, summary, [f"wrote {meta['video']}: {meta['frames']} frames ({meta['seconds_per_frame'] * 1e3:.0f} ms "
                          f"each, {meta['gl_backend']}); run {result.outcome}"])
    return 0


def cmd_eshelby(args) -> int:
    from mjsim.simulate import eshelby_static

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
    from mjsim.simulate import run_settings, start_ell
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

    r = sub.add_parser("run", help="one time history")
    r.add_argument("--engine", choices=("reduced", "mujoco"), default="reduced")
    _add_system_args(r)
    r.add_argument("--duration", type=float, default=60.0, help="simulated time [s] (default 60)")
    r.add_argument("--start", default="auto", help="auto | counterphase (reduced) | reduced (mujoco) | hold | saved-state path (mujoco)")
    r.add_argument("--ell-hold", type=float, help="external length held by the hold-and-release start [m]")
    r.add_argument("--average-periods", type=int, default=60, help="periods in the analysis window (paper: 60)")
    r.add_argument("--steps-per-period", type=int, default=100, help="reduced engine: RK4 steps per period")
    r.add_argument("--n-segments", type=int, default=80, help="mujoco engine: capsules N")
    r.add_argument("--timestep", type=float, default=1e-4, help="mujoco engine: time step [s]")
    r.add_argument("--out", help="output directory (data, figures, summary.json)")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=cmd_run)

    s = sub.add_parser("sweep", help="frequency sweep with continuation; bifurcation diagram")
    s.add_argument("--engine", choices=("reduced", "mujoco"), default="reduced")
    _add_system_args(s, freq=False)
    s.add_argument("--freq-start", type=float, required=True, help="first frequency [Hz]")
    s.add_argument("--freq-stop", type=float, required=True, help="last frequency [Hz]")
    s.add_argument("--freq-step", type=float, default=0.05, help="step magnitude [Hz] (> 0)")
    s.add_argument("--settle-periods", type=int, default=200)
    s.add_argument("--average-periods", type=int, default=60)
    s.add_argument("--no-stop", action="store_true", help="go on after a loss (restarting on the asymptotic solution)")
    s.add_argument("--out")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_sweep)

    pr = sub.add_parser("protocol", help="the experimental protocols of section 2")
    pr.add_argument("kind", choices=("frequency", "amplitude"))
    pr.add_argument("--engine", choices=("reduced", "mujoco"), default="reduced")
    _add_system_args(pr)
    pr.add_argument("--u-start", type=float, help="amplitude protocol: starting amplitude [m] (default --u-amp)")
    pr.add_argument("--u-step", type=float, default=1e-4, help="amplitude step [m] (paper: 0.1 mm)")
    pr.add_argument("--freq-stop", type=float, help="frequency protocol: frequency to step towards [Hz]")
    pr.add_argument("--freq-step", type=float, default=0.05, help="frequency step magnitude [Hz] (paper: 0.05)")
    pr.add_argument("--step-seconds", type=float, default=None, help="seconds per step (paper: 10 amplitude, 15 frequency)")
    pr.add_argument("--hold-seconds", type=float, default=60.0, help="initial hold [s] (paper: 60)")
    pr.add_argument("--out")
    pr.add_argument("--json", action="store_true")
    pr.set_defaults(func=cmd_protocol)

    c = sub.add_parser("critical-curve", help="u_amp,cr(f) from protocol-(i) runs (Fig. 3)")
    c.add_argument("--engine", choices=("reduced", "mujoco"), default="reduced")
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
    c.add_argument("--out")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=cmd_critical_curve)

    b = sub.add_parser("bifurcation", help="main job: bifurcation diagram of System B (both branches)")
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

    v = sub.add_parser("video", help="off-screen rendered video of a MuJoCo run (EGL/OSMesa)")
    _add_system_args(v, default_system="exp130")
    v.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    v.add_argument("--start", default="auto", help="auto | reduced | hold | saved-state path")
    v.add_argument("--fps", type=int, default=30)
    v.add_argument("--width", type=int, default=640)
    v.add_argument("--height", type=int, default=480)
    v.add_argument("--camera", default="front", help="front | exit_closeup")
    v.add_argument("--n-segments", type=int, default=80)
    v.add_argument("--out", default="results/sleeve.mp4", help="output .mp4 or .gif")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=cmd_video)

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
    except (ArithmeticError, OverflowError) as e:   # e.g. --freq 1e-300
        print(f"sleeve {args.command}: error: the inputs are outside the range this model can evaluate ({e})",
              file=sys.stderr)
        return 2
    except BrokenPipeError:   # output piped into e.g. `head`
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
