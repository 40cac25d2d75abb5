"""The cross-check end to end on a tiny configuration, and the adaptive mass-continuation start."""
import json
import math
import statistics

import pytest

from mjsim import engine as mj_engine
from mjsim.crosscheck import CrosscheckConfig, best_fit_delta_mass, run_crosscheck
from mjsim.engine import MassContinuationFailed, MujocoEngine, mass_continuation
from reduced.engine import MassContinuationStart, OrbitStart, ReducedEngine
from reduced.parameters import get_preset
from reduced.tasks import height

TINY = dict(height_freqs=(2.5,), real_freqs=(2.5,), height_seconds=0.8, average_periods=2, hold_seconds=0.4,
            step_seconds=0.4, freq_step=0.5, freq_up_stop=3.6, freq_down_stop=1.4, ensemble=1, reduced_ensemble=1,
            budget_ds=False, real_rod=True, real_edges=False, real_tip_mass=0.191, real_rod_mass=0.006,
            mass_step=0.004, mass_settle_seconds=0.8, lumpings=("paper", "rayleigh"), ringdown_freqs=(),
            exit_fit_seconds=4.0, pull_ells=(0.44,), pull_loads=(2.0, 4.0), pull_cells=1,
            pull_settle_seconds=0.3, quick=True)


def test_crosscheck_smoke(tmp_path, monkeypatch):
    monkeypatch.setenv("SLEEVE_CACHE", str(tmp_path / "cache"))
    cfg = CrosscheckConfig(**TINY)
    s = run_crosscheck(cfg, tmp_path / "cc", jobs=2)
    out = tmp_path / "cc"
    js = json.loads((out / "crosscheck.json").read_text())
    assert js["quick"] is True
    for f in ("report.md", "results.csv", "manifest.json", "heights.png", "edges.png", "ell_t.png", "eshelby.png",
              "widths.png"):
        assert (out / f).exists(), f
    assert "not converged" in (out / "report.md").read_text()
    assert "ds = 5.0 mm where the rod passes the exit" in (out / "report.md").read_text()   # the default chain
    row = s["light_rod"]["heights"]["2.50"]
    assert row["reduced"]["outcome"] == row["mujoco"]["outcome"] == "sustained"
    assert abs(row["ell_mean_rel_diff"]) < 0.05          # 0.8 s from the same state: a few % at most
    b = s["light_rod"]["error_budget"][0]
    assert b["explained"] + b["unexplained"] == pytest.approx(b["residual"], abs=1e-15)
    assert set(s["light_rod"]["edges"]) == {"up", "down"}
    assert "neimark_sacker_reduced" in s["light_rod"]["stability"]
    assert "Neimark-Sacker" in (out / "report.md").read_text()
    xd = s["light_rod"]["exit_drag"]
    assert set(xd["fits"]) == {"reduced", "mujoco"}
    assert abs(xd["fits"]["reduced"]["drag"]) < 1e-3      # the null control: the reduced model's own exit
    assert [r["model"] for r in xd["rows"]] == ["flare alone", "flare + fitted drag", "flare + fitted drag and ripple",
                                                "flare + pulled drag (ell = 0.44 m)",
                                                "flare + pulled drag (ell = 0.44 m), fitted ripple and residual < 25 Hz",
                                                "flare + fitted drag, fitted ripple and residual < 25 Hz"]
    whole = xd["rows"][-2]
    assert xd["rows"][-1]["drag"] == xd["fits"]["mujoco"]["drag"]     # the orbit fit's own drag, ripple and tones
    lost = [v for v in whole["up_values"] if v is not None]      # the tiny protocol may sustain every member
    assert whole["up"] == (pytest.approx(statistics.median(lost)) if lost else None)
    assert all(m["width"] and len(m["width"]) == len(m["freq"]) for m in whole["widths"]["up"])
    assert sum(int(c.split()[0]) for c in whole["up_outcome"].split(", ")) == cfg.detent_phases
    assert len(whole["widths"]["up"]) == cfg.detent_phases
    # every protocol member's widths, one per sustained step, from the steps the store holds
    w = s["light_rod"]["widths"]
    assert set(w) == {"up", "down"} and set(w["up"]) == {"mujoco", "reduced", "reduced_detent"}
    m = w["up"]["mujoco"]["members"][0]
    assert len(m["freq"]) == len(m["width"]) and all(x > 0 for x in m["width"])
    assert "How wide the orbit grows" in (out / "report.md").read_text()
    pd = xd["pulls"]["0.44"]
    assert len(pd["points"]) == 2 and all(d > 0 for _, d in pd["points"])   # the guide resists sliding
    assert pd["errors"] == [None, None]                # one cell per pull: no scatter to take
    assert "measured on the chain" in (out / "report.md").read_text()
    assert "pulled out of the guide" in (out / "report.md").read_text()
    audit = s["light_rod"]["dissipation"][0]              # the audit's own count of the guide contacts' work
    assert 0.0 < audit["contacts"] < audit["dissipated"]
    assert "D − contacts is the integrator's" in (out / "report.md").read_text()
    cont = s["real_rod"]["mass_continuation"]["real-continuation-mujoco-k0"]
    assert cont["ok"] is True and cont["steps"] == 2      # 2 g -> 6 g in one 4 g step, after the light start
    real = s["real_rod"]["heights"]["2.50"]
    assert "best_fit_delta_mass" in real and real["mujoco"]["outcome"] == "sustained"
    # a second run on the same directory recomputes nothing
    again = run_crosscheck(cfg, out, jobs=1)
    assert all(e["resumed"] == e["tasks"] for e in again["execution"][-1:])


def test_best_fit_delta_mass_reproduces_its_target():
    """Bisection recovers a known Delta m from the ell_mean it produces (tolerance: the bisection's 1e-6 m
    on ell, times |d ell / d Delta m| ~ 0.3 m/kg here, is ~3e-6 kg). The fit is the uniform-Delta-m tip
    model with its own damper (m_c = m_L + Delta m)."""
    cfg = CrosscheckConfig(**TINY)
    tip_model = lambda dm: cfg.real_params(dm).replace(damper_mass="rule")
    target = height(ReducedEngine(), tip_model(0.004), OrbitStart(), cfg.height_seconds,
                    cfg.average_periods)["row"]["ell_mean"]
    dm = best_fit_delta_mass(cfg, 2.5, target)
    assert dm == pytest.approx(0.004, abs=1e-5)
    r = height(ReducedEngine(), tip_model(dm), OrbitStart(), cfg.height_seconds, cfg.average_periods)["row"]
    assert r["ell_mean"] == pytest.approx(target, abs=1e-6)
    assert best_fit_delta_mass(cfg, 2.5, 10.0) is None          # no Delta m >= 0 gives a 10 m rod


def test_mass_continuation_halves_the_step_on_a_loss_and_caches(tmp_path, monkeypatch):
    p = get_preset("B", tip_mass=0.191, rod_mass=0.006)
    eng = MujocoEngine()
    start = MassContinuationStart(mass_step=0.004, min_mass_step=0.001, settle_seconds=0.8, cache=str(tmp_path))
    real = mj_engine._settled
    calls = []

    def flaky(res, tol):     # the first step after the light start "loses" the state once
        calls.append(res.params.rod_mass)
        ok, ell, why = real(res, 0.2)
        if len(calls) == 2:
            return False, ell, "forced loss (test)"
        return ok, ell, why

    monkeypatch.setattr(mj_engine, "_settled", flaky)
    state, path, cache = mass_continuation(p, eng, start)
    assert [round(s["rod_mass"], 6) for s in path] == [0.002, 0.006, 0.004, 0.006]
    assert [s["ok"] for s in path] == [True, False, True, True]
    assert path[2]["step"] == pytest.approx(0.002) and path[2]["settle"] == pytest.approx(1.6)
    assert state.params.rod_mass == pytest.approx(0.006) and state.params.tip_mass == pytest.approx(0.191)
    assert cache is not None
    again, path2, _ = mass_continuation(p, eng, start)
    assert again.origin.get("cache_hit") is True and path2 == json.loads(json.dumps(path))
    assert again.x_tip == state.x_tip and again.time == state.time


def test_mass_continuation_gives_up_below_the_smallest_step(monkeypatch):
    """Logic only (a fake engine): after a good light start, every step is lost; the step halves once
    (4 g -> 2 g, settle 0.8 -> 1.6 s) and then the continuation gives up with the path recorded."""
    import numpy as np
    from reduced.engine import EngineState
    from reduced.results import SimulationResult

    class Fake:
        name = "mujoco"

        def run(self, params, duration, start):
            t = np.linspace(0.0, duration, 11)
            fs = EngineState("mujoco", duration, 0.0, 0.0, 0.44, 0.0, 0.0, params, payload={})
            return SimulationResult(t, np.full(11, 0.44), *(np.zeros(11),) * 4, "sustained", "", params, "mujoco",
                                    final_state=fs)

    p = get_preset("B", tip_mass=0.191, rod_mass=0.006)
    start = MassContinuationStart(mass_step=0.004, min_mass_step=0.002, settle_seconds=0.8, cache=None)
    n = []

    def never(res, tol):
        n.append(res.params.rod_mass)
        return (len(n) == 1), 0.44, "forced"
    monkeypatch.setattr(mj_engine, "_settled", never)
    with pytest.raises(MassContinuationFailed) as e:
        mass_continuation(p, Fake(), start)
    assert [s["ok"] for s in e.value.path] == [True, False, False]
    assert [s["settle"] for s in e.value.path] == [1.6, 0.8, 1.6]      # the light start settles twice as long
    assert [round(s["rod_mass"], 6) for s in e.value.path] == [0.002, 0.006, 0.004]
    assert not math.isnan(e.value.path[0]["ell_mean"])


def test_report_only_lists_what_is_missing(tmp_path, capsys):
    from mjsim.cli import main
    out = tmp_path / "empty"
    assert main(f"crosscheck --quick --report-only --out {out} --json".split()) == 0
    d = json.loads(capsys.readouterr().out)
    assert "light-up-mujoco-k0" in d["missing_tasks"] and "real-continuation-mujoco-k1" in d["missing_tasks"]
    assert "Not yet run" in (out / "report.md").read_text()


def test_the_crosscheck_runs_ringdowns_in_both_engines_where_asked():
    from mjsim.crosscheck import light_tasks
    from reduced.parameters import ParameterError
    tasks, _ = light_tasks(CrosscheckConfig(**{**TINY, "ringdown_freqs": (2.25, 2.5)}))
    rd = [t for t in tasks if t.key.startswith("light-ringdown-")]
    assert sorted(t.key for t in rd) == ["light-ringdown-mujoco-2.25", "light-ringdown-mujoco-2.50",
                                         "light-ringdown-reduced-2.25", "light-ringdown-reduced-2.50"]
    assert all(t.fn == "reduced.tasks:ringdown" and t.kwargs["duration"] == 80.0 for t in rd)
    with pytest.raises(ParameterError, match="ringdown_seconds"):
        CrosscheckConfig(ringdown_seconds=20.0)


def test_a_larger_ensemble_keeps_the_members_a_store_already_holds():
    """A light-rod member k of a start ensemble depends on k alone (its tip k * 1e-9 m off), so rerunning a
    cross-check with a larger ``--ensemble`` on its store reads those finished members back and runs only the
    new ones; the members differ from each other in the start's tip offset and in nothing else."""
    import dataclasses

    from mjsim.crosscheck import PERTURBATION, light_tasks
    from reduced.execution import Task

    def members(k):
        tasks = light_tasks(CrosscheckConfig(**{**TINY, "ensemble": k}))[0]
        return {t.key: t for t in tasks if t.key.startswith("light-down-mujoco-")}

    two, five = members(2), members(5)
    assert list(five) == [f"light-down-mujoco-k{j}" for j in range(5)]
    assert {k: t.fingerprint for k, t in two.items()} == {k: five[k].fingerprint for k in two}
    assert len({t.fingerprint for t in five.values()}) == 5
    offsets = [t.kwargs["start"].tip_offset for t in five.values()]
    assert offsets == pytest.approx([j * PERTURBATION for j in range(5)], abs=1e-15)
    unperturbed = {Task(t.key, t.fn, {**t.kwargs, "start": dataclasses.replace(t.kwargs["start"], tip_offset=0.0)})
                   .fingerprint for t in five.values()}
    assert unperturbed == {five["light-down-mujoco-k0"].fingerprint}


def test_hinge_phase_members_of_the_light_rods_protocols():
    """``ensemble_over='hinge-phase'``: the light rod's MuJoCo protocol members are the chain at hinge shifts
    j/K from one start, and their edges are grouped as the chain's; the default config's record (and with it
    every start-ensemble task's fingerprint) does not carry the field."""
    from mjsim.crosscheck import _edges, light_tasks
    from reduced.execution import TaskOutcome

    assert "ensemble_over" not in CrosscheckConfig().to_dict()
    cfg = CrosscheckConfig.quick_config(ensemble=4, ensemble_over="hinge-phase")
    up = [t for t in light_tasks(cfg)[0] if t.key.startswith("light-up-mujoco-")]
    assert [t.key for t in up] == [f"light-up-mujoco-s{j}" for j in range(4)]
    assert [t.kwargs["engine"].model_settings().hinge_shift for t in up] == [0.0, 0.25, 0.5, 0.75]
    assert all(t.kwargs["start"] == OrbitStart() for t in up)
    outs = {t.key: TaskOutcome(t.key, "done", {"steps": [], "row": {"freq_critical": 3.0 + 0.05 * j, "outcome": "injected"}}, None, 1, 0.0)
            for j, t in enumerate(up)}
    e = _edges(outs, "light-")["up"]
    assert list(e) == ["mujoco"] and e["mujoco"]["n"] == 4 and e["mujoco"]["min"] == 3.0
    with pytest.raises(Exception, match="ensemble_over"):
        CrosscheckConfig(ensemble_over="hinges")


def test_the_exit_drag_edges_put_a_fitted_exit_into_the_reduced_models_protocols():
    """Closed loop through exit_drag_edges: a reduced run with a known exit drag (0.1 N s/m, the size the
    chain's baseline exit measures) stands in for the chain's stored exit-force run. The fit must recover the
    drag (measured to 2e-6 relative; bound 1e-3: the differentiated velocity), and the reduced model with it
    must lose the rod going up well before the flare alone does (measured 3.4 against 4.0 Hz in this short
    protocol; bound 0.3 Hz), as the drag's constant term does at the paper's protocol
    (benchmarks/bench_exit_drag.txt). A fit that lost the drag, or a report that ignored it, fails."""
    from mjsim.crosscheck import exit_drag_edges
    from reduced.detent import Detent
    from reduced.execution import TaskOutcome
    from reduced.flare import Flare
    from reduced.tasks import exit_force

    cfg = CrosscheckConfig(hold_seconds=20.0, step_seconds=5.0, freq_step=0.1, exit_fit_seconds=12.0)
    assert cfg.flare() == Flare()
    known = Detent(ds=0.01, scale=0.0, drag=0.1)
    v = exit_force(ReducedEngine(steps_per_period=400, samples_per_period=400, flare=Flare(), detent=known),
                   cfg.light_params().replace(freq=2.25), 12.0, 0.01, flare=Flare())
    xd = exit_drag_edges(cfg, {"light-exit-mujoco-2.25": TaskOutcome("light-exit-mujoco-2.25", "done", v, None, 1, 0.0)})
    assert xd["fits"]["mujoco"]["drag"] == pytest.approx(0.1, rel=1e-3)
    rows = {r["model"]: r for r in xd["rows"]}
    assert rows["flare + fitted drag"]["drag"] == pytest.approx(0.1, rel=1e-3)
    assert rows["flare + fitted drag"]["up"] <= rows["flare alone"]["up"] - 0.3
    assert rows["flare alone"]["neimark_sacker"] == pytest.approx(3.25, abs=0.05)   # bench_exit_drag.txt: 3.25 Hz
    assert exit_drag_edges(cfg, {}) is None
    assert exit_drag_edges(CrosscheckConfig(exit_fit_freq=0.0), {}) is None


def test_the_pulled_drag_goes_into_the_reduced_model_as_a_table_by_length():
    """exit_drag_edges with pulls stored at two lengths and no fit: each length's table alone and both
    together. A drag of 0.3 N s/m at 0.44 m must lower the upper edge as the fitted drag does (bound 0.3 Hz,
    as above; measured 3.0 against 4.0 Hz); the zero drag at 0.65 m is the flare alone bit for bit (same
    edge, same widths); the upward protocol's orbits lie mostly below 0.44 m (ell_mean 0.437 m at 2.5 Hz, less
    above), where the table holds the 0.44 m row, so both rows together lose the rod where the 0.44 m row
    does to one protocol step (measured: the same 3.0 Hz)."""
    from mjsim.crosscheck import exit_drag_edges
    from reduced.execution import TaskOutcome

    cfg = CrosscheckConfig(hold_seconds=20.0, step_seconds=5.0, freq_step=0.1, pull_loads=(2.0, 7.0))
    drag = {0.44: 0.3, 0.65: 0.0}
    outs = {}
    for ell in (0.44, 0.65):
        for load, theta in zip(cfg.pull_loads, (0.13, 0.44)):
            k = f"light-pull-mujoco-{ell:.3f}-{cfg.pull_load(ell, load):g}"
            outs[k] = TaskOutcome(k, "done", {"theta_tip": theta, "drag": drag[ell]}, None, 1, 0.0)
    xd = exit_drag_edges(cfg, outs)
    rows = {r["model"]: r for r in xd["rows"]}
    assert list(rows) == ["flare alone", "flare + pulled drag (ell = 0.44 m)", "flare + pulled drag (ell = 0.65 m)",
                          "flare + pulled drag (ell = 0.44, 0.65 m)"]
    both = rows["flare + pulled drag (ell = 0.44, 0.65 m)"]
    assert both["drag_table"] == [[0.44, [[0.13, 0.3], [0.44, 0.3]]], [0.65, [[0.13, 0.0], [0.44, 0.0]]]]
    assert xd["pulls"]["0.44"]["points"] == [[0.13, 0.3], [0.44, 0.3]]
    plain, at44 = rows["flare alone"], rows["flare + pulled drag (ell = 0.44 m)"]
    assert at44["up"] <= plain["up"] - 0.3
    assert rows["flare + pulled drag (ell = 0.65 m)"]["up"] == plain["up"]
    assert rows["flare + pulled drag (ell = 0.65 m)"]["widths"] == plain["widths"]
    assert abs(both["up"] - at44["up"]) <= cfg.freq_step + 1e-9


def test_the_exit_fit_settings_are_checked_and_stay_out_of_the_default_record():
    from reduced.parameters import ParameterError
    d = CrosscheckConfig().to_dict()
    assert "exit_fit_freq" not in d and "exit_fit_seconds" not in d      # old stores keep their fingerprints
    assert CrosscheckConfig(exit_fit_seconds=12.0).to_dict()["exit_fit_seconds"] == 12.0
    with pytest.raises(ParameterError, match="exit_fit_freq"):
        CrosscheckConfig(exit_fit_freq=-1.0)
    with pytest.raises(ParameterError, match="exit_fit_seconds"):
        CrosscheckConfig(exit_fit_seconds=3.0)


def test_the_default_numerics_are_the_converged_ones_and_quick_keeps_the_coarse_chain():
    """The default cross-check runs the chain at the numerics where its upper edge is converged to 0.1 Hz
    (5 mm at the exit over the band of ell the protocols reach, h = 5e-5 s; CONVERGED_* in
    mjsim.crosscheck); --quick keeps the uniform N = 80, h = 1e-4 s chain, and its record (the store
    fingerprints of quick runs such as docs/crosscheck) is what it was before the band existed."""
    from mjsim.crosscheck import CONVERGED_FINE_BAND, CONVERGED_TIMESTEP
    cfg = CrosscheckConfig()
    st = cfg.mujoco().model_settings()
    assert st.fine_band == CONVERGED_FINE_BAND and st.fine_factor == 2 and st.timestep == CONVERGED_TIMESTEP == 5e-5
    assert cfg.exit_ds() == pytest.approx(0.005)
    lo, hi = CONVERGED_FINE_BAND
    assert lo <= 0.30 and hi >= 0.72        # the light rod's ell near its upper and its lower edge
    assert "ds = 5.0 mm where the rod passes the exit" in cfg.numerics()
    assert "ds = 1.25 mm where" in CrosscheckConfig(fine_factor=8).numerics()    # not rounded to 1.2
    q = CrosscheckConfig.quick_config()
    assert q.fine_band is None and q.timestep == 1e-4 and q.exit_ds() == pytest.approx(0.01)
    assert q.mujoco().settings is None and "fine_band" not in q.to_dict() and "fine_factor" not in q.to_dict()
    assert cfg.to_dict()["fine_band"] == CONVERGED_FINE_BAND
    with pytest.raises(ValueError, match="fine_band"):
        CrosscheckConfig(fine_band=(0.7, 0.3))


def test_the_exit_shape_reaches_the_chain_the_pulls_and_the_reduced_flare():
    """``exit_shape='capsule'`` builds every chain of the cross-check (runs, pulls, a uniform chain's engine too)
    with the one-geom exit; the reduced model gets the lip as the flare ellipse of the same vertex radius
    (height min(R_f, 0.5 m)); the record names it, and the default's record is what it was before the
    option existed (the store fingerprints of docs/crosscheck_default). A bad shape is refused by name."""
    from mjsim.crosscheck import EXIT_SHAPES
    from reduced.flare import Flare
    from reduced.parameters import ParameterError
    assert EXIT_SHAPES[0] == "ellipsoid" and "exit_shape" not in CrosscheckConfig().to_dict()
    assert CrosscheckConfig().flare() == Flare(0.6, 0.05)
    cap = CrosscheckConfig(exit_shape="capsule")
    assert cap.model_settings().guide.exit_shape == "capsule"
    assert cap.mujoco().model_settings().guide.exit_shape == "capsule"
    uni = CrosscheckConfig.quick_config(exit_shape="capsule")
    assert uni.fine_band is None and uni.mujoco().model_settings().guide.exit_shape == "capsule"
    assert cap.flare() == Flare(0.6, 0.5)
    assert cap.to_dict()["exit_shape"] == "capsule" and cap.numerics().endswith("capsule exit")
    with pytest.raises(ParameterError, match="exit_shape"):
        CrosscheckConfig(exit_shape="cone")


def test_edge_shifts_compare_each_engine_with_its_own_light_rod():
    """The real rod's edge shift is the chain's member medians against the light rod's, with the widest
    spread the members allow, and each rule's real-rod edge against the reduced model's light-rod edge."""
    from mjsim.crosscheck import edge_shifts
    from reduced.ensemble import distribution

    light = {"up": {"mujoco": distribution([3.05, 3.10, 3.10, 3.00]), "reduced": distribution([3.65, 3.65])},
             "down": {"mujoco": distribution([1.20, 1.15])}}
    real = {"up": {"mujoco": distribution([2.90, 3.25, 3.20, 3.10]), "reduced-paper": distribution([3.65]),
                   "reduced-rayleigh": distribution([3.90])},
            "down": {"mujoco": distribution([1.40, 1.50]), "reduced-paper": distribution([1.30])}}
    s = edge_shifts(light, real)
    up = s["up"]
    assert up["mujoco"]["shift"] == pytest.approx(3.15 - 3.075)
    assert (up["mujoco"]["min"], up["mujoco"]["max"]) == (pytest.approx(2.90 - 3.10), pytest.approx(3.25 - 3.00))
    assert up["reduced-paper"]["shift"] == pytest.approx(0.0) and up["reduced-rayleigh"]["shift"] == pytest.approx(0.25)
    # no reduced light-rod edge going down: the rule has no shift there, the chain still has one
    assert set(s["down"]) == {"mujoco"} and s["down"]["mujoco"]["shift"] == pytest.approx(0.275)


def test_loss_lengths_take_the_longest_settled_step_going_down():
    """Going down, the loss length is the longest step mean (a collapsing step's mean is lower, so it
    cannot be picked); protocols still sustained at their limit and the up direction give none."""
    from mjsim.crosscheck import loss_lengths
    from reduced.execution import TaskOutcome

    def proto(ells, fcr, outcomes=None):
        steps = [{"value": 2.0 - 0.05 * j, "outcome": (outcomes or {}).get(j, "sustained"), "ell_mean": e}
                 for j, e in enumerate(ells)]
        return {"steps": steps, "row": {"freq_critical": fcr}}

    outs = {"real-down-mujoco-k0": proto([0.60, 0.63, 0.66, 0.37, 0.11], 1.80, {4: "injected"}),
            "real-down-mujoco-k1": proto([0.60, 0.64, 0.65, 0.12], 1.85, {3: "injected"}),
            "real-down-mujoco-k2": proto([0.60, 0.64], None),
            "real-up-mujoco-k0": proto([0.45, 0.40, 0.30], 2.9)}
    outs = {k: TaskOutcome(k, "done", v, None, 1, 0.0) for k, v in outs.items()}
    d = loss_lengths(outs, "real-")
    assert set(d) == {"down"} and d["down"]["mujoco"]["values"] == [0.66, 0.65]


def test_the_rules_share_the_chains_damper_unless_asked_and_the_chain_tasks_keep_their_fingerprints():
    """rule_damper='paper' (default): every rule's real-rod task runs with the chain's tip damper
    (m_c = m_L + gamma L); 'rule' gives each its lateral mass, as stores written before the option. The
    chain's tasks hold the config but not the rules' damper, so their fingerprints do not move."""
    from mjsim.crosscheck import real_tasks
    shared, own = CrosscheckConfig(), CrosscheckConfig(rule_damper="rule")
    for rule in ("rayleigh", "elastica", "none"):
        assert shared.real_params(rule).damper_mass_coefficients == pytest.approx((0.197, 0.0))
        assert own.real_params(rule).damper_mass_coefficients != pytest.approx((0.197, 0.0))
    a = {t.key: t.fingerprint for t in sum(real_tasks(shared), [])}
    b = {t.key: t.fingerprint for t in sum(real_tasks(own), [])}
    moved = {k for k in a if a[k] != b[k]}
    assert moved and all("-reduced-" in k and "-paper" not in k for k in moved)
    assert not any("mujoco" in k for k in moved)
    assert shared.record()["rule_damper"] == "paper" and "rule_damper" not in shared.to_dict()
    with pytest.raises(Exception, match="rule_damper"):
        CrosscheckConfig(rule_damper="lateral")


def test_branch_ends_locate_the_reduced_orbits_fold_beside_the_protocols_lower_edge():
    """The report's protocol-free lower edge: the light rod's orbit folds at 1.062 Hz where the damped
    harmonic balance puts it (0.5 %: see tests/test_floquet.py); the 'none' rule's 130 g tip with the
    chain's damper folds inside the rod too, higher (bench_lower_fold: 1.2965 Hz); the report states how far
    above the end each protocol edge lies."""
    from mjsim.crosscheck import branch_ends
    from mjsim.report import _branch_end_section

    ends = branch_ends(CrosscheckConfig(lumpings=("none",)))
    light, none = ends["light"]["reduced"], ends["real"]["reduced-none"]
    assert light["end"] == "fold" and 1.05 < light["freq"] < 1.07
    assert light["ell_mean"] == pytest.approx(light["hb_ell"], rel=5e-3)
    assert none["end"] == "fold" and 1.25 < none["freq"] < 1.35
    lines = []
    _branch_end_section(lines, {"branch_ends": ends, "real_rod": {"edges": {}},
                                "light_rod": {"edges": {"down": {"reduced": {"median": 1.15},
                                                                 "mujoco": {"median": 1.175}}}}})
    text = "\n".join(lines)
    assert "| light | reduced | 1.062 | fold |" in text and "| 1.15 | +0.09 | 1.175 |" in text
    assert "| real | reduced-none | 1.29" in text or "| real | reduced-none | 1.30" in text


def test_orbit_widths_follow_the_sustained_steps_and_say_how_the_run_ended():
    """The width is ell_max - ell_min of each sustained step; the lost step (its window holds the collapse)
    is left out, and the end is the frequency in force at the loss; a run lost in its hold has no widths."""
    from mjsim.crosscheck import orbit_widths, width_summary
    from reduced.execution import TaskOutcome

    def proto(spans, outcome, fcr):
        steps = [{"value": 2.5 + 0.05 * j, "outcome": "sustained", "ell_mean": 0.44, "ell_min": 0.44 - w / 2,
                  "ell_max": 0.44 + w / 2} for j, w in enumerate(spans)]
        if outcome != "sustained":
            steps.append({"value": 2.5 + 0.05 * len(spans), "outcome": outcome, "ell_mean": 0.3, "ell_min": 0.1,
                          "ell_max": 0.45})
        return {"steps": steps, "row": {"freq_critical": fcr, "outcome": outcome,
                                        "end_value": None if outcome == "sustained" else fcr}}

    outs = {"light-up-mujoco-k0": proto([0.01, 0.05, 0.2], "injected", 2.65),
            "light-up-mujoco-k1": proto([0.02, 0.03], "diverged", None),
            "light-up-mujoco-k2": proto([], "injected", 2.5),
            "light-up-reduced-k0": proto([0.012] * 4, "sustained", None)}
    outs = {k: TaskOutcome(k, "done", v, None, 1, 0.0) for k, v in outs.items()}
    w = orbit_widths(outs, "light-")
    k0, k1, k2 = w["up"]["mujoco"]
    assert k0["freq"] == [2.5, 2.55, 2.6] and k0["width"] == pytest.approx([0.01, 0.05, 0.2])
    assert (k0["end"], k0["end_value"]) == ("injected", 2.65)
    assert k1["end"] == "diverged" and k2["width"] == []
    assert w["up"]["reduced"][0]["end_value"] is None
    su = width_summary(w["up"]["mujoco"])
    # the widths before the loss count only the member that lost the rod; the diverged one is counted apart
    assert su["members"] == 3 and su["last"]["values"] == pytest.approx([0.2]) and su["diverged"] == 1
    assert su["hold"]["median"] == pytest.approx(0.015) and su["last_freq"]["max"] == pytest.approx(2.6)
    assert width_summary(w["up"]["reduced"])["censored"] == 1
