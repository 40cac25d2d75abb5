"""Does the chain's cell detent set its modulation mode? The exit force measured along the orbit, and
ringdowns with the hinges shifted against the exit.

bench_mode_attribution finds the chain's modulation pair moved by every exit setting (contact time
constant, ds, flare, clearance) with no monotone trend, and the reduced model with a cell detent
(reduced.detent) moved as much by the detent's phase alone. This benchmark tests that reading on the
chain itself, in two parts:

1. The exit force: the 5 mm chain (graded, h = 5e-5 s, flare 0.6 m, 2 g rod) run for 30 s from the
   ringdown's start (the reduced orbit with y_tip + 3 mm, 400 samples per period) at each contact
   setting, at ds = 2.5 mm and at each hinge shift. The residual of the reduced model's axial tip
   equation (with the flare, reduced.flare) on the chain's own trajectory is fitted as a smooth function
   of the tip position, a drag on d ell/dt and a cell ripple per quartile of |theta_L|
   (:func:`reduced.detent.fit_exit_force`). The fitted ripple and drag, put into the reduced model
   (reduced.detent), give its modulation pair by Newton: the prediction of the chain's multipliers from the
   measured exit force, with no fit to any multiplier.
2. The cell phase: the baseline's 80 s ringdown repeated with the rod lengthened so that the hinges
   cross the exit a quarter, a half and three quarters of a cell later (:func:`rod_length`: the hinge
   phase at the orbit's centre ell = 0.465 m moves by k/4 of a cell; the rod's length and ds change by
   under 1 %, which moves nothing else measurably), at ds = 5 mm and at 2.5 mm, and the 5 mm shifts
   1/4 and 2/4 at 2.5 Hz as well. If the detent sets the mode, |mu| follows the
   phase as the reduced model with the measured ripple predicts; if not, it stays put. The predictions
   in the txt were computed from the k = 0 fit before these ringdowns ran.

Run: ``python benchmarks/bench_dynamic_detent.py [--jobs 2] [--report-only]``; output
benchmarks/bench_dynamic_detent.txt / .png (runs in resumable stores, benchmarks/results/
bench_dynamic_detent_exit and bench_dynamic_detent; the k = 0 ringdown is bench_slow_mode's baseline, the
contact and ds ringdowns are bench_mode_attribution's).
"""
import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from reduced.execution import Task, run_or_read
from reduced.floquet import floquet_scan, periodic_orbit
from reduced.flare import Flare
from reduced.parameters import ParameterError

from bench_slow_mode import DURATION, LIGHT, chain_tasks as slow_mode_tasks, CHAIN_RUNS as SLOW_MODE_RUNS
from bench_mode_attribution import BAND, H, tasks as attribution_tasks, RUNS as ATTRIBUTION_RUNS

HERE = Path(__file__).resolve().parent
FREQ = 2.25                  # [Hz]: where the baseline's ringdown fit is clean
ELL_CENTRE = 0.465           # the 2.25 Hz orbit's mean external length [m]
EXIT_SECONDS = 30.0          # length of an exit-force run [s]
#: quarter-cell shifts of the hinges against the exit at ELL_CENTRE
SHIFTS = (1, 2, 3)
#: cell-phase ringdowns: name -> (fine_factor, shift k); the k = 0 rows are the baselines'
SHIFT_RUNS = {**{f"cell{k}": (2, k) for k in SHIFTS}, "ds2.5mm-cell2": (4, 2), "ds2.5mm-cell1": (4, 1),
              "ds2.5mm-cell3": (4, 3)}
#: the 5 mm shifts also at 2.5 Hz, where the baseline's mode is at the unit circle (0.999)
FREQ_UP = 2.5
SHIFT_RUNS_UP = {"cell1": (2, 1), "cell2": (2, 2)}
#: exit-force runs: name -> (what it is, guide contact time constant [s], fine_factor, hinge shift k)
EXIT_RUNS = {
    "tc2e-4": ("5 mm, contact time constant 2e-4 s (baseline)", 2e-4, 2, 0),
    "tc1e-4": ("5 mm, contact time constant 1e-4 s", 1e-4, 2, 0),
    "tc3e-4": ("5 mm, contact time constant 3e-4 s", 3e-4, 2, 0),
    "tc4e-4": ("5 mm, contact time constant 4e-4 s", 4e-4, 2, 0),
    "ds2.5mm": ("2.5 mm, contact time constant 2e-4 s", 2e-4, 4, 0),
    **{f"cell{k}": (f"5 mm, hinges +{k}/4 cell", 2e-4, 2, k) for k in SHIFTS},
}


def rod_length(k: int, fine_factor: int = 2) -> float:
    """L [m] whose hinges cross the exit k/4 cell later at ELL_CENTRE than the 0.8 m rod's (cells of
    L / (80 fine_factor))."""
    cells = ELL_CENTRE * 80 * fine_factor
    return cells / (cells / 0.8 - k / 4)


def engine(solref=(2e-4, 1.0), fine_factor=2, samples_per_period=100):
    from mjsim.builder import GuideSettings, ModelSettings
    from mjsim.engine import MujocoEngine
    return MujocoEngine(settings=ModelSettings(n_segments=80, fine_band=BAND, fine_factor=fine_factor,
                                               timestep=H, guide=GuideSettings(solref=solref)),
                        samples_per_period=samples_per_period)


def ringdown_tasks() -> list:
    return [Task(f"{name}-f{f:g}", "reduced.tasks:ringdown",
                 dict(engine=engine(fine_factor=ff), params=LIGHT.replace(freq=f, rod_length=rod_length(k, ff)),
                      duration=DURATION, label=("" if ff == 2 else "2.5 mm, ") + f"hinges +{k}/4 cell"))
            for f, runs in ((FREQ, SHIFT_RUNS), (FREQ_UP, SHIFT_RUNS_UP)) for name, (ff, k) in runs.items()]


def exit_params(name: str):
    _, _, ff, k = EXIT_RUNS[name]
    return LIGHT.replace(freq=FREQ, rod_length=rod_length(k, ff))


def exit_ds(name: str) -> float:
    _, _, ff, k = EXIT_RUNS[name]
    return rod_length(k, ff) / (80 * ff)


def exit_tasks() -> list:
    out = []
    for name, (label, tc, ff, k) in EXIT_RUNS.items():
        out.append(Task(f"exit-{name}", "reduced.tasks:exit_force",
                        dict(engine=engine((tc, 1.0), ff, samples_per_period=400), params=exit_params(name),
                             duration=EXIT_SECONDS, ds=exit_ds(name), flare=Flare(), label=label)))
    return out


def chain_ringdowns(ring_outcomes) -> dict:
    """freq -> name -> ringdown row of the chain, at FREQ and FREQ_UP (the baseline from bench_slow_mode,
    the contact and ds runs from bench_mode_attribution, the shifts from this benchmark's store)."""
    rows = {FREQ: {}, FREQ_UP: {}}
    base_tasks = slow_mode_tasks()
    base = run_or_read(base_tasks, HERE / "results" / "bench_slow_mode", report_only=True).outcomes
    for t, (case, f, *_r) in zip(base_tasks, SLOW_MODE_RUNS):
        if case == "graded2_h5e-5" and f in rows and t.key in base and base[t.key].status == "done":
            rows[f]["tc2e-4"] = _with_envelope(base[t.key].value)
    att_tasks = attribution_tasks()
    att = run_or_read(att_tasks, HERE / "results" / "bench_mode_attribution", report_only=True).outcomes
    for t, (c, f) in zip(att_tasks, ATTRIBUTION_RUNS):
        if f in rows and c in EXIT_RUNS and t.key in att and att[t.key].status == "done":
            rows[f][c] = _with_envelope(att[t.key].value)
    for f, runs in rows.items():
        for name in SHIFT_RUNS:
            o = ring_outcomes.get(f"{name}-f{f:g}")
            if o is not None and o.status == "done":
                runs[name] = _with_envelope(o.value)
    return rows


def _with_envelope(value: dict) -> dict:
    """A ringdown's row with the rms of its strobed ell about the fitted centre over the first and the last
    30 periods [m] (decaying, sustained or growing, whatever the fit says)."""
    row = dict(value["row"])
    s = np.asarray(value.get("strobe", []), float)
    if row.get("outcome") == "sustained" and s.size >= 60:
        dev = s - row["ell_center"]
        row["envelope"] = (float(np.std(dev[:30])), float(np.std(dev[-30:])))
    return row


def detent_from(fit: dict):
    from reduced.detent import ExitForceFit
    return ExitForceFit.from_dict(fit).detent()


def predictions(name: str, fit: dict, guess) -> dict:
    """The reduced model's modulation pair (|mu|, nu) with the flare and the fitted exit: ripple alone,
    drag alone, both."""
    p = exit_params(name)
    det = detent_from(fit)
    out = {}
    for key, d in (("flare", None), ("ripple", dataclasses.replace(det, drag=0.0, drag_theta2=0.0)),
                   ("drag", dataclasses.replace(det, scale=0.0)), ("both", det)):
        try:
            out[key] = periodic_orbit(p, guess, flare=Flare(), detent=d).modulation()
        except ParameterError:
            out[key] = (math.nan, math.nan)
    return out


def shift_curve(name: str, fit: dict, guess, n: int = 16) -> list:
    """(shift [cell], |mu| with ripple and drag, |mu| with the ripple alone) of the reduced model with the
    flare and the exit fitted on ``name``, its hinges shifted by j/n cell (psi - 2 pi j/n)."""
    p = exit_params(name)
    det = detent_from(fit)
    out = []
    for j in range(n + 1):
        row = [j / n]
        for d in (det, dataclasses.replace(det, drag=0.0, drag_theta2=0.0)):
            try:
                row.append(periodic_orbit(p, guess, flare=Flare(),
                                          detent=dataclasses.replace(d, psi=d.psi - 2 * math.pi * j / n)).modulation()[0])
            except ParameterError:
                row.append(math.nan)
        out.append(tuple(row))
    return out


def figure(fits: dict, preds: dict, rings: dict, curves: dict, path) -> None:
    """Left: the measured cell ripple against the cell phase (upper half of |theta_L|) beside the fitted
    sinusoid; middle: the chain's ringdown |mu| against the hinge shift, beside the reduced model's with
    the exit measured at no shift; right: the chain's ringdown |mu| against the reduced model's with the
    exit measured on the same chain."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from reduced.detent import PROFILE_BINS

    fig, (a, m, b) = plt.subplots(1, 3, figsize=(17, 4.6))
    ph = (np.arange(PROFILE_BINS) + 0.5) / PROFILE_BINS
    fine = np.linspace(0, 1, 200)
    for i, name in enumerate(n for n in EXIT_RUNS if n in fits and not n.startswith("cell")):
        f = fits[name]
        amp = float(np.mean(f["amplitude"][2:]))
        a.plot(ph, np.asarray(f["profile"]) * 100, "o", ms=3, color=f"C{i}", label=EXIT_RUNS[name][0])
        a.plot(fine, -amp * np.sin(2 * np.pi * fine + f["psi"]) * 100, "-", lw=0.8, color=f"C{i}")
    a.axhline(0.0, color="0.6", lw=0.6)
    a.set_xlabel("cell phase ell / ds mod 1 [-]"); a.set_ylabel("axial force beyond the model / M^2/(2B) [%]")
    a.set_title("measured exit ripple at 2.25 Hz (dots) and the fitted sinusoid (lines)", fontsize=9)
    a.legend(fontsize=6)
    for i, (base_name, ff) in enumerate((("tc2e-4", 2), ("ds2.5mm", 4))):
        if base_name not in curves:
            continue
        cv = np.asarray(curves[base_name])
        lab = f"{2.5 * 4 / ff:g} mm"
        m.plot(cv[:, 0], cv[:, 1], "-", color=f"C{i}", label=f"reduced + flare + {lab} exit (ripple, drag)")
        m.plot(cv[:, 0], cv[:, 2], ":", color=f"C{i}", label=f"reduced + flare + {lab} exit (ripple)")
        pts = [(0.0, rings.get(base_name))] + [(k / 4, rings.get(n)) for n, (f2, k) in SHIFT_RUNS.items() if f2 == ff]
        pts = [(x, r["modulation_modulus"]) for x, r in pts if r is not None and r.get("outcome") == "sustained"]
        if pts:
            m.plot(*zip(*sorted(pts)), "o", color=f"C{i}", ms=7, label=f"chain {lab}, ringdown")
    m.axhline(1.0, color="0.6", lw=0.6)
    m.set_ylim(0.96, 1.06)
    peaks = [f"{'5' if n == 'tc2e-4' else '2.5'} mm {np.nanmax(np.asarray(cv)[:, 1]):.3f}" for n, cv in curves.items()
             if np.nanmax(np.asarray(cv)[:, 1]) > 1.06]
    if peaks:
        m.text(0.02, 0.97, "off scale, peaks: " + ", ".join(peaks), transform=m.transAxes, fontsize=7, va="top")
    m.set_xlabel("hinges shifted against the exit [cell]"); m.set_ylabel("modulation |mu| [-]")
    m.set_title("the hinge phase: chain against the prediction from the unshifted exit", fontsize=9)
    m.legend(fontsize=6, loc="lower right")
    lo, hi = 0.96, 1.05
    b.plot([lo, hi], [lo, hi], "-", color="0.6", lw=0.8)
    for i, name in enumerate(EXIT_RUNS):
        if name not in preds or name not in rings or rings[name].get("outcome") != "sustained":
            continue
        y = rings[name]["modulation_modulus"]
        b.plot(preds[name]["both"][0], y, "o", color=f"C{i}", label=EXIT_RUNS[name][0])
        b.plot(preds[name]["ripple"][0], y, "x", color=f"C{i}")
    b.axhline(1.0, color="0.8", lw=0.6); b.axvline(1.0, color="0.8", lw=0.6)
    b.set_xlim(lo, hi); b.set_ylim(lo, hi)
    b.set_xlabel("reduced model + flare + measured exit: |mu| (o: ripple and drag, x: ripple)")
    b.set_ylabel("chain ringdown |mu| [-]")
    b.set_title("prediction from the measured exit force against the chain (1:1 line)", fontsize=9)
    b.legend(fontsize=6)
    fig.tight_layout(); fig.savefig(path, dpi=110); plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="run nothing: tabulate what the store holds")
    a = ap.parse_args(argv)
    res = run_or_read(exit_tasks(), HERE / "results" / "bench_dynamic_detent_exit", report_only=a.report_only,
                      jobs=a.jobs, desc="exit-force runs")
    ring = run_or_read(ringdown_tasks(), HERE / "results" / "bench_dynamic_detent", report_only=a.report_only,
                       jobs=a.jobs, desc="cell-phase ringdowns")
    by_freq = chain_ringdowns(ring.outcomes)
    rings = by_freq[FREQ]
    base = floquet_scan(LIGHT.replace(freq=FREQ), [FREQ])[0]
    fits, preds = {}, {}
    for name in EXIT_RUNS:
        o = res.outcomes.get(f"exit-{name}")
        if o is not None and o.status == "done" and o.value["fit"] is not None:
            fits[name] = o.value["fit"]
            preds[name] = predictions(name, fits[name], base.state)
    mod, rot = base.modulation()
    lines = [f"light rod, u_amp = 5 mm, {FREQ} Hz; chain: graded, h {H:g} s, flare 0.6 m, oscillator drive, rod 2 g",
             f"reduced model (sharp exit): modulation |mu| {mod:.4f}, nu {rot:.4f} per period", "",
             "## The exit force beyond the reduced model's (with the flare), fitted along 30 s of the chain",
             "(a: cell ripple / M^2/(2B) in the quartiles of |theta_L|; psi in the kernel's convention; drag "
             "D = drag + drag_theta2 theta_L^2 [N s/m]; rms of the residual force, of what the fit leaves)",
             "| chain | a per quartile (mean theta_L [rad]) | psi [rad] | drag [N s/m] | drag_theta2 | force rms [N] | left rms [N] |",
             "|---|---|---|---|---|---|---|"]
    for name, f in fits.items():
        quart = ", ".join(f"{x:.4f} ({t:.2f})" for x, t in zip(f["amplitude"], f["theta_bands"]))
        lines.append(f"| {EXIT_RUNS[name][0]} | {quart} | {f['psi']:+.2f} | {f['drag']:.3f} +- {f['drag_error']:.3f} | "
                     f"{f['drag_theta2']:+.3f} +- {f['drag_theta2_error']:.3f} | {f['force_rms']:.4f} | {f['residual_rms']:.4f} |")
    lines += ["", "## The chain's modulation pair against the reduced model's with the measured exit (Newton)",
              "| chain | chain ringdown \\|mu\\| / nu (fit rms [mm]) | strobe rms, first → last 30 periods [mm] | + flare | + flare, ripple | + flare, drag | + flare, ripple and drag |",
              "|---|---|---|---|---|---|---|"]
    extra = [n for n in SHIFT_RUNS if n not in EXIT_RUNS]
    for name in list(EXIT_RUNS) + extra:
        r = rings.get(name)
        if r is None:
            chain = "not run |"
        elif r.get("outcome") != "sustained":
            chain = f"{r.get('outcome')} within {r.get('periods')} periods |"
        else:
            env = r.get("envelope", (math.nan, math.nan))
            chain = (f"{r['modulation_modulus']:.4f} / {r['modulation_rotation']:.4f} ({r['fit_rms'] * 1e3:.2f}) | "
                     f"{env[0] * 1e3:.2f} → {env[1] * 1e3:.2f}")
        pr = preds.get(name)
        cells = " | ".join(f"{pr[k][0]:.4f} / {pr[k][1]:.4f}" for k in ("flare", "ripple", "drag", "both")) \
            if pr else "| | | "
        label = EXIT_RUNS[name][0] if name in EXIT_RUNS else f"2.5 mm, hinges +{SHIFT_RUNS[name][1]}/4 cell (no exit run)"
        lines.append(f"| {label} | {chain} | {cells} |")
    curves = {n: shift_curve(n, fits[n], base.state) for n in ("tc2e-4", "ds2.5mm") if n in fits}
    for n, cv in curves.items():
        lines.append(f"reduced + flare + the {EXIT_RUNS[n][0]} exit, hinges shifted [cell] -> |mu| (ripple and drag / "
                     "ripple): " + ", ".join(f"{x:.2f}: {p:.4f}/{q:.4f}" for x, p, q in cv[::2]))
    up = by_freq[FREQ_UP]
    ref_up = floquet_scan(LIGHT.replace(freq=FREQ_UP), [FREQ_UP])[0].modulation()
    cells = []
    for name, k in [("tc2e-4", 0)] + [(n, kk) for n, (_, kk) in SHIFT_RUNS_UP.items()]:
        r = up.get(name)
        if r is not None and r.get("outcome") == "sustained":
            env = r.get("envelope", (math.nan, math.nan))
            cells.append(f"+{k}/4: {r['modulation_modulus']:.4f} / {r['modulation_rotation']:.4f} "
                         f"({env[0] * 1e3:.2f} → {env[1] * 1e3:.2f} mm)")
        else:
            cells.append(f"+{k}/4: " + ("not run" if r is None else str(r.get("outcome"))))
    lines.append(f"at {FREQ_UP} Hz, 5 mm chain, hinges shifted [cell]: |mu| / nu (strobe rms first → last 30 periods): "
                 + "; ".join(cells) + f"; reduced model {ref_up[0]:.4f} / {ref_up[1]:.4f}")
    figure(fits, preds, rings, curves, HERE / "bench_dynamic_detent.png")
    lines.append("figure: benchmarks/bench_dynamic_detent.png")
    (HERE / "bench_dynamic_detent.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
