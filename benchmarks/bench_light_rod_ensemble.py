"""How robust is the light-rod validation? The same 40 s run from rounding-level perturbed starts.

Light rod (m_L = 0.195 kg, gamma L = 0.002 kg), 5 mm, 2.5 Hz, zeta = 0.005, N = 80, started on the
reduced orbit with the tip position shifted by k * 1e-9 m (k = 0..K-1). The reduced model is periodic
there (ell_mean 0.43731 m); the chain is quasi-periodic and, as found on the real rod, sensitive to
rounding-level changes. Reports outcome, time up and ell_mean per member.

Run:  python benchmarks/bench_light_rod_ensemble.py [K] [collision_window: 0/1]   (~1 min per member)
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import mjsim.simulate as S  # noqa: E402
from reduced import get_preset  # noqa: E402
from reduced.analysis import window_stats  # noqa: E402


def main(k_members: int = 4, window: bool = False):
    p = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002)
    base, _ = S.reduced_orbit_state(p, 2000)
    orig = S.Simulation.__init__

    def init(self, *a, **kw):
        kw["collision_window"] = window
        orig(self, *a, **kw)

    S.Simulation.__init__ = init
    print(f"light rod, N = 80, 40 s, collision_window = {window}; reduced ell_mean = 0.43731 m")
    print("| k (x_tip + k nm) | outcome | t up [s] | ell_mean while up [m] | vs reduced | wall / sim |")
    print("|---|---|---|---|---|---|")
    for k in range(k_members):
        ini = dataclasses.replace(base, x=base.x + k * 1e-9)
        r = S.run_mujoco(p, 40.0, start="reduced", initial=ini, n_segments=80)
        up = r.t_event - r.t[0] if r.t_event is not None else r.t[-1] - r.t[0]
        try:
            e = window_stats(r.t, r.ell, p.freq, 60)["ell_mean"] if r.outcome == "sustained" else \
                window_stats(r.t[r.t < r.t[-1] - 1.0], r.ell[r.t < r.t[-1] - 1.0], p.freq, 60)["ell_mean"]
        except ValueError:
            e = float("nan")
        print(f"| {k} | {r.outcome} | {up:.2f} | {e:.5f} | {100 * (e / 0.43731 - 1):+.2f} % | "
              f"{r.metadata['wall_time'] / r.metadata['sim_time']:.2f} |", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4, bool(int(sys.argv[2])) if len(sys.argv) > 2 else False)
