"""The light rod's upper island edge at ds = 5 mm where the rod passes the exit, from the graded chain.

Protocol (ii) up (60 s hold at 2.5 Hz, then +0.05 Hz every 15 s; paper's protocol), u_amp = 5 mm, light rod
(m_L = 0.195 kg, gamma L = 0.002 kg), four members from the reduced orbit perturbed by k nm in x_tip
(k = 0..3), h = 1e-4 s, oscillator drive; the graded chain N = 80 with fine_factor 2 over the band of
ell that the protocol sweeps (ell_c ~ f^(-2/3): 0.44 m at 2.5 Hz to ~0.37 m at 3.3 Hz, +- the orbit's
excursion). For comparison, the same protocol and members on the uniform N = 80 chain gave injection at
2.85, 2.90, 2.90, 2.95 Hz (docs/crosscheck_default, servo drive) and the reduced model 3.65 Hz.

Run: ``python benchmarks/bench_edges_graded.py [--jobs 2] [--band LO,HI] [--n 4]``; output:
benchmarks/bench_edges_graded.txt (a resumable store in results/bench_edges_graded/).
"""
import argparse
import os
import sys

import numpy as np

from reduced import get_preset
from reduced.engine import OrbitStart
from reduced.execution import Task, run_tasks

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.5)
PROTOCOL = dict(freq_stop=4.0, freq_step=0.05, step_seconds=15.0, hold_seconds=60.0)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--band", default="0.32,0.50")
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--n-segments", type=int, default=80)
    ap.add_argument("--uniform", action="store_true", help="no band: the uniform chain")
    a = ap.parse_args(argv)
    from mjsim.builder import ModelSettings
    from mjsim.engine import MujocoEngine
    band = None if a.uniform else tuple(float(x) for x in a.band.split(","))
    eng = MujocoEngine(settings=ModelSettings(n_segments=a.n_segments, fine_band=band))
    tasks = [Task(f"up-k{k}", "reduced.tasks:protocol",
                  dict(engine=eng, params=LIGHT, kind="frequency", start=OrbitStart(tip_offset=k * 1e-9),
                       label="light up graded", **PROTOCOL)) for k in range(a.n)]
    name = "uniform" if a.uniform else "graded"
    store = os.path.join("results", f"bench_edges_{name}_N{a.n_segments}")
    outs = run_tasks(tasks, store, jobs=a.jobs, progress=True, desc=f"up edge, {name}")
    lines = [f"light rod, protocol (ii) up from 2.5 Hz (60 s hold, 0.05 Hz per 15 s), u_amp = 5 mm, h = 1e-4 s, "
             f"oscillator drive; chain N = {a.n_segments}"
             + ("" if band is None else f", graded: ds / 2 = {0.4 / a.n_segments * 1e3:.1f} mm for ell in "
                                        f"{band[0]}-{band[1]} m"),
             "| member (x_tip + k nm) | outcome | injected at [Hz] | last sustained [Hz] | t_end [s] |",
             "|---|---|---|---|---|"]
    crit = []
    for t in tasks:
        o = outs[t.key]
        if o.status != "done":
            lines.append(f"| {t.key} | failed: {o.error} | | | |")
            continue
        r = o.value["row"]
        if r["freq_critical"] is not None:
            crit.append(r["freq_critical"])
        lines.append(f"| {t.key} | {r['outcome']} | {r['freq_critical']} | {r['last_sustained_value']} | "
                     f"{r['t_end']:.1f} |")
    if crit:
        lines.append(f"upper edge: median {np.median(crit):.3f} Hz, min-max {min(crit):.2f}-{max(crit):.2f} Hz "
                     f"over {len(crit)} members (uniform N = 80 with the servo drive, docs/crosscheck_default: median 2.90, 2.85-2.95; reduced 3.65)")
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    lines = main()
    if "--n" not in sys.argv:
        from pathlib import Path
        tag = "uniform" if "--uniform" in sys.argv else "graded"
        Path(__file__).with_name(f"bench_edges_{tag}.txt").write_text("\n".join(lines) + "\n")
