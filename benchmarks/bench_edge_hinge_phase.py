"""The light rod's upper island edge over the chain's hinge phase, beside its spread over rounding-level starts.

Protocol (ii) up (60 s hold at 2.5 Hz, then +0.05 Hz every 15 s), u_amp = 5 mm, light rod (m_L = 0.195 kg,
gamma L = 0.002 kg), oscillator drive, h = 1e-4 s, guide contact time constant 2e-4 s, N = 80 grid, in two
cases of ``bench_edge_convergence.py``: ``graded2`` (ds = 5 mm for ell in 0.32-0.50 m) at 8 hinge phases
and ``uniform`` (ds = 10 mm) at 4, and ``graded2_h5e-5`` (the same band at h = 5e-5 s) at shifts 1/4 and
1/2 beside its two start members. Member sigma runs the chain with its hinges moved sigma of the exit's
cell toward the tip (``ModelSettings.hinge_shift``; L, the mass and the start unchanged), all from the
unperturbed 2.5 Hz reduced orbit. Beside them, ``bench_edge_convergence``'s members of the unshifted chain,
whose starts differ by k nm in x_tip, give the rounding-level spread (read from its stores; they ran on
the code of 2026-12-16, and today's sigma = 0 member reproduces its k = 0 member's t_end bit for bit).

Why: the chain's slow modulation mode, which sets this edge, moves with the hinge phase by more than the
reduced model's margin (|mu| 0.980-1.007 over quarter-cell shifts at 2.25 Hz,
``bench_dynamic_detent.txt``), and during the protocol the orbit's centre moves about a cell per 0.05 Hz
step.

Run: ``python benchmarks/bench_edge_hinge_phase.py [--cases uniform,graded2] [--jobs 2] [--report-only]``;
output benchmarks/bench_edge_hinge_phase.txt and .png (resumable stores in benchmarks/results/).
"""
import argparse
import statistics
from pathlib import Path

from reduced.engine import OrbitStart
from reduced.execution import Task, run_or_read

from bench_edge_convergence import CASES as CONVERGENCE_CASES, LIGHT, PROTOCOL, engine as convergence_engine, tasks_for

HERE = Path(__file__).resolve().parent
REDUCED_EDGE = 3.65          # [Hz]: the paper's model from the same start (bench_edge_convergence.txt)
#: case -> (store, [(task key, hinge shift sigma)]), in the order they run
CASES = {
    "graded2": ("bench_edge_hinge_phase",
                [(f"up-s{j}", j / 4) for j in range(4)] + [(f"up-s{j}o8", j / 8) for j in (1, 3, 5, 7)]),
    "uniform": ("bench_edge_hinge_phase_uniform", [(f"up-s{j}", j / 4) for j in range(4)]),
    # the 5 mm band at h = 5e-5 s (sigma = 0 is the start ensemble's k = 0 member)
    "graded2_h5e-5": ("bench_edge_hinge_phase_h5e-5", [(f"up-s{j}", j / 4) for j in (1, 2)]),
}


def shift_tasks(case: str) -> list:
    eng = convergence_engine(case)
    return [Task(key, "reduced.tasks:protocol",
                 dict(engine=eng.with_hinge_shift(sigma), params=LIGHT, kind="frequency", start=OrbitStart(),
                      label="light up graded", **PROTOCOL))
            for key, sigma in CASES[case][1]]




def _rows(outs, tasks) -> dict:
    return {t.key: outs[t.key].value["row"] for t in tasks if t.key in outs and outs[t.key].status == "done"}


#: start members stored per case (bench_edge_convergence ran 2 at h = 5e-5 s)
START_MEMBERS = {"graded2": 4, "uniform": 4, "graded2_h5e-5": 2}


def case_rows(case: str) -> tuple:
    """(start members' rows, hinge-shift members' rows, shift tasks not yet stored) of ``case``, read from
    the stores: {key: protocol row}."""
    starts, tasks = tasks_for(case, START_MEMBERS[case]), shift_tasks(case)
    srows = _rows(run_or_read(starts, HERE / "results" / CONVERGENCE_CASES[case][2], report_only=True).outcomes,
                  starts)
    hrows = _rows(run_or_read(tasks, HERE / "results" / CASES[case][0], report_only=True).outcomes, tasks)
    return srows, hrows, [t.key for t in tasks if t.key not in hrows]


def pooled(case: str) -> list:
    """f_cr [Hz] of every distinct member of ``case`` (up-s0 is up-k0's run)."""
    srows, hrows, _ = case_rows(case)
    return [r["freq_critical"] for r in srows.values()] + [r["freq_critical"] for k, r in hrows.items() if k != "up-s0"]


def _dist(v) -> str:
    v = [x for x in v if x is not None]
    return (f"median {statistics.median(v):.3f} Hz, min-max {min(v):.2f}-{max(v):.2f} Hz over {len(v)}"
            if v else "no members")


def figure(results: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for (case, (shifts, starts)), color in zip(results.items(), ("tab:blue", "tab:orange", "tab:green")):
        ds = CONVERGENCE_CASES[case][0]
        pts = sorted((s, r["freq_critical"]) for s, r in shifts if r["freq_critical"] is not None)
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", color=color,
                    label=f"{case} (ds = {ds * 1e3:g} mm): over hinge phase")
        fs = [r["freq_critical"] for r in starts if r["freq_critical"] is not None]
        if fs:
            ax.axhspan(min(fs) - 0.005, max(fs) + 0.005, color=color, alpha=0.18,
                       label=f"{case}: over {len(fs)} starts k nm apart (shift 0)")
    ax.axhline(REDUCED_EDGE, color="k", ls="--", lw=1, label="reduced model (paper's), same start")
    ax.set_xlabel("hinge shift σ [cells of the exit's ds]")
    ax.set_ylabel("upper edge: injected at f̄ [Hz]")
    ax.set_xlim(-0.05, 1.0)
    ax.set_title("light rod, protocol (ii) up from 2.5 Hz, ū = 5 mm (h = 1e-4 s unless named)", fontsize=9)
    ax.legend(fontsize=7, loc="center right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="run nothing: tabulate what the stores hold")
    a = ap.parse_args(argv)
    cases = [c.strip() for c in a.cases.split(",") if c.strip()]
    for case in cases:             # run in the order asked
        if not a.report_only:
            run_or_read(shift_tasks(case), HERE / "results" / CASES[case][0], jobs=a.jobs, progress=True,
                        desc=f"up edge over hinge phase, {case}")
    lines = ["light rod, protocol (ii) up from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s), u_amp = 5 mm, "
             "oscillator drive, N = 80 grid, h = 1e-4 s unless the case says 5e-5, contact time constant 2e-4 s",
             "| case | ds at exit | member | hinge shift σ [cell] | start | outcome | injected at [Hz] | t_end [s] |",
             "|---|---|---|---|---|---|---|---|"]
    results, summary = {}, []
    for case in CASES:
        shifts = CASES[case][1]
        ds = CONVERGENCE_CASES[case][0]
        srows, hrows, missing = case_rows(case)
        for key, r in srows.items():
            lines.append(f"| {case} | {ds * 1e3:g} mm | {key} | 0 | orbit + {key.split('k')[-1]} nm | {r['outcome']} | "
                         f"{r['freq_critical']:.2f} | {r['t_end']:.1f} |")
        for key, sigma in sorted(shifts, key=lambda x: x[1]):
            if key in hrows:
                r = hrows[key]
                lines.append(f"| {case} | {ds * 1e3:g} mm | {key} | {sigma:g} | orbit | {r['outcome']} | "
                             f"{r['freq_critical']:.2f} | {r['t_end']:.1f} |")
        results[case] = ([(s, hrows[k]) for k, s in shifts if k in hrows], list(srows.values()))
        summary.append(f"{case} ({ds * 1e3:g} mm): over rounding-level starts (shift 0, orbit + k nm): "
                       + _dist([r["freq_critical"] for r in srows.values()])
                       + "; over hinge phase (start unperturbed): " + _dist([r["freq_critical"] for r in hrows.values()]))
        summary.append(f"{case}: pooled, every distinct member: " + _dist(pooled(case)))
        if missing:
            summary.append(f"{case}: still to run: " + ", ".join(missing))
    lines += summary
    lines.append(f"reduced model (the paper's) from the same start: {REDUCED_EDGE} Hz (bench_edge_convergence.txt)")
    figure(results, HERE / "bench_edge_hinge_phase.png")
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_edge_hinge_phase.txt").write_text("\n".join(out) + "\n")
