"""The CLI contract of issue 2: keys, files, exit codes, one-line errors."""
import json
import subprocess
import sys

import pytest

from mjsim.cli import main


def _json(capsys, argv):
    rc = main(argv)
    out = capsys.readouterr().out
    assert rc == 0
    return json.loads(out)


def test_asymptotics_json(capsys):
    d = _json(capsys, "asymptotics --mass 0.2 --bending-stiffness 1.5 --freq 5 --u-amp 0.005 --json".split())
    for key in ("ell_c", "ell_m_plus", "ell_m_minus", "sigma", "rho_plus", "rho_minus", "eps_theta_minus",
                "eps_ell_minus"):
        assert key in d
    assert d["ell_m_minus"] / d["ell_m_plus"] == pytest.approx(1.056, abs=5e-4)


def test_run_reduced(capsys, tmp_path):
    d = _json(capsys, f"run --engine reduced --system B --freq 2.5 --duration 60 --out {tmp_path} --json".split())
    assert d["outcome"] == "sustained" and d["regime"] in ("P", "QP")
    assert 0.40 < d["ell_min"] < d["ell_mean"] < d["ell_max"] < 0.48
    for f in ("run.npz", "run.json", "summary.json", "time_series.png", "phase_portraits.png", "spectra.png"):
        assert (tmp_path / f).exists()
    from reduced import SimulationResult
    r = SimulationResult.load(tmp_path / "run")
    assert r.params.freq == 2.5 and r.outcome == "sustained" and len(r.t) == len(r.ell)


def test_sweep_contract(capsys, tmp_path):
    d = _json(capsys, (f"sweep --engine reduced --system A --freq-start 28.5 --freq-stop 26 --freq-step 0.05 "
                       f"--settle-periods 200 --out {tmp_path} --json").split())
    for key in ("last_sustained_freq", "lost_at_freq", "lost_outcome", "regime_changes"):
        assert key in d
    assert d["lost_at_freq"] is not None and d["lost_outcome"] in ("injected", "ejected")
    assert d["regime_changes"][-1]["to"] in ("IN", "EJ") and d["regime_changes"][-1]["freq"] == d["lost_at_freq"]
    assert (tmp_path / "bifurcation.png").exists()
    rows = (tmp_path / "sweep.csv").read_text().splitlines()
    assert rows[0].startswith("freq,regime,ell_mean,ell_min,ell_max,poincare_spread")
    assert json.loads((tmp_path / "summary.json").read_text())["lost_at_freq"] == d["lost_at_freq"]


def test_overrides_reach_the_parameters(capsys):
    d = _json(capsys, "run --system exp130 --tip-mass 0.2 --rod-mass 0.01 --lumping none --zeta 0.01 "
                      "--u-amp 0.004 --freq 3 --bending-stiffness 1.2 --rod-length 0.7 --duration 1 --json".split())
    p = d["params"]
    assert (p["tip_mass"], p["rod_mass"], p["lumping"], p["zeta"], p["u_amp"], p["freq"], p["bending_stiffness"],
            p["rod_length"]) == (0.2, 0.01, "none", 0.01, 0.004, 3.0, 1.2, 0.7)
    assert p["mass"] == 0.2


@pytest.mark.parametrize("argv, word", [
    ("asymptotics --mass 0 --json", "--mass"),
    ("run --system B --bending-stiffness -1", "bending_stiffness"),
    ("run --system Z", "system"),
    ("sweep --system A --freq-start 32 --freq-stop 26 --freq-step -0.05", "--freq-step"),
    ("sweep --system A --freq-start 32 --freq-stop 26 --freq-step 0", "--freq-step"),
    ("run --system B --duration 0", "--duration"),
    ("run --system B --zeta -1", "zeta"),
    ("run --system exp130 --rod-weight 2", "rod_weight"),
    ("run --system B --lumping half", "--lumping"),
    ("run --system B --freq abc", "--freq"),
    ("sweep --system A --freq-stop 26", "--freq-start"),
    ("run --mass 0.2 --lumping 0.05", "--mass"),
    ("protocol amplitude --system A --freq 30 --u-start -0.001", "--u-start"),
    ("protocol amplitude --system A --freq 30 --u-start nan", "--u-start"),
    ("protocol frequency --system A --freq 30", "--freq-stop"),
    ("critical-curve --system A --u-max nan", "--u-max"),
    ("critical-curve --system A --settle-periods 0", "--settle-periods"),
    ("asymptotics --freq 1e-300", "range"),
    ("run --system B --freq 0.5", "freq"),
    ("run --engine mujoco --hinge-shift 1 --duration 1", "--hinge-shift"),
    ("crosscheck --fine-band 0.7,0.3 --out /tmp/sleeve_x", "--fine-band"),
    ("crosscheck --fine-band wide --out /tmp/sleeve_x", "--fine-band"),
    ("crosscheck --pull-ells 0.1 --out /tmp/sleeve_x", "--pull-ells"),
    ("crosscheck --pull-ells 0.4,x --out /tmp/sleeve_x", "--pull-ells"),
    ("crosscheck --pull-loads 2,x --out /tmp/sleeve_x", "--pull-loads"),
    ("crosscheck --pull-loads 2,40 --out /tmp/sleeve_x", "--pull-loads"),
    ("crosscheck --pull-loads 1,2,3,4,5,6,7,8,9 --out /tmp/sleeve_x", "--pull-loads"),
    ("crosscheck --pull-ells 0.3,0.4,0.5,0.6,0.62 --out /tmp/sleeve_x", "--pull-ells"),
    ("crosscheck --rule-damper lateral --out /tmp/sleeve_x", "--rule-damper"),
    ("protocol frequency --freq-stop 3 --ensemble 2 --ensemble-over hinge-phase --out /tmp/sleeve_x", "--engine mujoco"),
    ("run --engine mujoco --hinge-shift 0.5 --ensemble 2 --ensemble-over hinge-phase --out /tmp/sleeve_x",
     "--hinge-shift"),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, word):
    try:
        rc = main(argv.split())
    except SystemExit as e:       # argparse's own errors
        rc = e.code
    assert rc == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err


def test_out_must_not_be_a_file(capsys, tmp_path):
    f = tmp_path / "a_file"
    f.write_text("x")
    assert main(["run", "--duration", "1", "--out", str(f)]) == 2
    assert "--out" in capsys.readouterr().err


def test_short_run_is_undetermined_and_json_is_strict(capsys):
    d = _json(capsys, "run --system A --duration 0.1 --json".split())
    assert d["outcome"] == "sustained" and d["regime"] == "UN"
    d = _json(capsys, "asymptotics --system B --u-amp 0 --json".split())
    assert d["appendix"]["large_eps_ell"]["ell_m"] is None      # inf -> null, valid JSON


def test_no_traceback_from_the_console_entry_point():
    p = subprocess.run([sys.executable, "-m", "mjsim.cli", "run", "--system", "B", "--freq", "-2"],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert "freq" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_protocols_and_critical_curve(capsys, tmp_path):
    d = _json(capsys, ("protocol amplitude --system A --freq 30 --u-amp 0.005 --u-step 0.001 --step-seconds 1 "
                       f"--hold-seconds 1 --out {tmp_path / 'amp'} --json").split())
    assert d["kind"] == "amplitude" and 0 < d["u_amp_critical"] < 0.005
    assert (tmp_path / "amp" / "protocol.json").exists()
    d = _json(capsys, ("protocol frequency --system A --freq 27 --freq-stop 25 --freq-step 0.25 --step-seconds 1 "
                       "--hold-seconds 1 --json").split())
    assert d["kind"] == "frequency" and 25 <= d["freq_critical"] < 27
    d = _json(capsys, ("critical-curve --system A --freq-start 31 --freq-stop 30 --freq-step 1 --u-start 0.005 "
                       f"--u-step 0.001 --step-seconds 3 --hold-seconds 1 --settle-periods 100 --out {tmp_path / 'cc'} "
                       "--json").split())
    assert len(d["points"]) == 2 and all(0 <= p["u_amp_critical"] < 0.005 for p in d["points"])
    assert (tmp_path / "cc" / "critical_curve.png").exists() and (tmp_path / "cc" / "critical_curve.csv").exists()


def test_main_job_on_a_short_range(capsys, tmp_path):
    d = _json(capsys, ("bifurcation --high-start 28.3 --high-stop 28.1 --island-start 2.5 --island-up-stop 2.6 "
                       f"--island-down-stop 2.4 --settle-periods 100 --island-settle-periods 100 --out {tmp_path} "
                       "--json").split())
    assert set(d["branches"]) == {"high", "island_up", "island_down"}
    for name in ("bifurcation_high.png", "bifurcation_island.png", "summary.json", "high/sweep.csv"):
        assert (tmp_path / name).exists()


def test_resume_reads_a_finished_ensemble_back(capsys, tmp_path):
    """--resume DIR continues the store --out DIR started: nothing that finished runs again (counted by the
    execution summary), and a directory that holds no study, or a single run, is refused with exit 2."""
    argv = "run --system B --freq 2.5 --duration 2 --ensemble 2 --jobs 1 --json".split()
    assert main(argv + ["--out", str(tmp_path / "ens")]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(argv + ["--resume", str(tmp_path / "ens")]) == 0
    again = json.loads(capsys.readouterr().out)
    assert first["execution"]["resumed"] == 0 and again["execution"]["resumed"] == 2
    assert again["outcomes"] == first["outcomes"]
    assert main(argv + ["--resume", str(tmp_path / "none")]) == 2
    assert main("run --system B --duration 1 --resume".split() + [str(tmp_path / "ens")]) == 2
    assert "--resume" in capsys.readouterr().err


def test_fold_contract(capsys, tmp_path):
    """`sleeve fold`: the branch end, its harmonic balance and normal form, the protocol against them, and the
    files; the numbers are those of the library calls (the light rod's fold at 1.062 Hz, lost at 1.15 Hz)."""
    d = _json(capsys, (f"fold --tip-mass 0.195 --rod-mass 0.002 --freq 1.5 --out {tmp_path} --json").split())
    end, nf, pr = d["branch_end"], d["normal_form"], d["protocol"]
    assert end["end"] == "fold" and end["freq"] == pytest.approx(1.0619, abs=1e-3)
    assert abs(nf["freq_fold"] - end["freq"]) < 2 * end["resolution"]
    assert d["harmonic_balance"]["ell"] == pytest.approx(end["ell_mean"], rel=0.01)
    assert (pr["lost_at"], pr["outcome"]) == (1.15, "injected") and pr["rate"] == pytest.approx(0.05 / 15)
    assert pr["normal_form_ramp_escape"] < end["freq"] < pr["lost_at"]
    assert d["params"]["tip_mass"] == 0.195
    import csv
    rows = list(csv.DictReader(open(tmp_path / "branch.csv")))
    assert float(rows[0]["freq"]) == 1.5 and float(rows[-1]["freq"]) == pytest.approx(end["freq"])
    assert (tmp_path / "fold.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "summary.json").read_text())["branch_end"] == end


@pytest.mark.parametrize("argv, needle", [("--freq-stop -1", "--freq-stop"), ("--step-seconds 0", "--step-seconds"),
                                          ("--hold-seconds -5", "--hold-seconds"),
                                          ("--freq-stop 1.5", "--freq-stop"), ("--freq-stop 4.5", "--freq-stop"),
                                          ("--resolution 0.05", "resolution")])
def test_fold_refuses_bad_input_with_exit_2(capsys, tmp_path, argv, needle):
    rc = main(f"fold --freq 1.5 --out {tmp_path} {argv}".split())
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and "Traceback" not in err


def test_fold_refuses_an_unwritable_out(capsys, tmp_path):
    (tmp_path / "f").write_text("")
    rc = main(f"fold --out {tmp_path / 'f'}".split())
    assert rc == 2 and "--out" in capsys.readouterr().err


def test_every_command_renders_its_help():
    """argparse formats each help string with %: a bare % in one (e.g. '3.6 %') breaks that command's --help."""
    from mjsim.cli import build_parser
    ap = build_parser()
    sub = next(a for a in ap._actions if a.dest == "command")
    assert len(sub.choices) > 5
    for name, parser in sub.choices.items():
        assert parser.format_help(), name


def test_exit_shape_choices_are_the_builders():
    """The CLI lists the exits without importing MuJoCo (its render backend must be chosen first); the list
    must stay the builder's."""
    from mjsim.builder import EXIT_SHAPES
    from mjsim.cli import build_parser
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    opt = next(a for a in sub.choices["crosscheck"]._actions if a.dest == "exit_shape")
    assert tuple(opt.choices) == EXIT_SHAPES and opt.default == EXIT_SHAPES[0]
