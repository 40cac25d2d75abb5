"""Static emergent configurational force against guide design, ds and load (issue 3 acceptance).

exp130 strip (B = 1.4363 N m^2, gamma = 0.084 kg/m), gravity off, sleeve fixed, dead transverse tip
load P, nominal ell = 0.4 m, rod slid through ``N_CELLS`` segment lengths in 0.5 mm steps, each position
settled. force_exact = P sin(theta_L) (exact for any frictionless fixed sleeve), force_sharp = M^2/(2B)
with M measured at the nominal exit, force_mean = cell average of the summed guide contact forces along
the sleeve axis. exit shift = (M_nominal - sqrt(2 B force_exact)) / P: how far above the nominal exit a
sharp exit would have to sit to give force_exact with the measured moment field (dM/ds ~ P);
negative = below. When the rod wraps the flare (R_f < 1/kappa) this is no exit position: on a curved guide
the axial force is M_dep^2/(2B) + P sin(theta_dep) at the departure point.
-dPi/d(ell): the slope of the total potential (hinges + guide springs - P x_tip) over whole cells, the
energy the guide releases per unit length; snap gap = (-dPi/d(ell) - force_mean) / force_exact, the energy
released in snap-throughs between samples, which the sampled force cannot see.

Run: ``python benchmarks/bench_eshelby.py``; output: benchmarks/bench_eshelby.txt.
"""
import math
import time

from mjsim.builder import GuideSettings
from mjsim.validation import eshelby_static_for_rod as eshelby_static

N_CELLS = 2
LOADS = (1.8, 5.0, 8.5, 12.0)   # [N]: theta_tip ~ 0.1, 0.27, 0.44, 0.58 rad at ell = 0.4 m
SOFT = (0.99, 0.99, 0.001, 0.5, 2.0)
SOFTER = (0.9, 0.9, 0.001, 0.5, 2.0)
DESIGNS = {
    "default: walls topped at the vertex of a flare R 0.6 m, d 0.9999": GuideSettings(),
    "previous default: walls topped 2 mm below the vertex": GuideSettings(wall_top=-0.002),
    "capsule walls, lip R 0.6 m": GuideSettings(exit_shape="capsule"),
    "capsule walls, lip R 2 m (unbounded: the rod wraps it)": GuideSettings(exit_shape="capsule", flare_radius=2.0),
    "flare R 1.0 m, flare d 0.99": GuideSettings(flare_radius=1.0, flare_solimp=SOFT),
}
#: the designs of the first table (sharp exit, soft mouth) are in MOUTH_ONLY and in the committed history
#: of bench_eshelby.txt; they snap or stick and were dropped from the default run


def row(name, n, P, g):
    t = time.perf_counter()
    r = eshelby_static(0.4, P, n_segments=n, settings=None if g is None else None, n_cells=N_CELLS,
                       **({} if g is None else {"guide": g}))
    B = 1.4363
    m_nom = math.sqrt(2 * B * r["force_sharp"])
    shift = (m_nom - math.sqrt(2 * B * r["force_exact"])) / P
    print(f"| {name} | {1e3 * r['ds']:.1f} | {P:.1f} | {r['theta_tip']:.3f} | {r['force_exact']:.4f} | "
          f"{r['force_sharp']:.4f} | {r['force_mean']:.4f} | {100 * r['mean_rel_error']:+.2f} % | "
          f"{100 * r['detent_peak_to_peak_rel']:.1f} % | {100 * r['energy_rel_error']:+.2f} % | "
          f"{100 * (r['force_energy'] - r['force_mean']) / r['force_exact']:+.2f} % | "
          f"{1e3 * shift:+.1f} | {1e3 * r['max_penetration']:.4f} | "
          f"{time.perf_counter() - t:.0f} |", flush=True)


#: Soft mouth without a flare (run with ``python bench_eshelby.py mouth``; one cell): vertical walls give
#: horizontal contact normals, so the axial force can only come from the corner at the exit.
MOUTH_ONLY = {f"no flare, 50 mm mouth, d {d}": GuideSettings(flare_radius=0.0, mouth_height=0.05,
                                                           mouth_solimp=(d, d, 0.001, 0.5, 2.0))
              for d in (0.99, 0.9, 0.7)}


def compliant_rows():
    """Every guide contact a linear spring of absolute stiffness K per node (solref = (-k, -b) with constant
    impedance d = 0.5, k scaled by the node's MuJoCo inverse weight), capsule walls with a lip of R 0.6 m
    (one geom per side, so no two geoms overlap a node). Run with ``python bench_eshelby.py compliant``."""
    import mjsim.validation as V
    orig = V.build_model
    for K in (2e4, 5e4):
        def patched(p, st, **kw):
            b = orig(p, st, **kw)
            m = b.model
            node_body = m.geom_bodyid[b.node_geoms[len(b.node_geoms) // 2]]
            a_hat = m.body_invweight0[node_body, 0] + m.body_invweight0[m.geom_bodyid[b.guide_geoms[0]], 0]
            k = K * a_hat   # f = d k r / ((1 - d) A_hat) = K r with d = 0.5
            for g in b.guide_geoms:
                m.geom_solref[g] = (-k, -2.0 * math.sqrt(k))
                m.geom_solimp[g] = (0.5, 0.5, 0.001, 0.5, 2.0)
            return b
        V.build_model = patched
        try:
            for P in (1.8, 5.0, 12.0):
                row(f"compliant capsule walls, lip R 0.6 m, K = {K:.0e} N/m", 80, P, GuideSettings(exit_shape="capsule"))
        finally:
            V.build_model = orig


def main():
    import sys
    if sys.argv[1:] == ["compliant"]:
        import mjsim.simulate as S
        S.Simulation._pen_limit = 0.02   # the springs deflect up to ~0.5 mm by design
        compliant_rows()
        return
    if sys.argv[1:] == ["mouth"]:
        global N_CELLS
        N_CELLS = 1
        for name, g in MOUTH_ONLY.items():
            for P in (1.8, 8.5):
                row(name, 80, P, g)
        return
    print(f"ell = 0.4 m, {N_CELLS} cells in 0.5 mm steps")
    print("| guide | ds [mm] | P [N] | theta_tip [rad] | force_exact [N] | force_sharp [N] | force_mean [N] "
          "| mean vs exact | detent p-p | -dPi/d(ell) vs exact | snap gap | exit shift [mm] | max penetration [mm] "
          "| wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, g in DESIGNS.items():
        for P in LOADS:
            row(name, 80, P, g)
    for n in (160, 320):
        for P in LOADS:
            row(f"default, ds = {400 / n:g} mm", n, P, GuideSettings())


if __name__ == "__main__":
    main()
