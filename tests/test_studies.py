"""The studies `sleeve lumping` and `sleeve inertia` end to end on tiny grids, and their physics pieces:
the reduced model's Delta m fit, the tip's rotary inertia against Euler-Bernoulli theory, the roller sleeve."""
from __future__ import annotations

import csv
import json
import math

import mujoco
import numpy as np
import pytest

from mjsim import validation as v
from mjsim.builder import GuideSettings, ModelSettings, build_model
from mjsim.cli import main
from reduced.fit import best_fit_delta_mass, height_of_delta_mass
from reduced.parameters import ParameterError, get_preset

P = get_preset("exp130")


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SLEEVE_CACHE", str(tmp_path / "cache"))


# ---- the Delta m fit -----------------------------------------------------------------------------

def test_best_fit_delta_mass_recovers_a_known_delta_mass():
    p = P.replace(freq=2.5)
    dm_true = 0.02
    target = height_of_delta_mass(p, dm_true, 8.0, 10)
    dm = best_fit_delta_mass(p, target, duration=8.0, average_periods=10)
    # bisection to |ell - target| < 1e-6 m; d ell / d m ~ ell / (3 m) ~ 1 m/kg, so Delta m within ~1e-5 kg
    assert dm == pytest.approx(dm_true, abs=2e-5)
    assert abs(height_of_delta_mass(p, dm, 8.0, 10) - target) < 1e-6
    assert best_fit_delta_mass(p, 5.0, duration=8.0, average_periods=10) is None   # no Delta m gives a 5 m rod


# ---- the tip's rotary inertia --------------------------------------------------------------------

def test_tip_rotary_inertia_matches_euler_bernoulli_with_tip_inertia():
    """A 50 mm radius of gyration lowers the clamped first frequency by 1.6 %; the chain (N = 80) follows the
    Euler-Bernoulli root with the tip's J = m_L k^2 to 1e-3 (its ds error is 8e-5 with or without J)."""
    k, ell = 0.05, 0.4
    st = ModelSettings(n_segments=80, tip_gyration_radius=k)
    built = build_model(P, st, ell=ell)
    assert built.model.body_inertia[built.tip_body][1] == pytest.approx(P.tip_mass * k ** 2, rel=1e-9)
    ref_j = v.euler_bernoulli_frequency(ell, P.bending_stiffness, P.rod_density, P.tip_mass, P.tip_mass * k ** 2)
    ref_0 = v.euler_bernoulli_frequency(ell, P.bending_stiffness, P.rod_density, P.tip_mass)
    got = v.cantilever_frequency(P, ell, st)["eigen"]
    assert got == pytest.approx(ref_j, rel=1e-3)
    assert abs(got / ref_0 - 1) > 0.01          # the inertia is really there


def test_euler_bernoulli_with_tip_inertia_reduces_to_the_point_mass_and_bare_beam_roots():
    f0 = v.euler_bernoulli_frequency(0.4, P.bending_stiffness, P.rod_density, P.tip_mass, 0.0)
    lam = 1.8751040687
    bare = lam ** 2 * math.sqrt(P.bending_stiffness / (P.rod_density * 0.4 ** 4)) / (2 * math.pi)
    assert v.euler_bernoulli_frequency(0.4, P.bending_stiffness, P.rod_density, 1e-12) == pytest.approx(bare, rel=1e-6)
    # Rayleigh's estimate with J: omega^2 = 3B/ell^3 / (M + 33/140 gamma ell + J (3/(2 ell))^2) for the static shape
    J = P.tip_mass * 0.05 ** 2
    fj = v.euler_bernoulli_frequency(0.4, P.bending_stiffness, P.rod_density, P.tip_mass, J)
    ray = lambda jj: math.sqrt(3 * P.bending_stiffness / 0.4 ** 3 / (P.tip_mass + 33 / 140 * P.rod_density * 0.4
                                                                      + jj * (1.5 / 0.4) ** 2)) / (2 * math.pi)
    assert fj / f0 == pytest.approx(ray(J) / ray(0.0), rel=2e-3)   # Rayleigh's shape error, second order


# ---- the roller sleeve ---------------------------------------------------------------------------

def test_roller_sleeve_geometry_and_contacts():
    g = GuideSettings(sleeve="rollers", roller_radius=0.004, roller_pitch=0.012, roller_count=6)
    built = build_model(P, ModelSettings(collision="capsules", guide=g), ell=0.4)
    m = built.model
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) for i in built.guide_geoms]
    rollers = [n for n in names if n.startswith("guide_roller_")]
    assert len(rollers) == 12 and not any(n.startswith("guide_flare") for n in names)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    top = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "guide_roller_right_0")
    pos = d.geom_xpos[top] - d.site_xpos[built.exit_site]
    # the top pair's equator is the exit, its surface touches a straight rod's face
    assert pos[2] == pytest.approx(0.0, abs=1e-12)
    assert pos[0] - g.roller_radius == pytest.approx(0.5 * P.rod_thickness, abs=1e-12)
    assert len(built.rod_contact_geoms) > 0 and all(
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i).endswith("_capsule") for i in built.rod_contact_geoms)


def test_roller_sleeve_needs_capsule_collision():
    with pytest.raises(ParameterError, match="collision"):
        ModelSettings(guide=GuideSettings(sleeve="rollers"))
    with pytest.raises(ParameterError, match="roller_pitch"):
        GuideSettings(sleeve="rollers", roller_radius=0.01, roller_pitch=0.015)


# ---- the commands on tiny grids --------------------------------------------------------------------

def test_sleeve_lumping_tiny(tmp_path, capsys):
    out = tmp_path / "lumping"
    assert main(["lumping", "--tiny", "--out", str(out), "--jobs", "1", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["execution"]["failed"] == 0
    rows = s["rows"]
    assert len(rows) == 2 and all(r["mujoco_outcome"] == "sustained" for r in rows)
    for r in rows:
        assert set(r["rules"]) == {"none", "paper", "rayleigh"}
        assert all(x["outcome"] == "sustained" for x in r["rules"].values())
    heavy = next(r for r in rows if r["rod_mass"] > 0.003)
    light = next(r for r in rows if r["rod_mass"] < 0.003)
    # the reduced model, deterministic: 4 g more mass, lumped into the tip, shortens the rod
    assert heavy["rules"]["paper"]["ell_mean"] < light["rules"]["paper"]["ell_mean"]
    # the chain's 3 s runs average 4 periods, half its slow beat, whose ell range is +-14 % of the mean
    # (benchmarks/bench_stepping.txt), so only a sanity bound holds: within 15 % of the reduced model. The
    # 4 g difference between the rows (under 1 % in ell) is below what such a window resolves.
    for r in rows:
        assert abs(r["mujoco_ell_mean"] / r["rules"]["none"]["ell_mean"] - 1.0) < 0.15
    # the sampled reduced curve ell(Delta m) falls monotonically, and the bias-corrected fit lies on it
    curve = np.array(heavy["fit_curve"], float)
    assert np.all(np.diff(curve[:, 1]) < 0)
    # the bias-corrected fit inverts that curve where the corrected target lies on it, and is None elsewhere
    target = heavy["mujoco_ell_mean"] / (1.0 + heavy["light_bias"])
    fit = heavy["best_fit_delta_mass_bias_corrected"]
    if curve[:, 1].min() <= target <= curve[:, 1].max():
        assert fit is not None and np.interp(fit, curve[:, 0], curve[:, 1]) == pytest.approx(target, abs=1e-9)
    else:
        assert fit is None
    assert (out / "report.md").read_text().startswith("# `sleeve lumping`")
    assert (out / "heights_vs_rod_mass.png").stat().st_size > 10_000
    with open(out / "results.csv") as fh:
        assert len(list(csv.DictReader(fh))) == len(json.loads((out / "manifest.json").read_text())["tasks"])
    assert json.loads((out / "lumping.json").read_text())["supported_rule"] in ("none", "paper", "rayleigh")


def test_sleeve_inertia_tiny(tmp_path, capsys):
    out = tmp_path / "inertia"
    assert main(["inertia", "--tiny", "--out", str(out), "--jobs", "1", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    by = {(r["factor"], r["label"]): r for r in s["rows"]}
    assert set(by) == {("base", "default"), ("tip_gyration_radius", "20mm"), ("sleeve", "rollers-p12mm"),
                       ("contact_time_constant", "0.0004s")}
    assert all(r["outcome"] == "sustained" for r in s["rows"])
    assert all(r["ell_reduced"] is not None for r in s["rows"])
    assert (out / "sensitivity.png").stat().st_size > 10_000


def test_sleeve_inertia_tiny_edges_run_every_member(tmp_path, capsys):
    """--edges with --edge-members 2 on the base alone: each direction is a distribution over two chain
    members 1 nm apart, with the reduced model's edge beside it, in the report and in edges.png."""
    out = tmp_path / "inertia"
    assert main(["inertia", "--tiny", "--edges", "--edge-members", "2", "--factors", "none", "--out", str(out),
                 "--jobs", "1", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert {(r["factor"], r["label"]) for r in s["rows"]} == {("base", "default")}
    keys = {t["key"] for t in json.loads((out / "manifest.json").read_text())["tasks"]}
    assert {f"edge-{d}-mujoco-base=default-k{j}" for d in ("up", "down") for j in (0, 1)} <= keys
    base, red = s["edges"]["base=default"], s["edges"]["reduced"]
    for d in ("up", "down"):
        assert len(base[d]["cells"]) == 2 and len(red[d]["cells"]) == 1
        assert base[d]["n"] + len(base[d]["beyond"]) == 2     # each member lost or censored
    assert "## Island edges, protocol (ii)" in (out / "report.md").read_text()
    assert (out / "edges.png").stat().st_size > 10_000


def test_inertia_edges_are_member_distributions_shifted_against_the_base():
    """The edge table from stored rows: medians over the members that lost the rod, a member still sustained
    at the protocol's end shown as '> f' and left out of the median, the shift taken between medians."""
    from mjsim.inertia_study import InertiaConfig, _markdown, analyse
    from reduced.execution import TaskOutcome

    cfg = InertiaConfig.tiny(edges=True, edge_members=3, factors=("tip_gyration_radius",))

    def lost(f):
        return {"row": {"outcome": "injected", "freq_critical": f}}

    rows = {"edge-up-mujoco-base=default-k0": lost(2.9), "edge-up-mujoco-base=default-k1": lost(2.8),
            "edge-up-mujoco-base=default-k2": lost(3.0), "edge-up-mujoco-tip_gyration_radius=20mm-k0": lost(3.1),
            "edge-up-mujoco-tip_gyration_radius=20mm-k1": lost(3.2),
            "edge-up-mujoco-tip_gyration_radius=20mm-k2": {"row": {"outcome": "sustained",
                                                                     "last_sustained_value": 4.5}},
            "edge-up-reduced": lost(3.6)}
    outcomes = {k: TaskOutcome(k, "done", v, None, 1, 0.0) for k, v in rows.items()}
    a = analyse(cfg, outcomes)
    up = a["edges"]["tip_gyration_radius=20mm"]["up"]
    assert up["median"] == pytest.approx(3.15) and up["censored"] == 1 and up["cells"][-1] == "> 4.5"
    assert up["beyond"] == [4.5]
    assert a["edges"]["base=default"]["up"]["median"] == pytest.approx(2.9)
    md = _markdown(cfg, {"rows": [], "static": {}, "figures": [], **a})
    line = next(x for x in md.splitlines() if x.startswith("| tip_gyration_radius=20mm |"))
    assert "3.15 (3.1–3.2; 3.1, 3.2, > 4.5)" in line and "+0.250 (apart)" in line
    rows["edge-up-mujoco-tip_gyration_radius=20mm-k1"] = lost(2.85)          # now inside the base's range
    outcomes = {k: TaskOutcome(k, "done", v, None, 1, 0.0) for k, v in rows.items()}
    md = _markdown(cfg, {"rows": [], "static": {}, "figures": [], **analyse(cfg, outcomes)})
    assert "+0.075 (overlap)" in next(x for x in md.splitlines() if x.startswith("| tip_gyration_radius=20mm |"))
    assert next(x for x in md.splitlines() if x.startswith("| reduced |")).split("|")[2].strip() == "3.6"


@pytest.mark.parametrize("argv, needle", [
    (["inertia", "--factors", "tip_gyration_radius,magic"], "--factors"),
    (["inertia", "--edge-members", "2"], "--edge-members"),
    (["inertia", "--edges", "--edge-members", "0"], "--edge-members"),
    (["inertia", "--clearances", "0.5"], "--clearances"),
    (["inertia", "--contact-time-constants", "fast"], "--contact-time-constants"),
    (["lumping", "--freqs", "2,x"], "--freqs"),
    (["lumping", "--u-amps", "0.5", "--freqs", "2"], "--u-amps"),
    (["lumping", "--u-amps", "0.005"], "--freqs"),
    (["lumping", "--rules", "paper,magic"], "--rules"),
    (["lumping", "--mujoco-edges", "0.1,0.2"], "--mujoco-edges"),
    (["lumping", "--n-segments", "3"], "--n-segments"),
    (["inertia", "--tip-gyration-radii", "0.5"], "--tip-gyration-radii"),
    (["inertia", "--roller-pitches", "0.001"], "roller_pitch"),
    (["inertia", "--system", "nope"], "--system"),
    (["critical-curves", "--systems", "nope"], "--system"),
    (["critical-curves", "--rules", "magic"], "--rules"),
    (["critical-curves", "--orbit-rules", "elastica,magic"], "--orbit-rules"),
    (["critical-curves", "--mujoco-freqs", "3", "--ds-check-freqs", "5"], "--ds-check-freqs"),
])
def test_study_commands_refuse_bad_input(tmp_path, capsys, argv, needle):
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and "---" not in err


def test_study_commands_refuse_an_unwritable_out(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("")
    assert main(["lumping", "--tiny", "--out", str(f)]) == 2
    assert "--out" in capsys.readouterr().err


def test_sleeve_critical_curves_tiny(tmp_path, capsys):
    """Reduced curves under two rules inside the island, and the chain at 8 Hz, outside every island of the
    reduced model: whatever the chain finds there is reported with what it tried."""
    out = tmp_path / "critical"
    assert main(["critical-curves", "--tiny", "--out", str(out), "--jobs", "1", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s["reduced"]["exp130"]) == {"paper", "none"}
    for pts in s["reduced"]["exp130"].values():
        assert [p["freq"] for p in pts] == [2.5, 3.0] and all(p["u_amp_start"] is not None for p in pts)
    (pt,) = s["mujoco"]["exp130"]
    assert pt["freq"] == 8.0 and pt["tried"] and all("start" in t for t in pt["tried"])
    # every start route is tried at each amplitude until one holds: the paper rule's reduced orbit comes last
    labels = [t["start"] for t in pt["tried"]]
    assert labels[:2] == ["mass-continuation", "hold"] and (pt["u_amp_start"] is not None or labels[-1] == "orbit-paper")
    # the convergence column: the same point at 2N, with its own starts
    assert pt["ds_check"]["n_segments"] == 160 and pt["ds_check"]["tried"]
    assert "at 2N = 160" in (out / "report.md").read_text()
    # a start that is lost in the protocol's own hold is not a sustained state
    assert (pt["u_amp_start"] is None) == (pt["outcome"] == "no sustained start")
    assert (out / "critical_curves.png").stat().st_size > 10_000
    assert "exp130" in (out / "report.md").read_text()


def test_default_study_grids_are_valid():
    """The defaults the README runs build every task (a default that its own validation refuses would only
    show up hours into a study)."""
    from mjsim.critical_study import CriticalConfig, critical_tasks
    from mjsim.inertia_study import InertiaConfig
    from mjsim.lumping_study import LumpingConfig, lumping_tasks

    # 400 reduced rows and edges, 60 chain rows, 2 ds checks, 2 x 2 chain edges
    assert len(lumping_tasks(LumpingConfig())) == 466
    # 2 systems x 4 rules, the chain at 7 frequencies per system, each again at 2N
    assert len(critical_tasks(CriticalConfig())) == 2 * 4 + 2 * 7 * 2
    v = InertiaConfig().variants()
    assert [x.factor for x in v].count("sleeve") == 2 and len({x.key for x in v}) == len(v)


def test_python_dash_m_reports_study_errors_without_a_traceback(tmp_path):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "mjsim.cli", "inertia", "--roller-pitches", "0.001",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "roller_pitch" in r.stderr


def test_lumping_edge_shifts_compare_each_engine_with_its_own_light_rod():
    """The shift of an edge with rod mass is taken per engine against its own light-rod edge; edges that
    are not numbers (still sustained, lost in the protocol's hold) give no shift rather than a wrong one."""
    from mjsim.lumping_study import LumpingConfig, _markdown, _ckey, edge_shifts

    cfg = LumpingConfig.tiny(rules=("paper", "none"), tip_masses=(0.303,), rod_masses=(0.002, 0.067))

    def e(fc, last=0.0):
        return {"freq_critical": fc, "outcome": "injected", "last_sustained": last, "t_end": 100.0}

    edges = {
        _ckey(0.303, 0.002, 0.005): {"tip_mass": 0.303, "rod_mass": 0.002, "u_amp": 0.005, "freq_start": 2.3,
                                      "up": {"mujoco": e(3.20), "reduced-paper": e(3.90), "reduced-none": e(3.85)},
                                      "down": {"mujoco": e(1.40), "reduced-paper": e(1.05, last=None)}},
        _ckey(0.303, 0.067, 0.005): {"tip_mass": 0.303, "rod_mass": 0.067, "u_amp": 0.005, "freq_start": 2.3,
                                      "up": {"mujoco": e(3.10), "reduced-paper": e(3.70), "reduced-none": e(3.85)},
                                      "down": {"mujoco": e(1.45), "reduced-paper": e(1.10)}},
    }
    (up, down) = edge_shifts(cfg, edges)
    assert up["direction"] == "up" and up["rod_mass"] == 0.067
    assert up["shift"]["mujoco"] == pytest.approx(-0.10) and up["shift"]["reduced-paper"] == pytest.approx(-0.20)
    assert up["shift"]["reduced-none"] == pytest.approx(0.0)
    # the light rod's paper edge was lost in the hold: no shift, and no rule is missing from the row
    assert down["shift"]["mujoco"] == pytest.approx(0.05) and down["shift"]["reduced-paper"] is None
    assert down["shift"]["reduced-none"] is None
    md = _markdown(cfg, {"rows": [], "rule_errors": {}, "supported_rule": None, "supported_rule_bias_corrected": None,
                         "edges": edges, "edge_shifts": [up, down], "ds_check": [], "figures": []})
    assert "| 303 | 67 | 5 | up | -0.10 | -0.20 (-0.10) | +0.00 (+0.10) |" in md


def test_the_lumping_rules_fall_back_on_the_reduced_mass_continuation_where_the_orbit_start_falls_in():
    """130 g + 134 g at 2.3 Hz under ``elastica``: the settled start falls in, the rule's orbit followed from
    the light rod (the chain's path) holds. The study's reduced tasks carry that fallback; its row says which
    start it used, and without it the row stays 'no-orbit' (as the committed run, which predates it)."""
    from mjsim.lumping_study import LumpingConfig, lumping_tasks, reduced_cell

    cfg = LumpingConfig()
    p = cfg.params(0.13, 0.134, 0.005, 2.3, "elastica")
    assert reduced_cell(p, 3.0, 4)["row"]["outcome"] == "no-orbit"
    row = reduced_cell(p, 3.0, 4, fallback=cfg.reduced_fallback())["row"]
    assert row["outcome"] == "sustained" and row["start"] == "mass-continuation"
    assert 0.49 < row["ell_mean"] < 0.52           # the orbit at 0.504 m; the chain holds 0.508 m at N = 80
    from reduced.engine import ReducedEngine
    from mjsim.lumping_study import edge_cell
    kw = dict(params=p, engine=ReducedEngine(), direction="down", protocol_kw=cfg.protocol_kw("down"), label="elastica")
    lost = edge_cell(**kw)["row"]
    assert lost["outcome"] == "no-orbit" and "no orbit to start on" in lost["reason"]
    edge = edge_cell(**kw, fallback=cfg.reduced_fallback())["row"]
    assert edge["start"] == "mass-continuation" and edge["outcome"] == "injected" and 1.0 < edge["freq_critical"] < 2.3
    tasks = lumping_tasks(LumpingConfig.tiny())
    red = [t for t in tasks if t.key.startswith(("reduced-", "edge-up-reduced", "edge-down-reduced"))]
    assert red and all(t.kwargs["fallback"] == LumpingConfig.tiny().reduced_fallback() for t in red)


def test_lumping_edge_shifts_take_the_converged_members_median_to_median():
    """With converged members, the chain's shift is also their median to median, and the rules' brackets
    compare with it; a configuration whose members were all lost in the hold gives no converged shift, and
    the brackets fall back to the study's N."""
    from mjsim.lumping_study import CONVERGED_WHO, LumpingConfig, _ckey, _markdown, edge_shifts

    cfg = LumpingConfig.tiny(rules=("paper",), tip_masses=(0.13,), rod_masses=(0.002, 0.134),
                             mujoco_edges=((0.13, 0.002, 0.005), (0.13, 0.134, 0.005)), converged_edge_members=2)

    def e(fc):
        return {"freq_critical": fc, "outcome": "injected", "last_sustained": 0.0, "t_end": 300.0}

    def conv(median):
        return {"median": median, "n": 0 if median is None else 2, "runs": [], "members": 2, "censored": 0}

    edges = {
        _ckey(0.13, 0.002, 0.005): {"tip_mass": 0.13, "rod_mass": 0.002, "u_amp": 0.005, "freq_start": 2.3,
                                     "up": {"mujoco": e(3.00), CONVERGED_WHO: conv(3.20), "reduced-paper": e(3.60)},
                                     "down": {"mujoco": e(1.30), CONVERGED_WHO: conv(None), "reduced-paper": e(1.10)}},
        _ckey(0.13, 0.134, 0.005): {"tip_mass": 0.13, "rod_mass": 0.134, "u_amp": 0.005, "freq_start": 2.3,
                                     "up": {"mujoco": e(3.10), CONVERGED_WHO: conv(3.45), "reduced-paper": e(3.70)},
                                     "down": {"mujoco": e(1.50), CONVERGED_WHO: conv(1.55), "reduced-paper": e(1.15)}},
    }
    (up, down) = edge_shifts(cfg, edges)
    assert up["shift"]["mujoco"] == pytest.approx(0.10) and up["shift"][CONVERGED_WHO] == pytest.approx(0.25)
    assert down["shift"][CONVERGED_WHO] is None and down["shift"]["mujoco"] == pytest.approx(0.20)
    md = _markdown(cfg, {"rows": [], "rule_errors": {}, "supported_rule": None, "supported_rule_bias_corrected": None,
                         "edges": edges, "edge_shifts": [up, down], "ds_check": [], "figures": []})
    assert "| m_L [g] | gamma L [g] | u [mm] | direction | chain | chain, converged | paper |" in md
    assert "| 130 | 134 | 5 | up | +0.10 | +0.250 | +0.10 (-0.15) |" in md      # against the converged shift
    assert "| 130 | 134 | 5 | down | +0.20 | – | +0.05 (-0.15) |" in md          # against N = 80's
    # a median over part of the members (one of two lost after the hold) is not compared
    edges[_ckey(0.13, 0.134, 0.005)]["up"][CONVERGED_WHO]["n"] = 1
    assert edge_shifts(cfg, edges)[0]["shift"][CONVERGED_WHO] is None


def test_lumping_converged_edges_are_member_distributions_at_the_crosschecks_numerics(capsys):
    """``converged_edge_members`` K adds, for each configuration of ``mujoco_edges``, K chain members per
    direction at the cross-check's converged numerics (graded chain, h = 5e-5 s), their mass continuations
    1e-9 m apart; the edge table shows their median over the members lost after the hold, each member beside
    it, members not run yet as '–'. Without it the study's tasks are the ones it had (the chain's records
    unchanged)."""
    from mjsim.cli import main
    from mjsim.crosscheck import CONVERGED_FINE_BAND, CONVERGED_TIMESTEP, PERTURBATION
    from mjsim.lumping_study import CONVERGED_WHO, LumpingConfig, _ckey, _markdown, analyse, lumping_tasks
    from reduced.execution import TaskOutcome
    from reduced.parameters import ParameterError

    conf = (0.195, 0.006, 0.005)
    cfg = LumpingConfig.tiny(mujoco_edges=(conf,), converged_edge_members=3)
    plain = {t.key: t.fingerprint for t in lumping_tasks(LumpingConfig.tiny(mujoco_edges=(conf,)))}
    tasks = {t.key: t for t in lumping_tasks(cfg)}
    assert {k: tasks[k].fingerprint for k in plain} == plain
    ck = _ckey(*conf)
    new = [k for k in tasks if k not in plain]
    assert sorted(new) == sorted(f"edge-{d}-{CONVERGED_WHO}-{ck}-k{j}" for d in ("up", "down") for j in range(3))
    for j in range(3):
        t = tasks[f"edge-down-{CONVERGED_WHO}-{ck}-k{j}"]
        st = t.kwargs["engine"].model_settings()
        assert st.fine_band == CONVERGED_FINE_BAND and st.timestep == CONVERGED_TIMESTEP
        assert t.kwargs["start"].tip_offset == pytest.approx(j * PERTURBATION, abs=1e-18)

    def run(fc, outcome="injected", last=1.5):
        row = {"freq_critical": fc, "outcome": outcome, "last_sustained_value": last, "t_end": 200.0,
               "end_value": fc}
        return TaskOutcome("x", "done", {"row": row}, None, 1, 0.0)

    outcomes = {f"edge-down-{CONVERGED_WHO}-{ck}-k0": run(1.30), f"edge-down-{CONVERGED_WHO}-{ck}-k1": run(1.40),
                f"edge-down-{CONVERGED_WHO}-{ck}-k2": run(2.5, last=None),          # lost in the hold
                f"edge-up-{CONVERGED_WHO}-{ck}-k0": run(None, "sustained", 4.5)}
    s = analyse(cfg, outcomes)
    down = s["edges"][ck]["down"][CONVERGED_WHO]
    assert down["n"] == 2 and down["median"] == pytest.approx(1.35) and down["members"] == 3
    md = _markdown(cfg, {**s, "figures": []})
    assert "| chain | chain, converged | none | paper | rayleigh |" in md
    assert "1.350 (1.30, 1.40, injected in the hold (200 s))" in md
    assert s["edges"][ck]["up"][CONVERGED_WHO]["censored"] == 1
    assert "| up | – | – (>, –, –) |" in md                     # sustained to the end; two not run yet
    with pytest.raises(ParameterError, match="converged_edge_members"):
        LumpingConfig.tiny(converged_edge_members=2)              # tiny has no mujoco_edges
    with pytest.raises(ParameterError, match="converged_edge_members"):
        LumpingConfig(converged_edge_members=-1)
    assert main(["lumping", "--tiny", "--converged-edge-members", "2"]) == 2
    assert "--converged-edge-members" in capsys.readouterr().err


def test_the_studies_rules_share_the_chains_damper_and_the_chain_rows_keep_their_records():
    """rule_damper='paper' (default): the lumping and critical studies' rules run with the chain's damper
    m_c = m_L + gamma L; 'rule' gives each its lateral mass; the chain's 'paper' params keep their record."""
    from mjsim.critical_study import CriticalConfig
    from mjsim.lumping_study import LumpingConfig
    lump = lambda cfg, rule: cfg.params(0.130, 0.067, 0.005, 2.5, rule)
    crit = lambda cfg, rule: cfg.params("exp130", rule)
    for Config, params in ((LumpingConfig, lump), (CriticalConfig, crit)):
        assert params(Config(), "rayleigh").damper_mass_coefficients == pytest.approx((0.197, 0.0))
        assert params(Config(rule_damper="rule"), "rayleigh").damper_mass_coefficients[1] > 0   # 33/140 gamma
        assert "damper_mass" not in params(Config(), "paper").to_dict()


def test_the_inertia_edges_tell_a_loss_from_a_divergence_and_a_censored_run():
    """An edge cell is f_cr only where the rod was lost; a run that a MuJoCo guard ended says where."""
    from mjsim.inertia_study import _edge_cell

    assert _edge_cell({"outcome": "injected", "freq_critical": 3.05, "end_value": 3.05}) == 3.05
    assert _edge_cell({"outcome": "diverged", "freq_critical": None, "end_value": 2.9}) == "diverged at 2.9"
    assert _edge_cell({"outcome": "diverged", "freq_critical": 2.9}) == "diverged at 2.9"      # an older row
    assert _edge_cell({"outcome": "sustained", "freq_critical": None, "last_sustained_value": 4.5}) == "> 4.5"
