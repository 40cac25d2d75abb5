"""The rod's inertia derived from the reduced model's own kinematics (lumping='elastica') against the chain.

For exp130 (m_L = 130 g, gamma L = 67 g, u_amp = 5 mm) at 2.3 and 2.5 Hz: ell_mean of the reduced model
under every lumping rule (OrbitStart, 40 s, last 60 periods: the cross-check's ``reduced.tasks.height``)
against the chain's sustained means (given: MuJoCo N = 80 from mass continuation, benchmarks/lumping.txt);
the effective lateral Delta m the elastica kinematics gives along the sustained orbits (kinetic-energy
weighted, ``reduced.lumping.orbit_mass``) against 33/140 gamma ell and the fitted uniform Delta m; the
uniform Delta m that reproduces each rule; a decomposition of 'rayleigh' -> 'elastica' by switching on one
term at a time (ablation tables, this script only); and the light rod (m_L = 195 g, gamma L = 2 g), whose
chain residual under each rule is the chain's exit bias without a heavy rod.

Nothing is fitted to the chain except the column 'fitted uniform Delta m' (for scale, as in lumping.txt).

Run:  .venv/bin/python benchmarks/bench_lumping_elastica.py   (about 2 minutes; output bench_lumping_elastica.txt)
"""
from __future__ import annotations

import contextlib
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from scipy.optimize import brentq  # noqa: E402

from reduced import get_preset, lumping  # noqa: E402
from reduced.engine import OrbitStart, ReducedEngine  # noqa: E402
from reduced.parameters import RAYLEIGH_FACTOR, SystemParameters  # noqa: E402
from reduced.tasks import height  # noqa: E402

HERE = Path(__file__).resolve().parent
#: The cross-check's height run: 40 s from the reduced orbit, statistics over the last 60 periods.
HEIGHT_SECONDS, AVERAGE_PERIODS = 40.0, 60
#: Chain ell_mean [m], exp130, N = 80 (benchmarks/lumping.txt; 2.5 Hz: 0.4936, the cross-check's 0.4938).
CHAIN_EXP130 = {2.3: 0.5203, 2.5: 0.4936}
#: Fitted uniform Delta m [kg] of benchmarks/lumping.txt (counter-phase start, 800 periods).
FITTED_LUMPING_TXT = {2.3: 0.0076, 2.5: 0.0081}
#: Light rod (m_L = 195 g, gamma L = 2 g): chain ell_mean [m] of docs/crosscheck/report.md (quick run,
#: 8 s, last 16 periods; the 40 s default runs in NOTES agree to 0.1 %: +0.71 % / +0.65 % over paper).
CHAIN_LIGHT = {2.0: 0.5041, 2.5: 0.4401}
RULES = ("paper", "rayleigh", "none", "elastica")


def exp130(freq, lumping_rule):
    return get_preset("exp130").replace(freq=freq, lumping=lumping_rule)


def light(freq, lumping_rule):
    return get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=freq, lumping=lumping_rule)


def height_row(params) -> dict:
    return height(ReducedEngine(), params, OrbitStart(), HEIGHT_SECONDS, AVERAGE_PERIODS)["row"]


def ell_mean(params) -> float:
    r = height_row(params)
    return r["ell_mean"] if r["outcome"] == "sustained" else float("nan")


def orbit(params):
    """The settled orbit's last AVERAGE_PERIODS periods: (t, x, y, vx, vy, phase at t = 0)."""
    res = ReducedEngine().run(params, HEIGHT_SECONDS, OrbitStart(), whole_periods=True)
    sel = res.t >= res.t[-1] - AVERAGE_PERIODS / params.freq - 1e-12
    sel[np.argmax(sel)] = False          # whole periods: drop the window's first sample (= its last)
    return (res.t[sel], res.x_tip[sel], res.y_tip[sel], res.extra["vx_tip"][sel], res.extra["vy_tip"][sel],
            res.metadata["initial"]["phase"])


def uniform_delta_mass(freq, target, make=exp130) -> float:
    """Uniform Delta m [kg] (weight and both inertias m_L + Delta m) with ell_mean = target [m]."""
    return brentq(lambda d: ell_mean(make(freq, float(d))) - target, 0.0, 0.067, xtol=1e-5)


# ---- ablation: the elastica kernel with some columns held at their small-deflection limits ----------

def _table_variant(keep: tuple, drive_x: Optional[float] = None):
    """The inertia table with every column not in ``keep`` constant at its small-deflection value;
    ``drive_x`` replaces h_x by a constant (e.g. 33/140 as the 'rayleigh' rule assumes)."""
    full = lumping.inertia_table()
    values, slopes = full.values.copy(), full.slopes.copy()
    for j, name in enumerate(lumping.InertiaTable.COLUMNS):
        if name not in keep:
            values[:, j] = lumping.SMALL_DEFLECTION[name]
            slopes[:, j] = 0.0
    if drive_x is not None:
        j = lumping.InertiaTable.COLUMNS.index("h_x")
        values[:, j], slopes[:, j] = drive_x, 0.0
    return replace(full, values=values, slopes=slopes)


@contextlib.contextmanager
def patched_table(table):
    """Run 'elastica' on ``table`` (benchmark-only ablation; restores the real table on exit)."""
    original = lumping.inertia_table
    lumping.inertia_table = lambda n=None: table
    try:
        yield
    finally:
        lumping.inertia_table = original


ALL = lumping.InertiaTable.COLUMNS
MASS = ("G_xx", "G_xy", "G_yy", "g_x", "g_y")
#: cumulative: each line switches on one more part of the derived Lagrangian
ABLATIONS = (
    ("small deflection, drive 33/140 gamma ell (= rayleigh without its u_g'^2 force; grad ell = e_y)", (),
     RAYLEIGH_FACTOR),
    ("+ drive 3/8 gamma ell (the cubic shape's own sleeve coupling)", (), None),
    ("+ G_xx(alpha): a scalar lateral mass along the family", ("G_xx",), None),
    ("+ G_xy, G_yy, grad ell(alpha): cross and axial terms of M(q)", MASS, None),
    ("+ drive p(q) at large deflection", MASS + ("h_x", "h_y"), None),
    ("+ rod weight of the bent shape Y(alpha) (= elastica)", ALL, None),
)


@dataclass(frozen=True)
class SplitParameters(SystemParameters):
    """Benchmark-only: the 'rayleigh' split (weight and axial m_L + gamma L) with a lateral factor other
    than 33/140, m_lat = m_L + lateral_factor gamma ell."""

    lateral_factor: float = RAYLEIGH_FACTOR

    @property
    def lateral_mass_coefficients(self) -> tuple:
        return self.tip_mass, self.lateral_factor * self.rod_density


@dataclass(frozen=True)
class RuleRow:
    freq: float       # [Hz]
    chain: float      # chain ell_mean [m]
    ells: dict        # rule -> reduced ell_mean [m]


def main(out=HERE / "bench_lumping_elastica.txt"):
    wall = time.perf_counter()
    lines = []

    def say(s=""):
        print(s)
        lines.append(s)

    say("lumping='elastica': the rod's inertia under the reduced model's own kinematics (reduced/lumping.py)")
    say(f"exp130 (m_L = 130 g, gamma L = 67 g, L = 0.8 m, B = 1.4363 N m^2), u_amp = 5 mm, zeta = 0.005; reduced: "
        f"OrbitStart, {HEIGHT_SECONDS:.0f} s, last {AVERAGE_PERIODS} periods (reduced.tasks.height)")
    say("chain: MuJoCo N = 80, mass continuation (benchmarks/lumping.txt)")
    say()
    say("1. ell_mean [m] per rule and error against the chain")
    say(f"{'f [Hz]':>7} {'chain':>7} | " + " | ".join(f"{r:>16}" for r in RULES))
    rows = []
    for f in sorted(CHAIN_EXP130):
        mj = CHAIN_EXP130[f]
        ells = {r: ell_mean(exp130(f, r)) for r in RULES}
        rows.append(RuleRow(f, mj, ells))
        say(f"{f:7.2f} {mj:7.4f} | " + " | ".join(f"{e:.4f} ({100 * (e - mj) / mj:+5.2f} %)" for e in ells.values()))
    say("   elastica ell_mean to the micrometre (tests/test_lumping_elastica.py): "
        + ", ".join(f"{row.freq:.1f} Hz {row.ells['elastica']:.6f} m" for row in rows))
    say()
    say("2. effective rod masses along the sustained orbits [g] (reduced.lumping.orbit_mass, last 60 periods,")
    say("   kinetic-energy weighted: Rayleigh's quotient). The tip's velocity splits into sliding (ell') and")
    say("   the swing along its fixed-ell arc (share: the swing's part of the tip's kinetic energy).")
    say("   swing: <s^T M_rod s c^2>/<c^2> for elastica, for the rayleigh split diag(33/140 gamma ell, gamma L),")
    say("   and 33/140 gamma ell; fitted: the uniform Delta m matching the chain (OrbitStart height / lumping.txt)")
    say(f"{'f [Hz]':>7} {'orbit of':>9} {'theta_max':>9} {'ell_mean':>8} {'share':>6} {'ell_dot':>7} | {'elastica':>8} "
        f"{'split':>6} {'33/140':>6} | {'fitted':>6} {'(txt)':>5}")
    fitted, effective = {}, {}
    for row in rows:
        f = row.freq
        fitted[f] = uniform_delta_mass(f, row.chain)
        for rule in ("rayleigh", "elastica"):
            p = exp130(f, rule)
            t, x, y, vx, vy, ph = orbit(p)
            o = lumping.orbit_mass(p, t, x, y, vx, vy, ph)
            effective[f, rule] = o
            say(f"{f:7.2f} {rule:>9} {o.theta_tip_max:9.3f} {o.ell_mean:8.4f} {o.swing_energy_share:6.3f} "
                f"{o.sliding_speed_rms:7.3f} | {1e3 * o.swing_delta_mass:8.2f} {1e3 * o.swing_delta_mass_split:6.2f} "
                f"{1e3 * o.swing_rayleigh:6.2f} | {1e3 * fitted[f]:6.2f} {1e3 * FITTED_LUMPING_TXT[f]:5.1f}")
    say("   (ell_dot: rms sliding speed [m/s]). In tip coordinates, weighted by x'^2 [g]: lateral = diag + cross +")
    say("   axial, <q'^T M_rod q' - gamma L y'^2>/<x'^2> = <M_xx x'^2> + <2 M_xy x'y'> + <(M_yy - gamma L) y'^2>;")
    say("   drive: <p_rod,x u_g'' x'>/<u_g'' x'> (power-weighted sleeve coupling); 33/140 weighted by x'^2")
    say(f"{'f [Hz]':>7} {'orbit of':>9} | {'lateral':>7} = {'diag':>6} {'cross':>6} {'axial':>6} | {'drive':>6} {'33/140':>6}")
    for row in rows:
        for rule in ("rayleigh", "elastica"):
            o = effective[row.freq, rule]
            say(f"{row.freq:7.2f} {rule:>9} | {1e3 * o.lateral_delta_mass:7.2f} = {1e3 * o.lateral_diagonal_mass:6.2f} "
                f"{1e3 * o.cross_term:6.2f} {1e3 * o.axial_term:6.2f} | {1e3 * o.drive_delta_mass:6.2f} "
                f"{1e3 * o.rayleigh_delta_mass:6.2f}")
    say()
    say("3. the uniform Delta m [g] that reproduces each rule's ell_mean (weight and both inertias m_L + Delta m)")
    say(f"{'f [Hz]':>7} | {'rayleigh':>8} {'elastica':>8} | {'chain (fitted)':>14}")
    for row in rows:
        f = row.freq
        dr = uniform_delta_mass(f, row.ells["rayleigh"])
        de = uniform_delta_mass(f, row.ells["elastica"])
        say(f"{f:7.2f} | {1e3 * dr:8.2f} {1e3 * de:8.2f} | {1e3 * fitted[f]:14.2f}")
    say()
    say("4. from 'rayleigh' to 'elastica' one term at a time (the elastica kernel with columns held at their")
    say("   small-deflection limits; ell_mean [m], step from the previous line [%])")
    for row in rows:
        f = row.freq
        prev = row.ells["rayleigh"]
        say(f"{f:.2f} Hz: rayleigh {prev:.4f}")
        for label, keep, drive_x in ABLATIONS:
            with patched_table(_table_variant(keep, drive_x)):
                e = ell_mean(exp130(f, "elastica"))
            say(f"   {e:.4f} ({100 * (e - prev) / prev:+6.2f} %)  {label}")
            prev = e
        say(f"   chain {row.chain:.4f}: elastica {100 * (row.ells['elastica'] - row.chain) / row.chain:+.2f} %")
    say()
    say("5. scalar summaries of elastica on its own orbit (2.), run as rules: (a) the 'rayleigh' split (weight and")
    say("   axial m_L + gamma L) with 33/140 replaced by kappa = x'^2-weighted lateral Delta m / (gamma ell_mean);")
    say("   (b) a uniform Delta m equal to the swing mass (which also lowers the weight to m_L + Delta m)")
    for row in rows:
        f = row.freq
        o = effective[f, "elastica"]
        kappa = o.lateral_delta_mass / (get_preset("exp130").rod_density * o.ell_mean)
        base = exp130(f, "rayleigh")
        split = SplitParameters(**{k: getattr(base, k) for k in base.__dataclass_fields__}, lateral_factor=kappa)
        ea = ell_mean(split)
        eb = ell_mean(exp130(f, float(o.swing_delta_mass)))
        el, mj = row.ells["elastica"], row.chain
        say(f"{f:.2f} Hz: (a) kappa = {kappa:.4f} (33/140 = {RAYLEIGH_FACTOR:.4f}): {ea:.4f} m, elastica "
            f"{100 * (ea - el) / el:+.2f} %, chain {100 * (ea - mj) / mj:+.2f} %")
        say(f"         (b) uniform {1e3 * o.swing_delta_mass:.2f} g: {eb:.4f} m, elastica {100 * (eb - el) / el:+.2f} %, "
            f"chain {100 * (eb - mj) / mj:+.2f} %")
    say()
    say("6. light rod (m_L = 195 g, gamma L = 2 g): the chain's residual without a heavy rod (exit geometry etc.)")
    say("   chain: docs/crosscheck/report.md (quick run); reduced as in 1.")
    say(f"{'f [Hz]':>7} {'chain':>7} | " + " | ".join(f"{r:>16}" for r in RULES))
    for f in sorted(CHAIN_LIGHT):
        mj = CHAIN_LIGHT[f]
        ells = [ell_mean(light(f, r)) for r in RULES]
        say(f"{f:7.2f} {mj:7.4f} | " + " | ".join(f"{e:.4f} ({100 * (e - mj) / mj:+5.2f} %)" for e in ells))
    say()
    say(f"(wall {time.perf_counter() - wall:.0f} s)")
    out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
