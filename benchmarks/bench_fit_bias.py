"""Why the uniform Delta m fitted to the chain (8 g) lies below Rayleigh's 33/140 gamma ell (~10 g).

exp130 at 2.5 Hz, u = 5 mm. A uniform Delta m is the reduced model with m = m_L + Delta m in its weight and
both inertias; it is fitted (``reduced.fit.best_fit_delta_mass``, bisection to 1e-6 m) to

1. each reduced rule's own ell_mean: the uniform equivalent of the rule;
2. the chain's ell_mean (0.4936 m, benchmarks/bench_lumping_elastica.txt): the raw fit of 8 g;
3. the chain's ell_mean divided by its light-rod bias at the same frequency, the chain's ell_mean over the
   reduced model's for a 2 g rod (0.4401 / 0.4373 m, the same file, section 6): a bias of the exit that
   has nothing to do with the rod's mass (the flare wrap and the integrator's damping,
   ``mjsim.crosscheck.error_budget``).

Since ell ~ m^(-1/3) near the island's centre, a height bias b reads as a mass change of about -3 b m:
the raw fit charges the exit's bias to the rod.

Run:  .venv/bin/python benchmarks/bench_fit_bias.py   (about a minute; output bench_fit_bias.txt)
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from reduced.engine import OrbitStart, ReducedEngine  # noqa: E402
from reduced.fit import best_fit_delta_mass  # noqa: E402
from reduced.parameters import RAYLEIGH_FACTOR, get_preset  # noqa: E402
from reduced.tasks import height  # noqa: E402

DURATION, PERIODS = 40.0, 60              # as the cross-check's height rows
CHAIN_REAL = 0.4936                       # [m] exp130, 2.5 Hz, N = 80, mass continuation
CHAIN_LIGHT, REDUCED_LIGHT = 0.4401, 0.4373   # [m] light rod (195 g + 2 g), 2.5 Hz


def main() -> None:
    t0 = time.time()
    p = get_preset("exp130", freq=2.5)
    fit = lambda target: best_fit_delta_mass(p, target, duration=DURATION, average_periods=PERIODS)  # noqa: E731
    print("Uniform Delta m fits, exp130 (m_L = 130 g, gamma L = 67 g), 2.5 Hz, u = 5 mm, zeta = 0.005")
    print(f"reduced: OrbitStart, {DURATION:g} s, last {PERIODS} periods; Delta m to |ell - target| < 1e-6 m\n")
    print("1. the uniform equivalent of each rule [g]")
    for rule in ("rayleigh", "elastica", "none"):
        e = height(ReducedEngine(), p.replace(lumping=rule), OrbitStart(), DURATION, PERIODS)["row"]["ell_mean"]
        print(f"   {rule:9s} ell_mean {e:.5f} m  ->  uniform Delta m {fit(e) * 1e3:6.2f} g")
    ray = RAYLEIGH_FACTOR * p.rod_density * CHAIN_REAL
    print(f"   (33/140 gamma ell at the chain's ell: {ray * 1e3:.2f} g, but 'rayleigh' also keeps the weight "
          "m_L + gamma L, so its uniform equivalent is larger)\n")
    bias = CHAIN_LIGHT / REDUCED_LIGHT - 1.0
    raw = fit(CHAIN_REAL)
    corr = fit(CHAIN_REAL / (1.0 + bias))
    print("2. the chain")
    print(f"   raw fit to ell_mean {CHAIN_REAL:.4f} m:                               {raw * 1e3:6.2f} g")
    print(f"   light-rod bias b = {CHAIN_LIGHT:.4f} / {REDUCED_LIGHT:.4f} - 1 = {bias * 100:+.2f} %")
    print(f"   fit to ell_mean / (1 + b) = {CHAIN_REAL / (1 + bias):.4f} m:                  {corr * 1e3:6.2f} g")
    print(f"   -3 b m estimate of the bias's share: {-3 * bias * (p.tip_mass + raw) * 1e3:+.2f} g; "
          f"measured {(raw - corr) * 1e3:+.2f} g")
    print(f"\n(wall {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
