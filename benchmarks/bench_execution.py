"""Speed-up of 2 local worker processes over 1 on a MuJoCo and on a reduced-model study, in one run.

MuJoCo study: 4 light-rod height runs (2.0/2.25/2.5/2.75 Hz, 3 s each, N = 80, h = 1e-4 s). Reduced study:
8 protocol-(ii) runs of System B from the settled orbit. Each study runs with jobs = 1 and jobs = 2 on
fresh stores; the ratio of wall times is the speed-up (ideal 2 on 2 cores; process start, numba's cached
kernel load and model compiles cost the rest). Writes benchmarks/bench_execution.txt.
"""
import sys
import tempfile
import time
from pathlib import Path

from mjsim.engine import MujocoEngine
from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, run_tasks
from reduced.parameters import get_preset

LIGHT = get_preset("B", tip_mass=0.195, rod_mass=0.002)


def mujoco_tasks():
    return [Task(f"h-{f:.2f}", "reduced.tasks:height",
                 dict(engine=MujocoEngine(), params=LIGHT.replace(freq=f), start=OrbitStart(), duration=3.0,
                      average_periods=4)) for f in (2.0, 2.25, 2.5, 2.75)]


def reduced_tasks():
    p = get_preset("B")
    return [Task(f"p-{j}", "reduced.tasks:protocol",
                 dict(engine=ReducedEngine(), params=p.replace(freq=2.5 + 0.1 * j), kind="frequency",
                      start=OrbitStart(), freq_stop=4.5, step_seconds=15.0, hold_seconds=60.0)) for j in range(8)]


def timed(tasks, jobs):
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        run = run_tasks(tasks, Path(d), jobs=jobs)
        wall = time.perf_counter() - t
    assert not run.failed, run.failed
    return wall, run


def main(out="benchmarks/bench_execution.txt"):
    lines = [f"bench_execution: {time.strftime('%Y-%m-%d %H:%M')}, python {sys.version.split()[0]}"]
    for name, make in (("mujoco (4 x 3 s light rod)", mujoco_tasks), ("reduced (8 protocol runs)", reduced_tasks)):
        w1, r1 = timed(make(), 1)
        w2, r2 = timed(make(), 2)
        lines.append(f"{name}: jobs=1 {w1:7.1f} s, jobs=2 {w2:7.1f} s, speed-up {w1 / w2:.2f}x "
                     f"(serial task time {r1.summary()['serial_wall']:.1f} s)")
        print(lines[-1], flush=True)
    Path(out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
