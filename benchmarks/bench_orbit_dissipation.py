"""The guide contacts' own dissipation, on the chain's orbit and in a pull: where the exit's drag goes.

``bench_exit_power.txt`` weighed the exit drags by the chain's whole energy balance (the audit less its h-linear
part). This benchmark measures the contacts' part directly, by the work their forces do on the relative motion
of rod and guide (an ideal frictionless contact does none) less the energy stored in their penetration
(:meth:`mjsim.simulation.Simulation.guide_contact_power`), at the cross-check's default numerics:

1. pulls (:func:`mjsim.pull.exit_pull_through`, 0.44 m, 8 cells, 0.05 m/s) at 2, 4 and 7 N, and at 4 N with
   h / 2: the drag the axial force measures against the contacts' dissipation over v^2 (``contact_drag``);
2. the 2.5 Hz orbit (:func:`mjsim.energy.exit_dissipation`, 20 periods after 4 s from the reduced orbit) at
   h, h / 2 and h / 4, and the 3.0 Hz orbit at h, beside the audit (:func:`mjsim.energy.dissipation_audit`)
   at 2.5 Hz with h and h / 2: what the audit counts beyond the contacts against the integrator's pi f h;
3. the orbit's contact dissipation by |theta_L| against what the pulled table (``bench_drag_table``) and the
   orbit's force fit (``bench_whole_exit``) would dissipate on the same samples;
4. the orbit's dissipation split into a sliding part, D(|theta_L|) ell'^2 (D piecewise linear in |theta_L|),
   and a part in the exit's bending rate, C theta_L'^2, fitted by least squares on both orbits together
   (over samples averaged in windows of 1, 5 and 20 samples: the split's spread over the windows is its
   uncertainty, since on a periodic orbit ell' and theta_L' are tied to theta_L);
5. the whole exit (``bench_drag_table`` section 3) with the drag the orbits' contacts dissipate, bin by bin
   (section 3's quotient at 2.5 and 3.0 Hz, one table row at each orbit's mean ell);
6. the whole exit with each drag (the pulled table, the orbit's force fit, section 4's sliding part) and the rest
   of the chain's dissipation as tip damping: zeta + zeta_add, zeta_add = zeta (D - P_drag) / |P_damper|, D the
   audit's dissipation beyond the tip damper at the audit nearest the edge (3.0 Hz going up, 1.5 Hz going down)
   and P_drag what the drag dissipates on the chain's orbit there. D less P_drag is the integrator's damping
   (the audit less the contacts is 1.10 pi f h of the damper's work) and what the contacts dissipate beyond the
   drag (the exit's bending rate); both act on the tip's lateral motion;
7. the sensitivity of section 6's upper edge to the sliding drag: the orbit fit's law scaled by 1-2, so that
   the sliding dissipation the chain's edge asks for can be set against what the orbit's contacts dissipate;
8. the slow (modulation) mode's Floquet multiplier of those models against the chain's ringdowns.

Run: ``python benchmarks/bench_orbit_dissipation.py [--jobs 2]`` (13 tasks, about 8 minutes on 2 cores, then
about 4 minutes of reduced model; run ``bench_drag_table.py`` and ``bench_whole_exit.py`` first); output
``benchmarks/bench_orbit_dissipation.txt``, store ``benchmarks/results/bench_orbit_dissipation`` (resumable).
"""
import dataclasses
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import bench_args
from mjsim.crosscheck import CrosscheckConfig
from reduced.detent import Detent
from reduced.execution import Task, read_store, run_or_read

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_orbit_dissipation"
PULL_ELL = 0.44                      # [m]
PULL_LOADS = (2.0, 4.0, 7.0)         # [N]
PERIODS = 20
SETTLE = 4.0                         # [s]
BIN_EDGES = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.8)    # [rad] of |theta_L| (at most 8 bins: a table row)
HAT_NODES = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])          # [rad] of the sliding drag's fit
SCALES = (1.0, 1.25, 1.5, 1.75, 2.0)      # section 7's factors on the orbit fit's drag


def pull_task(params, settings, ell, tip_force, speed, cells, settle_time) -> dict:
    from mjsim.pull import exit_pull_through
    return exit_pull_through(params, settings, ell, tip_force, speed, cells=cells, settle_time=settle_time).to_dict()


def orbit_task(params, settings, periods, settle) -> dict:
    from mjsim.energy import exit_dissipation
    return exit_dissipation(params, periods, settle_seconds=settle, settings=settings).to_dict()


def audit_task(params, settings, periods, settle) -> dict:
    from mjsim.energy import dissipation_audit
    return dissipation_audit(params, periods, settle_seconds=settle, settings=settings).to_dict()


def tasks(cfg: CrosscheckConfig) -> list:
    st = cfg.model_settings()
    p = cfg.light_params()
    out = [Task(f"pull-{P:g}N-h{k:g}", "bench_orbit_dissipation:pull_task",
                dict(params=p, settings=st.replace(timestep=st.timestep / k), ell=PULL_ELL,
                     tip_force=cfg.pull_load(PULL_ELL, P), speed=cfg.pull_speed, cells=cfg.pull_cells,
                     settle_time=cfg.pull_settle_seconds))
           for P, k in [(P, 1) for P in PULL_LOADS] + [(4.0, 2)]]
    out += [Task(f"orbit-{f:g}Hz-h{k:g}", "bench_orbit_dissipation:orbit_task",
                 dict(params=p.replace(freq=f), settings=st.replace(timestep=st.timestep / k), periods=PERIODS,
                      settle=SETTLE)) for f, k in ((2.5, 1), (2.5, 2), (2.5, 4), (3.0, 1), (1.5, 1))]
    out += [Task(f"audit-2.5Hz-h{k:g}", "bench_orbit_dissipation:audit_task",
                 dict(params=p.replace(freq=2.5), settings=st.replace(timestep=st.timestep / k), periods=PERIODS,
                      settle=SETTLE)) for k in (1, 2)]
    out += [Task(f"audit-{f:g}Hz-h1", "bench_orbit_dissipation:audit_task",
                 dict(params=p.replace(freq=f), settings=st, periods=PERIODS, settle=SETTLE)) for f in (3.0, 1.5)]
    return out


def orbit(value: dict):
    from mjsim.energy import ExitDissipation
    arr = {k: np.asarray(value[k]) for k in ("t", "ell", "theta_tip", "ell_rate", "power")}
    return ExitDissipation(value["freq"], value["periods"], value["timestep"], outcome=value["outcome"], **arr)


def split(orbits: list, window: int) -> tuple:
    """Least squares of the dissipated power on [hat_j(|theta_L|) ell'^2 (j over HAT_NODES), theta_L'^2] over
    the samples of ``orbits`` averaged in windows of ``window``: (D at the nodes [N s/m], C [N m s])."""
    X, y = [], []
    for o in orbits:
        th = np.abs(o.theta_tip)
        w = np.gradient(o.theta_tip, o.t)
        hats = np.column_stack([np.interp(th, HAT_NODES, e) for e in np.eye(len(HAT_NODES))])
        cols = np.column_stack([hats * (o.ell_rate ** 2)[:, None], w ** 2, o.power])
        n = len(cols) // window * window
        cols = cols[:n].reshape(-1, window, cols.shape[1]).mean(axis=1)
        X.append(cols[:, :-1])
        y.append(cols[:, -1])
    X, y = np.vstack(X), np.concatenate(y)
    used = np.abs(X).sum(axis=0) > 0
    c = np.zeros(X.shape[1])
    c[used] = np.linalg.lstsq(X[:, used], y, rcond=None)[0]
    return c[:-1], c[-1]


def _whole_exit(args):
    from mjsim.crosscheck import whole_exit_row
    cfg, fit, law, name, directions = args
    return whole_exit_row(cfg, fit, law, name, directions)


def whole_exits(runs: list, jobs: int) -> list:
    """:func:`mjsim.crosscheck.whole_exit_row` for each (cfg, fit, law, name, directions) of ``runs``, ``jobs``
    at a time; each kept in STORE/whole_exit.json under its law, zeta and directions, and read back from there."""
    path = STORE / "whole_exit.json"
    try:
        kept = json.loads(path.read_text())
    except (OSError, ValueError):
        kept = {}
    keys = [json.dumps([law.to_dict() if hasattr(law, "to_dict") else [law.drag, law.drag_theta2], cfg.zeta, list(dirs)],
                       default=float) for cfg, _, law, _, dirs in runs]
    todo = [(k, r) for k, r in zip(keys, runs) if k not in kept]
    if todo:
        with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
            for (k, _), row in zip(todo, pool.map(_whole_exit, [r for _, r in todo])):
                kept[k] = row
        path.write_text(json.dumps(kept, default=float))
    return [kept[k] for k in keys]


def modulation_lines(cfg: CrosscheckConfig, fit, scaled: list) -> list:
    """Section 8: the slow (modulation) mode's Floquet multiplier |mu| of the reduced model with the flare and the
    orbit fit's drag (unscaled, then scaled as section 7's rows ``scaled``: (s, P_drag, zeta_add)) at the chain's
    ringdown frequencies, against the chain's ringdowns in docs/crosscheck_default (reduced.floquet.ringdown)."""
    from reduced.floquet import floquet_scan
    doc = json.loads((HERE.parent / "docs" / "crosscheck_default" / "crosscheck.json").read_text())
    rings = {r["freq"]: r for r in doc["light_rod"]["stability"]["ringdowns"] if r["engine"] == "mujoco"}
    freqs = sorted(rings)
    p = cfg.light_params()
    models = [("flare alone", None, 0.0)] + [(f"flare + orbit fit x {s:g}, zeta + {z:.6f}", s, z)
                                             for s, _, z in scaled]
    lines = ["", "8. the slow mode: |mu| of the modulation pair (Floquet, per drive period) against the chain's ringdown "
             "(docs/crosscheck_default; 1 - |mu| is the decay per period)",
             "| model | " + " | ".join(f"{f:g} Hz" for f in freqs) + " |", "|---|" + "---|" * len(freqs)]
    for name, scale, z_add in models:
        det = None if scale is None else Detent(scale=0.0, drag=scale * max(fit.drag, 0.0),
                                                  drag_theta2=scale * fit.drag_theta2)
        res = {r.freq: r for r in floquet_scan(p.replace(zeta=cfg.zeta + z_add, freq=freqs[0]), freqs, detent=det,
                                               flare=cfg.flare())}
        lines.append(f"| {name} | " + " | ".join(f"{res[f].modulation()[0]:.5f}" if f in res else "-" for f in freqs)
                     + " |")
    lines.append("| **chain** (ringdown; fit rms [m]) | " + " | ".join(
        f"{rings[f]['modulation_modulus']:.5f} ({rings[f]['fit_rms']:.1e})" for f in freqs) + " |")
    return lines


def report(cfg: CrosscheckConfig, outs: dict, jobs: int) -> list:
    from mjsim.pull import DragTable
    from reduced.detent import ExitForceFit
    from bench_drag_table import ELLS, STORE as TABLE_STORE, pull_tasks, pulled
    from bench_drag_speed import edge_cells
    from bench_whole_exit import chain_row

    v = {k: o.value for k, o in outs.items() if o.status == "done"}
    lines = [f"light rod, u_amp = {cfg.u_amp * 1e3:g} mm, the default cross-check's numerics ({cfg.numerics()}); "
             "the contacts' dissipation: the work of the guide's contact forces on the relative motion of rod and "
             "guide less the energy stored in their penetration", "",
             f"1. pulls at ell = {PULL_ELL:g} m, {cfg.pull_cells} cells, {cfg.pull_speed:g} m/s: the drag by force "
             "against the contacts' dissipation over v^2",
             "| P [N] | h [s] | theta_L [rad] | drag [N s/m] | contact_drag [N s/m] | contacts / drag |", "|---|---|---|---|---|---|"]
    for P, k in [(P, 1) for P in PULL_LOADS] + [(4.0, 2)]:
        r = v.get(f"pull-{P:g}N-h{k:g}")
        if r:
            h = cfg.timestep / k
            lines.append(f"| {r['tip_force']:.3g} | {h:g} | {r['theta_tip']:.3f} | {r['drag']:.4f} ± {r['drag_error']:.4f} | "
                         f"{r['contact_drag']:.4f} | {r['contact_drag'] / r['drag']:.2f} |")

    orbits = {k: orbit(v[k]) for k in ("orbit-1.5Hz-h1", "orbit-2.5Hz-h1", "orbit-2.5Hz-h2", "orbit-2.5Hz-h4",
                                       "orbit-3Hz-h1") if k in v}
    lines += ["", f"2. the orbit's contacts ({PERIODS} periods after {SETTLE:g} s from the reduced orbit) and the audit",
              "| f [Hz] | h [s] | contacts [mW] | audit D / t [mW] | audit - contacts [mW] | pi f h share of the damper's work [mW] | ell_mean [m] |",
              "|---|---|---|---|---|---|---|"]
    for key, o in orbits.items():
        k = int(key.rsplit("h", 1)[1])
        a = v.get(f"audit-{o.freq:g}Hz-h{k}")
        cells = ["", "", ""]
        if a:
            seconds = a["periods"] / a["freq"]
            d, num = a["dissipated"] / seconds, a["zeta_numerical"] / a["zeta"] * abs(a["work_damper"]) / seconds
            cells = [f"{d * 1e3:.3f}", f"{(d - o.mean_power) * 1e3:.3f}", f"{num * 1e3:.3f}"]
        lines.append(f"| {o.freq:g} | {o.timestep:.4g} | {o.mean_power * 1e3:.3f} | {' | '.join(cells)} | {o.ell.mean():.4f} |")

    table, _ = pulled(cfg, read_store(TABLE_STORE, [t.key for t in pull_tasks(cfg)]))
    pulled_table = DragTable.from_points({e: [(a, d[cfg.pull_speed]) for a, d in table[e].values()]
                                          for e in ELLS if e in table}).detent()
    fit_key = f"light-exit-mujoco-{cfg.exit_fit_freq:.2f}"
    fit = ExitForceFit.from_dict(read_store(HERE / "results" / "bench_whole_exit", [fit_key])[fit_key].value["fit"])
    fitted = fit.detent(scale=0.0)
    lines += ["", "3. by |theta_L|: the contacts' dissipation over the bin's integral of ell'^2 (the drag that would "
              "dissipate as much by sliding), against the pulled table (4 lengths, 0.05 m/s) and the orbit's force fit "
              f"({fit.drag:.4f} {fit.drag_theta2:+.3f} theta^2) on the same samples"]
    binned = {}
    for key in ("orbit-1.5Hz-h1", "orbit-2.5Hz-h1", "orbit-3Hz-h1"):
        o = orbits.get(key)
        if o is None:
            continue
        th = np.abs(o.theta_tip)
        v2 = o.ell_rate ** 2
        p_tab, p_fit = pulled_table.drag_at(th, o.ell) * v2, fitted.drag_at(th, o.ell) * v2
        lines += ["", f"{o.freq:g} Hz (ell {o.ell.min():.4f}-{o.ell.max():.4f} m, rms ell' {math.sqrt(v2.mean()):.3f} m/s): "
                  f"contacts {o.mean_power * 1e3:.3f} mW, pulled table {p_tab.mean() * 1e3:.3f} mW "
                  f"({p_tab.mean() / o.mean_power:.2f}x), orbit fit {p_fit.mean() * 1e3:.3f} mW ({p_fit.mean() / o.mean_power:.2f}x)",
                  "| |theta_L| [rad] | time share | contacts [mW] | pulled table [mW] | orbit fit [mW] | rms ell' [m/s] | "
                  "contacts' drag [N s/m] | pulled table's | orbit fit's |", "|---|---|---|---|---|---|---|---|---|"]
        pts = []
        for lo, hi in zip(BIN_EDGES[:-1], BIN_EDGES[1:]):
            s = (th >= lo) & (th < hi)
            if s.sum() < 20:
                continue
            n = len(th)
            dq = o.power[s].sum() / v2[s].sum()
            pts.append((float(th[s].mean()), float(dq)))
            lines.append(f"| {lo:.2f}-{hi:.2f} | {s.mean():.3f} | {o.power[s].sum() / n * 1e3:.3f} | {p_tab[s].sum() / n * 1e3:.3f} | "
                         f"{p_fit[s].sum() / n * 1e3:.3f} | {math.sqrt(v2[s].mean()):.3f} | {dq:.3f} | "
                         f"{p_tab[s].sum() / v2[s].sum():.3f} | {p_fit[s].sum() / v2[s].sum():.3f} |")
        if key != "orbit-1.5Hz-h1":
            binned[key] = (float(o.ell.mean()), pts)
        out_s = o.ell_rate > 0
        lines.append(f"sliding out: contacts {o.power[out_s].sum() / len(th) * 1e3:.3f} mW, in: "
                     f"{o.power[~out_s].sum() / len(th) * 1e3:.3f} mW")

    both = [orbits[k] for k in ("orbit-2.5Hz-h1", "orbit-3Hz-h1") if k in orbits]
    if len(both) == 2:
        lines += ["", "4. the split: power = D(|theta_L|) ell'^2 + C theta_L'^2 on both orbits together (D piecewise linear "
                  f"on nodes {', '.join(f'{x:g}' for x in HAT_NODES)} rad)",
                  "| window [samples] | D at the nodes [N s/m] | C [N m s] | 2.5 Hz: sliding / bending rate [mW] | "
                  "3.0 Hz: sliding / bending rate [mW] |", "|---|---|---|---|---|"]
        for window in (1, 5, 20):
            D, C = split(both, window)
            cells = []
            for o in both:
                th = np.abs(o.theta_tip)
                sl = np.interp(th, HAT_NODES, D) * o.ell_rate ** 2
                bend = C * np.gradient(o.theta_tip, o.t) ** 2
                cells.append(f"{sl.mean() * 1e3:.3f} / {bend.mean() * 1e3:.3f}")
            lines.append(f"| {window} | {', '.join(f'{x:.3f}' for x in D)} | {C:.2e} | {' | '.join(cells)} |")

    if len(binned) == 2:
        points = {ell: pts for ell, pts in binned.values()}
        name = "the orbits' contact drag by theta_L (2.5 and 3.0 Hz rows)"
        lines += ["", "5. the whole exit (the flare, the drag, the fitted ripple and the residual < 25 Hz, "
                  f"{cfg.detent_phases} members) with section 3's contact drag as a table",
                  "| drag | up f_cr [Hz]: median (members) | down f_cr [Hz]: median (members) |", "|---|---|---|"]
        row, = whole_exits([(cfg, fit, DragTable.from_points(points), name, ("up", "down"))], jobs)
        lines.append(f"| {name} | {' | '.join(edge_cells(row))} |")
        lines.append(chain_row())

    # 6. the chain's dissipation beyond each drag (the integrator's and the exit's bending rate) as tip damping
    need = ("audit-3Hz-h1", "audit-1.5Hz-h1", "orbit-3Hz-h1", "orbit-1.5Hz-h1")
    if all(k in v for k in need):
        from mjsim.pull import DragLaw
        laws = (("pulled table", pulled_table, DragTable.from_points({e: [(a, d[cfg.pull_speed]) for a, d in table[e].values()]
                                                                    for e in ELLS if e in table})),
                (f"orbit fit {fit.drag:.4f} {fit.drag_theta2:+.3f} theta^2", fitted, DragLaw(fit.drag, fit.drag_theta2)))
        if len(both) == 2:
            # section 4's sliding part (5-sample windows), held at 0 where the split makes it negative
            nodes_d, _ = split(both, 5)
            law = DragTable.from_points({PULL_ELL: [(float(x), float(y)) for x, y in zip(HAT_NODES, nodes_d)]})
            laws += (("section 4's sliding part (5-sample windows)", law.detent(), law),)
        lines += ["", "6. the whole exit with the chain's dissipation beyond the drag as tip damping: zeta + zeta_add, "
                  "zeta_add = zeta (D - P_drag) / |P_damper| from the audit nearest the edge (3.0 Hz going up, 1.5 Hz "
                  "going down), P_drag the drag's own power on the chain's orbit there (D less P_drag: the integrator's "
                  "damping and the exit's bending rate)",
                  "| drag | direction | audit [Hz] | D [mW] | P_drag [mW] | |P_damper| [mW] | zeta_add | f_cr [Hz]: median (members) |",
                  "|---|---|---|---|---|---|---|---|"]
        runs, meta = [], []
        for name, det, law in laws:
            for direction, f in (("up", 3.0), ("down", 1.5)):
                a = v[f"audit-{f:g}Hz-h1"]
                o = orbit(v[f"orbit-{f:g}Hz-h1"])
                seconds = a["periods"] / a["freq"]
                d_pw, damp = a["dissipated"] / seconds, abs(a["work_damper"]) / seconds
                p_drag = float(np.mean(det.drag_at(np.abs(o.theta_tip), o.ell) * o.ell_rate ** 2))
                z_add = cfg.zeta * (d_pw - p_drag) / damp
                runs.append((dataclasses.replace(cfg, zeta=cfg.zeta + z_add), fit, law, name, (direction,)))
                meta.append((name, direction, f, d_pw, p_drag, damp, z_add))
        for (name, direction, f, d_pw, p_drag, damp, z_add), row in zip(meta, whole_exits(runs, jobs)):
            vals = ", ".join(f"{x:.2f}" if x is not None else "-" for x in row[direction + "_values"])
            cell = f"{row[direction]:.3f} ({vals})" if row[direction] is not None else f"- ({row[direction + '_outcome']})"
            lines.append(f"| {name} | {direction} | {f:g} | {d_pw * 1e3:.3f} | {p_drag * 1e3:.3f} | {damp * 1e3:.2f} | "
                         f"{z_add:.6f} | {cell} |")
        from bench_whole_exit import chain_edges
        ch = chain_edges()
        for d in ("up", "down"):
            lines.append(f"| **chain** (docs/crosscheck_default, 4 members) | {d} | | | | | | "
                         f"{ch[d][0]:.3f} ({', '.join(f'{x:.2f}' for x in ch[d][1])}) |")

        # 7. how much sliding dissipation the chain's upper edge asks of the reduced model: the orbit fit's drag
        # scaled, zeta_add following as in section 6 (a sensitivity, not a measurement)
        a = v["audit-3Hz-h1"]
        o = orbit(v["orbit-3Hz-h1"])
        seconds = a["periods"] / a["freq"]
        d_pw, damp = a["dissipated"] / seconds, abs(a["work_damper"]) / seconds
        runs, meta = [], []
        for scale in SCALES:
            law = DragLaw(scale * fit.drag, scale * fit.drag_theta2)
            p_drag = float(np.mean(law.detent().drag_at(np.abs(o.theta_tip), o.ell) * o.ell_rate ** 2))
            z_add = cfg.zeta * (d_pw - p_drag) / damp
            runs.append((dataclasses.replace(cfg, zeta=cfg.zeta + z_add), fit, law, f"orbit fit x {scale:g}", ("up",)))
            meta.append((scale, p_drag, z_add))
        lines += ["", "7. the sensitivity: the orbit fit's drag scaled by s, zeta_add as in section 6 (3.0 Hz audit), going up",
                  "| s | P_drag on the 3.0 Hz orbit [mW] | / the contacts' dissipation there | zeta_add | up f_cr [Hz]: median (members) |",
                  "|---|---|---|---|---|"]
        for (scale, p_drag, z_add), row in zip(meta, whole_exits(runs, jobs)):
            vals = ", ".join(f"{x:.2f}" if x is not None else "-" for x in row["up_values"])
            cell = f"{row['up']:.3f} ({vals})" if row["up"] is not None else f"- ({row['up_outcome']})"
            lines.append(f"| {scale:g} | {p_drag * 1e3:.3f} | {p_drag / o.mean_power:.2f} | {z_add:.6f} | {cell} |")
        lines.append(f"| **chain** | | | | {ch['up'][0]:.3f} ({', '.join(f'{x:.2f}' for x in ch['up'][1])}) |")
        lines += modulation_lines(cfg, fit, meta)
    return lines


def main(argv=None) -> list:
    a = bench_args.parse(argv, __doc__)
    cfg = CrosscheckConfig()
    wall = time.perf_counter()
    outs = run_or_read(tasks(cfg), STORE, report_only=a.report_only, jobs=a.jobs, progress=True,
                       desc="pulls and orbits").outcomes
    return report(cfg, outs, a.jobs) + ["", f"(wall {time.perf_counter() - wall:.0f} s)"]


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_orbit_dissipation.txt").write_text("\n".join(out) + "\n")
