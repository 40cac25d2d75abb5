"""Cost of the MuJoCo engine: wall seconds per simulated second, in one run on one core.

For N = 40, 80, 160 (ds = 20, 10, 5 mm), the default model (node-sphere skin, rigid root of 0.25 L,
discrete integrator, h = 1e-4 s) and a naive serial chain (capsules colliding, a one-segment root, the
rest identical) run the same second of the light-rod case (m_L = 0.195 kg, gamma L = 0.002 kg, 2.5 Hz,
5 mm) from the same reduced-orbit start; the ratio of the two is the speed-up at equal N and step. The
machine is noisy (+-20 %), so ratios taken within this run are the figures to quote. Also the
exp130 rod at N = 80 with the default model, and the scaling exponent of the default model in N.

Run: ``python benchmarks/bench_mujoco.py [sim_seconds]`` (the committed output: 3 s, so the model build and
the start are a small part of each row); output: benchmarks/bench_mujoco.txt.
"""
import platform
import sys

import mujoco
import numpy as np

from reduced import get_preset
import mjsim.simulate as S
from mjsim.builder import ROOT_INNER_LENGTH, ModelSettings
from mjsim.simulate import run_mujoco, reduced_orbit_state


def rate(p, ini, settings, duration, energy_every_step=False, window=False):
    """wall s / sim s of one run; ``energy_every_step`` re-enables MuJoCo's per-step energy (the previous
    default), ``window`` the experimental collision window."""
    orig_build, orig_init = S.build_model, S.Simulation.__init__

    def build(*a, **kw):
        b = orig_build(*a, **kw)
        if energy_every_step:
            b.model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
        return b

    def init(self, *a, **kw):
        kw["collision_window"] = window
        orig_init(self, *a, **kw)

    S.build_model, S.Simulation.__init__ = build, init
    try:
        r = run_mujoco(p, duration, start="reduced", initial=ini, settings=settings)
    finally:
        S.build_model, S.Simulation.__init__ = orig_build, orig_init
    return r.metadata["wall_time"] / r.metadata["sim_time"], r


def ablation(light, ini, duration):
    """What each change gave, N = 80, light rod, same start, same process."""
    print("\nN = 80, light rod: what each change gave (each row adds to the one above)")
    print("| model | wall s / sim s | vs first row | rigid root [segments] | outcome |")
    print("|---|---|---|---|---|")
    rows = [("previous default: root 0.25 L, MuJoCo energy every step",
             ModelSettings(n_segments=80, root_inner_length=None), True, False),
            ("energy only at the output samples", ModelSettings(n_segments=80, root_inner_length=None), False, False),
            (f"rigid root up to {ROOT_INNER_LENGTH} m below the exit (default)", ModelSettings(n_segments=80),
             False, False),
            ("+ experimental collision window", ModelSettings(n_segments=80), False, True)]
    first = None
    for name, st, en, win in rows:
        a, r = rate(light, ini, st, duration, energy_every_step=en, window=win)
        first = first or a
        print(f"| {name} | {a:.2f} | {first / a:.2f}x | {r.metadata.get('rigid_root_segments', '?')} | "
              f"{r.outcome} |", flush=True)


def main():
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 1.0
    print(f"mujoco {mujoco.__version__}, {platform.processor() or platform.machine()}, one process, "
          f"{duration} s simulated per row")
    light = get_preset("B", tip_mass=0.195, rod_mass=0.002)
    ini, _ = reduced_orbit_state(light, 2000)
    ns = [40, 80, 160]
    print("speed-up at equal N and h, not at equal accuracy: the naive capsule chain (sharp roller-like exit)")
    print("falls in within 5-7 s in the light-rod validation (NOTES), so its physics is worse at any cost;")
    print("real-time target: wall / sim <= 1")
    print("| N | ds [mm] | default [wall s / sim s] | naive [wall s / sim s] | speed-up | default outcome |")
    print("|---|---|---|---|---|---|")
    dflt = []
    for n in ns:
        a, ra = rate(light, ini, ModelSettings(n_segments=n), duration)
        b, rb = rate(light, ini, ModelSettings(n_segments=n, rigid_root_segments=1, root_inner_length=None, collision="capsules"), duration)
        dflt.append(a)
        print(f"| {n} | {800 / n:.0f} | {a:.2f} | {b:.2f} | {b / a:.2f}x | {ra.outcome} |", flush=True)
    slope = np.polyfit(np.log(ns), np.log(dflt), 1)[0]
    print(f"scaling exponent of the default model, wall ~ N^{slope:.2f} (fit over N = {ns})")
    ablation(light, ini, duration)
    exp130 = get_preset("exp130")
    ini130, red = reduced_orbit_state(exp130, 2000)
    if ini130 is not None:
        c, rc = rate(exp130, ini130, ModelSettings(n_segments=80), duration)
        print(f"exp130, N = 80, default model, reduced-orbit start: {c:.2f} wall s / sim s ({rc.outcome})")
    else:
        print(f"exp130: the reduced model is {red.outcome}, no orbit start for the timing")


if __name__ == "__main__":
    main()
