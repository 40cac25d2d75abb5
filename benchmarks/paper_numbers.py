"""The paper's section-4 thresholds by continuation, and how they move with the numerical choices.

Run:  python benchmarks/paper_numbers.py  (about 2 minutes on one core; output in paper_numbers.txt)

Paper (0.05 Hz steps): System A P->QP at 28.20 Hz, sustained for f > 26.45 Hz (IN); System B
sustained for 1.11 < f < 3.60 Hz and f > 26.35 Hz; B periodic at 2.5 Hz, quasi-periodic at 3.2, 3.5 Hz.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from reduced import get_preset  # noqa: E402
from reduced.sweep import frequency_grid, sweep  # noqa: E402


def line(name, res, wall):
    s = res.summary()
    ch = ", ".join(f"{c['from']}->{c['to']} at {c['freq']:.2f}" for c in s["regime_changes"])
    return (f"{name:44s} last sustained {s['last_sustained_freq']!s:>6}  lost at {s['lost_at_freq']!s:>6} "
            f"({s['lost_outcome']})  [{ch}]  {len(res.points)} pts, {wall:.1f} s")


def run(name, params, grid, settle, **kw):
    t = time.perf_counter()
    res = sweep(params, grid, settle_periods=settle, progress=False, **kw)
    out = line(name, res, time.perf_counter() - t)
    print(out, flush=True)
    return res


def main():
    A, B = get_preset("A"), get_preset("B")
    print("# System A, down from 32 Hz (paper: P->QP 28.20, loss 26.45 'IN')")
    for settle in (200, 500, 1000, 3000):
        run(f"A settle={settle}", A, frequency_grid(32, 26, 0.05), settle)
    run("A settle=500, 400 steps/period", A, frequency_grid(32, 26, 0.05), 500, steps_per_period=400)
    run("A settle=500, step 0.01 Hz from 27", A, frequency_grid(27, 26, 0.01), 500)
    for L in (0.3, 2.0):
        run(f"A settle=500, L={L} m", A.replace(rod_length=L), frequency_grid(32, 26, 0.05), 500)
    print("# System B high branch, down from 32 Hz (paper: sustained for f > 26.35)")
    for settle in (200, 1000):
        run(f"B high settle={settle}", B, frequency_grid(32, 24, 0.05), settle)
    print("# System B island from 2.5 Hz (paper: 1.11 < f < 3.60; P at 2.5, QP at 3.2 and 3.5)")
    for settle in (500, 1000, 3000):
        run(f"B up settle={settle}", B, frequency_grid(2.5, 4.5, 0.05), settle)
        run(f"B down settle={settle}", B, frequency_grid(2.5, 0.8, 0.05), settle)
    down = sweep(B, frequency_grid(2.5, 1.2, 0.05), settle_periods=1000, progress=False)
    run("B down settle=1000, 0.05 Hz to 1.20 then 0.01 Hz", B, frequency_grid(1.2, 1.0, 0.01), 1000,
        initial=down.final_states[-1])
    print("# System A at 26.35 Hz from the continuation state at 26.40 Hz: outcome of the loss vs step count")
    st = sweep(A, frequency_grid(32, 26.4, 0.05), settle_periods=200, progress=False).final_states[-1]
    for n in (100, 200, 400, 800, 1600):
        from reduced.dynamics import simulate as _sim
        r = _sim(A.replace(freq=26.35), 260 / 26.35, st, steps_per_period=n)
        print(f"A 26.35 Hz, {n:5d} steps/period: {r.outcome} at t = {r.t_event}")
    print("# System A near the Neimark-Sacker point: 20000 periods from the continuation state at 28.30 Hz")
    from reduced.analysis import poincare
    from reduced.dynamics import simulate
    st = sweep(A, frequency_grid(32, 28.3, 0.05), settle_periods=300, progress=False).final_states[-1]
    for f in (28.25, 28.20, 28.15):
        r = simulate(A.replace(freq=f), 20000 / f, st)
        _, s = poincare(r.t, r.ell, f)
        spreads = [np.ptp(s[i:i + 60]) / s.mean() for i in (0, 5000, 10000, 19900)]
        print(f"A {f:.2f} Hz: Poincare spread of ell(k/f) over 60 periods at k = 0, 5000, 10000, 19900: "
              + ", ".join(f"{x:.1e}" for x in spreads))


if __name__ == "__main__":
    main()
