"""The chain's measured exit drag in the reduced model: its Neimark-Sacker point and upper island edge.

``bench_dynamic_detent.py`` fits, on 30 s of the chain's own trajectory at 2.25 Hz (h = 5e-5 s), what the
chain's tip feels beyond the reduced model's axial equation with the flare (``reduced.detent.fit_exit_force``):
a cell ripple and a velocity term -(drag + drag_theta2 theta_L^2) ell' [N]. Its ringdowns say the drag alone
barely moves the modulation pair at 2.25 Hz (|mu| 0.990 -> 0.992-0.996). This benchmark follows the pair and
protocol (ii) up from 2.5 Hz (60 s hold, 0.05 Hz per 15 s, u_amp = 5 mm, the light rod) in the reduced model
with the flare and each fitted exit, nothing fitted to an edge:

* ``drag``: the fitted velocity term alone (no ripple);
* ``ripple and drag``: the whole fitted exit (the ripple at the fit's own phase psi);
* for the baseline fit, the drag's terms one at a time and scaled, to say which term moves the edge.

Beside them, the chain's own upper edges at the same numerics (``bench_edge_convergence.txt``,
``bench_edge_hinge_phase.txt``). The fits are read from ``benchmarks/results/bench_dynamic_detent_exit``
(run ``bench_dynamic_detent.py`` first); the reduced runs take about a minute.

Run: ``python benchmarks/bench_exit_drag.py``; output benchmarks/bench_exit_drag.txt.
"""
import dataclasses
import statistics
from pathlib import Path

from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import run_or_read
from reduced.flare import Flare
from reduced.floquet import floquet_scan, neimark_sacker_status
from reduced.parameters import ParameterError
from reduced.sweep import frequency_grid, frequency_protocol

from bench_dynamic_detent import EXIT_RUNS, detent_from, exit_tasks
from bench_edge_convergence import LIGHT, PROTOCOL
from bench_edge_hinge_phase import pooled

HERE = Path(__file__).resolve().parent


def edge(engine) -> tuple:
    r = frequency_protocol(LIGHT, PROTOCOL["freq_stop"], freq_step=PROTOCOL["freq_step"],
                           step_seconds=PROTOCOL["step_seconds"], hold_seconds=PROTOCOL["hold_seconds"],
                           initial=OrbitStart(), progress=False, engine=engine)
    return r.outcome, r.critical_value


def ns_point(detent, flare=Flare()) -> str:
    """The modulation pair's crossing [Hz] along 2.0-4.0 Hz, or where the scan ended without one (the
    settling run lost the rod, or Newton failed: past the crossing of a noisy torus)."""
    grid = frequency_grid(2.0, 4.0, 0.05)
    ns, how = neimark_sacker_status(floquet_scan(LIGHT, grid, flare=flare, detent=detent), grid)
    return f"{ns:.2f}" if ns is not None else how


def main() -> list:
    res = run_or_read(exit_tasks(), HERE / "results" / "bench_dynamic_detent_exit", report_only=True).outcomes
    fits = {n: res[f"exit-{n}"].value["fit"] for n in EXIT_RUNS
            if f"exit-{n}" in res and res[f"exit-{n}"].status == "done" and res[f"exit-{n}"].value["fit"]}
    lines = ["light rod, u_amp = 5 mm; reduced model with the flare (R 0.6 m) and the exit fitted on the chain at "
             "2.25 Hz; protocol (ii) up from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s)",
             "| reduced model | drag [N s/m] | drag_theta2 [N s/m] | Neimark-Sacker [Hz] | outcome | edge [Hz] |",
             "|---|---|---|---|---|---|"]

    def row(label, det):
        try:
            ns = ns_point(det)
        except ParameterError as e:
            ns = f"Newton failed ({e})"
        out, f = edge(ReducedEngine(flare=Flare(), detent=det))
        d0 = 0.0 if det is None else det.drag
        d2 = 0.0 if det is None else det.drag_theta2
        lines.append(f"| {label} | {d0:.3f} | {d2:+.3f} | {ns} | {out} | {f} |")
        print(lines[-1], flush=True)

    out, f = edge(ReducedEngine())
    lines.append(f"| paper's model (sharp exit) | 0 | 0 | {ns_point(None, flare=None)} | {out} | {f} |")
    row("flare alone", None)
    for name, fit in fits.items():
        det = detent_from(fit)
        row(f"drag of the {EXIT_RUNS[name][0]} exit", dataclasses.replace(det, scale=0.0))
        row(f"ripple and drag of the {EXIT_RUNS[name][0]} exit", det)
    if "tc2e-4" in fits:
        base = dataclasses.replace(detent_from(fits["tc2e-4"]), scale=0.0)
        row("baseline: drag's constant term only", dataclasses.replace(base, drag_theta2=0.0))
        row("baseline: drag's theta_L^2 term only", dataclasses.replace(base, drag=0.0))
        for s in (0.5, 1.5):
            row(f"baseline drag x {s:g}", dataclasses.replace(base, drag=s * base.drag, drag_theta2=s * base.drag_theta2))
    def chain(case):
        v = [x for x in pooled(case) if x is not None]
        return f"{', '.join(f'{x:.2f}' for x in v)} Hz (median {statistics.median(v):.3f} Hz)" if v else "not run"
    lines.append("chain, 5 mm band, h = 5e-5 s, contact time constant 2e-4 s (the baseline fit's numerics): "
                 + chain("graded2_h5e-5"))
    lines.append("chain, 5 mm band, h = 1e-4 s: " + chain("graded2") + "; 10 mm uniform, h = 1e-4 s: " + chain("uniform")
                 + " (starts and hinge phases, bench_edge_hinge_phase.txt)")
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_exit_drag.txt").write_text("\n".join(out) + "\n")
