"""The committed lumping study's reduced rows that its orbit start lost, rerun with the reduced mass continuation.

In `docs/studies/lumping/` the rules `rayleigh` and `elastica` have no height and no edge at m_L = 130 g with
gamma L = 134 g (both amplitudes), nor at 130 g + 67 g, 3.5 mm, 2.5 Hz: 2000 periods from the asymptotic
counter-phase state fall in ('no-orbit'). Where the weight (m_L + gamma L) and the lateral mass differ, that
start lies outside the orbit's basin; the orbit itself can exist and be stable. The study now falls back on
the rule's orbit followed from the light rod over the chain's own mass-continuation path, by Newton
(`reduced.floquet.mass_continuation_orbit`, `LumpingConfig.reduced_fallback`).

This rebuilds the committed study's tasks (its manifest's configuration; the run predates `--rule-damper`,
so each rule has its own damper, `rule_damper='rule'`), checks each rerun task's parameters against the
manifest's (identical where the manifest has the key), reruns four committed rows that the orbit start
found (their ell_mean must come back to 1e-6: today's code is the committed run's there), runs the
'no-orbit' ones and reports:

* each rerun row beside the chain's height (N = 80) and the other rules, with the modulus of the largest
  Floquet multiplier of the orbit it started on;
* the rule-error table of the study (``mjsim.lumping_study.rule_error_stats`` over `lumping.json`'s rows),
  first as committed (checked to reproduce the committed table), then with the rerun rows;
* the rerun edges beside the other rules' (the chain's committed run has no edge at 130 g + 134 g;
  `docs/studies/lumping_edges_130/` has them).

Run: ``python benchmarks/bench_lumping_fallback.py`` (about 2 min on one core; reduced model only).
Output ``benchmarks/bench_lumping_fallback.txt``.
"""
import csv
import importlib
import json
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

from mjsim.lumping_study import LumpingConfig, lumping_tasks, rule_error_stats  # noqa: E402
from reduced.io import jsonable  # noqa: E402

STUDY = ROOT / "docs" / "studies" / "lumping"
OUT = HERE / "bench_lumping_fallback.txt"
#: committed rows the orbit start found, rerun to check that today's code gives their ell_mean (to 1e-6)
REPRODUCE = ("reduced-rayleigh-m130-r67-u5-f2.00", "reduced-elastica-m130-r67-u5-f2.60",
             "reduced-elastica-m303-r134-u5-f2.30", "reduced-rayleigh-m303-r134-u3.5-f2.80")


def _tuples(v):
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def committed_config() -> LumpingConfig:
    """The committed run's configuration, with the rules' own dampers (it predates ``rule_damper``)."""
    man = json.loads((STUDY / "manifest.json").read_text())
    cfg = {k: _tuples(v) for k, v in man["study"]["config"].items()}
    return LumpingConfig(**cfg, rule_damper="rule")


def _same(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        return a is not None and b is not None and math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=1e-15)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def check_params(task, record: dict) -> None:
    """The rerun task's params must equal the committed task's wherever the committed record has the key."""
    new = jsonable(task.kwargs["params"])
    for k, v in record["kwargs"]["params"].items():
        if not _same(new.get(k), v):
            raise SystemExit(f"{task.key}: params[{k!r}] = {new.get(k)!r} differs from the committed {v!r}")
    for k in ("duration", "average_periods", "direction", "protocol_kw"):
        if k in record["kwargs"] and not _same(jsonable(task.kwargs.get(k)), record["kwargs"][k]):
            raise SystemExit(f"{task.key}: {k} differs from the committed task's")


def run_task(task) -> tuple:
    mod, fn = task.fn.split(":")
    t0 = time.perf_counter()
    out = getattr(importlib.import_module(mod), fn)(**task.kwargs)
    return out, time.perf_counter() - t0


def _pct(v):
    return "–" if v is None else f"{v * 100:+.2f} %"


def main() -> int:
    cfg = committed_config()
    man = json.loads((STUDY / "manifest.json").read_text())
    records = {t["key"]: t for t in man["tasks"]}
    summary = json.loads((STUDY / "lumping.json").read_text())
    with open(STUDY / "results.csv", newline="") as fh:
        lost = [r["key"] for r in csv.DictReader(fh) if r["outcome"] == "no-orbit"]
    tasks = {t.key: t for t in lumping_tasks(cfg)}
    for key in lost:
        check_params(tasks[key], records[key])

    # today's code must reproduce committed rows that the orbit start found (the fallback does not run there)
    with open(STUDY / "results.csv", newline="") as fh:
        done = {r["key"]: r for r in csv.DictReader(fh) if r["outcome"] == "sustained" and r["key"].startswith("reduced-")}
    repro = []
    for key in REPRODUCE:
        check_params(tasks[key], records[key])
        out, _ = run_task(tasks[key])
        e0, e1 = float(done[key]["ell_mean"]), out["row"]["ell_mean"]
        if not math.isclose(e0, e1, rel_tol=1e-6):
            raise SystemExit(f"{key}: ell_mean {e1} differs from the committed {e0}")
        repro.append((key, e0, e1))

    reruns = {}
    for key in lost:
        out, wall = run_task(tasks[key])
        reruns[key] = (out["row"], wall, out["row"].get("start_max_multiplier"))
        print(f"{key}: {out['row']['outcome']} ({wall:.1f} s)", flush=True)

    L = [__doc__.split("\n\n")[0], "",
         f"{len(lost)} tasks of the committed study were 'no-orbit'; each rerun with the fallback "
         "(the study's own task, parameters checked against the committed manifest).", "",
         "Today's code reproduces committed rows that the orbit start found (ell_mean, checked to 1e-6): "
         + "; ".join(f"{k} {a:.6f} / {b:.6f} m" for k, a, b in repro) + ".", "",
         "## Heights", "",
         "| m_L [g] | gamma L [g] | u [mm] | f [Hz] | rule | start | orbit's abs(mu) | ell_mean [m] | chain N = 80 [m] | error | "
         "other rules (none / paper) | wall [s] |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rows = summary["rows"]
    by = {(x["tip_mass"], x["rod_mass"], x["u_amp"], x["freq"]): x for x in rows}
    patched = json.loads(json.dumps(rows))
    pby = {(x["tip_mass"], x["rod_mass"], x["u_amp"], x["freq"]): x for x in patched}
    for key in lost:
        row, wall, mu = reruns[key]
        if not key.startswith("reduced-"):
            continue
        rule = row["lumping"]
        k = (row["tip_mass"], row["rod_mass"], row["u_amp"], row["freq"])
        x = by[k]
        e, ch = row.get("ell_mean"), x["mujoco_ell_mean"]
        err = (e / ch - 1.0) if (e is not None and ch) else None
        pby[k]["rules"][rule] = {"ell_mean": e, "outcome": row["outcome"], "rel_error": err}
        others = " / ".join("–" if x["rules"][r]["ell_mean"] is None else f"{x['rules'][r]['ell_mean']:.4f}"
                            for r in ("none", "paper"))
        L.append(f"| {k[0] * 1e3:g} | {k[1] * 1e3:g} | {k[2] * 1e3:g} | {k[3]:.2f} | {rule} | {row.get('start')} | "
                 f"{'–' if mu is None else format(mu, '.4f')} | {'–' if e is None else format(e, '.4f')} | {'–' if not ch else format(ch, '.4f')} | {_pct(err)} | "
                 f"{others} | {wall:.1f} |")

    light = min(cfg.rod_masses)
    before = rule_error_stats(rows, cfg.rules, light)
    for rule, d in summary["rule_errors"].items():
        for q, v in d.items():
            if not _same(before[rule][q], v):
                raise SystemExit(f"rule_error_stats does not reproduce the committed {rule} {q}: {before[rule][q]} != {v}")
    after = rule_error_stats(patched, cfg.rules, light)
    L += ["", "## The rule-error table (rows with gamma L > 2 g where the chain and the rule hold)", "",
          "Committed (reproduced from `lumping.json`'s rows by `rule_error_stats`, checked) -> with the rerun rows.", "",
          "| rule | rows | mean abs error | max abs error | mean abs error, light-rod bias removed | rule lost where the chain holds |",
          "|---|---|---|---|---|---|"]
    for rule in cfg.rules:
        b, a = before[rule], after[rule]
        L.append(f"| {rule} | {b['n']} -> {a['n']} | {_pct(b['mean_abs'])} -> {_pct(a['mean_abs'])} | "
                 f"{_pct(b['max_abs'])} -> {_pct(a['max_abs'])} | {_pct(b['mean_abs_bias_corrected'])} -> "
                 f"{_pct(a['mean_abs_bias_corrected'])} | {b['lost_where_chain_sustained']} -> "
                 f"{a['lost_where_chain_sustained']} |")
    best_b = min((r for r in before if before[r]["mean_abs"] is not None), key=lambda r: before[r]["mean_abs"])
    best_a = min((r for r in after if after[r]["mean_abs"] is not None), key=lambda r: after[r]["mean_abs"])
    L += ["", f"Smallest mean abs error: `{best_b}` as committed, `{best_a}` with the rerun rows."]

    L += ["", "## Edges (protocol (ii) from the middle frequency)", "",
          "| m_L [g] | gamma L [g] | u [mm] | direction | rule | start | f_cr [Hz] | none / paper (committed) | wall [s] |",
          "|---|---|---|---|---|---|---|---|---|"]
    for key in lost:
        row, wall, _ = reruns[key]
        if not key.startswith("edge-"):
            continue
        ck = key.split("-", 3)[3].split("-", 1)[1]
        e = summary["edges"].get(ck, {}).get(row["direction"], {})
        others = " / ".join(str(e.get(f"reduced-{r}", {}).get("freq_critical", "–")) for r in ("none", "paper"))
        fc = row.get("freq_critical")
        L.append(f"| {row['tip_mass'] * 1e3:g} | {row['rod_mass'] * 1e3:g} | {row['u_amp'] * 1e3:g} | {row['direction']} | "
                 f"{row.get('label')} | {row.get('start')} | {'–' if fc is None else format(fc, '.2f')} "
                 f"({row['outcome']}) | {others} | {wall:.1f} |")
    OUT.write_text("\n".join(L) + "\n")
    print(OUT.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
