"""What sets the guide contacts' sliding drag, and does it vanish when the contacts are made hard?

The chain's exit drag (0.113 / 0.140 / 0.166 N s/m pulled at theta_L = 0.265 rad with 5 / 2.5 / 1.25 mm
segments where the rod passes the exit, ``bench_drag_ds.txt``) is what the guide's contacts dissipate: the
frictionless sleeve has none. A MuJoCo contact is a spring-damper set by solref = (time constant tc, damping
ratio zeta) in acceleration units (stiffness k = 1 / (tc zeta)^2 and damping b = 2 / tc per unit effective mass,
for solimp's d near 1), so the contact's relaxation time is tau = b / k = 2 tc zeta^2. The light rod is pulled
through the guide (:func:`mjsim.pull.exit_pull_through`, the cross-check's pull at ell = 0.44 m, P = 4 N,
0.05 m/s over 8 cells), with the contacts' dissipation resolved by guide geom and contact height
(``profile=True``) and the cell ripple the pull meets:

1. at 5 mm, b and k apart: b doubled at the same k (solref (1e-4, 2)), k four times at the same b
   ((2e-4, 0.5)), a softer impedance (solimp d = 0.99);
2. tc halved twice with h = tc / 4 (the cross-check's ratio) at each of the three ds: the drag over tc;
3. where the contacts dissipate: the walls, the wall's top millimetres, the flare;
5. the exit as one geom per wall, where no contact hands the rod from one geom to another:
   ``GuideSettings.exit_shape = 'capsule'`` (its lip a half circle of R_f) and ``'mesh'`` (one convex mesh, the
   wall's flat side and the default's bounded flare);
4. what it does to the upper island edge: the reduced model with the flare and each chain's orbit-fitted drag
   (``bench_ripple_slow_mode``'s fits at tc = 2e-4 s), scaled by the pulls' drag at each tc (and exit) over
   the ellipsoid exit's at 2e-4 s, down to the hard-contact limit (no drag); protocol (ii) up from the 2.5 Hz
   orbit, one member each. The capsule exit's rows wrap the tall flare of its lip (``CrosscheckConfig.flare``:
   R_f = 0.6 m, c = 0.5 m) and add its no-drag row (the lip alone). The chain's own edges at some of these
   numerics are in ``bench_edge_convergence.txt``;
6. where the guide touches the rod on the 2 Hz orbit with each exit (``mjsim.reach``): the ellipsoid's flare
   ends 50 mm above the exit, the capsule's lip rises 0.6 m beside the free rod, and the orbit's height
   against the reduced model's with each exit's flare;
7. the mesh exit's chain (``bench_edge_convergence`` case graded2_h5e-5_meshexit, read from its store) step by
   step against the drag model of section 4 on the same flare, and that model with the 5 mm chain's fitted cell
   ripple too (8 ripple phases).

Section 0 lists the exit's loaded contacts at rest under the load (force, depth, stiffness).

Run: ``python benchmarks/bench_contact_drag.py [--jobs 2] [--report-only]`` (19 pulls, about 35 minutes on
2 cores, then 26 reduced protocols and the three orbits of section 6, about 5 minutes); output ``benchmarks/bench_contact_drag.txt``, store ``benchmarks/results/bench_contact_drag``.
"""
import dataclasses
import time
from pathlib import Path

import numpy as np

import bench_args
from bench_ripple_slow_mode import chain_fits
from mjsim.crosscheck import EXIT_SHAPES, CrosscheckConfig
from mjsim.pull import PROFILE_EDGES, settled_bent_rod
from mjsim.reach import contact_reach
from mjsim.simulation import GUIDE_KINDS
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_contact_drag"
ELL, LOAD = 0.44, 4.0                    # [m], [N]: the cross-check's pull at theta_L ~ 0.265 rad
#: name: (fine_factor, solref time constant tc [s], damping ratio zeta, timestep h [s], solimp d, the guide's
#: exit_shape), longest first
VARIANTS = {
    "tc5e-5-1.25mm": (8, 5e-5, 1.0, 1.25e-5, 0.9999, "ellipsoid"),
    "tc1e-4-1.25mm": (8, 1e-4, 1.0, 2.5e-5, 0.9999, "ellipsoid"),
    "tc5e-5-2.5mm": (4, 5e-5, 1.0, 1.25e-5, 0.9999, "ellipsoid"),
    "tc5e-5-5mm": (2, 5e-5, 1.0, 1.25e-5, 0.9999, "ellipsoid"),
    "tc2e-4-1.25mm": (8, 2e-4, 1.0, 5e-5, 0.9999, "ellipsoid"),
    "tc1e-4-2.5mm": (4, 1e-4, 1.0, 2.5e-5, 0.9999, "ellipsoid"),
    "tc1e-4-5mm": (2, 1e-4, 1.0, 2.5e-5, 0.9999, "ellipsoid"),
    "tc2e-4-2.5mm": (4, 2e-4, 1.0, 5e-5, 0.9999, "ellipsoid"),
    "d0.99-5mm": (2, 2e-4, 1.0, 5e-5, 0.99, "ellipsoid"),
    "k4x-5mm": (2, 2e-4, 0.5, 5e-5, 0.9999, "ellipsoid"),
    "b2x-5mm": (2, 1e-4, 2.0, 5e-5, 0.9999, "ellipsoid"),
    "tc2e-4-5mm": (2, 2e-4, 1.0, 5e-5, 0.9999, "ellipsoid"),
    "capsule-1.25mm": (8, 2e-4, 1.0, 5e-5, 0.9999, "capsule"),
    "capsule-tc1e-4-5mm": (2, 1e-4, 1.0, 2.5e-5, 0.9999, "capsule"),
    "capsule-2.5mm": (4, 2e-4, 1.0, 5e-5, 0.9999, "capsule"),
    "capsule-5mm": (2, 2e-4, 1.0, 5e-5, 0.9999, "capsule"),
    "mesh-1.25mm": (8, 2e-4, 1.0, 5e-5, 0.9999, "mesh"),
    "mesh-2.5mm": (4, 2e-4, 1.0, 5e-5, 0.9999, "mesh"),
    "mesh-5mm": (2, 2e-4, 1.0, 5e-5, 0.9999, "mesh"),
}
#: Height bands [m] of the dissipation's location: deep in the walls, the walls' top millimetres, the flare's
#: first 3 mm, the rest of the flare.
BANDS = (("walls below -2 mm", -1.0, -0.002), ("walls' top 2 mm", -0.002, 0.0), ("flare (or lip) 0-3 mm", 0.0, 0.003),
         ("flare (or lip) above 3 mm", 0.003, 1.0))


def settings_of(cfg: CrosscheckConfig, variant: tuple):
    """The chain's ModelSettings of one VARIANTS entry."""
    ff, tc, zeta, h, dimp, shape = variant
    st = dataclasses.replace(cfg, fine_factor=ff, timestep=h).model_settings()
    g = st.guide
    return st.replace(guide=dataclasses.replace(g, solref=(tc, zeta), solimp=(dimp, dimp) + tuple(g.solimp[2:]),
                                                exit_shape=shape))


def tasks(cfg: CrosscheckConfig) -> list:
    p = cfg.light_params()
    return [Task(f"pull-{name}", "mjsim.crosscheck:pull_task",
                 dict(params=p, settings=settings_of(cfg, v), ell=ELL, tip_force=LOAD, speed=cfg.pull_speed,
                      cells=cfg.pull_cells, settle_time=cfg.pull_settle_seconds, profile=True))
            for name, v in VARIANTS.items()]


def exit_contacts_task(params, settings, ell: float, tip_force: float, settle_time: float) -> dict:
    """Section 0's task: the guide's contacts of the bent rod settled at ``ell`` under ``tip_force``
    (:func:`mjsim.pull.settled_bent_rod`), those of 1 N or more by height, and the sum of all normal forces."""
    c = settled_bent_rod(params, settings, ell, tip_force, settle_time)
    c = c.guide_contacts(c.d.qvel)
    keep = np.argsort(c.height)
    keep = keep[c.force[keep] >= 1.0]
    return {"height": c.height[keep].tolist(), "kind": [GUIDE_KINDS[k] for k in c.kind[keep]],
            "force": c.force[keep].tolist(), "depth": c.depth[keep].tolist(), "force_sum": float(c.force.sum())}


def relaxation_time(tc: float, zeta: float) -> float:
    """The contact's relaxation time b / k = 2 tc zeta^2 [s] (solimp's d near 1)."""
    return 2.0 * tc * zeta ** 2


def band_shares(v: dict) -> list:
    """The contacts' dissipation in each of BANDS, as shares of their total."""
    prof = np.array(v["profile_drag"])
    mid = 0.5 * (PROFILE_EDGES[1:] + PROFILE_EDGES[:-1])
    total = prof.sum()
    return [float(prof[(mid >= lo) & (mid < hi)].sum() / total) for _, lo, hi in BANDS]


def main(argv=None) -> list:
    a = bench_args.parse(argv, __doc__)
    cfg = CrosscheckConfig()
    wall = time.perf_counter()
    rest = Task("exit-contacts", "bench_contact_drag:exit_contacts_task",
                dict(params=cfg.light_params(), settings=cfg.model_settings(), ell=ELL, tip_force=LOAD,
                     settle_time=cfg.pull_settle_seconds))
    outs = bench_args.outcomes(tasks(cfg) + [rest], STORE, a, "pulls")
    val = {n: (outs[f"pull-{n}"].value if f"pull-{n}" in outs and outs[f"pull-{n}"].status == "done" else None)
           for n in VARIANTS}
    lines = [f"light rod pulled at ell = {ELL:g} m under P = {LOAD:g} N, {cfg.pull_speed:g} m/s over {cfg.pull_cells} "
             f"cells; the cross-check's graded chain (N = {cfg.n_segments}) with the exit's ds, the guide's solref "
             "(tc, zeta), solimp d and h as named; tau = 2 tc zeta^2 the contacts' relaxation time", ""]

    def row(name):
        ff, tc, zeta, h, dimp, _ = VARIANTS[name]
        ds_mm = cfg.exit_ds() * cfg.fine_factor / ff * 1e3
        v = val[name]
        head = f"| {ds_mm:g} | {tc:g} | {zeta:g} | {dimp:g} | {h:g} | {relaxation_time(tc, zeta):g} |"
        if v is None:
            return head + " not run | | | | |"
        return (head + f" {v['theta_tip']:.3f} | {v['drag']:.4f} ± {v['drag_error']:.4f} | {v['contact_drag']:.4f} | "
                f"{v['drag'] / relaxation_time(tc, zeta):.0f} | {v['ripple'] * 1e3:.2f} |")

    head = ["| exit ds [mm] | tc [s] | zeta | d | h [s] | tau [s] | theta_L [rad] | drag [N s/m] | contacts' "
            "dissipation / v^2 [N s/m] | drag / tau [N/m] | cell ripple [mN] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += ["0. the exit's loaded contacts, settled at the cross-check's defaults (the state each pull starts from)",
              "| height above the exit [mm] | geom | force [N] | depth [um] | force / depth [N/m] |", "|---|---|---|---|---|"]
    o = outs.get(rest.key)
    if o is not None and o.status == "done":
        v = o.value
        lines += [f"| {z * 1e3:+.1f} | {k} | {f:.1f} | {r * 1e6:.2f} | {f / r:.3g} |"
                  for z, k, f, r in zip(v["height"], v["kind"], v["force"], v["depth"])]
        lines += [f"sum of the guide's normal forces {v['force_sum']:.0f} N under the {LOAD:g} N tip load", ""]
    else:
        lines += ["| not run | | | | |", ""]
    lines += ["1. damping and stiffness apart (5 mm, h = 5e-5 s)"] + head
    lines += [row(n) for n in ("tc2e-4-5mm", "b2x-5mm", "k4x-5mm", "d0.99-5mm")]
    lines += ["", "2. the contacts made harder, h = tc / 4, at each exit ds"] + head
    lines += [row(n) for n in sorted((n for n in VARIANTS if n.startswith("tc")),
                                     key=lambda n: (VARIANTS[n][0], -VARIANTS[n][1]))]
    lines += ["", "5. the exit as one geom per wall instead of box walls handing the rod to the ellipsoidal flare: "
              "exit_shape 'capsule' (a capsule of radius R_f whose rounded top is the lip, 0.6 m tall) and 'mesh' (one "
              "convex mesh: the wall's flat side and the default's 50 mm flare)"] + head
    for shape in EXIT_SHAPES[1:]:
        lines += [row(n) for n in sorted((n for n in VARIANTS if n.startswith(shape)),
                                         key=lambda n: (VARIANTS[n][0], -VARIANTS[n][1]))]
    lines += ["", "3. where the contacts dissipate: shares of their dissipation by contact height above the exit, "
              "and by the geom touched", "| variant | " + " | ".join(b[0] for b in BANDS) + " | " +
              " | ".join(GUIDE_KINDS[:2]) + " |", "|---|" + "---|" * (len(BANDS) + 2)]
    for name in VARIANTS:
        v = val[name]
        if v is None:
            continue
        kinds = np.array(v["kind_drag"]) / v["contact_drag"]
        lines.append(f"| {name} | " + " | ".join(f"{s:.2f}" for s in band_shares(v)) + " | " +
                     " | ".join(f"{k:.2f}" for k in kinds[:2]) + " |")
    lines += ["", "4. the upper edge with each chain's orbit-fitted drag scaled as its pulls' drag with tc (0: hard "
              "contacts, no drag; the reduced engine's 100 RK4 steps per period, no ripple)",
              "| chain | drag at tc = 2e-4 s [N s/m] | exit | tc [s] | scale | up f_cr [Hz] (outcome) |",
              "|---|---|---|---|---|---|"]
    fits = chain_fits(cfg, a)
    preds = edge_tasks(cfg, fits, val)
    outs = bench_args.outcomes([t for *_, t in preds], STORE, a, "reduced protocols")
    for label, shape, tc, scale, t in preds:
        o = outs.get(t.key)
        r = o.value["row"] if o is not None and o.status == "done" else None
        fit = fits[label]
        lines.append(f"| {label} | {fit.drag:.4f} {fit.drag_theta2:+.3f} theta^2 | {shape} | {tc:g} | {scale:.3f} | "
                     + (f"{edge_words(r)} |" if r else "not run |"))
    lines += ["", f"6. where the guide touches the rod on the {REACH_FREQ:g} Hz orbit (mjsim.reach.contact_reach, "
              f"{REACH_PERIODS} periods after {REACH_SETTLE:g} s from the reduced orbit; far: above "
              f"{REACH_ABOVE * 1e3:.0f} mm), and the orbit's height against the reduced model's with each exit's flare",
              "| exit | highest loaded contact, median / 90 % / max [mm] | samples with a far contact | far contacts' "
              "mean force [N] | chain ell_mean [m] | reduced, sharp exit [m] | reduced, the exit's flare [m] | "
              "chain vs sharp | chain vs flare |", "|---|---|---|---|---|---|---|---|---|"]
    pr = cfg.light_params().replace(freq=REACH_FREQ)
    flares = {shape: dataclasses.replace(cfg, exit_shape=shape).flare() for shape in EXIT_SHAPES}
    heights = {height_key(fl): Task(height_key(fl), "bench_contact_drag:height_task", dict(params=pr, flare=fl))
               for fl in [None, *flares.values()]}     # one run per distinct flare
    reach = bench_args.outcomes(reach_tasks(cfg) + list(heights.values()), STORE, a, "orbit contacts")
    done = lambda key: reach[key].value if key in reach and reach[key].status == "done" else None
    ell = lambda fl: (done(height_key(fl)) or {}).get("ell_mean")
    sharp = ell(None)
    for shape in EXIT_SHAPES:
        v, fl = done(f"reach-{shape}"), flares[shape]
        wrapped = ell(fl)
        if v is None or sharp is None or wrapped is None:
            lines.append(f"| {shape} | not run | | | | | | | |")
            continue
        lines.append(f"| {shape} (flare R {fl.radius:g} m, c {fl.height:g} m) | {v['height_p50'] * 1e3:.0f} / "
                     f"{v['height_p90'] * 1e3:.0f} / {v['height_max'] * 1e3:.0f} | {v['far_fraction']:.2f} | "
                     f"{v['far_force']:.2f} | {v['ell_mean']:.4f} | {sharp:.4f} | {wrapped:.4f} | "
                     f"{100 * (v['ell_mean'] / sharp - 1):+.2f} % | {100 * (v['ell_mean'] / wrapped - 1):+.2f} % |")
    lines += [""] + mesh_steps_section(cfg, fits, val, a)
    return lines + ["", f"(wall {time.perf_counter() - wall:.0f} s)"]


#: Section 7: the mesh chain's protocol members (bench_edge_convergence's store) and the ripple model's phases.
MESH_CHAIN_STORE = HERE / "results" / "bench_edge_conv_graded2_h5e-5_meshexit"
RIPPLE_PHASES = 8


def mesh_steps_section(cfg: CrosscheckConfig, fits: dict, val: dict, a) -> list:
    """Section 7's lines: per protocol step, the mesh chain's members' ell_min / ell_mean / ell_max less the drag
    model's (section 4's mesh row), and the drag model's edge with the fitted ripple added."""
    import json
    fit, v = fits.get("5 mm"), val.get("mesh-5mm")
    base = val.get("tc2e-4-5mm")
    out = ["7. the mesh exit's chain against the drag model on the same flare: the chain's step ell_min / ell_mean / "
           "ell_max less the model's [mm], per member (the model's own range in the last column)"]
    if fit is None or v is None or base is None:
        return out + ["not run (needs the 5 mm fit and the mesh and default pulls)"]
    scale = v["drag"] / base["drag"]
    key = f"red-5mm-mesh-tc0.0002-x{scale:.3f}"
    o = bench_args.outcomes([t for *_, t in edge_tasks(cfg, fits, val) if t.key == key], STORE, a, "mesh model")
    if key not in o or o[key].status != "done":
        return out + ["not run"]
    model = {round(x["value"], 3): x for x in o[key].value["steps"]}
    members = sorted((MESH_CHAIN_STORE / "tasks").glob("up-k*.json")) if MESH_CHAIN_STORE.exists() else []
    chains = [json.loads(f.read_text())["value"] for f in members]
    chains = [c for c in chains if c and "steps" in c]
    if not chains:
        return out + ["the chain's store holds no members (run bench_edge_convergence --cases graded2_h5e-5_meshexit)"]
    freqs = sorted(f for f in model if f >= cfg.protocol_freq)
    out += ["| f [Hz] | " + " | ".join(f"member {k}" for k in range(len(chains))) + " | model's range [mm] |",
            "|---|" + "---|" * (len(chains) + 1)]
    for f in freqs:
        m = model[f]
        cells = []
        for c in chains:
            st = {round(x["value"], 3): x for x in c["steps"]}.get(f)
            cells.append("-" if st is None else " / ".join(f"{1e3 * (st[k] - m[k]):+.0f}"
                                                          for k in ("ell_min", "ell_mean", "ell_max")))
        out.append(f"| {f:.2f} | " + " | ".join(cells) + f" | {1e3 * m['ell_min']:.0f}-{1e3 * m['ell_max']:.0f} |")
    lost = [c["row"]["freq_critical"] for c in chains]
    out.append(f"chain members lose the rod at {', '.join(str(x) for x in lost)} Hz; the drag model at "
               f"{o[key].value['row']['freq_critical']} Hz")
    det = dataclasses.replace(fit.detent(scale=1.0), drag=scale * fit.drag, drag_theta2=scale * fit.drag_theta2)
    tasks = [Task(f"red-5mm-mesh-ripple-k{k}", "reduced.tasks:protocol",
                  dict(engine=ReducedEngine(flare=cfg.flare(), detent=dataclasses.replace(
                      det, psi=det.psi + 2.0 * np.pi * k / RIPPLE_PHASES)), params=cfg.light_params(),
                       kind="frequency", start=OrbitStart(), **cfg.protocol_kw("up")))
             for k in range(RIPPLE_PHASES)]
    ro = bench_args.outcomes(tasks, STORE, a, "mesh model with ripple")
    edges = [ro[t.key].value["row"]["freq_critical"] for t in tasks if t.key in ro and ro[t.key].status == "done"]
    out.append(f"with the 5 mm chain's fitted cell ripple as well ({RIPPLE_PHASES} phases): "
               f"{', '.join(str(x) for x in edges)} Hz")
    return out


#: Section 6: the orbit whose guide contacts are sampled (frequency [Hz], settle [s], periods, far [m]).
REACH_FREQ, REACH_SETTLE, REACH_PERIODS, REACH_ABOVE = 2.0, 6.0, 4, 0.05


def reach_tasks(cfg: CrosscheckConfig) -> list:
    """Section 6's tasks: the cross-check's chain with each exit shape on its orbit at REACH_FREQ."""
    p = cfg.light_params().replace(freq=REACH_FREQ)
    return [Task(f"reach-{shape}", "bench_contact_drag:reach_task",
                 dict(params=p, settings=dataclasses.replace(cfg, exit_shape=shape).model_settings()))
            for shape in EXIT_SHAPES]


def reach_task(params, settings) -> dict:
    """:func:`mjsim.reach.contact_reach` of the chain ``settings`` at ``params.freq``, as a dict."""
    return contact_reach(params, settings, settle_seconds=REACH_SETTLE, periods=REACH_PERIODS,
                         above=REACH_ABOVE).to_dict()


def height_key(flare) -> str:
    """Section 6's store key of the reduced height with ``flare`` (None: the sharp exit)."""
    return "height-sharp" if flare is None else f"height-R{flare.radius:g}-c{flare.height:g}"


def height_task(params, flare, seconds: float = 40.0, periods: int = 60) -> dict:
    """The reduced model's ell_mean [m] over the last ``periods`` of ``seconds`` from its orbit (the flare
    ``flare`` wrapped, or the paper's sharp exit for None)."""
    r = ReducedEngine(flare=flare).run(params, seconds, OrbitStart())
    return {"ell_mean": float(r.ell[-periods * 100:].mean())}


def edge_words(row: dict) -> str:
    """A reduced protocol's upper edge in words: f_cr and the outcome, or where a run left the model as it
    lost the rod (the flare kernel's family ends when the rod falls past a tall flare's reach)."""
    if row["freq_critical"] is not None:
        return f"{row['freq_critical']} ({row['outcome']})"
    return f"{row['end_value']} ({row['outcome']} as the rod is lost; sustained at {row['last_sustained_value']})"


def edge_tasks(cfg: CrosscheckConfig, fits: dict, val: dict) -> list:
    """(chain label, exit shape, tc, drag scale, Task) of section 4 for the chains of ``fits`` (label:
    ExitForceFit) whose pulls ``val`` (variant: stored value or None) hold the tc = 2e-4 s one: the drag scaled
    as the pulls' with tc, and as the capsule exit's pulls against the ellipsoid's at tc = 2e-4 s."""
    p = cfg.light_params()
    flares = {shape: dataclasses.replace(cfg, exit_shape=shape).flare() for shape in EXIT_SHAPES}
    out = []
    for label, fit in fits.items():
        ff = {"5 mm": 2, "2.5 mm": 4, "1.25 mm": 8}[label]
        by_tc = {v[1]: val[n] for n, v in VARIANTS.items()
                 if n.startswith("tc") and v[0] == ff and val[n] is not None}
        if 2e-4 not in by_tc:
            continue
        cases = [("ellipsoid", tc, by_tc[tc]["drag"] / by_tc[2e-4]["drag"] if tc > 0 else 0.0)
                 for tc in sorted(by_tc, reverse=True) + [0.0]]
        for shape in EXIT_SHAPES[1:]:
            own = [(shape, v[1], val[n]["drag"] / by_tc[2e-4]["drag"]) for n, v in VARIANTS.items()
                   if n.startswith(shape) and v[0] == ff and val[n] is not None]
            # an exit with its own flare gets its own no-drag row
            cases += own + ([(shape, 0.0, 0.0)] if own and flares[shape] != flares["ellipsoid"] else [])
        for shape, tc, scale in cases:
            det = dataclasses.replace(fit.detent(scale=0.0), drag=scale * fit.drag, drag_theta2=scale * fit.drag_theta2)
            # the capsule's lip is a half circle of radius R_f: the reduced model wraps the tall flare of its
            # vertex radius (CrosscheckConfig.flare), not the ellipsoid exit's 50 mm one
            key = f"red-{label.replace(' ', '')}{'' if shape == 'ellipsoid' else '-' + shape}-tc{tc:g}-x{scale:.3f}"
            out.append((label, shape, tc, scale, Task(key, "reduced.tasks:protocol",
                                                      dict(engine=ReducedEngine(flare=flares[shape], detent=det), params=p,
                                                           kind="frequency", start=OrbitStart(),
                                                           **cfg.protocol_kw("up")))))
    return out


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_contact_drag.txt").write_text("\n".join(out) + "\n")
