"""Does the chain's pulled exit drag grow with the exit's segments refined, as its orbit-fitted drag does?

The drag fitted on the chain's own orbit (:func:`reduced.detent.fit_exit_force`, 2.25 Hz) is 0.079 / 0.106 /
0.132 N s/m at theta_L = 0 with 5 / 2.5 / 1.25 mm segments where the rod passes the exit
(``bench_ripple_slow_mode.txt``). The frictionless sleeve has no drag: it is the guide contacts' dissipation.
Here the same three chains are pulled through the guide at constant speed under a dead tip load
(:func:`mjsim.pull.exit_pull_through`, the cross-check's own pull task at ell = 0.44 m and 4 and 7 N, theta_L
about 0.27 and 0.44 rad): the drag from the pull's force (out against in) and the contacts' own dissipation
over v^2.

Run: ``python benchmarks/bench_drag_ds.py [--jobs 2] [--report-only]`` (6 pulls, 8 minutes on 2 cores);
output ``benchmarks/bench_drag_ds.txt``, store ``benchmarks/results/bench_drag_ds``.
"""
import dataclasses
import time
from pathlib import Path

import bench_args
from mjsim.crosscheck import CrosscheckConfig, light_tasks

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_drag_ds"
FACTORS = (2, 4, 8)                      # fine_factor: 5, 2.5, 1.25 mm at the exit
PULLS = ("light-pull-mujoco-0.440-4", "light-pull-mujoco-0.440-7")


def tasks(cfg: CrosscheckConfig) -> list:
    """(fine_factor, task) of each pull of PULLS on each chain of FACTORS."""
    out = []
    for k in FACTORS:
        c = dataclasses.replace(cfg, fine_factor=k)
        out += [(k, dataclasses.replace(t, key=f"ff{k}-{t.key}")) for t in light_tasks(c)[0] if t.key in PULLS]
    return out


def main(argv=None) -> list:
    a = bench_args.parse(argv, __doc__)
    cfg = CrosscheckConfig()
    wall = time.perf_counter()
    runs = tasks(cfg)
    outs = bench_args.outcomes([t for _, t in runs], STORE, a, "pulls")
    lines = [f"light rod; chains at the cross-check's defaults ({cfg.numerics()}) but for the exit's segments; pulls "
             f"at {cfg.pull_speed:g} m/s over {cfg.pull_cells} cells after {cfg.pull_settle_seconds:g} s of settling",
             "| exit ds [mm] | ell [m] | P [N] | theta_L [rad] | drag (force) [N s/m] | contacts' dissipation / v^2 "
             "[N s/m] | hinge dampers / v^2 [N s/m] |", "|---|---|---|---|---|---|---|"]
    for k, t in runs:
        o = outs.get(t.key)
        ds_mm = cfg.exit_ds() * 2 / k * 1e3
        if o is None or o.status != "done":
            lines.append(f"| {ds_mm:g} | {t.kwargs['ell']:g} | {t.kwargs['tip_force']:g} | not run | | | |")
            continue
        v = o.value
        lines.append(f"| {ds_mm:g} | {v['ell']:g} | {v['tip_force']:g} | {v['theta_tip']:.3f} | {v['drag']:.4f} ± "
                     f"{v['drag_error']:.4f} | {v['contact_drag']:.4f} | {v['hinge_drag']:.4f} |")
    return lines + ["", f"(wall {time.perf_counter() - wall:.0f} s)"]


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_drag_ds.txt").write_text("\n".join(out) + "\n")
