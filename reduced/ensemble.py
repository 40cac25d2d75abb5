"""Ensembles: K runs of one engine that differ below the physics, summarised as distributions.

Two kinds of member (``over``):

- ``'start'`` (default): member k starts with its tip moved laterally by ``k * perturbation`` (default
  1e-9 m; member 0 is the unperturbed start). The chain's sustained state and thresholds change with such
  perturbations (the real rod at 2.7 Hz falls in after 15 s in one run and stays up in another).
- ``'hinge-phase'``: member k runs the engine with its hinges moved k/K of a cell toward the tip
  (``engine.with_hinge_shift``; the MuJoCo chain only), from the same start. The chain's slow mode, and
  with it the upper island edge, depends on where its hinges cross the exit
  (benchmarks/bench_dynamic_detent.txt); for the upper edge these members spread as far as perturbed
  starts do (benchmarks/bench_edge_hinge_phase.txt).

Both are reproducible. Outputs: the fraction of members still sustained against time (a survival curve),
ell_mean over the survivors, thresholds as median and min-max. Members run through
:func:`reduced.execution.run_tasks` (local processes or Dask, resumable).
"""
from __future__ import annotations

import dataclasses
import math
import statistics
from pathlib import Path
from typing import Optional

import numpy as np

from .engine import CounterphaseStart, Engine, MassContinuationStart, OrbitStart, Start
from .execution import Task, run_tasks
from .io import write_json
from .parameters import ParameterError, SystemParameters
from .sweep import critical_of, end_of

__all__ = ["perturbed", "members", "run_ensemble", "protocol_ensemble", "survival", "distribution",
           "DEFAULT_PERTURBATION", "ENSEMBLE_KINDS"]

#: Lateral tip offset between members [m]: rounding level for a 0.4 m rod.
DEFAULT_PERTURBATION = 1e-9

#: What the members of an ensemble differ in.
ENSEMBLE_KINDS = ("start", "hinge-phase")


def perturbed(start: Optional[Start], k: int, perturbation: float = DEFAULT_PERTURBATION) -> Start:
    """Member k's start: ``start`` with its tip offset increased by k * perturbation."""
    if start is None:
        start = OrbitStart()
    if isinstance(start, (OrbitStart, CounterphaseStart, MassContinuationStart)):
        return dataclasses.replace(start, tip_offset=start.tip_offset + k * perturbation)
    raise ParameterError(f"an ensemble needs a start that can be perturbed (orbit, counterphase, "
                         f"mass-continuation), not {getattr(start, 'name', type(start).__name__)!r}")


def members(engine: Engine, start: Optional[Start], k: int, over: str = "start",
            perturbation: float = DEFAULT_PERTURBATION) -> list:
    """(engine, start) of each of the K members: perturbed starts (``over='start'``) or the engine with its
    hinges shifted by j/K cell from the unchanged start (``over='hinge-phase'``)."""
    if not (isinstance(k, int) and 1 <= k <= 1024):
        raise ParameterError(f"ensemble = {k!r} must be an integer in [1, 1024]")
    if over == "start":
        return [(engine, perturbed(start, j, perturbation)) for j in range(k)]
    if over == "hinge-phase":
        shift = getattr(engine, "with_hinge_shift", None)
        if shift is None:
            raise ParameterError(f"over = 'hinge-phase' needs an engine with hinges (mujoco), not {engine.name!r}")
        return [(shift(j / k), start) for j in range(k)]
    raise ParameterError(f"over = {over!r} must be one of {', '.join(ENSEMBLE_KINDS)}")


def survival(t_events, t_end: float, n: int = 200):
    """(t, fraction still sustained) on ``n`` times over [0, t_end] from the members' loss times
    (None: survived the whole run); times are relative to each member's start."""
    t = np.linspace(0.0, t_end, n)
    lost = np.array([math.inf if e is None else e for e in t_events], float)
    return t, np.array([(lost > x).mean() for x in t])


def distribution(v) -> dict:
    """n, median, min and max of the finite entries of the sequence ``v`` (None where there are none), and
    ``v`` itself as 'values' (None and non-finite entries kept, so that members stay in order)."""
    x = [a for a in v if a is not None and math.isfinite(a)]
    return {"n": len(x), "median": statistics.median(x) if x else None, "min": min(x) if x else None,
            "max": max(x) if x else None, "values": list(v)}


def run_ensemble(engine: Engine, params: SystemParameters, start: Optional[Start], duration: float, k: int,
                 out_dir, *, average_periods: int = 60, perturbation: float = DEFAULT_PERTURBATION,
                 over: str = "start", jobs: Optional[int] = None, scheduler: Optional[str] = None,
                 progress: bool = False) -> dict:
    """K members of one run; writes ``results.csv``, ``ensemble.json`` and ``survival.png`` in ``out_dir``."""
    tasks = [Task(f"member-{j:03d}", "reduced.tasks:height",
                  dict(engine=e, params=params, start=s, duration=duration,
                       average_periods=average_periods, label=f"member {j}"))
             for j, (e, s) in enumerate(members(engine, start, k, over, perturbation))]
    run = run_tasks(tasks, out_dir, jobs=jobs, scheduler=scheduler, progress=progress,
                    manifest={"study": "ensemble run", "engine": engine.describe(), "params": params.to_dict(),
                              "duration": duration, "members": k, "over": over, "perturbation": perturbation})
    rows = [o.value["row"] if o.status == "done" else None for o in run.outcomes]
    t0 = [o.value["series"]["t"][0] if o.status == "done" else 0.0 for o in run.outcomes]
    events = [None if r is None or r["t_event"] is None else r["t_event"] - t for r, t in zip(rows, t0)]
    done = [r for r in rows if r is not None]
    t, frac = survival([e for r, e in zip(rows, events) if r is not None], duration)
    surv = [r for r in done if r["outcome"] == "sustained"]
    summary = {"engine": engine.name, "members": k, "over": over, "perturbation": perturbation, "duration": duration,
               # a member whose start could not be made (e.g. a mass continuation that lost the state) counts
               # as not sustained; its error is in results.csv
               "sustained": len(surv), "failed_tasks": len(run.failed),
               "failures": {o.key: o.error for o in run.failed},
               "fraction_sustained": len(surv) / k,
               "t_loss": distribution([e for e in events if e is not None]),
               "ell_mean_survivors": distribution([r.get("ell_mean") for r in surv]),
               "outcomes": [None if r is None else r["outcome"] for r in rows],
               "execution": run.summary(), "params": params.to_dict()}
    _plot_survival(Path(out_dir) / "survival.png", t, frac,
                   f"{engine.name}: {len(surv)} of {k} members sustained {duration:g} s"
                   + (f" ({len(run.failed)} could not start)" if run.failed else ""))
    write_json(Path(out_dir) / "ensemble.json", summary)
    return summary


def protocol_ensemble(engine: Engine, params: SystemParameters, kind: str, start: Optional[Start], k: int,
                      out_dir, *, perturbation: float = DEFAULT_PERTURBATION, over: str = "start",
                      jobs: Optional[int] = None, scheduler: Optional[str] = None, progress: bool = False,
                      **protocol_kw) -> dict:
    """K members of one protocol; the critical value as a distribution (``ensemble.json``, ``results.csv``)."""
    tasks = [Task(f"member-{j:03d}", "reduced.tasks:protocol",
                  dict(engine=e, params=params, kind=kind, start=s, label=f"member {j}", **protocol_kw))
             for j, (e, s) in enumerate(members(engine, start, k, over, perturbation))]
    run = run_tasks(tasks, out_dir, jobs=jobs, scheduler=scheduler, progress=progress,
                    manifest={"study": f"ensemble protocol ({kind})", "engine": engine.describe(),
                              "params": params.to_dict(), "members": k, "over": over,
                              "perturbation": perturbation, "protocol": protocol_kw})
    crit = "freq_critical" if kind == "frequency" else "u_amp_critical"
    rows = [o.value["row"] if o.status == "done" else None for o in run.outcomes]
    done = [r for r in rows if r is not None]
    t_end = max((r["t_end"] for r in done), default=0.0)
    t, frac = survival([r["t_end"] if r["outcome"] != "sustained" else None for r in done], t_end)
    # a member that diverged (a numerical failure) has no critical value: it is counted in "diverged_at"
    summary = {"engine": engine.name, "kind": kind, "members": k, "over": over, "perturbation": perturbation,
               crit: distribution([critical_of(r) for r in done]),
               "diverged_at": [end_of(r) for r in done if r["outcome"] == "diverged"],
               "outcomes": [None if r is None else r["outcome"] for r in rows],
               "t_end": distribution([r["t_end"] for r in done]), "failed_tasks": len(run.failed),
               "execution": run.summary(), "params": params.to_dict()}
    _plot_survival(Path(out_dir) / "survival.png", t, frac, f"{engine.name}, protocol ({kind}): members still up")
    write_json(Path(out_dir) / "ensemble.json", summary)
    return summary


def _plot_survival(path: Path, t, frac, title: str) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    ax.step(t, frac, where="post", color="tab:red")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("t since the start [s]")
    ax.set_ylabel("fraction still sustained")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
