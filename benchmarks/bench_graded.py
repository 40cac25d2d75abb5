"""The graded chain (fine segments only over the rod that passes the exit) against uniform chains.

Light rod (m_L = 0.195 kg, gamma L = 0.002 kg, u_amp = 5 mm, 2.5 Hz, zeta = 0.005), 40 s from the reduced
orbit, h = 1e-4 s, oscillator drive: uniform N = 80 (ds = 10 mm), uniform N = 160 (5 mm), and the graded
N = 80 chain with fine_factor 2 (5 mm) over the band of ell = the reduced orbit's range +- 4 cm. The
observables that tell the discretizations apart are the cycle-to-cycle scatter (the spread of the
stroboscopic samples ell(k/f), which the node-by-node release at the exit sets: NOTES, 0.15 at N = 80,
0.02 at N = 160) and the ell range; ell_mean barely moves with ds. Cost: CPU s per simulated s of the
stepping. The three runs go to 2 worker processes (the first two in parallel), so costs are per core
under the load of the other worker.

Run: ``python benchmarks/bench_graded.py [seconds]``; output: benchmarks/bench_graded.txt.
"""
import math
import os
import sys
import tempfile
import time

import numpy as np

from reduced import get_preset
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, run_tasks

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.5)
SKIP = 5.0       # [s] start transient left out of the statistics
MARGIN = 0.04    # [m] band margin around the reduced orbit's ell range


def stats(t, ell, freq, t_skip=SKIP):
    w = t >= t_skip
    k = np.round(t * freq)
    strobe = w & (np.abs(t * freq - k) < 1e-6)
    s = ell[strobe]
    return {"ell_mean": float(ell[w].mean()), "ell_min": float(ell[w].min()), "ell_max": float(ell[w].max()),
            "strobe_spread": float((s.max() - s.min()) / s.mean()) if s.size > 1 else math.nan}


def run_case(n_segments: int, fine_band=None, fine_factor: int = 2, seconds: float = 40.0) -> dict:
    from mjsim.builder import ModelSettings
    from mjsim.engine import MujocoEngine
    st = ModelSettings(n_segments=n_segments, fine_band=None if fine_band is None else tuple(fine_band),
                       fine_factor=fine_factor)
    marks = []
    r = MujocoEngine(settings=st).run(LIGHT, seconds, OrbitStart(),
                                      sample_callback=lambda sim: marks.append((time.process_time(), sim.d.time)))
    t = r.t - r.t[0]
    out = {"n_segments": n_segments, "fine_band": fine_band, "outcome": r.outcome, "t_up": float(t[-1]),
           "cpu_per_sim": (marks[-1][0] - marks[0][0]) / (marks[-1][1] - marks[0][1]),
           "n_dof": None, "outside_band_fraction": r.metadata.get("outside_band_fraction")}
    out.update(stats(t, r.ell, LIGHT.freq))
    return out


def main(seconds=40.0):
    red = ReducedEngine().run(LIGHT, 300.0, OrbitStart())
    w = red.t > red.t[-1] - 40.0
    lo, hi = float(red.ell[w].min()), float(red.ell[w].max())
    ell_red = float(red.ell[w].mean())
    band = (round(lo - MARGIN, 3), round(hi + MARGIN, 3))
    tasks = [Task("uniform-80", "bench_graded:run_case", {"n_segments": 80, "seconds": seconds}),
             Task("uniform-160", "bench_graded:run_case", {"n_segments": 160, "seconds": seconds}),
             Task("graded-80x2", "bench_graded:run_case", {"n_segments": 80, "fine_band": list(band),
                                                           "seconds": seconds})]
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    outs = run_tasks(tasks, tempfile.mkdtemp(prefix="bench_graded_"), jobs=2, progress=True, desc="chains")
    lines = [f"light rod, 2.5 Hz, {seconds:g} s from the reduced orbit, h = 1e-4 s, oscillator drive; statistics after "
             f"{SKIP:g} s; reduced ell_mean {ell_red:.5f} m, range {lo:.4f}-{hi:.4f} m; graded band ell in "
             f"{band[0]}-{band[1]} m (orbit range +- {MARGIN} m)",
             "| chain | outcome | t up [s] | ell_mean [m] | vs reduced | ell range [m] | strobe spread | "
             "exit outside band | CPU s / sim s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for t in tasks:
        o = outs[t.key]
        if o.status != "done":
            lines.append(f"| {t.key} | failed: {o.error} | | | | | | | |")
            continue
        v = o.value
        ob = "" if v["outside_band_fraction"] is None else f"{100 * v['outside_band_fraction']:.1f} %"
        lines.append(f"| {t.key} | {v['outcome']} | {v['t_up']:.2f} | {v['ell_mean']:.5f} | "
                     f"{(v['ell_mean'] / ell_red - 1) * 100:+.2f} % | {v['ell_min']:.4f}-{v['ell_max']:.4f} | "
                     f"{v['strobe_spread']:.1e} | {ob} | {v['cpu_per_sim']:.2f} |")
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    secs = float(sys.argv[1]) if len(sys.argv) > 1 else 40.0
    lines = main(secs)
    if secs == 40.0:
        from pathlib import Path
        Path(__file__).with_suffix(".txt").write_text("\n".join(lines) + "\n")
