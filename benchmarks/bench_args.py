"""The command line the store-backed benchmarks share: ``--jobs`` (worker processes, default 2) and
``--report-only`` (report what the store holds, run nothing)."""
import argparse


def parse(argv=None, doc: str = "") -> argparse.Namespace:
    """``--jobs`` and ``--report-only`` parsed from ``argv`` (default: the command line); ``doc`` describes
    the benchmark in ``--help``."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0] if doc else None)
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--report-only", action="store_true", help="report what the store holds; run nothing")
    return ap.parse_args(argv)
