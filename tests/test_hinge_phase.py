"""The chain's hinge phase (ModelSettings.hinge_shift): where its hinges sit against the exit, with the rod's
physics unchanged, and ensembles over it (reduced.ensemble.members, over='hinge-phase')."""
import math

import numpy as np
import pytest

from mjsim import validation as v
from mjsim.builder import ModelSettings, build_model
from mjsim.engine import MujocoEngine
from mjsim.root import shorten_root
from mjsim.simulation import Simulation
from reduced import get_preset
from reduced.engine import OrbitStart, ReducedEngine
from reduced.ensemble import members
from reduced.parameters import ParameterError

P = get_preset("exp130")
LIGHT = P.replace(tip_mass=0.195, rod_mass=0.002, freq=2.5)


def test_zero_shift_is_the_grid_chain():
    st = ModelSettings()
    assert "hinge_shift" not in st.to_dict()          # records of the grid chain do not carry the field
    a = build_model(LIGHT, st, ell=0.45)
    b = build_model(LIGHT, st.replace(hinge_shift=0.0), ell=0.45)
    assert a.xml() == b.xml()
    assert np.array_equal(a.hinge_s, a.ds * np.arange(st.rigid_root_segments, st.n_segments))


@pytest.mark.parametrize("band", [None, (0.32, 0.5)])
def test_shift_moves_every_hinge_and_keeps_the_rod(band):
    st = ModelSettings(fine_band=band, hinge_shift=0.3)
    grid = build_model(LIGHT, st.replace(hinge_shift=0.0), ell=0.45)
    b = build_model(LIGHT, st, ell=0.45)
    ds_exit = b.ds if band is None else b.ds / st.fine_factor
    assert b.shift == pytest.approx(0.3 * ds_exit, rel=1e-12)
    np.testing.assert_allclose(b.hinge_s - grid.hinge_s, 0.3 * ds_exit, rtol=0, atol=1e-14)
    assert b.node_s[-1] == LIGHT.rod_length and b.node_s[0] == 0.0
    # same rod: total mass to round-off, and the rigid root's top (the ell cap) moved with the hinges
    assert b.model.body_mass.sum() == pytest.approx(grid.model.body_mass.sum(), rel=1e-12)
    assert b.ell_cap == pytest.approx(grid.ell_cap - 0.3 * ds_exit, rel=1e-12)
    # the tip segment is the one that shrinks; every hinge's stiffness is B over its dual cell
    dual = b.hinge_dual[-1]
    assert dual == pytest.approx(0.5 * (2 * (grid.node_s[-1] - grid.node_s[-2]) - 0.3 * ds_exit), rel=1e-12)
    k_last = b.model.jnt_stiffness[b.model.njnt - 1]
    assert k_last == pytest.approx(LIGHT.bending_stiffness / dual, rel=1e-12)


@pytest.mark.parametrize("bad", [-0.1, 1.0, 2.0, float("nan")])
def test_bad_shift_names_the_parameter(bad):
    with pytest.raises(ParameterError, match="hinge_shift"):
        ModelSettings(hinge_shift=bad)


def test_root_release_keeps_the_shift():
    st = ModelSettings(hinge_shift=0.5, rigid_root_segments=40)
    sim = Simulation(build_model(LIGHT, st, ell=0.3))
    new = shorten_root(sim, 0.45)
    assert new.built.settings.rigid_root_segments < 40 and new.built.settings.hinge_shift == 0.5
    # the hinges both models have sit at the same material points
    common = new.built.hinge_s[-len(sim.built.hinge_s):]
    np.testing.assert_allclose(common, sim.built.hinge_s, rtol=0, atol=1e-14)
    assert new.built.ell_cap == pytest.approx(LIGHT.rod_length - new.built.hinge_s[0], rel=1e-12)


@pytest.fixture(scope="module")
def static_profiles():
    """The static exit force over two cells (8.5 N tip load, ell = 0.4 m, ds = 10 mm) at sigma = 0 and 0.3,
    each fitted as a + b (ell - 0.4) + three harmonics of the cell."""
    L = 0.56
    p = P.replace(rod_length=L, rod_mass=P.rod_density * L)
    out = {}
    for sigma in (0.0, 0.3):
        r = v.eshelby_static(ell=0.4, tip_force=8.5, params=p, settings=ModelSettings(n_segments=56, hinge_shift=sigma),
                             n_cells=2, step=1e-3)
        assert r["n_unsettled"] == 0
        x = np.array(r["positions"]["ell"]) - 0.4
        k = 2 * math.pi / r["ds"]
        a = np.vstack([np.ones_like(x), x] + [g(n * k * x) for n in (1, 2, 3) for g in (np.cos, np.sin)]).T
        c, *_ = np.linalg.lstsq(a, np.array(r["positions"]["force"]), rcond=None)
        out[sigma] = (c, r["ds"])
    return out


@pytest.mark.slow
def test_static_detent_moves_with_the_hinges_and_nothing_else(static_profiles):
    """A hinge at arc length s crosses the exit at ell = L - s, so moving the hinges sigma ds toward the tip
    moves the cell detent to sigma ds shorter ell: first harmonic's phase -2 pi sigma (measured to 0.02 rad;
    bound 0.06 rad = 1 % of a cell), its amplitude and the smooth force unchanged (measured 0.1 %; bounds 3 %
    and 0.3 %, the settle tolerance's scatter). The opposite direction would give +2 pi sigma."""
    (c0, ds), (c1, _) = static_profiles[0.0], static_profiles[0.3]
    z0, z1 = complex(c0[2], c0[3]), complex(c1[2], c1[3])
    dphi = math.remainder(np.angle(z1) - np.angle(z0) + 2 * math.pi * 0.3, 2 * math.pi)
    assert abs(dphi) < 0.06
    assert abs(z1) == pytest.approx(abs(z0), rel=0.03)
    assert abs(z0) > 0.02 * c0[0]                        # there is a detent to move (measured 4.7 % of the mean)
    assert c1[0] == pytest.approx(c0[0], rel=0.003)


def test_hinge_phase_members():
    eng = MujocoEngine(settings=ModelSettings(fine_band=(0.32, 0.5)))
    start = OrbitStart(tip_offset=2e-9)
    got = members(eng, start, 4, over="hinge-phase")
    assert [e.model_settings().hinge_shift for e, _ in got] == [0.0, 0.25, 0.5, 0.75]
    assert all(s == start for _, s in got)
    assert all(e.model_settings().fine_band == (0.32, 0.5) for e, _ in got)
    assert got[0][0] == eng                           # member 0 is the unshifted chain (same store fingerprint)
    assert [s.tip_offset for _, s in members(eng, start, 3)] == pytest.approx([2e-9, 3e-9, 4e-9])
    with pytest.raises(ParameterError, match="hinges"):
        members(ReducedEngine(), start, 2, over="hinge-phase")
    with pytest.raises(ParameterError, match="over"):
        members(eng, start, 2, over="hinges")
    with pytest.raises(ParameterError, match="ensemble"):
        members(eng, start, 0, over="hinge-phase")


def test_hinge_phase_ensemble_runs_the_shifted_chains(tmp_path):
    """Two members at shifts 0 and 1/2 through the execution layer: both sustained for 1 s, their ell_mean
    apart (the shift changes the trajectory) by less than the cell detent could move a height (0.5 %)."""
    from reduced.ensemble import run_ensemble

    s = run_ensemble(MujocoEngine(), LIGHT, OrbitStart(), 1.0, 2, tmp_path, average_periods=2, over="hinge-phase",
                     jobs=1)
    assert s["over"] == "hinge-phase" and s["sustained"] == 2
    a, b = s["ell_mean_survivors"]["values"]
    assert a != b and abs(a / b - 1) < 0.005
