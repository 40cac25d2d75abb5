"""How wide the orbit is along protocol (ii) up, in both engines: the step's ell range before the upper edge.

For each chain case of ``bench_edge_convergence.py`` whose store is present, and for the reduced model
from the same 2.5 Hz orbit (plain, with the flare, and with the flare and the pulled drag laws of
``bench_pull_through_contacts.txt``), the width ell_max - ell_min over the last 10 periods of each step
(the protocol's own step statistics) at 2.50 / 2.75 / 3.00 Hz, and the last sustained step (its frequency,
width and ell_min) before the run ended. A periodic orbit's width is its 2f axial oscillation (11.5 mm for
the reduced model at 2.5 Hz); anything wider is the slow modulation (a torus).

Run: ``python benchmarks/bench_edge_widths.py`` (reads the stores, runs only the reduced model, ~1 min);
output benchmarks/bench_edge_widths.txt.
"""
import statistics
from pathlib import Path

from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import run_or_read
from reduced.flare import Flare
from reduced.sweep import end_of, frequency_protocol

from bench_edge_convergence import CASES, LIGHT, PROTOCOL, tasks_for
from bench_pull_through import pulled_laws

HERE = Path(__file__).resolve().parent
AT = (2.5, 2.75, 3.0)
#: the contacts whose pulled drag law (bench_pull_through_contacts.txt) the reduced model runs with
LAW_CONTACTS = ("tc2e-4", "tc5e-5 h2.5e-5")


def describe(steps: list, row: dict) -> str:
    """'w(2.50) | w(2.75) | w(3.00) | last sustained: f, width, ell_min | end' for one run [mm, Hz, m]."""
    by = {round(s["value"], 3): s for s in steps}
    w = [f"{1e3 * (by[f]['ell_max'] - by[f]['ell_min']):.0f}" if f in by and by[f]["outcome"] == "sustained"
         else "-" for f in AT]
    held = [s for s in steps if s["outcome"] == "sustained"]
    end = row["outcome"] if row["outcome"] == "sustained" else f"{row['outcome']} at {end_of(row):.2f}"
    if not held:
        return " | ".join(w) + f" | lost in the hold | {end} |"
    last = held[-1]
    return (" | ".join(w) + f" | {last['value']:.2f}: {1e3 * (last['ell_max'] - last['ell_min']):.0f} mm, "
            f"ell_min {last['ell_min']:.3f} m | {end} |")


def reduced_rows() -> list:
    engines = {"reduced (paper's model)": ReducedEngine(), "reduced + flare": ReducedEngine(flare=Flare())}
    laws = pulled_laws()
    for name in LAW_CONTACTS:
        engines[f"reduced + flare + pulled drag ({name})"] = ReducedEngine(flare=Flare(), detent=laws[name].detent())
    out = []
    for name, eng in engines.items():
        r = frequency_protocol(LIGHT, PROTOCOL["freq_stop"], freq_step=PROTOCOL["freq_step"],
                               step_seconds=PROTOCOL["step_seconds"], hold_seconds=PROTOCOL["hold_seconds"],
                               initial=OrbitStart(), progress=False, engine=eng)
        out.append(f"| {name} | | " + describe(r.steps, r.summary()))
        print(out[-1], flush=True)
    return out


def main() -> list:
    lines = ["light rod, protocol (ii) up from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s), u_amp = 5 mm; width = "
             "ell_max - ell_min over the last 10 periods of a step [mm]",
             "| run | member | width at 2.50 Hz | 2.75 Hz | 3.00 Hz | last sustained step: f [Hz], width, ell_min | "
             "end |", "|---|---|---|---|---|---|---|"]
    lines += reduced_rows()
    widths = {f: [] for f in AT}
    for case in CASES:
        store = HERE / "results" / CASES[case][2]
        if not (store / "tasks").is_dir():
            continue
        tasks = tasks_for(case, 8)
        outs = run_or_read(tasks, store, report_only=True).outcomes
        for t in tasks:
            o = outs.get(t.key)
            if o is None or o.status != "done":
                continue
            lines.append(f"| chain {case} | {t.key} | " + describe(o.value["steps"], o.value["row"]))
            by = {round(s["value"], 3): s for s in o.value["steps"]}
            for f in AT:
                if f in by and by[f]["outcome"] == "sustained":
                    widths[f].append(1e3 * (by[f]["ell_max"] - by[f]["ell_min"]))
            print(lines[-1], flush=True)
    lines.append("chain members pooled over the cases above, median (min-max) width [mm]: " + "; ".join(
        f"{f:.2f} Hz {statistics.median(w):.0f} ({min(w):.0f}-{max(w):.0f}, {len(w)} members)"
        for f, w in widths.items() if w))
    lines.append("chain cases whose store is not present here are left out (the stores are not committed)")
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_edge_widths.txt").write_text("\n".join(out) + "\n")
