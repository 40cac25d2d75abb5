"""The real rod (exp130: m_L = 130 g, gamma L = 67 g distributed) and the rod-mass fraction study.

Same drive as the hard target (u_amp = 5 mm, freq = 2.5 Hz, zeta = 0.005 tip damper), default model
(N = 80, ds = 10 mm). Starts:
  A. exp130 on the reduced model's orbit (paper lumping m = 0.197 kg);
  B. rod-mass fraction at a fixed total of 0.197 kg (m_L = 0.197 kg - gamma L), each from the reduced
     orbit (the same orbit for all, since the paper lumps the whole rod);
  C. continuation in rod mass: from the light-rod state, rod mass raised in steps (state carried over to
     the rebuilt model at a whole period), STEP_TIME seconds per step, then the end state run on;
  D. exp130 hold-and-release at ell_hold = 0.485 m (the split-mass reduced orbit, NOTES);
  E. on the split-mass reduced orbit (lumping='rayleigh': axial and weight m_L + gamma L, lateral
     m_L + 33/140 gamma ell), for exp130 (40 s) and the 30 g rod; run alone with ``python bench_real_rod.py E``.
Prints outcome, time up, ell_mean (over the time up after SKIP s) and the stroboscopic spread.

Run: ``python benchmarks/bench_real_rod.py``; output: benchmarks/bench_real_rod.txt.
"""
import tempfile
from pathlib import Path

import numpy as np

from reduced import get_preset
from mjsim.simulate import run_mujoco, reduced_orbit_state

DURATION = 20.0   # [s] per run of A, B, D and the final leg of C
STEP_TIME = 5.0   # [s] per continuation step (a whole number of periods at 2.5 Hz)
SKIP = 2.0        # [s] discarded before averaging
TOTAL = 0.197     # [kg] m_L + gamma L


def line(label, r):
    t0 = r.t[0]
    t_up = (r.t_event if r.t_event is not None else r.t[-1]) - t0
    w = (r.t >= t0 + SKIP)
    if r.t_event is not None:
        w &= r.t <= r.t_event - 0.5
    if w.sum() > 10:
        e = r.ell[w]
        k = np.abs(r.t * r.params.freq - np.round(r.t * r.params.freq)) < 1e-6
        s = r.ell[w & k]
        spread = (s.max() - s.min()) / s.mean() if s.size > 1 else float("nan")
        af = r.extra["axial_contact_force"][w].mean()
        stats = f"{e.mean():.4f} | {e.min():.4f}-{e.max():.4f} | {spread:.1e} | {af:.3f} | {np.abs(r.theta_tip[w]).max():.3f}"
    else:
        stats = "- | - | - | - | -"
    print(f"| {label} | {r.outcome} | {t_up:.2f} | {stats} | {r.metadata['wall_time']:.0f} |", flush=True)


def split_mass():
    exp130 = get_preset("exp130")
    for rod, dur in ((0.067, 2 * DURATION), (0.030, DURATION)):
        p = exp130.replace(tip_mass=TOTAL - rod, rod_mass=rod)
        ini, red = reduced_orbit_state(p.replace(lumping="rayleigh"), 2000)
        if ini is None:
            print(f"| E gamma L = {1e3 * rod:.0f} g: split-mass reduced model {red.outcome}, no start |")
            continue
        line(f"E m_L = {1e3 * (TOTAL - rod):.0f} g, gamma L = {1e3 * rod:.0f} g, split-mass orbit start "
             f"(reduced ell_mean {red.ell[-10000:].mean():.4f} m)", run_mujoco(p, dur, start="reduced", initial=ini))


def main():
    import sys
    if sys.argv[1:] == ["E"]:
        print("| run | outcome | t up [s] | ell_mean [m] | ell range [m] | strobe spread | mean axial contact force [N] "
              "| max abs theta_tip [rad] | wall [s] |\n|---|---|---|---|---|---|---|---|---|")
        return split_mass()
    hdr = ("| run | outcome | t up [s] | ell_mean [m] | ell range [m] | strobe spread | mean axial contact force [N] "
           "| max abs theta_tip [rad] | wall [s] |\n|---|---|---|---|---|---|---|---|---|")
    print(f"drive: u_amp = 5 mm, freq = 2.5 Hz, zeta = 0.005, N = 80; averages after {SKIP} s")
    print(hdr)
    exp130 = get_preset("exp130")
    ini, red = reduced_orbit_state(exp130, 2000)
    print(f"(reduced model, paper lumping m = {exp130.mass:.3f} kg: {red.outcome}, ell_mean over last 100 "
          f"periods = {red.ell[-10000:].mean():.4f} m)")
    line("A exp130, reduced-orbit start", run_mujoco(exp130, DURATION, start="reduced", initial=ini))
    for rod in (0.002, 0.010, 0.030, 0.067):
        p = exp130.replace(tip_mass=TOTAL - rod, rod_mass=rod)
        line(f"B m_L = {1e3 * (TOTAL - rod):.0f} g, gamma L = {1e3 * rod:.0f} g, reduced-orbit start",
             run_mujoco(p, DURATION, start="reduced", initial=ini))
    with tempfile.TemporaryDirectory() as tmp:
        state = Path(tmp) / "state"
        masses = [0.002, 0.010, 0.020, 0.030, 0.040, 0.050, 0.060, 0.067]
        start = "reduced"
        for i, rod in enumerate(masses):
            p = exp130.replace(tip_mass=TOTAL - rod, rod_mass=rod)
            dur = STEP_TIME if i < len(masses) - 1 else DURATION
            r = run_mujoco(p, dur, start=start, initial=ini if start == "reduced" else None, state_out=state)
            line(f"C continuation, gamma L = {1e3 * rod:.0f} g ({dur:.0f} s)", r)
            if r.outcome != "sustained":
                break
            start = state.with_suffix(".npz")
    line("D exp130 hold-and-release at ell = 0.485 m (4 s hold)",
         run_mujoco(exp130, DURATION, start="hold", ell_hold=0.485, hold_time=4.0))


if __name__ == "__main__":
    main()
