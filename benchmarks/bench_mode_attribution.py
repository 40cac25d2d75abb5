"""What in the chain moves its modulation mode: one ringdown per candidate, every other setting fixed.

bench_slow_mode measures the light rod's modulation pair in both engines: at 2.25 Hz the 5 mm chain at
h = 5e-5 s gives |mu| 0.980, rotation nu 0.106 per period, where the reduced model gives 0.990 / 0.138, and
at 2.5 Hz the chain is on a torus (0.999) where the reduced orbit is stable (0.991). Here each candidate
cause is changed alone from that chain (graded, ds = 5 mm over the band that passes the exit, h = 5e-5 s,
guide contact time constant 2e-4 s, oscillator drive, 2 g rod) and the same 80 s ringdown (reduced orbit
with y_tip + 3 mm, ell once per period, two damped rotations fitted) is repeated. A candidate that moves
nu or |mu| toward the reduced model's values is a cause; one that moves nothing is ruled out, to the
ringdown's resolution (two runs strobed at different phases agree to 4e-4 in |mu|).

Candidates: the guide's contact time constant at fixed h (1e-4 and 4e-4 s; at h = 2.5e-5 s with 1e-4 s,
which separates h from the time constant); ds at the exit (2.5 mm); the flare radius (0.3 and 1.2 m against
0.6 m); the rod's distributed mass (0.5 g against 2 g, the reduced model's tip mass unchanged); the tip
damper's zero-order hold and the oscillator drive (the servo drive, which updates the damper every step);
a clearance of 0.1 mm between the node spheres and each wall (the default is none); the contact time constant
3e-4 s, between the quiet 2e-4 s and the unstable 4e-4 s.

Run: ``python benchmarks/bench_mode_attribution.py [--jobs 2] [--report-only]``; output
benchmarks/bench_mode_attribution.txt (runs in a resumable store, benchmarks/results/bench_mode_attribution;
the baseline is read from bench_slow_mode's store).
"""
import argparse
from pathlib import Path

import numpy as np

from reduced.engine import ReducedEngine
from reduced.execution import Task, run_or_read
from reduced.floquet import floquet_scan

from bench_slow_mode import DURATION, LIGHT, chain_tasks as slow_mode_tasks, CHAIN_RUNS as SLOW_MODE_RUNS

HERE = Path(__file__).resolve().parent
BAND = (0.32, 0.50)          # the external lengths whose exit band is cut to ds / fine_factor [m]
H = 5e-5                     # the baseline timestep [s]

#: name -> (what it changes, ModelSettings overrides, GuideSettings overrides, rod mass [kg]); the
#: baseline is bench_slow_mode's 'graded2_h5e-5'
CANDIDATES = {
    "tc1e-4": ("contact time constant 1e-4 s", {}, {"solref": (1e-4, 1.0)}, 0.002),
    "ds2.5mm": ("ds 2.5 mm at the exit", {"fine_factor": 4}, {}, 0.002),
    "tc4e-4": ("contact time constant 4e-4 s", {}, {"solref": (4e-4, 1.0)}, 0.002),
    "rod0.5g": ("rod 0.5 g", {}, {}, 0.0005),
    "flare0.3": ("flare radius 0.3 m", {}, {"flare_radius": 0.3}, 0.002),
    "flare1.2": ("flare radius 1.2 m", {}, {"flare_radius": 1.2}, 0.002),
    "servo": ("servo drive, damper every step", {"drive": "servo"}, {}, 0.002),
    "clear0.1mm": ("clearance 0.1 mm per wall", {}, {"clearance": 1e-4}, 0.002),
    "tc3e-4": ("contact time constant 3e-4 s", {}, {"solref": (3e-4, 1.0)}, 0.002),
    "h2.5e-5_tc1e-4": ("h 2.5e-5 s, contact time constant 1e-4 s", {"timestep": 2.5e-5},
                       {"solref": (1e-4, 1.0)}, 0.002),
}

#: (candidate, freq [Hz]) in the order they run: the first three candidates at 2.25 Hz, where the baseline's
#: fit is clean (rms 0.1 mm); ds = 2.5 mm up the frequency, where the 5 mm baseline is on a torus from 2.5 Hz;
#: the contact time constant 1e-4 s at 4 steps (h = 2.5e-5 s: 2 steps is MuJoCo's floor, where the
#: 1e-4 s run at h = 5e-5 s sits); then the other candidates at 2.25 Hz
RUNS = ([(c, 2.25) for c in ("tc1e-4", "ds2.5mm", "tc4e-4")] + [("ds2.5mm", 2.5), ("ds2.5mm", 2.75)]
        + [(c, 2.25) for c in ("h2.5e-5_tc1e-4", "flare0.3", "rod0.5g", "flare1.2", "servo", "clear0.1mm", "tc3e-4")]
        + [("tc3e-4", 2.5), ("servo", 2.5)])


def engine(candidate: str):
    from mjsim.builder import GuideSettings, ModelSettings
    from mjsim.engine import MujocoEngine
    _, model_kw, guide_kw, _ = CANDIDATES[candidate]
    kw = dict(n_segments=80, fine_band=BAND, timestep=H)
    kw.update(model_kw)
    if guide_kw:
        kw["guide"] = GuideSettings(**guide_kw)
    return MujocoEngine(settings=ModelSettings(**kw))


def tasks() -> list:
    out = []
    for c, f in RUNS:
        p = LIGHT.replace(freq=f, rod_mass=CANDIDATES[c][3])
        out.append(Task(f"{c}-f{f:g}", "reduced.tasks:ringdown",
                        dict(engine=engine(c), params=p, duration=DURATION, label=c)))
    return out


def _cells(row: dict) -> str:
    if row.get("outcome") != "sustained":
        return f"| {row.get('outcome')} within {row.get('periods')} periods | | | |"
    return (f"| {row['modulation_modulus']:.4f} | {row['modulation_rotation']:.4f} | "
            f"{row['axial_amplitude'] * 1e3:.2f} | {row['fit_rms'] * 1e3:.2f} |")


def figure(reduced_scan, baseline, ts, outcomes, path) -> None:
    """Left: the modulation modulus against f (reduced model, the 5 mm baseline, ds = 2.5 mm); right: the
    stroboscopic ell of the 2.25 Hz ringdowns of the baseline and the contact and ds candidates."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2))
    a.plot([r.freq for r in reduced_scan], [r.modulation()[0] for r in reduced_scan], "k-", label="reduced model (Newton)")
    a.axhline(1.0, color="0.6", lw=0.8)
    base_f = sorted(baseline)
    a.plot(base_f, [baseline[f]["row"]["modulation_modulus"] for f in base_f], "o--", color="C0", label="chain, ds 5 mm")
    pts = [(t, c, f) for t, (c, f) in zip(ts, RUNS) if t.key in outcomes and outcomes[t.key].status == "done"]
    fine = sorted((f, outcomes[t.key].value["row"]) for t, c, f in pts if c == "ds2.5mm")
    fine = [(f, r) for f, r in fine if r["outcome"] == "sustained"]
    if fine:
        a.plot([f for f, _ in fine], [r["modulation_modulus"] for _, r in fine], "s-", color="C1",
               label="chain, ds 2.5 mm")
    # one colour and one legend entry per candidate, at every frequency it ran
    others = [c for c in CANDIDATES if c != "ds2.5mm"]
    for t, c, f in pts:
        r = outcomes[t.key].value["row"]
        if c == "ds2.5mm" or r["outcome"] != "sustained":
            continue
        i = others.index(c)
        seen = f"chain, {CANDIDATES[c][0]}" in a.get_legend_handles_labels()[1]
        a.plot(f + 0.01 * (i + 1), r["modulation_modulus"], "^", color=f"C{(i + 2) % 10}",
               label=None if seen else f"chain, {CANDIDATES[c][0]}")
    a.set_xlabel("drive frequency f [Hz]"); a.set_ylabel("modulation pair |mu| per period [-]")
    a.set_title("light rod, ringdowns (above 1: unstable); 2.25 Hz candidates spread in f to be seen", fontsize=9)
    a.legend(fontsize=6)
    traces = [("chain, ds 5 mm (baseline)", baseline.get(2.25))]
    for t, c, f in pts:
        if f == 2.25 and c in ("tc1e-4", "tc4e-4", "ds2.5mm"):
            traces.append((f"chain, {CANDIDATES[c][0]}", outcomes[t.key].value))
    for i, (lab, value) in enumerate(traces):
        if value is None or value["row"]["outcome"] != "sustained":
            continue
        b.plot((np.asarray(value["strobe"]) - value["row"]["ell_center"]) * 1e3 + 10 * i, ".-", ms=2, lw=0.5,
               color=f"C{i}", label=lab)
    b.set_xlabel("drive period k"); b.set_ylabel("strobed ell - centre [mm], +10 mm per trace")
    b.set_title("ringdowns at 2.25 Hz from the reduced orbit + 3 mm", fontsize=10)
    b.legend(fontsize=7)
    fig.tight_layout(); fig.savefig(path, dpi=110); plt.close(fig)



def reduced_extension_lines(base) -> list:
    """The reduced model's modulation pair at 2.25 Hz under its two exit extensions: the quasi-static flare
    at three radii (Newton), a cell ripple of the axial force at 0.3 x the chain's measured static 5 mm
    detent over 8 phases (Newton), and the full detent (ringdowns, 4 phases: Newton needs a smooth map).
    ``base``: the paper model's orbit at 2.25 Hz (a FloquetResult), the Newton guess for the others."""
    import math

    from reduced.detent import Detent
    from reduced.flare import Flare
    from reduced.floquet import periodic_orbit
    from reduced.tasks import ringdown

    p = LIGHT.replace(freq=2.25)
    out = ["## The reduced model's exit extensions at 2.25 Hz (modulation |mu|, nu)",
           f"paper's sharp exit: {base.modulation()[0]:.4f}, {base.modulation()[1]:.4f}"]
    for radius in (0.3, 0.6, 1.2):
        r = periodic_orbit(p, base.state, flare=Flare(radius=radius))
        out.append(f"flare R = {radius:g} m (reduced.flare): {r.modulation()[0]:.4f}, {r.modulation()[1]:.4f}")
    mods, nus = [], []
    for k in range(8):
        r = periodic_orbit(p, base.state, detent=Detent.for_chain(0.005, psi=2 * math.pi * k / 8, scale=0.3))
        mods.append(r.modulation()[0]); nus.append(r.modulation()[1])
    amp = Detent.for_chain(0.005, scale=0.3).relative_amplitude(0.4)
    out.append(f"cell ripple at 0.3 x the 5 mm static detent ({amp * 100:.1f} % of the mean axial force at "
               f"theta_L = 0.4 rad), 8 phases psi: |mu| {min(mods):.4f}-{max(mods):.4f}, nu {min(nus):.4f}-{max(nus):.4f}")
    cells = []
    for k in range(4):
        row = ringdown(ReducedEngine(detent=Detent.for_chain(0.005, psi=k * math.pi / 2)), p, DURATION)["row"]
        cells.append(f"{row['modulation_modulus']:.4f} ({row['fit_rms'] * 1e3:.1f} mm rms)"
                     if row["outcome"] == "sustained" else row["outcome"])
    amp1 = Detent.for_chain(0.005).relative_amplitude(0.4)
    out.append(f"the full 5 mm static detent ({amp1 * 100:.1f} %), ringdowns at psi = 0, pi/2, pi, 3 pi/2: "
               + ", ".join(cells))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="run nothing: tabulate what the store holds")
    a = ap.parse_args(argv)
    freqs = sorted({f for _, f in RUNS})
    # one continuation in frequency serves the table's reference rows, the figure's line and the extensions
    scan = floquet_scan(LIGHT, sorted(set(np.round(np.arange(2.0, 3.41, 0.1), 3)) | set(freqs)))
    reduced = {r.freq: r for r in scan}
    base_tasks = slow_mode_tasks()
    base = run_or_read(base_tasks, HERE / "results" / "bench_slow_mode", report_only=True).outcomes
    baseline = {}
    for t, (case, f, zeta, z0, rod) in zip(base_tasks, SLOW_MODE_RUNS):
        if case == "graded2_h5e-5" and t.key in base and base[t.key].status == "done":
            baseline[f] = base[t.key].value
    ts = tasks()
    res = run_or_read(ts, HERE / "results" / "bench_mode_attribution", report_only=a.report_only, jobs=a.jobs,
                      desc="attribution ringdowns")
    lines = [f"light rod, u_amp = 5 mm, {DURATION:g} s ringdowns from the reduced orbit with y_tip + 3 mm; "
             f"baseline chain: graded, ds 5 mm at the exit, h {H:g} s, contact time constant 2e-4 s, flare 0.6 m, "
             "oscillator drive, rod 2 g",
             "| f [Hz] | engine / change | modulation \\|mu\\| | nu [1/period] | axial amplitude [mm] | fit rms [mm] |",
             "|---|---|---|---|---|---|"]
    for f in freqs:
        mod, rot = reduced[f].modulation()
        lines.append(f"| {f:.2f} | reduced model (Newton) | {mod:.4f} | {rot:.4f} | | |")
        if f in baseline:
            lines.append(f"| {f:.2f} | chain, baseline " + _cells(baseline[f]["row"]))
        for t, (c, fc) in zip(ts, RUNS):
            if fc != f:
                continue
            o = res.outcomes.get(t.key)
            body = _cells(o.value["row"]) if o is not None and o.status == "done" else "| not run | | | |"
            lines.append(f"| {f:.2f} | chain, {CANDIDATES[c][0]} {body}")
    figure(scan, baseline, ts, res.outcomes, HERE / "bench_mode_attribution.png")
    lines.append("figure: benchmarks/bench_mode_attribution.png")
    lines += [""] + reduced_extension_lines(reduced[2.25])
    (HERE / "bench_mode_attribution.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
