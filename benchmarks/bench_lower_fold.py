"""The lower island edge: the orbit's fold, the damped harmonic balance that predicts it, and the protocol beside it.

Why a protocol loses the rod above or below the fold (its step size against its rate) is ``bench_passage``'s.

Going down in frequency the sustained orbit grows longer until it meets the damper's cap on the lateral
amplification. In the damped linear theory (``reduced.asymptotics.damped_fold``) the mean configurational
force (k ell + W)^2 Delta^2 / (4 B) can only balance the weight W while the amplification Delta / u_amp
reaches ~1/(2 zeta_eff), so the branch ends in a fold at ell_fold ~ (3 u_amp / (4 zeta_eff))^(1/2) (B/W)^(1/4)
(without the weight's geometric stiffness), whatever the inertia: the inertia only sets the fold's frequency.
This benchmark sets beside each other, for the cases of ``bench_lower_edge_cause`` section 1 (the tip model
with inertia, weight and zeta varied apart), the lumping rules and the cross-check's light rod:

* the fold of the reduced model's periodic orbit (``reduced.floquet.orbit_fold``: Newton continuation down
  from the 2.5 Hz orbit with halving steps, to 5e-4 Hz);
* the damped harmonic balance's fold, with and without the geometric stiffness of the weight;
* protocol (ii) at the paper's rate (0.05 Hz every 15 s after a 60 s hold at 2.5 Hz) and slower
  (0.01 Hz every 15 s and every 60 s): lost at [Hz] and the loss length (longest sustained step mean);
* the chain (the cross-check's converged numerics, members 1e-9 m apart): the light rod under the 0.01 Hz
  per 15 s protocol from its reduced orbit at 1.5 Hz, with the default exit and with the one-mesh exit
  (``light_slow_mesh``), and the real rod (exp130) under 0.02 Hz per 15 s from a mass-continuation state at
  2.0 Hz, beside their 0.05 Hz per 15 s lower edges in ``docs/crosscheck_default`` (light 1.20 / 1.15 / 1.15 /
  1.25 Hz, real 1.40 / 1.45 / 1.60 / 1.70 Hz) and ``docs/crosscheck_mesh`` (light 1.15 / 1.25 / 1.35 Hz).

Run: ``python benchmarks/bench_lower_fold.py [--cases light_slow,real_slow] [--members K] [--jobs 1]
[--report-only]``; output benchmarks/bench_lower_fold.txt (the chain's resumable stores in benchmarks/results/).
"""
import argparse
import json
import math
import statistics

from bench_lower_edge_cause import CONVERGED, EXP130, HERE, engine, loss_length, member_records
from reduced.engine import MassContinuationStart, OrbitStart
from reduced.parameters import ParameterError, get_preset

LIGHT = get_preset("B", tip_mass=0.195, rod_mass=0.002, u_amp=0.005, zeta=0.005, freq=2.5)
#: protocol (ii) rates: (label, freq_step [Hz], step_seconds [s])
RATES = (("0.05 Hz / 15 s (paper)", 0.05, 15.0), ("0.02 Hz / 15 s", 0.02, 15.0), ("0.01 Hz / 15 s", 0.01, 15.0),
         ("0.01 Hz / 60 s", 0.01, 60.0))
#: chain case -> (params at the start frequency, start, protocol, rod): the light rod from its reduced orbit
#: at 1.5 Hz, five times slower than the paper; the real rod (the chain's 'paper' params, damper
#: m_L + gamma L) from a mass-continuation state at 2.0 Hz, 2.5 times slower
CHAIN_CASES = {
    "light_slow": (LIGHT.replace(freq=1.5), OrbitStart(), dict(freq_step=0.01, step_seconds=15.0), "light"),
    "real_slow": (EXP130.replace(freq=2.0), MassContinuationStart(), dict(freq_step=0.02, step_seconds=15.0),
                  "real (exp130)"),
    # the light rod's slow protocol with the one-mesh exit (0.4 of the default exit's sliding drag), whose
    # paper-protocol lower edge (docs/crosscheck_mesh: 1.15 / 1.25 / 1.35 Hz) sits above the default exit's
    "light_slow_mesh": (LIGHT.replace(freq=1.5), OrbitStart(), dict(freq_step=0.01, step_seconds=15.0),
                        "light, mesh exit"),
}
#: chain case -> its exit shape where it is not the default's (box walls and the ellipsoidal flare)
CHAIN_EXITS = {"light_slow_mesh": "mesh"}


def chain_engine(case: str):
    """The cross-check's converged chain (bench_lower_edge_cause.CONVERGED) with the case's exit."""
    if case not in CHAIN_EXITS:
        return engine(CONVERGED)
    from mjsim.builder import GuideSettings
    return engine(dict(CONVERGED, guide=GuideSettings(exit_shape=CHAIN_EXITS[case])))


def store(case: str):
    return HERE / "results" / f"bench_lower_fold_{case}"


def cases() -> list:
    """(label, params at 2.5 Hz): the light rod; the tip model (exp130 with an explicit Delta m) at a 197 g
    weight with the inertia, zeta and u_amp varied apart and with the weight varied (inertia = weight);
    bench_lower_edge_cause's 130 g weight; the lumping rules with either damper."""
    tip = lambda dm, w=1.0, **kw: EXP130.replace(lumping=dm, rod_weight=w, **kw)     # noqa: E731
    out = [("light rod (195 g + 2 g)", LIGHT)]
    for dm, w in ((0.067, 1.0), (0.134, 0.5), (0.2, 0.335)):
        out.append((f"inertia {(0.13 + dm) * 1e3:.0f} g, weight {(0.13 + w * dm) * 1e3:.0f} g", tip(dm, w)))
    for dm in (0.0335, 0.134):
        out.append((f"inertia {(0.13 + dm) * 1e3:.1f} g, weight {(0.13 + dm) * 1e3:.1f} g", tip(dm)))
    for z in (0.0075, 0.01):
        out.append((f"197 g, zeta {z:g}", tip(0.067, zeta=z)))
    for u in (0.0025, 0.0035):
        out.append((f"197 g, u_amp {u * 1e3:g} mm", tip(0.067, u_amp=u)))
    for dm in (0.0, 0.067):
        out.append((f"inertia {(0.13 + dm) * 1e3:.0f} g, weight 130 g", tip(dm, 0.0)))
    for rule in ("rayleigh", "elastica", "none"):
        for damper in ("rule", "paper"):
            out.append((f"exp130 {rule}, damper {'m_L + gamma L' if damper == 'paper' else 'rule'}",
                        EXP130.replace(lumping=rule, damper_mass=damper)))
    return out


def reduced_rows() -> list:
    from reduced.asymptotics import damped_fold_for
    from reduced.floquet import orbit_fold
    from reduced.sweep import frequency_protocol

    lines = ["Reduced model. End of the orbit's branch: Newton continuation down from 2.5 Hz (the last orbit's f, "
             "mean and largest ell; 'rod end' where that orbit reaches within 2 mm of L = 0.8 m). HB: the damped "
             "harmonic balance's fold with the weight's geometric stiffness (without it: the closed form, ell only)",
             "| case | end | f [Hz] | ell mean / max [m] | HB f [Hz] | HB ell [m] | closed form ell [m] | "
             + " | ".join(f"{lab}: lost at [Hz], loss length [m]" for lab, _, _ in RATES) + " |",
             "|---|---|---|---|---|---|---|" + "---|" * len(RATES)]
    table = []
    for label, p in cases():
        try:
            fold = orbit_fold(p, 0.3)
        except ParameterError as e:
            lines.append(f"| {label} | {e} |")
            continue
        hb, hb0 = damped_fold_for(p), damped_fold_for(p, geometric=False)
        cells = []
        for _, step, seconds in RATES:
            r = frequency_protocol(p, 0.3, initial=OrbitStart(), progress=False, freq_step=step,
                                   step_seconds=seconds, hold_seconds=60.0)
            cells.append(f"{r.critical_value} ({r.outcome}), {loss_length(r.steps):.4f}")
        lines.append(f"| {label} | {fold.end} | {fold.freq:.4f} | {fold.ell_mean:.4f} / {fold.ell_max:.4f} | "
                     f"{hb.freq:.4f} | {hb.ell:.4f} | {hb0.ell:.4f} | " + " | ".join(cells) + " |")
        table.append((label, p, fold, hb))
        print(lines[-1], flush=True)
    lines.append("")
    for what, keep in (("the tip model, paper, rayleigh and none", lambda lab: "elastica" not in lab),
                       ("elastica (HB takes its small-rotation lateral mass)", lambda lab: "elastica" in lab)):
        folds = [(f, hb) for lab, _, f, hb in table if f.end == "fold" and keep(lab)]
        dl = [hb.ell / f.ell_mean - 1 for f, hb in folds]
        df = [hb.freq / f.freq - 1 for f, hb in folds]
        lines.append(f"HB against the {len(folds)} folds inside the rod of {what}: ell {min(dl):+.2%} to "
                     f"{max(dl):+.2%}, f {min(df):+.2%} to {max(df):+.2%}")
    lines += ["", "Exponents of the fold length (log-log slopes between the table's cases):"] + exponents(table)
    return lines


def exponents(table) -> list:
    by = {label: (p, f, hb) for label, p, f, hb in table}

    def slope(a, b, x):
        (pa, fa, ha), (pb, fb, hb) = by[a], by[b]
        xa, xb = x(pa), x(pb)
        return (math.log(fb.ell_mean / fa.ell_mean) / math.log(xb / xa), math.log(hb.ell / ha.ell) / math.log(xb / xa),
                fa.end == fb.end == "fold")

    rows = []
    w = lambda p: p.tip_mass + p.rod_weight * p.delta_mass          # noqa: E731
    for name, a, b, x, theory in (
            ("weight (inertia = weight, 163.5 -> 264 g)", "inertia 163.5 g, weight 163.5 g",
             "inertia 264.0 g, weight 264.0 g", w, -0.25),
            ("inertia at a 197 g weight (197 -> 330 g)", "inertia 197 g, weight 197 g", "inertia 330 g, weight 197 g",
             lambda p: p.mass, 0.0),
            ("zeta (0.005 -> 0.01)", "inertia 197 g, weight 197 g", "197 g, zeta 0.01", lambda p: p.zeta, -0.5),
            ("u_amp (2.5 -> 5 mm)", "197 g, u_amp 2.5 mm", "inertia 197 g, weight 197 g", lambda p: p.u_amp, 0.5)):
        if a in by and b in by:
            s_fold, s_hb, both = slope(a, b, x)
            rows.append(f"- {name}: orbit {s_fold:+.3f}, HB {s_hb:+.3f}, closed form {theory:+.2f}"
                        + ("" if both else " (not both folds)"))
    return rows


def _chain_cell(store) -> str:
    done = [r for r in member_records(store) if r["status"] == "done"]
    if not done:
        return "0 | not run | |"
    rows = [r["value"]["row"] for r in done]
    crit = [r["freq_critical"] for r in rows if r["freq_critical"] is not None]
    med = f" (median {statistics.median(crit):.3f})" if crit else ""
    return (f"{len(done)} | " + ", ".join(f"{r['freq_critical']} ({r['outcome']})" for r in rows) + med + " | "
            + ", ".join(f"{loss_length(r['value']['steps']):.3f}" for r in done))


def chain_rows(cases, members: int, jobs: int, report_only: bool) -> list:
    from reduced.ensemble import protocol_ensemble

    for case in cases:
        p, start, proto, _ = CHAIN_CASES[case]
        if not report_only:
            protocol_ensemble(chain_engine(case), p, "frequency", start, members, store(case), jobs=jobs,
                              progress=True, freq_stop=0.8, hold_seconds=60.0, **proto)
    cc = json.loads((HERE.parent / "docs" / "crosscheck_default" / "crosscheck.json").read_text())
    lines = ["", "The chain (converged numerics), protocol (ii) down",
             "| rod | protocol | members | lost at [Hz] (outcome) | loss length [m] |", "|---|---|---|---|---|"]
    for rod, key in (("light", "light_rod"), ("real (exp130)", "real_rod")):
        e = cc[key]["edges"]["down"]["mujoco"]
        loss = cc["real_rod"]["loss_lengths"][key.split("_")[0]]["down"]["mujoco"]
        lines.append(f"| {rod} | 0.05 Hz / 15 s from 2.5 Hz (docs/crosscheck_default) | {e['n']} | "
                     f"{', '.join(f'{v:g}' for v in e['values'])} (median {e['median']:.3f}) | "
                     f"{', '.join(f'{v:.3f}' for v in loss['values'])} |")
    e = json.loads((HERE.parent / "docs" / "crosscheck_mesh" / "crosscheck.json").read_text())
    e = e["light_rod"]["edges"]["down"]["mujoco"]
    lines.append(f"| light, mesh exit | 0.05 Hz / 15 s from 2.5 Hz (docs/crosscheck_mesh) | {e['n']} | "
                 f"{', '.join(f'{v:g}' for v in e['values'])} (median {e['median']:.3f}) | |")
    previous = _previous_rows()
    for case, (p, start, proto, rod) in CHAIN_CASES.items():
        head = f"| {rod} | {proto['freq_step']:g} Hz / {proto['step_seconds']:g} s from {p.freq:g} Hz ({start.name}) |"
        if not member_records(store(case)) and head in previous:
            lines.append(previous[head] + KEPT)
        else:
            lines.append(f"{head} {_chain_cell(store(case))} |")
    return lines


KEPT = " (kept from the previous output) |"


def _default_exit_table():
    """The default exit's pulled drag table at 0.05 m/s over ell = 0.39-0.65 m, as ``bench_drag_table``
    printed it (its store is not committed)."""
    import re
    from mjsim.pull import DragTable

    text = (HERE / "bench_drag_table.txt").read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("drag table at 0.05 m/s"))
    rows = {float(ell): [tuple(map(float, q)) for q in re.findall(r"\(([-\d.]+), ([-\d.]+)\)", pts)]
            for ell, pts in re.findall(r"ell = ([\d.]+) m: ((?:\([-\d., ]+\)(?:, )?)+)", line)}
    return DragTable.from_points(rows)


def exit_rows() -> list:
    """The reduced model with each exit as the chain measures it, beside the chain's light-rod runs: the end
    of its orbit's branch (Newton continuation down from 2.5 Hz) and protocol (ii) down at the paper's rate
    and at the chain cases' slower one. Per exit: the flare alone; the flare with the sliding drag pulled on
    that exit's chain (the mesh: ``docs/crosscheck_mesh/crosscheck.json``, ell = 0.44 and 0.65 m; the default
    exit: ``bench_drag_table``'s table at 0.05 m/s, ell = 0.39-0.65 m; a table in theta_L, linear in ell
    between lengths, :class:`mjsim.pull.DragTable`); for the mesh also a constant drag of its size, for the
    fold's sensitivity; each with zeta and with zeta + zeta_extra, the chain's dissipation beyond its tip
    damper on the 1.5 Hz orbit (that cross-check's audit: the integrator's and the contacts') taken as more
    tip damping. Nothing in them is fitted to an edge."""
    from mjsim.crosscheck import CrosscheckConfig
    from mjsim.pull import DragTable
    from reduced.detent import Detent
    from reduced.engine import ReducedEngine
    from reduced.floquet import orbit_fold
    from reduced.tasks import protocol

    mesh = json.loads((HERE.parent / "docs" / "crosscheck_mesh" / "crosscheck.json").read_text())["light_rod"]
    dflt = json.loads((HERE.parent / "docs" / "crosscheck_default" / "crosscheck.json").read_text())["light_rod"]
    mesh_table = DragTable.from_points({float(ell): pd["points"] for ell, pd in mesh["exit_drag"]["pulls"].items()})
    exits = (("mesh", mesh["damping_corrected_reduced_edges"]["zeta_extra"],
              (("flare alone", None), ("flare + the mesh chain's pulled drag (ell = 0.44, 0.65 m)", mesh_table.detent()),
               ("flare + a constant drag of 0.04 N s/m", Detent(scale=0.0, drag=0.04)))),
             ("ellipsoid", dflt["damping_corrected_reduced_edges"]["zeta_extra"],
              (("flare alone", None),
               ("flare + the default chain's pulled drag (ell = 0.39-0.65 m)", _default_exit_table().detent()))))
    protocols = (("0.05 Hz / 15 s from 2.5 Hz", 2.5, dict(freq_step=0.05, step_seconds=15.0)),
                 ("0.01 Hz / 15 s from 1.5 Hz", 1.5, dict(freq_step=0.01, step_seconds=15.0)))
    lines = ["", "The reduced model with each exit measured on the chain (light rod; zeta_extra from that exit's "
             "cross-check audit at 1.5 Hz): the branch's end and protocol (ii) down from its orbit",
             "| exit | model | zeta | branch end: f [Hz], ell mean [m] | "
             + " | ".join(f"{lab}: lost at [Hz] (outcome), loss length [m]" for lab, _, _ in protocols) + " |",
             "|---|---|---|---|" + "---|" * len(protocols)]
    for shape, zeta_extra, models in exits:
        flare = CrosscheckConfig(exit_shape=shape).flare()
        for name, det in models:
            for zeta in (LIGHT.zeta, LIGHT.zeta + zeta_extra):
                p = LIGHT.replace(zeta=zeta)
                fold = orbit_fold(p, 0.3, flare=flare, detent=det)
                eng = ReducedEngine(flare=flare, detent=det)
                cells = []
                for _, f0, kw in protocols:
                    r = protocol(eng, p.replace(freq=f0), "frequency", OrbitStart(), freq_stop=0.8, hold_seconds=60.0,
                                 **kw)
                    cells.append(f"{r['row']['freq_critical']} ({r['row']['outcome']}), {loss_length(r['steps']):.4f}")
                lines.append(f"| {shape} | {name} | {zeta:.5f} | {fold.end} at {fold.freq:.4f}, {fold.ell_mean:.4f} | "
                             + " | ".join(cells) + " |")
                print(lines[-1], flush=True)
    return lines


def _previous_rows() -> dict:
    """{row head: row} of the chain rows in the committed output, for cases whose store this machine lacks
    (the stores are not committed): such a row is kept, marked as kept, rather than reported as not run."""
    f = HERE / "bench_lower_fold.txt"
    out = {}
    for line in (f.read_text().splitlines() if f.exists() else []):
        parts = line.split(" | ")
        if line.startswith("| ") and len(parts) >= 3 and " s from " in parts[1]:
            head = " | ".join(parts[:2]) + " |"
            out[head] = line.removesuffix(KEPT).removesuffix(" |")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default=",".join(CHAIN_CASES), help=f"chain cases, of {sorted(CHAIN_CASES)}")
    ap.add_argument("--members", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--report-only", action="store_true", help="run no chain: tabulate what the stores hold")
    a = ap.parse_args(argv)
    cases = [c.strip() for c in a.cases.split(",") if c.strip()]
    chain = chain_rows(cases, a.members, a.jobs, a.report_only)
    lines = ["u_amp = 5 mm, zeta = 0.005 unless stated; loss length = the longest sustained step mean going down", ""]
    lines += reduced_rows() + chain + exit_rows()
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_lower_fold.txt").write_text("\n".join(out) + "\n")
