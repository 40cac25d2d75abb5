"""Ensembles of perturbed starts through the CLI: survival, distributions, and the reduced model's
insensitivity to rounding-level perturbations (its edges do not move; the chain's do)."""
import json

import pytest

from mjsim.cli import main
from reduced.engine import HoldStart, OrbitStart
from reduced.ensemble import perturbed, survival
from reduced.parameters import ParameterError


def test_perturbed_starts_are_reproducible_and_refused_where_meaningless():
    assert perturbed(OrbitStart(), 3).tip_offset == pytest.approx(3e-9)
    assert perturbed(OrbitStart(tip_offset=1e-6), 2, 1e-8).tip_offset == pytest.approx(1e-6 + 2e-8)
    with pytest.raises(ParameterError, match="perturbed"):
        perturbed(HoldStart(), 1)
    t, f = survival([None, 2.0, 5.0, None], 10.0, n=11)
    assert f[0] == 1.0 and f[3] == 0.75 and f[-1] == 0.5


def test_run_ensemble_cli(tmp_path, capsys):
    out = tmp_path / "ens"
    rc = main(f"run --engine reduced --system B --freq 2.5 --start orbit --duration 20 --average-periods 20 "
              f"--ensemble 3 --jobs 1 --out {out} --json".split())
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["members"] == 3 and d["sustained"] == 3 and d["fraction_sustained"] == 1.0
    for f in ("ensemble.json", "results.csv", "survival.png", "manifest.json"):
        assert (out / f).exists()
    lm = d["ell_mean_survivors"]
    # the reduced orbit is periodic and attracting: 1e-9 m at the tip changes ell_mean by < 1e-8 m
    assert lm["max"] - lm["min"] < 1e-8


def test_protocol_ensemble_reduced_edges_do_not_move(tmp_path, capsys):
    out = tmp_path / "pe"
    rc = main(f"protocol frequency --engine reduced --system B --freq 3.4 --freq-stop 4.5 --freq-step 0.05 "
              f"--step-seconds 15 --hold-seconds 60 --start orbit --ensemble 3 --jobs 1 --out {out} --json".split())
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    fc = d["freq_critical"]
    assert fc["n"] == 3 and fc["min"] == fc["max"]          # rounding-level starts: the same edge
    assert 3.5 <= fc["median"] <= 3.8                        # the island's upper edge (paper: ~3.6 Hz)


def test_ensemble_needs_out(capsys):
    rc = main("run --engine reduced --duration 1 --ensemble 2".split())
    assert rc == 2 and "--out" in capsys.readouterr().err
