"""How long the real rod stays up once reached by continuation, and how that moves with hinge damping,
exit geometry and drive frequency (exp130, u_amp = 5 mm, zeta = 0.005, N = 80).

The exp130 state is reached as in bench_real_rod.py C (rod mass 2 -> 67 g at a fixed total of 0.197 kg,
STEP_TIME seconds per step, state carried over at whole periods). From that state, each variant runs on
(the model structure is unchanged, only the physics or guide contacts differ):
  baseline LONG s; hinge damping c = 2e-5 and 2e-4 s (per hinge c B / ds); flare R = 1.0 m and 0.45 m;
  freq 2.3 and 2.7 Hz (continuation in freq from the 2.5 Hz state).

Run: ``python benchmarks/bench_real_rod_long.py``; output: benchmarks/bench_real_rod_long.txt.
"""
import tempfile
from pathlib import Path

from reduced import get_preset
from mjsim.builder import GuideSettings
from mjsim.simulate import run_mujoco, reduced_orbit_state, load_state

from bench_real_rod import line, TOTAL, STEP_TIME

LONG = 60.0
VARIANT = 30.0


def main():
    exp130 = get_preset("exp130")
    light = exp130.replace(tip_mass=TOTAL - 0.002, rod_mass=0.002)
    ini, _ = reduced_orbit_state(light, 2000)
    print("| run | outcome | t up [s] | ell_mean [m] | ell range [m] | strobe spread | mean axial contact force [N] "
          "| max abs theta_tip [rad] | wall [s] |\n|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        state = Path(tmp) / "state"
        start = "reduced"
        for rod in [0.002, 0.010, 0.020, 0.030, 0.040, 0.050, 0.060, 0.067]:
            p = exp130.replace(tip_mass=TOTAL - rod, rod_mass=rod)
            r = run_mujoco(p, STEP_TIME, start=start, initial=ini if start == "reduced" else None, state_out=state)
            if r.outcome != "sustained":
                line(f"continuation lost at gamma L = {1e3 * rod:.0f} g", r)
                return
            start = state.with_suffix(".npz")
        print(f"(exp130 reached by continuation at t = {r.t[-1]:.1f} s)")
        line(f"exp130 baseline, {LONG:.0f} s", run_mujoco(exp130, LONG, start=start))
        for c in (2e-5, 2e-4):
            meta = load_state(start)
            st = meta["settings"].replace(hinge_damping=c)
            line(f"hinge damping c = {c:g} s, {VARIANT:.0f} s", run_mujoco(exp130, VARIANT, start=_resave(start, st, tmp)))
        for R in (1.0, 0.45):
            meta = load_state(start)
            st = meta["settings"].replace(guide=GuideSettings(flare_radius=R))
            line(f"flare R = {R} m, {VARIANT:.0f} s", run_mujoco(exp130, VARIANT, start=_resave(start, st, tmp)))
        for f in (2.3, 2.7):
            line(f"freq = {f} Hz (continued from 2.5 Hz), {VARIANT:.0f} s",
                 run_mujoco(exp130.replace(freq=f), VARIANT, start=start))


def _resave(start, settings, tmp):
    """The same state with other model settings (same structure), as a new state file."""
    import json
    import numpy as np
    from dataclasses import asdict
    meta = json.loads(Path(start).with_suffix(".json").read_text())
    meta["settings"] = asdict(settings)
    out = Path(tmp) / f"variant_{abs(hash(str(meta['settings']))) % 10**8}"
    with np.load(start) as z:
        np.savez(out.with_suffix(".npz"), state=z["state"])
    out.with_suffix(".json").write_text(json.dumps(meta))
    return out.with_suffix(".npz")


if __name__ == "__main__":
    main()
