"""The study commands of ``sleeve``: ``lumping`` and ``inertia`` (grids through the execution layer).

Lists on the command line are comma-separated SI values; per-amplitude frequency lists are separated
by semicolons (``--freqs "2.0,2.3,2.6;2.5,2.8,3.1"`` for ``--u-amps 0.005,0.0035``). Bad input exits with
status 2 and a line naming the option (through :func:`mjsim.cli.main`).
"""
from __future__ import annotations

import argparse
import math
import re

from reduced.parameters import LUMPING_RULES, ParameterError

from .cli import (CLIError, _add_exec_args, _add_rule_damper, _emit, _exec, _out_dir, _positive, _rule_damper_over,
                  _show)

__all__ = ["add_parsers", "cmd_lumping", "cmd_inertia", "cmd_critical_curves"]


def _floats(text, option: str, *, lo: float = 0.0, hi: float = math.inf) -> tuple:
    """Comma-separated numbers in (lo, hi] from ``text``; CLIError naming ``option`` otherwise."""
    try:
        vals = tuple(float(x) for x in str(text).split(",") if x.strip())
    except ValueError:
        raise CLIError(f"{option} = {text!r} must be numbers separated by commas")
    if not vals:
        raise CLIError(f"{option} = {text!r} names no value")
    for v in vals:
        if not (math.isfinite(v) and lo < v <= hi):
            raise CLIError(f"{option}: {v!r} is outside ({lo:g}, {hi:g}]")
    return vals


def _freq_lists(text, n_amps: int) -> tuple:
    parts = [p for p in str(text).split(";") if p.strip()]
    if len(parts) == 1:
        parts = parts * n_amps
    if len(parts) != n_amps:
        raise CLIError(f"--freqs = {text!r} gives {len(parts)} frequency lists for {n_amps} amplitudes "
                       "(one list for all, or one per amplitude separated by ';')")
    return tuple(_floats(p, "--freqs", lo=0.1 - 1e-12, hi=100.0) for p in parts)


def _none_or(text: str, parse) -> tuple:
    """() for 'none', else ``parse(text)``."""
    return () if text.strip().lower() == "none" else parse(text)


def _names(text: str) -> tuple:
    return tuple(x.strip() for x in text.split(",") if x.strip())


def _tuples(text, option: str, size: int, what: str) -> tuple:
    """';'-separated groups of ``size`` comma-separated numbers (``what`` names them), or () for 'none'."""
    if text is None or str(text).strip().lower() == "none":
        return ()
    out = []
    for part in str(text).split(";"):
        if part.strip():
            v = _floats(part, option)
            if len(v) != size:
                raise CLIError(f"{option}: {part!r} must be {size} numbers {what}")
            out.append(v)
    return tuple(out)


def _add_common(p: argparse.ArgumentParser, out_default: str, height: bool = True) -> None:
    p.add_argument("--tiny", action="store_true", help="a grid small enough for a smoke test (about a minute)")
    p.add_argument("--n-segments", type=int, help="chain N (default 80)")
    p.add_argument("--timestep", type=float, help="chain h [s] (default 1e-4)")
    if height:
        p.add_argument("--height-seconds", type=float, help="length of each height run [s]")
    p.add_argument("--report-only", action="store_true", help="run nothing: report what --out already holds")
    _add_exec_args(p)
    p.add_argument("--out", default=out_default, help="study directory; running again on it resumes")
    p.add_argument("--json", action="store_true")


def _common_over(args) -> dict:
    over = {}
    if args.n_segments is not None:
        _positive("--n-segments", args.n_segments, integer=True)
        over["n_segments"] = args.n_segments
    if args.timestep is not None:
        _positive("--timestep", args.timestep)
        over["timestep"] = args.timestep
    if getattr(args, "height_seconds", None) is not None:
        _positive("--height-seconds", args.height_seconds)
        over["height_seconds"] = args.height_seconds
    return over


#: Configuration fields that have a command-line option of the same name (``--n-segments`` for n_segments).
_OPTIONS = ("n_segments", "timestep", "height_seconds", "tip_masses", "rod_masses", "u_amps", "freqs", "rules",
            "mujoco_edges", "ds_check", "systems", "system", "mujoco_freqs", "freq_start", "freq_stop", "freq_step",
            "tip_gyration_radii", "roller_pitches", "orbit_rules", "ds_check_freqs", "edge_members", "factors",
            "contact_time_constants", "clearances", "converged_edge_members")


def _config_error(e: Exception) -> CLIError:
    """A configuration's ParameterError with its field names spelled as the options that set them."""
    pattern = r"(?<![\w-])(" + "|".join(_OPTIONS) + r")(?!\w)"
    return CLIError(re.sub(pattern, lambda m: "--" + m.group(1).replace("_", "-"), str(e)))


def cmd_lumping(args) -> int:
    """Which Delta m rule the chain supports (mjsim.lumping_study)."""
    from .lumping_study import LumpingConfig, run_lumping

    out = _out_dir(args, required=True)
    ex = _exec(args)
    over = _common_over(args)
    if args.tip_masses is not None:
        over["tip_masses"] = _floats(args.tip_masses, "--tip-masses", hi=10.0)
    if args.rod_masses is not None:
        over["rod_masses"] = _floats(args.rod_masses, "--rod-masses", hi=10.0)
    if args.u_amps is not None:
        over["u_amps"] = _floats(args.u_amps, "--u-amps", hi=0.02)
    if args.freqs is not None:
        n = len(over.get("u_amps", LumpingConfig.tiny().u_amps if args.tiny else LumpingConfig().u_amps))
        over["freqs"] = _freq_lists(args.freqs, n)
    elif "u_amps" in over:
        raise CLIError("--u-amps needs --freqs (the frequencies inside each amplitude's island)")
    if args.rules is not None:
        rules = _names(args.rules)
        bad = [r for r in rules if r not in LUMPING_RULES]
        if bad or not rules:
            raise CLIError(f"--rules = {args.rules!r}: each must be one of {LUMPING_RULES}")
        over["rules"] = rules
    if args.mujoco_edges is not None:
        over["mujoco_edges"] = _tuples(args.mujoco_edges, "--mujoco-edges", 3, "m_L,gamma_L,u_amp [kg, kg, m]")
    if args.ds_check is not None:
        over["ds_check"] = _tuples(args.ds_check, "--ds-check", 2, "m_L,gamma_L [kg]")
    if args.converged_edge_members is not None:
        over["converged_edge_members"] = args.converged_edge_members
    if args.no_reduced_edges:
        over["reduced_edges"] = False
    _rule_damper_over(args, over)
    try:
        cfg = LumpingConfig.tiny(**over) if args.tiny else LumpingConfig(**over)
    except ParameterError as e:
        raise _config_error(e)
    s = run_lumping(cfg, out, progress=_show(args), report_only=args.report_only, **ex)
    lines = []
    for rule, d in s["rule_errors"].items():
        if d["mean_abs"] is not None:
            lines.append(f"{rule:9s}: mean error {d['mean'] * 100:+.2f} %, mean |error| {d['mean_abs'] * 100:.2f} %, "
                         f"max {d['max_abs'] * 100:.2f} % over {d['n']} rows")
    if s["supported_rule"]:
        lines.append(f"the chain's heights support '{s['supported_rule']}' ('{s['supported_rule_bias_corrected']}' "
                     "with the chain's light-rod bias removed)")
    if s.get("execution"):
        e = s["execution"]
        lines.append(f"tasks: {e['done']}/{e['tasks']} done, {e['failed']} failed, wall {e['wall']:.0f} s")
    if s.get("missing_tasks"):
        lines.append(f"{len(s['missing_tasks'])} task(s) not yet run")
    lines.append(f"wrote {out}/report.md, lumping.json, results.csv and figures")
    _emit(args, s, lines)
    return 0


def cmd_inertia(args) -> int:
    """What else the reduced model leaves out: tip rotary inertia, the sleeve, contacts (mjsim.inertia_study)."""
    from .inertia_study import InertiaConfig, run_inertia

    out = _out_dir(args, required=True)
    ex = _exec(args)
    over = _common_over(args)
    if args.freqs is not None:
        over["freqs"] = _floats(args.freqs, "--freqs", lo=0.1 - 1e-12, hi=100.0)
    if args.tip_gyration_radii is not None:
        over["tip_gyration_radii"] = _floats(args.tip_gyration_radii, "--tip-gyration-radii", lo=-1e-300, hi=0.1)
    if args.roller_pitches is not None:
        over["roller_pitches"] = _floats(args.roller_pitches, "--roller-pitches", hi=0.1)
    if args.contact_time_constants is not None:
        over["contact_time_constants"] = _floats(args.contact_time_constants, "--contact-time-constants", hi=0.01)
    if args.clearances is not None:
        over["clearances"] = _floats(args.clearances, "--clearances", hi=0.01)
    if args.system is not None:
        from reduced.parameters import get_preset
        try:
            pre = get_preset(args.system)
        except ParameterError as e:
            raise _config_error(e)
        over.update(system=args.system, tip_mass=pre.tip_mass, rod_mass=pre.rod_mass)
    if args.edges:
        over["edges"] = True
    if args.edge_members is not None:
        if not args.edges:
            raise CLIError("--edge-members needs --edges (the members are protocol runs)")
        over["edge_members"] = args.edge_members
    if args.factors is not None:
        from .inertia_study import FACTORS
        text = args.factors.strip()
        over["factors"] = () if text.lower() == "none" else tuple(x.strip() for x in text.split(","))
        bad = [f for f in over["factors"] if f not in FACTORS]
        if bad:
            raise CLIError(f"--factors = {args.factors!r}: {', '.join(bad)} is not a factor; choose among "
                           f"{', '.join(FACTORS)}, or 'none' (the base alone)")
    try:
        cfg = InertiaConfig.tiny(**over) if args.tiny else InertiaConfig(**over)
    except ParameterError as e:
        raise _config_error(e)
    s = run_inertia(cfg, out, progress=_show(args), report_only=args.report_only, **ex)
    lines = [f"{r['factor']:>18s} = {r['label']:>10s}: ell_mean {r['ell_mean_text']} at {r['freq']:.2f} Hz"
             for r in s["rows"]]
    lines.append(f"wrote {out}/report.md, inertia.json, results.csv and figures")
    _emit(args, s, lines)
    return 0


def cmd_critical_curves(args) -> int:
    """u_amp,cr(f) of the experimental rods, the chain against every rule (mjsim.critical_study)."""
    from .critical_study import CriticalConfig, run_critical

    out = _out_dir(args, required=True)
    ex = _exec(args)
    over = _common_over(args)
    if args.systems is not None:
        over["systems"] = _names(args.systems)
    if args.rules is not None:
        over["rules"] = _names(args.rules)
    for name in ("mujoco_freqs", "ds_check_freqs"):
        text = getattr(args, name)
        if text is not None:
            opt = "--" + name.replace("_", "-")
            over[name] = _none_or(text, lambda t: _floats(t, opt, lo=0.1 - 1e-12, hi=100.0))
    if args.orbit_rules is not None:
        over["orbit_rules"] = _none_or(args.orbit_rules, _names)
    _rule_damper_over(args, over)
    for name in ("freq_start", "freq_stop", "freq_step"):
        v = getattr(args, name)
        if v is not None:
            _positive("--" + name.replace("_", "-"), v)
            over[name] = v
    try:
        cfg = CriticalConfig.tiny(**over) if args.tiny else CriticalConfig(**over)
    except ParameterError as e:
        raise _config_error(e)
    s = run_critical(cfg, out, progress=_show(args), report_only=args.report_only, **ex)
    lines = []
    for sname, rules in s["reduced"].items():
        for rule, pts in rules.items():
            lines.append(f"{sname} {rule:9s}: sustained start at {sum(p['u_amp_start'] is not None for p in pts)} "
                         f"of {len(pts)} frequencies")
    for sname, pts in s["mujoco"].items():
        for p in pts:
            lines.append(f"{sname} chain {p['freq']:g} Hz: {p['outcome']}, u_cr = {p['u_amp_critical']}")
    lines.append(f"wrote {out}/report.md, critical.json, results.csv and figures")
    _emit(args, s, lines)
    return 0


def add_parsers(sub) -> None:
    """Register ``lumping`` and ``inertia`` on the ``sleeve`` sub-command parser."""
    lu = sub.add_parser("lumping", help="study: which Delta m rule the chain's distributed mass supports (grid "
                                        "gamma L x m_L x f x u, both engines, best-fit Delta m)",
                        description="Run the chain from mass-continuation starts over a grid of rod and tip masses, "
                                    "amplitudes and frequencies, the reduced model under every lumping rule beside "
                                    "it, fit the uniform Delta m that reproduces each chain height and measure the "
                                    "island edges; writes report.md, lumping.json, results.csv and figures. The "
                                    "default grid costs hours of CPU (see the README); --tiny is a smoke test.")
    lu.add_argument("--tip-masses", help="m_L list [kg] (default 0.130,0.303)")
    lu.add_argument("--rod-masses", help="gamma L list [kg] (default 0.002,0.01675,0.0335,0.067,0.134)")
    lu.add_argument("--u-amps", help="bar u_g list [m] (default 0.005,0.0035)")
    lu.add_argument("--freqs", help="frequencies [Hz]: one list, or one per amplitude separated by ';' "
                                    "(default '2.0,2.3,2.6;2.5,2.8,3.1')")
    lu.add_argument("--rules", help=f"reduced lumping rules, from {LUMPING_RULES} (default all)")
    lu.add_argument("--mujoco-edges", help="configurations 'm_L,gamma_L,u;...' [kg,kg,m] whose chain edges are "
                                           "measured, or 'none' (default 0.130,0.067,0.005;0.303,0.067,0.005)")
    lu.add_argument("--converged-edge-members", type=int,
                    help="also measure those edges at the cross-check's converged numerics (5 mm at the exit, "
                         "h = 5e-5 s), this many chain members per direction 1e-9 m apart (default 0; 20-40 min "
                         "each on one core)")
    lu.add_argument("--ds-check", help="configurations 'm_L,gamma_L;...' [kg] rerun at 2N, or 'none'")
    lu.add_argument("--no-reduced-edges", action="store_true", help="skip the reduced model's edges")
    _add_rule_damper(lu)
    _add_common(lu, "results/lumping")
    lu.set_defaults(func=cmd_lumping)

    ie = sub.add_parser("inertia", help="study: tip rotary inertia, discrete rollers, contact stiffness, clearance, "
                                        "ds and h, one factor at a time, the reduced model beside",
                        description="One-factor-at-a-time sensitivity of the chain's height (and, with --edges, "
                                    "its island edges) to what the reduced model leaves out; writes report.md, "
                                    "inertia.json, results.csv and figures.")
    ie.add_argument("--system", help="preset of the rod (default B: the light rod, m_L = 195 g, gamma L = 2 g)")
    ie.add_argument("--freqs", help="frequencies [Hz] (default 2.0,2.5,3.0)")
    ie.add_argument("--tip-gyration-radii", help="radii of gyration of the tip about the bending axis [m] "
                                                 "(default 0.001,0.01,0.0141,0.02,0.03)")
    ie.add_argument("--roller-pitches", help="roller pitches of the discrete sleeve [m] (default 0.010,0.016)")
    ie.add_argument("--contact-time-constants", help="the guide's contact time constants [s] (solref; default "
                                                     "4e-4,8e-4 against the base's 2e-4)")
    ie.add_argument("--clearances", help="gaps between the rod and each wall [m] (default 5e-5,2e-4 against 0)")
    ie.add_argument("--edges", action="store_true", help="also measure protocol (ii) edges per factor value "
                                                         "(~300-500 simulated s each)")
    ie.add_argument("--edge-members", type=int, help="with --edges: chain members per factor value and direction, "
                                                     "starts 1 nm apart (default 1; the chain's edges are "
                                                     "distributions: the cross-check runs 4)")
    ie.add_argument("--factors", help="factors to run, comma-separated, among tip_gyration_radius, sleeve, "
                                      "contact_time_constant, clearance, n_segments, timestep (default all; "
                                      "'none': the base alone)")
    _add_common(ie, "results/inertia")
    ie.set_defaults(func=cmd_inertia)

    cc = sub.add_parser("critical-curves", help="study: u_amp,cr(f) of exp130 and exp303, 2.5-17 Hz, the chain "
                                                "against every lumping rule",
                        description="Protocol (i) critical amplitudes of the experimental rods: the reduced model "
                                    "under each lumping rule over a frequency grid, the chain at chosen frequencies "
                                    "from the first sustained start it finds; report.md, critical.json, figures.")
    cc.add_argument("--systems", help="presets (default exp130,exp303)")
    cc.add_argument("--rules", help=f"reduced lumping rules from {LUMPING_RULES} (default all)")
    _add_rule_damper(cc)
    cc.add_argument("--freq-start", type=float, help="reduced grid start [Hz] (default 2.5)")
    cc.add_argument("--freq-stop", type=float, help="reduced grid stop [Hz] (default 17)")
    cc.add_argument("--freq-step", type=float, help="reduced grid step [Hz] (default 0.5)")
    cc.add_argument("--mujoco-freqs", help="chain frequencies [Hz], or 'none' (default 2.5,3,5,8,10.5,12,17)")
    cc.add_argument("--ds-check-freqs", help="chain frequencies [Hz] rerun at 2N (ds / 2), or 'none' (default: "
                                             "every --mujoco-freqs)")
    cc.add_argument("--orbit-rules", help="rules whose reduced orbit of the real rod the chain is started on when "
                                          f"its own starts fail, from {LUMPING_RULES}, or 'none' (default all)")
    _add_common(cc, "results/critical_curves", height=False)
    cc.set_defaults(func=cmd_critical_curves)
