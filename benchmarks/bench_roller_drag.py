"""Why the chain falls through a sleeve of discrete rollers: the rollers' contact drag against the reduced model's.

The inertia study (``docs/studies/inertia``) finds the light rod injected within 4-16 s at 2.0-3.0 Hz in a
sleeve of frictionless rollers (radius 4 mm, pitch 10 or 16 mm; N = 80, h = 1e-4 s, the rod colliding as
capsules), where it stays up between continuous walls. Here the light rod is pulled through each sleeve
(:func:`mjsim.pull.exit_pull_through`: ell = 0.44 m, P = 4 N, 0.05 m/s, over a window of five pitches, the
contacts' dissipation binned by height and guide geom):

1. at the inertia study's numerics: the walls and flare, and rollers of pitch 10, 12 and 16 mm;
2. at the cross-check's (graded chain, 5 mm at the exit, h = 5e-5 s): the walls and flare, rollers of 12 mm;
   the same rollers with solref's time constant and h halved, and with 2.5 mm segments at the exit;
3. the reduced model with a constant exit drag D (``reduced.detent.Detent``, no ripple, the paper's sharp
   exit: a 4 mm roller is never wrapped) from its orbit, 60 s at 1.5-3.0 Hz: the largest D it survives;
4. the reduced model with each roller sleeve's pulled drag at the inertia study's numerics, from the same
   start as the study's runs (its reduced orbit), 120 s: when it falls in, beside the chain's fall in the
   study's 20 s runs;
5. the same with the cell ripple too: the walls' measured 10 mm detent (``reduced.detent``'s default table) scaled
   by the roller pull's cell ripple over the walls' (pitch 10 mm = ds, so the rollers' period is the cell's),
   8 ripple phases, 60 s.

Run: ``python benchmarks/bench_roller_drag.py [--jobs 2] [--report-only]`` (9 pulls, about 10 minutes on 2
cores, then the reduced runs, about two minutes); output ``benchmarks/bench_roller_drag.txt``, store
``benchmarks/results/bench_roller_drag``.
"""
import csv
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

import bench_args
from mjsim.builder import ModelSettings
from mjsim.crosscheck import CrosscheckConfig
from mjsim.pull import PROFILE_EDGES
from reduced.detent import Detent
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_roller_drag"
INERTIA = HERE.parent / "docs" / "studies" / "inertia" / "results.csv"
ELL, LOAD, SPEED = 0.44, 4.0, 0.05          # [m], [N], [m/s]
ROLLER_RADIUS = 0.004                        # [m], the inertia study's
PITCHES = 5                                  # the pull's window in roller pitches
SURVIVE_FREQS = (1.5, 2.0, 2.5, 3.0)         # [Hz]
SURVIVE_DRAGS = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5)   # [N s/m]
SURVIVE_SECONDS = 60.0
FALL_FREQS = (2.0, 2.5, 3.0)                 # [Hz], the inertia study's
FALL_SECONDS = 120.0                         # [s] (the inertia study's chain runs are 20 s long)
FALL_SLEEVES = ("study-rollers-p10", "study-rollers-p12", "study-rollers-p16")
RIPPLE_SECONDS, RIPPLE_PHASES = 60.0, 8
#: Section 5's sleeves: the walls (the detent's own scale) and the rollers whose pitch is the cell, 10 mm.
RIPPLE_SLEEVES = ("study-walls", "study-rollers-p10")


def study_settings() -> ModelSettings:
    """The inertia study's base chain with the rod colliding as capsules (what rollers need)."""
    return ModelSettings(n_segments=80, timestep=1e-4, collision="capsules")


def crosscheck_settings(fine_factor: int = 2) -> ModelSettings:
    return dataclasses.replace(CrosscheckConfig(), fine_factor=fine_factor).model_settings().replace(
        collision="capsules")


def with_rollers(st: ModelSettings, pitch: float, tc: float = 2e-4) -> ModelSettings:
    g = dataclasses.replace(st.guide, sleeve="rollers", roller_radius=ROLLER_RADIUS, roller_pitch=pitch,
                            roller_count=20, solref=(tc, st.guide.solref[1]))
    return st.replace(guide=g)


#: name: (numerics label, settings, exit ds [m], pitch [m] or None for the walls and flare)
def variants() -> dict:
    s, c, c4 = study_settings(), crosscheck_settings(), crosscheck_settings(4)
    hard = with_rollers(c, 0.012, tc=1e-4).replace(timestep=2.5e-5)
    return {
        "study-walls": ("inertia study", s, 0.01, None),
        "study-rollers-p10": ("inertia study", with_rollers(s, 0.010), 0.01, 0.010),
        "study-rollers-p12": ("inertia study", with_rollers(s, 0.012), 0.01, 0.012),
        "study-rollers-p16": ("inertia study", with_rollers(s, 0.016), 0.01, 0.016),
        "xc-walls": ("cross-check", c, 0.005, None),
        "xc-rollers-p12": ("cross-check", with_rollers(c, 0.012), 0.005, 0.012),
        "xc-rollers-p12-tc1e-4": ("cross-check, tc and h halved", hard, 0.005, 0.012),
        "xc2.5-rollers-p12": ("cross-check at 2.5 mm", with_rollers(c4, 0.012), 0.0025, 0.012),
    }


def pull_tasks(p) -> list:
    cfg = CrosscheckConfig()
    out = []
    for name, (_, st, ds, pitch) in variants().items():
        cells = int(round(PITCHES * (pitch if pitch else 0.012) / ds))
        out.append(Task(f"pull-{name}", "mjsim.crosscheck:pull_task",
                        dict(params=p, settings=st, ell=ELL, tip_force=LOAD, speed=SPEED, cells=cells,
                             settle_time=cfg.pull_settle_seconds, profile=True)))
    return out


def fall_task(params, detent, seconds: float) -> dict:
    """The reduced model (sharp exit) with ``detent`` run ``seconds`` from its orbit: its outcome and the time
    of its fall [s] (None if it stays up)."""
    r = ReducedEngine(detent=detent).run(params, seconds, OrbitStart())
    return {"outcome": r.outcome, "t_event": r.t_event}


def fall(key: str, p, freq: float, detent, seconds: float) -> Task:
    return Task(key, "bench_roller_drag:fall_task", dict(params=p.replace(freq=freq), detent=detent, seconds=seconds))


def reduced_tasks(p, val: dict) -> list:
    """Sections 3-5's reduced runs: constant drags (3), each roller sleeve's pulled drag (4), and the 10 mm
    sleeves' drag with their ripple (5), for the pulls ``val`` holds."""
    out = [fall(f"survive-f{f:g}-D{d:g}", p, f, Detent(ds=0.005, scale=0.0, drag=d), SURVIVE_SECONDS)
           for f in SURVIVE_FREQS for d in SURVIVE_DRAGS]
    for name in FALL_SLEEVES:
        if val[name] is not None:
            out += [fall(f"fall-{name}-f{f:g}", p, f, Detent(ds=0.005, scale=0.0, drag=val[name]["drag"]),
                         FALL_SECONDS) for f in FALL_FREQS]
    wv = val["study-walls"]
    for name in RIPPLE_SLEEVES:
        v = val[name]
        if v is None or wv is None:
            continue
        out += [fall(f"ripple-{name}-f{f:g}-k{k}", p, f,
                     Detent(ds=0.01, psi=2.0 * np.pi * k / RIPPLE_PHASES, scale=v["ripple"] / wv["ripple"],
                            drag=v["drag"]), RIPPLE_SECONDS)
                for f in FALL_FREQS for k in range(RIPPLE_PHASES)]
    return out


def chain_falls() -> dict:
    """{(pitch [mm], f [Hz]): (outcome, t_event [s])} of the inertia study's roller rows (committed CSV)."""
    out = {}
    if not INERTIA.exists():
        return out
    with open(INERTIA, newline="") as fh:
        for row in csv.DictReader(fh):
            lab = row.get("label", "")
            if row.get("engine") == "mujoco" and lab.startswith("sleeve=rollers-p"):
                pitch = int(lab.split("-p")[1].rstrip("mm"))
                t = row.get("t_event")
                out[(pitch, float(row["freq"]))] = (row["outcome"], float(t) if t else None)
    return out


def main(argv=None) -> list:
    a = bench_args.parse(argv, __doc__)
    wall = time.perf_counter()
    p = CrosscheckConfig().light_params()
    outs = bench_args.outcomes(pull_tasks(p), STORE, a, "pulls")
    val = {n: (outs[f"pull-{n}"].value if outs.get(f"pull-{n}") is not None and outs[f"pull-{n}"].status == "done"
               else None) for n in variants()}
    mid = 0.5 * (PROFILE_EDGES[1:] + PROFILE_EDGES[:-1])
    lines = [f"light rod pulled at ell = {ELL:g} m under P = {LOAD:g} N (theta_L ~ 0.27 rad), {SPEED:g} m/s over "
             f"{PITCHES} roller pitches (the walls: over 60 mm); the rod collides as capsules; rollers of radius "
             f"{ROLLER_RADIUS * 1e3:g} mm, frictionless", "",
             "1-2. the pulled drag by sleeve and numerics",
             "| numerics | sleeve | exit ds [mm] | theta_L [rad] | drag [N s/m] | contacts' dissipation / v^2 "
             "[N s/m] | x the walls' (same numerics) | cell ripple [mN] | top geom (0 +- 1 mm) / second (pitch below) share |",
             "|---|---|---|---|---|---|---|---|---|"]
    walls = {"inertia study": val.get("study-walls"), "cross-check": val.get("xc-walls")}
    for name, (num, st, ds, pitch) in variants().items():
        v = val[name]
        sleeve = "walls and flare" if pitch is None else f"rollers, pitch {pitch * 1e3:g} mm"
        if v is None:
            lines.append(f"| {num} | {sleeve} | {ds * 1e3:g} | not run | | | | | |")
            continue
        base = walls.get(num)
        ratio = (f"{v['contact_drag'] / base['contact_drag']:.1f}" if base and pitch else
                 "1" if pitch is None else "-")
        prof = np.array(v["profile_drag"])
        top = prof[np.abs(mid) < 0.001].sum() / v["contact_drag"]
        second = (prof[np.abs(mid + pitch) < 0.0015].sum() / v["contact_drag"]) if pitch else float("nan")
        shares = f"{top:.2f} / {second:.2f}" if pitch else f"{top:.2f} / -"
        lines.append(f"| {num} | {sleeve} | {ds * 1e3:g} | {v['theta_tip']:.3f} | {v['drag']:.3f} ± "
                     f"{v['drag_error']:.3f} | {v['contact_drag']:.3f} | {ratio} | {v['ripple'] * 1e3:.0f} | {shares} |")

    red = bench_args.outcomes(reduced_tasks(p, val), STORE, a, "reduced runs")

    def got(key):
        o = red.get(key)
        return o.value if o is not None and o.status == "done" else None

    lines += ["", f"3. the reduced model (sharp exit) with a constant exit drag D from its orbit, {SURVIVE_SECONDS:g} s: "
              "outcome (time of the fall [s])", "| f [Hz] | " + " | ".join(f"D = {d:g}" for d in SURVIVE_DRAGS)
              + " | largest D sustained [N s/m] |", "|---|" + "---|" * (len(SURVIVE_DRAGS) + 1)]
    for f in SURVIVE_FREQS:
        cells, best = [], 0.0
        for d in SURVIVE_DRAGS:
            r = got(f"survive-f{f:g}-D{d:g}")
            if r is None:
                cells.append("not run")
                continue
            o, t = r["outcome"], r["t_event"]
            cells.append(o if t is None else f"{o} ({t:.1f})")
            if o == "sustained":
                best = max(best, d)
        lines.append(f"| {f:g} | " + " | ".join(cells) + f" | {best:g} |")

    falls = chain_falls()
    lines += ["", f"4. the reduced model with each roller sleeve's pulled drag (inertia study's numerics) against the "
              f"chain in that sleeve (docs/studies/inertia, 20 s runs), {FALL_SECONDS:g} s from the reduced orbit",
              "| pitch [mm] | pulled drag [N s/m] | f [Hz] | reduced with that drag | chain (inertia study) |",
              "|---|---|---|---|---|"]
    for name in FALL_SLEEVES:
        v = val[name]
        if v is None:
            continue
        pitch_mm = int(round(variants()[name][3] * 1e3))
        for f in FALL_FREQS:
            r = got(f"fall-{name}-f{f:g}")
            reduced = ("not run" if r is None else r["outcome"] if r["t_event"] is None
                       else f"{r['outcome']} at {r['t_event']:.1f} s")
            ch = falls.get((pitch_mm, f))
            chain = "not in the study" if ch is None else (ch[0] if ch[1] is None else f"{ch[0]} at {ch[1]:.1f} s")
            lines.append(f"| {pitch_mm} | {v['drag']:.3f} | {f:g} | {reduced} | {chain} |")
    lines += ["", "5. drag and cell ripple: the reduced model with the pulled drag and the walls' 10 mm detent scaled by "
              f"the pull's ripple over the walls', {RIPPLE_SECONDS:g} s from its orbit, {RIPPLE_PHASES} ripple phases",
              "| sleeve | drag [N s/m] | detent scale | f [Hz] | members fallen | median fall [s] (range) | "
              "chain (inertia study) |", "|---|---|---|---|---|---|---|"]
    wv = val["study-walls"]
    for name, pitch_mm in zip(RIPPLE_SLEEVES, (None, 10)):
        v = val[name]
        if v is None or wv is None:
            continue
        scale = v["ripple"] / wv["ripple"]
        for f in FALL_FREQS:
            runs = [got(f"ripple-{name}-f{f:g}-k{k}") for k in range(RIPPLE_PHASES)]
            ts = np.array([math.inf if r is None or r["t_event"] is None else r["t_event"] for r in runs])
            fell = np.isfinite(ts)
            rng = f"{np.median(ts):.1f} ({ts.min():.1f}-{ts.max():.1f})" if fell.any() else "-"
            ch = falls.get((pitch_mm, f)) if pitch_mm else ("sustained 20 s (base rows)", None)
            chain = "-" if ch is None else (ch[0] if ch[1] is None else f"{ch[0]} at {ch[1]:.1f} s")
            lines.append(f"| {'walls and flare' if pitch_mm is None else f'rollers, pitch {pitch_mm} mm'} | "
                         f"{v['drag']:.3f} | {scale:.2f} | {f:g} | {int(fell.sum())} / {RIPPLE_PHASES} | {rng} | {chain} |")
    return lines + ["", f"(wall {time.perf_counter() - wall:.0f} s)"]


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_roller_drag.txt").write_text("\n".join(out) + "\n")
