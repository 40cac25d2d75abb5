"""Convergence of the light rod's upper island edge in the chain's ds, h and contact time constant.

Protocol (ii) up (60 s hold at 2.5 Hz, then +0.05 Hz every 15 s; the paper's protocol), u_amp = 5 mm, light
rod (m_L = 0.195 kg, gamma L = 0.002 kg), members from the reduced orbit perturbed by k nm in x_tip, oscillator
drive. Every case is the N = 80 grid (ds = 10 mm) with, optionally, a band of ell in which the rod that
passes the exit is cut ``fine_factor`` times finer (``ModelSettings.fine_band``, 0.32-0.50 m: the band the
protocol sweeps from 2.5 to ~3.4 Hz with the orbit's excursion; 0.28-0.50 m for the 2.5 mm case), and a timestep / contact time constant:

======================  ============  ==========  ===========================
case                    ds at exit    h [s]       guide solref time constant
======================  ============  ==========  ===========================
uniform                 10 mm         1e-4        2e-4 s (default)
graded2                 5 mm          1e-4        2e-4 s
graded4                 2.5 mm        1e-4        2e-4 s
graded2_h5e-5           5 mm          5e-5        2e-4 s
graded2_h5e-5_tc1e-4    5 mm          5e-5        1e-4 s
======================  ============  ==========  ===========================

and the cases of ``CASES`` below that change one thing more at ds = 5 mm, h = 5e-5 s: the contact (time
constant 5e-5 s at h = 2.5e-5 s, damping ratio 0.5), the flare's radius, the rod's own mass, the strip's
thickness, the collision geometry (capsules) and the protocol's start frequency. A member that diverged (a
MuJoCo guard tripped) lost no rod: it is listed as "diverged at f" and not counted.

Beside each case, the reduced model with the chain's cell detent at that ds (``reduced.detent``, the
measured static detent of the 10, 5 or 2.5 mm cell; 8 hinge phases, ``benchmarks/bench_detent.txt``) and
the paper's model (3.65 Hz from this start). The stores of the first two cases are those of
``bench_edges_graded.py`` (same tasks, so nothing reruns).

Run: ``python benchmarks/bench_edge_convergence.py [--cases a,b] [--members K] [--jobs 2]``; output
benchmarks/bench_edge_convergence.txt (resumable stores in benchmarks/results/).
"""
import argparse
import statistics
from pathlib import Path

from reduced import get_preset
from reduced.engine import OrbitStart
from reduced.execution import Task, run_or_read
from reduced.sweep import critical_of, end_of

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.5)
PROTOCOL = dict(freq_stop=4.0, freq_step=0.05, step_seconds=15.0, hold_seconds=60.0)
BAND = (0.32, 0.50)
#: The 2.5 mm band reaches lower: an edge near the reduced model's 3.65 Hz would take ell down to ~0.3 m.
BAND4 = (0.28, 0.50)
HERE = Path(__file__).resolve().parent

#: case -> (ds at the exit [m], ModelSettings keywords, store name)
CASES = {
    "uniform": (0.01, {}, "bench_edges_uniform_N80"),
    "graded2": (0.005, {"fine_band": BAND}, "bench_edges_graded_N80"),
    "graded4": (0.0025, {"fine_band": BAND4, "fine_factor": 4}, "bench_edge_conv_graded4"),
    "graded2_h5e-5": (0.005, {"fine_band": BAND, "timestep": 5e-5}, "bench_edge_conv_graded2_h5e-5"),
    "graded2_h5e-5_tc1e-4": (0.005, {"fine_band": BAND, "timestep": 5e-5, "guide_solref": (1e-4, 1.0)},
                             "bench_edge_conv_graded2_h5e-5_tc1e-4"),
    # the stiffest contact MuJoCo allows at h = 2.5e-5 s (time constant 2 h), where the pulled sliding drag is
    # 0.067 N s/m at theta_L = 0.14 rad against 0.178 at the default contact (bench_pull_through.txt)
    "graded2_h2.5e-5_tc5e-5": (0.005, {"fine_band": BAND, "timestep": 2.5e-5, "guide_solref": (5e-5, 1.0)},
                               "bench_edge_conv_graded2_h2.5e-5_tc5e-5"),
    # the default time constant with damping ratio 0.5: 4x the contact stiffness at the same damping, which
    # halves the pulled sliding drag (bench_pull_through_contacts.txt) away from MuJoCo's 2 h floor
    "graded2_h5e-5_dr0.5": (0.005, {"fine_band": BAND, "timestep": 5e-5, "guide_solref": (2e-4, 0.5)},
                            "bench_edge_conv_graded2_h5e-5_dr0.5"),
    # what the contact and the integrator leave alone: the flare's radius (0.6 m by default) and the rod's own
    # mass (2 g; the reduced model's rod is massless)
    "graded2_h5e-5_flare1.2": (0.005, {"fine_band": BAND, "timestep": 5e-5, "guide_flare_radius": 1.2},
                               "bench_edge_conv_graded2_h5e-5_flare1.2"),
    "graded2_h5e-5_rod0.5g": (0.005, {"fine_band": BAND, "timestep": 5e-5, "rod_mass": 0.0005},
                              "bench_edge_conv_graded2_h5e-5_rod0.5g"),
    # the contact geometry, which the reduced model has none of: the strip's thickness H (2.04 mm; the node
    # spheres' diameter and the channel's width, B and the mass unchanged) halved, and the rod colliding as
    # its segment capsules instead of node spheres (both keep the static exit force within 0.2 % of
    # P sin theta_L at 0.44 m, 4 N)
    "graded2_h5e-5_thick1": (0.005, {"fine_band": BAND, "timestep": 5e-5, "rod_thickness": 1.02e-3},
                             "bench_edge_conv_graded2_h5e-5_thick1"),
    "graded2_h5e-5_capsules": (0.005, {"fine_band": BAND, "timestep": 5e-5, "collision": "capsules"},
                               "bench_edge_conv_graded2_h5e-5_capsules"),
    # the exit as one smooth geom per wall (a capsule of radius R_f whose rounded top is the lip) instead of box
    # walls handing the rod to an ellipsoidal flare: the pulled sliding drag 0.044 instead of 0.113 N s/m at
    # theta_L = 0.265 rad, the cell ripple the same (benchmarks/bench_contact_drag.txt)
    "graded2_h5e-5_capexit": (0.005, {"fine_band": BAND, "timestep": 5e-5, "guide_exit_shape": "capsule"},
                              "bench_edge_conv_graded2_h5e-5_capexit"),
    # ... with the contacts made harder too (time constant and h halved): the path to hard contacts
    "graded2_h2.5e-5_tc1e-4_capexit": (0.005, {"fine_band": BAND, "timestep": 2.5e-5, "guide_solref": (1e-4, 1.0),
                                                "guide_exit_shape": "capsule"},
                                       "bench_edge_conv_graded2_h2.5e-5_tc1e-4_capexit"),
    # ... and at 2.5 mm
    "graded4_h5e-5_capexit": (0.0025, {"fine_band": BAND4, "fine_factor": 4, "timestep": 5e-5,
                                       "guide_exit_shape": "capsule"}, "bench_edge_conv_graded4_h5e-5_capexit"),
    # the exit as one convex mesh per wall: the wall's flat side and the default flare's bounded ellipse in one
    # geom (no hand-over, and nothing above 50 mm touches the rod, where the capsule's lip reaches 0.23 m): the
    # pulled drag 0.046 instead of 0.113 N s/m, the static force within 0.04 % (benchmarks/bench_contact_drag.txt)
    "graded2_h5e-5_meshexit": (0.005, {"fine_band": BAND, "timestep": 5e-5, "guide_exit_shape": "mesh"},
                               "bench_edge_conv_graded2_h5e-5_meshexit"),
    # the start's history: the protocol from the reduced orbit at 2.0 Hz instead of 2.5 Hz, so that the chain
    # reaches 2.5 Hz after 10 steps on its own orbit rather than 60 s after the reduced model's (the band
    # reaches up to 0.56 m: the 2.0 Hz orbit spans 0.49-0.52 m)
    "graded2_h5e-5_from2.0": (0.005, {"fine_band": (0.32, 0.56), "timestep": 5e-5, "start_freq": 2.0},
                              "bench_edge_conv_graded2_h5e-5_from2.0"),
}

#: case keywords that change the physical parameters rather than the model settings -> the parameter
PARAM_KEYS = {"rod_mass": "rod_mass", "rod_thickness": "rod_thickness", "start_freq": "freq"}


def engine(case: str):
    from mjsim.builder import GuideSettings, ModelSettings
    from mjsim.engine import MujocoEngine
    kw = dict(CASES[case][1])
    for k in PARAM_KEYS:
        kw.pop(k, None)
    guide = {k: kw.pop(g) for g, k in (("guide_solref", "solref"), ("guide_flare_radius", "flare_radius"),
                                       ("guide_exit_shape", "exit_shape")) if g in kw}
    if guide:
        kw["guide"] = GuideSettings(**guide)
    return MujocoEngine(settings=ModelSettings(n_segments=80, **kw))


def params_for(case: str):
    """The light rod, with the case's rod mass, strip thickness or protocol start frequency where it sets one
    (the tip mass unchanged)."""
    changes = {name: CASES[case][1][k] for k, name in PARAM_KEYS.items() if k in CASES[case][1]}
    return LIGHT.replace(**changes) if changes else LIGHT


def tasks_for(case: str, members: int) -> list:
    eng = engine(case)
    return [Task(f"up-k{k}", "reduced.tasks:protocol",
                 dict(engine=eng, params=params_for(case), kind="frequency", start=OrbitStart(tip_offset=k * 1e-9),
                      label="light up graded", **PROTOCOL))
            for k in range(members)]


def _previous_rows(path: Path) -> dict:
    """{case: its table row} from an earlier output (empty where there is none)."""
    if not path.exists():
        return {}
    out = {}
    for line in path.read_text().splitlines():
        cells = [c.strip() for c in line.split("|")]
        if len(cells) > 2 and cells[1] in CASES:
            out[cells[1]] = line
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--members", type=int, default=4)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="run nothing: tabulate what the stores hold")
    a = ap.parse_args(argv)
    from bench_detent import detent_up_edges
    lines = ["light rod, protocol (ii) up from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s), u_amp = 5 mm, "
             "oscillator drive, N = 80 grid; members start k nm apart in x_tip",
             "| case | ds at exit | h [s] | solref time constant [s] | members lost | lost at [Hz] | median | "
             "reduced + detent at that ds: median (min-max) [Hz] |",
             "|---|---|---|---|---|---|---|---|"]
    detent_cache = {}
    cases = [c.strip() for c in a.cases.split(",") if c.strip()]
    for case in cases:
        ds, kw, store_name = CASES[case]
        store = HERE / "results" / store_name
        tasks = tasks_for(case, a.members)
        outs = run_or_read(tasks, store, report_only=a.report_only, jobs=a.jobs, progress=True,
                           desc=f"up edge, {case}").outcomes
        rows = [outs[t.key].value["row"] for t in tasks if t.key in outs and outs[t.key].status == "done"]
        # a member that diverged (a MuJoCo guard tripped) lost nothing: it is listed apart, not counted
        crit = [c for c in map(critical_of, rows) if c is not None]
        failed = [end_of(r) for r in rows if r["outcome"] == "diverged"]
        if ds not in detent_cache:
            detent_cache[ds] = detent_up_edges(ds)
        det = detent_cache[ds]
        h = kw.get("timestep", 1e-4)
        tc = kw.get("guide_solref", (2e-4, 1.0))[0]
        med = f"{statistics.median(crit):.3f}" if crit else "-"
        values = [f"{c:.2f}" for c in crit] + [f"diverged at {c:.2f}" for c in failed]
        lines.append(f"| {case} | {ds * 1e3:g} mm | {h:g} | {tc:g} | {len(crit)} | "
                     f"{', '.join(values) or '-'} | {med} | "
                     f"{statistics.median(det):.3f} ({min(det):.2f}-{max(det):.2f}) |")
        print(lines[-1], flush=True)
    # the cases not run here keep their rows from the previous output (in the table's case order)
    previous = _previous_rows(HERE / "bench_edge_convergence.txt")
    kept = [c for c in CASES if c not in cases and c in previous]
    rows = {c: previous[c] for c in kept}
    rows.update({c: l for c, l in zip(cases, lines[3:])})
    lines[3:] = [rows[c] for c in CASES if c in rows]
    lines.append("paper's model (no detent) from the same start: 3.65 Hz; each ds's detent is its own measured static "
                 "table (reduced.detent.Detent.for_chain, benchmarks/bench_eshelby.txt)")
    lines.append("the detent column is one start per hinge phase; with a detent the reduced model's edge moves with "
                 "rounding-level perturbations of its start (bench_detent.txt), so rows computed on different builds "
                 "differ within that spread")
    if kept:
        lines.append("rows kept from the previous output, not rerun by this invocation: " + ", ".join(kept))
    if set(CASES) - set(cases) - set(kept):
        lines.append("not in this table: " + ", ".join(c for c in CASES if c not in cases and c not in kept))
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_edge_convergence.txt").write_text("\n".join(out) + "\n")
