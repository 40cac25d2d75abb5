"""Cost of one frequency point of the reduced model, production kernel against the direct-DAE baseline.

A point = 200 settle + 60 averaging periods (System A at 30 Hz and System B at 2.5 Hz, from the
asymptotic counter-phase start). Accuracy is judged on ell_m^num over the last 60 periods against a
reference run of the production kernel at 8x the step count (shown 4th-order convergent to the direct
solution in tests/test_dynamics.py). Also times a whole System A continuation sweep 40 -> 26 Hz.

Run:  python benchmarks/bench_reduced.py   (about 3 minutes; output in bench_reduced.txt)
Targets (issue 2): <= 20 ms per point on one core; the whole System A sweep in < 10 s.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from reduced import get_preset  # noqa: E402
from reduced.analysis import window_stats  # noqa: E402
from reduced.dynamics import counterphase_initial_state, simulate, simulate_direct  # noqa: E402
from reduced.sweep import frequency_grid, sweep  # noqa: E402

PERIODS = 260


def ell_m(res):
    return window_stats(res.t, res.ell, res.params.freq, 60)["ell_mean"]


def best_of(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main():
    simulate(get_preset("A"), 0.1)    # compile outside the timings
    print(f"{'system':8s} {'solver':40s} {'s/point':>10s} {'ell_m [m]':>14s} {'|d ell_m|/ell_m':>16s}")
    for name, f in (("A", 30.0), ("B", 2.5)):
        p = get_preset(name).replace(freq=f)
        ini = counterphase_initial_state(p)
        dur = PERIODS / f
        ref = ell_m(simulate(p, dur, ini, steps_per_period=800))
        t_fast, r_fast = best_of(lambda: simulate(p, dur, ini), 5)
        e_fast = abs(ell_m(r_fast) - ref) / ref
        print(f"{name:8s} {'production: table + compiled RK4 (100/T)':40s} {t_fast:10.4f} {ell_m(r_fast):14.9f} {e_fast:16.2e}")
        t_slow, r_slow = best_of(lambda: simulate_direct(p, dur, ini, rtol=1e-8, atol=1e-11), 1)
        e_slow = abs(ell_m(r_slow) - ref) / ref
        print(f"{name:8s} {'baseline: DOP853 rtol 1e-8 + direct solve':40s} {t_slow:10.4f} {ell_m(r_slow):14.9f} {e_slow:16.2e}")
        print(f"{name:8s} speed-up production / baseline = {t_slow / t_fast:,.0f}x at equal accuracy "
              f"(both within 1e-5: {max(e_fast, e_slow) < 1e-5})")
    grid = frequency_grid(40.0, 26.0, 0.05)
    t_sw, sw = best_of(lambda: sweep(get_preset("A"), grid, settle_periods=200, progress=False), 3)
    s = sw.summary()
    print(f"System A sweep 40 -> 26 Hz, 0.05 Hz steps: {len(sw.points)} points in {t_sw:.2f} s "
          f"({1e3 * t_sw / len(sw.points):.1f} ms/point); lost at {s['lost_at_freq']} Hz ({s['lost_outcome']})")


if __name__ == "__main__":
    main()
