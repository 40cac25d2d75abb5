"""One execution layer for sets of independent tasks: local processes or a Dask cluster, a resumable store.

A study is a list of :class:`Task` s, each a function named by its import path (``"module:function"``)
and keyword arguments made of parameters only (numbers, strings, frozen dataclasses): never live MuJoCo
objects, so a task runs the same in this process, in a local worker process or on a Dask worker, where
models are rebuilt. A continuation chain (a protocol run, a sweep branch) is one task.

:func:`run_tasks` sends the tasks to

* ``jobs = 1``: this process, in order;
* ``jobs > 1``: a local :class:`concurrent.futures.ProcessPoolExecutor` (default: the cores available);
* ``scheduler = "tcp://HOST:PORT"`` (or ``$SLEEVE_SCHEDULER``): an existing Dask ``distributed``
  cluster, through ``Client.submit(..., retries=...)`` and ``as_completed``.

Each task returns a JSON-ready dict. With a store directory, every finished task is written at once
(atomically) to ``DIR/tasks/<key>.json`` with a fingerprint of its function and parameters;
``DIR/results.csv`` is rewritten from the stored tasks in the tasks' own order (independent of
completion order) and ``DIR/manifest.json`` records the study's parameters, the code and package
versions and the task list. Running the same study on the same directory again (``resume``) recomputes
nothing that finished with the same parameters, reruns a key whose parameters changed, and retries
what failed, except a deterministic failure with the same parameters, which is kept. A failing task
is retried up to ``retries`` times (not when its exception is marked ``deterministic``, a result of its
parameters), then recorded with its error; the study goes on.
"""
from __future__ import annotations

import csv
import importlib
import io
import json
import os
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Sequence

from .io import jsonable, write_json, write_text_atomic
from .parameters import ParameterError

__all__ = ["Task", "TaskOutcome", "StudyRun", "StudyOutcomes", "run_tasks", "run_or_read", "read_store", "available_cores", "SCHEDULER_ENV"]

#: Environment variable naming a Dask scheduler address when ``--scheduler`` is not given.
SCHEDULER_ENV = "SLEEVE_SCHEDULER"


def available_cores() -> int:
    """Cores this process may use (its CPU affinity where the platform reports it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class Task:
    """One independent unit of work.

    Parameters
    ----------
    key : str
        Unique name, used as file name in the store (letters, digits, ``-_.=`` only).
    fn : str
        ``"module:function"``; the function takes ``**kwargs`` and returns a JSON-ready dict. A ``"row"``
        entry (a flat dict) becomes the task's row in ``results.csv``.
    kwargs : dict
        Picklable parameters.
    """

    key: str
    fn: str
    kwargs: dict = field(default_factory=dict)

    @property
    def fingerprint(self) -> str:
        """Hash of ``fn`` and ``kwargs``: a stored result counts as this task's only when it matches."""
        import hashlib
        blob = json.dumps({"fn": self.fn, "kwargs": jsonable(self.kwargs)}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:20]

    def __post_init__(self) -> None:
        ok = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.=")
        if not self.key or not set(self.key) <= ok:
            raise ParameterError(f"task key = {self.key!r} must be non-empty and use only letters, digits, '-_.='")
        if ":" not in self.fn:
            raise ParameterError(f"task fn = {self.fn!r} must be 'module:function'")


@dataclass
class TaskOutcome:
    """What became of one task."""

    key: str
    status: str               # 'done' or 'failed'
    value: Optional[dict]     # the task's returned dict (done)
    error: Optional[str]      # the last error (failed)
    attempts: int             # calls made in this and earlier runs of the study
    wall: float               # [s] wall time of the successful (or last) attempt
    resumed: bool = False     # True when read back from the store instead of run

    fingerprint: Optional[str] = None
    final: bool = False       # a deterministic failure: a result of the parameters, kept on resume

    def to_dict(self) -> dict:
        return {"key": self.key, "status": self.status, "value": self.value, "error": self.error,
                "attempts": self.attempts, "wall": self.wall, "fingerprint": self.fingerprint,
                "final": self.final}


@dataclass
class StudyRun:
    """The outcome of :func:`run_tasks`."""

    outcomes: list            # TaskOutcome per task, in task order
    wall: float               # [s] wall time of this call
    executor: str             # 'serial', 'processes(N)' or 'dask(ADDRESS)'

    def __getitem__(self, key: str) -> TaskOutcome:
        for o in self.outcomes:
            if o.key == key:
                return o
        raise KeyError(key)

    @property
    def failed(self) -> list:
        return [o for o in self.outcomes if o.status != "done"]

    def summary(self) -> dict:
        ran = [o for o in self.outcomes if not o.resumed]
        serial = sum(o.wall for o in ran)
        return {"tasks": len(self.outcomes), "done": sum(o.status == "done" for o in self.outcomes),
                "failed": len(self.failed), "resumed": sum(o.resumed for o in self.outcomes),
                "retried": sum(max(0, o.attempts - 1) for o in ran), "wall": self.wall,
                "serial_wall": serial, "speedup": serial / self.wall if self.wall > 0 and ran else None,
                "executor": self.executor}

    def summary_line(self) -> str:
        s = self.summary()
        sp = f"{s['speedup']:.2f}x" if s["speedup"] else "n/a"
        return (f"{s['done']}/{s['tasks']} done, {s['failed']} failed, {s['retried']} retried, {s['resumed']} "
                f"from the store; wall {s['wall']:.1f} s, speed-up over serial {sp} ({s['executor']})")


def call(fn: str, kwargs: dict) -> dict:
    """Import ``fn`` (``module:function``) and call it (what every worker runs)."""
    mod, name = fn.split(":")
    f: Callable = getattr(importlib.import_module(mod), name)
    t = time.perf_counter()
    value = f(**kwargs)
    return {"value": jsonable(value), "wall": time.perf_counter() - t}


def _call_safe(fn: str, kwargs: dict) -> dict:
    try:
        return {"ok": True, **call(fn, kwargs)}
    except Exception as e:   # recorded, not raised: one failing task must not end the study
        # an exception marked ``deterministic`` is a result of the parameters (e.g. a continuation that
        # loses the state): running it again would give the same, so it is not retried
        return {"ok": False, "error": f"{type(e).__name__}: {e}", "trace": traceback.format_exc(limit=8),
                "retry": not getattr(e, "deterministic", False)}


# ---------------------------------------------------------------------------------------------------
# store
# ---------------------------------------------------------------------------------------------------

def _versions() -> dict:
    from importlib import metadata
    out = {}
    for pkg in ("sliding-sleeve", "numpy", "scipy", "numba", "mujoco", "distributed"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def _code_version() -> Optional[str]:
    import subprocess
    try:
        here = Path(__file__).resolve().parent.parent
        r = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        if r.returncode == 0:
            dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=5).stdout.strip()
            return r.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return None


def _load(store: Path, key: str) -> Optional[dict]:
    f = store / "tasks" / f"{key}.json"
    if not f.exists():
        return None
    try:
        return json.loads(f.read_text())
    except (OSError, ValueError):
        return None          # a damaged record counts as not finished


def read_store(store: os.PathLike, keys: Sequence[str]) -> dict:
    """{key: TaskOutcome} of the finished tasks among ``keys`` in a study directory (nothing is run)."""
    out = {}
    for k in keys:
        rec = _load(Path(store), k)
        if rec is not None and rec.get("status") == "done":
            out[k] = TaskOutcome(k, "done", rec.get("value"), None, int(rec.get("attempts", 1)),
                                 float(rec.get("wall", 0.0)), resumed=True)
    return out


@dataclass
class StudyOutcomes:
    """What a study's report is written from: the finished tasks, and what ran, failed or is missing."""

    outcomes: dict            # {key: TaskOutcome} (done and failed)
    execution: Optional[dict] # StudyRun.summary() of this call; None when nothing was run
    failed: dict              # {key: error}
    missing: list             # keys with no outcome (not yet run)


def run_or_read(tasks: Sequence[Task], store: os.PathLike, *, report_only: bool = False,
                **run_kw) -> StudyOutcomes:
    """:func:`run_tasks` into ``store`` (``run_kw``: jobs, scheduler, progress, manifest, desc), or with
    ``report_only`` read the tasks the store already holds and run nothing (a study in progress)."""
    if report_only:
        outcomes = read_store(store, [t.key for t in tasks])
        execution, failed = None, {}
    else:
        run = run_tasks(tasks, store, **run_kw)
        outcomes = {o.key: o for o in run.outcomes}
        execution, failed = run.summary(), {o.key: o.error for o in run.failed}
    return StudyOutcomes(outcomes, execution, failed, [t.key for t in tasks if t.key not in outcomes])


def write_results_csv(store: Path, outcomes: Sequence[TaskOutcome]) -> Path:
    """``results.csv``: one row per task in task order (the task's ``row``, else its scalar values)."""
    rows, cols = [], ["key", "status"]
    for o in outcomes:
        row = {"key": o.key, "status": o.status}
        val = o.value or {}
        flat = val.get("row", {k: v for k, v in val.items() if isinstance(v, (int, float, str, bool)) or v is None})
        row.update(flat)
        if o.status != "done":
            row["error"] = o.error
        for k in row:
            if k not in cols:
                cols.append(k)
        rows.append(row)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    return write_text_atomic(store / "results.csv", buf.getvalue())


# ---------------------------------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------------------------------

def _progress(total: int, enabled: bool, desc: str):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, desc=desc, dynamic_ncols=True, leave=True)


def run_tasks(tasks: Sequence[Task], store: Optional[os.PathLike] = None, *, jobs: Optional[int] = None,
              scheduler: Optional[str] = None, retries: int = 1, progress: bool = False,
              manifest: Optional[dict] = None, desc: str = "tasks") -> StudyRun:
    """Run independent ``tasks``; store each as it finishes; skip those a previous run finished.

    Parameters
    ----------
    tasks : sequence of Task
        Unique keys; their order is the order of ``results.csv``.
    store : path, optional
        Study directory (``tasks/``, ``results.csv``, ``manifest.json``). Without it nothing is written
        and nothing is resumed.
    jobs : int, optional
        Local worker processes (default: :func:`available_cores`; 1 runs in this process).
    scheduler : str, optional
        Dask scheduler address (``tcp://HOST:PORT``); default ``$SLEEVE_SCHEDULER``; overrides ``jobs``.
    retries : int
        Extra attempts for a task that raises (>= 0).
    progress : bool
        One bar over all tasks, with an ETA.
    manifest : dict, optional
        The study's parameters, written to ``manifest.json`` with versions and the task list.
    """
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        raise ParameterError("task keys must be unique")
    if not (isinstance(retries, int) and 0 <= retries <= 10):
        raise ParameterError(f"retries = {retries!r} must be an integer in [0, 10]")
    jobs = available_cores() if jobs is None else jobs
    if not (isinstance(jobs, int) and 1 <= jobs <= 1024):
        raise ParameterError(f"jobs = {jobs!r} must be an integer in [1, 1024]")
    scheduler = scheduler or os.environ.get(SCHEDULER_ENV) or None
    store_p = Path(store) if store is not None else None
    wall0 = time.perf_counter()
    outcomes: dict = {}
    earlier_attempts: dict = {}
    if store_p is not None:
        (store_p / "tasks").mkdir(parents=True, exist_ok=True)
        write_json(store_p / "manifest.json", {
            "study": manifest or {}, "code_version": _code_version(), "versions": _versions(),
            "tasks": [{"key": t.key, "fn": t.fn, "kwargs": jsonable(t.kwargs)} for t in tasks]})
        for t in tasks:
            rec = _load(store_p, t.key)
            if rec is not None and rec.get("fingerprint") not in (None, t.fingerprint):
                rec = None                     # stored under this key for other parameters: stale, rerun
            if rec is not None and rec.get("status") == "done":
                outcomes[t.key] = TaskOutcome(t.key, "done", rec.get("value"), None, int(rec.get("attempts", 1)),
                                              float(rec.get("wall", 0.0)), resumed=True)
            elif rec is not None and rec.get("final"):
                # failed deterministically for these parameters: running it again gives the same failure
                outcomes[t.key] = TaskOutcome(t.key, "failed", None, rec.get("error"), int(rec.get("attempts", 1)),
                                              0.0, resumed=True, fingerprint=t.fingerprint, final=True)
            elif rec is not None:
                earlier_attempts[t.key] = int(rec.get("attempts", 0))
    todo = [t for t in tasks if t.key not in outcomes]
    bar = _progress(len(tasks), progress, desc)
    if bar is not None and outcomes:
        bar.update(len(outcomes))

    def finish(t: Task, res: dict, attempts: int) -> None:
        if res["ok"]:
            o = TaskOutcome(t.key, "done", res["value"], None, attempts, res["wall"], fingerprint=t.fingerprint)
        else:
            o = TaskOutcome(t.key, "failed", None, res["error"], attempts, 0.0, fingerprint=t.fingerprint,
                            final=not res["retry"])
        outcomes[t.key] = o
        if store_p is not None:
            write_json(store_p / "tasks" / f"{t.key}.json", o.to_dict())
            write_results_csv(store_p, [outcomes[k] for k in keys if k in outcomes])
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"{t.key}: {o.status}", refresh=True)

    if scheduler:
        executor = f"dask({scheduler})"
        _run_dask(todo, scheduler, retries, finish, earlier_attempts)
    elif jobs == 1 or len(todo) <= 1:
        executor = "serial"
        for t in todo:
            n = earlier_attempts.get(t.key, 0)
            for a in range(retries + 1):
                res = _call_safe(t.fn, t.kwargs)
                if res["ok"] or not res["retry"]:
                    break
            finish(t, res, n + a + 1)
    else:
        executor = f"processes({jobs})"
        _run_pool(todo, jobs, retries, finish, earlier_attempts)
    if bar is not None:
        bar.close()
    run = StudyRun([outcomes[k] for k in keys], time.perf_counter() - wall0, executor)
    if store_p is not None:
        write_results_csv(store_p, run.outcomes)
        write_json(store_p / "study_run.json", run.summary())
    return run


def _run_pool(todo, jobs, retries, finish, earlier) -> None:
    attempts = {t.key: earlier.get(t.key, 0) for t in todo}
    with ProcessPoolExecutor(max_workers=min(jobs, len(todo))) as ex:
        pending = {}
        for t in todo:
            attempts[t.key] += 1
            pending[ex.submit(_call_safe, t.fn, t.kwargs)] = (t, 0)
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    t, tries = pending.pop(fut)
                    res = fut.result()
                    if not res["ok"] and res["retry"] and tries < retries:
                        attempts[t.key] += 1
                        pending[ex.submit(_call_safe, t.fn, t.kwargs)] = (t, tries + 1)
                        continue
                    finish(t, res, attempts[t.key])
        except BaseException:          # Ctrl-C: drop what has not started, keep what finished
            for fut in pending:
                fut.cancel()
            raise


def _run_dask(todo, scheduler, retries, finish, earlier) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ParameterError("scheduler given but Dask's 'distributed' is not installed "
                             "(pip install 'sliding-sleeve[cluster]')") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as e:
        raise ParameterError(f"scheduler = {scheduler!r}: cannot connect ({e})") from None
    try:
        futs = {}
        for t in todo:
            # _call_safe never raises, so Dask's own retries would not fire: resubmit by hand
            f = client.submit(_call_safe, t.fn, t.kwargs, key=f"{t.key}-0", pure=False)
            futs[f] = (t, 0)
        ac = as_completed(list(futs))
        for f in ac:
            t, tries = futs.pop(f)
            res = f.result()
            if not res["ok"] and res["retry"] and tries < retries:
                g = client.submit(_call_safe, t.fn, t.kwargs, key=f"{t.key}-{tries + 1}", pure=False)
                futs[g] = (t, tries + 1)
                ac.add(g)
                continue
            finish(t, res, earlier.get(t.key, 0) + tries + 1)
    finally:
        client.close()
