"""Does the chain's exit drag depend on where along the island it is measured? Fits at 2.25, 2.5, 2.75 and
3.0 Hz (beside the chain's own upper edge), at two contact time constants.

``bench_exit_drag.py`` puts into the reduced model the exit drag -(drag + drag_theta2 theta_L^2) ell' fitted
on the chain at 2.25 Hz only, and finds the upper edge 3.65 -> 3.10 Hz (the chain: 3.00-3.05 Hz). The edge
lies near 3 Hz, where the orbit has a shorter ell and larger tip rotations than at 2.25 Hz. This benchmark
repeats the fit on the baseline chain (5 mm band, h = 5e-5 s, contact time constant 2e-4 s, flare 0.6 m, the
light rod, u_amp = 5 mm; 30 s from the ringdown's start, 400 samples per period, and with the stiffer contact
1e-4 s, whose drag at 2.25 Hz predicted an edge of 3.35 Hz where the chain gives 3.05 and 3.15 Hz;
:func:`reduced.detent.fit_exit_force`) at 2.25 Hz (the earlier fit's frequency: a reproducibility check
against ``bench_exit_drag.txt``), 2.5, 2.75 and 3.0 Hz, and with each fitted drag runs the reduced model with the
flare through protocol (ii) up and down from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s) and follows its
modulation pair from 2.0 Hz. Nothing is fitted to an edge. The 2.25 Hz fits are repeated from starts 1 and 2 nm
further along the sleeve axis: the chain's motion is quasi-periodic, so a rounding-level change of the start
(or of the build) changes the 30 s trajectory, and these repeats measure how much that moves the fit.

Run: ``python benchmarks/bench_exit_drag_freq.py [--jobs 2] [--report-only]``; output
benchmarks/bench_exit_drag_freq.txt (the runs in the resumable store benchmarks/results/bench_exit_drag_freq).
"""
import argparse
import dataclasses
from pathlib import Path

from reduced.detent import ExitForceFit
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, run_or_read
from reduced.flare import Flare
from reduced.parameters import ParameterError
from reduced.sweep import frequency_protocol

from bench_dynamic_detent import EXIT_RUNS, EXIT_SECONDS, engine, exit_ds, exit_params
from bench_edge_convergence import LIGHT, PROTOCOL
from bench_exit_drag import ns_point

HERE = Path(__file__).resolve().parent
FREQS = (2.25, 2.5, 2.75, 3.0)
#: contact time constants [s] (bench_dynamic_detent.EXIT_RUNS names)
CONTACTS = ("tc2e-4", "tc1e-4")
#: the chain's own upper edges at these numerics (bench_edge_convergence.txt, bench_edge_hinge_phase.txt)
CHAIN_EDGES = {"tc2e-4": "3.00-3.05 Hz (median 3.025, 4 members)", "tc1e-4": "3.05, 3.15 Hz (median 3.10, 2 members)"}


def tasks() -> list:
    return [Task(f"exit-{name}-f{f:g}", "reduced.tasks:exit_force",
                 dict(engine=engine((EXIT_RUNS[name][1], 1.0), 2, samples_per_period=400),
                      params=exit_params(name).replace(freq=f), duration=EXIT_SECONDS, ds=exit_ds(name), flare=Flare(),
                      label=f"{EXIT_RUNS[name][0]} at {f:g} Hz"))
            for name in CONTACTS for f in FREQS] + repeat_tasks()


#: rounding-level repeats of the 2.25 Hz fits: the ringdown's start moved by k nm more along the sleeve axis
REPEATS = (1, 2)


def repeat_tasks() -> list:
    return [Task(f"exit-{name}-f2.25-dy{k}nm", "reduced.tasks:exit_force",
                 dict(engine=engine((EXIT_RUNS[name][1], 1.0), 2, samples_per_period=400),
                      params=exit_params(name).replace(freq=2.25), duration=EXIT_SECONDS, ds=exit_ds(name),
                      dy=3e-3 + k * 1e-9, flare=Flare(), label=f"{EXIT_RUNS[name][0]} at 2.25 Hz, start + {k} nm"))
            for name in CONTACTS for k in REPEATS]


def edges(detent) -> tuple:
    eng = ReducedEngine(flare=Flare(), detent=detent)
    out = []
    for stop in (PROTOCOL["freq_stop"], 0.8):
        r = frequency_protocol(LIGHT, stop, freq_step=PROTOCOL["freq_step"], step_seconds=PROTOCOL["step_seconds"],
                               hold_seconds=PROTOCOL["hold_seconds"], initial=OrbitStart(), progress=False, engine=eng)
        out.append(f"{r.critical_value} ({r.outcome})")
    return tuple(out)


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="run nothing: tabulate what the store holds")
    a = ap.parse_args(argv)
    ts = tasks()
    res = run_or_read(ts, HERE / "results" / "bench_exit_drag_freq", report_only=a.report_only, jobs=a.jobs,
                      progress=True, desc="exit fits").outcomes
    lines = ["light rod, u_amp = 5 mm; the 5 mm chain (band, h = 5e-5 s) at two contact time constants "
             "fitted over 30 s at each frequency; the reduced model with the flare and the fitted drag (no ripple): "
             "protocol (ii) from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s)",
             "| contact time constant | fitted at [Hz] | chain's run | drag [N s/m] | drag_theta2 [N s/(m rad^2)] | ripple, upper quartile "
             "[-] | residual rms [N] | Neimark-Sacker [Hz] | up f_cr [Hz] | down f_cr [Hz] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    up, down = edges(None)
    lines.append(f"| (flare alone) | | | 0 | 0 | | | {ns_point(None)} | {up} | {down} |")
    cases = [(n, f"{f:g}") for n in CONTACTS for f in FREQS] + [(n, f"2.25, start + {k} nm") for n in CONTACTS
                                                                 for k in REPEATS]
    for t, (name, f) in zip(ts, cases):
        tc = f"{EXIT_RUNS[name][1]:g} s"
        o = res.get(t.key)
        if o is None or o.status != "done":
            lines.append(f"| {tc} | {f} | not run | | | | | | | |")
            continue
        v = o.value
        if not v["fit"]:
            lines.append(f"| {tc} | {f} | {v['row']['outcome']} | | | | | | | |")
            continue
        fit = ExitForceFit.from_dict(v["fit"])
        det = dataclasses.replace(fit.detent(), scale=0.0)
        try:
            ns = ns_point(det)
        except ParameterError as e:
            ns = f"Newton failed ({e})"
        up, down = edges(det)
        lines.append(f"| {tc} | {f} | {v['row']['outcome']}, {v['row']['wall']:.0f} s wall | {fit.drag:.3f} ± "
                     f"{fit.drag_error:.3f} | {fit.drag_theta2:+.3f} ± {fit.drag_theta2_error:.3f} | "
                     f"{fit.amplitude[-1]:.4f} | {fit.residual_rms:.4f} | {ns} | {up} | {down} |")
        print(lines[-1], flush=True)
    lines.append("the earlier fits at 2.25 Hz (bench_exit_drag.txt): drag 0.100 / 0.047, drag_theta2 -0.367 / -0.154 "
                 "N s/m at 2e-4 / 1e-4 s; up edges 3.1 / 3.35 Hz")
    lines.append("the chain's own upper edges at these numerics: " + "; ".join(
        f"{EXIT_RUNS[n][1]:g} s: {e}" for n, e in CHAIN_EDGES.items()))
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_exit_drag_freq.txt").write_text("\n".join(out) + "\n")
