"""The command line the store-backed benchmarks share: ``--jobs`` (worker processes, default 2) and
``--report-only`` (report what the store holds, run nothing)."""
import argparse
import os
from typing import Sequence


def parse(argv=None, doc: str = "") -> argparse.Namespace:
    """``--jobs`` and ``--report-only`` parsed from ``argv`` (default: the command line); ``doc`` describes
    the benchmark in ``--help``."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0] if doc else None)
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--report-only", action="store_true", help="report what the store holds; run nothing")
    return ap.parse_args(argv)


def outcomes(tasks: Sequence, store: os.PathLike, args: argparse.Namespace, desc: str) -> dict:
    """{key: TaskOutcome} of ``tasks`` run into ``store`` with the parsed ``--jobs``, or read back under
    ``--report-only`` (:func:`reduced.execution.run_or_read`), with a progress bar named ``desc``."""
    from reduced.execution import run_or_read
    return run_or_read(tasks, store, report_only=args.report_only, jobs=args.jobs, progress=True, desc=desc).outcomes
