"""The 303 g tip's island edges at the converged numerics, as distributions over members (issue 9).

The lumping study's edge run (``docs/studies/lumping_edges``: m_L = 303 g, protocol (ii) from 2.3 Hz) ran the
chain at N = 80, h = 1e-4 s with one member per rod mass. ``bench_lower_edge_cause`` reran its lower edge at
the cross-check's converged numerics (5 mm where the rod passes the exit, h = 5e-5 s) with one member each:
1.10 Hz at gamma L = 2 g and 1.30 Hz at 134 g. This benchmark runs K members 1e-9 m apart per case (gamma L = 2,
67 and 134 g; 67 g is the lumping grid's own chain edge row, 1.40 / 3.20 Hz at N = 80) and
direction, the chain from mass-continuation states (none is needed at 2 g), and sets them beside the
reduced model's rules, each with the chain's damper (m_L + gamma L) and with its own.

Run: ``python benchmarks/bench_heavy_tip_edges.py [--cases a,b] [--down K] [--up K] [--jobs 1] [--report-only]``;
output benchmarks/bench_heavy_tip_edges.txt (resumable stores in benchmarks/results/). Each case's members run
in its own store, so two processes (one case each, ``--jobs 1``) keep both cores busy.
"""
import argparse
import statistics

from bench_lower_edge_cause import (CASES, DOWN, HERE, PROTOCOL, RULES, UP, engine, loss_length, member_records,
                                    reduced_run)
from reduced.engine import MassContinuationStart

HEAVY = ("heavy_tip_light_rod", "heavy_tip_real_rod", "heavy_tip_heavy_rod")
DIRECTIONS = {"down": DOWN, "up": UP}


def store(case: str, direction: str):
    return HERE / "results" / f"bench_heavy_tip_edges_{case}_{direction}"


def run_chain(case: str, direction: str, members: int, jobs: int) -> None:
    from reduced.ensemble import protocol_ensemble
    p, numerics, _ = CASES[case]
    protocol_ensemble(engine(numerics), p, "frequency", MassContinuationStart(), members, store(case, direction),
                      jobs=jobs, progress=True, freq_stop=DIRECTIONS[direction], **PROTOCOL)


def chain_cell(case: str, direction: str) -> str:
    recs = member_records(store(case, direction))
    done = [r for r in recs if r["status"] == "done"]
    if not done:
        return "not run"
    rows = [r["value"]["row"] for r in done]
    crit = [r["freq_critical"] for r in rows if r["freq_critical"] is not None]
    txt = ", ".join(f"{r['freq_critical']} ({r['outcome']})" for r in rows)
    if crit:
        txt += f"; median {statistics.median(crit):.3f}, n = {len(crit)}"
    if direction == "down":
        txt += "; loss length " + ", ".join(f"{loss_length(r['value']['steps']):.3f}" for r in done) + " m"
    failed = len(recs) - len(done)
    return txt + (f"; {failed} failed" if failed else "")


def rule_cells(case: str) -> list:
    from reduced.floquet import orbit_fold
    p = CASES[case][0]
    out = []
    for rule in RULES:
        cells = []
        for damper in ("paper", "rule"):
            q = p.replace(lumping=rule, damper_mass=damper, u_amp=0.005)
            (fd, _, ell), (fu, _, _) = reduced_run(q, DOWN), reduced_run(q, UP)
            end = orbit_fold(q, 0.3)
            cells.append(f"{fd} / {fu} ({ell:.3f} m); branch end {end.freq:.3f} Hz ({end.end}, {end.ell_mean:.3f} m)")
        out.append(f"| {case} | {rule} | {cells[0]} | {cells[1]} |")
        print(out[-1], flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default=",".join(HEAVY), help=f"of {HEAVY}")
    ap.add_argument("--down", type=int, default=3, help="members going down")
    ap.add_argument("--up", type=int, default=2, help="members going up")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--report-only", action="store_true", help="run no chain: tabulate what the stores hold")
    a = ap.parse_args(argv)
    cases = [c.strip() for c in a.cases.split(",") if c.strip()]
    if not a.report_only:
        for case in cases:
            for direction, k in (("down", a.down), ("up", a.up)):
                if k:
                    run_chain(case, direction, k, a.jobs)
    lines = ["m_L = 303 g, u_amp = 5 mm, protocol (ii) from 2.3 Hz (60 s hold, 0.05 Hz per 15 s); the chain at the "
             "converged numerics (5 mm at the exit, h = 5e-5 s), members 1e-9 m apart",
             "", "Chain: lost at [Hz] (outcome); at gamma L = 2 g bench_lower_edge_cause.txt has one earlier member at "
             "these numerics (down 1.10 Hz)", "| case | down | up |", "|---|---|---|"]
    lines += [f"| {case} | {chain_cell(case, 'down')} | {chain_cell(case, 'up')} |" for case in HEAVY]
    lines += ["", "Reduced model, from each rule's own orbit at 2.3 Hz: down / up [Hz] (loss length going down); the "
              "orbit's branch end going down (reduced.floquet.orbit_fold: fold or rod end, its mean ell)",
              "| case | rule | chain's damper (m_L + gamma L) | rule's own damper |", "|---|---|---|---|"]
    for case in HEAVY:
        lines += rule_cells(case)
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_heavy_tip_edges.txt").write_text("\n".join(out) + "\n")
