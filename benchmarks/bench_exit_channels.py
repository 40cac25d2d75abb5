"""The chain's exit in the reduced model, channel by channel: the sliding drag, the cell ripple and what is left.

``bench_torus_modes.txt`` finds the chain's torus in both of the reduced model's Floquet pairs, in
proportions that depend on the contact: at the default contact (time constant 2e-4 s, h = 5e-5 s) mostly
the modulation pair, at the stiffest contact h = 2.5e-5 s allows (5e-5 s) mostly the axial pair. The pulled
drag (``bench_pull_through_contacts.txt``) predicts the chain's upper edge at the default contact and misses it
at the stiffest one. This benchmark measures the other channel, the cell ripple, on the chain's own orbit
at each contact (:func:`reduced.detent.fit_exit_force`: 30 s at 2.5 Hz from the ringdown's start, 400 samples
per period, 5 mm cells, against the reduced model with the flare), and what that fit leaves below 25 Hz (its
``residual_bands``, fed back as prescribed tones of the same rms per band: a force of time alone, with the band's
power but not its phases), and runs the reduced model with the flare and (i) the pulled drag alone, (ii) the
fitted ripple alone, (iii) both, (iv) the drag and the residual, (v) all three. Members k = 0-7 take the ripple
phase psi = 2 pi k / 8 (the hinge phase, which a sweep walks through; k = 0 the fitted psi) and the tones'
seed k: protocol (ii) up from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s), and the strobe's modulation and
axial bands at 2.5 Hz (``bench_torus_modes``'s measure, median of members 0-2). Only the drag law, the ripple
and the residual's spectrum come from the chain; nothing is fitted to an edge. The residual is measured along
the chain's own trajectory, so (iv)-(v) test whether the reduced model forced by what it fails to explain
reproduces the chain's torus and edge, not where that force comes from.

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
from reduced.sweep import frequency_protocol

from bench_edge_convergence import BAND, LIGHT, PROTOCOL
from bench_pull_through import pulled_laws
from bench_torus_modes import SECONDS, bands

HERE = Path(__file__).resolve().parent
FIT_FREQ = 2.5
FIT_SECONDS = 30.0
DS = LIGHT.rod_length / 160      # the 5 mm cell of the band
PHASES = 8
#: contact -> (label, guide solref, timestep [s], pulled law's contact in bench_pull_through_contacts.txt, the chain's upper edges and torus)
CONTACTS = {
    "tc2e-4": ("contact time constant 2e-4 s, h 5e-5 s (the cross-check's numerics)", (2e-4, 1.0), 5e-5, "tc2e-4",
               "chain: up 3.00-3.10 Hz (median 3.075, docs/crosscheck_default; 3.025 in bench_edge_convergence); "
               "torus at 2.5 Hz: modulation 1.58 mm, axial 1.85 mm (bench_torus_modes.txt)"),
    "tc1e-4": ("contact time constant 1e-4 s, h 5e-5 s", (1e-4, 1.0), 5e-5, "tc1e-4",
               "chain: up 3.05 / 3.15 Hz (median 3.10, bench_edge_convergence.txt)"),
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


#: What the fit leaves below this frequency [Hz] is fed back as a prescribed force (the orbit's slow modes
#: and the drive's harmonics lie below it; above it is contact and hinge vibration, bench_exit_noise.txt).
RESIDUAL_BELOW = 25.0


def variants(fit: ExitForceFit, law: DragLaw, k: int) -> dict:
    """The reduced model's extensions for member k: ripple phase psi = 2 pi k / PHASES (k = 0: the fitted
    psi) and the residual's tones from seed k."""
    psi = fit.psi if k == 0 else 2.0 * math.pi * k / PHASES
    ripple = fit.detent(psi=psi)
    drag = dict(drag=law.drag, drag_theta2=law.drag_theta2)
    tones = fit.residual_tones(below=RESIDUAL_BELOW, seed=k)
    return {"pulled drag": law.detent(),
            "fitted ripple": dataclasses.replace(ripple, drag=0.0, drag_theta2=0.0),
            "pulled drag + fitted ripple": dataclasses.replace(ripple, **drag),
            f"pulled drag + residual < {RESIDUAL_BELOW:g} Hz": dataclasses.replace(law.detent(), tones=tones),
            f"pulled drag + fitted ripple + residual < {RESIDUAL_BELOW:g} Hz": dataclasses.replace(ripple, **drag,
                                                                                               tones=tones)}


def up_edge(detent) -> str:
    r = frequency_protocol(LIGHT, PROTOCOL["freq_stop"], freq_step=PROTOCOL["freq_step"],
                           step_seconds=PROTOCOL["step_seconds"], hold_seconds=PROTOCOL["hold_seconds"],
                           initial=OrbitStart(), progress=False, engine=ReducedEngine(flare=Flare(), detent=detent))
    return r.critical_value, f"{r.end_value} ({r.outcome})" if r.outcome != "sustained" else "> stop"


TORUS_MEMBERS = 3


def torus(detents: list) -> str:
    """'modulation / axial' band rms [mm] at FIT_FREQ, the median over the members given."""
    p = LIGHT.replace(freq=FIT_FREQ)
    mod, ax = [], []
    for det in detents:
        res = ReducedEngine(flare=Flare(), detent=det).run(p, SECONDS, OrbitStart())
        if res.outcome != "sustained":
            return f"{res.outcome}"
        _, strobe = poincare(res.t, res.ell, FIT_FREQ, math.fmod(res.t[0] * FIT_FREQ, 1.0))
        b = bands(strobe)
        mod.append(b["modulation"][0] * 1e3)
        ax.append(b["axial"][0] * 1e3)
    return f"{statistics.median(mod):.2f} / {statistics.median(ax):.2f}"


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    a = ap.parse_args(argv)
    ts = tasks()
    laws = pulled_laws()
    outs = run_or_read(ts, HERE / "results" / "bench_exit_channels", report_only=a.report_only, jobs=a.jobs,
                       progress=True, desc="exit fits").outcomes
    lines = [f"light rod, u_amp = 5 mm; exit force fitted on the chain at {FIT_FREQ:g} Hz over {FIT_SECONDS:g} s "
             f"(5 mm cells, against the reduced model with the flare); the reduced model with the flare and the "
             f"contact's pulled drag, the fitted ripple and/or what the fit leaves below {RESIDUAL_BELOW:g} Hz (as "
             f"tones of its band rms); {PHASES} members (ripple phase 2 pi k / {PHASES}, k = 0 the fitted one; tones' "
             "seed k); protocol (ii) up from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s); torus = the strobe's "
             f"modulation / axial band rms [mm] over {SECONDS:g} s at {FIT_FREQ:g} Hz", ""]
    for t, (name, (label, _, _, law_name, chain_says)) in zip(ts, CONTACTS.items()):
        o = outs.get(t.key)
        if o is None or o.status != "done" or not o.value["fit"]:
            lines.append(f"{name}: no fit ({'not run' if o is None else o.status})")
            continue
        fit = ExitForceFit.from_dict(o.value["fit"])
        law = laws[law_name]
        amp = ", ".join(f"{a * 100:.2f} %" for a in fit.amplitude)
        low = ", ".join(f"{lo:g}-{hi:g} Hz {r * 1e3:.1f}" for lo, hi, r in fit.residual_bands)
        lines += [f"## {name}: {label}",
                  f"fit: ripple amplitude / M^2/(2B) by |theta_L| quartile ({', '.join(f'{x:.2f}' for x in fit.theta_bands)} "
                  f"rad): {amp}; psi {fit.psi:+.2f} rad; fitted drag {fit.drag:.4f} {fit.drag_theta2:+.3f} theta^2 N s/m "
                  f"(pulled: {law.drag:.4f} {law.drag_theta2:+.3f} theta^2); residual rms {fit.residual_rms:.4f} N",
                  f"what the fit leaves, by band [mN rms]: {low}",
                  chain_says,
                  "| reduced + flare + | up f_cr over the members: median (min-max) [Hz] | values | "
                  f"torus at {FIT_FREQ:g} Hz, median of {TORUS_MEMBERS} members [mm] |",
                  "|---|---|---|---|"]
        members = [variants(fit, law, k) for k in range(PHASES)]
        for v in members[0]:
            dets = [members[0][v]] if v == "pulled drag" else [m[v] for m in members]   # no phase in a drag
            res = [up_edge(d) for d in dets]
            crit = [c for c, _ in res if c is not None]
            med = f"{statistics.median(crit):.3f} ({min(crit):.2f}-{max(crit):.2f})" if crit else "-"
            lines.append(f"| {v} | {med} | {', '.join(s for _, s in res)} | {torus(dets[:TORUS_MEMBERS])} |")
            print(lines[-1], flush=True)
        lines.append("")
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_exit_channels.txt").write_text("\n".join(out) + "\n")
