"""Does the chain's broadband exit force move the light rod's upper edge? The reduced model with the flare,
the chain's fitted exit drag and a prescribed axial force of the chain's measured high-frequency rms.

The exit-force fit on the 5 mm chain (``reduced.detent.fit_exit_force``, benchmarks/bench_exit_drag_freq.txt)
leaves a residual of 0.042-0.051 N rms, almost all of it above 25 Hz (contact and hinge vibration). With
the drag alone the reduced model loses the rod at 3.1-3.2 Hz (baseline contact) and 3.35-3.5 Hz (stiffer
contact), above the chain's 3.00-3.05 and 3.05-3.15 Hz. The question: is the remainder the chain's own
high-frequency forcing, driving the weakly damped modulation mode (margin 1 - |mu| ~ 0.01) or shrinking
the orbit's basin?

The force: ``reduced.detent.broadband`` (64 equal tones over a band, random phases from a seed: each seed
is one realisation, like a rounding-level start), added to the tip's axial equation. Bands 25-100 Hz and
100-400 Hz; rms 0 (the drag alone), 0.05 N (the measured residual) and 0.2 N (four times it). The RK4
step resolves the top tone with at least 20 steps per cycle at 2.5 Hz (``steps_per_period`` 2000 / 4000).

Protocol (ii) from the 2.5 Hz orbit (60 s hold, 0.05 Hz every 15 s), up for every case, down for the
baseline drag at 0 and 0.05 N.

Run: ``python benchmarks/bench_exit_noise.py [--jobs N] [--report-only]`` (from the checkout root or
benchmarks/); output: benchmarks/bench_exit_noise.txt, store benchmarks/results/bench_exit_noise.
"""
import os
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

#: (label, drag [N s/m], drag_theta2 [N s/(m rad^2)]): one 2.25 Hz fit of each contact
#: (benchmarks/bench_exit_drag_freq.txt, starts + 2 nm), whose drag alone gives 3.1 and 3.45 Hz.
DRAGS = (("baseline contact 2e-4 s", 0.094, -0.341), ("stiffer contact 1e-4 s", 0.024, -0.046))
#: (band [Hz], steps per period)
BANDS = (((25.0, 100.0), 2000), ((100.0, 400.0), 4000))
RMS = (0.0, 0.05, 0.2)
SEEDS = (0, 1, 2)


def protocol_task(drag: float, drag_theta2: float, band: tuple, steps: int, rms: float, seed: int,
                  direction: str) -> dict:
    from mjsim.crosscheck import CrosscheckConfig
    from reduced.detent import Detent, broadband
    from reduced.engine import OrbitStart, ReducedEngine
    from reduced.sweep import frequency_protocol

    cfg = CrosscheckConfig()
    tones = broadband(rms, band[0], band[1], 64, seed) if rms > 0 else ()
    det = Detent(scale=0.0, drag=drag, drag_theta2=drag_theta2, tones=tones)
    eng = ReducedEngine(steps_per_period=steps, samples_per_period=100, flare=cfg.flare(), detent=det)
    kw = cfg.protocol_kw(direction)
    r = frequency_protocol(cfg.light_params(), kw.pop("freq_stop"), engine=eng, initial=OrbitStart(),
                           progress=False, **kw)
    return {"f_cr": r.critical_value, "outcome": r.outcome}


def tasks():
    """The drag alone once per drag (rms 0, first band), every band x rms > 0 x seed; up for all, down
    too for the baseline drag at rms 0 and 0.05 N in the first band."""
    from reduced.execution import Task
    out = []
    for label, d0, d2 in DRAGS:
        cases = [(BANDS[0], 0.0, 0)] + [(b, rms, seed) for b in BANDS for rms in RMS if rms > 0 for seed in SEEDS]
        for (band, steps), rms, seed in cases:
            both = label == DRAGS[0][0] and band == BANDS[0][0] and rms <= 0.05
            for direction in ("up", "down") if both else ("up",):
                key = f"{direction}-d{d0:g}-b{band[0]:g}-{band[1]:g}-rms{rms:g}-s{seed}"
                out.append(Task(key, "bench_exit_noise:protocol_task",
                                dict(drag=d0, drag_theta2=d2, band=band, steps=steps, rms=rms, seed=seed,
                                     direction=direction)))
    return out


def report(outs) -> list:
    lines = ["light rod, u_amp = 5 mm; the reduced model with the flare, the chain's fitted exit drag and a "
             "prescribed broadband axial tip force (64 tones, random phases per seed); protocol (ii) from the "
             "2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s)",
             "| drag fit (d0, d2) | direction | band [Hz] | rms [N] | lost at [Hz] (outcome) per seed | median |",
             "|---|---|---|---|---|---|"]
    rows = {}
    for t in tasks():
        kw = t.kwargs
        o = outs.get(t.key)
        label = next(lab for lab, d0, _ in DRAGS if d0 == kw["drag"])
        k = (label, kw["direction"], kw["band"] if kw["rms"] else None, kw["rms"])
        rows.setdefault(k, []).append(o)
    for (label, direction, band, rms), os_ in rows.items():
        d0, d2 = next((d0, d2) for lab, d0, d2 in DRAGS if lab == label)
        cells, vals = [], []
        for o in os_:
            if o is None or o.status != "done":
                cells.append("not run" if o is None else f"failed: {o.error}")
                continue
            v = o.value
            cells.append(f"{v['f_cr']} ({v['outcome']})")
            if v["f_cr"] is not None:
                vals.append(v["f_cr"])
        med = f"{statistics.median(vals):.3f}" if vals else ""
        bs = "none" if band is None else f"{band[0]:g}-{band[1]:g}"
        lines.append(f"| {label} ({d0:g}, {d2:g}) | {direction} | {bs} | {rms:g} | {', '.join(cells)} | {med} |")
    lines.append("the chain's own upper edges at these numerics (bench_edge_convergence.txt): baseline 3.00-3.05 Hz "
                 "(median 3.025), stiffer contact 3.05-3.15 Hz (median 3.10); lower edge 1.25 Hz "
                 "(bench_lower_edge.txt); the reduced model with the flare alone: 3.65 / 1.15 Hz")
    return lines


def main():
    from reduced.execution import run_or_read
    jobs = int(sys.argv[sys.argv.index("--jobs") + 1]) if "--jobs" in sys.argv else 1
    study = run_or_read(tasks(), HERE / "results" / "bench_exit_noise", report_only="--report-only" in sys.argv,
                        jobs=jobs, progress=True, desc="exit noise")
    lines = report(study.outcomes)
    print("\n".join(lines))
    (HERE / "bench_exit_noise.txt").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    os.chdir(HERE)
    main()
