"""The engine interface: both engines behind one ``run``, one output schema, continuation through the
engine-neutral final state, and the defects of the cross-check issue."""
import json
import math

import numpy as np
import pytest

from mjsim.cli import main
from mjsim.engine import MujocoEngine
from reduced.engine import (CounterphaseStart, Engine, EngineState, HoldStart, OrbitStart, ReducedEngine)
from reduced.parameters import ParameterError, get_preset
from reduced.sweep import frequency_protocol, sweep

LIGHT = get_preset("B").replace(tip_mass=0.195, rod_mass=0.002)


def test_both_engines_implement_the_protocol():
    for eng in (ReducedEngine(), MujocoEngine()):
        assert isinstance(eng, Engine)
        assert eng.describe()["engine"] == eng.name


def test_reduced_continuation_through_engine_state_is_exact():
    """Two runs joined by final_state equal one run (same RK4 steps: bit for bit up to the clock's sums)."""
    eng = ReducedEngine()
    one = eng.run(LIGHT, 20 * LIGHT.period, CounterphaseStart())
    a = eng.run(LIGHT, 10 * LIGHT.period, CounterphaseStart())
    b = eng.run(LIGHT, 10 * LIGHT.period, a.final_state)
    assert b.t[0] == pytest.approx(a.t[-1], abs=1e-12)
    # tolerance: the clock restarts from a sum of steps (rounding ~1e-15 s), nothing else differs
    assert np.abs(b.ell - one.ell[-len(b.ell):]).max() < 1e-12


def test_whole_periods_end_at_phase_zero_for_both_engines():
    for eng, dur in ((ReducedEngine(), 0.3), (MujocoEngine(), 0.3)):
        res = eng.run(LIGHT, dur, OrbitStart(), whole_periods=True)
        fs = res.final_state
        assert min(fs.phase, 2 * math.pi - fs.phase) < 1e-6, eng.name
        assert res.u_sleeve[-1] == pytest.approx(LIGHT.u_amp, rel=1e-2)   # MuJoCo tracks u_g to ~13 um


def test_mujoco_state_continues_bit_for_bit_and_across_engines():
    eng = MujocoEngine()
    one = eng.run(LIGHT, 0.4, OrbitStart(), whole_periods=True)
    a = eng.run(LIGHT, 0.2, OrbitStart(), whole_periods=True)
    b = eng.run(LIGHT, one.t[-1] - a.t[-1], a.final_state)
    assert b.metadata["start"] == "state"
    # the saved integration state and clock are carried exactly: identical to the uninterrupted run
    np.testing.assert_array_equal(b.ell, one.ell[-len(b.ell):])
    # the reduced engine starts from the chain's tip state (engine-neutral part of the state)
    r = ReducedEngine().run(LIGHT, 0.1, a.final_state)
    assert r.x_tip[0] == a.final_state.x_tip and r.t[0] == a.final_state.time


def test_one_output_schema_from_both_engines(tmp_path, capsys):
    """The same CSV columns, JSON keys and figure files from a tiny run, sweep and protocol of each engine."""
    keys, csv_heads, files = {}, {}, {}
    for eng in ("reduced", "mujoco"):
        base = f"--engine {eng} --tip-mass 0.195 --rod-mass 0.002 --start orbit".split()
        out = tmp_path / eng
        assert main(["run", *base, "--freq", "2.5", "--duration", "0.8", "--average-periods", "1",
                     "--out", str(out / "run"), "--json"]) == 0
        run = json.loads(capsys.readouterr().out)
        assert main(["sweep", *base, "--freq-start", "2.5", "--freq-stop", "2.6", "--freq-step", "0.1",
                     "--settle-periods", "1", "--average-periods", "2", "--out", str(out / "sweep"), "--json"]) == 0
        sw = json.loads(capsys.readouterr().out)
        assert main(["protocol", "frequency", *base, "--freq", "2.5", "--freq-stop", "2.7", "--freq-step", "0.1",
                     "--hold-seconds", "0.4", "--step-seconds", "0.4", "--out", str(out / "prot"), "--json"]) == 0
        pr = json.loads(capsys.readouterr().out)
        assert pr["engine"] == eng and pr["outcome"] == "sustained" and pr["start"]["start"] == "orbit"
        keys[eng] = (set(run) - {"wall_time", "sim_time", "n_segments", "timestep"}, set(sw), set(pr))
        csv_heads[eng] = (out / "sweep" / "sweep.csv").read_text().splitlines()[0]
        files[eng] = sorted(p.name for p in (out / "run").iterdir() if p.suffix in (".png", ".json", ".npz")
                            and p.stem != "final_state")
        run_json = json.loads((out / "run" / "run.json").read_text())
        assert run_json["final_state"]["engine"] == eng
        proto = json.loads((out / "prot" / "protocol.json").read_text())
        assert [s["value"] for s in proto["steps"]] == [2.5, 2.6, 2.7]
    assert keys["reduced"] == keys["mujoco"]
    assert csv_heads["reduced"] == csv_heads["mujoco"]
    assert files["reduced"] == files["mujoco"]
    # the observables that mean one thing: M^2/(2B) in both, the measured contact force only in MuJoCo
    from reduced.results import SimulationResult
    r = SimulationResult.load(tmp_path / "reduced" / "run" / "run")
    m = SimulationResult.load(tmp_path / "mujoco" / "run" / "run")
    assert "eshelby_from_moment" in r.extra and "eshelby_from_moment" in m.extra
    assert "axial_contact_force" in m.extra and "axial_contact_force" not in r.extra
    assert "axial_force" not in r.extra and "axial_force" not in m.extra


@pytest.mark.parametrize("argv", [
    "protocol amplitude --engine mujoco --tip-mass 0.195 --rod-mass 0.002 --freq 2.5 --u-amp 0.0002 --u-step 0.0001 "
    "--hold-seconds 0.4 --step-seconds 0.4 --json",
    "critical-curve --engine mujoco --tip-mass 0.195 --rod-mass 0.002 --freq-start 2.5 --freq-stop 2.5 "
    "--u-start 0.005 --u-max 0.005 --u-step 0.005 --settle-periods 1 --average-periods 2 --hold-seconds 0.4 "
    "--step-seconds 0.4 --json",
])
def test_engine_mujoco_is_accepted_where_offered(argv, capsys):
    assert main(argv.split()) == 0
    d = json.loads(capsys.readouterr().out)
    assert d.get("engine", "mujoco") == "mujoco"


def test_sweep_and_protocol_run_on_the_mujoco_engine_through_the_interface():
    eng = MujocoEngine()
    sw = sweep(LIGHT, [2.5, 2.55], settle_periods=1, average_periods=2, engine=eng, progress=False)
    assert [pt.outcome for pt in sw.points] == ["sustained", "sustained"]
    assert all(isinstance(s, EngineState) and s.engine == "mujoco" for s in sw.final_states)
    pr = frequency_protocol(LIGHT, 2.6, freq_step=0.05, step_seconds=0.4, hold_seconds=0.4, engine=eng,
                            progress=False)
    assert pr.engine == "mujoco" and pr.outcome == "sustained" and len(pr.steps) == 3
    # protocol time is the sum of the steps, whatever the engine's clock (MuJoCo re-bases it per frequency)
    assert pr.t_end == pytest.approx(sum(s["seconds"] for s in pr.steps), rel=1e-12)
    # the hold starts a quarter period into the orbit and runs up to phase 0; later steps are whole periods
    assert pr.steps[0]["seconds"] == pytest.approx((pr.steps[0]["periods"] + 0.75) / 2.5, rel=1e-9)
    assert pr.steps[1]["seconds"] == pytest.approx(pr.steps[1]["periods"] / 2.55, rel=1e-9)


def test_continued_run_takes_ds_from_the_saved_model(tmp_path):
    """A saved N = 40 state continued with n_segments = 80 keeps ds = 20 mm for its thresholds."""
    from mjsim.simulate import run_mujoco
    a = run_mujoco(LIGHT, 0.04, "reduced", n_segments=40, state_out=tmp_path / "s")
    b = run_mujoco(LIGHT, 0.04, tmp_path / "s.npz", n_segments=80)
    assert b.metadata["ds"] == pytest.approx(0.02) and b.metadata["n_segments"] == 40
    assert b.metadata["injection_length"] == pytest.approx(0.04)     # 2 ds of the built model, not 2 * 10 mm
    assert b.metadata["ell_cap"] == pytest.approx(a.metadata["ell_cap"])


def test_bad_starts_and_absurd_durations_are_refused():
    with pytest.raises(ParameterError, match="duration"):
        MujocoEngine().run(LIGHT, 1e9, HoldStart())
    with pytest.raises(ParameterError, match="n_segments"):
        MujocoEngine(n_segments=3)
    with pytest.raises(ParameterError, match="tip_offset"):
        OrbitStart(tip_offset=1.0)


def _rc(argv, capsys):
    rc = main(argv)
    err = capsys.readouterr().err
    return rc, err


def test_cli_input_errors_exit_2_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad"
    bad.with_suffix(".npz").write_bytes(b"not a zip")
    bad.with_suffix(".json").write_text("{ nope")
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    cases = [
        (f"run --engine mujoco --start {bad}.npz --duration 0.1", "not a readable saved state"),
        (f"run --engine reduced --duration 1 --out {blocker}/sub", "--out"),
        ("run --engine reduced --duration 1e9", "duration"),
        ("run --engine mujoco --duration 1e9", "duration"),
        ("run --engine mujoco --n-segments 3 --duration 1", "--n-segments"),
        ("run --engine reduced --start nowhere.npz --duration 1", "saved-state"),
        ("crosscheck --ensemble 0 --out " + str(tmp_path / "cc"), "--ensemble"),
        ("crosscheck --scheduler localhost:1 --out " + str(tmp_path / "cc"), "--scheduler"),
    ]
    for argv, word in cases:
        rc, err = _rc(argv.split(), capsys)
        assert rc == 2, argv
        assert word in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, (argv, err)
