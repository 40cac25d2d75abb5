"""What sets the real rod's lower island edge: the weight, the damping and the damper's mass, not the inertia.

The default cross-check (``docs/crosscheck_default``) found the chain's real rod (exp130) lost going down at
1.40-1.70 Hz (median 1.525), after a longest step mean of 0.616-0.663 m (median 0.641), where every lumping
rule loses it at 1.15-1.25 Hz after 0.66-0.75 m. This benchmark separates the candidates. Protocol (ii)
(60 s hold at 2.5 Hz, then 0.05 Hz every 15 s), u_amp = 5 mm; the loss length is the longest step mean of a
run's sustained steps (``mjsim.crosscheck.loss_lengths``).

1. The reduced tip model (the paper's equations with an explicit Delta m): the inertia m_L + Delta m, the
   weight (m_L + w Delta m) g (``rod_weight`` w) and zeta varied apart.
2. The lumping rules on exp130 (and, 2b and 2c, the lumping and critical studies' configurations), each
   with its own damper (as the committed runs ran them) and with the chain's
   damper: the cross-check's chain runs the real rod under the 'paper' rule, so its tip damper is
   c = 2 zeta sqrt(3 (m_L + gamma L) B / ell^3), while 'rayleigh' and 'elastica' size theirs with
   m_L + (33/140) gamma ell (``damper_mass='paper'`` gives them the chain's). Also the rod's weight off
   and a longer rod (L = 1.0 m of the same strip, gamma L = 83.75 g; the inner rod 0.2 m longer).
3. The chain at the cross-check's converged numerics (5 mm where the rod passes the exit, h = 5e-5 s), from
   mass-continuation states (from the light rod's reduced orbit; none is needed at 2 g), members 1e-9 m
   apart, each case's store in benchmarks/results/:

   ============  ===================================================  ==============================
   case          system                                               what it separates
   ============  ===================================================  ==============================
   rule_damper   exp130 under 'rayleigh': the chain's damper sized     the damper's mass (the mirror of
                 with m_L + (33/140) gamma ell, as the rules' are      section 2's chain damper)
   long_rod      exp130 on L = 1.0 m (N = 100, band 0.28-0.9 m)        the inner rod's length
   weightless    exp130 with the rod's weight off (gravcomp = 1)        the rod's weight (not default)
   light_130     a light rod (2 g) under a 130 g tip                    the weight law in the chain
   heavy_tip_*   m_L = 303 g with gamma L = 2 g and 134 g, from 2.3 Hz  the lumping run's lower-edge shift
                                                                        at the converged numerics
   ============  ===================================================  ==============================

   The chain's real and light rods as the cross-check ran them are read from
   ``docs/crosscheck_default/crosscheck.json``.

Run: ``python benchmarks/bench_lower_edge_cause.py [--cases a,b] [--members K] [--jobs 2] [--report-only]``;
output benchmarks/bench_lower_edge_cause.txt (resumable stores in benchmarks/results/).
"""
import argparse
import json
import statistics
from pathlib import Path

from reduced.engine import MassContinuationStart, OrbitStart
from reduced.ensemble import protocol_ensemble
from reduced.parameters import ParameterError, get_preset
from reduced.sweep import frequency_protocol, loss_length as sweep_loss_length

HERE = Path(__file__).resolve().parent
PROTOCOL = dict(freq_step=0.05, step_seconds=15.0, hold_seconds=60.0)
DOWN, UP = 0.8, 4.5            # freq_stop [Hz] of the two directions (the cross-check's)
#: the cross-check's converged numerics (mjsim.crosscheck.CONVERGED_*)
CONVERGED = dict(n_segments=80, timestep=5e-5, fine_band=(0.28, 0.75))
EXP130 = get_preset("exp130", freq=2.5, u_amp=0.005)
LONG = EXP130.replace(rod_length=1.0, rod_mass=0.067 / 0.8 * 1.0)
#: case -> (params, numerics, what it separates)
CASES = {
    "rule_damper": (EXP130.replace(lumping="rayleigh"), CONVERGED, "the damper's mass: m_L + 33/140 gamma ell"),
    "long_rod": (LONG, dict(n_segments=100, timestep=5e-5, fine_band=(0.28, 0.9)), "the inner rod 0.2 m longer"),
    "weightless": (EXP130.replace(rod_weight=0.0), CONVERGED, "the rod's weight off"),
    "light_130": (get_preset("B", tip_mass=0.130, rod_mass=0.002, freq=2.5), CONVERGED,
                  "the weight law: a light rod weighing 132 g (tip model: lost after 0.745 m)"),
    "heavy_tip_light_rod": (get_preset("exp303", tip_mass=0.303, rod_mass=0.002, freq=2.3), CONVERGED,
                            "m_L = 303 g, gamma L = 2 g, from 2.3 Hz (the lumping run's 1.10 Hz at N = 80)"),
    "heavy_tip_real_rod": (get_preset("exp303", tip_mass=0.303, rod_mass=0.067, freq=2.3), CONVERGED,
                           "m_L = 303 g, gamma L = 67 g (exp303), from 2.3 Hz (the lumping run's 1.40 / 3.20 Hz "
                           "at N = 80)"),
    "heavy_tip_heavy_rod": (get_preset("exp303", tip_mass=0.303, rod_mass=0.134, freq=2.3), CONVERGED,
                            "m_L = 303 g, gamma L = 134 g, from 2.3 Hz (the lumping run's 1.50 Hz at N = 80)"),
}
DEFAULT_CASES = ("rule_damper", "long_rod", "light_130", "heavy_tip_light_rod", "heavy_tip_heavy_rod")
RULES = ("paper", "rayleigh", "elastica", "none")


def member_records(out_dir) -> list:
    """The member records (task JSON) in a protocol ensemble's store, in member order ([] where none)."""
    tasks = Path(out_dir) / "tasks"
    return [json.loads(f.read_text()) for f in sorted(tasks.glob("member-*.json"))] if tasks.exists() else []


def loss_length(steps) -> float:
    """reduced.sweep.loss_length, nan where no step was sustained (for the tables' formats)."""
    ell = sweep_loss_length(steps)
    return float("nan") if ell is None else ell


def reduced_run(p, stop: float):
    r = frequency_protocol(p, stop, initial=OrbitStart(), progress=False, **PROTOCOL)
    return r.critical_value, r.outcome, loss_length(r.steps)


def tip_model_rows() -> list:
    lines = ["1. The reduced tip model (m_L = 130 g, explicit Delta m): inertia m_L + Delta m, weight (m_L + w Delta m) g",
             "| u_amp [mm] | zeta | inertia [g] | weight [g] | lost going down at [Hz] (outcome) | loss length [m] |",
             "|---|---|---|---|---|---|"]
    cases = [(u, 0.005, w, dm) for u in (0.005, 0.0035)
             for w, dm in ((0.0, 0.0), (0.0, 0.0335), (0.0, 0.067), (1.0, 0.0335), (1.0, 0.067), (1.0, 0.134))]
    cases += [(0.005, z, 0.0, 0.0) for z in (0.0025, 0.0075, 0.01)]
    for u, zeta, w, dm in cases:
        p = EXP130.replace(u_amp=u, zeta=zeta, lumping=dm, rod_weight=w)
        head = f"| {u * 1e3:g} | {zeta:g} | {p.mass * 1e3:.1f} | {(p.tip_mass + w * dm) * 1e3:.1f} |"
        try:
            f, out, ell = reduced_run(p, 0.5)
        except ParameterError:          # no orbit to start on at 2.5 Hz
            lines.append(f"{head} no orbit at 2.5 Hz | |")
            continue
        lines.append(f"{head} {f} ({out}) | {ell:.4f} |")
        print(lines[-1], flush=True)
    return lines


def rule_rows() -> list:
    lines = ["2. The lumping rules, each from its own reduced orbit at 2.5 Hz",
             "| system | rule | damper mass | down: lost at [Hz] (outcome) | loss length [m] | up: lost at [Hz] (outcome) |",
             "|---|---|---|---|---|---|"]
    systems = (("exp130", EXP130, ("rule", "paper")), ("exp130, rod weight off", EXP130.replace(rod_weight=0.0), ("rule",)),
               ("exp130 on L = 1.0 m", LONG, ("rule", "paper")))
    for label, p, dampers in systems:
        for damper in dampers:
            for rule in RULES:
                q = p.replace(lumping=rule, damper_mass=damper)
                m_c = "m_L + gamma L" if damper == "paper" or rule == "paper" else (
                    "m_L" if rule == "none" else "m_L + 33/140 gamma ell")
                try:
                    f, out, ell = reduced_run(q, DOWN)
                except ParameterError:          # no orbit to start on at 2.5 Hz
                    lines.append(f"| {label} | {rule} | {m_c} | no orbit at 2.5 Hz | | |")
                    continue
                fu, outu = reduced_run(q, UP)[:2] if label == "exp130" else ("-", "not run")
                lines.append(f"| {label} | {rule} | {m_c} | {f} ({out}) | {ell:.4f} | {fu} ({outu}) |")
                print(lines[-1], flush=True)
    return lines


def heavy_tip_rows() -> list:
    """The lumping study's small edge run (docs/studies/lumping_edges: m_L = 303 g, protocol (ii) from 2.3 Hz):
    the rules' edge shifts from gamma L = 2 g to 134 g with their own damper and with the chain's."""
    lines = ["2b. m_L = 303 g (docs/studies/lumping_edges, protocol (ii) from 2.3 Hz): the rules' edges at gamma L = 2 g "
             "and 134 g; the chain there (N = 80, one member): down 1.10 -> 1.50 Hz, up 3.10 -> 3.30 Hz",
             "| rule | damper mass | down, 2 g -> 134 g [Hz] | shift | up, 2 g -> 134 g [Hz] | shift |",
             "|---|---|---|---|---|---|"]
    for damper in ("rule", "paper"):
        for rule in RULES:
            edges = []
            for rod in (0.002, 0.134):
                p = get_preset("exp303", tip_mass=0.303, rod_mass=rod, freq=2.3, u_amp=0.005, lumping=rule,
                               damper_mass=damper)
                edges.append([reduced_run(p, stop)[0] for stop in (DOWN, UP)])
            (d0, u0), (d1, u1) = edges
            m_c = "m_L + gamma L" if damper == "paper" or rule == "paper" else (
                "m_L" if rule == "none" else "m_L + 33/140 gamma ell")
            lines.append(f"| {rule} | {m_c} | {d0} -> {d1} | {d1 - d0:+.2f} | {u0} -> {u1} | {u1 - u0:+.2f} |")
            print(lines[-1], flush=True)
    return lines


def critical_rows() -> list:
    """The critical study's reduced u_cr (protocol (i), its defaults) at 2.5 and 3 Hz with each damper."""
    from mjsim.critical_study import CriticalConfig
    from reduced.sweep import critical_curve
    cfg = CriticalConfig()
    lines = ["2c. The critical amplitude u_cr [mm] (protocol (i) as `sleeve critical-curves` runs it) with each damper; "
             "the chain (docs/studies/critical_curves, N = 80 / 2N): exp303 1.9 / 1.9 mm at 2.5 Hz, 1.5 / 1.4 mm "
             "at 3 Hz; exp130 3.4 / 2.5 mm at 2.5 Hz, none / 4.8 mm at 3 Hz",
             "| system | rule | own damper: 2.5 Hz, 3 Hz | chain's damper: 2.5 Hz, 3 Hz |", "|---|---|---|---|"]
    for system in ("exp303", "exp130"):
        for rule in RULES:
            cells = []
            for damper in ("rule", "paper"):
                p = get_preset(system, lumping=rule, damper_mass=damper, u_amp=cfg.u_start, freq=2.5)
                c = critical_curve(p, [2.5, 3.0], u_start=cfg.u_start, u_max=cfg.u_max, progress=False,
                                   **cfg.protocol_kw())
                cells.append(", ".join(f"{u * 1e3:.1f}" for u in c.u_critical))
            lines.append(f"| {system} | {rule} | {cells[0]} | {cells[1]} |")
            print(lines[-1], flush=True)
    return lines


def engine(numerics: dict):
    from mjsim.builder import ModelSettings
    from mjsim.engine import MujocoEngine
    st = ModelSettings(fine_factor=2, **numerics)
    return MujocoEngine(n_segments=numerics["n_segments"], timestep=numerics["timestep"], settings=st)


def _chain_row(label: str, what: str, recs: list) -> str:
    done = [r for r in recs if r["status"] == "done"]
    failed = [r for r in recs if r["status"] != "done"]
    ells = [loss_length(r["value"]["steps"]) for r in done]
    crit = [r["value"]["row"]["freq_critical"] for r in done if r["value"]["row"]["freq_critical"] is not None]
    lost = ", ".join(f"{r['value']['row']['freq_critical']} ({r['value']['row']['outcome']})" for r in done) or "-"
    med = f" (median {statistics.median(crit):.3f})" if crit else ""
    note = f"; {len(failed)} failed: {failed[0]['error']}" if failed else ""
    ell_txt = ", ".join(f"{v:.3f}" for v in ells) + (f" (median {statistics.median(ells):.3f})" if ells else "-")
    return f"| {label} | {what} | {len(done)} | {lost}{med}{note} | {ell_txt} |"


def chain_rows(cases, members: int, jobs: int, report_only: bool) -> list:
    lines = ["3. The chain (converged numerics; members 1e-9 m apart), protocol (ii) down",
             "| case | what it separates | members | lost at [Hz] (outcome) | loss length [m] |", "|---|---|---|---|---|"]
    cc = json.loads((HERE.parent / "docs" / "crosscheck_default" / "crosscheck.json").read_text())
    loss = cc["real_rod"]["loss_lengths"]
    for label, key, rod in (("cross-check, real rod (exp130, damper m_L + gamma L)", "real", "real_rod"),
                            ("cross-check, light rod (m_L = 195 g)", "light", "light_rod")):
        e, ell = cc[rod]["edges"]["down"]["mujoco"], loss[key]["down"]["mujoco"]
        lines.append(f"| {label} | baseline | {e['n']} | {', '.join(f'{v:g}' for v in e['values'])} (median "
                     f"{e['median']:.3f}) | {', '.join(f'{v:.3f}' for v in ell['values'])} (median {ell['median']:.3f}) |")
    for case in cases:
        p, numerics, what = CASES[case]
        out_dir = HERE / "results" / f"bench_lower_edge_cause_{case}"
        if not report_only:
            protocol_ensemble(engine(numerics), p, "frequency", MassContinuationStart(), members, out_dir, jobs=jobs,
                              progress=True, freq_stop=DOWN, **PROTOCOL)
        lines.append(_chain_row(case, what, member_records(out_dir)))
        print(lines[-1], flush=True)
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES), help=f"chain cases, of {sorted(CASES)}")
    ap.add_argument("--members", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="run no chain: tabulate what the stores hold")
    a = ap.parse_args(argv)
    cases = [c.strip() for c in a.cases.split(",") if c.strip()]
    lines = ["protocol (ii) from 2.5 Hz (60 s hold, 0.05 Hz per 15 s), u_amp = 5 mm unless stated; loss length = the "
             "longest sustained step mean going down", ""]
    lines += tip_model_rows() + [""] + rule_rows() + [""] + heavy_tip_rows() + [""] + critical_rows() + [""]
    lines += chain_rows(cases, a.members, a.jobs, a.report_only)
    print("\n".join(lines))
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_lower_edge_cause.txt").write_text("\n".join(out) + "\n")
