"""The real rod reached by continuation in rod mass (as bench_real_rod.py C), at other segment lengths:
N = 40 and 160 (ds = 20 and 5 mm; N = 80 is in bench_real_rod.txt / bench_real_rod_long.txt).

Run: ``python benchmarks/bench_real_rod_ds.py [N ...]``; output: benchmarks/bench_real_rod_ds.txt.
"""
import sys
import tempfile
from pathlib import Path

from reduced import get_preset
from mjsim.simulate import run_mujoco, reduced_orbit_state

from bench_real_rod import line, TOTAL, STEP_TIME, DURATION


def main():
    ns = [int(a) for a in sys.argv[1:]] or [40, 160]
    exp130 = get_preset("exp130")
    light = exp130.replace(tip_mass=TOTAL - 0.002, rod_mass=0.002)
    ini, _ = reduced_orbit_state(light, 2000)
    print("| run | outcome | t up [s] | ell_mean [m] | ell range [m] | strobe spread | mean axial contact force [N] "
          "| max abs theta_tip [rad] | wall [s] |\n|---|---|---|---|---|---|---|---|---|")
    for n in ns:
        with tempfile.TemporaryDirectory() as tmp:
            state = Path(tmp) / "state"
            start = "reduced"
            masses = [0.002, 0.010, 0.020, 0.030, 0.040, 0.050, 0.060, 0.067]
            for i, rod in enumerate(masses):
                p = exp130.replace(tip_mass=TOTAL - rod, rod_mass=rod)
                dur = STEP_TIME if i < len(masses) - 1 else DURATION
                r = run_mujoco(p, dur, start=start, initial=ini if start == "reduced" else None,
                               state_out=state, n_segments=n)
                if r.outcome != "sustained" or i == len(masses) - 1:
                    line(f"N = {n}, continuation, gamma L = {1e3 * rod:.0f} g ({dur:.0f} s)", r)
                if r.outcome != "sustained":
                    break
                start = state.with_suffix(".npz")


if __name__ == "__main__":
    main()
