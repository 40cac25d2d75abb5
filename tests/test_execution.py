"""The execution layer: local processes and a real Dask cluster give byte-identical stores; a killed study
resumes without running a finished task twice; failures are recorded and retried."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from reduced.engine import OrbitStart, ReducedEngine
from reduced.execution import Task, run_tasks
from reduced.parameters import get_preset


def _height_tasks():
    p = get_preset("B")
    eng = ReducedEngine()
    return [Task(f"h-{f:.2f}", "reduced.tasks:height",
                 dict(engine=eng, params=p.replace(freq=f), start=OrbitStart(settle_periods=200), duration=20.0,
                      average_periods=20, label="B"))
            for f in (2.0, 2.5, 3.0)]


def test_local_pool_and_dask_cluster_give_identical_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    serial = run_tasks(_height_tasks(), tmp_path / "serial", jobs=1)
    pool = run_tasks(_height_tasks(), tmp_path / "pool", jobs=2)
    assert serial.summary()["done"] == 3 and pool.executor == "processes(2)"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as cluster:
        dask = run_tasks(_height_tasks(), tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert dask.executor.startswith("dask(") and dask.summary()["done"] == 3
    ref = (tmp_path / "serial" / "results.csv").read_bytes()
    # the wall-time column differs run to run; everything else must be byte-identical
    def strip(b):
        lines = b.decode().splitlines()
        head = lines[0].split(",")
        w = head.index("wall")
        return [",".join(c for i, c in enumerate(line.split(",")) if i != w) for line in lines]
    assert strip((tmp_path / "pool" / "results.csv").read_bytes()) == strip(ref)
    assert strip((tmp_path / "dask" / "results.csv").read_bytes()) == strip(ref)
    assert [r.split(",")[0] for r in strip(ref)[1:]] == ["h-2.00", "h-2.50", "h-3.00"]   # task order


def counted(counter: str, key: str, seconds: float, fail_first: bool = False) -> dict:
    """A task that records each execution (for the resume test) and optionally fails on its first try."""
    with open(counter, "a") as fh:
        fh.write(key + "\n")
    n = Path(counter).read_text().split().count(key)
    if fail_first and n == 1:
        raise RuntimeError("first attempt fails")
    time.sleep(seconds)
    return {"row": {"value": len(key)}, "key": key}


DRIVER = """
import sys
sys.path.insert(0, {tests!r})
from reduced.execution import Task, run_tasks
tasks = [Task(f"t{{i:02d}}", "test_execution:counted", dict(counter={counter!r}, key=f"t{{i:02d}}", seconds=0.4))
         for i in range(8)]
run_tasks(tasks, {store!r}, jobs={jobs})
"""


@pytest.mark.parametrize("jobs", [1, 2])
def test_killed_study_resumes_without_rerunning_finished_tasks(tmp_path, jobs):
    store, counter = tmp_path / "store", tmp_path / "counter.txt"
    code = DRIVER.format(tests=str(Path(__file__).parent), counter=str(counter), store=str(store), jobs=jobs)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent)}
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline:
        done = list((store / "tasks").glob("*.json")) if (store / "tasks").exists() else []
        if len(done) >= 3:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)       # the driver and its workers, mid-study
    proc.wait()
    finished_before = {json.loads(f.read_text())["key"] for f in (store / "tasks").glob("*.json")}
    assert 3 <= len(finished_before) < 8, "the kill must land part-way"
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=120)
    runs = counter.read_text().split()
    for key in finished_before:
        assert runs.count(key) == 1, f"{key} finished before the kill and ran again"
    # the resumed store equals an uninterrupted run's
    ref_store, ref_counter = tmp_path / "ref", tmp_path / "ref_counter.txt"
    ref = DRIVER.format(tests=str(Path(__file__).parent), counter=str(ref_counter), store=str(ref_store), jobs=jobs)
    subprocess.run([sys.executable, "-c", ref], env=env, check=True, timeout=120)
    def table(p):
        lines = (p / "results.csv").read_text().splitlines()
        return lines
    assert table(store) == table(ref_store)
    assert len(table(store)) == 9


class Lost(RuntimeError):
    deterministic = True


def lost(counter: str) -> dict:
    with open(counter, "a") as fh:
        fh.write("lost\n")
    raise Lost("the state was lost (a result, not a glitch)")


def test_deterministic_failures_are_not_retried(tmp_path):
    counter = str(tmp_path / "c.txt")
    sys.path.insert(0, str(Path(__file__).parent))
    run = run_tasks([Task("x", "test_execution:lost", dict(counter=counter))], tmp_path / "s", jobs=1, retries=3)
    assert run["x"].status == "failed" and run["x"].attempts == 1
    assert Path(counter).read_text().split() == ["lost"]
    # resumed: a deterministic failure with the same parameters is a result, kept without running again
    again = run_tasks([Task("x", "test_execution:lost", dict(counter=counter))], tmp_path / "s", jobs=1, retries=3)
    assert again["x"].status == "failed" and again["x"].resumed and again["x"].final
    assert Path(counter).read_text().split() == ["lost"]
    # other parameters under the key: run again
    run_tasks([Task("x", "test_execution:lost", dict(counter=counter + "2"))], tmp_path / "s", jobs=1)
    assert Path(counter + "2").read_text().split() == ["lost"]


def test_changed_parameters_under_a_stored_key_are_rerun(tmp_path):
    counter = str(tmp_path / "c.txt")
    sys.path.insert(0, str(Path(__file__).parent))
    a = [Task("t", "test_execution:counted", dict(counter=counter, key="t", seconds=0.0))]
    run_tasks(a, tmp_path / "s", jobs=1)
    assert run_tasks(a, tmp_path / "s", jobs=1)["t"].resumed          # same parameters: read back
    b = [Task("t", "test_execution:counted", dict(counter=counter, key="t", seconds=0.01))]
    assert not run_tasks(b, tmp_path / "s", jobs=1)["t"].resumed      # other parameters: stale, rerun
    assert Path(counter).read_text().split().count("t") == 2


def test_failing_task_is_retried_and_recorded(tmp_path):
    counter = str(tmp_path / "c.txt")
    tasks = [Task("ok", "test_execution:counted", dict(counter=counter, key="ok", seconds=0.0)),
             Task("flaky", "test_execution:counted", dict(counter=counter, key="flaky", seconds=0.0, fail_first=True)),
             Task("bad", "test_execution:counted", dict(counter=counter, key="bad", seconds=-1.0))]
    sys.path.insert(0, str(Path(__file__).parent))
    run = run_tasks(tasks, tmp_path / "s", jobs=1, retries=1)
    assert run["ok"].status == "done" and run["ok"].attempts == 1
    assert run["flaky"].status == "done" and run["flaky"].attempts == 2
    assert run["bad"].status == "failed" and "sleep length must be non-negative" in run["bad"].error
    s = run.summary()
    assert (s["done"], s["failed"], s["retried"]) == (2, 1, 2)
    text = (tmp_path / "s" / "results.csv").read_text()
    assert "failed" in text and "non-negative" in text
