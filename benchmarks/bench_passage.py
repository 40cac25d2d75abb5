"""Where protocol (ii) loses the rod going down, against the damper's fold: ramp, staircase and single steps (issue 7).

The reduced model's orbit branch ends in a fold (``reduced.floquet.orbit_fold``); protocol (ii) at the paper's
rate loses the rod above it. ``reduced.passage`` models the passage as a damped saddle-node,
x'' + c x' = A (f - f_fold) - x^2, with A and c measured from the slow pair of Floquet multipliers next to
the fold. For the light rod and the real rod under ``rayleigh`` (the chain's damper), from the reduced orbit:

1. the fold and its normal form;
2. protocols at three rates r = freq_step / step_seconds (the paper's 0.05 Hz per 15 s, 5 and 20 times slower),
   each as steps of 0.05, 0.01 and 0.002 Hz and as one-period steps (a ramp): where the reduced model's ell
   leaves the orbit and where the rod is lost, against the normal form's blow-up under the same staircase
   (c T: the slow pair's damping over the ramp's time scale T = (A r)^(-1/5));
3. single steps from settled orbits: the smallest step that loses the rod, the reduced model against the normal
   form, and what those thresholds predict for a staircase whose steps settle (0.05 Hz per 300 s).

4. the chain (the cross-check's converged numerics, members 1e-9 m apart) under two of these protocols, the light
   rod from its reduced orbit at 1.5 Hz, at the paper's rate: in fine steps (0.01 Hz per 3 s), where the reduced
   model loses the rod below the fold, and in the paper's steps (0.05 Hz per 15 s), where it loses it above;
   the real rod (exp130) in fine steps from a mass-continuation state at 2.0 Hz, against `rayleigh` with the
   chain's damper.

Run: ``python benchmarks/bench_passage.py [--chain light_fine,light_paper,real_fine] [--members 1] [--jobs 1]``; output
benchmarks/bench_passage.txt (the reduced part about 3 min; a chain member 15-40 min, in a resumable store in
benchmarks/results/; without ``--chain`` the chain's table shows what the stores hold).
"""
import argparse
import functools
import statistics

import numpy as np

from bench_lower_edge_cause import CONVERGED, HERE, EXP130, engine, loss_length, member_records
from reduced.engine import MassContinuationStart, OrbitStart
from reduced.parameters import get_preset
from reduced.passage import continue_orbit, fold_normal_form, step_threshold
from reduced.sweep import frequency_grid, frequency_protocol

SYSTEMS = (("light rod (195 g + 2 g)", get_preset("B", tip_mass=0.195, rod_mass=0.002, u_amp=0.005, zeta=0.005,
                                                   freq=1.5)),
           ("exp130 rayleigh, damper m_L + gamma L", EXP130.replace(lumping="rayleigh", damper_mass="paper",
                                                                    freq=2.5)))
PAPER_RATE = 0.05 / 15.0     # [Hz/s]
HOLD = 60.0                  # [s] at the start frequency
STOP = 0.8                   # [Hz]
#: single-step thresholds at these distances above the fold [Hz]
THRESHOLD_OFFSETS = (0.01, 0.02, 0.04, 0.08, 0.14, 0.19, 0.24)
SETTLED = (0.05, 300.0)      # a staircase whose steps settle: 0.987^(300 f) < 0.02
LIGHT = SYSTEMS[0][1]
#: chain case -> (params at the start frequency, protocol)
FINE, PAPER = dict(freq_step=0.01, step_seconds=3.0), dict(freq_step=0.05, step_seconds=15.0)
#: chain case -> (the chain's params at its start, its start, protocol, the reduced model's params at its start):
#: the light rod from its reduced orbit (both engines); the real rod from a mass-continuation state at 2.0 Hz,
#: the reduced model under `rayleigh` with the chain's damper from its orbit at 2.5 Hz (the same grid)
CHAIN_CASES = {"light_fine": (LIGHT, OrbitStart(), FINE, LIGHT),
               "light_paper": (LIGHT, OrbitStart(), PAPER, LIGHT),
               "real_fine": (EXP130.replace(freq=2.0), MassContinuationStart(), FINE, SYSTEMS[1][1])}


def store(case: str):
    return HERE / "results" / f"bench_passage_{case}"


def run_chain(case: str, members: int, jobs: int) -> None:
    from reduced.ensemble import protocol_ensemble
    p, start, proto, _ = CHAIN_CASES[case]
    protocol_ensemble(engine(CONVERGED), p, "frequency", start, members, store(case), jobs=jobs,
                      progress=True, freq_stop=STOP, hold_seconds=HOLD, **proto)


def chain_rows(fold: float) -> list:
    lines = ["", f"## The chain against the reduced model (reduced folds: light rod {fold[0]:.4f} Hz, exp130 "
             f"rayleigh {fold[1]:.4f} Hz)", "",
             "| case | protocol | reduced: ell 1 cm below its longest at [Hz], lost at [Hz] (loss length [m]) "
             "| chain: the same, per member |", "|---|---|---|---|"]
    for case, (p, start, proto, q) in CHAIN_CASES.items():
        r = _protocol(q, proto["freq_step"], proto["step_seconds"])
        done = [m for m in member_records(store(case)) if m["status"] == "done"]
        chain = "not run"
        if done:
            chain = ", ".join(f"{leaves(m['value']['steps']):g}, {m['value']['row']['freq_critical']} "
                              f"({m['value']['row']['outcome']}, {loss_length(m['value']['steps']):.3f})" for m in done)
            crit = [m["value"]["row"]["freq_critical"] for m in done if m["value"]["row"]["freq_critical"] is not None]
            if len(crit) > 1:
                chain += f"; median lost at {statistics.median(crit):.3f}"
        lines.append(f"| {case} | {proto['freq_step']:g} Hz per {proto['step_seconds']:g} s from {p.freq:g} Hz "
                     f"({start.name}; reduced from {q.freq:g} Hz) "
                     f"| {leaves(r.steps):g}, {r.critical_value:.4f} ({r.outcome}, {loss_length(r.steps):.3f}) "
                     f"| {chain} |")
        print(lines[-1], flush=True)
    return lines


@functools.lru_cache(maxsize=None)
def reduced_protocol(p, freq_step: float, step_seconds: float):
    """The reduced model's protocol (ii) from its orbit at p.freq down to STOP, once per staircase (the ramp
    table, the settled staircase and the chain's table share runs)."""
    return frequency_protocol(p, STOP, freq_step=freq_step, step_seconds=step_seconds, hold_seconds=HOLD,
                              initial=OrbitStart(), progress=False)


def _protocol(p, freq_step: float, step_seconds: float):
    return reduced_protocol(p, round(freq_step, 12), round(step_seconds, 9))


def leaves(steps, drop: float = 0.01) -> float:
    """The first step frequency [Hz], after the longest step mean of ell, whose mean is ``drop`` [m] below it:
    where ell leaves the orbit's length on its way to the loss."""
    means = [s["ell_mean"] for s in steps]
    top = int(np.argmax(means))
    return next((s["value"] for s in steps[top:] if s["ell_mean"] < means[top] - drop), steps[-1]["value"])


def protocol_rows(p, nf) -> list:
    rows = []
    for k in (1, 5, 20):
        rate = PAPER_RATE / k
        for step in (0.05, 0.01, 0.002, None):
            if step is None:     # one period per step at the fold's frequency: the ramp
                seconds = 1.0 / nf.freq_fold
                step = rate * seconds
            else:
                seconds = step / rate
                if seconds * nf.freq_fold < 1.5:
                    continue
            r = _protocol(p, step, seconds)
            esc = nf.staircase_escape(frequency_grid(p.freq, STOP, step), seconds)
            per = r.steps[-1]["periods"]
            rows.append(f"| {rate:.2e} | {nf.damping_rate * nf.time_scale(rate):.2f} "
                        f"| {step:.5f} Hz per {seconds:.2f} s ({per} period{'s' if per > 1 else ''}) "
                        f"| {leaves(r.steps):.4f} | {r.critical_value:.4f} ({r.outcome}) "
                        f"| {r.critical_value - nf.fold.freq:+.4f} | {loss_length(r.steps):.4f} "
                        f"| {'none' if esc is None else f'{esc:.4f}'} "
                        f"| {'' if esc is None else f'{esc - nf.fold.freq:+.4f}'} |")
            print(rows[-1], flush=True)
    return rows


def threshold_rows(p, nf) -> list:
    targets = [round(nf.fold.freq + o, 4) for o in THRESHOLD_OFFSETS if nf.fold.freq + o < p.freq]
    rows, thr, orbit = [], {}, nf.fold.orbit
    for f in targets:
        orbit = continue_orbit(p, orbit, f)
        red = step_threshold(p.replace(freq=f), orbit, STOP)
        nrm = nf.step_threshold(f)
        thr[f] = red
        rows.append(f"| {f:.4f} | {f - nf.fold.freq:+.3f} | {red:.4f} | {nrm:.4f} | {red / nrm:.2f} |")
        print(rows[-1], flush=True)
    # a settled staircase loses the rod at the first step larger than the threshold of the orbit it leaves
    step, seconds = SETTLED
    fs = np.array(sorted(thr))
    th = np.array([thr[f] for f in fs])
    predicted = None
    for v in frequency_grid(p.freq, STOP, step):
        if v <= fs[-1] and step > np.interp(v, fs, th):
            predicted = round(v - step, 6)
            break
    r = _protocol(p, step, seconds)
    rows.append("")
    rows.append(f"settled staircase ({step} Hz per {seconds:.0f} s): the thresholds predict the loss at "
                f"{predicted} Hz; the reduced model loses the rod at {r.critical_value} Hz ({r.outcome})")
    print(rows[-1], flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--chain", default="", help=f"chain cases to run, of {tuple(CHAIN_CASES)}")
    ap.add_argument("--members", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1)
    a = ap.parse_args(argv)
    run = [c.strip() for c in a.chain.split(",") if c.strip()]
    for c in run:
        if c not in CHAIN_CASES:
            ap.error(f"--chain {c!r}: choose from {tuple(CHAIN_CASES)}")
    for c in run:
        run_chain(c, a.members, a.jobs)
    folds = []
    lines = [f"Reduced model, u_amp = 5 mm, from the orbit at the start frequency ({HOLD:.0f} s hold), going down; "
             f"rates against the paper's {PAPER_RATE:.2e} Hz/s (0.05 Hz per 15 s)"]
    for label, p in SYSTEMS:
        nf = fold_normal_form(p, STOP)
        lines += ["", f"## {label}, from {p.freq} Hz", "",
                  f"fold (orbit_fold): last orbit {nf.fold.freq:.5f} Hz (mean ell {nf.fold.ell_mean:.4f} m); normal "
                  f"form x'' + c x' = A (f - f_fold) - x^2: f_fold {nf.freq_fold:.5f} Hz, A = {nf.unfolding:.4f} "
                  f"1/(s^4 Hz), c = {nf.damping_rate:.5f} 1/s; k^2 straight within {nf.fit_residual * 100:.1f} % over "
                  f"{nf.freqs.min():.4f}-{nf.freqs.max():.4f} Hz",
                  "", "| rate r [Hz/s] | c T | steps | reduced: ell 1 cm below its longest at [Hz] "
                  "| reduced: lost at [Hz] | vs fold | loss length [m] | normal form: blows up in the step at [Hz] "
                  "| vs fold |", "|---|---|---|---|---|---|---|---|---|"]
        print("\n".join(lines[-5:]), flush=True)
        lines += protocol_rows(p, nf)
        lines += ["", "Single steps down from the settled orbit at f (lost within 150 s):", "",
                  "| f [Hz] | above the fold [Hz] | reduced: smallest step that loses the rod [Hz] "
                  "| normal form [Hz] | reduced / normal form |", "|---|---|---|---|---|"]
        lines += threshold_rows(p, nf)
        folds.append(nf.fold.freq)
    lines += chain_rows(folds)
    print("\n".join(lines), flush=True)
    return lines


if __name__ == "__main__":
    from pathlib import Path
    out = main()
    Path(__file__).with_suffix(".txt").write_text("\n".join(out) + "\n")
