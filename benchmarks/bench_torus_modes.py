"""Which mode carries the chain's torus: the spectrum of ell once per period, chain against reduced model.

Light rod, u_amp = 5 mm, each engine run 60 s from the reduced model's settled orbit (the start of the
protocol's hold), ell strobed once per drive period at the start's phase. The strobe's periodogram
(mean removed, Hann window) is split into the reduced model's two Floquet rotations: the modulation pair
(nu 0.08-0.30 per period, the slow beat of the lateral oscillation against the drive) and the axial pair
(nu 0.30-0.50, the tip bouncing in the configurational force's well; nu = 0.5 is a period-to-period
alternation). Reported: the rms of each band [mm], the peak's rotation, and the strobe's total rms.

Runs: the chain at the cross-check's numerics (5 mm at the exit, h = 5e-5 s, contact time constant
2e-4 s) and at the stiffest contact h = 2.5e-5 s allows (5e-5 s), where the pulled sliding drag is 0.37 of
the default's; the reduced model plain, with the flare, and with the flare and each contact's pulled drag law
(``bench_pull_through_contacts.txt``).

Run: ``python benchmarks/bench_torus_modes.py [--freqs 2.5,2.75]``; output benchmarks/bench_torus_modes.txt.
"""
import argparse
import math
import time
from pathlib import Path

import numpy as np

from mjsim.builder import GuideSettings, ModelSettings
from mjsim.engine import MujocoEngine
from reduced.analysis import poincare
from reduced.engine import OrbitStart, ReducedEngine
from reduced.flare import Flare

from bench_edge_convergence import BAND, LIGHT
from bench_pull_through import pulled_laws

HERE = Path(__file__).resolve().parent
SECONDS = 60.0
SKIP = 10            # strobe samples left out at the start (the start's own transient)
BANDS = {"modulation": (0.08, 0.30), "axial": (0.30, 0.5001)}


def engines() -> dict:
    laws = pulled_laws()
    return {
        "chain, tc 2e-4 s, h 5e-5 s": MujocoEngine(settings=ModelSettings(n_segments=80, fine_band=BAND, timestep=5e-5)),
        "chain, tc 5e-5 s, h 2.5e-5 s": MujocoEngine(settings=ModelSettings(
            n_segments=80, fine_band=BAND, timestep=2.5e-5, guide=GuideSettings(solref=(5e-5, 1.0)))),
        "reduced (paper's model)": ReducedEngine(),
        "reduced + flare": ReducedEngine(flare=Flare()),
        "reduced + flare + pulled drag (tc 2e-4 s)": ReducedEngine(flare=Flare(), detent=laws["tc2e-4"].detent()),
        "reduced + flare + pulled drag (tc 5e-5 s)": ReducedEngine(flare=Flare(), detent=laws["tc5e-5 h2.5e-5"].detent()),
    }


def bands(strobe: np.ndarray) -> dict:
    """rms [m] and peak rotation of each band of the strobe's periodogram, and the total rms."""
    s = np.asarray(strobe, float)[SKIP:]
    s = s - s.mean()
    w = np.hanning(len(s))
    spec = np.abs(np.fft.rfft(s * w)) ** 2
    nu = np.fft.rfftfreq(len(s))
    spec[0] = 0.0
    total = float(s.std())
    out = {"total": total}
    for name, (lo, hi) in BANDS.items():
        sel = (nu >= lo) & (nu < hi)
        frac = float(spec[sel].sum() / spec.sum()) if spec.sum() > 0 else 0.0
        out[name] = (total * math.sqrt(frac), float(nu[sel][np.argmax(spec[sel])]) if sel.any() else float("nan"))
    return out


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--freqs", default="2.5,2.75")
    a = ap.parse_args(argv)
    lines = [f"light rod, u_amp = 5 mm, {SECONDS:g} s from the reduced orbit; ell once per period (first {SKIP} left "
             "out), periodogram split at nu = 0.30 per period",
             "| f [Hz] | engine | outcome | strobe rms [mm] | modulation band rms [mm] (peak nu) | "
             "axial band rms [mm] (peak nu) | wall [s] |", "|---|---|---|---|---|---|---|"]
    for f in (float(x) for x in a.freqs.split(",")):
        p = LIGHT.replace(freq=f)
        for name, eng in engines().items():
            t0 = time.perf_counter()
            res = eng.run(p, SECONDS, OrbitStart())
            wall = time.perf_counter() - t0
            if res.outcome != "sustained":
                lines.append(f"| {f:g} | {name} | {res.outcome} at {res.t_event:.1f} s | | | | {wall:.0f} |")
            else:
                _, strobe = poincare(res.t, res.ell, f, math.fmod(res.t[0] * f, 1.0))
                b = bands(strobe)
                lines.append(f"| {f:g} | {name} | sustained | {b['total'] * 1e3:.2f} | {b['modulation'][0] * 1e3:.2f} "
                             f"({b['modulation'][1]:.3f}) | {b['axial'][0] * 1e3:.2f} ({b['axial'][1]:.3f}) | {wall:.0f} |")
            print(lines[-1], flush=True)
    return lines


if __name__ == "__main__":
    out = main()
    (HERE / "bench_torus_modes.txt").write_text("\n".join(out) + "\n")
