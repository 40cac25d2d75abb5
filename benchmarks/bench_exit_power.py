"""Which exit drag the chain's orbit feels: the power its contacts dissipate against each measured drag's.

``bench_drag_shake.txt`` (section 4) finds two measurements of the exit's drag a factor of two apart: pulls and
axial shakes under a dead tip load give 0.076-0.084 N s/m at the orbit's mean theta_L^2 (as the cross-check's
exit fit reads them on a reduced orbit), the same fit on the chain's own orbit 0.037. This benchmark asks
the chain's energy balance instead, on the light rod's 2.5 Hz orbit at the cross-check's default numerics:

1. the dissipation audit (:func:`mjsim.energy.dissipation_audit`, 20 periods after 4 s from the reduced orbit):
   the power D / t the rod loses beyond the tip damper (the guide's contacts and the integrator), and the
   share the integrator's estimated zeta_num = pi f h takes of it; the audit again at h / 2 with the contact
   kept, and at h / 4, so that the contacts' power comes out by extrapolation to h = 0 as well (the third
   point tests that the integrator's part is linear in h);
2. the chain's own trajectory from the same start (400 samples per period over the same 20 periods): the
   power each drag would dissipate on it, <D(ell, theta_L) ell'^2>, for the pulled table at 0.05 m/s
   (``bench_drag_table``), the shaken row at 0.44 m (``bench_drag_shake``) and the cross-check's orbit fit
   (``bench_whole_exit``), each held at 0 where negative.

The audit counts every loss, so it bounds the sliding drag's from above: a drag that would dissipate more than
the audit finds is more than the orbit feels. Section 3 runs the whole exit (``bench_drag_table`` section 3)
with the orbit fit's drag, the one that fits within the contacts' power.

Run: ``python benchmarks/bench_exit_power.py [--freq F]`` (output ``bench_exit_power_<F>Hz.txt`` for another
frequency than 2.5 Hz; run ``bench_drag_table.py``, ``bench_drag_shake.py`` and
``bench_whole_exit.py`` first; about 12 minutes on one core); output ``benchmarks/bench_exit_power.txt``.
"""
import math
import time
from pathlib import Path

import numpy as np

from mjsim.crosscheck import CrosscheckConfig, PULL_REFERENCE_ELL
from mjsim.energy import dissipation_audit
from mjsim.engine import MujocoEngine
from mjsim.pull import DragTable
from reduced.detent import ExitForceFit
from reduced.engine import OrbitStart
from reduced.execution import read_store

from bench_drag_shake import STORE as SHAKE_STORE, shake_tasks, AMPLITUDE
from bench_drag_table import ELLS, STORE as TABLE_STORE, pull_tasks, pulled

HERE = Path(__file__).resolve().parent
FREQ = 2.5
PERIODS = 20
SETTLE = 4.0


def main(freq: float = FREQ) -> list:
    cfg = CrosscheckConfig()
    p = cfg.light_params().replace(freq=freq)
    st = cfg.model_settings()
    wall = time.perf_counter()
    audit = dissipation_audit(p, PERIODS, settle_seconds=SETTLE, settings=st)
    # the same at h / 2 (the contact's time constant kept): the integrator's share halves, so the contacts'
    # power is 2 P(h / 2) - P(h) to first order in h
    half = dissipation_audit(p, PERIODS, settle_seconds=SETTLE, settings=st.replace(timestep=0.5 * st.timestep))
    quarter = dissipation_audit(p, PERIODS, settle_seconds=SETTLE, settings=st.replace(timestep=0.25 * st.timestep))
    seconds = PERIODS / freq
    res = MujocoEngine(settings=st, samples_per_period=400).run(p, SETTLE + seconds, OrbitStart(), whole_periods=True)
    t, ell, th = np.asarray(res.t), np.asarray(res.ell), np.abs(np.asarray(res.theta_tip))
    keep = t >= t[-1] - seconds
    v = np.gradient(ell, t)[keep]
    ell, th = ell[keep], th[keep]

    table, _ = pulled(cfg, read_store(TABLE_STORE, [t.key for t in pull_tasks(cfg)]))
    pulled_table = DragTable.from_points({e: [(a, d[cfg.pull_speed]) for a, d in table[e].values()]
                                          for e in ELLS if e in table})
    shakes = read_store(SHAKE_STORE, [t.key for t in shake_tasks(cfg)])
    shaken = DragTable.from_points({PULL_REFERENCE_ELL: [(o.value["theta_tip"], o.value["drag"]) for o in shakes.values()
                                                         if abs(o.value["amplitude"] - AMPLITUDE) < 1e-12]})
    fit_key = f"light-exit-mujoco-{cfg.exit_fit_freq:.2f}"
    fit = ExitForceFit.from_dict(read_store(HERE / "results" / "bench_whole_exit", [fit_key])[fit_key].value["fit"])
    drags = {"pulled table (4 lengths, 0.05 m/s)": pulled_table.detent(),
             f"shaken row at {PULL_REFERENCE_ELL:g} m": shaken.detent(),
             f"the chain's orbit fit ({fit.drag:.4f} {fit.drag_theta2:+.3f} theta^2)": fit.detent(scale=0.0)}
    p_audit = audit.dissipated / seconds
    share_num = audit.zeta_numerical / audit.zeta_extra if audit.zeta_extra > 0 else math.nan
    p_half = half.dissipated / seconds
    p_contacts = 2.0 * p_half - p_audit
    # the three audits: a straight line in h, its intercept the contacts' power, its misfit the test of linearity
    hs = np.array([a.timestep for a in (audit, half, quarter)])
    ps = np.array([a.dissipated / seconds for a in (audit, half, quarter)])
    slope, p_line = np.polyfit(hs, ps, 1)
    misfit = float(np.max(np.abs(ps - (p_line + slope * hs))))
    lines = [f"light rod at {freq:g} Hz, u_amp = {p.u_amp * 1e3:g} mm, the default cross-check's numerics "
             f"({cfg.numerics()}); {PERIODS} periods after {SETTLE:g} s from the reduced orbit", "",
             f"1. the audit: D = {audit.dissipated * 1e3:.3f} mJ over {seconds:g} s = {p_audit * 1e3:.3f} mW beyond the tip "
             f"damper (whose work is {audit.work_damper * 1e3:.3f} mJ); zeta_extra = {audit.zeta_extra:.5f}, of which the "
             f"integrator's estimated pi f h = {audit.zeta_numerical:.5f} ({share_num:.0%}), the contacts "
             f"{audit.zeta_contacts:.5f}: {p_audit * (1 - share_num) * 1e3:.3f} mW",
             f"   at h / 2 = {half.timestep:g} s: D / t = {p_half * 1e3:.3f} mW (zeta_extra {half.zeta_extra:.5f}); "
             f"extrapolated to h = 0, the contacts' power 2 P(h/2) - P(h) = {p_contacts * 1e3:.3f} mW",
             f"   at h / 4 = {quarter.timestep:g} s: D / t = {ps[2] * 1e3:.3f} mW (linear from the other two: "
             f"{(p_contacts + (p_audit - p_contacts) / 4) * 1e3:.3f}); the line through all three: contacts "
             f"{p_line * 1e3:.3f} mW at h = 0, {slope * 1e-5 * 1e3:.3f} mW per 1e-5 s of h, largest misfit "
             f"{misfit * 1e3:.3f} mW",
             "", f"2. the chain's trajectory: ell_mean {ell.mean():.4f} m, rms ell' {math.sqrt(np.mean(v ** 2)):.3f} m/s, "
             f"mean theta_L^2 {np.mean(th ** 2):.3f} rad^2 (outcome {res.outcome})",
             "| drag | <D ell'^2> on the chain's orbit [mW] | / the audit's D / t | / the audit less pi f h | "
             "/ the contacts' power extrapolated in h |", "|---|---|---|---|---|"]
    for name, det in drags.items():
        pw = float(np.mean(det.drag_at(th, ell) * v ** 2))
        lines.append(f"| {name} | {pw * 1e3:.3f} | {pw / p_audit:.2f} | {pw / (p_audit * (1 - share_num)):.2f} | "
                     f"{pw / p_contacts:.2f} |")
    # 3. the whole exit with the drag the orbit's own fit measures, the one within the contacts' budget
    from mjsim.pull import DragLaw
    from bench_drag_table import edge_lines
    lines += ["", "3. the whole exit (the flare, the drag, the fitted ripple and the residual < 25 Hz, "
              f"{cfg.detent_phases} members) with the orbit fit's drag", "| drag | up f_cr [Hz]: median (members) | "
              "down f_cr [Hz]: median (members) |", "|---|---|---|"]
    lines += edge_lines(cfg, fit, ((f"orbit fit {fit.drag:.4f} {fit.drag_theta2:+.3f} theta^2", DragLaw(fit.drag, fit.drag_theta2)),),
                        jobs=1)
    lines += ["", f"(wall {time.perf_counter() - wall:.0f} s)"]
    return lines


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--freq", type=float, default=FREQ, help="drive frequency [Hz] (default 2.5)")
    f = ap.parse_args().freq
    out = main(f)
    print("\n".join(out))
    (HERE / ("bench_exit_power.txt" if f == FREQ else f"bench_exit_power_{f:g}Hz.txt")).write_text("\n".join(out) + "\n")
