"""The cross-check's report: ``crosscheck.json``, ``report.md`` and figures from the study's store.

Figures (PNG, SI units on the axes):

* ``heights.png``: ell_mean with ell_min/ell_max bars against bar f for every engine and lumping rule, with
  the asymptotic ell_m^+- and ell_c; light rod and real rod;
* ``edges.png``: the island's edges under protocol (ii), each member a dot, the median a bar; the reduced
  model with the exit measured on the chain (:func:`mjsim.crosscheck.exit_drag_edges`: fitted on its orbit as
  diamonds, pulled through its guide as squares);
* ``widths.png``: how wide the orbit is (ell_max - ell_min over a step's window) at each step of protocol (ii),
  every member of every engine, and the reduced model with the chain's whole measured exit;
* ``ell_t.png``: ell(t) of both engines from the same start at ``protocol_freq``;
* ``eshelby.png``: the chain's measured axial contact force against M^2/(2B) from its own exit moment.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from reduced.io import write_text_atomic
from reduced.sweep import LOSS_OUTCOMES, STEP_WINDOW_PERIODS


def damper_note(rule_damper: str) -> str:
    """The reports' sentence on the tip dampers: the chain's (its rows run under 'paper') and the rules'."""
    return ("Tip dampers, c = 2ζ·sqrt(3 m_c B / ℓ³): the chain's has m_c = m_L + γL (its rows run under `paper`); "
            + ("every rule's the same (`rule_damper = 'paper'`), so the rules differ from the chain only in inertia "
               "and weight." if rule_damper == "paper" else
               "each rule's has its own lateral mass (`rule_damper = 'rule'`: m_L + 33/140 γℓ under `rayleigh` and "
               "`elastica`, m_L under `none`), less damping than the chain's, which alone moves their lower edges "
               "(`benchmarks/bench_lower_edge_cause.txt`)."))

__all__ = ["write_report"]

#: The widths' entry of the reduced model with the whole exit measured on the chain.
WHOLE_EXIT = "reduced, whole exit measured on the chain"

_COLORS = {WHOLE_EXIT: "tab:cyan", "reduced": "tab:blue", "mujoco": "tab:red", "paper": "tab:blue", "rayleigh": "tab:green",
           "elastica": "tab:brown", "none": "tab:purple", "reduced_detent": "tab:orange"}


def _fmt(v, spec=".4f", none="–"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return none
    return format(v, spec)


def _rows(outcomes: dict, prefix: str) -> list:
    return [(k, o.value["row"]) for k, o in outcomes.items()
            if k.startswith(prefix) and o.status == "done" and o.value and "row" in o.value]


def write_report(cfg, out: Path, outcomes: dict, starts: dict, missing=None) -> dict:
    """Write figures and ``report.md`` in ``out``; return the summary that goes to ``crosscheck.json``.
    ``missing``: keys of tasks not yet finished (listed in the report)."""
    from .crosscheck import (_edges, _fkey, best_fit_delta_mass, branch_ends, damping_corrected_edges, edge_shifts, error_budget,
                             exit_drag_edges, loss_lengths, orbit_widths, stability, width_summary)

    out = Path(out)
    light = {}
    for f in cfg.height_freqs:
        row = {"freq": f, "start": starts.get(_fkey(f))}
        for eng in ("reduced", "mujoco"):
            o = outcomes.get(f"light-height-{eng}-{_fkey(f)}")
            row[eng] = o.value["row"] if o is not None and o.status == "done" else None
        r, m = row["reduced"], row["mujoco"]
        if r and m and r.get("ell_mean") and m.get("ell_mean"):
            row["ell_mean_rel_diff"] = m["ell_mean"] / r["ell_mean"] - 1.0
        light[_fkey(f)] = row
    edges_light = _edges(outcomes, "light-")
    budget = error_budget(cfg, outcomes)
    audits = sorted((o.value["row"] for k, o in outcomes.items()
                     if k.startswith("light-audit") and o.status == "done"), key=lambda r: r["freq"])
    corrected = damping_corrected_edges(cfg, outcomes)
    stab = stability(cfg, outcomes)
    exit_drag = exit_drag_edges(cfg, outcomes)
    widths = {d: {who: {"summary": width_summary(ms), "members": ms} for who, ms in ws.items()}
              for d, ws in orbit_widths(outcomes, "light-").items()}
    # what the figure and the table show: the stored members and the reduced model with the whole measured exit
    shown = {d: dict(ws) for d, ws in widths.items()}
    whole = next((r for r in (exit_drag or {}).get("rows", []) if r.get("members")), None)   # pulled drag first
    for d, ms in (whole["widths"] if whole else {}).items():
        shown.setdefault(d, {})[WHOLE_EXIT] = {"summary": width_summary(ms), "members": ms}
    real = {}
    real_edges = _edges(outcomes, "real-") if cfg.real_rod else {}
    cont = {k: o.value["row"] for k, o in outcomes.items()
            if k.startswith("real-continuation") and o.status == "done" and o.value}
    if cfg.real_rod:
        for f in cfg.real_freqs:
            o = outcomes.get(f"real-height-mujoco-{_fkey(f)}")
            row = {"freq": f, "mujoco": o.value["row"] if o is not None and o.status == "done" else None}
            for rule in cfg.lumpings:
                o = outcomes.get(f"real-height-reduced-{rule}-{_fkey(f)}")
                row[rule] = o.value["row"] if o is not None and o.status == "done" else None
            mj = row["mujoco"]
            if mj and mj.get("ell_mean"):
                for rule in cfg.lumpings:
                    rr = row[rule]
                    if rr and rr.get("ell_mean"):
                        row[f"{rule}_rel_error"] = rr["ell_mean"] / mj["ell_mean"] - 1.0
                row["best_fit_delta_mass"] = best_fit_delta_mass(cfg, f, mj["ell_mean"])
            real[_fkey(f)] = row
    summary = {"config": cfg.record(), "quick": cfg.quick, "light_rod": {"heights": light, "edges": edges_light,
               "error_budget": budget, "dissipation": audits, "damping_corrected_reduced_edges": corrected,
               "stability": stab, "exit_drag": exit_drag, "widths": widths}, "real_rod": {"heights": real, "edges": real_edges,
                                                     "edge_shifts": edge_shifts(edges_light, real_edges),
                                                     "loss_lengths": {"light": loss_lengths(outcomes, "light-"),
                                                                      "real": loss_lengths(outcomes, "real-")},
                                                     "mass_continuation": cont},
               # the orbit's branch end costs ~10 s per system: left out of --quick's budget
               "branch_ends": None if cfg.quick else branch_ends(cfg)}
    if missing:
        summary["missing_tasks"] = list(missing)
    figs = _figures(cfg, out, outcomes, light, real, edges_light, real_edges, exit_drag, shown)
    summary["figures"] = [str(f.name) for f in figs]
    write_text_atomic(out / "report.md", _markdown(cfg, summary, shown))
    return summary


# ---------------------------------------------------------------------------------------------------

def _figures(cfg, out, outcomes, light, real, edges_light, real_edges, exit_drag=None, widths=None) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from reduced.asymptotics import asymptotics
    from .crosscheck import _fkey

    figs = []
    # heights
    ncol = 2 if real else 1
    fig, axes = plt.subplots(1, ncol, figsize=(6.2 * ncol, 4.4), squeeze=False)
    panels = [("light rod (m_L = %.0f g, γL = %.0f g)" % (cfg.light_tip_mass * 1e3, cfg.light_rod_mass * 1e3),
               light, ("reduced", "mujoco"), cfg.light_params())]
    if real:
        panels.append((f"real rod ({cfg.real_system})", real, ("mujoco",) + tuple(cfg.lumpings), cfg.real_params()))
    for ax, (title, table, who, p) in zip(axes[0], panels):
        fgrid = np.linspace(min(min(cfg.height_freqs), min(cfg.real_freqs)) * 0.9,
                            max(max(cfg.height_freqs), max(cfg.real_freqs)) * 1.05, 200)
        lp, lm, lc = [], [], []
        for f in fgrid:
            try:
                a = asymptotics(p.mass, p.bending_stiffness, f, p.u_amp, p.weight_gravity)
                lp.append(a.ell_m_plus); lm.append(a.ell_m_minus); lc.append(a.ell_c)
            except Exception:
                lp.append(np.nan); lm.append(np.nan); lc.append(np.nan)
        ax.plot(fgrid, lm, "k--", lw=0.8, label="ℓ_m⁻ (asymptotic)")
        ax.plot(fgrid, lp, "k:", lw=0.8, label="ℓ_m⁺")
        ax.plot(fgrid, lc, color="0.6", lw=0.8, label="ℓ_c")
        for j, w in enumerate(who):
            xs, ys, lo, hi = [], [], [], []
            for row in table.values():
                r = row.get(w)
                if r and r.get("ell_mean") is not None:
                    xs.append(row["freq"] + 0.015 * (j - (len(who) - 1) / 2)); ys.append(r["ell_mean"])
                    lo.append(r["ell_mean"] - r["ell_min"]); hi.append(r["ell_max"] - r["ell_mean"])
            lab = w if w in ("reduced", "mujoco") else f"reduced, {w} lumping"
            ax.errorbar(xs, ys, yerr=[lo, hi], fmt="o", ms=4, capsize=3, color=_COLORS.get(w, None), label=lab)
        ax.set_xlabel("f̄ [Hz]"); ax.set_ylabel("ℓ [m]"); ax.set_title(title, fontsize=10)
        ax.set_ylim(0.2, 0.8); ax.grid(alpha=0.3); ax.legend(fontsize=7)
    fig.tight_layout(); f = out / "heights.png"; fig.savefig(f, dpi=120); plt.close(fig); figs.append(f)

    # edges
    fig, ax = plt.subplots(figsize=(7, 3.6))
    groups = [("light", edges_light), ("real", real_edges)] if real_edges else [("light", edges_light)]
    y, labels = 0, []
    for name, ed in groups:
        for direction in ("down", "up"):
            for who, dist in sorted(ed.get(direction, {}).items()):
                vals = [v for v in dist["values"] if v is not None]
                ax.plot(vals, [y] * len(vals), "o", color=_COLORS.get(who.split("-")[-1], "k"), alpha=0.6)
                if dist["median"] is not None:
                    ax.plot([dist["median"]] * 2, [y - 0.3, y + 0.3], "k-", lw=2)
                labels.append(f"{name} {direction}: {who}")
                y += 1
            if name == "light" and exit_drag:
                for r in exit_drag["rows"]:
                    if r["source"] != "mujoco" or r.get(direction) is None:
                        continue
                    if r.get("members"):        # the whole exit: every member, and their median
                        vals = [v for v in r[f"{direction}_values"] if v is not None]
                        ax.plot(vals, [y] * len(vals), "*", color="tab:cyan", ms=8, alpha=0.7)
                        ax.plot([r[direction]] * 2, [y - 0.3, y + 0.3], "k-", lw=2)
                        drag = r["model"].split(", fitted ripple")[0].replace("flare + ", "")
                        label = f"reduced, the whole exit measured on the chain ({drag})"
                    else:
                        pulled = "pulled" in r["model"]
                        ax.plot([r[direction]], [y], "s" if pulled else "D",
                                color="tab:purple" if pulled else "tab:olive", ms=6)
                        label = f"reduced, {r['model']} (measured on the chain)"
                    labels.append(f"light {direction}: {label}")
                    y += 1
    ax.set_yticks(range(len(labels))); ax.set_yticklabels(labels, fontsize=7)
    ax.set_xlabel("f_cr: frequency in force at injection [Hz]")
    ax.set_title("island edges, protocol (ii)\nmembers (dots), median (bar)", fontsize=9)
    ax.grid(alpha=0.3, axis="x"); fig.tight_layout()
    f = out / "edges.png"; fig.savefig(f, dpi=120, bbox_inches="tight"); plt.close(fig); figs.append(f)

    if widths:
        figs.append(_widths_figure(plt, cfg, out, widths))

    # ell(t) and the emergent force at protocol_freq
    key = _fkey(cfg.protocol_freq)
    mj, rd = outcomes.get(f"light-height-mujoco-{key}"), outcomes.get(f"light-height-reduced-{key}")
    if mj is not None and rd is not None and mj.status == "done" and rd.status == "done":
        fig, ax = plt.subplots(figsize=(7.5, 3.4))
        for o, name in ((rd, "reduced"), (mj, "mujoco")):
            s = o.value["series"]
            ax.plot(s["t"], s["ell"], lw=0.7, color=_COLORS[name], label=name)
        ax.set_xlabel("t [s]"); ax.set_ylabel("ℓ [m]"); ax.grid(alpha=0.3); ax.legend(fontsize=8)
        ax.set_title(f"light rod at {cfg.protocol_freq} Hz, both from the same reduced-orbit state", fontsize=10)
        fig.tight_layout(); f = out / "ell_t.png"; fig.savefig(f, dpi=120); plt.close(fig); figs.append(f)
        s = mj.value["series"]
        if "axial_contact_force" in s and "eshelby_from_moment" in s:
            fig, ax = plt.subplots(figsize=(4.6, 4.2))
            a = np.asarray(s["axial_contact_force"], float)
            e = np.asarray(s["eshelby_from_moment"], float)
            ax.plot(e, a, ".", ms=1.5, alpha=0.4, color="tab:red")
            hi = float(np.nanpercentile(np.r_[a, e], 99.5))
            ax.plot([0, hi], [0, hi], "k-", lw=0.8, label="measured = M²/(2B)")
            ax.set_xlim(0, hi); ax.set_ylim(min(0, float(np.nanmin(a))), hi)
            ax.set_xlabel("M²/(2B) from the chain's exit moment [N]")
            ax.set_ylabel("axial guide contact force [N]")
            ax.set_title(f"emergent configurational force, {cfg.protocol_freq} Hz\nmeans {np.nanmean(a):.3f} vs "
                         f"{np.nanmean(e):.3f} N", fontsize=9)
            ax.legend(fontsize=7); ax.grid(alpha=0.3); fig.tight_layout()
            f = out / "eshelby.png"; fig.savefig(f, dpi=120); plt.close(fig); figs.append(f)
    return figs


def _widths_figure(plt, cfg, out, widths: dict) -> Path:
    """Each protocol member's width against the frequency in force, one panel per direction; a cross where
    the run lost the rod (at the last sustained step's width)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.0), squeeze=False)
    for ax, direction in zip(axes[0], ("down", "up")):
        for who, d in sorted(widths.get(direction, {}).items()):
            color = _COLORS.get(who.split("-")[-1], "k")
            for j, m in enumerate(d["members"]):
                if not m["width"]:
                    continue
                w = 1e3 * np.asarray(m["width"])
                ax.plot(m["freq"], w, "-", lw=1.0, color=color, alpha=0.7, label=who if j == 0 else None)
                if m["end"] in LOSS_OUTCOMES:
                    ax.plot([m["freq"][-1]], [w[-1]], "x", color=color, ms=7)
        ax.set_yscale("log"); ax.set_xlabel("f̄ in force [Hz]"); ax.set_ylabel("ℓ_max − ℓ_min over the step [mm]")
        ax.set_title(f"protocol (ii) {direction} from {cfg.protocol_freq:g} Hz: how wide the orbit is\n"
                     "(× last sustained step before the loss)", fontsize=9)
        ax.grid(alpha=0.3, which="both"); ax.legend(fontsize=7)
    fig.tight_layout()
    f = out / "widths.png"; fig.savefig(f, dpi=120); plt.close(fig)
    return f


def _widths_section(L: list, widths: dict) -> None:
    """How wide each engine's orbit is in the protocol's hold and at its last sustained step."""
    if not widths:
        return
    L.append("### How wide the orbit grows before the loss\n")
    L.append(f"Width = ℓ_max − ℓ_min over the last {STEP_WINDOW_PERIODS} periods of a protocol step "
             "(`mjsim.crosscheck.orbit_widths`). A periodic orbit's width is its 2f axial swing; anything wider is "
             "the slow modulation of a torus. Medians (min–max): the hold's over every member, the last sustained "
             "step's over the members that lost the rod; `widths.png` shows every step.\n")
    L.append("| direction | engine | members lost | width in the hold [mm] | width at the last step before the loss [mm] | "
             "that step's f̄ [Hz] |")
    L.append("|---|---|---|---|---|---|")
    rows = [(d, who, v["summary"]) for d in ("down", "up") for who, v in sorted(widths.get(d, {}).items())]
    mm = lambda d: (f"{1e3 * d['median']:.0f} ({1e3 * d['min']:.0f}–{1e3 * d['max']:.0f})"  # noqa: E731
                    if d["median"] is not None else "–")
    for d, who, su in rows:
        lf = su["last_freq"]
        apart = [f"+{n} {what}" for n, what in ((su["censored"], "sustained to the limit"),
                                                 (su["diverged"], "diverged")) if n]
        members = f"{su['last']['n']}" + (f" ({'; '.join(apart)})" if apart else "")
        L.append(f"| {d} | {who} | {members} | {mm(su['hold'])} | {mm(su['last'])} | "
                 f"{_fmt(lf['median'], '.2f')} ({_fmt(lf['min'], '.2f')}–{_fmt(lf['max'], '.2f')}) |")
    L.append("")


def _edge_table(L: list, edges: dict, who_title: str) -> None:
    """Protocol-(ii) edges as a table: one row per direction and engine (or rule)."""
    L.append(f"| direction | {who_title} | members | median f_cr [Hz] | min–max [Hz] | values |")
    L.append("|---|---|---|---|---|---|")
    for direction in ("down", "up"):
        for who, d in sorted(edges.get(direction, {}).items()):
            extra = []
            if d.get("censored"):
                extra.append(f"+{d['censored']} sustained to the limit")
            failed = d.get("diverged") or []
            if failed:
                extra.append(f"+{len(failed)} diverged, not counted")
            note = f" ({'; '.join(extra)})" if extra else ""
            values = [_fmt(v, '.2f') for v in d["values"] if v is not None]
            values += [f"diverged at {_fmt(v, '.2f')}" for v in failed]
            L.append(f"| {direction} | {who} | {d['n']}{note} | {_fmt(d['median'], '.2f')} | {_fmt(d['min'], '.2f')}–"
                     f"{_fmt(d['max'], '.2f')} | {', '.join(values) or '–'} |")
    L.append("")


def _exit_drag_section(L: list, xd, edges: dict) -> None:
    """The reduced model with the exit measured on the chain (fitted on its orbit, and pulled through its
    guide), beside the chain's edges."""
    if not xd:
        return
    L.append("### What the chain's exit adds: the reduced model with the exit measured on the chain\n")
    if xd["fits"]:
        L.append(f"The axial force each engine's tip feels beyond the reduced model's (with the flare) is fitted on "
                 f"{xd['fit_seconds']:g} s of its own run at {xd['fit_freq']:g} Hz from the ringdown's start "
                 "(`reduced.detent.fit_exit_force`): a smooth part, a cell ripple and a drag −(d₀ + d₂θ_L²)ℓ'. "
                 "The reduced model with the flare and that fitted exit then runs the same protocols; nothing in it "
                 "is fitted to an edge. The fit on the reduced model's own run is the null control: its drag should "
                 "be ~0. One fit is one sample of a quasi-periodic trajectory: on the 5 mm chain, fits from starts 1 nm "
                 "apart scatter by 20-50 % in d₀, well beyond the quoted standard error "
                 "(`benchmarks/bench_exit_drag_freq.txt`).\n")
        L.append("| fitted on | drag d₀ [N s/m] | d₂ [N s/(m rad²)] | ripple / M²/(2B), upper quartile | residual rms [N] |")
        L.append("|---|---|---|---|---|")
        for eng, f in xd["fits"].items():
            L.append(f"| {eng} | {f['drag']:.4f} ± {f['drag_error']:.4f} | {f['drag_theta2']:+.3f} ± "
                     f"{f['drag_theta2_error']:.3f} | {f['amplitude'][-1]:.4f} | {f['residual_rms']:.4f} |")
        L.append("")
    if xd.get("pulls"):
        L.append(f"The chain's sliding drag measured without an orbit (`mjsim.pull`): the bent light rod, drive and "
                 f"gravity off, under a dead tip load, is pulled out of the guide and back in at "
                 f"{xd['pull_speed']:g} m/s through whole cells; the difference of the guide's axial force between "
                 "the two directions (the static force P sin θ_L taken out sample by sample) over twice the speed "
                 "is the drag. The reduced model takes the points as they are, a table linear in θ_L within a "
                 "length and in ℓ between lengths, held at its ends (`reduced.detent.Detent.drag_table`): at the default "
                 "numerics the drag falls to a minimum near θ_L = 0.45 rad and rises beyond, which no d₀ + d₂θ_L² "
                 "follows (`benchmarks/bench_drag_table.txt`).\n")
        L.append("| ℓ [m] | (θ_L [rad], drag ± its standard error from the window's cells [N s/m]) |")
        L.append("|---|---|")
        for ell, pd in xd["pulls"].items():
            errs = pd.get("errors") or [None] * len(pd["points"])
            pts = ", ".join(f"({t:.3f}, {d:.4f}" + (f" ± {e:.4f})" if e is not None else ")")
                            for (t, d), e in sorted(zip(pd["points"], errs), key=lambda q: q[0][0]))
            L.append(f"| {ell} | {pts} |")
        L.append("")
    L.append("| reduced model | exit measured on | down f_cr [Hz] | up f_cr [Hz] | Neimark-Sacker [Hz] |")
    L.append("|---|---|---|---|---|")
    for r in xd["rows"]:
        src = "–" if r["model"] == "flare alone" else r["source"]
        ns = _fmt(r.get("neimark_sacker"), ".2f") if r.get("neimark_sacker") is not None else r.get("scan", "–")
        def cell(direction):
            c = f"{_fmt(r[direction], '.2f')} ({r[direction + '_outcome']})"
            if r.get("members"):        # the median, then every member's f_cr
                c += ": " + ", ".join(_fmt(v, ".2f") for v in r[f"{direction}_values"])
            return c
        L.append(f"| {r['model']} | {src} | {cell('down')} | {cell('up')} | {ns} |")
    L.append("")
    for direction in ("down", "up"):
        dm = edges.get(direction, {}).get("mujoco")
        if not (dm and dm["median"] is not None):
            continue
        for r in xd["rows"]:
            if r["source"] != "mujoco" or "fitted drag and ripple" in r["model"] or r[direction] is None:
                continue
            v = r[direction]
            at = f"a median {v:.2f} Hz over {r['members']} members" if r.get("members") else f"{v:.2f} Hz"
            L.append(f"* {direction}: the reduced model with the {r['model'].replace('flare + ', 'flare and the ')} "
                     f"loses the rod at {at} ({r[direction + '_outcome']}) against the chain's median "
                     f"{dm['median']:.2f} Hz ({v - dm['median']:+.2f} Hz, "
                     f"{'within' if abs(v - dm['median']) <= 0.1 + 1e-9 else 'outside'} 0.1 Hz).")
    L.append("")


def _markdown(cfg, s: dict, widths: dict) -> str:
    """``report.md`` from the summary ``s``; ``widths`` as :func:`_widths_section` shows them."""
    L = []
    L.append("# Cross-check: MuJoCo chain against the reduced model\n")
    if cfg.quick:
        L.append("**Quick run** (`--quick`): fewer frequencies, short runs, protocol steps of "
                 f"{cfg.freq_step} Hz every {cfg.step_seconds} s after a {cfg.hold_seconds} s hold, "
                 f"{cfg.ensemble} MuJoCo members. **Its thresholds are not converged** and not the paper's protocol; "
                 "run without `--quick` for those.\n")
    L.append(f"Numerics: MuJoCo {cfg.numerics()}; "
             f"reduced model RK4, 100 steps per period. Drive ū = {cfg.u_amp * 1e3:g} mm, ζ = {cfg.zeta}. "
             f"Protocol (ii): {cfg.freq_step} Hz every {cfg.step_seconds} s after a {cfg.hold_seconds} s hold "
             f"from {cfg.protocol_freq} Hz; "
             + (f"MuJoCo members start {1e-9:g} m apart at the tip.\n" if cfg.ensemble_over == "start" else
                f"the light rod's MuJoCo members have their hinges shifted j/{cfg.ensemble} of the exit's cell "
                "(hinge phase), from the same start.\n"))
    lr = s["light_rod"]
    L.append(f"## Light rod (m_L = {cfg.light_tip_mass * 1e3:g} g, γL = {cfg.light_rod_mass * 1e3:g} g)\n")
    L.append(f"Both engines start from the same reduced-model state at each frequency; statistics over the last "
             f"{cfg.average_periods} periods of {cfg.height_seconds} s.\n")
    L.append("| f̄ [Hz] | start | reduced ℓ_mean [m] (range) | regime | MuJoCo ℓ_mean [m] (range) | regime | MuJoCo − reduced |")
    L.append("|---|---|---|---|---|---|---|")
    for row in lr["heights"].values():
        r, m = row.get("reduced") or {}, row.get("mujoco") or {}
        def cell(x):
            if not x:
                return "–", "–"
            if x.get("ell_mean") is None:
                return f"{x['outcome']} at {_fmt(x.get('t_event'), '.1f')} s", x.get("regime", "–")
            return (f"{x['ell_mean']:.4f} ({x['ell_min']:.4f}–{x['ell_max']:.4f})", x.get("regime", "–"))
        rc, rr = cell(r); mc, mr = cell(m)
        d = row.get("ell_mean_rel_diff")
        L.append(f"| {row['freq']:.2f} | {row['start']} | {rc} | {rr} | {mc} | {mr} | {_fmt(d * 100 if d is not None else None, '+.2f')} % |")
    L.append("")
    L.append("### Island edges, protocol (ii)\n")
    L.append("f_cr is the frequency in force when the rod was injected (or ejected); median and range over the members "
             "that lost it (a member still sustained at the protocol's last frequency is counted apart).\n")
    _edge_table(L, lr["edges"], "engine")
    ed = lr["edges"]
    for direction in ("down", "up"):
        dm, dr = ed.get(direction, {}).get("mujoco"), ed.get(direction, {}).get("reduced")
        dd = ed.get(direction, {}).get("reduced_detent")
        if dm and dr and dm["median"] is not None and dr["median"] is not None:
            L.append(f"* {direction}: MuJoCo median {dm['median']:.2f} Hz against the reduced model's "
                     f"{dr['median']:.2f} Hz: {dm['median'] - dr['median']:+.2f} Hz "
                     f"({'within' if abs(dm['median'] - dr['median']) <= 0.1 + 1e-9 else 'outside'} the 0.1 Hz acceptance)"
                     + (f"; the reduced model with the chain's measured cell detent (`reduced_detent`, "
                        f"{dd['n']} hinge phases): median {dd['median']:.2f} Hz ({dm['median'] - dd['median']:+.2f} Hz "
                        "from the chain)." if dd and dd["median"] is not None else "."))
    L.append("")
    L.append("`reduced_detent` is the reduced model with the axial force M²/(2B) modulated with the chain's cell "
             "period ds and its measured static peak-to-peak detent (`reduced.detent`, from `sleeve eshelby`; "
             "not fitted to any edge), over hinge phases ψ = 2πk/K.\n")
    _exit_drag_section(L, lr.get("exit_drag"), ed)
    _widths_section(L, widths)
    st = lr.get("stability") or {}
    if st:
        L.append("### Stability of the sustained orbit (what sets the upper edge)\n")
        ns = st.get("neimark_sacker_reduced")
        L.append("The reduced model's periodic orbit loses stability going up where its modulation pair of Floquet "
                 "multipliers (the slow beat of the lateral oscillation against the drive) leaves the unit circle, a "
                 "Neimark-Sacker bifurcation (`reduced.floquet`, Newton on the period map): "
                 f"**{_fmt(ns, '.2f')} Hz** here (scan step {st['scan_step']:g} Hz). Past it the motion is "
                 "quasi-periodic and the protocol loses the rod once the torus has grown. A ringdown (both engines "
                 "from the reduced orbit with y_tip + 3 mm, ell once per period, two damped rotations fitted; on "
                 "the reduced engine it returns the Newton multipliers) measures the same modulus on the chain: "
                 "above 1, the chain's orbit does not attract. The chain's exit has a cell ripple, and with it "
                 "the orbit's stability depends on where the orbit sits in the exit's lattice as well as on f̄ "
                 "(`benchmarks/bench_ripple_slow_mode.txt`, `bench_mesh_slow_mode.txt`), so one ringdown is one "
                 "lattice phase's modulus, not a Neimark-Sacker point of the chain.\n")
        if st.get("ringdowns"):
            L.append("| f̄ [Hz] | engine | modulation \\|μ\\| | ν | reduced \\|μ\\| | reduced ν | fit rms [mm] | outcome |")
            L.append("|---|---|---|---|---|---|---|---|")
            for r in st["ringdowns"]:
                if "modulation_modulus" not in r:
                    L.append(f"| {r['freq']:.2f} | {r['engine']} | – | – | – | – | – | {r['outcome']} |")
                    continue
                L.append(f"| {r['freq']:.2f} | {r['engine']} | {r['modulation_modulus']:.4f} | "
                         f"{r['modulation_rotation']:.4f} | {_fmt(r.get('reduced_modulation_modulus'), '.4f')} | "
                         f"{_fmt(r.get('reduced_modulation_rotation'), '.4f')} | {r['fit_rms'] * 1e3:.2f} | "
                         f"{r['outcome']} |")
            L.append("")
    if lr.get("dissipation"):
        L.append("### Where the chain's energy goes (dissipation audit)\n")
        L.append("Over whole periods of the sustained state: work of the sleeve on the rod + work of the tip damper = "
                 "change of the rod's energy + D, D being what the reduced model does not dissipate (contact damping, "
                 "the integrator). ζ_extra = ζ·D/|W_damper| is the extra tip damping that would dissipate as much; "
                 "ζ_num = π f̄ h the integrator's free-decay damping; *contacts* is the guide contacts' own dissipation over the "
                 "same steps (their force on the relative motion), so that D − contacts is the integrator's.\n")
        L.append("| f̄ [Hz] | periods | W_sleeve [J] | W_damper [J] | ΔE_rod [J] | D [J] | contacts [J] | ζ_extra | ζ_num | ζ_extra − ζ_num |")
        L.append("|---|---|---|---|---|---|---|---|---|---|")
        for a in lr["dissipation"]:
            if "zeta_extra" not in a:
                L.append(f"| {a['freq']:.2f} | – | {a.get('error')} | | | | | | | |")
                continue
            L.append(f"| {a['freq']:.2f} | {a['periods']} | {a['work_sleeve']:.4f} | {a['work_damper']:.4f} | "
                     f"{a['delta_energy']:+.4f} | {a['dissipated']:.4f} | {_fmt(a.get('contacts'), '.5f')} | "
                     f"{a['zeta_extra']:.5f} | "
                     f"{a['zeta_numerical']:.5f} | {a['zeta_contacts']:+.5f} |")
        c = lr.get("damping_corrected_reduced_edges")
        if c:
            L.append(f"\nThe reduced model with ζ + {c['zeta_extra']:.5f} (the audit at {c['audit_freq']} Hz) loses the "
                     f"rod at {_fmt(c['down'], '.2f')} Hz going down and {_fmt(c['up'], '.2f')} Hz going up.")
        L.append("")
    if lr["error_budget"]:
        L.append("### Error budget of the light-rod height residual\n")
        L.append("Terms [mm], each measured: *geometry*, the chain's ℓ minus the length the reduced model's "
                 "configurational family gives the chain's own tip positions (arc length spent on the flare or in a "
                 "shape other than the configurational one); *damping*, the reduced model rerun with ζ + ζ_num, "
                 "ζ_num = π f̄ h (the discrete integrator's damping, measured by free decay in "
                 "`benchmarks/bench_validation.txt`); *rod inertia*, the reduced model under `rayleigh` for the 2 g "
                 "rod; *flare*, the reduced model with the rod wrapping the guide's flare (`reduced.flare`: where "
                 "the exit curvature exceeds 1/R_f the free part leaves the flare higher up, tilted); *ds*, the "
                 "chain at its grid N against 2N, every segment halved (where run). The terms are run one at a time and added. *exit* is the mean height of the highest loaded "
                 "guide contact above the flare vertex (reported, not a term: a rod on a curved flare leaves it "
                 "tilted, so its free length is not ℓ − exit), and ℓ − exit is the length from that contact.\n")
        L.append("| f̄ [Hz] | MuJoCo − reduced | geometry | damping | rod inertia | flare | ds | unexplained | unexplained [%] | exit | ℓ from exit contact [m] |")
        L.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for b in lr["error_budget"]:
            mm = lambda v: _fmt(None if v is None else v * 1e3, "+.2f")  # noqa: E731
            L.append(f"| {b['freq']:.2f} | {mm(b['residual'])} | {mm(b['term_geometry'])} | {mm(b['term_damping'])} | "
                     f"{mm(b['term_rod_inertia'])} | {mm(b.get('term_flare'))} | {mm(b['term_ds'])} | "
                     f"{mm(b['unexplained'])} | "
                     f"{_fmt(b['unexplained_rel'] * 100, '+.2f')} | {mm(b['exit_height_mean'])} | "
                     f"{_fmt(b['ell_mujoco_from_effective_exit'])} |")
        L.append("")
    if cfg.real_rod:
        rr = s["real_rod"]
        L.append(f"## Real rod ({cfg.real_system})\n")
        cont = rr["mass_continuation"]
        if cont:
            ok = sum(1 for c in cont.values() if c.get("ok"))
            L.append(f"Mass continuation (light rod → {cfg.real_params().rod_mass * 1e3:g} g of rod, steps ≤ "
                     f"{cfg.mass_step * 1e3:g} g, {cfg.mass_settle_seconds} s each, halved on a loss): **{ok} of "
                     f"{len(cont)}** perturbed members reached the real rod.\n")
            for k, c in sorted(cont.items()):
                L.append(f"* {k}: {'reached' if c.get('ok') else 'failed'}; {c.get('steps')} steps, "
                         f"{c.get('retries', '–')} retried; {c.get('reason')}")
            L.append("")
        L.append("| f̄ [Hz] | MuJoCo ℓ_mean [m] (range) | " + " | ".join(f"reduced `{r}` [m] (error)" for r in cfg.lumpings)
                 + " | best-fit uniform Δm [g] |")
        L.append("|---|---|" + "---|" * len(cfg.lumpings) + "---|")
        for row in rr["heights"].values():
            m = row.get("mujoco") or {}
            mc = (f"{m['ell_mean']:.4f} ({m['ell_min']:.4f}–{m['ell_max']:.4f})" if m.get("ell_mean") is not None
                  else (f"{m.get('outcome')} at {_fmt(m.get('t_event'), '.1f')} s" if m else "–"))
            cells = []
            for rule in cfg.lumpings:
                x = row.get(rule) or {}
                e = row.get(f"{rule}_rel_error")
                cells.append(f"{_fmt(x.get('ell_mean'))} ({_fmt(None if e is None else e * 100, '+.1f')} %)"
                             if x.get("ell_mean") is not None else (x.get("outcome", "–") if x else "–"))
            bf = row.get("best_fit_delta_mass")
            L.append(f"| {row['freq']:.2f} | {mc} | " + " | ".join(cells) + f" | {_fmt(None if bf is None else bf * 1e3, '.1f')} |")
        L.append("")
        if rr["edges"]:
            _edge_table(L, rr["edges"], "engine / rule")
            L.append(damper_note(cfg.rule_damper) + "\n")
        if rr.get("edge_shifts"):
            rp = cfg.real_params()
            L.append(f"Edge shifts from the light rod ({cfg.light_tip_mass * 1e3:g} g at the tip + "
                     f"{cfg.light_rod_mass * 1e3:g} g of rod; the real rod: {rp.tip_mass * 1e3:g} g + "
                     f"{rp.rod_mass * 1e3:g} g): each engine against itself, so the engines' common difference "
                     "cancels. Where the two totals are close, what is left is what distributing the rod's "
                     "mass does. The chain's shift is of the member medians, with the "
                     "widest spread the members allow; each rule's is its real-rod edge minus the reduced "
                     "model's light-rod edge.\n")
            L.append("| direction | engine / rule | shift [Hz] | rule − chain [Hz] |")
            L.append("|---|---|---|---|")
            for direction, row in rr["edge_shifts"].items():
                ch = row.get("mujoco")
                for who, d in sorted(row.items(), key=lambda kv: (kv[0] != "mujoco", kv[0])):
                    if who == "mujoco":
                        L.append(f"| {direction} | mujoco | {d['shift']:+.3f} ({d['min']:+.2f} to {d['max']:+.2f}) | |")
                    else:
                        L.append(f"| {direction} | {who} | {d['shift']:+.3f} | "
                                 f"{'–' if ch is None else format(d['shift'] - ch['shift'], '+.3f')} |")
            L.append("")
        ll = rr.get("loss_lengths") or {}
        if ll.get("real"):
            L.append("The length each protocol-down run reached before the loss (its longest step mean), light "
                     "rod and real rod: where an engine loses the rod at a length rather than at a frequency, a "
                     "rule with the right height but the wrong loss length still misses the edge.\n")
            L.append("| direction | rod | engine / rule | members | median ℓ [m] | min–max [m] |")
            L.append("|---|---|---|---|---|---|")
            for direction in ("down",):
                for rod in ("light", "real"):
                    for who, d in sorted(ll.get(rod, {}).get(direction, {}).items()):
                        L.append(f"| {direction} | {rod} | {who} | {d['n']} | {_fmt(d['median'], '.3f')} | "
                                 f"{_fmt(d['min'], '.3f')}–{_fmt(d['max'], '.3f')} |")
            L.append("")
    _branch_end_section(L, s)
    missing = s.get("missing_tasks")
    if missing:
        L.append(f"## Not yet run\n\nThis report was written from a partial store (`--report-only`): {len(missing)} "
                 "task(s) had not finished, and the tables above leave them out: " + ", ".join(f"`{k}`" for k in missing)
                 + ". Run the same command without `--report-only` to complete them.\n")
    L.append("## Figures\n")
    for f in s.get("figures", []):
        L.append(f"![{f}]({f})")
    L.append("")
    return "\n".join(L) + "\n"


def _branch_end_section(L: list, s: dict) -> None:
    """Where the reduced orbit ends going down, beside each engine's protocol-(ii) lower edge."""
    ends = s.get("branch_ends")
    if not ends:
        return
    L.append("## Where the reduced orbit ends going down (the lower edge without the protocol)\n")
    L.append("Going down the sustained orbit lengthens until the tip damper caps the lateral amplification that "
             "the weight needs: the branch ends in a fold (`reduced.floquet.orbit_fold`, Newton continuation from "
             "the protocol's start) that the damped harmonic balance predicts (`reduced.asymptotics.damped_fold`, "
             "HB: ell_fold ~ (3 ū / (4 ζ_eff))^½ (B/W)^¼ reduced by the weight's geometric stiffness; its length "
             "depends on the weight and ζ_eff, not on the inertia). A branch that reaches the rod's end L first "
             "ends there ('rod end'). Protocol (ii) loses the rod above the branch's end because a 0.05 Hz step "
             "from an orbit near the fold is larger than the step that orbit's basin survives; a ramp of the "
             "same rate loses it below the end (`reduced.passage`, `benchmarks/bench_passage.txt`). So the "
             "protocol's lower edge is partly a property of the protocol: of its step size, and of how the "
             "slow mode carries unsettled steps over, which the engines damp differently.\n")
    edges = {"light": s["light_rod"].get("edges", {}).get("down", {}),
             "real": s["real_rod"].get("edges", {}).get("down", {})}
    L.append("| rod | rule | branch end [Hz] | end | ℓ mean / max there [m] | HB fold [Hz], ℓ [m] | "
             "protocol (ii) lost at [Hz] | above the end [Hz] | chain's protocol (ii) median [Hz] |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for rod, rows in ends.items():
        chain = edges[rod].get("mujoco") or {}
        for who, r in rows.items():
            proto = (edges[rod].get(who) or {}).get("median")
            if "error" in r:
                L.append(f"| {rod} | {who} | – | {r['error']} | | | {_fmt(proto, '.2f')} | | |")
                continue
            hb = f"{r['hb_freq']:.3f}, {r['hb_ell']:.3f}" if "hb_freq" in r else "–"
            above = "–" if proto is None else f"{proto - r['freq']:+.2f}"
            L.append(f"| {rod} | {who} | {r['freq']:.3f} | {r['end']} | {r['ell_mean']:.3f} / {r['ell_max']:.3f} | "
                     f"{hb} | {_fmt(proto, '.2f')} | {above} | {_fmt(chain.get('median'), '.3f')} |")
    L.append("")
