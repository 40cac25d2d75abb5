"""Is the stiffest contact's exit resolved in time? The exit fit at contact time constant 5e-5 s with h halved.

``bench_exit_channels.txt`` runs the stiffest contact MuJoCo allows at h = 2.5e-5 s: a time constant of 5e-5 s,
2 h, the solver's lower limit. There the cell ripple the exit fit finds is 5-10 times the default contact's,
what the fit leaves below 25 Hz is 2-3 times larger, and ``bench_exit_hidden.txt`` finds it carried by the
segments' kink on the flare. A contact resolved by only two steps per time constant may make some of that. This
runs the same fit (:func:`reduced.tasks.exit_force`: 30 s at 2.5 Hz from the ringdown's start, 400 samples
per period, 5 mm cells, against the reduced model with the flare) at the same contact with h = 2.5e-5 s (the
benchmark's run, reused from its store where present) and h = 1.25e-5 s (4 steps per time constant), and prints
the fits side by side. If the ripple and the residual hold at the finer h, they belong to the contact; if they
shrink, to its time resolution.

Run: ``python benchmarks/bench_exit_timestep.py [--jobs 2]`` (the finer run is about 10 min of chain); output
``benchmarks/bench_exit_timestep.txt``, store ``benchmarks/results/bench_exit_timestep`` (resumable).
"""
import argparse
import shutil
from pathlib import Path

from reduced.detent import ExitForceFit
from reduced.execution import Task, run_or_read
from reduced.flare import Flare

from bench_exit_channels import DS, FIT_FREQ, FIT_SECONDS, LIGHT, chain

HERE = Path(__file__).resolve().parent
SOLREF = (5e-5, 1.0)
STEPS = {"exit-tc5e-5": 2.5e-5, "exit-tc5e-5-h1.25e-5": 1.25e-5}     # task key -> h [s]


def tasks() -> list:
    return [Task(key, "reduced.tasks:exit_force",
                 dict(engine=chain(SOLREF, h), params=LIGHT.replace(freq=FIT_FREQ), duration=FIT_SECONDS, ds=DS,
                      flare=Flare(), label=f"contact time constant 5e-5 s, h {h:g} s"))
            for key, h in STEPS.items()]


def main(argv=None) -> list:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    store = HERE / "results" / "bench_exit_timestep"
    done = HERE / "results" / "bench_exit_channels" / "tasks" / "exit-tc5e-5.json"
    if done.exists() and not (store / "tasks" / done.name).exists():     # the same task: reuse its result
        (store / "tasks").mkdir(parents=True, exist_ok=True)
        shutil.copy(done, store / "tasks" / done.name)
    outs = run_or_read(tasks(), store, jobs=a.jobs, progress=True, desc="exit fits").outcomes
    lines = [f"light rod, u_amp = 5 mm; the exit fit at the stiffest contact (solref {SOLREF}) over {FIT_SECONDS:g} s "
             f"at {FIT_FREQ:g} Hz (5 mm cells, against the reduced model with the flare), at two time steps", "",
             "| h [s] | steps per time constant | ripple / M^2/(2B) by |theta_L| quartile | fitted drag [N s/m] | "
             "left by band 0.2-1.5 / 1.5-4 / 4-10 / 10-25 / 25-100 / 100+ Hz [mN rms] | residual rms [N] |",
             "|---|---|---|---|---|---|"]
    for key, h in STEPS.items():
        o = outs.get(key)
        if o is None or o.status != "done" or not o.value["fit"]:
            lines.append(f"| {h:g} | {SOLREF[0] / h:g} | {'not run' if o is None else o.value['row']['outcome']} | | | |")
            continue
        f = ExitForceFit.from_dict(o.value["fit"])
        lines.append(f"| {h:g} | {SOLREF[0] / h:g} | " + ", ".join(f"{x * 100:.1f} %" for x in f.amplitude)
                     + f" | {f.drag:.4f} {f.drag_theta2:+.3f} theta^2 | "
                     + " / ".join(f"{r * 1e3:.1f}" for _, _, r in f.residual_bands) + f" | {f.residual_rms:.4f} |")
    return lines


if __name__ == "__main__":
    out = main()
    print("\n".join(out))
    (HERE / "bench_exit_timestep.txt").write_text("\n".join(out) + "\n")
