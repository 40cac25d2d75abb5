"""The sliding drag the orbit feels: the pulled drag over the orbit's own sliding speeds, and the edges with it.

``bench_whole_exit.txt`` finds that the reduced model with the whole exit measured on the chain loses the
light rod going up at 2.90 Hz with the drag pulled at the cross-check's 0.05 m/s and at 3.00 Hz with the
drag pulled at 0.2 m/s, where the chain (``docs/crosscheck_default``) loses it at 3.00-3.10 Hz (median 3.075):
the drag is not linear in the speed, and which speed one pulls at decides the prediction. This benchmark
takes the choice out:

1. the chain's drag d(theta_L, v) at the cross-check's default numerics (``CrosscheckConfig()``): the bent
   rod pulled through the guide (:func:`mjsim.pull.exit_pull_through`, 8 cells around ell = 0.44 m) at
   v = 0.05 / 0.1 / 0.2 / 0.4 m/s under the cross-check's three tip loads;
2. the sliding speeds of the orbit: the reduced model with the flare on its periodic orbit at 2.5 / 2.75 /
   3.0 Hz, ell' sampled 400 times per period over 20 periods (its 2f axial swing; the rate of the flared ell,
   where the kernel's drag takes the sharp exit's: the two lengths differ by the flare's wrap, a few mm in
   0.44 m, nearly constant along the orbit); the chain's own at 2.5 Hz,
   ``benchmarks/results/bench_exit_residual/tc2e-4.npz`` where present, beside it;
3. the drag equivalent over that orbit, the one that dissipates the same power: d_eq(theta_L) =
   <d(theta_L, |ell'|) ell'^2> / <ell'^2>, with d interpolated linearly in log v between the pulled speeds
   (held at the end values outside them), fitted as d_0 + d_2 theta_L^2 over the three loads;
4. the reduced model with the flare, that law, the fitted ripple and the residual below 25 Hz of the
   cross-check's own exit fit (:func:`mjsim.crosscheck.whole_exit_row`, 8 members; the fit from
   ``benchmarks/results/bench_whole_exit``): protocol (ii) up and down from the 2.5 Hz orbit, against the
   chain's edges in ``docs/crosscheck_default``.

5. the tip rotations beyond the pulls: the orbit's |theta_L| reaches 0.59 / 0.68 rad at 2.0 / 1.6 Hz (toward the
   lower edge), beyond the cross-check's loads (theta_L <= 0.44 rad), where the fitted quadratic is extrapolated
   (and held at zero past its root near 0.5 rad). Two more loads (``HIGH_LOADS``) at 0.05 m/s measure it there;
   the law refitted over all five loads goes into the whole exit the same way.

Only the drag's speed weighting is new; nothing is fitted to an edge. The orbit whose speeds weight the law is
a choice between the frequencies where the torus grows (2.5-3.0 Hz); the rows give each.

Run: ``python benchmarks/bench_drag_speed.py [--jobs 2]`` (12 pulls, about 4 minutes on 2 cores, then about
3 minutes of reduced model per law); output ``benchmarks/bench_drag_speed.txt``, store
``benchmarks/results/bench_drag_speed`` (resumable; run ``bench_whole_exit.py`` first for the exit fit).
"""
import argparse
import math
from pathlib import Path

import numpy as np

from mjsim.crosscheck import CrosscheckConfig, PULL_REFERENCE_ELL, whole_exit_row
from mjsim.pull import DragLaw
from reduced.detent import ExitForceFit
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, read_store, run_or_read

from bench_whole_exit import chain_row

HERE = Path(__file__).resolve().parent
SPEEDS = (0.05, 0.1, 0.2, 0.4)          # [m/s]
HIGH_LOADS = (10.0, 13.0)               # [N] tip loads beyond the cross-check's, at SPEEDS[0]
WEIGHT_FREQS = (2.5, 2.75, 3.0)         # [Hz] the orbits whose sliding speeds weight the drag
SAMPLES = 400                           # per period
PERIODS = 20
CHAIN_SERIES = HERE / "results" / "bench_exit_residual" / "tc2e-4.npz"


def pull_tasks(cfg: CrosscheckConfig) -> list:
    return [Task(f"pull-{v:g}-{P:g}", "mjsim.crosscheck:pull_task",
                 dict(params=cfg.light_params(), settings=cfg.model_settings(), ell=PULL_REFERENCE_ELL, tip_force=P,
                      speed=v, cells=cfg.pull_cells, settle_time=cfg.pull_settle_seconds))
            for v in SPEEDS for P in cfg.pull_loads] + [
        Task(f"pull-{SPEEDS[0]:g}-{P:g}", "mjsim.crosscheck:pull_task",
             dict(params=cfg.light_params(), settings=cfg.model_settings(), ell=PULL_REFERENCE_ELL, tip_force=P,
                  speed=SPEEDS[0], cells=cfg.pull_cells, settle_time=cfg.pull_settle_seconds)) for P in HIGH_LOADS]


def orbit_speeds(cfg: CrosscheckConfig, freq: float) -> np.ndarray:
    """|ell'| [m/s] on the reduced model's periodic orbit (with the flare) at ``freq``."""
    eng = ReducedEngine(flare=cfg.flare(), steps_per_period=SAMPLES, samples_per_period=SAMPLES)
    res = eng.run(cfg.light_params().replace(freq=freq), PERIODS / freq, OrbitStart())
    return np.abs(np.gradient(np.asarray(res.ell), np.asarray(res.t)))


def equivalent_drag(speeds: np.ndarray, drag_at: dict) -> float:
    """<d(|v|) v^2> / <v^2> [N s/m], d interpolated in log v over ``drag_at`` ({v: d}), held at its ends."""
    vs = np.array(sorted(drag_at))
    d = np.interp(np.log(np.clip(speeds, vs[0], vs[-1])), np.log(vs), [drag_at[v] for v in vs])
    return float(np.sum(d * speeds ** 2) / np.sum(speeds ** 2))


def edge_cells(row: dict) -> list:
    """'median (members)' [Hz] of a whole-exit row, up and down."""
    return [f"{row[d]:.3f} ({', '.join(f'{x:.2f}' if x is not None else '-' for x in row[d + '_values'])})"
            if row[d] is not None else f"- ({row[d + '_outcome']})" for d in ("up", "down")]


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    a = ap.parse_args(argv)
    cfg = CrosscheckConfig()
    tasks = pull_tasks(cfg)
    outs = run_or_read(tasks, HERE / "results" / "bench_drag_speed", report_only=a.report_only, jobs=a.jobs,
                       progress=True, desc="pulls").outcomes
    fit_store = HERE / "results" / "bench_whole_exit"
    fit_key = f"light-exit-mujoco-{cfg.exit_fit_freq:.2f}"
    fit_out = read_store(fit_store, [fit_key]).get(fit_key)
    lines = [f"light rod, the default cross-check's numerics ({cfg.numerics()}); pulls through 8 cells at ell = "
             f"{PULL_REFERENCE_ELL:g} m; protocol (ii) from {cfg.protocol_freq:g} Hz ({cfg.hold_seconds:g} s hold, "
             f"{cfg.freq_step:g} Hz per {cfg.step_seconds:g} s)", "",
             "1. pulled drag [N s/m] by tip load (theta_L [rad]) and speed",
             "| P [N] | theta_L [rad] | " + " | ".join(f"{v:g} m/s" for v in SPEEDS) + " |",
             "|---|---|" + "---|" * len(SPEEDS)]
    table = {}                                   # P -> (theta_L, {v: drag})
    for P in cfg.pull_loads:
        got = {v: outs[f"pull-{v:g}-{P:g}"].value for v in SPEEDS
               if f"pull-{v:g}-{P:g}" in outs and outs[f"pull-{v:g}-{P:g}"].status == "done"}
        if not got:
            continue
        theta = float(np.mean([g["theta_tip"] for g in got.values()]))
        table[P] = (theta, {v: g["drag"] for v, g in got.items()})
        lines.append(f"| {P:g} | {theta:.3f} | " + " | ".join(
            f"{got[v]['drag']:.4f}" if v in got else "-" for v in SPEEDS) + " |")
    for v in SPEEDS:
        pts = [(th, d[v]) for th, d in table.values() if v in d]
        if len(pts) >= 2:
            law = DragLaw.fit(pts)
            lines.append(f"law at {v:g} m/s: {law.drag:.4f} {law.drag_theta2:+.4f} theta^2")
    lines += ["", "2.-3. the orbit's sliding speeds and the drag equivalent over them",
              "| orbit | rms ell' [m/s] | max ell' [m/s] | d_eq by load [N s/m] | law d_0 + d_2 theta^2 |",
              "|---|---|---|---|---|"]
    laws = {}
    weights = [(f"reduced + flare, {f:g} Hz", orbit_speeds(cfg, f)) for f in WEIGHT_FREQS]
    if CHAIN_SERIES.exists():
        weights.append(("chain at 2.5 Hz (bench_exit_residual, tc2e-4)", np.abs(np.load(CHAIN_SERIES)["ell_dot"])))
    for name, v in weights:
        pts = [(th, equivalent_drag(v, d)) for th, d in table.values()]
        law = DragLaw.fit(pts) if len(pts) >= 2 else None
        laws[name] = law
        lines.append(f"| {name} | {math.sqrt(np.mean(v ** 2)):.3f} | {v.max():.3f} | "
                     + ", ".join(f"{d:.4f}" for _, d in pts) + " | "
                     + (f"{law.drag:.4f} {law.drag_theta2:+.4f} theta^2" if law else "-") + " |")
    if fit_out is None or fit_out.status != "done":
        return lines + ["", f"no exit fit in {fit_store} (run bench_whole_exit.py first): no edges"]
    fit = ExitForceFit.from_dict(fit_out.value["fit"])
    lines += ["", f"4. the reduced model with the flare, the law, the fitted ripple and the residual < 25 Hz (the "
              f"cross-check's fit at {cfg.exit_fit_freq:g} Hz), {cfg.detent_phases} members",
              "| drag weighted over | up f_cr [Hz]: median (members) | down f_cr [Hz]: median (members) |",
              "|---|---|---|"]
    for name, law in laws.items():
        if law is None or not name.startswith("reduced"):
            continue                              # the chain's own speeds are a check on the weighting only
        r = whole_exit_row(cfg, fit, law, f"drag over {name}")
        cells = edge_cells(r)
        lines.append(f"| {name} | {cells[0]} | {cells[1]} |")
        print(lines[-1], flush=True)
    lines.append(chain_row())
    high = [(outs[k].value["theta_tip"], outs[k].value["drag"]) for k in
            (f"pull-{SPEEDS[0]:g}-{P:g}" for P in HIGH_LOADS) if k in outs and outs[k].status == "done"]
    if high:
        pts = sorted([(th, d[SPEEDS[0]]) for th, d in table.values() if SPEEDS[0] in d] + high)
        law = DragLaw.fit(pts)
        lines += ["", f"5. beyond the cross-check's loads: the drag at {SPEEDS[0]:g} m/s at theta_L = "
                  + ", ".join(f"{th:.3f} rad: {d:.4f}" for th, d in pts) + f" N s/m; refitted over all: {law.drag:.4f} "
                  f"{law.drag_theta2:+.4f} theta^2 (root {math.sqrt(law.drag / -law.drag_theta2):.3f} rad)"
                  if law.drag_theta2 < 0 else "", "| law | up f_cr [Hz]: median (members) | down f_cr [Hz]: median (members) |",
                  "|---|---|---|"]
        r = whole_exit_row(cfg, fit, law, "drag over five loads")
        cells = edge_cells(r)
        lines.append(f"| {SPEEDS[0]:g} m/s over five loads | {cells[0]} | {cells[1]} |")
        lines.append(chain_row())
    return lines


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_drag_speed.txt").write_text("\n".join(out) + "\n")
