"""The hard target of issue 3: the MuJoCo chain in the reduced model's own limit.

Nearly massless rod (m_L = 0.195 kg, gamma L = 0.002 kg, so the reduced model is System B with
m = 0.197 kg), u_amp = 5 mm, freq = 2.5 Hz, zeta = 0.005, no hinge damping, started on the reduced
model's settled orbit (a quarter period past a whole period). Prints, for each segment count, the outcome,
time up, ell_mean / ell_min / ell_max over the window after the first ``SKIP`` seconds, against the
reduced model over the same window, and the spread of the stroboscopic samples ell(k / f).

Run: ``python benchmarks/bench_light_rod.py [duration] [N ...]`` (default 40 s, N = 40 80 160);
output committed as benchmarks/bench_light_rod.txt. With BENCH_OUT=dir the runs are saved there.
"""
import os
import sys

import numpy as np

from reduced import get_preset
from reduced import dynamics
from mjsim.simulate import run_mujoco, reduced_orbit_state

SKIP = 5.0   # [s] transient from the massless-rod start discarded before averaging


def stats(t, ell, freq, t_skip):
    w = t >= t_skip
    k = np.round(t * freq)
    strobe = w & (np.abs(t * freq - k) < 1e-6)
    s = ell[strobe]
    return {"mean": ell[w].mean(), "min": ell[w].min(), "max": ell[w].max(),
            "strobe_spread": (s.max() - s.min()) / s.mean() if s.size > 1 else float("nan")}


def main():
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 40.0
    ns = [int(a) for a in sys.argv[2:]] or [40, 80, 160]
    p = get_preset("B", tip_mass=0.195, rod_mass=0.002, u_amp=0.005, freq=2.5, zeta=0.005)
    ini, _ = reduced_orbit_state(p, 2000)
    t0 = ini.phase / p.omega
    red = dynamics.simulate(p, duration, ini, t_start=t0)
    rs = stats(red.t, red.ell, p.freq, t0 + SKIP)
    print(f"light rod: m_L = {p.tip_mass} kg, gamma L = {p.rod_mass} kg, u_amp = {p.u_amp} m, "
          f"freq = {p.freq} Hz, zeta = {p.zeta}, duration = {duration} s, averages after {SKIP} s")
    print(f"reduced: {red.outcome}, ell_mean = {rs['mean']:.5f} m, range {rs['min']:.4f}-{rs['max']:.4f}, "
          f"strobe spread {rs['strobe_spread']:.1e}")
    print("| N | ds [mm] | outcome | t up [s] | ell_mean [m] | vs reduced | ell_min-ell_max [m] | strobe spread "
          "| mean axial contact force [N] | max penetration [mm] | wall s / sim s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for n in ns:
        r = run_mujoco(p, duration, start="reduced", initial=ini, n_segments=n)
        if os.environ.get("BENCH_OUT"):   # keep the runs for plots (npz + json, not committed)
            r.save(os.path.join(os.environ["BENCH_OUT"], f"light_rod_N{n}"))
        t_up = (r.t_event if r.t_event is not None else r.t[-1]) - r.t[0]
        ms = stats(r.t, r.ell, p.freq, t0 + SKIP) if r.t[-1] > t0 + SKIP + 1 else None
        af = r.extra["axial_contact_force"][r.t >= t0 + SKIP].mean() if ms else float("nan")
        rate = r.metadata["wall_time"] / r.metadata["sim_time"]
        if ms:
            print(f"| {n} | {1e3 * p.rod_length / n:.1f} | {r.outcome} | {t_up:.2f} | {ms['mean']:.5f} | "
                  f"{100 * (ms['mean'] / rs['mean'] - 1):+.2f} % | {ms['min']:.4f}-{ms['max']:.4f} | "
                  f"{ms['strobe_spread']:.1e} | {af:.3f} | {1e3 * r.metadata['max_penetration']:.3f} | {rate:.2f} |",
                  flush=True)
        else:
            print(f"| {n} | {1e3 * p.rod_length / n:.1f} | {r.outcome} | {t_up:.2f} | - | - | - | - | - | "
                  f"{1e3 * r.metadata['max_penetration']:.3f} | {rate:.2f} |  ({r.message})", flush=True)
    print(f"weight (m_L + gamma L) g = {(p.tip_mass + p.rod_mass) * p.gravity:.3f} N")


if __name__ == "__main__":
    main()
