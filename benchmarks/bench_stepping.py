"""Per-core speed of the MuJoCo chain: the oscillator drive (default) against the servo drive (previous
default), and the cost per simulated second against N and h; then the light-rod heights of both drives.

The servo drive sets the sleeve's PD targets, its inertial feed-forward and the tip damper from Python at
every step, and its velocity feed-forward makes the discrete integrator factor M - h D at every step. The
oscillator drive is a heavy free oscillator at the drive frequency, put back on (u_g, u_g') and given the
damper force at the start of every output sample, so MuJoCo runs a whole sample in one
``mj_step(m, d, nstep)`` call (mjsim/simulation.py).

Timing: CPU seconds of this process per simulated second (``time.process_time``: less sensitive than wall
time to other processes on the 2-core machine), the two drives interleaved over three rounds from the same
reduced-orbit start, the minimum of the rounds reported; the speed-up is the ratio within this run.

Heights: light rod (m_L = 0.195 kg, gamma L = 0.002 kg, u_amp = 5 mm, N = 80, h = 1e-4 s), 40 s from
the reduced orbit perturbed by k nm in x_tip (k = 0..3), both drives; the chain is sensitive to
rounding-level perturbations, so a change of drive can only be judged against that spread.

Run: ``python benchmarks/bench_stepping.py [--quick]``; output: benchmarks/bench_stepping.txt.
"""
import math
import sys
import time

import numpy as np

from reduced import get_preset
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, run_tasks
from mjsim.builder import ModelSettings
from mjsim.engine import MujocoEngine

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.5)
REAL = get_preset("exp130").replace(freq=2.5)


_ORBITS = {}


def orbit(params):
    """The reduced model's settled orbit state for ``params`` (computed once per parameter set)."""
    from reduced.engine import orbit_start
    key = repr(params)
    if key not in _ORBITS:
        _ORBITS[key] = orbit_start(params, OrbitStart())[0]
    return _ORBITS[key]


def cpu_rate(params, settings, seconds):
    """(CPU s per simulated s, outcome) of the stepping of one run from the reduced orbit: process time
    between the first and the last output sample (the orbit, the model build and the start excluded)."""
    from mjsim.simulate import run_mujoco
    marks = []
    r = run_mujoco(params, seconds, "reduced", initial=orbit(params), settings=settings,
                   sample_callback=lambda sim: marks.append((time.process_time(), sim.d.time)))
    (c0, t0), (c1, t1) = marks[0], marks[-1]
    return (c1 - c0) / (t1 - t0), r.outcome


def speed_table(rows, seconds, rounds):
    """Per case: (label, median servo rate, median oscillator rate, median of the per-round ratios); the
    two drives run back to back in each round, so each ratio compares like machine states."""
    out = []
    for label, params, base, new in rows:
        t_base, t_new = [], []
        for _ in range(rounds):
            t_base.append(cpu_rate(params, base, seconds)[0])
            t_new.append(cpu_rate(params, new, seconds)[0])
        ratio = np.median(np.array(t_base) / np.array(t_new))
        out.append((label, float(np.median(t_base)), float(np.median(t_new)), float(ratio),
                    float(np.min(np.array(t_base) / np.array(t_new))), float(np.max(np.array(t_base) / np.array(t_new)))))
    return out


def height_task(drive: str, k: int, freq: float = 2.5, seconds: float = 40.0) -> dict:
    p = LIGHT.replace(freq=freq)
    r = MujocoEngine(settings=ModelSettings(drive=drive)).run(p, seconds, OrbitStart(tip_offset=k * 1e-9))
    tt = r.t - r.t[0]
    up = r.ell[tt >= 5.0]
    return {"drive": drive, "k": k, "freq": freq, "outcome": r.outcome, "t_up": float(tt[-1]),
            "ell_mean": float(up.mean()) if up.size else math.nan,
            "ell_min": float(up.min()) if up.size else math.nan, "ell_max": float(up.max()) if up.size else math.nan,
            "wall_per_sim": r.metadata["wall_time"] / r.metadata["sim_time"]}


def main(quick=False):
    import mujoco
    import platform
    seconds, rounds = (0.5, 3) if quick else (1.0, 5)
    lines = [f"mujoco {mujoco.__version__}, {platform.machine()}, one process; CPU s per simulated s of the "
             f"stepping (medians of {rounds} rounds of {seconds} s, the drives back to back in each round)"]
    servo = lambda **kw: ModelSettings(drive="servo", **kw)
    osc = lambda **kw: ModelSettings(drive="oscillator", **kw)
    rows = [("light rod, N = 80, h = 1e-4 s (today's settings)", LIGHT, servo(n_segments=80), osc(n_segments=80)),
            ("exp130 real rod, N = 80, h = 1e-4 s", REAL, servo(n_segments=80), osc(n_segments=80)),
            ("light rod, N = 40, h = 1e-4 s", LIGHT, servo(n_segments=40), osc(n_segments=40)),
            ("light rod, N = 160, h = 1e-4 s", LIGHT, servo(n_segments=160), osc(n_segments=160)),
            ("light rod, N = 80, h = 5e-5 s", LIGHT, servo(n_segments=80, timestep=5e-5),
             osc(n_segments=80, timestep=5e-5)),
            ("light rod, N = 160, h = 5e-5 s (fine numerics)", LIGHT, servo(n_segments=160, timestep=5e-5),
             osc(n_segments=160, timestep=5e-5))]
    if quick:
        rows = rows[:1]
    lines.append("| case | servo (previous default) | oscillator (default) | speed-up: median of the rounds (min-max) |")
    lines.append("|---|---|---|---|")
    table = speed_table(rows, seconds, rounds)
    for label, a, b, r, lo, hi in table:
        lines.append(f"| {label} | {a:.2f} | {b:.2f} | {r:.2f}x ({lo:.2f}-{hi:.2f}) |")
    print("\n".join(lines), flush=True)
    light = {lab: (a, b) for lab, a, b, *_ in table if lab.startswith("light rod, N = ") and "h = 1e-4" in lab}
    if len(light) == 3:
        ns = np.array([40, 80, 160])
        for i, name in enumerate(("servo", "oscillator")):
            y = np.array([light[f"light rod, N = {n}, h = 1e-4 s" + (" (today's settings)" if n == 80 else "")][i]
                          for n in ns])
            lines.append(f"cost ~ N^{np.polyfit(np.log(ns), np.log(y), 1)[0]:.2f} ({name}, N = 40-160, h = 1e-4 s)")
        print("\n".join(lines[-2:]), flush=True)
    if quick:
        return lines
    # heights: both drives, 4 perturbed members, 2 worker processes
    red = ReducedEngine().run(LIGHT, 300.0, OrbitStart())
    ell_red = float(red.ell[red.t > red.t[-1] - 40.0].mean())
    tasks = [Task(f"{d}-{k}", "bench_stepping:height_task", {"drive": d, "k": k}) for d in ("servo", "oscillator")
             for k in range(4)]
    import os
    import tempfile
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    store = tempfile.mkdtemp(prefix="bench_stepping_")
    outs = run_tasks(tasks, store, jobs=2, progress=True, desc="heights")
    lines.append("")
    lines.append(f"light rod, 2.5 Hz, N = 80, h = 1e-4 s, 40 s (means after 5 s); reduced ell_mean = {ell_red:.5f} m")
    lines.append("| drive | k (x_tip + k nm) | outcome | t up [s] | ell_mean [m] | vs reduced | ell range [m] |")
    lines.append("|---|---|---|---|---|---|---|")
    means = {"servo": [], "oscillator": []}
    for t in tasks:
        o = outs[t.key]
        if o.status != "done":
            lines.append(f"| {t.kwargs['drive']} | {t.kwargs['k']} | failed: {o.error} | | | | |")
            continue
        v = o.value
        if v["outcome"] == "sustained":
            means[v["drive"]].append(v["ell_mean"])
        lines.append(f"| {v['drive']} | {v['k']} | {v['outcome']} | {v['t_up']:.2f} | {v['ell_mean']:.5f} | "
                     f"{(v['ell_mean'] / ell_red - 1) * 100:+.2f} % | {v['ell_min']:.4f}-{v['ell_max']:.4f} |")
    for d, v in means.items():
        if v:
            lines.append(f"{d}: {len(v)} of 4 sustained, ell_mean {np.mean(v):.5f} m (members {min(v):.5f}-{max(v):.5f}, "
                         f"{(np.mean(v) / ell_red - 1) * 100:+.2f} % vs reduced)")
    print("\n".join(lines), flush=True)
    return lines


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    lines = main(quick)
    if not quick:
        from pathlib import Path
        Path(__file__).with_suffix(".txt").write_text("\n".join(lines) + "\n")
