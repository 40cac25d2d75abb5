"""Where the chain's time goes, and how much faster it can get per core at fixed physics.

For each case, from the same state (a short run from the reduced orbit), in one process:

* the whole run (``run_mujoco``: MuJoCo's stepping, the drive, the damper, the guards and the
  observables at every output sample), CPU s per simulated s between the first and the last sample:
  the previous default (servo drive, MuJoCo's automatic choice of the constraint Jacobian, which is
  sparse from nv = 60 up), the oscillator drive with that Jacobian, and the default (oscillator drive,
  dense Jacobian: ``ModelSettings.jacobian``);
* the bare ``mujoco.mj_step(m, d, n)`` of the default model from that state: the cost with no
  Python work at all. previous / bare is the ceiling of any per-core speed-up of the default model;
* MuJoCo's own timers per step (``mjData.timer``), and the share of the flare's ellipsoid collisions,
  measured by timing ``mj_collision`` with and without the flare geoms (for the accounting only: a run
  without them is another guide);
* the solver and collider options MuJoCo offers (its automatic or the sparse Jacobian, tolerance, CG,
  PGS; the convex collider's iteration cap and tolerance, which the flare's ellipsoids use; the
  midphase) against the default (Newton, tolerance 1e-10, dense; MuJoCo's collider defaults), with how
  far the tip moves from the default's after 1 s, beside how far a rounding-level perturbation moves it.

Timing: ``time.process_time`` (CPU seconds of this process), rounds interleaved, medians and ratios
within this run (the machines are shared; absolute numbers differ by 2x between days).

Run: ``python benchmarks/bench_step_profile.py [--quick]``; output: benchmarks/bench_step_profile.txt.
"""
import copy
import sys
import time

import numpy as np

from reduced import get_preset
from mjsim.builder import ModelSettings

from bench_stepping import cpu_rate, orbit

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.5)
REAL = get_preset("exp130").replace(freq=2.5)
BAND = (0.28, 0.75)   # the cross-check's graded band (mjsim.crosscheck.CONVERGED_FINE_BAND) [m]


def settled(params, settings, seconds=1.0):
    """The Simulation after ``seconds`` of a run from the reduced orbit (its model and data)."""
    import mjsim.simulate as S
    sims = []
    S.run_mujoco(params, seconds, "reduced", initial=orbit(params), settings=settings,
                 sample_callback=lambda s: sims.append(s))
    return sims[-1]


def run_rate(params, settings, seconds):
    """CPU s per simulated s of a whole run, between its first and its last output sample."""
    return cpu_rate(params, settings, seconds)[0]


def bare_rate(m, d, seconds):
    """CPU s per simulated s of ``mj_step(m, d, n)`` alone, from a copy of ``d``."""
    import mujoco
    d2 = copy.copy(d)
    n = int(round(seconds / m.opt.timestep))
    c = time.process_time()
    mujoco.mj_step(m, d2, n)
    return (time.process_time() - c) / (n * m.opt.timestep), d2


def collision_us(m, d, reps=4000):
    import mujoco
    d2 = copy.copy(d)
    mujoco.mj_kinematics(m, d2)
    mujoco.mj_comPos(m, d2)
    c = time.process_time()
    for _ in range(reps):
        mujoco.mj_collision(m, d2)
    return (time.process_time() - c) / reps * 1e6


def timers(m, d, steps):
    """MuJoCo's timers [us per step] over ``steps`` steps from a copy of ``d``."""
    import mujoco
    d2 = copy.copy(d)
    for i in range(len(d2.timer)):
        d2.timer[i].duration, d2.timer[i].number = 0.0, 0
    mujoco.mj_step(m, d2, steps)
    out = {}
    for name in ("STEP", "POS_KINEMATICS", "POS_INERTIA", "POS_COLLISION", "COL_BROAD", "COL_NARROW",
                 "POS_MAKE", "POS_PROJECT", "VELOCITY", "ACTUATION", "CONSTRAINT", "ADVANCE"):
        t = d2.timer[getattr(mujoco.mjtTimer, "mjTIMER_" + name)]
        out[name] = t.duration / max(t.number, 1) * 1e6
    return out


def main(quick=False):
    import mujoco
    import platform
    seconds, rounds = (0.5, 3) if quick else (1.5, 5)
    cases = [("light rod, N = 80, h = 1e-4 s (the coarse numerics)", LIGHT, {}),
             ("exp130 real rod, N = 80, h = 1e-4 s", REAL, {}),
             ("light rod, N = 160, h = 1e-4 s", LIGHT, {"n_segments": 160}),
             ("light rod, 5 mm band 0.28-0.75 m, h = 5e-5 s (the cross-check's converged numerics)", LIGHT,
              {"fine_band": BAND, "timestep": 5e-5})]
    if quick:
        cases = cases[:1]
    lines = [f"mujoco {mujoco.__version__}, {platform.machine()}, one process; CPU s per simulated s (medians of "
             f"{rounds} interleaved rounds of {seconds} s from the same state); ratios within this run", "",
             "| case | nv | previous default: servo, auto Jacobian | oscillator, auto Jacobian | default: oscillator, "
             "dense Jacobian | bare mj_step (default model) | default / previous | ceiling previous / bare "
             "| Python share of the default run |", "|---|---|---|---|---|---|---|---|---|"]
    profiles = []
    for label, p, kw in cases:
        sim = settled(p, ModelSettings(**kw))
        m, d = sim.m, sim.d
        prev, osc_auto, new, bare = [], [], [], []
        for _ in range(rounds):
            prev.append(run_rate(p, ModelSettings(drive="servo", jacobian="auto", **kw), seconds))
            osc_auto.append(run_rate(p, ModelSettings(jacobian="auto", **kw), seconds))
            new.append(run_rate(p, ModelSettings(**kw), seconds))
            bare.append(bare_rate(m, d, seconds)[0])
        a, o, n, b = (float(np.median(x)) for x in (prev, osc_auto, new, bare))
        r_new = np.median(np.array(prev) / np.array(new))
        r_ceil = np.median(np.array(prev) / np.array(bare))
        lines.append(f"| {label} | {m.nv} | {a:.3f} | {o:.3f} | {n:.3f} | {b:.3f} | {r_new:.2f}x | {r_ceil:.2f}x "
                     f"| {(1 - b / n) * 100:.0f} % |")
        print(lines[-1], flush=True)
        tm = timers(m, d, int(round(0.5 / m.opt.timestep)))
        flare = [i for i in range(m.ngeom) if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) or "")
                 .startswith("guide_flare")]
        m_nf = copy.copy(m)
        m_nf.geom_conaffinity[flare] = 0
        col, col_nf = collision_us(m, d), collision_us(m_nf, d)
        profiles.append((label, m, d, tm, col, col_nf))
    lines += ["", "MuJoCo's timers [us per step] (oscillator model, 0.5 s from the same state)", "",
              "| case | nv | step | kinematics | inertia | collision (broad + narrow) | of it the flare's "
              "ellipsoids | constraint rows | solver | velocity + actuation + advance |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for label, m, d, tm, col, col_nf in profiles:
        share = (col - col_nf) / col * tm["POS_COLLISION"]
        lines.append(f"| {label} | {m.nv} | {tm['STEP']:.1f} | {tm['POS_KINEMATICS']:.1f} | {tm['POS_INERTIA']:.1f} "
                     f"| {tm['POS_COLLISION']:.1f} ({tm['COL_BROAD']:.1f} + {tm['COL_NARROW']:.1f}) "
                     f"| {share:.1f} ({share / tm['STEP'] * 100:.0f} % of the step) "
                     f"| {tm['POS_MAKE'] + tm['POS_PROJECT']:.1f} | {tm['CONSTRAINT']:.1f} "
                     f"| {tm['VELOCITY'] + tm['ACTUATION'] + tm['ADVANCE']:.1f} |")
    # solver options against the default, for the first and the last case
    for label, m, d, *_ in (profiles[:1] + profiles[-1:]) if len(profiles) > 1 else profiles:
        lines += ["", f"solver and collider options, {label}: bare mj_step from the same state, 1 s (medians of {rounds} interleaved rounds; vs default: median of the rounds' ratios)",
                  "", "| option | CPU s / sim s | vs default | solver iterations at the end | max tip displacement "
                  "from the default's after 1 s [m] |", "|---|---|---|---|---|"]
        tip = m.body("tip_mass").id
        opts = [("default: Newton, tolerance 1e-10, dense Jacobian", lambda mm: None),
                ("MuJoCo's automatic Jacobian (sparse from nv = 60)",
                 lambda mm: setattr(mm.opt, "jacobian", mujoco.mjtJacobian.mjJAC_AUTO)),
                ("sparse Jacobian", lambda mm: setattr(mm.opt, "jacobian", mujoco.mjtJacobian.mjJAC_SPARSE)),
                ("tolerance 1e-8", lambda mm: setattr(mm.opt, "tolerance", 1e-8)),
                ("CG solver", lambda mm: setattr(mm.opt, "solver", mujoco.mjtSolver.mjSOL_CG)),
                ("PGS solver", lambda mm: setattr(mm.opt, "solver", mujoco.mjtSolver.mjSOL_PGS)),
                ("convex collider capped at 15 iterations (default 35)",
                 lambda mm: setattr(mm.opt, "ccd_iterations", 15)),
                ("convex collider capped at 10 iterations",
                 lambda mm: setattr(mm.opt, "ccd_iterations", 10)),
                ("convex collider tolerance 1e-4 m (default 1e-6 m)",
                 lambda mm: setattr(mm.opt, "ccd_tolerance", 1e-4)),
                ("convex collider tolerance 1e-8 m", lambda mm: setattr(mm.opt, "ccd_tolerance", 1e-8)),
                ("midphase off", lambda mm: setattr(mm.opt, "disableflags",
                                                    mm.opt.disableflags | mujoco.mjtDisableBit.mjDSBL_MIDPHASE))]
        d_pert = copy.copy(d)
        d_pert.qpos[-1] += 1e-9   # a rounding-level perturbation: how far the default run itself is defined
        opts.append(("default from a state 1e-9 rad off at the last hinge", lambda mm: None))
        models = []
        for name, f in opts:
            mm = copy.copy(m)
            f(mm)
            models.append((mm, d_pert if name.startswith("default from") else d))
        rates, ends = [[] for _ in opts], [None] * len(opts)
        for _ in range(rounds):   # interleaved: every option once per round
            for i, (mm, d0) in enumerate(models):
                r, ends[i] = bare_rate(mm, d0, 1.0)
                rates[i].append(r)
        ratios = [np.median(np.array(rates[0]) / np.array(x)) for x in rates]
        ref_tip = ends[0].xpos[tip].copy()
        for (name, _), x, ratio, d_end in zip(opts, rates, ratios, ends):
            lines.append(f"| {name} | {float(np.median(x)):.3f} | {ratio:.2f}x | {int(d_end.solver_niter[0])} "
                         f"| {np.abs(d_end.xpos[tip] - ref_tip).max():.1e} |")
            print(lines[-1], flush=True)
    print("\n".join(lines), flush=True)
    return lines


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    lines = main(quick)
    if not quick:
        from pathlib import Path
        Path(__file__).with_suffix(".txt").write_text("\n".join(lines) + "\n")
