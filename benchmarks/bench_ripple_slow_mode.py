"""Is it the cell ripple that keeps the chain's slow mode from decaying?

The chain's ringdowns (``bench_slow_mode_convergence``) keep a few millimetres of modulation at the strobe
where the reduced model's decay, whatever the kick, at the reduced model's own rotation, and let it grow past
20 mm by 2.6-2.75 Hz. Dissipation at the exit does not do that (it moves the reduced model's Neimark-Sacker
point, ``bench_bending_rate``). The chain's exit also has a cell ripple: the axial force it feels beyond the
reduced model's, fitted on its own orbit (:func:`reduced.detent.fit_exit_force`), carries a modulation of
period ds in ell, 1-3 % of M^2/(2B). As a force of the tip's position alone the ripple is trace-free (it
moves no phase volume: ``tests/test_exit_force.py``), yet it trades damping between the two Floquet pairs
wherever the orbit's turning points sit on the lattice.

Here the reduced model with the flare and the chain's fitted exit (ripple at its fitted phase, and drag) is
rung down exactly as the chain was (80 s from the reduced orbit with the tip moved by 3 mm), for the exit fits
of three chains (5, 2.5 and 1.25 mm segments where the rod passes the exit, the cross-check's defaults
otherwise), beside the same model without the ripple and the chains' own ringdowns:

1. the fits: ripple by quartile of |theta_L| and drag, per ds;
2. ringdowns per ds and frequency: chain against the reduced model with and without the ripple (fitted |mu|,
   the strobe's dominant line, its late spread) and the reduced model's linear multiplier with the ripple
   (Floquet: the orbit's stability to sub-cell perturbations);
3. the kick: 1, 3 and 6 mm, 160 s, at 2.25 and 2.75 Hz: a torus keeps its late spread whatever the kick;
4. the lattice's phase: the ripple's phase moved by 2 pi k / 8, as another exit position would: the late
   spread's median and range over the eight;
5. each chain's fitted drag alone: the Neimark-Sacker point and the upper edge of protocol (ii), with and
   without the ripple (and with it at the reduced engine's default 100 RK4 steps per period, which puts a 5 mm
   cell in about 3 steps at the orbit's fastest sliding, as the cross-check's whole-exit rows run it).

Run: ``python benchmarks/bench_ripple_slow_mode.py [--jobs 2] [--report-only]`` (two chain exit fits of 30 s,
4 and 20 minutes of one core here, then about 10 minutes of reduced model); output
``benchmarks/bench_ripple_slow_mode.txt``, store ``benchmarks/results/bench_ripple_slow_mode``. The 5 mm
chain's fit is read from ``bench_whole_exit``'s store, the chains' ringdowns from ``bench_bending_rate``'s and
``bench_slow_mode_convergence``'s.
"""
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

import bench_args
from bench_slow_mode_convergence import default_rows, late_spread, stored_value
from mjsim.crosscheck import CrosscheckConfig, light_tasks
from reduced.detent import ExitForceFit
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, read_store
from reduced.floquet import floquet_scan, neimark_sacker_status, strobe_line
from reduced.sweep import frequency_grid

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_ripple_slow_mode"
FIT_KEY = "light-exit-mujoco-2.25"
#: (label, fine_factor, key prefix of the chain's ringdowns, store of its exit fit, store of its ringdowns)
CHAINS = (("5 mm", 2, "", HERE / "results" / "bench_whole_exit", HERE / "results" / "bench_bending_rate"),
          ("2.5 mm", 4, "ds2-", STORE, HERE / "results" / "bench_slow_mode_convergence"),
          ("1.25 mm", 8, "ds4-", STORE, HERE / "results" / "bench_slow_mode_convergence"))
FREQS = (2.0, 2.25, 2.5, 2.6, 2.7, 2.75)     # [Hz]
KICK_FREQS, KICKS, KICK_SECONDS = (2.25, 2.75), (1e-3, 3e-3, 6e-3), 160.0
PHASES = 8


def chain_fit_tasks(cfg: CrosscheckConfig) -> list:
    """The cross-check's exit-fit task of the 2.5 and 1.25 mm chains, keyed by their prefix."""
    out = []
    for _, factor, prefix, store, _ in CHAINS:
        if store == STORE:
            c = dataclasses.replace(cfg, fine_factor=factor)
            out += [dataclasses.replace(t, key=prefix + t.key) for t in light_tasks(c)[0] if t.key == FIT_KEY]
    return out


def chain_fits(cfg: CrosscheckConfig, args) -> dict:
    """{label: ExitForceFit} of the CHAINS whose exit fit is stored (run first unless ``args.report_only``)."""
    fit_outs = bench_args.outcomes(chain_fit_tasks(cfg), STORE, args, "chain exit fits")
    fits = {}
    for label, _, prefix, store, _ in CHAINS:
        outs = fit_outs if store == STORE else read_store(store, [FIT_KEY])
        v = stored_value(outs, prefix + FIT_KEY if store == STORE else FIT_KEY)
        if v is not None and v.get("fit") is not None:
            fits[label] = ExitForceFit.from_dict(v["fit"])
    return fits


def _steps(ds: float) -> int:
    """RK4 steps per period for a ripple of cell ds: 400 at 5 mm (a cell in >= 3 steps at the orbit's fastest
    sliding, 0.43 m/s at 2.75 Hz), more in proportion for finer cells."""
    return int(400 * max(1.0, 0.005 / ds))


def reduced_tasks(cfg: CrosscheckConfig, label: str, fit: ExitForceFit) -> list:
    """The reduced ringdowns for one chain's fit: with the ripple at its phase and without, at FREQS; the kicks;
    the eight lattice phases."""
    p, fl = cfg.light_params(), cfg.flare()
    tag = label.replace(" ", "")
    steps = _steps(fit.ds)
    models = {"ripple": fit.detent(scale=1.0), "drag": fit.detent(scale=0.0)}
    models.update({f"psi{k}": fit.detent(psi=fit.psi + 2 * math.pi * k / PHASES, scale=1.0) for k in range(1, PHASES)})
    out = []
    for name, det in models.items():
        eng = ReducedEngine(steps_per_period=steps, flare=fl, detent=det)
        out += [Task(f"red-{tag}-{name}-{f:.2f}", "reduced.tasks:ringdown",
                     dict(engine=eng, params=p.replace(freq=f), duration=cfg.ringdown_seconds, label=name))
                for f in FREQS]
        if name == "ripple":
            out += [Task(f"red-{tag}-{name}-kick{dy * 1e3:g}-{f:.2f}", "reduced.tasks:ringdown",
                         dict(engine=eng, params=p.replace(freq=f), duration=KICK_SECONDS, dy=dy, label=name))
                    for f in KICK_FREQS for dy in KICKS]
    for name, model, n in (("ripple", "ripple", steps), ("drag", "drag", steps), ("ripple100", "ripple", 100)):
        out.append(Task(f"red-{tag}-{name}-protocol-up", "reduced.tasks:protocol",
                        dict(engine=ReducedEngine(steps_per_period=n, flare=fl, detent=models[model]),
                             params=p, kind="frequency", start=OrbitStart(), **cfg.protocol_kw("up"))))
    return out


def _cells(v) -> str:
    """|mu| / rotation / line / late spread of one ringdown value."""
    if v is None:
        return "not run | | | "
    r = v["row"]
    if r["outcome"] != "sustained":
        return f"{r['outcome']} | | | "
    if "strobe" not in v:           # a row of docs/crosscheck_default, which keeps no strobe
        return f"{r['modulation_modulus']:.4f} | {r['modulation_rotation']:.4f} | - | -"
    ln = strobe_line(v["strobe"])
    return (f"{r['modulation_modulus']:.4f} | {r['modulation_rotation']:.4f} | {ln.rotation:.4f} | "
            f"{late_spread(v['strobe']) * 1e3:.1f}")


def main(argv=None) -> list:
    a = bench_args.parse(argv, __doc__)
    cfg = CrosscheckConfig()
    wall = time.perf_counter()
    fits = chain_fits(cfg, a)
    tasks = [t for label, fit in fits.items() for t in reduced_tasks(cfg, label, fit)]
    outs = bench_args.outcomes(tasks, STORE, a, "reduced ringdowns")
    lines = [f"light rod, u_amp = {cfg.u_amp * 1e3:g} mm; chains at the cross-check's defaults but for the segments "
             "where the rod passes the exit; the reduced model with the flare and a chain's fitted exit "
             f"({cfg.exit_fit_freq:g} Hz, {cfg.exit_fit_seconds:g} s from the ringdown's start); ringdowns of "
             f"{cfg.ringdown_seconds:g} s from the reduced orbit with y_tip + 3 mm", "",
             "1. the chains' exit fits: ripple amplitude / M^2/(2B) by quartile of |theta_L|, its phase psi, drag",
             "| chain | ripple by quartile | psi [rad] | drag [N s/m] | residual rms [N] | reduced steps per period |",
             "|---|---|---|---|---|---|"]
    for label, fit in fits.items():
        lines.append(f"| {label} | {', '.join(f'{x:.4f}' for x in fit.amplitude)} | {fit.psi:+.3f} | "
                     f"{fit.drag:.4f} ± {fit.drag_error:.4f} {fit.drag_theta2:+.3f} ± {fit.drag_theta2_error:.3f} "
                     f"theta^2 | {fit.residual_rms:.4f} | {_steps(fit.ds)} |")
    missing = [label for label, *_ in CHAINS if label not in fits]
    if missing:
        lines.append(f"(no fit yet for {', '.join(missing)}: run without --report-only)")
    lines += ["", "2. ringdowns: fitted modulation |mu| and rotation [turns/period], the strobe's dominant line over "
              "its last half [turns/period], the late spread (max - min over the last quarter) [mm]; Floquet: the "
              "reduced orbit's own modulation |mu| with the ripple (perturbations well inside a cell)",
              "| chain | f [Hz] | chain: |mu| | rotation | line | spread | ripple: |mu| | rotation | line | spread | "
              "Floquet |mu| with ripple | no ripple: |mu| | rotation | line | spread |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    p = cfg.light_params()
    for label, _, prefix, _, ring_store in CHAINS:
        if label not in fits:
            continue
        fit = fits[label]
        tag = label.replace(" ", "")
        chain = {k: o.value for k, o in read_store(ring_store, [f"{prefix}light-ringdown-mujoco-{f:.2f}"
                                                                for f in FREQS]).items()}
        if not prefix:
            chain = {**default_rows(cfg), **chain}
        scan = {round(r.freq, 4): r.modulation()[0] for r in
                floquet_scan(p.replace(freq=FREQS[0]), FREQS, detent=fit.detent(scale=1.0), flare=cfg.flare(),
                             steps_per_period=_steps(fit.ds))}
        for f in FREQS:
            fl = scan.get(round(f, 4))
            lines.append(f"| {label} | {f:g} | {_cells(chain.get(f'{prefix}light-ringdown-mujoco-{f:.2f}'))} | "
                         f"{_cells(stored_value(outs, f'red-{tag}-ripple-{f:.2f}'))} | "
                         f"{'no orbit' if fl is None else f'{fl:.4f}'} | {_cells(stored_value(outs, f'red-{tag}-drag-{f:.2f}'))} |")
    fine = frequency_grid(2.0, 2.8, 0.05)
    for label, fit in fits.items():
        scan = floquet_scan(p.replace(freq=fine[0]), fine, detent=fit.detent(scale=1.0), flare=cfg.flare(),
                            steps_per_period=_steps(fit.ds))
        lines.append(f"{label}: Floquet modulation |mu| with the ripple on a 0.05 Hz grid: "
                     + ", ".join(f"{r.freq:g} Hz {r.modulation()[0]:.4f}" for r in scan)
                     + ("" if len(scan) == len(fine) else f" (scan ended after {scan[-1].freq:g} Hz)" if scan else
                        " (no orbit)"))
    lines += ["", f"3. the kick, {KICK_SECONDS:g} s, reduced model with the chain's ripple: late spread [mm] "
              "(line [turns/period])",
              "| chain | f [Hz] | " + " | ".join(f"{dy * 1e3:g} mm" for dy in KICKS) + " |",
              "|---|---|" + "---|" * len(KICKS)]
    for label in fits:
        tag = label.replace(" ", "")
        for f in KICK_FREQS:
            cells = []
            for dy in KICKS:
                v = stored_value(outs, f"red-{tag}-ripple-kick{dy * 1e3:g}-{f:.2f}")
                cells.append("not run" if v is None else v["row"]["outcome"] if "strobe" not in v else
                             f"{late_spread(v['strobe']) * 1e3:.1f} ({strobe_line(v['strobe']).rotation:.4f})")
            lines.append(f"| {label} | {f:g} | " + " | ".join(cells) + " |")
    lines += ["", f"4. the lattice's phase: the ripple's psi moved by 2 pi k / {PHASES}, k = 0..{PHASES - 1}: late "
              "spread [mm], median (min-max), and how many of the eight decay below 1 mm",
              "| chain | " + " | ".join(f"{f:g} Hz" for f in FREQS) + " |", "|---|" + "---|" * len(FREQS)]
    for label in fits:
        tag = label.replace(" ", "")
        cells = []
        for f in FREQS:
            vals = []
            for k in range(PHASES):
                v = stored_value(outs, f"red-{tag}-{'ripple' if k == 0 else f'psi{k}'}-{f:.2f}")
                if v is not None and "strobe" in v:
                    vals.append(late_spread(v["strobe"]) * 1e3)
            cells.append("-" if not vals else f"{np.median(vals):.1f} ({min(vals):.1f}-{max(vals):.1f}), "
                         f"{sum(x < 1.0 for x in vals)}/{len(vals)} < 1 mm")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "5. what each chain's fitted drag does without the ripple: the Neimark-Sacker point of the flare + that "
              "drag (Floquet on a 0.05 Hz grid) and protocol (ii) up from the 2.5 Hz orbit (one member, "
              "mjsim.crosscheck's protocol) with that drag, and with the drag and the ripple at its fitted phase",
              "| chain | drag [N s/m] | Neimark-Sacker [Hz] | up, drag [Hz] | up, drag + ripple [Hz] | up, drag + ripple "
              "at the reduced engine's default 100 steps per period [Hz] |",
              "|---|---|---|---|---|---|"]
    for label, fit in fits.items():
        tag = label.replace(" ", "")
        grid = frequency_grid(2.0, 3.6, 0.05)
        ns, how = neimark_sacker_status(floquet_scan(p.replace(freq=grid[0]), grid, detent=fit.detent(scale=0.0),
                                                     flare=cfg.flare()), grid)
        cells = []
        for name in ("drag", "ripple", "ripple100"):
            v = stored_value(outs, f"red-{tag}-{name}-protocol-up")
            cells.append("not run" if v is None else f"{v['row']['freq_critical']} ({v['row']['outcome']})")
        lines.append(f"| {label} | {fit.drag:.4f} {fit.drag_theta2:+.3f} theta^2 | "
                     f"{how if ns is None else f'{ns:.3f}'} | {cells[0]} | {cells[1]} | {cells[2]} |")
    figure(cfg, outs, HERE / "bench_ripple_slow_mode.png")
    return lines + ["", f"(wall {time.perf_counter() - wall:.0f} s)"]


def figure(cfg: CrosscheckConfig, outs: dict, path: Path) -> None:
    """ell at the strobe against the period: the 5 mm chain, the reduced model with its ripple and without, at
    the two frequencies where the chain's strobe is stored (2.0 and 2.75 Hz)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chain = {k: o.value for k, o in read_store(CHAINS[0][4], [f"light-ringdown-mujoco-{f:.2f}" for f in FREQS]).items()}
    freqs = [f for f in FREQS if f"light-ringdown-mujoco-{f:.2f}" in chain]
    if not freqs:
        return
    fig, axes = plt.subplots(len(freqs), 1, figsize=(8, 3.2 * len(freqs)), sharex=True, squeeze=False)
    for ax, f in zip(axes[:, 0], freqs):
        for v, name, style in ((chain[f"light-ringdown-mujoco-{f:.2f}"], "chain, 5 mm", "k-"),
                               (stored_value(outs, f"red-5mm-ripple-{f:.2f}"), "reduced + the chain's ripple and drag", "C3-"),
                               (stored_value(outs, f"red-5mm-drag-{f:.2f}"), "reduced + the chain's drag", "C0--")):
            if v is not None and "strobe" in v:
                ax.plot(np.arange(len(v["strobe"])), np.asarray(v["strobe"]) * 1e3, style, lw=1.0, label=name)
        ax.set_ylabel("ℓ at the strobe [mm]")
        ax.set_title(f"f̄ = {f:g} Hz, ū = {cfg.u_amp * 1e3:g} mm: ringdown from the reduced orbit, y_tip + 3 mm")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("drive period k")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_ripple_slow_mode.txt").write_text("\n".join(out) + "\n")
