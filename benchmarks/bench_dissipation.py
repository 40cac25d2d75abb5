"""The chain's dissipation audit (mjsim.energy) for the light rod at 1.5-3.0 Hz, and at h = 5e-5 s at 2.5 Hz;
then the graded chains of benchmarks/bench_edge_convergence.py (5 and 2.5 mm at the exit) at 2.5 and 3.0 Hz.

Each row (rows measured in separate runs of dissipation_audit with these arguments on 2026-12-16): 2 s settle from the reduced orbit, then whole periods audited step by step. Writes
benchmarks/bench_dissipation.txt (one JSON object per line).
"""
import json
from pathlib import Path

from mjsim.energy import dissipation_audit
from reduced.parameters import get_preset

LIGHT = get_preset("B", tip_mass=0.195, rod_mass=0.002)
ROWS = ((1.5, 6, 1e-4), (2.0, 8, 1e-4), (2.5, 8, 1e-4), (3.0, 8, 1e-4), (2.5, 8, 5e-5))
#: the graded chains of bench_edge_convergence.py (N = 80 grid, h = 1e-4 s)
GRADED = ("graded2", "graded4")


def main(out="benchmarks/bench_dissipation.txt"):
    lines = []
    for f, periods, h in ROWS:
        a = dissipation_audit(LIGHT.replace(freq=f), periods=periods, settle_seconds=2.0, timestep=h)
        lines.append(json.dumps(a.to_dict()))
        print(lines[-1], flush=True)
    from bench_edge_convergence import engine
    for f in (2.5, 3.0):
        for label in GRADED:
            a = dissipation_audit(LIGHT.replace(freq=f), periods=8, settle_seconds=2.0,
                                  settings=engine(label).model_settings())
            lines.append(json.dumps({**a.to_dict(), "case": label}))
            print(lines[-1], flush=True)
    Path(out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
