"""The default cross-check's light-rod edges against the reduced model with the chain's whole measured exit.

``docs/crosscheck_default`` ran the chain at the converged numerics (5 mm segments where the rod passes the
exit, h = 5e-5 s, the guide's default contact) with 4 members per direction. That run predates the pulls and
the exit fit's residual bands, so its report has no row for the reduced model with the whole exit. Here the
cross-check's own exit tasks run at the default configuration (``CrosscheckConfig()``) into a store:

* the exit-force run at ``exit_fit_freq`` (2.25 Hz, 30 s from the ringdown's start, 400 samples per period);
* the ten pulls of the bent rod through the guide (ell = 0.44 and 0.65 m, five loads each).

:func:`mjsim.crosscheck.exit_drag_edges` then builds every row of the report's exit section from them, as
the report does. The last row is the whole exit: the pulled drag as a table over both lengths, the fitted
cell ripple and what the fit leaves below 25 Hz as tones, 8 members (ripple phase 2 pi k / 8, tones' seed k). The chain's edges
are read from ``docs/crosscheck_default/crosscheck.json``. Nothing is fitted to an edge.

The pulls run at the cross-check's 0.05 m/s and again at 0.2 m/s, the sliding speed the orbit reaches (its
2f axial swing, 11-23 mm wide at 2.5-3 Hz, peaks at 0.17-0.43 m/s): the pulled drag falls slowly with the
speed (``bench_pull_through.txt``: 0.119 / 0.113 / 0.105 N s/m at 0.025 / 0.05 / 0.1 m/s), so the law at the
slow pull may overstate the drag the orbit feels.

Run: ``python benchmarks/bench_whole_exit.py [--jobs 2]`` (about 10 minutes of chain on 2 cores, then about
10 minutes of reduced model); output ``benchmarks/bench_whole_exit.txt``, stores
``benchmarks/results/bench_whole_exit`` and ``..._v0.2`` (resumable).
"""
import argparse
import json
from pathlib import Path

from mjsim.crosscheck import CrosscheckConfig, exit_drag_edges, light_tasks
from reduced.execution import run_or_read

HERE = Path(__file__).resolve().parent
DEFAULT_RUN = HERE.parent / "docs" / "crosscheck_default" / "crosscheck.json"


def chain_edges() -> dict:
    """{direction: (median, values)} of the chain's light-rod edges in the committed default run [Hz]."""
    edges = json.loads(DEFAULT_RUN.read_text())["light_rod"]["edges"]
    return {d: (edges[d]["mujoco"]["median"], edges[d]["mujoco"]["values"]) for d in ("up", "down")}


def chain_row(extra_cells: int = 0) -> str:
    """The table row of the chain's edges in the committed default run: median, then the members [Hz]."""
    ch = chain_edges()
    cells = [f"{ch[d][0]:.3f}: {', '.join(f'{v:.2f}' for v in ch[d][1])}" for d in ("up", "down")]
    return f"| **chain** (docs/crosscheck_default, 4 members) | {cells[0]} | {cells[1]} |" + " |" * extra_cells


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    a = ap.parse_args(argv)
    lines = []
    for speed, store in ((0.05, "bench_whole_exit"), (0.2, "bench_whole_exit_v0.2")):
        lines += section(CrosscheckConfig(pull_speed=speed), HERE / "results" / store, a) + [""]
    return lines


def section(cfg: CrosscheckConfig, store: Path, a) -> list:
    """The exit tasks of ``cfg`` run into ``store``, and the reduced model's edges with what they measure."""
    tasks = [t for t in light_tasks(cfg)[0] if t.key.startswith(("light-exit-", "light-pull-"))]
    outs = run_or_read(tasks, store, report_only=a.report_only, jobs=a.jobs, progress=True,
                       desc=f"exit tasks (pulls at {cfg.pull_speed:g} m/s)").outcomes
    xd = exit_drag_edges(cfg, outs)
    lines = [f"## pulls at {cfg.pull_speed:g} m/s", "",
             f"light rod, u_amp = {cfg.u_amp * 1e3:g} mm, the default cross-check's numerics ({cfg.numerics()}); "
             f"protocol (ii) from {cfg.protocol_freq:g} Hz ({cfg.hold_seconds:g} s hold, {cfg.freq_step:g} Hz per "
             f"{cfg.step_seconds:g} s), the reduced model from its orbit; the exit measured on the chain by the "
             f"cross-check's own tasks ({len(tasks)}: {', '.join(t.key for t in tasks)})", ""]
    if xd is None:
        return lines + ["no exit task finished: nothing to report"]
    for eng, f in xd["fits"].items():
        lines.append(f"exit fit on {eng} at {xd['fit_freq']:g} Hz: drag {f['drag']:.4f} {f['drag_theta2']:+.3f} "
                     f"theta^2 N s/m, ripple / M^2/(2B) by quartile {', '.join(f'{x:.3f}' for x in f['amplitude'])}, "
                     f"residual rms {f['residual_rms']:.4f} N")
    for ell, pd in xd["pulls"].items():
        lines.append(f"pulled drag at ell = {ell} m [N s/m]: " + ", ".join(
            f"({t:.3f} rad, {d:.4f}" + (f" ± {e:.4f})" if e is not None else ")")
            for (t, d), e in zip(pd["points"], pd["errors"])))
    lines += ["", "| reduced + | up f_cr [Hz] | down f_cr [Hz] | Neimark-Sacker [Hz] |", "|---|---|---|---|"]
    for r in xd["rows"]:
        def cell(direction):
            c = f"{r[direction] if r[direction] is not None else '-'} ({r[direction + '_outcome']})"
            if r.get("members"):
                c += ": " + ", ".join(f"{v:.2f}" if v is not None else "-" for v in r[f"{direction}_values"])
            return c
        ns = r.get("neimark_sacker")
        lines.append(f"| {r['model']} | {cell('up')} | {cell('down')} | "
                     f"{f'{ns:.2f}' if ns is not None else r.get('scan', '-')} |")
    lines.append(chain_row(extra_cells=1))
    return lines


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_whole_exit.txt").write_text("\n".join(out) + "\n")
