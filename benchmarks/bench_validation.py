"""Convergence of the closed-form validations in N and h (exp130 strip, ell = 0.4 m, gravity off):
first natural frequency (eigen and time domain) vs Euler-Bernoulli with tip and distributed mass, the
integrator's numerical damping (log decrement of the free vibration), clamped static tip deflection vs the
exact elastica at P = 5 N, and the free-fall time from ell = 0.43 m.

Run: ``python benchmarks/bench_validation.py``; output: benchmarks/bench_validation.txt.
"""
from reduced import get_preset
from mjsim import validation as v
from mjsim.builder import ModelSettings

P = get_preset("exp130")
ref = v.euler_bernoulli_frequency(0.4, P.bending_stiffness, P.rod_density, P.tip_mass)
print("EB f1 =", ref)
for n in (40, 80, 160):
    for h in (1e-4, 5e-5):
        g = v.cantilever_frequency(P, 0.4, ModelSettings(n_segments=n, timestep=h))
        print(n, h, "eigen", round(g["eigen"], 5), f"{100 * (g['eigen'] / ref - 1):+.3f}%", "time",
              round(g["time"], 5), f"{100 * (g['time'] / ref - 1):+.3f}%", "zeta_num", f"{g['zeta_numerical']:.2e}")
ref_s = v.elastica_cantilever(0.4, 5.0, P.bending_stiffness)
for n in (40, 80, 160):
    g = v.cantilever_static(P, 0.4, 5.0, ModelSettings(n_segments=n))
    print("static P=5", n, f"x {100 * (g['x_tip'] / ref_s['x_tip'] - 1):+.3f}% theta "
          f"{100 * (g['theta_tip'] / ref_s['theta_tip'] - 1):+.3f}%")
print("free fall", v.free_fall_time(P, 0.43))
