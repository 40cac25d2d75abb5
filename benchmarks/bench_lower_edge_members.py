"""The light rod's lower island edge at both exits with more members than the committed cross-checks hold.

The committed cross-checks give the chain's protocol-down edge from few members: the default exit
(`docs/crosscheck_default/`, box walls and a 50 mm flare) 1.20 / 1.15 / 1.15 / 1.25 Hz, median 1.175; the
one-mesh exit (`docs/crosscheck_mesh/`, 0.4 of the default's sliding drag) 1.15 / 1.25 / 1.35 Hz, median 1.25,
three of its four members (its report was written before the fourth finished). Both spreads are as large as
the difference of the medians, so these members do not say whether the exit moves the chain's lower edge.
The reduced model says it should if the contacts' drag matters going down: with the mesh's pulled drag it
keeps the rod to 1.05 Hz (flare alone: 1.15 Hz).

This runs the cross-check's own protocol-down tasks ``light-down-mujoco-k<j>`` for more members j at each
exit, built by :func:`mjsim.crosscheck.light_tasks` from ``CrosscheckConfig(exit_shape=..., real_rod=False)``.
Before anything runs each task's parameters are checked against the committed manifest's: identical where
the manifest has the key, otherwise identical to its k0 but for the start's tip offset (members start
j·1e-9 m apart at the tip). So the new members share the committed members' numerics: the graded chain (5 mm
at the exit over ell = 0.28-0.75 m, 10 mm elsewhere), h = 5e-5 s, protocol (ii) down from the 2.5 Hz orbit
(60 s hold, 0.05 Hz per 15 s), u_amp = 5 mm. The committed members' values come from their `crosscheck.json`.

The report pools each exit's committed and new members: median and range, the two exits' median shift and
whether their ranges are apart (a shift smaller than the members' spread is not resolved by them), beside the
reduced model (1.15 Hz from the same start) and its branch's fold (1.062 Hz without the flare, as the
cross-check's reduced members run; ``bench_lower_fold``).

Run: ``python benchmarks/bench_lower_edge_members.py --exit mesh --members 3,4,5,6 [--jobs 2]``, and
``--exit ellipsoid --members 4,5,6,7``; ``--report-only`` reports what the stores hold. One member costs
about 35-45 min (mesh) or 25-30 min (default exit) on one core. Output ``benchmarks/bench_lower_edge_members.txt``,
stores ``benchmarks/results/bench_lower_edge_members/<exit>``.
"""
import argparse
import json
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

from mjsim.crosscheck import CrosscheckConfig, light_tasks  # noqa: E402
from reduced.execution import run_or_read  # noqa: E402
from reduced.io import jsonable  # noqa: E402
from reduced.sweep import critical_of, loss_length  # noqa: E402

STORES = HERE / "results" / "bench_lower_edge_members"
OUT = HERE / "bench_lower_edge_members.txt"
#: exit shape -> (the committed cross-check, what the report calls it)
EXITS = {"ellipsoid": (ROOT / "docs" / "crosscheck_default", "default exit (box walls + flare)"),
         "mesh": (ROOT / "docs" / "crosscheck_mesh", "one-mesh exit")}
#: the most members the report looks for in a store
MAX_MEMBERS = 32
#: [Hz] the fold of the reduced model the cross-check's reduced members run (no flare): Newton continuation,
#: benchmarks/bench_lower_fold.txt (1.059 Hz with the chain's flare)
REDUCED_FOLD = 1.062


def committed(exit_shape: str) -> dict:
    """The committed cross-check's chain members going down (values in member order) and its manifest's
    task records by key."""
    doc = EXITS[exit_shape][0]
    edges = json.loads((doc / "crosscheck.json").read_text())["light_rod"]["edges"]["down"]
    man = json.loads((doc / "manifest.json").read_text())
    return {"values": list(edges["mujoco"]["values"]), "reduced": edges["reduced"]["median"],
            "tasks": {t["key"]: t for t in man["tasks"]}}


def member_tasks(exit_shape: str, members) -> list:
    """The cross-check's protocol-down chain tasks of ``members`` at ``exit_shape``, in member order."""
    cfg = CrosscheckConfig(exit_shape=exit_shape, real_rod=False, ensemble=max(members) + 1)
    by_key = {t.key: t for t in light_tasks(cfg)[0]}
    return [by_key[f"light-down-mujoco-k{j}"] for j in members]


def _record(t) -> dict:
    return {"fn": t.fn, "kwargs": json.loads(json.dumps(jsonable(t.kwargs), default=str))}


def check_against_manifest(tasks, manifest_tasks: dict) -> list:
    """Each task against the committed manifest: the same function and parameters where the manifest has
    its key, elsewhere the manifest's k0 with only the start's ``tip_offset`` different. Raises SystemExit
    (naming the task) when the numerics would not be the committed members'."""
    notes = []
    ref = manifest_tasks["light-down-mujoco-k0"]
    for t in tasks:
        rec = _record(t)
        if t.key in manifest_tasks:
            if rec != {"fn": manifest_tasks[t.key]["fn"], "kwargs": manifest_tasks[t.key]["kwargs"]}:
                raise SystemExit(f"{t.key}: parameters differ from the committed manifest's")
            notes.append(f"{t.key}: parameters identical to the committed manifest's")
            continue
        a, b = dict(rec["kwargs"]), dict(ref["kwargs"])
        sa, sb = dict(a.pop("start")), dict(b.pop("start"))
        sa.pop("tip_offset"), sb.pop("tip_offset")
        if a != b or sa != sb or rec["fn"] != ref["fn"]:
            raise SystemExit(f"{t.key}: differs from the committed k0 in more than the start's tip offset")
        notes.append(f"{t.key}: the committed k0's parameters but for the start's tip offset")
    return notes


def stored_members(exit_shape: str, first: int) -> list:
    """(task, stored record or None) for members first .. MAX_MEMBERS - 1, up to the last one stored; a
    record whose fingerprint is not the task's counts as not stored."""
    store = STORES / exit_shape / "tasks"
    tasks = member_tasks(exit_shape, range(first, MAX_MEMBERS))
    out = []
    for t in tasks:
        f = store / f"{t.key}.json"
        rec = json.loads(f.read_text()) if f.exists() else None
        ok = rec is not None and rec.get("status") == "done" and rec.get("fingerprint") == t.fingerprint
        out.append((t, rec if ok else None))
    while out and out[-1][1] is None:
        out.pop()
    return out


def exit_section(exit_shape: str) -> tuple[list, dict]:
    com = committed(exit_shape)
    name = EXITS[exit_shape][1]
    values = list(com["values"])
    rows = [f"| k{j} | {v:.2f} | committed ({EXITS[exit_shape][0].name}) | | |" for j, v in enumerate(values)]
    for t, rec in stored_members(exit_shape, len(values)):
        j = t.key.rsplit("-k", 1)[1]
        if rec is None:
            rows.append(f"| k{j} | not run | | | |")
            continue
        row = rec["value"]["row"]
        f = critical_of(row)
        ell = loss_length(rec["value"]["steps"])
        values.append(f)
        cell = f"{f:.2f}" if f is not None else f"> {row.get('last_sustained_value')}"
        rows.append(f"| k{j} | {cell} | {row.get('outcome')} | {'' if ell is None else f'{ell:.4f}'} | "
                    f"{rec.get('wall', 0.0) / 60:.1f} |")
    lost = [v for v in values if v is not None]
    dist = {"n": len(lost), "members": len(values), "values": lost,
            "median": statistics.median(lost) if lost else None,
            "min": min(lost) if lost else None, "max": max(lost) if lost else None}
    lines = [f"### {name} (exit_shape = '{exit_shape}')", "",
             "| member | lost at [Hz] | outcome | loss length [m] | wall [min] |", "|---|---|---|---|---|", *rows, ""]
    if lost:
        lines.append(f"{dist['n']} of {dist['members']} members lost the rod: median {dist['median']:.3f} Hz, range "
                     f"{dist['min']:.2f}-{dist['max']:.2f} Hz; reduced model {com['reduced']:.2f} Hz "
                     f"(median {dist['median'] - com['reduced']:+.3f} Hz from it)")
    return lines + [""], dist


def report() -> str:
    lines = ["Light rod (m_L = 195 g, gamma L = 2 g), u_amp = 5 mm, protocol (ii) down from the 2.5 Hz orbit (60 s "
             "hold, 0.05 Hz per 15 s), the cross-check's numerics (graded chain, 5 mm at the exit over ell = "
             "0.28-0.75 m, h = 5e-5 s); members 1e-9 m apart at the tip. Loss length: the longest sustained step "
             "mean (reduced.sweep.loss_length); wall: the task's time on one core of the 2-core development "
             "machine, beside one other MuJoCo run", ""]
    dists = {}
    for exit_shape in EXITS:
        sec, dists[exit_shape] = exit_section(exit_shape)
        lines += sec
    a, b = dists["mesh"], dists["ellipsoid"]
    if a["n"] and b["n"]:
        apart = a["min"] > b["max"] or a["max"] < b["min"]
        lines.append(f"mesh minus default exit: {a['median'] - b['median']:+.3f} Hz in the median; member ranges "
                     f"{'apart' if apart else 'overlap'} ({a['min']:.2f}-{a['max']:.2f} against "
                     f"{b['min']:.2f}-{b['max']:.2f} Hz)")
    lines.append(f"the reduced orbit's fold (the cross-check's reduced model, no flare; Newton continuation, "
                 f"bench_lower_fold): {REDUCED_FOLD} Hz")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--exit", choices=sorted(EXITS), default="mesh", help="the guide's exit shape (default mesh)")
    ap.add_argument("--members", default="",
                    help="member indices j to run, comma-separated (members the committed run holds are refused)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--report-only", action="store_true", help="report what the stores hold; run nothing")
    args = ap.parse_args(argv)
    if not args.report_only:
        try:
            members = sorted({int(j) for j in args.members.split(",") if j.strip()})
        except ValueError:
            ap.error(f"--members = {args.members!r} must be comma-separated integers")
        com = committed(args.exit)
        done = len(com["values"])
        if not members or min(members) < done or max(members) >= MAX_MEMBERS:
            ap.error(f"--members must name members in [{done}, {MAX_MEMBERS - 1}] (the committed run holds "
                     f"k0-k{done - 1} at exit '{args.exit}')")
        tasks = member_tasks(args.exit, members)
        for note in check_against_manifest(tasks, com["tasks"]):
            print(note)
        run_or_read(tasks, STORES / args.exit, jobs=args.jobs, progress=True, desc=f"{args.exit} exit, down")
    text = report()
    print(text)
    OUT.write_text(text)


if __name__ == "__main__":
    main()
