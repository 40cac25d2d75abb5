"""The exit's drag under the orbit's own axial motion, against the steady pulls, and the edges with it.

The drag the reduced model takes from the chain comes from steady pulls (``bench_drag_table.txt``: one speed,
one direction at a time, 0.18 N s/m at theta_L = 0.13 rad falling to 0.05 at 0.43 rad), while the drag fitted
on the chain's orbit (``bench_whole_exit.txt``, 0.079 - 0.28 theta_L^2) is about half of it. The orbit slides
to and fro at twice the drive frequency, and the reduced model with the pulled table loses the rod going up
0.2 Hz below the chain. This benchmark measures the drag under that motion directly:

1. the chain at the cross-check's default numerics, its axial position prescribed as
   ell(t) = 0.44 m + A sin(2 pi 5 Hz t) under the dead tip loads of the pulls (:func:`mjsim.pull.exit_shake`,
   20 cycles after a 2-cycle ramp): A = 5.7 mm is the 2.5 Hz orbit's axial swing in the reduced model (ell
   0.4316-0.4430 m), 0.126 m/s rms as the orbit; A = 3 and 12 mm at two loads give the amplitude's effect;
2. beside each, the steady pulls of ``bench_drag_table`` at 0.44 m weighted over the sinusoid's own speeds by
   the power they dissipate (d_eq = <d(|v|) v^2> / <v^2>, d interpolated in log v, held at the ends);
3. the reduced model with the flare, the fitted ripple and residual and the shaken drag as a one-row table
   (8 members, as ``bench_drag_table`` section 3), against the pulled row at 0.44 m alone;
4. the cross-check's exit-force fit on the reduced model's own run with the flare and each measured drag: the
   law it finds on that orbit, against the one it finds on the chain's (the fit recovers a known kernel drag to
   2e-4, ``tests/test_exit_force.py``). A steady or shaken pull is under a dead load: the orbit swings the tip
   through theta_L = 0 each period.

Run: ``python benchmarks/bench_drag_shake.py [--jobs 2]`` (9 shakes, about 8 minutes on 2 cores, then about
6 minutes of reduced model); output ``benchmarks/bench_drag_shake.txt``, store
``benchmarks/results/bench_drag_shake`` (resumable; run ``bench_drag_table.py`` and ``bench_whole_exit.py``
first).
"""
import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from mjsim.crosscheck import CrosscheckConfig, PULL_REFERENCE_ELL
from reduced.engine import OrbitStart
from reduced.execution import Task, read_store, run_or_read

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_drag_shake"
FREQ = 5.0                               # [Hz] twice the 2.5 Hz drive
AMPLITUDE = 0.0057                       # [m] the 2.5 Hz orbit's axial half-swing
LOADS = (2.0, 4.0, 7.0, 10.0, 13.0)      # [N] as bench_drag_table at 0.44 m
OTHER_AMPLITUDES = ((0.003, (2.0, 7.0)), (0.012, (2.0, 7.0)))   # [m], at these loads
CYCLES = 20


def shake_task(params, settings, ell, tip_force, freq, amplitude, cycles, settle_time) -> dict:
    from mjsim.pull import exit_shake
    return exit_shake(params, settings, ell, tip_force, freq, amplitude, cycles=cycles,
                      settle_time=settle_time).to_dict()


def shake_tasks(cfg: CrosscheckConfig) -> list:
    runs = [(AMPLITUDE, P) for P in LOADS] + [(a, P) for a, loads in OTHER_AMPLITUDES for P in loads]
    return [Task(f"shake-{a * 1e3:g}mm-{P:g}", "bench_drag_shake:shake_task",
                 dict(params=cfg.light_params(), settings=cfg.model_settings(), ell=PULL_REFERENCE_ELL, tip_force=P,
                      freq=FREQ, amplitude=a, cycles=CYCLES, settle_time=cfg.pull_settle_seconds)) for a, P in runs]


def sinusoid_speeds(amplitude: float, freq: float, n: int = 2000) -> np.ndarray:
    """|d ell/dt| [m/s] of ell = A sin(2 pi f t), sampled uniformly over one cycle."""
    t = np.arange(n) / (n * freq)
    return np.abs(amplitude * 2 * math.pi * freq * np.cos(2 * math.pi * freq * t))


def main(argv=None) -> list:
    from mjsim.pull import DragTable
    from reduced.detent import ExitForceFit
    from bench_drag_speed import equivalent_drag
    from bench_drag_table import STORE as TABLE_STORE, edge_lines, pull_tasks, pulled

    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    a = ap.parse_args(argv)
    cfg = CrosscheckConfig()
    outs = run_or_read(shake_tasks(cfg), STORE, report_only=a.report_only, jobs=a.jobs, progress=True,
                       desc="shakes").outcomes
    pulls = read_store(TABLE_STORE, [t.key for t in pull_tasks(cfg)])
    table, _ = pulled(cfg, pulls)
    row44 = table.get(PULL_REFERENCE_ELL, {})
    lines = [f"light rod, the default cross-check's numerics ({cfg.numerics()}); ell = {PULL_REFERENCE_ELL:g} m + "
             f"A sin(2 pi {FREQ:g} Hz t), {CYCLES} cycles after a 2-cycle ramp", "",
             "1.-2. the drag under the orbit's axial motion against the steady pulls weighted over the same speeds",
             "| A [mm] | P [N] | theta_L [rad] | rms ell' [m/s] | shaken drag [N s/m] | pulled, power-weighted [N s/m] "
             "| shaken / pulled | in-phase stiffness [N/m] |", "|---|---|---|---|---|---|---|---|"]
    shaken = []
    for key, o in sorted(outs.items(), key=lambda kv: (kv[1].value or {}).get("amplitude", 0.0)):
        if o.status != "done":
            lines.append(f"| {key}: {o.status} ({o.error}) |")
            continue
        s = o.value
        load = s["tip_force"]
        pulled_eq = (equivalent_drag(sinusoid_speeds(s["amplitude"], s["freq"]), row44[load][1])
                     if load in row44 else math.nan)
        lines.append(f"| {s['amplitude'] * 1e3:g} | {load:g} | {s['theta_tip']:.3f} | {s['speed_rms']:.3f} | "
                     f"{s['drag']:.4f} ± {s['drag_error']:.4f} | {pulled_eq:.4f} | {s['drag'] / pulled_eq:.2f} | "
                     f"{s['stiffness']:.2f} |")
        if abs(s["amplitude"] - AMPLITUDE) < 1e-12:
            shaken.append((s["theta_tip"], s["drag"]))
    fit_store = HERE / "results" / "bench_whole_exit"
    fit_key = f"light-exit-mujoco-{cfg.exit_fit_freq:.2f}"
    fit_out = read_store(fit_store, [fit_key]).get(fit_key)
    if fit_out is None or len(shaken) < 2 or not row44:
        return lines + ["", "no exit fit, shakes or pulls stored: no edges"]
    fit = ExitForceFit.from_dict(fit_out.value["fit"])
    laws = ((f"shaken drag at {PULL_REFERENCE_ELL:g} m (A = {AMPLITUDE * 1e3:g} mm)",
             DragTable.from_points({PULL_REFERENCE_ELL: shaken})),
            (f"pulled drag at {PULL_REFERENCE_ELL:g} m, {cfg.pull_speed:g} m/s",
             DragTable.from_points({PULL_REFERENCE_ELL: [(th, d[cfg.pull_speed]) for th, d in row44.values()]})))
    lines += ["", f"3. the reduced model with the flare, the drag as a one-row table, the fitted ripple and the residual "
              f"< 25 Hz (the cross-check's fit at {cfg.exit_fit_freq:g} Hz), {cfg.detent_phases} members",
              "| drag | up f_cr [Hz]: median (members) | down f_cr [Hz]: median (members) |", "|---|---|---|"]
    lines += edge_lines(cfg, fit, laws, a.jobs)
    # 4. the orbit fit of the reduced model's own run with each measured drag, against the chain's
    from bench_drag_table import ELLS
    every = DragTable.from_points({ell: [(th, d[cfg.pull_speed]) for th, d in table[ell].values()]
                                   for ell in ELLS if ell in table})
    lines += ["", f"4. the exit-force fit (reduced.detent.fit_exit_force, {cfg.exit_fit_seconds:g} s at "
              f"{cfg.exit_fit_freq:g} Hz, as the cross-check fits the chain) on the reduced model's own run with the "
              "flare and each drag: the law -(d_0 + d_2 theta_L^2) ell' it finds on the orbit"]
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        fits = list(pool.map(self_fit, *zip(*((cfg, t.detent()) for _, t in laws + (("", every),)))))
    q = fits[0][1]
    lines += [f"| run | fitted d_0 [N s/m] | fitted d_2 [N s/(m rad^2)] | at theta_L^2 = {q:.3f} rad^2 (the first "
              "run's mean) [N s/m] |", "|---|---|---|---|"]
    for name, (f, _) in zip([n for n, _ in laws] + [f"pulled table over ell = {', '.join(f'{e:g}' for e in ELLS)} m"],
                            fits):
        lines.append(f"| reduced + flare + {name} | {f['drag']:.4f} | {f['drag_theta2']:+.3f} | "
                     f"{f['drag'] + f['drag_theta2'] * q:.4f} |")
    cf = fit.to_dict()
    lines.append(f"| **chain** (the cross-check's fit, bench_whole_exit) | {cf['drag']:.4f} | {cf['drag_theta2']:+.3f} | "
                 f"{cf['drag'] + cf['drag_theta2'] * q:.4f} |")
    lines += ["", "5. where the orbit meets the pulled drag: the reduced model's 2.5 Hz orbit with the flare and the pulled "
              f"table, the power D ell'^2 it dissipates by |theta_L|; and pulls at the smallest loads "
              f"({', '.join(f'{P:g}' for P in SMALL_LOADS)} N at {PULL_REFERENCE_ELL:g} m, {cfg.pull_speed:g} m/s)"]
    small = run_or_read(small_pull_tasks(cfg), STORE, report_only=a.report_only, jobs=a.jobs, progress=True,
                        desc="small-load pulls").outcomes
    for o in sorted((o for o in small.values() if o.status == "done"), key=lambda o: o.value["tip_force"]):
        v = o.value
        lines.append(f"pull at P = {v['tip_force']:g} N: theta_L = {v['theta_tip']:.3f} rad, drag {v['drag']:.4f} ± "
                     f"{v['drag_error']:.4f} N s/m")
    lines += ["| \\|theta_L\\| [rad] | share of the orbit's time | share of its sliding power ell'^2 | share of the drag's "
              "dissipation D ell'^2 |", "|---|---|---|---|"]
    lines += [f"| {lo:.1f}-{hi:.1f} | {t:.2f} | {pw:.2f} | {dp:.2f} |" for lo, hi, t, pw, dp in dissipation_by_theta(cfg, every)]
    return lines


#: Tip loads [N] below the table's, at PULL_REFERENCE_ELL: the drag toward a straight rod.
SMALL_LOADS = (0.5, 1.0)
THETA_BINS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8)


def small_pull_tasks(cfg: CrosscheckConfig) -> list:
    return [Task(f"pull-small-{P:g}", "mjsim.crosscheck:pull_task",
                 dict(params=cfg.light_params(), settings=cfg.model_settings(), ell=PULL_REFERENCE_ELL, tip_force=P,
                      speed=cfg.pull_speed, cells=cfg.pull_cells, settle_time=cfg.pull_settle_seconds))
            for P in SMALL_LOADS]


def dissipation_by_theta(cfg: CrosscheckConfig, table) -> list:
    """(|theta| bin low, high [rad], share of time, of <ell'^2>, of <D ell'^2>) on the reduced model's 2.5 Hz orbit
    with the flare and the drag ``table`` (20 periods, 400 samples each)."""
    from reduced.engine import ReducedEngine
    det = table.detent()
    p = cfg.light_params().replace(freq=cfg.protocol_freq)
    eng = ReducedEngine(steps_per_period=400, samples_per_period=400, flare=cfg.flare(), detent=det)
    res = eng.run(p, 20 / p.freq, OrbitStart())
    th, ell = np.abs(np.asarray(res.theta_tip)), np.asarray(res.ell)
    v2 = np.gradient(ell, np.asarray(res.t)) ** 2
    dp = det.drag_at(th, ell) * v2
    out = []
    for lo, hi in zip(THETA_BINS, THETA_BINS[1:]):
        m = (th >= lo) & (th < hi)
        out.append((lo, hi, float(m.mean()), float(v2[m].sum() / v2.sum()), float(dp[m].sum() / dp.sum())))
    return out


def self_fit(cfg: CrosscheckConfig, detent) -> tuple:
    """(the exit-force fit's dict on the reduced model's run with the flare and ``detent`` at the cross-check's
    fit frequency, the run's mean theta_L^2 [rad^2])."""
    from reduced.engine import ReducedEngine
    from reduced.tasks import exit_force
    eng = ReducedEngine(steps_per_period=400, samples_per_period=400, flare=cfg.flare(), detent=detent)
    p = cfg.light_params().replace(freq=cfg.exit_fit_freq)
    v = exit_force(eng, p, cfg.exit_fit_seconds, cfg.exit_ds(), flare=cfg.flare())
    run = eng.run(p, cfg.exit_fit_seconds, OrbitStart())
    return v["fit"], float(np.mean(np.asarray(run.theta_tip) ** 2))


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_drag_shake.txt").write_text("\n".join(out) + "\n")
