"""The exit drag tabulated in (ell, theta_L) from pulls, and the light rod's edges with it.

``bench_drag_speed.txt`` found the pulled drag at ell = 0.44 m falling from 0.178 N s/m at theta_L = 0.13 rad to
0.050 at 0.43 rad and rising again to 0.086 at 0.69 rad, where the quadratic d_0 + d_2 theta_L^2 fitted over the
cross-check's loads crosses zero near 0.5 rad and is held there; and ``bench_whole_exit.txt`` found the drag at
ell = 0.65 m 10-50 % above the one at 0.44 m. The orbit spans ell = 0.39 m (3.0 Hz, the upper edge) to 0.65 m
(1.2 Hz, the lower edge) and theta_L up to 0.68 rad. This benchmark measures the drag over that whole range
and gives it to the reduced model as a table (:class:`mjsim.pull.DragTable`, :attr:`reduced.detent.Detent.drag_table`:
linear in theta_L within a row, linear in ell between rows, held at the table's ends) instead of a law:

1. the chain's drag at the cross-check's default numerics (``CrosscheckConfig()``): the bent rod pulled
   through the guide (:func:`mjsim.pull.exit_pull_through`, 8 cells) at ell = ``ELLS`` under the loads ``LOADS``
   (given at ell = 0.44 m and scaled as (0.44 / ell)^2, so that each row spans the same theta_L), at the speeds
   ``SPEEDS`` (those a row reaches), each with its standard error from the window's cells;
2. the table at the cross-check's pull speed (0.05 m/s), and the table weighted by the power the orbit
   dissipates over its own sliding speeds: each row by the reduced model's periodic orbit (with the flare)
   whose mean length is nearest the row's ell (``ROW_ORBITS``), d_eq = <d(|ell'|) ell'^2> / <ell'^2>, d
   interpolated in log v between the pulled speeds;
3. the reduced model with the flare, the table, the fitted ripple and the residual below 25 Hz of the
   cross-check's own exit fit (:func:`mjsim.crosscheck.whole_exit_row`, 8 members; the fit from
   ``benchmarks/results/bench_whole_exit``): protocol (ii) up and down from the 2.5 Hz orbit, against the
   chain's edges in ``docs/crosscheck_default``, with the quadratic law fitted over the cross-check's former
   three loads (theta_L <= 0.44 rad) and over all five beside it, the row at 0.44 m alone, and the table moved by one standard error of every point up and
   down (what the pulls' own scatter does to the edges).

Nothing is fitted to an edge: the table is the measurement.

Run: ``python benchmarks/bench_drag_table.py [--jobs 2] [--pulls-only]`` (75 pulls, about 13 minutes on 2
cores where none is stored; pulls stored by ``bench_drag_speed.py`` and ``bench_whole_exit.py`` with the same
parameters and their cells' scatter are reused), then about 3 minutes of reduced model per table; output
``benchmarks/bench_drag_table.txt``, store ``benchmarks/results/bench_drag_table`` (resumable).
"""
import argparse
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from mjsim.crosscheck import CrosscheckConfig, PULL_REFERENCE_ELL
from mjsim.pull import PRE_ROLL_TIME, RAMP_TIME, exit_ds_at
from reduced.execution import Task, run_or_read

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_drag_table"
#: Stores of earlier benchmarks whose pulls with the same parameters are reused.
SEED_STORES = ("bench_drag_speed", "bench_whole_exit", "bench_whole_exit_v0.2")
ELLS = (0.39, 0.44, 0.55, 0.65)          # [m] rows of the table
LOADS = (2.0, 4.0, 7.0, 10.0, 13.0)     # [N] tip loads at ell = PULL_REFERENCE_ELL
FORMER_LOADS = (2.0, 4.0, 7.0)          # [N] the cross-check's loads before the table (theta_L <= 0.44 rad)
SPEEDS = (0.05, 0.1, 0.2, 0.4)          # [m/s] (those a row reaches: reachable)
#: The orbit whose sliding speeds weight each row: its frequency [Hz], the one whose reduced mean length
#: (with the flare) is nearest the row's ell (3.0 Hz: 0.391 m, 2.5 Hz: 0.437 m, 1.7 Hz: ~0.55 m, 1.3 Hz: ~0.65 m).
SAMPLES, SETTLE, PERIODS = 400, 100, 20     # samples per period; periods settled, then sampled
ROW_ORBITS = {0.39: 3.0, 0.44: 2.5, 0.55: 1.7, 0.65: 1.3}


def reachable(cfg: CrosscheckConfig, ell: float, speed: float) -> bool:
    """Whether a pull at ``ell`` and ``speed`` starts with 0.05 m of rod left in the sleeve
    (:func:`mjsim.pull.exit_pull_through`'s run-up is PRE_ROLL_TIME v + RAMP_TIME v / 2 beyond the window):
    at 0.65 m the 0.4 m/s pull would start at 0.81 m of a 0.8 m rod."""
    window = cfg.pull_cells * exit_ds_at(cfg.light_params(), cfg.model_settings(), ell)
    run_up = PRE_ROLL_TIME * speed + 0.5 * RAMP_TIME * speed
    return ell + 0.5 * window + run_up <= cfg.light_params().rod_length - 0.05


def pull_tasks(cfg: CrosscheckConfig) -> list:
    return [Task(f"pull-{ell:g}-{v:g}-{load:g}", "mjsim.crosscheck:pull_task",
                 dict(params=cfg.light_params(), settings=cfg.model_settings(), ell=ell,
                      tip_force=cfg.pull_load(ell, load), speed=v, cells=cfg.pull_cells,
                      settle_time=cfg.pull_settle_seconds))
            for ell in ELLS for v in SPEEDS for load in LOADS if reachable(cfg, ell, v)]


def seed_store(tasks: list) -> int:
    """Copy into STORE the finished pulls of SEED_STORES whose fingerprint is a task's; the number copied."""
    (STORE / "tasks").mkdir(parents=True, exist_ok=True)
    found = {}
    for name in SEED_STORES:
        for f in sorted((HERE / "results" / name / "tasks").glob("*pull*.json")):
            try:
                rec = json.loads(f.read_text())
            except (OSError, ValueError):
                continue
            # records from before the pulls carried their cells' scatter are measured again
            if rec.get("status") == "done" and rec.get("fingerprint") and "drag_error" in (rec.get("value") or {}):
                found.setdefault(rec["fingerprint"], f)
    n = 0
    for t in tasks:
        dst = STORE / "tasks" / f"{t.key}.json"
        if not dst.exists() and t.fingerprint in found:
            rec = json.loads(found[t.fingerprint].read_text())
            rec["key"] = t.key
            dst.write_text(json.dumps(rec))
            n += 1
    return n


def pulled(cfg: CrosscheckConfig, outs: dict) -> tuple:
    """({ell: {load: (theta_L mean over the speeds [rad], {speed: drag [N s/m]})}}, {(ell, load, speed): the
    drag's standard error [N s/m]}) of the finished pulls."""
    out, err = {}, {}
    for ell in ELLS:
        for load in LOADS:
            got = {v: outs[k].value for v in SPEEDS
                   if (k := f"pull-{ell:g}-{v:g}-{load:g}") in outs and outs[k].status == "done"}
            if got:
                out.setdefault(ell, {})[load] = (float(np.mean([g["theta_tip"] for g in got.values()])),
                                                 {v: g["drag"] for v, g in got.items()})
                err.update({(ell, load, v): g.get("drag_error", math.nan) for v, g in got.items()})
    return out, err


def row_orbit(cfg: CrosscheckConfig, freq: float):
    """The reduced model's orbit with the flare at ``freq``, PERIODS periods sampled SAMPLES times each, after
    SETTLE periods from the cross-check's common start there (the settled orbit, or below 1.5 Hz, where the
    counter-phase start is injected, the continuation from the protocol's 2.5 Hz)."""
    from mjsim.crosscheck import common_start
    from reduced.engine import ReducedEngine
    p = cfg.light_params().replace(freq=freq)
    st, how = common_start(cfg.light_params(), freq, cfg.protocol_freq)
    if st is None:
        raise RuntimeError(how)
    eng = ReducedEngine(flare=cfg.flare(), steps_per_period=SAMPLES, samples_per_period=SAMPLES)
    settled = eng.run(p, SETTLE / freq, st)
    return eng.run(p, PERIODS / freq, settled.final_state)


def report(cfg: CrosscheckConfig, outs: dict, jobs: int = 2) -> list:
    from mjsim.pull import DragLaw, DragTable
    from reduced.detent import ExitForceFit
    from reduced.execution import read_store
    from bench_drag_speed import equivalent_drag

    table, err = pulled(cfg, outs)
    lines = [f"light rod, the default cross-check's numerics ({cfg.numerics()}); pulls through {cfg.pull_cells} "
             f"cells; loads {', '.join(f'{P:g}' for P in LOADS)} N at ell = {PULL_REFERENCE_ELL:g} m, scaled as "
             f"(0.44 / ell)^2; protocol (ii) from {cfg.protocol_freq:g} Hz ({cfg.hold_seconds:g} s hold, "
             f"{cfg.freq_step:g} Hz per {cfg.step_seconds:g} s)", "",
             "1. pulled drag [N s/m] by length, tip load and speed, ± its standard error from the window's cells "
             "(mjsim.pull.PullThrough.drag_error)",
             "| ell [m] | P [N] | theta_L [rad] | " + " | ".join(f"{v:g} m/s" for v in SPEEDS) + " |",
             "|---|---|---|" + "---|" * len(SPEEDS)]
    for ell, row in table.items():
        for load, (th, d) in row.items():
            lines.append(f"| {ell:g} | {cfg.pull_load(ell, load):.3f} | {th:.3f} | "
                         + " | ".join(f"{d[v]:.4f} ± {err[ell, load, v]:.4f}" if v in d else "-" for v in SPEEDS) + " |")
    for v in SPEEDS:
        rel = [err[k] / abs(table[k[0]][k[1]][1][v]) for k in err if k[2] == v]
        lines.append(f"at {v:g} m/s the standard error is {np.median(rel):.0%} of the drag (median over the "
                     f"{len(rel)} pulls; largest {max(rel):.0%})")
    # the tables: at the cross-check's pull speed, and weighted over each row's orbit speeds
    slow = DragTable.from_points({ell: [(th, d[cfg.pull_speed]) for th, d in row.values() if cfg.pull_speed in d]
                                  for ell, row in table.items()})
    lines += ["", "2. the orbits whose sliding speeds weight each row (reduced model with the flare, periodic orbit)",
              "| row ell [m] | orbit f [Hz] | orbit ell_mean [m] | rms ell' [m/s] | max ell' [m/s] |",
              "|---|---|---|---|---|"]
    weighted = {}
    for ell, row in table.items():
        f = ROW_ORBITS[ell]
        res = row_orbit(cfg, f)
        v = np.abs(np.gradient(np.asarray(res.ell), np.asarray(res.t)))
        lines.append(f"| {ell:g} | {f:g} | {float(np.mean(res.ell)):.4f} | {math.sqrt(np.mean(v ** 2)):.3f} | "
                     f"{v.max():.3f} |")
        # every reachable speed pulled: the orbit's speeds beyond the fastest are held at its drag
        n_speeds = sum(reachable(cfg, ell, s) for s in SPEEDS)
        weighted[ell] = [(th, equivalent_drag(v, d)) for th, d in row.values() if len(d) == n_speeds]
    weighted = DragTable.from_points(weighted)
    for name, t in ((f"at {cfg.pull_speed:g} m/s", slow), ("power-weighted over each row's orbit", weighted)):
        lines += ["", f"drag table {name} [N s/m]: " + "; ".join(
            f"ell = {ell:g} m: " + ", ".join(f"({th:.3f}, {d:.4f})" for th, d in pts) for ell, pts in t.rows)]
    fit_store = HERE / "results" / "bench_whole_exit"
    fit_key = f"light-exit-mujoco-{cfg.exit_fit_freq:.2f}"
    fit_out = read_store(fit_store, [fit_key]).get(fit_key)
    if fit_out is None or fit_out.status != "done":
        return lines + ["", f"no exit fit in {fit_store} (run bench_whole_exit.py first): no edges"]
    fit = ExitForceFit.from_dict(fit_out.value["fit"])
    ref = DragTable(tuple(r for r in slow.rows if r[0] == PULL_REFERENCE_ELL))
    # the table moved by one standard error of each point, up and down (held at 0)
    shifted = {sign: DragTable.from_points({ell: [(th, d[cfg.pull_speed] + sign * err[ell, load, cfg.pull_speed])
                                                  for load, (th, d) in row.items() if cfg.pull_speed in d]
                                            for ell, row in table.items()}) for sign in (+1, -1)}
    quadratics = {loads: DragLaw.fit([(th, d[cfg.pull_speed]) for load, (th, d) in table[PULL_REFERENCE_ELL].items()
                                      if load in loads]) for loads in (FORMER_LOADS, LOADS)}
    lines += ["", f"3. the reduced model with the flare, the drag, the fitted ripple and the residual < 25 Hz (the "
              f"cross-check's fit at {cfg.exit_fit_freq:g} Hz), {cfg.detent_phases} members",
              "| drag | up f_cr [Hz]: median (members) | down f_cr [Hz]: median (members) |", "|---|---|---|"]
    laws = tuple((f"law d_0 + d_2 theta^2 over the loads {', '.join(f'{P:g}' for P in loads)} N at "
                  f"{PULL_REFERENCE_ELL:g} m, {cfg.pull_speed:g} m/s ({q.drag:.4f} {q.drag_theta2:+.4f} theta^2)", q)
                 for loads, q in quadratics.items()) + (
                      (f"table row at {PULL_REFERENCE_ELL:g} m alone, {cfg.pull_speed:g} m/s", ref),
                      (f"table over ell = {', '.join(f'{e:g}' for e, _ in slow.rows)} m, {cfg.pull_speed:g} m/s", slow),
                      ("the same, every point + its standard error", shifted[+1]),
                      ("the same, every point - its standard error", shifted[-1]),
                      ("table, power-weighted over each row's orbit", weighted))
    return lines + edge_lines(cfg, fit, laws, jobs)


def edge_lines(cfg: CrosscheckConfig, fit, laws, jobs: int) -> list:
    """A table row per (name, drag) of ``laws``: the whole exit with that drag
    (:func:`mjsim.crosscheck.whole_exit_row`, up and down), then the chain's row. The rows are independent
    reduced-model ensembles: one process each, ``jobs`` at a time."""
    from mjsim.crosscheck import whole_exit_row
    from bench_drag_speed import edge_cells
    from bench_whole_exit import chain_row
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        rows = list(pool.map(whole_exit_row, *zip(*((cfg, fit, law, name) for name, law in laws))))
    return [f"| {name} | {' | '.join(edge_cells(r))} |" for (name, _), r in zip(laws, rows)] + [chain_row()]


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--pulls-only", action="store_true")
    a = ap.parse_args(argv)
    cfg = CrosscheckConfig()
    tasks = pull_tasks(cfg)
    print(f"{seed_store(tasks)} pulls reused from {', '.join(SEED_STORES)}", flush=True)
    outs = run_or_read(tasks, STORE, report_only=a.report_only, jobs=a.jobs, progress=True, desc="pulls").outcomes
    if a.pulls_only:
        return [f"{sum(o.status == 'done' for o in outs.values())} of {len(tasks)} pulls stored in {STORE}"]
    return report(cfg, outs, a.jobs)


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    if len(out) > 1:
        (HERE / "bench_drag_table.txt").write_text("\n".join(out) + "\n")
