"""The exit's sliding drag measured directly (``mjsim.pull``), against the drag fitted on the chain's orbit, and
the reduced model's upper edge with it (issue 7's upper-edge remainder).

The exit-force fit on the chain's quasi-periodic orbit gives a drag -(d_0 + d_2 theta_L^2) ell' whose d_0
scatters 0.079-0.100 N s/m (contact time constant 2e-4 s) and 0.024-0.048 N s/m (1e-4 s) between starts 1 nm
apart (``bench_exit_drag_freq.txt``); put into the reduced model it moves the upper edge from 3.65 Hz to
3.10-3.35 Hz (2e-4 s) and 3.35-3.50 Hz (1e-4 s), where the chain loses the rod at 3.00-3.05 and 3.05-3.15 Hz.
Here the bent light rod is pulled out of the guide and back in at a constant speed, drive and gravity off,
under a dead tip load (no orbit, no quasi-periodic scatter), on the chains of those runs (5 mm where the rod
passes the exit, h = 5e-5 s) and on the coarse default (N = 80, h = 1e-4 s):

1. the drag against the speed (is it linear: a drag at all?) and against the window (whole cells);
2. the drag against the tip load, theta_L 0.13-0.45 rad, fitted as d_0 + d_2 theta_L^2;
3. the energy check: hinge damping c adds exactly the power its dampers dissipate (drag - drag(c = 0) against
   P_hinge / v^2);
4. the reduced model with the flare and the measured drag: Neimark-Sacker point and protocol (ii) edges from
   the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s), beside the chain's edges at the same numerics.

5. (``--contacts``) the drag against the contact's impedance at P = 2 / 4 / 7 N: MuJoCo's solref (time
   constant, damping ratio) sets the contact's stiffness k ~ 1 / (tc dr)^2 and damping b ~ 1 / tc, and h.

Run: ``python benchmarks/bench_pull_through.py`` (sections 1-4; output benchmarks/bench_pull_through.txt) and
``python benchmarks/bench_pull_through.py --contacts`` (section 5; benchmarks/bench_pull_through_contacts.txt),
then ``--predict`` (the reduced model with each contact's law; benchmarks/bench_pull_through_predictions.txt).
"""
import sys
import time
from pathlib import Path

from mjsim.builder import GuideSettings, ModelSettings
from mjsim.pull import DragLaw, exit_pull_through
from reduced.parameters import ParameterError

from bench_edge_convergence import LIGHT
from bench_exit_drag import ns_point
from bench_exit_drag_freq import edges
from mjsim.crosscheck import CONVERGED_FINE_BAND as BAND, CONVERGED_TIMESTEP as H

HERE = Path(__file__).resolve().parent
ELL = 0.44                       # window centre [m]: the 2.5 Hz orbit's mean external length (upper edge side)
ELL_LONG = 0.65                  # [m]: the orbit's length near the lower edge
LOADS = (2.0, 4.0, 7.0)          # dead tip loads P [N] at ELL: theta_L ~ 0.14 / 0.27 / 0.44 rad
#: the loads at ELL_LONG that give about the same tip rotations (P ~ theta / ell^2)
LOADS_LONG = tuple(round(P * (ELL / ELL_LONG) ** 2, 3) for P in LOADS)
SPEEDS = (0.025, 0.05, 0.1)      # [m/s]; the 2.5 Hz orbit's |ell'| reaches ~0.1 m/s
SPEED = 0.05
CELLS = 8
#: name -> (what, settings)
CHAINS = {
    "tc2e-4": ("5 mm at the exit, h = 5e-5 s, contact time constant 2e-4 s (the cross-check's numerics)",
               ModelSettings(n_segments=80, fine_band=BAND, timestep=H, guide=GuideSettings(solref=(2e-4, 1.0)))),
    "tc1e-4": ("5 mm at the exit, h = 5e-5 s, contact time constant 1e-4 s",
               ModelSettings(n_segments=80, fine_band=BAND, timestep=H, guide=GuideSettings(solref=(1e-4, 1.0)))),
    "coarse": ("10 mm, h = 1e-4 s, contact time constant 2e-4 s (the chain's coarse default)",
               ModelSettings(n_segments=80, timestep=1e-4)),
}
#: the orbit fits and the chain's own upper edges at these numerics (bench_exit_drag_freq.txt,
#: bench_edge_convergence.txt)
ORBIT = {"tc2e-4": "d_0 0.079-0.100, d_2 -0.37 (2.25 Hz fits); chain's edges up 3.00-3.10 Hz (median 3.075), down "
                   "1.15-1.25 Hz (median 1.175) (docs/crosscheck_default)",
         "tc1e-4": "d_0 0.024-0.048, d_2 -0.15 (2.25 Hz fits); chain's edge up 3.05-3.15 Hz (median 3.10; band "
                   "0.32-0.50 m)",
         "coarse": "chain's edges up 2.60-2.90 Hz (median 2.825, bench_edges_uniform.txt), down 1.25-1.40 Hz "
                   "(median 1.25, bench_lower_edge.txt)"}
HINGE_DAMPING = 2e-4             # c [s] for the energy check


def pull(name, load=LOADS[1], speed=SPEED, cells=CELLS, hinge_damping=0.0, ell=ELL):
    st = CHAINS[name][1].replace(hinge_damping=hinge_damping)
    t = time.perf_counter()
    r = exit_pull_through(LIGHT, st, ell, load, speed, cells=cells)
    return r, time.perf_counter() - t


def reduced_cells(law: DragLaw) -> str:
    """'Neimark-Sacker | up f_cr | down f_cr' of the reduced model with the flare and ``law`` (None: the flare alone)."""
    det = None if law is None else law.detent()
    try:
        ns = ns_point(det)
    except ParameterError as e:
        ns = f"Newton failed ({e})"
    up, down = edges(det)
    return f"{ns} | {up} | {down}"


def row(label, r, wall):
    return (f"| {label} | {r.ell:g} | {r.tip_force:g} | {r.theta_tip:.3f} | {r.speed:g} | {r.window * 1e3:.0f} | "
            f"{r.force_exact:.4f} | {r.force_out:.4f} | {r.force_in:.4f} | {r.drag:.4f} | {r.drag_raw:.4f} | "
            f"{r.hinge_drag:.4f} | {r.speed_error:.3f} | {wall:.0f} |")


def main() -> list:
    head = ["| chain | ell [m] | P [N] | theta_L [rad] | speed [m/s] | window [mm] | P_eff sin theta_L [N] | F_out [N] | "
            "F_in [N] | drag [N s/m] | raw drag [N s/m] | hinge P/v^2 [N s/m] | speed error | wall [s] |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    lines = [f"light rod (195 g + 2 g), gravity and drive off, window of {CELLS} cells around ell = {ELL} m; "
             "drag: the two directions' difference of F - P_eff sin theta_L over 2 v; raw drag: (F_in - F_out) / (2 v)",
             ""] + [f"{k}: {v[0]}" for k, v in CHAINS.items()] + [""]
    lines += ["1. Speed and window (P = 4 N)"] + head
    for name in ("tc2e-4", "tc1e-4"):
        for v in SPEEDS:
            lines.append(row(name, *pull(name, speed=v)))
            print(lines[-1], flush=True)
        lines.append(row(f"{name}, {2 * CELLS} cells", *pull(name, cells=2 * CELLS)))
        print(lines[-1], flush=True)
    lines += ["", f"2. Load (v = 0.05 m/s) at ell = {ELL} and {ELL_LONG} m: d_0 + d_2 theta_L^2 fitted over the three "
              "loads"] + head
    fits = {}
    for name in CHAINS:
        for ell, loads in ((ELL, LOADS), (ELL_LONG, LOADS_LONG)):
            rs = []
            for load in loads:
                r, w = pull(name, load=load, ell=ell)
                rs.append(r)
                lines.append(row(name, r, w))
                print(lines[-1], flush=True)
            fits[(name, ell)] = DragLaw.fit([(r.theta_tip, r.drag) for r in rs])
    lines += ["", "| chain | ell [m] | d_0 [N s/m] | d_2 [N s/(m rad^2)] | from the orbit |", "|---|---|---|---|---|"]
    lines += [f"| {n} | {ell:g} | {law.drag:.4f} | {law.drag_theta2:+.4f} | {ORBIT[n]} |"
              for (n, ell), law in fits.items()]
    lines += ["", f"3. Energy check: hinge damping c = {HINGE_DAMPING:g} s (P = 4 N, v = 0.05 m/s): the drag it adds "
              "against the power its dampers dissipate over v^2"] + head
    for name in ("tc2e-4", "coarse"):
        r0, w0 = pull(name)
        rc, wc = pull(name, hinge_damping=HINGE_DAMPING)
        lines += [row(name, r0, w0), row(f"{name}, c = {HINGE_DAMPING:g} s", rc, wc),
                  f"| {name}: added drag {rc.drag - r0.drag:.4f} against hinge P/v^2 {rc.hinge_drag:.4f} N s/m "
                  f"(ratio {(rc.drag - r0.drag) / rc.hinge_drag:.3f}) | | | | | | | | | | | |"]
        print("\n".join(lines[-3:]), flush=True)
    lines += ["", "4. The reduced model with the flare and the measured drag (no ripple): protocol (ii) from the 2.5 Hz "
              "orbit", "| drag from | d_0 [N s/m] | d_2 [N s/(m rad^2)] | Neimark-Sacker [Hz] | up f_cr [Hz] | "
              "down f_cr [Hz] | the chain's |", "|---|---|---|---|---|---|---|"]
    lines.append(f"| none (flare alone) | 0 | 0 | {reduced_cells(None)} | |")
    for (name, ell), law in fits.items():
        det = law.detent()
        lines.append(f"| {name}, at ell = {ell:g} m: d_0 + d_2 theta^2 | {det.drag:.4f} | {det.drag_theta2:+.4f} | "
                     f"{reduced_cells(law)} | {ORBIT[name]} |")
        print(lines[-1], flush=True)
    print("\n".join(lines))
    return lines


#: section 5: name -> (what, settings); the first row is the cross-check's contact
CONTACTS = {
    "tc2e-4": CHAINS["tc2e-4"],
    "tc2e-4 h2.5e-5": ("time constant 2e-4 s, damping ratio 1, h = 2.5e-5 s",
                       ModelSettings(n_segments=80, fine_band=BAND, timestep=2.5e-5,
                                     guide=GuideSettings(solref=(2e-4, 1.0)))),
    "tc2e-4 dr0.5": ("time constant 2e-4 s, damping ratio 0.5 (4x the stiffness, the same damping), h = 5e-5 s",
                     ModelSettings(n_segments=80, fine_band=BAND, timestep=H, guide=GuideSettings(solref=(2e-4, 0.5)))),
    "tc1e-4": CHAINS["tc1e-4"],
    "tc5e-5 h2.5e-5": ("time constant 5e-5 s (2 h, MuJoCo's floor), damping ratio 1, h = 2.5e-5 s",
                       ModelSettings(n_segments=80, fine_band=BAND, timestep=2.5e-5,
                                     guide=GuideSettings(solref=(5e-5, 1.0)))),
}


def contacts() -> list:
    lines = [f"light rod, ell = {ELL} m, v = {SPEED} m/s, {CELLS} cells, 5 mm at the exit: the sliding drag against the "
             "guide contact's impedance (MuJoCo solref: time constant tc, damping ratio dr)", ""]
    lines += [f"{k}: {v[0]}" for k, v in CONTACTS.items()] + [""]
    lines += ["| contact | drag at P = " + " / ".join(f"{P:g}" for P in LOADS) + " N [N s/m] | theta_L [rad] | d_0 | d_2 | "
              "wall [s] |", "|---|---|---|---|---|---|"]
    for name, (_, st) in CONTACTS.items():
        t = time.perf_counter()
        rs = [exit_pull_through(LIGHT, st, ELL, P, SPEED, cells=CELLS) for P in LOADS]
        law = DragLaw.fit([(r.theta_tip, r.drag) for r in rs])
        lines.append(f"| {name} | {' / '.join(f'{r.drag:.4f}' for r in rs)} | "
                     f"{' / '.join(f'{r.theta_tip:.3f}' for r in rs)} | {law.drag:.4f} | {law.drag_theta2:+.4f} | "
                     f"{time.perf_counter() - t:.0f} |")
        print(lines[-1], flush=True)
    return lines


def pulled_laws() -> dict:
    """{contact: DragLaw} as measured in bench_pull_through_contacts.txt (its d_0, d_2 columns), in its order."""
    out = {}
    for line in (HERE / "bench_pull_through_contacts.txt").read_text().splitlines():
        cells = [c.strip() for c in line.split("|")]
        if len(cells) >= 7 and cells[1] in CONTACTS:
            out[cells[1]] = DragLaw(float(cells[4]), float(cells[5]))
    return out


def predictions() -> list:
    """Section 6 (``--predict``): the reduced model with the flare and each contact's law from
    bench_pull_through_contacts.txt: Neimark-Sacker point and protocol (ii) edges."""
    lines = ["the reduced model (light rod, flare) with each contact's pulled drag law from "
             "bench_pull_through_contacts.txt; protocol (ii) from the 2.5 Hz orbit (60 s hold, 0.05 Hz per 15 s)",
             "| contact | d_0 [N s/m] | d_2 [N s/(m rad^2)] | Neimark-Sacker [Hz] | up f_cr [Hz] | down f_cr [Hz] |",
             "|---|---|---|---|---|---|"]
    for name, law in pulled_laws().items():
        lines.append(f"| {name} | {law.drag:.4f} | {law.drag_theta2:+.4f} | {reduced_cells(law)} |")
        print(lines[-1], flush=True)
    return lines


if __name__ == "__main__":
    if "--predict" in sys.argv[1:]:
        (HERE / "bench_pull_through_predictions.txt").write_text("\n".join(predictions()) + "\n")
    elif "--contacts" in sys.argv[1:]:
        (HERE / "bench_pull_through_contacts.txt").write_text("\n".join(contacts()) + "\n")
    else:
        out = main()
        (HERE / "bench_pull_through.txt").write_text("\n".join(out) + "\n")
