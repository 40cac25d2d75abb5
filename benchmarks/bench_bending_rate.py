"""The exit's bending-rate damping: measured on the chain where the rod turns in the exit without sliding, and
put into the reduced model with its own kinematics.

``bench_orbit_dissipation`` (section 4) split the guide contacts' dissipation along the orbit into a sliding part
D(theta_L) ell'^2 and a bending-rate part C theta_L'^2 by least squares, which a periodic orbit conditions badly
(ell' and theta_L' are tied to theta_L there), and its section 6 put the bending-rate part into the reduced model
as tip damping. Here, at the cross-check's default numerics:

1. C measured directly (:func:`mjsim.pull.exit_bending_shake`): the rod held at ell, gravity and drive off, swung
   both ways by a transverse tip load at 1-3 Hz through 0.2-0.75 rad; the contacts' dissipation over
   <theta_L'^2>, at h and h / 2;
2. the orbit's contact dissipation (3.0 and 1.5 Hz, ``bench_orbit_dissipation``'s orbits and audits) against
   what the orbit's force fit slides away plus C <theta_L'^2>;
3. the slow (modulation) mode's Floquet |mu| with C in the reduced model as the Rayleigh function
   C theta_L'^2 / 2 (:class:`reduced.detent.Detent` ``theta_rate_damping``) against C counted as tip damping,
   beside the chain's ringdowns at 2.0-2.75 Hz (two of them run here);
4. the whole exit's edges (the flare, the fitted drag, ripple and residual < 25 Hz, 8 members) with C and
   zeta + zeta_int, zeta_int = zeta (D - contacts) / |W_damper| the integrator's share alone (the audit's
   dissipation less its own count of the contacts, at 3.0 Hz going up and 1.5 Hz going down), against section
   6's model (bending rate as tip damping) and the chain. The third row slides only what the contacts leave
   beside C <theta_L'^2> on the 3.0 Hz orbit (the fit's law scaled by that share): every term measured, none
   set by an edge;
5. sliding while the bend reverses: the swing of section 1 at 3 Hz with a 4 mm slide at 6 Hz (four phases);
   what the slide adds to the contacts' dissipation over <ell'^2>, against the steady pulls' contact drag and
   the orbit's, weighed on the same motion.

Run: ``python benchmarks/bench_bending_rate.py [--jobs 2]`` (10 shakes, 3 pulls, 2 orbits, 2 audits, the exit fit and 2
ringdowns where their stores lack them: about 18 minutes on 2 cores, then about 5 minutes of reduced model); output
``benchmarks/bench_bending_rate.txt``; stores ``benchmarks/results/bench_bending_rate`` and those of
``bench_orbit_dissipation`` and ``bench_whole_exit`` (shared, resumable).
"""
import dataclasses
import json
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import bench_args
from mjsim.crosscheck import CrosscheckConfig, light_tasks
from reduced.detent import Detent, ExitForceFit
from reduced.execution import Task, run_or_read

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_bending_rate"
FIT_STORE = HERE / "results" / "bench_whole_exit"
#: (ell [m], tip load amplitude [N], frequency [Hz], timestep divisor) of the bending shakes
SHAKES = ((0.44, 2.5, 1.0, 1), (0.44, 5.0, 1.0, 1), (0.44, 5.0, 1.0, 2), (0.40, 5.0, 1.0, 1), (0.44, 1.5, 2.0, 1),
          (0.44, 1.2, 3.0, 1))
ORBIT_KEYS = ("orbit-3Hz-h1", "orbit-1.5Hz-h1", "audit-3Hz-h1", "audit-1.5Hz-h1")
PULL_KEYS = ("pull-2N-h1", "pull-4N-h1", "pull-7N-h1")       # bench_orbit_dissipation's pulls at ell = 0.44 m
#: (ell [m], tip load amplitude [N], swing frequency [Hz], slide amplitude [m]) of section 5, at four phases of
#: the 2f slide: the 3.0 Hz orbit's rms ell' (0.11 m/s) is a 4 mm slide at 6 Hz
SLIDE = (0.44, 1.2, 3.0, 0.004)
SLIDE_PHASES = (0.0, 0.5, 1.0, 1.5)       # [pi rad]
EDGE_AUDIT = {"up": 3.0, "down": 1.5}      # [Hz] the audit nearest each edge (as bench_orbit_dissipation)
#: [Hz] the chain's ringdowns run here, beside docs/crosscheck_default's at 2.25 and 2.5 Hz
RING_FREQS = (2.0, 2.75)


def shake_task(params, settings, ell, tip_force, freq) -> dict:
    from mjsim.pull import exit_bending_shake
    return exit_bending_shake(params, settings, ell, tip_force, freq, cycles=4, settle_time=0.5).to_dict()


def shake_key(ell, P, f, k) -> str:
    return f"shake-{ell:g}m-{P:g}N-{f:g}Hz-h{k}"


def slide_task(params, settings, ell, tip_force, freq, amplitude, phase) -> dict:
    from mjsim.pull import exit_bending_shake
    return exit_bending_shake(params, settings, ell, tip_force, freq, cycles=4, settle_time=0.5,
                              slide_amplitude=amplitude, slide_phase=phase).to_dict()


def slide_key(phase_pi) -> str:
    ell, P, f, A = SLIDE
    return f"slide-{ell:g}m-{P:g}N-{f:g}Hz-{A * 1e3:g}mm-{phase_pi:g}pi"


def chain_runs(cfg: CrosscheckConfig, a) -> tuple:
    """The chain's tasks, each in its store: (shakes, orbits and audits, the exit fit)."""
    import bench_orbit_dissipation as od
    st, p = cfg.model_settings(), cfg.light_params()
    shakes = [Task(shake_key(ell, P, f, k), "bench_bending_rate:shake_task",
                   dict(params=p, settings=st.replace(timestep=st.timestep / k), ell=ell, tip_force=P, freq=f))
              for ell, P, f, k in SHAKES]
    ell, P, f, A = SLIDE
    shakes += [Task(slide_key(ph), "bench_bending_rate:slide_task",
                    dict(params=p, settings=st, ell=ell, tip_force=P, freq=f, amplitude=A, phase=ph * np.pi))
               for ph in SLIDE_PHASES]
    kw = dict(report_only=a.report_only, jobs=a.jobs, progress=True)
    orbit_tasks = [t for t in od.tasks(cfg) if t.key in ORBIT_KEYS + PULL_KEYS]
    fit_key = f"light-exit-mujoco-{cfg.exit_fit_freq:.2f}"
    fit_tasks = [t for t in light_tasks(cfg)[0] if t.key == fit_key]
    orbits = run_or_read(orbit_tasks, od.STORE, desc="orbits and audits", **kw).outcomes
    fits = run_or_read(fit_tasks, FIT_STORE, desc="exit fit", **kw).outcomes
    shaken = run_or_read(shakes, STORE, desc="bending shakes", **kw).outcomes
    rings = [t for t in light_tasks(dataclasses.replace(cfg, ringdown_freqs=RING_FREQS))[0]
             if t.key.startswith("light-ringdown-mujoco-")]
    rung = run_or_read(rings, STORE, desc="chain ringdowns", **kw).outcomes
    done = lambda outs: {k: o.value for k, o in outs.items() if o.status == "done"}
    return {**done(shaken), **done(rung)}, done(orbits), done(fits).get(fit_key)


def orbit_terms(od_values: dict, fitted, C: float) -> dict:
    """{f: the 3.0 / 1.5 Hz orbit's and audit's powers [W]}: the audit's dissipation beyond the damper ``d``, its
    count of the contacts ``contacts``, the damper's ``damp``, the orbit record's contacts ``orbit_contacts``,
    what the drag of ``fitted`` (a Detent) slides away on it ``sliding`` and C <theta_L'^2> ``bending``."""
    import bench_orbit_dissipation as od
    terms = {}
    for f in (3.0, 1.5):
        o = od.orbit(od_values[f"orbit-{f:g}Hz-h1"])
        au = od_values[f"audit-{f:g}Hz-h1"]
        seconds = au["periods"] / au["freq"]
        contacts = au.get("contacts", o.mean_power * seconds) / seconds     # older audits lack their own count
        terms[f] = dict(d=au["dissipated"] / seconds, contacts=contacts, damp=abs(au["work_damper"]) / seconds,
                        orbit_contacts=o.mean_power,
                        sliding=float(np.mean(fitted.drag_at(np.abs(o.theta_tip), o.ell) * o.ell_rate ** 2)),
                        bending=C * float(np.mean(np.gradient(o.theta_tip, o.t) ** 2)))
    return terms


def edge_zeta_add(cfg: CrosscheckConfig, terms: dict, direction: str, sliding_scale: float, c: float) -> float:
    """zeta's addition for the dissipation a model leaves out, from the audit nearest the edge (EDGE_AUDIT):
    with c = 0 the bending rate counts as tip damping (section 6 of bench_orbit_dissipation), with c > 0 only the
    integrator's share (the audit less its count of the contacts)."""
    t = terms[EDGE_AUDIT[direction]]
    if c:
        return cfg.zeta * (t["d"] - t["contacts"]) / t["damp"]
    return cfg.zeta * (t["d"] - sliding_scale * t["sliding"]) / t["damp"]


def _whole_exit(args):
    from mjsim.crosscheck import whole_exit_row
    cfg, fit, law, name, directions, c = args
    return whole_exit_row(cfg, fit, law, name, directions, theta_rate_damping=c)


def report(cfg: CrosscheckConfig, shakes: dict, od_values: dict, fit_value, jobs: int) -> list:
    import bench_orbit_dissipation as od
    from bench_whole_exit import chain_edges
    from mjsim.pull import DragLaw
    from reduced.floquet import floquet_scan

    lines = [f"light rod, u_amp = {cfg.u_amp * 1e3:g} mm, the default cross-check's numerics ({cfg.numerics()})", "",
             "1. bending shakes: the rod held at ell, swung by P sin(2 pi f t) (gravity, drive and tip damper off); "
             "the guide contacts' dissipation over <theta_L'^2> is C",
             "| ell [m] | P [N] | f [Hz] | h [s] | |theta_L| max [rad] | rms theta_L' [rad/s] | rms ell' [m/s] | "
             "contacts [mW] | C [N m s] |", "|---|---|---|---|---|---|---|---|---|"]
    cs = []
    for ell, P, f, k in SHAKES:
        r = shakes.get(shake_key(ell, P, f, k))
        if r is None:
            lines.append(f"| {ell:g} | {P:g} | {f:g} | {cfg.timestep / k:g} | not run | | | | |")
            continue
        if k == 1:
            cs.append(r["theta_rate_damping"])
        lines.append(f"| {ell:g} | {P:g} | {f:g} | {cfg.timestep / k:g} | {r['theta_amplitude']:.3f} | "
                     f"{r['theta_rate_rms']:.2f} | {r['ell_rate_rms']:.1e} | {r['contact_power'] * 1e3:.4f} ± "
                     f"{r['contact_power_error'] * 1e3:.4f} | {r['theta_rate_damping']:.3g} |")
    if not cs or fit_value is None or not all(k in od_values for k in ORBIT_KEYS):
        return lines + ["", "the orbits, audits or exit fit are missing: run without --report-only"]
    C = statistics.median(cs)
    lines.append(f"C at h (median of {len(cs)}): {C:.3g} N m s, range {min(cs):.3g}-{max(cs):.3g}")

    fit = ExitForceFit.from_dict(fit_value["fit"])
    fitted = fit.detent(scale=0.0)
    lines += ["", f"2. the orbits: the contacts' dissipation against the orbit fit's sliding ({fit.drag:.4f} "
              f"{fit.drag_theta2:+.3f} theta^2 N s/m) and C <theta_L'^2>",
              "| f [Hz] | contacts, orbit record [mW] | audit: D / contacts / D - contacts [mW] | fit's sliding [mW] | "
              "C <theta_L'^2> [mW] | (sliding + bending) / contacts | |W_damper| / t [mW] |",
              "|---|---|---|---|---|---|---|"]
    terms = orbit_terms(od_values, fitted, C)
    for f, t in terms.items():
        d_pw, contacts, sliding, bending, damp = t["d"], t["contacts"], t["sliding"], t["bending"], t["damp"]
        lines.append(f"| {f:g} | {t['orbit_contacts'] * 1e3:.3f} | {d_pw * 1e3:.3f} / {contacts * 1e3:.3f} / "
                     f"{(d_pw - contacts) * 1e3:.3f} | {sliding * 1e3:.3f} | {bending * 1e3:.3f} | "
                     f"{(sliding + bending) / t['orbit_contacts']:.2f} | {damp * 1e3:.2f} |")
    t3 = terms[3.0]
    s_bal = max(t3["orbit_contacts"] - t3["bending"], 0.0) / t3["sliding"]
    lines.append(f"the share of the fit's sliding that the 3.0 Hz contacts leave beside C <theta_L'^2>: {s_bal:.2f}")

    models = [("fit's drag, bending rate as tip damping", 1.0, 0.0),
              ("fit's drag + C theta_L'^2", 1.0, C),
              (f"fit's drag x {s_bal:.2f} + C theta_L'^2", s_bal, C)]
    doc = json.loads((HERE.parent / "docs" / "crosscheck_default" / "crosscheck.json").read_text())
    rings = {r["freq"]: r for r in doc["light_rod"]["stability"]["ringdowns"] if r["engine"] == "mujoco"}
    rings.update({v["row"]["freq"]: v["row"] for k, v in shakes.items() if k.startswith("light-ringdown-")})
    freqs = sorted(rings)
    p = cfg.light_params()
    lines += ["", "3. the slow mode: |mu| of the modulation pair (Floquet, per drive period; the flare, drag and C, "
              "zeta + the up edge's zeta_add) against the chain's ringdowns (2.25 and 2.5 Hz from docs/crosscheck_default, "
              f"{' and '.join(f'{f:g}' for f in RING_FREQS)} Hz here; 80 s from the reduced orbit kicked by 3 mm)",
              "| model | zeta_add | " + " | ".join(f"{f:g} Hz" for f in freqs) + " |", "|---|---|" + "---|" * len(freqs)]
    for name, s, c in models:
        det = Detent(scale=0.0, drag=s * max(fit.drag, 0.0), drag_theta2=s * fit.drag_theta2, theta_rate_damping=c)
        z = edge_zeta_add(cfg, terms, "up", s, c)
        res = {r.freq: r for r in floquet_scan(p.replace(zeta=cfg.zeta + z, freq=freqs[0]), freqs, detent=det,
                                               flare=cfg.flare())}
        lines.append(f"| {name} | {z:.6f} | " + " | ".join(
            f"{res[f].modulation()[0]:.5f}" if f in res else "-" for f in freqs) + " |")
    lines.append("| **chain** (ringdown; fit rms [m], outcome) | | " + " | ".join(
        f"{rings[f]['modulation_modulus']:.5f} ({rings[f]['fit_rms']:.1e}, {rings[f]['outcome']})" for f in freqs)
        + " |")

    runs, meta = [], []
    for name, s, c in models:
        for direction in ("up", "down"):
            z = edge_zeta_add(cfg, terms, direction, s, c)
            runs.append((dataclasses.replace(cfg, zeta=cfg.zeta + z), fit, DragLaw(s * fit.drag, s * fit.drag_theta2),
                         name, (direction,), c))
            meta.append((name, direction, z))
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        rows = list(pool.map(_whole_exit, runs))
    lines += ["", f"4. the whole exit (the flare, the drag, the fitted ripple and residual < 25 Hz, {cfg.detent_phases} "
              "members), zeta + zeta_add (the audit at 3.0 Hz going up, 1.5 Hz going down)",
              "| model | direction | zeta_add | f_cr [Hz]: median (members) |", "|---|---|---|---|"]
    for (name, direction, z), row in zip(meta, rows):
        vals = ", ".join(f"{x:.2f}" if x is not None else "-" for x in row[direction + "_values"])
        cell = f"{row[direction]:.3f} ({vals})" if row[direction] is not None else f"- ({row[direction + '_outcome']})"
        lines.append(f"| {name} | {direction} | {z:.6f} | {cell} |")
    ch = chain_edges()
    for d in ("up", "down"):
        lines.append(f"| **chain** (docs/crosscheck_default, 4 members) | {d} | | "
                     f"{ch[d][0]:.3f} ({', '.join(f'{x:.2f}' for x in ch[d][1])}) |")
    return lines + slide_lines(shakes, od_values, terms, fitted)


def slide_lines(shakes: dict, od_values: dict, terms: dict, fitted) -> list:
    """Section 5: sliding while the exit's bending reverses (the swing of section 1 with a 2f slide), the
    dissipation the slide adds over <ell'^2>, against the pulls' contact drag and the orbit's, weighed on the
    same motion."""
    import bench_orbit_dissipation as od
    ell, P, f, A = SLIDE
    bend = shakes.get(shake_key(ell, P, f, 1))
    pulls = sorted((v["theta_tip"], v["contact_drag"]) for k, v in od_values.items() if k in PULL_KEYS)
    lines = ["", f"5. sliding while the bend reverses: the swing of section 1 at {f:g} Hz ({P:g} N, ell = {ell:g} m) "
             f"with ell(t) = ell + {A * 1e3:g} mm sin(2 w t + phi); the slide's dissipation = contacts less the swing's "
             "alone, over <ell'^2>, against the pulls' contact drag at ell = 0.44 m (2, 4, 7 N; linear in theta_L, "
             "held at the ends) and the orbit fit's drag, both weighed by ell'^2 on the same samples",
             "| phi [pi rad] | |theta_L| max [rad] | rms ell' [m/s] | contacts [mW] | the swing alone [mW] | "
             "slide's drag [N s/m] | pulls' contact drag [N s/m] | orbit fit's [N s/m] |",
             "|---|---|---|---|---|---|---|---|"]
    if bend is None or len(pulls) < 2:
        return lines + ["the swing alone or the pulls are missing"]
    th_p, d_p = np.array(pulls).T
    for ph in SLIDE_PHASES:
        r = shakes.get(slide_key(ph))
        if r is None:
            lines.append(f"| {ph:g} | not run | | | | | | |")
            continue
        th, v = np.abs(np.asarray(r["theta_tip"])), np.asarray(r["ell_rate"])
        v2 = float(np.sum(v ** 2))
        d_slide = (r["contact_power"] - bend["contact_power"]) / float(np.mean(v ** 2))
        d_pull = float(np.sum(np.interp(th, th_p, d_p) * v ** 2)) / v2
        d_fit = float(np.sum(fitted.drag_at(th, np.asarray(r["ell_samples"])) * v ** 2)) / v2
        lines.append(f"| {ph:g} | {r['theta_amplitude']:.3f} | {r['ell_rate_rms']:.3f} | {r['contact_power'] * 1e3:.3f} | "
                     f"{bend['contact_power'] * 1e3:.3f} | {d_slide:.4f} | {d_pull:.4f} | {d_fit:.4f} |")
    o = od.orbit(od_values["orbit-3Hz-h1"])
    th, v = np.abs(o.theta_tip), o.ell_rate
    t3 = terms[3.0]
    lines.append(f"the 3.0 Hz orbit: (contacts - C <theta_L'^2>) / <ell'^2> = "
                 f"{(t3['orbit_contacts'] - t3['bending']) / float(np.mean(v ** 2)):.4f} N s/m; pulls' contact drag "
                 f"weighed on it {float(np.sum(np.interp(th, th_p, d_p) * v ** 2) / np.sum(v ** 2)):.4f}, the orbit "
                 f"fit's {t3['sliding'] / float(np.mean(v ** 2)):.4f}")
    return lines


def main(argv=None) -> list:
    a = bench_args.parse(argv, __doc__)
    cfg = CrosscheckConfig()
    wall = time.perf_counter()
    shakes, od_values, fit_value = chain_runs(cfg, a)
    return report(cfg, shakes, od_values, fit_value, a.jobs) + ["", f"(wall {time.perf_counter() - wall:.0f} s)"]


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_bending_rate.txt").write_text("\n".join(out) + "\n")
