"""Does the mesh exit's chain lose its slow mode's stability where the drag model does?

With the one-mesh exit the chain loses the light rod going up at 3.20-3.30 Hz (median 3.25,
``bench_edge_convergence`` case graded2_h5e-5_meshexit) where the reduced model with the flare and the mesh's
pulled drag, written down first, loses it at 3.40 Hz (``bench_contact_drag``, sections 4 and 7). Going up the
rod is lost on the torus that grows past the orbit's Neimark-Sacker point, where the modulation pair of
Floquet multipliers (the slow beat of the lateral oscillation against the drive) leaves the unit circle. So
the first question about the remaining 0.15 Hz is whether the chain's orbit loses its stability earlier than
the model's, or at the same point with a torus that grows faster.

Here, at the cross-check's numerics with ``exit_shape = 'mesh'``:

- the chain's ringdowns (:func:`reduced.tasks.ringdown` through the cross-check's own task: 80 s from the
  reduced orbit with y_tip + 3 mm, the modulation pair fitted to ell once per period) at FREQS;
- the drag model's ringdowns through the same fit (its fitted modulus against its own Newton multipliers
  is the fit's error on a trajectory of the same kind);
- the drag model's Floquet moduli (Newton on the period map) on a 0.05 Hz grid and its Neimark-Sacker point;
- section 2: the mesh chain's own exit fit (the cross-check's task: drag, cell ripple) and the Floquet moduli
  of the flare + that fitted exit at 8 lattice phases: with the ripple the orbit's stability depends on
  where it sits in the exit's cell lattice (``bench_ripple_slow_mode`` for the default exit).

The drag model is section 4's mesh row: the 5 mm chain's orbit-fitted drag (``bench_ripple_slow_mode``'s
fit) scaled by the mesh exit's pulled drag over the default exit's (``bench_contact_drag``'s store).

Run: ``python benchmarks/bench_mesh_slow_mode.py [--jobs 2] [--report-only]`` (5 chain ringdowns, about
5 minutes each on one core, and the 30 s exit fit, then the reduced model's, about 5 minutes); needs ``bench_contact_drag``'s and
``bench_ripple_slow_mode``'s stores; output ``benchmarks/bench_mesh_slow_mode.txt``, store
``benchmarks/results/bench_mesh_slow_mode``.
"""
import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

import bench_args
from bench_contact_drag import STORE as DRAG_STORE
from bench_ripple_slow_mode import chain_fits
from bench_slow_mode_convergence import stored_value as value
from mjsim.crosscheck import CrosscheckConfig, light_tasks
from reduced.engine import ReducedEngine
from reduced.execution import Task, read_store
from reduced.floquet import floquet_scan, neimark_sacker, strobe_line
from reduced.sweep import frequency_grid

HERE = Path(__file__).resolve().parent
STORE = HERE / "results" / "bench_mesh_slow_mode"
#: [Hz]: from the cross-check's protocol start to just below the chain's upper edge
FREQS = (2.5, 2.75, 2.9, 3.0, 3.1)
#: [Hz]: the Floquet scan's grid (start, stop, step)
GRID = (2.0, 3.6, 0.05)
#: lattice phases of section 2 (the fitted ripple's psi moved by 2 pi k / PHASES) and the reduced engine's
#: RK4 steps per period with a 5 mm ripple (a cell in >= 3 steps at the orbit's fastest sliding)
PHASES, RIPPLE_STEPS = 8, 400


def mesh_config() -> CrosscheckConfig:
    """The cross-check's defaults with the mesh exit and ringdowns at FREQS."""
    return dataclasses.replace(CrosscheckConfig(), exit_shape="mesh", ringdown_freqs=FREQS)


def chain_tasks(cfg: CrosscheckConfig) -> list:
    """The cross-check's MuJoCo ringdown tasks of ``cfg`` and its exit-force fit on the chain (2.25 Hz, 30 s
    from the ringdown's start)."""
    return [t for t in light_tasks(cfg)[0] if t.key.startswith("light-ringdown-mujoco-")
            or t.key == f"light-exit-mujoco-{cfg.exit_fit_freq:.2f}"]


def drag_model(cfg: CrosscheckConfig):
    """(Detent, scale) of the mesh exit's drag model, or None when a store
    it needs is missing: the 5 mm chain's orbit fit with its drag scaled by the mesh's pulled drag over the
    default exit's (both pulled at tc = 2e-4 s)."""
    # the fits are the default exit's chains' (the 5 mm one read back from its store, never rerun here)
    fit = chain_fits(CrosscheckConfig(), argparse.Namespace(jobs=1, report_only=True)).get("5 mm")
    pulls = {k: o.value for k, o in read_store(DRAG_STORE, ["pull-mesh-5mm", "pull-tc2e-4-5mm"]).items()
             if o.status == "done"}
    if fit is None or len(pulls) < 2:
        return None
    scale = pulls["pull-mesh-5mm"]["drag"] / pulls["pull-tc2e-4-5mm"]["drag"]
    return dataclasses.replace(fit.detent(scale=0.0), drag=scale * fit.drag, drag_theta2=scale * fit.drag_theta2), scale


def model_tasks(cfg: CrosscheckConfig, detent) -> list:
    """The drag model's ringdowns at FREQS, as the chain's (same start, kick, length and fit)."""
    p = cfg.light_params()
    eng = ReducedEngine(flare=cfg.flare(), detent=detent)
    return [Task(f"model-ringdown-{f:.2f}", "reduced.tasks:ringdown",
                 dict(engine=eng, params=p.replace(freq=f), duration=cfg.ringdown_seconds, label="drag model"))
            for f in FREQS]


def ringdown_cells(v) -> str:
    """Outcome, fitted |mu|, fit rms [mm] and the strobe's envelope growth (last window over first)."""
    if v is None:
        return "not run | | | "
    r = v["row"]
    if r["outcome"] != "sustained" or r.get("modulation_modulus") is None:
        return f"{r['outcome']} | - | - | -"
    ln = strobe_line(v["strobe"])
    return f"{r['outcome']} | {r['modulation_modulus']:.5f} | {r['fit_rms'] * 1e3:.2f} | {ln.growth:.2f}"


def main(argv=None) -> list:
    a = bench_args.parse(argv, __doc__)
    cfg = mesh_config()
    wall = time.perf_counter()
    chain = bench_args.outcomes(chain_tasks(cfg), STORE, a, "mesh chain ringdowns")
    lines = [f"light rod, u_amp = {cfg.u_amp * 1e3:g} mm, mesh exit, {cfg.numerics()}; ringdowns of "
             f"{cfg.ringdown_seconds:g} s from the reduced orbit with y_tip + 3 mm; |mu|: the fitted modulation "
             "modulus per drive period; growth: the strobe's max - min in its last 14-period window over its first", ""]
    model = drag_model(cfg)
    if model is None:
        return lines + ["the drag model needs bench_contact_drag's and bench_ripple_slow_mode's stores"]
    drag, scale = model
    lines.append(f"drag model: the flare (R {cfg.flare().radius:g} m, c {cfg.flare().height:g} m) and the 5 mm chain's "
                 f"orbit fit's drag x {scale:.3f}: {drag.drag:.4f} {drag.drag_theta2:+.3f} theta_L^2 N s/m")
    red = bench_args.outcomes(model_tasks(cfg, drag), STORE, a, "drag model ringdowns")
    p = cfg.light_params()
    grid = frequency_grid(*GRID)
    scan = floquet_scan(p.replace(freq=grid[0]), grid, detent=drag, flare=cfg.flare())
    newton = {round(r.freq, 4): r.modulation()[0] for r in scan}
    lines += ["", "| f [Hz] | chain outcome | chain |mu| | chain fit rms [mm] | chain growth | model outcome | model |mu| "
              "(fitted) | model fit rms [mm] | model growth | model |mu| (Newton) |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for f in FREQS:
        nd = newton.get(round(f, 4))
        lines.append(f"| {f:g} | {ringdown_cells(value(chain, f'light-ringdown-mujoco-{f:.2f}'))} | "
                     f"{ringdown_cells(value(red, f'model-ringdown-{f:.2f}'))} | "
                     f"{'-' if nd is None else f'{nd:.5f}'} |")
    ns = neimark_sacker(scan)
    lines += ["", "the drag model: Neimark-Sacker at " + (f"{ns:.3f} Hz" if ns is not None else "no frequency of the grid")
              + f" (Floquet grid {GRID[0]:g}-{GRID[1]:g} Hz, step {GRID[2]:g})"]
    mus = [(f, value(chain, f"light-ringdown-mujoco-{f:.2f}")) for f in FREQS]
    mus = [(f, v["row"]["modulation_modulus"]) for f, v in mus
           if v is not None and v["row"].get("modulation_modulus") is not None]
    cross = [(f0, m0, f1, m1) for (f0, m0), (f1, m1) in zip(mus, mus[1:]) if m0 < 1.0 <= m1]
    if cross:
        f0, m0, f1, m1 = cross[0]
        lines.append(f"the chain's fitted |mu| crosses 1 between {f0:g} and {f1:g} Hz (linear: "
                     f"{f0 + (1.0 - m0) * (f1 - f0) / (m1 - m0):.3f} Hz)")
    else:
        lines.append("the chain's fitted |mu| " + ("stays below 1 at every frequency run" if mus and
                                                   max(m for _, m in mus) < 1.0 else "does not cross 1 between two runs"))
    return lines + [""] + own_fit_lines(cfg, chain) + ["", f"(wall {time.perf_counter() - wall:.0f} s)"]


def own_fit_lines(cfg: CrosscheckConfig, chain: dict) -> list:
    """Section 2: the mesh chain's own exit fit, and the Floquet modulation moduli of the flare + that fitted
    exit (drag and cell ripple) at FREQS for PHASES lattice phases, beside the chain's ringdowns."""
    from reduced.detent import ExitForceFit

    out = ["2. the mesh chain's own exit fit (the cross-check's, 2.25 Hz) and the flare + that fitted exit: "
           f"Floquet modulation |mu| at {PHASES} lattice phases (the fitted ripple's psi + 2 pi k / {PHASES}; "
           f"{RIPPLE_STEPS} RK4 steps per period; '-': the scan lost the orbit), beside the chain's fitted |mu|"]
    v = value(chain, f"light-exit-mujoco-{cfg.exit_fit_freq:.2f}")
    if v is None or v.get("fit") is None:
        return out + ["not run"]
    fit = ExitForceFit.from_dict(v["fit"])
    out += [f"fit: drag {fit.drag:.4f} ± {fit.drag_error:.4f} {fit.drag_theta2:+.3f} ± {fit.drag_theta2_error:.3f} "
            "theta_L^2 N s/m (the model clamps the theta_L = 0 value at 0); ripple / M^2/(2B) by quartile of |theta_L| "
            + ", ".join(f"{a:.4f}" for a in fit.amplitude) + f"; psi {fit.psi:.3f} rad; residual rms "
            f"{fit.residual_rms:.4f} N", ""]
    p = cfg.light_params()
    rows = {}
    for k in range(PHASES):
        det = fit.detent(psi=fit.psi + 2.0 * np.pi * k / PHASES)
        scan = floquet_scan(p.replace(freq=FREQS[0]), FREQS, detent=det, flare=cfg.flare(),
                            steps_per_period=RIPPLE_STEPS)
        rows[k] = {round(r.freq, 4): r.modulation()[0] for r in scan}
    drag_only = floquet_scan(p.replace(freq=FREQS[0]), FREQS, detent=fit.detent(scale=0.0), flare=cfg.flare())
    no_ripple = {round(r.freq, 4): r.modulation()[0] for r in drag_only}
    out += ["| f [Hz] | chain |mu| | fitted drag, no ripple | " + " | ".join(f"k = {k}" for k in range(PHASES))
            + " | phases with |mu| >= 1 |", "|---|---|---|" + "---|" * PHASES + "---|"]
    for f in FREQS:
        c = value(chain, f"light-ringdown-mujoco-{f:.2f}")
        mu = c["row"].get("modulation_modulus") if c is not None else None
        cells = [rows[k].get(round(f, 4)) for k in range(PHASES)]
        nr = no_ripple.get(round(f, 4))
        out.append(f"| {f:g} | {'-' if mu is None else f'{mu:.5f}'} | {'-' if nr is None else f'{nr:.5f}'} | "
                   + " | ".join("-" if x is None else f"{x:.4f}" for x in cells)
                   + f" | {sum(x is not None and x >= 1.0 for x in cells)}/{sum(x is not None for x in cells)} |")
    return out


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_mesh_slow_mode.txt").write_text("\n".join(out) + "\n")
