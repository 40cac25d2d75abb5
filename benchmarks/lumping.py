"""Validation of the paper's lumping m = m_L + gamma L against the distributed-mass MuJoCo chain.

The MuJoCo side is read from bench_real_rod_long.txt (exp130, N = 80, reached by continuation in rod
mass 2 -> 67 g and then in frequency; 30-60 s runs, mean external length while sustained). The reduced
side is recomputed here for the lumping rules: 'paper' (Delta m = gamma L), 'rayleigh' (weight and
axial inertia m_L + gamma L, lateral inertia m_L + 33/140 gamma ell), 'none' (Delta m = 0), and the
uniform Delta m that would reproduce the chain's ell_mean (a fit, for scale only: a uniform Delta m also
changes the weight, which the chain carries in full: mean axial contact force 1.93 N = (m_L + gamma L) g).

Run:  python benchmarks/lumping.py   (about 20 s; output in lumping.txt)
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from scipy.optimize import brentq  # noqa: E402

from reduced import get_preset  # noqa: E402
from reduced.analysis import window_stats  # noqa: E402
from reduced.dynamics import simulate  # noqa: E402

HERE = Path(__file__).resolve().parent


def mujoco_rows():
    """{freq: ell_mean} of the sustained exp130 runs in bench_real_rod_long.txt (first table only)."""
    text = (HERE / "bench_real_rod_long.txt").read_text().split("Same protocol")[0]
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 5 or cells[1] != "sustained":
            continue
        if cells[0].startswith("exp130 baseline"):
            rows[2.5] = float(cells[3])
        m = re.match(r"freq = ([\d.]+) Hz", cells[0])
        if m:
            rows[float(m.group(1))] = float(cells[3])
    return rows


def reduced_ell(freq, lumping):
    p = get_preset("exp130").replace(freq=freq, lumping=lumping)
    r = simulate(p, 800 / freq)
    assert r.outcome == "sustained", (freq, lumping, r.outcome)
    return window_stats(r.t, r.ell, freq, 60)["ell_mean"]


def main():
    rows = mujoco_rows()
    print("exp130 (m_L = 130 g, gamma L = 67 g), u_amp = 5 mm, zeta = 0.005: mean external length [m]")
    print(f"{'f [Hz]':>7} {'MuJoCo':>8} | {'paper':>16} | {'rayleigh':>16} | {'none':>16} | fitted uniform Delta m")
    for f in sorted(rows):
        mj = rows[f]
        cells = []
        for lump in ("paper", "rayleigh", "none"):
            e = reduced_ell(f, lump)
            cells.append(f"{e:.4f} ({100 * (e - mj) / mj:+5.1f} %)")
        dm = brentq(lambda d: reduced_ell(f, float(d)) - mj, 0.0, 0.067, xtol=1e-5)
        print(f"{f:7.2f} {mj:8.4f} | " + " | ".join(cells) + f" | {1e3 * dm:.1f} g "
              f"(33/140 gamma ell = {1e3 * 33 / 140 * 0.067 / 0.8 * mj:.1f} g)")


if __name__ == "__main__":
    main()
