"""The light rod's island edges in the reduced model with and without the chain's cell detent.

Protocol (ii) from the settled orbit at 2.5 Hz (60 s hold, 0.05 Hz every 15 s), up to 4.5 and down to 0.8 Hz;
the detent at ds = 10, 5 and 2.5 mm (each with its own measured table) over 8 hinge phases psi = 2 pi k / 8. Also the damping rows: zeta +
dzeta for the chain's measured extra dissipation (benchmarks/bench_dissipation.txt) and for the 0.002 that
the chain's lower edge would need; and, as a diagnosis, the factor on the static detent that would put the
model's upper edge where the chain's is (x 0.5 at 10 mm, x 2 and x 3 at 5 mm). Last, the rounding
sensitivity: at 10 and 5 mm each phase from 3 starts 1 nm apart, where the paper's model (with or without the
flare) gives the same edge from every start. Writes benchmarks/bench_detent.txt.
"""
import math
import statistics
from pathlib import Path

from reduced.detent import Detent
from reduced.engine import OrbitStart, ReducedEngine
from reduced.flare import Flare
from reduced.parameters import get_preset
from reduced.sweep import frequency_protocol

LIGHT = get_preset("B", tip_mass=0.195, rod_mass=0.002)


#: starts per hinge phase in the rounding-sensitivity rows (members j nm apart in x_tip)
STARTS = 3


def up_edge(engine, params=LIGHT):
    return frequency_protocol(params, 4.5, engine=engine, initial=OrbitStart(), progress=False).critical_value


def edges(engine, params=LIGHT):
    down = frequency_protocol(params, 0.8, engine=engine, initial=OrbitStart(), progress=False).critical_value
    return up_edge(engine, params), down


def detent_up_edges(ds: float, scale: float = 1.0, phases: int = 8) -> list:
    """The upper edge with the chain's measured detent at ``ds`` (times ``scale``) over the hinge phases."""
    return [up_edge(ReducedEngine(detent=Detent.for_chain(ds, psi=2 * math.pi * k / phases, scale=scale)))
            for k in range(phases)]


def main(out="benchmarks/bench_detent.txt"):
    lines = ["light rod, protocol (ii) from the 2.5 Hz orbit: lost going up / down [Hz]"]
    lines.append("paper model: up %.2f down %.2f" % edges(ReducedEngine()))
    for dz in (0.00092, 0.002):
        lines.append(f"paper model, zeta + {dz}: up %.2f down %.2f" % edges(ReducedEngine(), LIGHT.replace(zeta=0.005 + dz)))
    lines.append("paper model with the guide's flare (reduced.flare): up %.2f down %.2f" % edges(ReducedEngine(flare=Flare())))
    for ds in (0.01, 0.005, 0.0025):
        ups, downs = [], []
        for k in range(8):
            u, d = edges(ReducedEngine(detent=Detent.for_chain(ds, psi=2 * math.pi * k / 8)))
            ups.append(u), downs.append(d)
        lines.append(f"detent ds = {ds * 1e3:g} mm, 8 phases: up {ups} (median {statistics.median(ups):.3f}), "
                     f"down {downs} (median {statistics.median(downs):.3f})")
        print(lines[-1], flush=True)
    # diagnosis, not a model: the factor on the measured static detent that the chain's edges would need
    for ds, scale in ((0.01, 0.5), (0.005, 2.0), (0.005, 3.0)):
        ups = detent_up_edges(ds, scale)
        lines.append(f"detent ds = {ds * 1e3:g} mm x {scale:g}, 8 phases: up {ups} (median {statistics.median(ups):.3f})")
        print(lines[-1], flush=True)
    # the model with a detent is itself sensitive to rounding-level perturbations of its start
    for ds in (0.01, 0.005):
        pooled, spread = [], []
        for k in range(8):
            det = ReducedEngine(detent=Detent.for_chain(ds, psi=2 * math.pi * k / 8))
            ups = [frequency_protocol(LIGHT, 4.5, engine=det, initial=OrbitStart(tip_offset=j * 1e-9),
                                      progress=False).critical_value for j in range(STARTS)]
            pooled += ups
            spread.append(max(ups) - min(ups))
        lines.append(f"detent ds = {ds * 1e3:g} mm, 8 phases x {STARTS} starts j nm apart: up median "
                     f"{statistics.median(pooled):.3f} ({min(pooled):.2f}-{max(pooled):.2f}); within one phase the "
                     f"starts span up to {max(spread):.2f} Hz (median {statistics.median(spread):.2f})")
        print(lines[-1], flush=True)
    for label, eng in (("paper model", ReducedEngine()), ("paper model with the flare", ReducedEngine(flare=Flare()))):
        ups = [frequency_protocol(LIGHT, 4.5, engine=eng, initial=OrbitStart(tip_offset=j * 1e-9),
                                  progress=False).critical_value for j in range(STARTS)]
        lines.append(f"{label}, {STARTS} starts j nm apart: up {ups}")
    lines.append("chain (h = 1e-4 s, the same start and protocol): ds 10 mm up 2.60-2.90 (median 2.825, 4 members), "
                 "down 1.25-1.40 (median 1.25, 4 members; bench_lower_edge.txt); ds 5 mm at the exit (graded) up 2.95-3.05 (median 2.95); benchmarks/bench_edge_convergence.txt")
    Path(out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
