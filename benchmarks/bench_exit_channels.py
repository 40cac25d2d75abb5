"""Two channels of the chain's exit into the reduced model: the sliding drag and the cell ripple, per contact.

``bench_torus_modes.txt`` finds the chain's torus in both of the reduced model's Floquet pairs, in
proportions that depend on the contact: at the default contact (time constant 2e-4 s, h = 5e-5 s) mostly
the modulation pair, at the stiffest contact h = 2.5e-5 s allows (5e-5 s) mostly the axial pair. The pulled
drag (``bench_pull_through_contacts.txt``) predicts the chain's upper edge at the default contact and misses it
at the stiffest one. This benchmark measures the other channel, the cell ripple, on the chain's own orbit
at each contact (:func:`reduced.detent.fit_exit_force`: 30 s at 2.5 Hz from the ringdown's start, 400 samples
per period, 5 mm cells, against the reduced model with the flare) and runs the reduced model with the flare
and (i) the pulled drag alone, (ii) the fitted ripple alone, (iii) both, over 8 ripple phases psi = 2 pi k / 8
(the hinge phase, which a sweep walks through): protocol (ii) up from the 2.5 Hz orbit (60 s hold, 0.05 Hz
per 15 s), and the strobe's modulation and axial bands at 2.5 Hz at the fitted psi (``bench_torus_modes``'s
measure). Only the drag law and the ripple come from the chain; nothing is fitted to an edge.

Run: ``python benchmarks/bench_exit_channels.py [--jobs 2]``; output benchmarks/bench_exit_channels.txt (the
chain's two fits in the resumable store benchmarks/results/bench_exit_channels).
"""
import argparse
import dataclasses
import math
import statistics
from pathlib import Path

from mjsim.builder import GuideSettings, ModelSettings
from mjsim.engine import MujocoEngine
from mjsim.pull import DragLaw
from reduced.analysis import poincare
from reduced.detent import ExitForceFit
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, run_or_read
from reduced.flare import Flare
from reduced.sweep import critical_of, end_of, frequency_protocol

from bench_edge_convergence import BAND, LIGHT, PROTOCOL
from bench_edge_widths import LAWS
from bench_torus_modes import SECONDS, bands

HERE = Path(__file__).resolve().parent
FIT_FREQ = 2.5
FIT_SECONDS = 30.0
DS = LIGHT.rod_length / 160      # the 5 mm cell of the band
PHASES = 8
#: contact -> (label, guide solref, timestep [s], pulled law name in LAWS, the chain's upper edges and torus)
CONTACTS = {
    "tc2e-4": ("contact time constant 2e-4 s, h 5e-5 s (the cross-check's numerics)", (2e-4, 1.0), 5e-5, "tc2e-4",
               "chain: up 3.00-3.10 Hz (median 3.075, docs/crosscheck_default; 3.025 in bench_edge_convergence); "
               "torus at 2.5 Hz: modulation 1.58 mm, axial 1.85 mm (bench_torus_modes.txt)"),
    "tc5e-5": ("contact time constant 5e-5 s, h 2.5e-5 s (the stiffest contact)", (5e-5, 1.0), 2.5e-5, "tc5e-5 h2.5e-5",
               "chain: up 2.90 / 3.05 Hz and more members in bench_edge_convergence.txt; "
               "torus at 2.5 Hz: modulation 6.39 mm, axial 9.13 mm (bench_torus_modes.txt)"),
}


def chain(solref, timestep) -> MujocoEngine:
    return MujocoEngine(settings=ModelSettings(n_segments=80, fine_band=BAND, timestep=timestep,
                                               guide=GuideSettings(solref=solref)), samples_per_period=400)


def tasks() -> list:
    return [Task(f"exit-{name}", "reduced.tasks:exit_force",
                 dict(engine=chain(solref, h), params=LIGHT.replace(freq=FIT_FREQ), duration=FIT_SECONDS, ds=DS,
                      flare=Flare(), label=label))
            for name, (label, solref, h, _, _) in CONTACTS.items()]


def variants(fit: ExitForceFit, law: DragLaw, psi: float) -> dict:
    """The reduced model's three extensions at ripple phase psi: drag, ripple, both."""
    ripple = fit.detent(psi=psi)
    return {"pulled drag": law.detent(),
            "fitted ripple": dataclasses.replace(ripple, drag=0.0, drag_theta2=0.0),
            "pulled drag + fitted ripple": dataclasses.replace(ripple, drag=law.drag, drag_theta2=law.drag_theta2)}


def up_edge(detent) -> str:
    r = frequency_protocol(LIGHT, PROTOCOL["freq_stop"], freq_step=PROTOCOL["freq_step"],
                           step_seconds=PROTOCOL["step_seconds"], hold_seconds=PROTOCOL["hold_seconds"],
                           initial=OrbitStart(), progress=False, engine=ReducedEngine(flare=Flare(), detent=detent))
    row = {"outcome": r.outcome, "freq_critical": r.critical_value, "end_value": r.end_value}
    return critical_of(row), f"{end_of(row)} ({r.outcome})" if r.outcome != "sustained" else "> stop"


def torus(detent) -> str:
    p = LIGHT.replace(freq=FIT_FREQ)
    res = ReducedEngine(flare=Flare(), detent=detent).run(p, SECONDS, OrbitStart())
    if res.outcome != "sustained":
        return f"{res.outcome}"
    _, strobe = poincare(res.t, res.ell, FIT_FREQ, math.fmod(res.t[0] * FIT_FREQ, 1.0))
    b = bands(strobe)
    return f"{b['modulation'][0] * 1e3:.2f} / {b['axial'][0] * 1e3:.2f}"


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    a = ap.parse_args(argv)
    ts = tasks()
    outs = run_or_read(ts, HERE / "results" / "bench_exit_channels", report_only=a.report_only, jobs=a.jobs,
                       progress=True, desc="exit fits").outcomes
    lines = [f"light rod, u_amp = 5 mm; exit force fitted on the chain at {FIT_FREQ:g} Hz over {FIT_SECONDS:g} s "
             f"(5 mm cells, against the reduced model with the flare); the reduced model with the flare and the "
             f"contact's pulled drag and/or the fitted ripple, {PHASES} ripple phases; protocol (ii) up from the "
             "2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s); torus = the strobe's modulation / axial band rms [mm] over "
             f"{SECONDS:g} s at {FIT_FREQ:g} Hz at the fitted phase", ""]
    for t, (name, (label, _, _, law_name, chain_says)) in zip(ts, CONTACTS.items()):
        o = outs.get(t.key)
        if o is None or o.status != "done" or not o.value["fit"]:
            lines.append(f"{name}: no fit ({'not run' if o is None else o.status})")
            continue
        fit = ExitForceFit.from_dict(o.value["fit"])
        law = DragLaw(*LAWS[law_name])
        amp = ", ".join(f"{a * 100:.2f} %" for a in fit.amplitude)
        lines += [f"## {name}: {label}",
                  f"fit: ripple amplitude / M^2/(2B) by |theta_L| quartile ({', '.join(f'{x:.2f}' for x in fit.theta_bands)} "
                  f"rad): {amp}; psi {fit.psi:+.2f} rad; fitted drag {fit.drag:.4f} {fit.drag_theta2:+.3f} theta^2 N s/m "
                  f"(pulled: {law.drag:.4f} {law.drag_theta2:+.3f} theta^2); residual rms {fit.residual_rms:.4f} N",
                  chain_says,
                  "| reduced + flare + | up f_cr over the phases: median (min-max) [Hz] | values | torus at the fitted psi [mm] |",
                  "|---|---|---|---|"]
        rows = {}
        for k in range(PHASES):
            psi = 2.0 * math.pi * k / PHASES
            for v, det in variants(fit, law, psi).items():
                if v == "pulled drag" and k > 0:
                    continue             # no phase in a drag
                rows.setdefault(v, []).append(up_edge(det))
        for v, res in rows.items():
            crit = [c for c, _ in res if c is not None]
            med = f"{statistics.median(crit):.3f} ({min(crit):.2f}-{max(crit):.2f})" if crit else "-"
            lines.append(f"| {v} | {med} | {', '.join(s for _, s in res)} | "
                         f"{torus(variants(fit, law, fit.psi)[v])} |")
            print(lines[-1], flush=True)
        lines.append("")
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_exit_channels.txt").write_text("\n".join(out) + "\n")
