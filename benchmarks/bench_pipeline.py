"""Where a step of the chain goes: MuJoCo's own pipeline timers, and the flare's share of the collisions.

The oscillator drive steps whole samples in one ``mj_step(m, d, nstep)`` call, so the per-step Python work
is gone (``bench_stepping.txt``); what is left is MuJoCo's pipeline. This benchmark runs the light rod at
2.5 Hz from the reduced orbit for a few seconds and prints, per case:

* the share of ``mjTIMER_STEP`` in each pipeline stage (MuJoCo's ``data.timer``, shares of one run, so
  they do not depend on the machine's load as absolute times do);
* the Newton solver's iterations per step, contacts and constraint rows;
* the flare's share of the collision stage: ``mj_collision`` timed on the run's final state with the
  flare geoms colliding and with them switched off (contype = conaffinity = 0), rounds alternated in one
  process, median ratio.

Cases: the default numerics (N = 80, h = 1e-4 s) and the 5 mm band at h = 5e-5 s. Last, the constraint
solvers on the default case: 2000 steps from its final state with each of Newton (the default), CG, PGS,
Newton with the dense Jacobian and Newton at tolerance 1e-8, rounds alternated in one process, the median
time ratio to Newton and the slide coordinate after the 0.2 s (how far the trajectory moved).

Run: ``python benchmarks/bench_pipeline.py [--conditions TEXT]``; output benchmarks/bench_pipeline.txt.
The shares and counts hold under load; the time ratios need a quiet machine.
"""
import statistics
import time
from pathlib import Path

import mujoco
import numpy as np

from reduced import get_preset

HERE = Path(__file__).resolve().parent
LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.5)
SECONDS = 3.0
STAGES = ("POS_KINEMATICS", "POS_INERTIA", "POS_COLLISION", "POS_MAKE", "POS_PROJECT", "VELOCITY", "ACTUATION",
          "CONSTRAINT", "ADVANCE")


def engine(case: str):
    from mjsim.builder import ModelSettings
    from mjsim.engine import MujocoEngine
    if case == "default":
        return MujocoEngine(settings=ModelSettings())
    return MujocoEngine(settings=ModelSettings(fine_band=(0.32, 0.5), timestep=5e-5))


def collision_share(m, d, flare, rounds: int = 7, calls: int = 2000) -> float:
    """Median over rounds of 1 - t(no flare) / t(with flare) for ``mj_collision`` on this state."""
    contype, conaff = m.geom_contype[flare].copy(), m.geom_conaffinity[flare].copy()
    shares = []
    for _ in range(rounds):
        t = []
        for off in (False, True):
            m.geom_contype[flare] = 0 if off else contype
            m.geom_conaffinity[flare] = 0 if off else conaff
            t0 = time.perf_counter()
            for _ in range(calls):
                mujoco.mj_collision(m, d)
            t.append(time.perf_counter() - t0)
        shares.append(1.0 - t[1] / t[0])
    m.geom_contype[flare], m.geom_conaffinity[flare] = contype, conaff
    return statistics.median(shares)


SOLVERS = {"newton (default)": {}, "cg": dict(solver=mujoco.mjtSolver.mjSOL_CG),
           "pgs": dict(solver=mujoco.mjtSolver.mjSOL_PGS), "newton, dense Jacobian": dict(jacobian=mujoco.mjtJacobian.mjJAC_DENSE),
           "newton, tolerance 1e-8": dict(tolerance=1e-8)}


def solver_ratios(sim, rounds: int = 5, steps: int = 2000) -> list:
    """(name, median time ratio to Newton, slide qpos after ``steps``) from the same state."""
    m, d = sim.m, sim.d
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    s0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s0, spec)
    base = dict(solver=m.opt.solver, jacobian=m.opt.jacobian, tolerance=m.opt.tolerance)
    times, slide = {k: [] for k in SOLVERS}, {}
    for _ in range(rounds):
        for name, over in SOLVERS.items():
            for attr, val in {**base, **over}.items():
                setattr(m.opt, attr, val)
            mujoco.mj_setState(m, d, s0, spec)
            d.qacc_warmstart[:] = 0.0
            t0 = time.perf_counter()
            mujoco.mj_step(m, d, nstep=steps)
            times[name].append(time.perf_counter() - t0)
            slide[name] = float(d.qpos[sim.built.slide_qpos])
    for attr, val in base.items():
        setattr(m.opt, attr, val)
    ref = np.array(times["newton (default)"])
    return [(k, statistics.median(np.array(v) / ref), slide[k]) for k, v in times.items()]


def profile(case: str) -> dict:
    stats = {"niter": [], "ncon": [], "nefc": []}
    keep = {}

    def cb(sim):
        stats["niter"].append(int(sim.d.solver_niter[0]))
        stats["ncon"].append(int(sim.d.ncon))
        stats["nefc"].append(int(sim.d.nefc))
        keep["sim"] = sim

    res = engine(case).run(LIGHT, SECONDS, sample_callback=cb)
    sim = keep["sim"]
    m, d = sim.m, sim.d
    total = d.timer[mujoco.mjtTimer.mjTIMER_STEP].duration
    shares = {s: d.timer[getattr(mujoco.mjtTimer, f"mjTIMER_{s}")].duration / total for s in STAGES}
    shares["COL_NARROW"] = d.timer[mujoco.mjtTimer.mjTIMER_COL_NARROW].duration / total
    flare = np.array([i for i in range(m.ngeom) if (m.geom(i).name or "").startswith("guide_flare")], int)
    return {"case": case, "outcome": res.outcome, "nv": m.nv, "shares": shares,
            "niter": float(np.mean(stats["niter"])), "ncon": float(np.mean(stats["ncon"])),
            "nefc": float(np.mean(stats["nefc"])), "flare_collision_share": collision_share(m, d, flare),
            "solvers": solver_ratios(sim) if case == "default" else None}


def main(argv=None) -> list:
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--conditions", default="", help="what else ran on the machine (printed with the figures)")
    a = ap.parse_args(argv)
    rows = [profile(c) for c in ("default", "band5mm_h5e-5")]
    lines = ([f"conditions: {a.conditions}"] if a.conditions else []) + [f"mujoco {mujoco.__version__}; light rod, 2.5 Hz, {SECONDS:g} s from the reduced orbit, oscillator drive; "
             "shares of mjTIMER_STEP in one run",
             "| stage | " + " | ".join(r["case"] for r in rows) + " |", "|---|" + "---|" * len(rows)]
    for s in STAGES + ("COL_NARROW",):
        label = "  of which COL_NARROW" if s == "COL_NARROW" else s
        lines.append(f"| {label} | " + " | ".join(f"{r['shares'][s] * 100:.1f} %" for r in rows) + " |")
    for key, fmt in (("nv", "{:d}"), ("niter", "{:.2f}"), ("ncon", "{:.1f}"), ("nefc", "{:.1f}")):
        lines.append(f"| {key} (mean per step) | " + " | ".join(fmt.format(r[key]) for r in rows) + " |")
    lines.append("| flare's share of mj_collision (median of 7 alternated rounds) | "
                 + " | ".join(f"{r['flare_collision_share'] * 100:.0f} %" for r in rows) + " |")
    lines.append("outcomes: " + ", ".join(f"{r['case']} {r['outcome']}" for r in rows))
    lines += ["", "constraint solvers, default case, 2000 steps from its final state (median of 5 alternated rounds)",
              "| solver | time / Newton's | slide qpos after 0.2 s [m] |", "|---|---|---|"]
    lines += [f"| {k} | {ratio:.2f} | {q:.9f} |" for k, ratio, q in rows[0]["solvers"]]
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_pipeline.txt").write_text("\n".join(out) + "\n")
