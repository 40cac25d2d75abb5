"""Does the chain's periodic orbit attract at the cross-check's default numerics, and does that converge?

At the default numerics (5 mm segments where the rod passes the exit, h = 5e-5 s, contact time constant 2e-4 s)
the chain's ringdowns from the reduced orbit kicked by 3 mm decay cleanly only at 2.25 Hz (|mu| = 0.984 per
period, ``docs/crosscheck_default``); at 2.0, 2.5 and 2.75 Hz the fitted modulus is 0.999-1.012 with a poor fit
(``bench_bending_rate``, section 3), while the reduced model's modulation pair stays inside the unit circle up
to 3.2 Hz. Here the same ringdown (80 s, :func:`reduced.tasks.ringdown` through the cross-check's own task) at
2.0 and 2.75 Hz with h halved (the contact time constant kept), at 2.0-2.75 Hz with the exit's segments halved (2.5 mm,
``fine_factor`` 4) and at 2.25, 2.5 and 2.75 Hz with them quartered (1.25 mm, ``fine_factor`` 8), beside the default's: the fitted modulus, the fit's rms, and how far ell still spreads at
the strobe (once per period) over the last quarter of the run, which a decaying ringdown shrinks to nothing and
a torus keeps; and the 2.5 mm chain's at 2.25 and 2.5 Hz again with kicks of 1 and 6 mm, since a torus keeps
the same late spread whatever the kick while a slow decay's scales with it; what keeps the strobe moving
(:func:`reduced.floquet.strobe_line`: a line at the modulation pair's rotation is that mode, sustained). Beside them, the reduced models' modulation multipliers and Neimark-Sacker points: the paper's
exit, the flare, and the flare with the orbit fit's drag and the chain's remaining dissipation (as
``bench_bending_rate`` builds them, from its stores).

Run: ``python benchmarks/bench_slow_mode_convergence.py [--jobs 2] [--report-only]`` (15 ringdowns, about 100
minutes on 2 cores, the three 1.25 mm ones 31-43 minutes each; the default numerics' are read from ``bench_bending_rate``'s store); output
``benchmarks/bench_slow_mode_convergence.txt``, store ``benchmarks/results/bench_slow_mode_convergence``.
"""
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

import bench_args
from mjsim.crosscheck import CrosscheckConfig, light_tasks
from reduced.execution import read_store
from reduced.floquet import strobe_line

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_slow_mode_convergence"
DEFAULT_STORE = HERE / "results" / "bench_bending_rate"
FREQS = (2.0, 2.25, 2.5, 2.6, 2.7, 2.75)
#: (label, key prefix, CrosscheckConfig changes, frequencies [Hz]) of the numerics beside the default
VARIANTS = (("h / 2", "h2", dict(timestep=2.5e-5), (2.0, 2.75)),
            ("exit ds / 2", "ds2", dict(fine_factor=4), FREQS),
            ("exit ds / 4", "ds4", dict(fine_factor=8), (2.25, 2.5, 2.75)))


#: [Hz] and [m]: the 2.5 mm chain's ringdowns repeated with other kicks, so that a torus (the same late spread
#: whatever the kick) can be told from a slow decay (a late spread that scales with the kick)
KICK_FREQS = (2.25, 2.5)
KICKS = (1e-3, 6e-3)


def variant_tasks(cfg: CrosscheckConfig) -> list:
    """The chain's ringdown tasks at FREQS for every variant, keyed by the variant, and the 2.5 mm chain's at
    KICK_FREQS with each of KICKS."""
    out = []
    for _, prefix, change, freqs in VARIANTS:
        c = dataclasses.replace(cfg, ringdown_freqs=freqs, **change)
        out += [dataclasses.replace(t, key=f"{prefix}-{t.key}") for t in light_tasks(c)[0]
                if t.key.startswith("light-ringdown-mujoco-")]
    c = dataclasses.replace(cfg, ringdown_freqs=KICK_FREQS, fine_factor=4)
    out += [dataclasses.replace(t, key=f"ds2-dy{dy * 1e3:g}mm-{t.key}", kwargs={**t.kwargs, "dy": dy})
            for t in light_tasks(c)[0] if t.key.startswith("light-ringdown-mujoco-") for dy in KICKS]
    return out


def stored_value(outs: dict, key: str):
    """The stored value of task ``key`` if it finished, else None."""
    o = outs.get(key)
    return o.value if o is not None and o.status == "done" else None


def late_spread(strobe) -> float:
    """max - min of a strobe over its last quarter [m]."""
    tail = np.asarray(strobe)[3 * len(strobe) // 4:]
    return float(tail.max() - tail.min())


def _spread(value) -> float:
    """:func:`late_spread` of a ringdown's stored strobe [m] (NaN for a row without its strobe)."""
    return late_spread(value["strobe"]) if "strobe" in value else float("nan")


def kick_lines(outs: dict) -> list:
    """The 2.5 mm chain's late strobe spread against the kick (3 mm from the variants' runs)."""
    kicks = sorted(KICKS + (3e-3,))
    lines = ["the 2.5 mm chain's kick: strobe spread over the last quarter [mm] (fitted |mu|) by kick size",
             "| f [Hz] | " + " | ".join(f"{dy * 1e3:g} mm" for dy in kicks) + " |", "|---|" + "---|" * len(kicks)]
    for f in KICK_FREQS:
        cells = []
        for dy in kicks:
            v = stored_value(outs, f"ds2-light-ringdown-mujoco-{f:.2f}" if dy == 3e-3 else
                      f"ds2-dy{dy * 1e3:g}mm-light-ringdown-mujoco-{f:.2f}")
            cells.append("not run" if v is None else
                         f"{_spread(v) * 1e3:.2f} ({v['row']['modulation_modulus']:.5f}, {v['row']['outcome']})")
        lines.append(f"| {f:g} | " + " | ".join(cells) + " |")
    return lines + [""]


def line_lines(chains: list, outs: dict) -> list:
    """What keeps the strobe moving (reduced.floquet.strobe_line): the late half's dominant line against the
    fitted and the reduced model's modulation rotations, its share of the late power, and the envelope's
    first and last windows, for every ringdown with its strobe (the kicks' too)."""
    runs = [(label, f, v) for label, _, by in chains for f, v in by.items() if v is not None and "strobe" in v]
    runs += [(f"exit ds / 2, kick {dy * 1e3:g} mm", f, stored_value(outs, f"ds2-dy{dy * 1e3:g}mm-light-ringdown-mujoco-{f:.2f}"))
             for f in KICK_FREQS for dy in KICKS]
    lines = ["what keeps the strobe moving: the dominant line of its last half (turns per period) against the "
             "fitted modulation rotation and the reduced model's; the line's share of the late power; the strobe's "
             "max - min in its first and last 14-period windows",
             "| numerics | f [Hz] | line | fitted | reduced | share | first window [mm] | last window [mm] | last / first |",
             "|---|---|---|---|---|---|---|---|---|"]
    for label, f, v in runs:
        if v is None or "strobe" not in v:
            continue
        ln, r = strobe_line(v["strobe"]), v["row"]
        lines.append(f"| {label} | {f:g} | {ln.rotation:.4f} | {r['modulation_rotation']:.4f} | "
                     f"{r['reduced_modulation_rotation']:.4f} | {ln.line_fraction:.2f} | {ln.envelope[0] * 1e3:.1f} | "
                     f"{ln.envelope[-1] * 1e3:.1f} | {ln.growth:.2f} |")
    return lines + [""]


def default_rows(cfg: CrosscheckConfig) -> dict:
    """The default numerics' ringdowns: 2.0 and 2.75 Hz from bench_bending_rate's store, 2.25 and 2.5 Hz from
    docs/crosscheck_default (rows without their strobe)."""
    default = {k: o.value for k, o in read_store(DEFAULT_STORE, [f"light-ringdown-mujoco-{f:.2f}" for f in FREQS]).items()
               if o.status == "done"}
    doc = json.loads((HERE.parent / "docs" / "crosscheck_default" / "crosscheck.json").read_text())
    for r in doc["light_rod"]["stability"]["ringdowns"]:
        if r["engine"] == "mujoco":
            default.setdefault(f"light-ringdown-mujoco-{r['freq']:.2f}", {"row": r})
    return default


def row(label: str, numerics: str, value) -> str:
    if value is None:
        return f"| {label} | {numerics} | not run | | | |"
    r = value["row"]
    spread = _spread(value)
    return (f"| {label} | {numerics} | {r['outcome']} | {r['modulation_modulus']:.5f} | {r['fit_rms'] * 1e3:.2f} | "
            f"{'-' if np.isnan(spread) else f'{spread * 1e3:.2f}'} |")


def main(argv=None) -> list:
    a = bench_args.parse(argv, __doc__)
    cfg = CrosscheckConfig()
    wall = time.perf_counter()
    tasks = variant_tasks(cfg)
    outs = bench_args.outcomes(tasks, STORE, a, "chain ringdowns")
    default = default_rows(cfg)
    # each chain's ringdowns by frequency: (label, numerics, {f: value or None})
    chains = [("default", cfg.numerics(), {f: default.get(f"light-ringdown-mujoco-{f:.2f}") for f in FREQS})]
    chains += [(label, dataclasses.replace(cfg, **change).numerics(),
                {f: stored_value(outs, f"{prefix}-light-ringdown-mujoco-{f:.2f}") for f in freqs})
               for label, prefix, change, freqs in VARIANTS]
    lines = [f"light rod, u_amp = {cfg.u_amp * 1e3:g} mm; ringdowns of {cfg.ringdown_seconds:g} s from the reduced orbit "
             "with y_tip + 3 mm; |mu| the fitted modulation modulus per drive period (1 - |mu|: decay per period); "
             "the strobe's spread: max - min of ell once per period over the last quarter of the run", ""]
    for f in FREQS:
        lines += [f"{f:g} Hz", "| numerics | chain | outcome | modulation |mu| | fit rms [mm] | strobe spread, last quarter [mm] |",
                  "|---|---|---|---|---|---|"]
        lines += [row(label, numerics, runs[f]) for label, numerics, runs in chains
                  if f in runs and (runs[f] is not None or label != "default")]
        lines.append("")
    lines += kick_lines(outs) + line_lines(chains, outs) + reduced_lines(cfg, outs)
    for label, _, runs in chains:
        grow = [f"{f:g}" for f, v in runs.items() if v is not None and v["row"]["modulation_modulus"] >= 1.0]
        lines.append(f"the chain ({label}): fitted |mu| >= 1 at "
                     f"{', '.join(grow) + ' Hz' if grow else 'none of its frequencies'} (the fits are poor where "
                     "the strobe keeps spreading: read the spread beside them)")
    return lines + ["", f"(wall {time.perf_counter() - wall:.0f} s)"]


def reduced_lines(cfg: CrosscheckConfig, outs: dict) -> list:
    """The reduced models' modulation |mu| at FREQS and their Neimark-Sacker points: the paper's exit, the flare, and the flare with the orbit fit's drag and the
    chain's remaining dissipation (bench_bending_rate's models, needing its stores)."""
    from bench_bending_rate import FIT_STORE, ORBIT_KEYS, STORE as BR_STORE, SHAKES, edge_zeta_add, orbit_terms, \
        shake_key
    import bench_orbit_dissipation as od
    from reduced.detent import Detent, ExitForceFit
    from reduced.floquet import floquet_scan, neimark_sacker
    from reduced.sweep import frequency_grid

    p = cfg.light_params()
    models = [("paper's sharp exit", None, None, 0.0), ("flare", cfg.flare(), None, 0.0)]
    fit_key = f"light-exit-mujoco-{cfg.exit_fit_freq:.2f}"
    fits = read_store(FIT_STORE, [fit_key])
    odv = {k: o.value for k, o in read_store(od.STORE, list(ORBIT_KEYS)).items() if o.status == "done"}
    shakes = [o.value["theta_rate_damping"] for k, o in read_store(BR_STORE, [shake_key(*x) for x in SHAKES
                                                                            if x[3] == 1]).items() if o.status == "done"]
    if fit_key in fits and fits[fit_key].status == "done" and len(odv) == len(ORBIT_KEYS) and shakes:
        fit = ExitForceFit.from_dict(fits[fit_key].value["fit"])
        C = float(np.median(shakes))
        terms = orbit_terms(odv, fit.detent(scale=0.0), C)
        drag = dict(scale=0.0, drag=max(fit.drag, 0.0), drag_theta2=fit.drag_theta2)
        models += [("flare + orbit fit's drag, bending rate as tip damping", cfg.flare(), Detent(**drag),
                    edge_zeta_add(cfg, terms, "up", 1.0, 0.0)),
                   (f"flare + orbit fit's drag + C = {C:.3g} N m s", cfg.flare(),
                    Detent(**drag, theta_rate_damping=C), edge_zeta_add(cfg, terms, "up", 1.0, C))]
    grid = frequency_grid(2.0, 3.6, 0.05)
    lines = ["the reduced models (zeta + zeta_add of bench_bending_rate's up edge): modulation |mu| per period "
             "(Floquet) and the Neimark-Sacker frequency on a 0.05 Hz grid",
             "| model | zeta_add | " + " | ".join(f"{f:g} Hz" for f in FREQS) + " | Neimark-Sacker [Hz] |",
             "|---|---|" + "---|" * len(FREQS) + "---|"]
    for name, fl, det, z in models:
        scan = floquet_scan(p.replace(zeta=cfg.zeta + z, freq=grid[0]), grid, detent=det, flare=fl)
        by = {round(r.freq, 4): r.modulation()[0] for r in scan}
        ns = neimark_sacker(scan)
        lines.append(f"| {name} | {z:.6f} | " + " | ".join(f"{by[round(f, 4)]:.5f}" if round(f, 4) in by else "-"
                                                           for f in FREQS)
                     + (f" | {ns:.3f} |" if ns is not None else " | none on the grid |"))
    return lines


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_slow_mode_convergence.txt").write_text("\n".join(out) + "\n")
