"""The light rod's upper island edge over the chain's hinge phase, beside its spread over rounding-level starts.

Protocol (ii) up (60 s hold at 2.5 Hz, then +0.05 Hz every 15 s), u_amp = 5 mm, light rod (m_L = 0.195 kg,
gamma L = 0.002 kg), oscillator drive, N = 80 grid with the 5 mm band of ``bench_edge_convergence.py``
(``graded2``: fine_band 0.32-0.50 m, h = 1e-4 s, guide contact time constant 2e-4 s). Member sigma = j/4
runs the chain with its hinges moved sigma of a 5 mm cell toward the tip
(``ModelSettings.hinge_shift``; L, the mass and the start unchanged), all from the unperturbed 2.5 Hz
reduced orbit. Beside them, ``bench_edges_graded.py``'s members of the same case, whose starts differ by
k nm in x_tip (read from its store; they ran on the code of 2026-12-16), give the rounding-level spread.

Why: the chain's slow modulation mode, which sets this edge, moves with the hinge phase by more than the
reduced model's margin (|mu| 0.980-1.007 over quarter-cell shifts at 2.25 Hz,
``bench_dynamic_detent.txt``), and during the protocol the orbit's centre moves about a cell per 0.05 Hz
step.

Run: ``python benchmarks/bench_edge_hinge_phase.py [--jobs 2] [--report-only]``; output
benchmarks/bench_edge_hinge_phase.txt (resumable store benchmarks/results/bench_edge_hinge_phase).
"""
import argparse
import statistics
from pathlib import Path

from reduced.engine import OrbitStart
from reduced.execution import Task, run_or_read

from bench_edge_convergence import LIGHT, PROTOCOL, engine as convergence_engine, tasks_for

HERE = Path(__file__).resolve().parent
CASE = "graded2"
SHIFTS = (0, 1, 2, 3)       # sigma = j / 4
STORE = HERE / "results" / "bench_edge_hinge_phase"
START_STORE = HERE / "results" / "bench_edges_graded_N80"


def shift_tasks() -> list:
    eng = convergence_engine(CASE)
    return [Task(f"up-s{j}", "reduced.tasks:protocol",
                 dict(engine=eng.with_hinge_shift(j / 4), params=LIGHT, kind="frequency", start=OrbitStart(),
                      label="light up graded", **PROTOCOL))
            for j in SHIFTS]


def _edges(outs, tasks) -> list:
    return [(t.key, outs[t.key].value["row"]) for t in tasks if t.key in outs and outs[t.key].status == "done"]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="run nothing: tabulate what the stores hold")
    a = ap.parse_args(argv)
    starts = tasks_for(CASE, 4)
    start_rows = _edges(run_or_read(starts, START_STORE, report_only=True).outcomes, starts)
    shifted = shift_tasks()
    shift_rows = _edges(run_or_read(shifted, STORE, report_only=a.report_only, jobs=a.jobs, progress=True,
                                    desc="up edge over hinge phase").outcomes, shifted)
    lines = ["light rod, protocol (ii) up from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s), u_amp = 5 mm, "
             "oscillator drive, N = 80 grid, ds = 5 mm for ell in 0.32-0.5 m, h = 1e-4 s, contact time constant 2e-4 s",
             "| member | hinge shift [cell] | start | outcome | injected at [Hz] | t_end [s] |",
             "|---|---|---|---|---|---|"]
    by_shift = {}
    for key, r in start_rows:
        k = int(key.split("k")[-1])
        lines.append(f"| {key} | 0 | orbit + {k} nm | {r['outcome']} | {r['freq_critical']:.2f} | {r['t_end']:.1f} |")
    for key, r in shift_rows:
        j = int(key.split("s")[-1])
        by_shift[j] = r
        lines.append(f"| {key} | {j}/4 | orbit | {r['outcome']} | {r['freq_critical']:.2f} | {r['t_end']:.1f} |")

    def dist(rows):
        v = [r["freq_critical"] for r in rows if r is not None and r["freq_critical"] is not None]
        return (f"median {statistics.median(v):.3f} Hz, min-max {min(v):.2f}-{max(v):.2f} Hz over {len(v)}"
                if v else "no members")
    lines.append("over rounding-level starts (hinge shift 0): " + dist([r for _, r in start_rows]))
    lines.append("over hinge phase (start unperturbed): " + dist([by_shift[j] for j in sorted(by_shift)]))
    lines.append("reduced model from the same start: 3.65 Hz (bench_edge_convergence.txt)")
    missing = [t.key for t in shifted if t.key not in dict(shift_rows)]
    if missing:
        lines.append("still to run: " + ", ".join(missing))
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_edge_hinge_phase.txt").write_text("\n".join(out) + "\n")
