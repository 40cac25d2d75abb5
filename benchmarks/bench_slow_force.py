"""Does the chain's exit push on the slow mode with a force its instantaneous force law misses?

The chain's modulation pair (the slow mode of the self-tuned orbit) turns at the reduced model's rotation but
decays less: at 2.75 Hz its ringdowns keep growing where the reduced model with the flare and the orbit fit's
drag still decays (``bench_slow_mode_convergence.txt``). The exit fit (:func:`reduced.detent.fit_exit_force`)
takes the chain's axial force beyond the reduced model's as a function of the tip's position and rate; a force
that lags the motion on the slow time scale is what its residual keeps. :func:`reduced.detent.slow_force`
averages the residual over each drive period and regresses it on the period-mean length and its rate: the
drag of that regression is a force on the slow motion beyond the fit's instantaneous drag (negative: it
feeds the slow mode).

Runs: the chain at the cross-check's default numerics (``CrosscheckConfig()``, 5 mm segments where the rod
passes the exit) and with those segments halved (2.5 mm, where the slow mode's ringdowns are cleaner), 80 s from
the reduced orbit with the tip moved by 3 mm (the ringdown's start) at 2.25 and 2.75 Hz, 400 samples per
period; the reduced model with the same flare through the same analysis as the null control (its exit is the
fit's own law, so its slow drag must vanish).

The sign of a slow drag's effect on the slow mode is not that of a damper on one degree of freedom: in the
reduced model more exit drag moves the Neimark-Sacker point down (``bench_ripple_slow_mode``, section 5), so a
positive slow drag is a candidate for the chain's slow mode growing faster than the drag model's, not against it.

Run: ``python benchmarks/bench_slow_force.py [--jobs 2] [--report-only]`` (4 chain runs of 80 s, 24
minutes on 2 cores with a reduced-model job beside them); output ``benchmarks/bench_slow_force.txt``, store ``benchmarks/results/bench_slow_force``.
"""
import dataclasses
import time
from pathlib import Path

import numpy as np

import bench_args
from mjsim.crosscheck import EXIT_FIT_SAMPLES, EXIT_FIT_SKIP, CrosscheckConfig
from reduced.engine import ReducedEngine
from reduced.execution import Task

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_slow_force"
FREQS = (2.25, 2.75)        # [Hz]
SECONDS = 80.0              # [s]
#: (label, fine_factor) of the chains: the default 5 mm segments at the exit, and 2.5 mm
CHAINS = (("5 mm", 2), ("2.5 mm", 4))
DY = 3e-3                   # [m] the ringdown's kick


def slow_force_task(engine, params, duration: float, ds: float, flare=None, dy: float = DY,
                    skip: float = EXIT_FIT_SKIP) -> dict:
    """One run from the kicked reduced orbit, the exit fit on it, the slow-band regression of what the fit
    leaves, and the run's strobe (ell once per period)."""
    from reduced.detent import exit_force_series, fit_exit_force, slow_force
    from reduced.floquet import perturbed_orbit_state, strobe_line

    t0 = time.perf_counter()
    res = engine.run(params, duration, perturbed_orbit_state(params, dy, origin="slow_force"))
    row = {"engine": engine.name, "freq": float(params.freq), "dy": float(dy), "outcome": res.outcome}
    if res.outcome == "sustained":
        fit = fit_exit_force(res, params, ds, flare=flare, skip=skip)
        sf = slow_force(exit_force_series(res, params, ds, flare=flare, skip=skip))
        n = int(round(1.0 / (params.freq * float(np.median(np.diff(res.t))))))
        strobe = np.asarray(res.ell)[::n]
        line = strobe_line(strobe)
        row.update({f"slow_{k}": v for k, v in dataclasses.asdict(sf).items()})
        row.update(fit_drag=fit.drag, fit_drag_theta2=fit.drag_theta2, fit_residual_rms=fit.residual_rms,
                   strobe_rotation=line.rotation, strobe_line_fraction=line.line_fraction,
                   strobe_growth=line.growth)
    row["wall"] = time.perf_counter() - t0
    return {"row": row}


def tasks(cfg: CrosscheckConfig) -> list:
    """(label, task) of every run: each chain of CHAINS and the reduced null control, at FREQS."""
    p, fl = cfg.light_params(), cfg.flare()
    runs = [(label, f"mujoco{factor}", dataclasses.replace(cfg, fine_factor=factor)) for label, factor in CHAINS]
    out = []
    for label, tag, c in runs:
        out += [(label, Task(f"slow-force-{tag}-{f:.2f}", "bench_slow_force:slow_force_task",
                             dict(engine=c.mujoco(samples_per_period=EXIT_FIT_SAMPLES), params=p.replace(freq=f),
                                  duration=SECONDS, ds=c.exit_ds(), flare=fl))) for f in FREQS]
    red = ReducedEngine(steps_per_period=EXIT_FIT_SAMPLES, samples_per_period=EXIT_FIT_SAMPLES, flare=fl)
    out += [("reduced", Task(f"slow-force-reduced-{f:.2f}", "bench_slow_force:slow_force_task",
                             dict(engine=red, params=p.replace(freq=f), duration=SECONDS, ds=cfg.exit_ds(), flare=fl)))
            for f in FREQS]
    return out


def main(argv=None) -> list:
    a = bench_args.parse(argv, __doc__)
    cfg = CrosscheckConfig()
    wall = time.perf_counter()
    runs = tasks(cfg)
    outs = bench_args.outcomes([t for _, t in runs], STORE, a, "slow force")
    lines = [f"light rod, u_amp = {cfg.u_amp * 1e3:g} mm, {cfg.numerics()} (and the exit's segments halved); "
             f"{SECONDS:g} s from the reduced orbit "
             f"with y_tip + {DY * 1e3:g} mm, {EXIT_FIT_SAMPLES} samples per period; the exit fit on each run's own trajectory "
             "(with the flare), then the per-period means of what it leaves regressed on the period-mean ell and "
             "its rate (reduced.detent.slow_force; errors: least squares with independent periods)",
             "",
             "| run | f [Hz] | outcome | fit drag [N s/m] | slow drag c [N s/m] | slow stiffness [N/m] | "
             "rms <dell/dt> [mm/s] | rms <dell> [mm] | rms <left> [mN] | strobe line "
             "[turns/period] (share, growth) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for label, t in runs:
        o = outs.get(t.key)
        if o is None or o.status != "done":
            lines.append(f"| {label} | {t.kwargs['params'].freq:g} | not run | | | | | | | |")
            continue
        r = o.value["row"]
        if r["outcome"] != "sustained":
            lines.append(f"| {label} | {r['freq']:g} | {r['outcome']} | | | | | | | |")
            continue
        c, f = r["slow_drag"], r["freq"]
        lines.append(f"| {label} | {f:g} | {r['outcome']} | {r['fit_drag']:.4f} | {c:+.4f} ± "
                     f"{r['slow_drag_error']:.4f} | {r['slow_stiffness']:+.3f} ± {r['slow_stiffness_error']:.3f} | "
                     f"{r['slow_ell_rate_rms'] * 1e3:.2f} | {r['slow_ell_rms'] * 1e3:.2f} | "
                     f"{r['slow_left_rms'] * 1e3:.3f} | {r['strobe_rotation']:.4f} "
                     f"({r['strobe_line_fraction']:.2f}, {r['strobe_growth']:.2f}) |")
    return lines + ["", f"(wall {time.perf_counter() - wall:.0f} s)"]


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_slow_force.txt").write_text("\n".join(out) + "\n")
