"""Why the chain loses the light rod below the reduced model going up: the stability of the modulation mode.

Part 1, the reduced model (``reduced.floquet``): the Floquet multipliers of the light rod's orbit along the
frequency (Newton on the period map, continued from 2.0 Hz), the Neimark-Sacker frequency where the
modulation pair leaves the unit circle, and the protocol's upper edge beside it (protocol (ii) from the
2.5 Hz orbit). Also the lower side (2.5 Hz down), where the pair stays inside.

Part 2, both engines: ringdowns (``reduced.floquet.ringdown``) from the reduced orbit with y_tip + 3 mm,
80 s, ell once per period, two damped rotations fitted. The same fit on the reduced engine returns its
Newton multipliers (tests/test_floquet.py), so on the chain it measures the same quantity. Chains: the
5 mm chain of bench_edge_convergence (graded, ds = 5 mm over the rod that passes the exit) at h = 1e-4,
5e-5 and 2.5e-5 s with the contact time constant kept at 2e-4 s, and with a sharp exit (no flare).

Run: ``python benchmarks/bench_slow_mode.py [--jobs 2] [--report-only]``; output
benchmarks/bench_slow_mode.txt (chain runs in a resumable store, benchmarks/results/bench_slow_mode).
"""
import argparse
from pathlib import Path

import numpy as np

from reduced import get_preset
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, run_or_read
from reduced.floquet import floquet_scan, neimark_sacker
from reduced.sweep import frequency_protocol

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002)
HERE = Path(__file__).resolve().parent
DURATION = 80.0

#: (case, freq [Hz], zeta of the run, zeta of the start's orbit or None, rod mass [kg]): the 5 mm chain at
#: h = 1e-4, 5e-5 and 2.5e-5 s (2.25 Hz), at 5e-5 s at 2.5 Hz, and the 5 mm chain with a sharp exit.
CHAIN_RUNS = [
    ("graded2_h2.5e-5", 2.25, 0.005, None, 0.002), ("graded2_h5e-5", 2.25, 0.005, None, 0.002),
    ("graded2", 2.25, 0.005, None, 0.002), ("graded2_h5e-5", 2.5, 0.005, None, 0.002),
    ("graded2_sharp", 2.25, 0.005, None, 0.002),
]


def reduced_lines(scan_out: list) -> list:
    out = ["## Reduced model, light rod, u_amp = 5 mm: Floquet multipliers of the orbit (modulation pair | axial pair)"]
    up = floquet_scan(LIGHT, np.round(np.arange(2.0, 3.41, 0.1), 3))
    scan_out.extend(up)
    for r in up:
        (mm, mr), (am, ar) = r.modulation(), r.axial()
        out.append(f"{r.freq:.2f} Hz  modulation |mu| {mm:.5f} nu {mr:.4f}  |  axial |mu| {am:.5f} nu {ar:.4f}")
    f_ns = neimark_sacker(up)
    edge = frequency_protocol(LIGHT.replace(freq=2.5), 4.5, engine=ReducedEngine(), initial=OrbitStart(),
                              progress=False).critical_value
    out.append(f"Neimark-Sacker (modulation pair leaves the unit circle): {f_ns:.3f} Hz; protocol (ii) upper "
               f"edge from the 2.5 Hz orbit: {edge:.2f} Hz (the torus grows for {edge - f_ns:.2f} Hz before "
               "the rod is injected)")
    for z in (0.0025, 0.01):
        s = floquet_scan(LIGHT.replace(zeta=z), np.round(np.arange(3.0, 3.41, 0.05), 3))
        out.append(f"zeta = {z}: Neimark-Sacker at {neimark_sacker(s):.3f} Hz "
                   f"(modulation |mu| at 3.0 Hz {s[0].modulation()[0]:.5f})")
    fs = list(np.round(np.arange(2.5, 1.31, -0.05), 3)) + list(np.round(np.arange(1.30, 1.049, -0.01), 3))
    down = floquet_scan(LIGHT, fs)
    out.append("going down (0.05 Hz steps, then 0.01 Hz below 1.3 Hz), modulation |mu|: "
               + ", ".join(f"{r.freq:.2f} Hz {r.modulation()[0]:.4f}" for r in down[::5])
               + f"; the orbit exists and is stable down to {down[-1].freq:.2f} Hz (no Neimark-Sacker on this side)")
    out.append("protocol (ii) from the 2.5 Hz orbit against its step [Hz] and step length [s] (the paper's: 0.05, 15):")
    for direction, stop in (("down", 0.8), ("up", 4.5)):
        cells = []
        for step, secs in ((0.05, 15.0), (0.05, 60.0), (0.01, 15.0)):
            r = frequency_protocol(LIGHT.replace(freq=2.5), stop, freq_step=step, step_seconds=secs,
                                   engine=ReducedEngine(), initial=OrbitStart(), progress=False)
            cells.append(f"{step:g} Hz / {secs:g} s: {r.critical_value:.2f}")
        out.append(f"  {direction}: " + "; ".join(cells))
    out.append("  going down the loss depends on the step's size, not its length: a basin limit of an orbit that "
               "is still stable; going up on the time spent past the Neimark-Sacker point (the torus grows)")
    return out


def engine(case: str):
    """bench_edge_convergence's case, or 'graded2_sharp' (the 5 mm chain with a sharp exit: no flare) or
    'graded2_h2.5e-5' (the 5 mm chain at h = 2.5e-5 s, contact time constant kept at 2e-4 s as in
    'graded2_h5e-5')."""
    from mjsim.builder import GuideSettings, ModelSettings
    from mjsim.engine import MujocoEngine
    if case == "graded2_h2.5e-5":
        return MujocoEngine(settings=ModelSettings(n_segments=80, fine_band=(0.32, 0.50), timestep=2.5e-5))
    if case == "graded2_sharp":
        return MujocoEngine(settings=ModelSettings(n_segments=80, fine_band=(0.32, 0.50),
                                                   guide=GuideSettings(flare_radius=0.0)))
    from bench_edge_convergence import engine as case_engine
    return case_engine(case)


def chain_tasks() -> list:
    tasks = []
    for case, f, zeta, z0, rod in CHAIN_RUNS:
        p = LIGHT.replace(freq=f, zeta=zeta, rod_mass=rod)
        tasks.append(Task(f"{case}-f{f:g}-z{zeta:g}-rod{rod * 1e3:g}g", "reduced.tasks:ringdown",
                          dict(engine=engine(case), params=p, duration=DURATION, label=case, start_zeta=z0)))
    return tasks


def _fmt(row: dict) -> str:
    if row.get("outcome") != "sustained":
        return f"{row.get('outcome')} within {row.get('periods')} periods"
    return (f"modulation |mu| {row['modulation_modulus']:.4f} nu {row['modulation_rotation']:.4f} "
            f"(reduced {row['reduced_modulation_modulus']:.4f} / {row['reduced_modulation_rotation']:.4f}); "
            f"axial |mu| {row['axial_modulus']:.4f}, amplitude {row['axial_amplitude'] * 1e3:.2f} mm "
            f"(reduced {row['reduced_axial_modulus']:.4f}); "
            f"fit rms {row['fit_rms'] * 1e3:.2f} mm")


LABELS = {"graded2": "chain 5 mm, h 1e-4 s", "graded2_h5e-5": "chain 5 mm, h 5e-5 s",
          "graded2_h2.5e-5": "chain 5 mm, h 2.5e-5 s", "graded2_sharp": "chain 5 mm, sharp exit"}


def figure(scan, tasks, outcomes, path) -> None:
    """Left: the reduced model's modulation modulus against f with the chains' ringdown moduli; right: the
    stroboscopic ell of the 2.25 Hz ringdowns."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2))
    a.plot([r.freq for r in scan], [r.modulation()[0] for r in scan], "k-", label="reduced model (Newton)")
    a.axhline(1.0, color="0.6", lw=0.8)
    markers = {}
    for t, (case, f, zeta, z0, rod) in zip(tasks, CHAIN_RUNS):
        o = outcomes.get(t.key)
        if o is None or o.status != "done" or "modulation_modulus" not in o.value["row"]:
            continue
        row = o.value["row"]
        lab = LABELS.get(case, f"chain {case}") + (f", rod {rod * 1e3:g} g" if rod != LIGHT.rod_mass else "")
        n = len(markers)
        m, c = markers.setdefault(lab, ("osd^v<>p*h"[n % 10], f"C{n % 10}"))
        a.plot(f, row["modulation_modulus"], m, color=c, label=lab if lab not in a.get_legend_handles_labels()[1] else None)
        if f == 2.25 and row["outcome"] == "sustained":
            b.plot((np.asarray(o.value["strobe"]) - row["ell_center"]) * 1e3, ".-", ms=2, lw=0.5, color=c, label=lab)
    a.set_xlabel("drive frequency f [Hz]"); a.set_ylabel("modulation pair |mu| per period [-]")
    a.set_title("stability of the light rod's orbit (above 1: unstable)", fontsize=10)
    a.legend(fontsize=7)
    b.set_xlabel("drive period k"); b.set_ylabel("ell at the start's drive phase - fitted centre [mm]")
    b.set_title("ringdowns at 2.25 Hz from the reduced orbit + 3 mm", fontsize=10)
    b.legend(fontsize=7)
    fig.tight_layout(); fig.savefig(path, dpi=110); plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="run no chain: tabulate what the store holds")
    a = ap.parse_args(argv)
    scan: list = []
    lines = reduced_lines(scan)
    print("\n".join(lines), flush=True)
    lines += ["", f"## Ringdowns, {DURATION:g} s from the reduced orbit with y_tip + 3 mm (modulus per drive period)"]
    from reduced.tasks import ringdown
    done = set()
    for case, f, zeta, z0, rod in CHAIN_RUNS:
        if z0 is not None or (f, zeta, rod) in done:
            continue
        done.add((f, zeta, rod))
        row = ringdown(ReducedEngine(), LIGHT.replace(freq=f, zeta=zeta, rod_mass=rod), DURATION)["row"]
        lines.append(f"reduced {f:.2f} Hz zeta {zeta:g} rod {rod * 1e3:g} g: {_fmt(row)}")
    tasks = chain_tasks()
    res = run_or_read(tasks, HERE / "results" / "bench_slow_mode", report_only=a.report_only, jobs=a.jobs,
                      desc="ringdowns")
    for t, (case, f, zeta, z0, rod) in zip(tasks, CHAIN_RUNS):
        o = res.outcomes.get(t.key)
        start = (f" rod {rod * 1e3:g} g" if rod != LIGHT.rod_mass else "") + ("" if z0 is None else f", from the zeta {z0:g} orbit")
        body = _fmt(o.value["row"]) if o is not None and o.status == "done" else "not run"
        lines.append(f"chain {case} {f:.2f} Hz zeta {zeta:g}{start}: {body}")
    figure(scan, tasks, res.outcomes, HERE / "bench_slow_mode.png")
    lines.append("figure: benchmarks/bench_slow_mode.png")
    Path(HERE / "bench_slow_mode.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
