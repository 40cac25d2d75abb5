"""System B's high-frequency branch (ell ~ 0.11 m at 26-32 Hz) in both engines.

The reduced model (paper lumping, System B: m = 0.197 kg, u_amp = 5 mm, zeta = 0.005) is continued from
the counter-phase start at 32 Hz down to ``F_START`` in 0.05 Hz steps of 200 periods (the sweep of
benchmarks/paper_numbers.py, which loses the rod at 26.30 Hz). From that one state both engines run the
same downward frequency protocol (0.05 Hz every ``STEP_S`` s). The MuJoCo chain is graded: N = 80
(ds = 10 mm) with fine_factor 4 (ds = 2.5 mm, 44 segments over a 0.11 m free length) over the band of
ell the branch sweeps, h = 1e-4 s trimmed to whole samples (8.9e-5 s at 28 Hz), oscillator drive, the rod's
mass lumped into the tip as in the reduced model (tip 0.195 kg, rod 2 g: the light rod). Cost: wall s per
simulated s of the chain.

Run: ``python benchmarks/bench_high_branch.py``; output: benchmarks/bench_high_branch.txt.
"""
import sys
import time

import numpy as np

from reduced import get_preset
from reduced.engine import CounterphaseStart, ReducedEngine
from reduced.sweep import frequency_grid, frequency_protocol

F_START = 28.0       # [Hz] where both engines start (the reduced branch is periodic above 27.9 Hz)
STEP_S = 4.0         # [s] per 0.05 Hz step (112 periods at 28 Hz)
HOLD_S = 4.0         # [s] at F_START
BAND = (0.06, 0.17)  # [m] ell band of the graded chain
B = get_preset("B")
LIGHT_B = B.replace(tip_mass=0.195, rod_mass=0.002, lumping="paper")


def reduced_state(params, f_start=F_START):
    """The reduced model continued from 32 Hz (counter-phase start) to ``f_start``: its final EngineState."""
    eng = ReducedEngine()
    state = CounterphaseStart()
    for f in frequency_grid(32.0, f_start, 0.05):
        r = eng.run(params.replace(freq=float(f)), 200 / f, state, whole_periods=True)
        if r.outcome != "sustained":
            raise RuntimeError(f"the reduced high branch is lost at {f} Hz during the approach")
        state = r.final_state
    return state, r


def main(mujoco_seconds=None):
    from mjsim.builder import ModelSettings
    from mjsim.engine import MujocoEngine
    p = LIGHT_B.replace(freq=F_START)
    state, r = reduced_state(p)
    ell0 = float(r.ell.mean())
    lines = [f"System B, u_amp = 5 mm, zeta = 0.005, light rod (m_L 0.195 + gamma L 0.002 kg, paper lumping); "
             f"both engines from the reduced state continued from 32 Hz to {F_START} Hz (ell_mean there "
             f"{ell0:.4f} m, range {r.ell.min():.4f}-{r.ell.max():.4f} m); protocol down 0.05 Hz per {STEP_S:g} s "
             f"after {HOLD_S:g} s",
             "| engine | numerics | outcome | lost at [Hz] | last sustained [Hz] | t_end [s] | wall s / sim s |",
             "|---|---|---|---|---|---|---|"]
    engines = [("reduced", ReducedEngine(), "RK4, 100 steps/period"),
               ("mujoco", MujocoEngine(settings=ModelSettings(n_segments=80, fine_band=BAND, fine_factor=4)),
                f"graded N = 80 (10 mm) x 4 for ell in {BAND[0]}-{BAND[1]} m (2.5 mm), h = 1e-4 s")]
    for name, eng, numerics in engines:
        w0 = time.perf_counter()
        res = frequency_protocol(p, 20.0, freq_start=F_START, freq_step=0.05, step_seconds=STEP_S,
                                 hold_seconds=HOLD_S, initial=state, engine=eng, progress=True)
        wall = time.perf_counter() - w0
        s = res.summary()
        lines.append(f"| {name} | {numerics} | {res.outcome} | {res.critical_value} | {s['last_sustained_value']} | "
                     f"{res.t_end:.1f} | {wall / max(res.t_end, 1e-9):.2f} |")
        steps = res.steps
        lines.append("  step means [m]: " + ", ".join(f"{st['value']:.2f} Hz {st['ell_mean']:.4f}" for st in steps[:3])
                     + " ... " + ", ".join(f"{st['value']:.2f} Hz {st.get('ell_mean', float('nan')):.4f}"
                                           for st in steps[-3:]))
        print("\n".join(lines[-2:]), flush=True)
    return lines


if __name__ == "__main__":
    lines = main()
    from pathlib import Path
    Path(__file__).with_suffix(".txt").write_text("\n".join(lines) + "\n")
