"""The light rod's lower island edge in the chain against ds, beside the reduced model's extensions.

Protocol (ii) down (60 s hold at 2.5 Hz, then -0.05 Hz every 15 s; the paper's protocol), u_amp = 5 mm, light
rod (m_L = 0.195 kg, gamma L = 0.002 kg), members from the reduced orbit perturbed by k nm in x_tip, oscillator
drive, contact time constant 2e-4 s. Going down, ell grows from 0.43 m at 2.5 Hz to about 0.65 m near 1.3 Hz, so the graded
case cuts the rod that passes the exit over ell in 0.36-0.72 m (``ModelSettings.fine_band``) twice finer:

==============  ============  ==================  ========
case            ds at exit    fine band [m]       h [s]
==============  ============  ==================  ========
uniform         10 mm         none (N = 80 grid)  1e-4
graded2         5 mm          0.36-0.72           1e-4
graded2_h5e-5   5 mm          0.36-0.72           5e-5
==============  ============  ==================  ========

Beside them, the reduced model from the same start: the paper's model, with the guide's flare
(``reduced.flare``), and with the flare and the chain's exit drag fitted at 2.25 Hz on the 5 mm chain at
h = 5e-5 s (d0 = 0.100, d2 = -0.367 N s/m; ``benchmarks/bench_exit_drag.txt``), the paper's model with the
chain's measured extra dissipation as tip damping (zeta + 0.00058 and + 0.00092, the dissipation audit at 1.5
and 2.5 Hz), and with zeta + 0.002 (the tip damping that would move its lower edge onto the chain's single run at 1.45 Hz,
``benchmarks/bench_detent.txt``).

Run: ``python benchmarks/bench_lower_edge.py [--cases a,b] [--members K] [--jobs 2] [--report-only]`` (2 members
by default; the h = 5e-5 s case was run with ``--members 1``);
output benchmarks/bench_lower_edge.txt (resumable stores in benchmarks/results/).
"""
import argparse
import statistics
from pathlib import Path

from reduced.detent import Detent
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, run_or_read
from reduced.flare import Flare
from reduced.sweep import frequency_protocol

from bench_edge_convergence import LIGHT

PROTOCOL = dict(freq_stop=0.8, freq_step=0.05, step_seconds=15.0, hold_seconds=60.0)
HERE = Path(__file__).resolve().parent
#: case -> (ds at the exit [m], ModelSettings keywords, store name)
CASES = {
    "graded2": (0.005, {"fine_band": (0.36, 0.72)}, "bench_lower_edge_graded2"),
    "uniform": (0.01, {}, "bench_lower_edge_uniform"),
    "graded2_h5e-5": (0.005, {"fine_band": (0.36, 0.72), "timestep": 5e-5}, "bench_lower_edge_graded2_h5e-5"),
}
#: the chain's extra dissipation beyond the tip damper as tip damping (zeta_extra, mjsim.energy; README) at 1.5 and
#: 2.5 Hz: the lowest audited frequency and the protocol's start
AUDIT = ((0.00058, 1.5), (0.00092, 2.5))
#: the chain's exit drag at the baseline numerics, fitted at 2.25 Hz (bench_exit_drag.txt)
BASELINE_DRAG = Detent(scale=0.0, drag=0.100, drag_theta2=-0.367)


def engine(case: str):
    from mjsim.builder import ModelSettings
    from mjsim.engine import MujocoEngine
    return MujocoEngine(settings=ModelSettings(n_segments=80, **CASES[case][1]))


def tasks_for(case: str, members: int) -> list:
    eng = engine(case)
    return [Task(f"down-k{k}", "reduced.tasks:protocol",
                 dict(engine=eng, params=LIGHT, kind="frequency", start=OrbitStart(tip_offset=k * 1e-9),
                      label=f"light down {case}", **PROTOCOL))
            for k in range(members)]


def reduced_rows() -> list:
    out = []
    for label, eng, p in (("paper's model", ReducedEngine(), LIGHT),
                          ("with the flare", ReducedEngine(flare=Flare()), LIGHT),
                          ("with the flare and the chain's exit drag", ReducedEngine(flare=Flare(), detent=BASELINE_DRAG), LIGHT),
                          *((f"paper's model, zeta + {dz:g} (the chain's audit at {f:g} Hz)", ReducedEngine(),
                             LIGHT.replace(zeta=LIGHT.zeta + dz)) for dz, f in AUDIT),
                          ("paper's model, zeta + 0.002", ReducedEngine(), LIGHT.replace(zeta=LIGHT.zeta + 0.002))):
        kw = dict(PROTOCOL)
        r = frequency_protocol(p, kw.pop("freq_stop"), engine=eng, initial=OrbitStart(), progress=False, **kw)
        out.append(f"| reduced, {label} | | | 1 | {r.critical_value} ({r.outcome}) | |")
    return out


def lost(rows) -> str:
    return ", ".join(f"{r['freq_critical']} ({r['outcome']})" for r in rows) or "-"


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--members", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="run nothing: tabulate what the stores hold")
    a = ap.parse_args(argv)
    lines = ["light rod, protocol (ii) down from the 2.5 Hz orbit (60 s hold, -0.05 Hz per 15 s), u_amp = 5 mm, "
             "oscillator drive, contact time constant 2e-4 s, N = 80 grid; chain members start k nm apart in x_tip",
             "| engine | ds at exit | h [s] | members | lost at [Hz] (outcome) | median [Hz] |",
             "|---|---|---|---|---|---|"]
    for case in [c.strip() for c in a.cases.split(",") if c.strip()]:
        ds, kw, store_name = CASES[case]
        tasks = tasks_for(case, a.members)
        outs = run_or_read(tasks, HERE / "results" / store_name, report_only=a.report_only, jobs=a.jobs,
                           progress=True, desc=f"down edge, {case}").outcomes
        done = [outs[t.key].value["row"] for t in tasks if t.key in outs and outs[t.key].status == "done"]
        crit = [r["freq_critical"] for r in done if r["freq_critical"] is not None]
        med = f"{statistics.median(crit):.3f}" if crit else "-"
        lines.append(f"| chain, {case} | {ds * 1e3:g} mm | {kw.get('timestep', 1e-4):g} | {len(done)} | "
                     f"{lost(done)} | {med} |")
        print(lines[-1], flush=True)
    lines += reduced_rows()
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_lower_edge.txt").write_text("\n".join(out) + "\n")
