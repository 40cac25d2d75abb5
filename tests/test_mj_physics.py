"""MuJoCo chain against closed forms: clamped elastica, Euler-Bernoulli frequency, free fall, and the
emergent configurational force at one load (the full table is benchmarks/bench_eshelby.py)."""
import pytest

from reduced import get_preset
from mjsim.builder import GuideSettings, ModelSettings
from mjsim import validation as v

#: Clamped static tip deflection vs the exact elastica: issue 3 asks 1 %; the half-offset hinge layout
#: is O(1/n^2) (n = ell/ds >= 20 here).
STATIC_RTOL = 0.01
#: First natural frequency vs Euler-Bernoulli: issue 3 asks 1 %.
FREQ_RTOL = 0.01
#: Free-fall time: issue 3 asks 2 %.
FALL_RTOL = 0.02
#: Static emergent force: cell average within 2 % of P sin(theta_L); detent below 10 % (issue 3).
ESHELBY_MEAN_RTOL = 0.02
ESHELBY_DETENT_MAX = 0.10

P = get_preset("exp130")


@pytest.mark.parametrize("tip_force", [1.0, 5.0])
def test_clamped_static_deflection_matches_elastica(tip_force):
    ell = 0.4
    ref = v.elastica_cantilever(ell, tip_force, P.bending_stiffness)
    errs = []
    for n in (40, 80):   # ds = 20, 10 mm
        got = v.cantilever_static(P, ell, tip_force, ModelSettings(n_segments=n))
        assert got["settled"]
        errs.append(abs(got["x_tip"] / ref["x_tip"] - 1))
        assert got["theta_tip"] == pytest.approx(ref["theta_tip"], rel=STATIC_RTOL)
    assert errs[-1] < STATIC_RTOL
    assert errs[-1] <= errs[0] + 1e-6   # converges (or is already at round-off) as ds shrinks


def test_clamped_first_frequency_matches_euler_bernoulli():
    ell = 0.4
    ref = v.euler_bernoulli_frequency(ell, P.bending_stiffness, P.rod_density, P.tip_mass)
    errs = []
    for n in (40, 80):
        got = v.cantilever_frequency(P, ell, ModelSettings(n_segments=n))
        errs.append(abs(got["eigen"] / ref - 1))
        assert got["time"] == pytest.approx(ref, rel=FREQ_RTOL)
    assert errs[-1] < FREQ_RTOL
    assert errs[-1] < errs[0]


def test_free_fall_injection_time():
    got = v.free_fall_time(P, ell0=0.43, settings=ModelSettings(n_segments=80))
    assert got["mujoco"] == pytest.approx(got["exact"], rel=FALL_RTOL)


@pytest.fixture(scope="module")
def eshelby_5n():
    return v.eshelby_static(ell=0.4, tip_force=5.0, n_cells=1)


#: Loads of the issue's range theta_tip ~ 0.1-0.6 rad at ell = 0.4 m (benchmarks/bench_eshelby.txt has two
#: cells and ds = 5 mm too); 5 N is the fixture above.
LOADS = [1.8, 8.5, 12.0]
#: The sampled force and the potential's slope agree to 0.2-0.4 % on a continuous equilibrium branch
#: (measured); a snap-through releases energy between two samples and opens a gap of ~10 %.
SNAP_GAP_MAX = 0.02


@pytest.mark.slow
def test_static_emergent_force_cell_average(eshelby_5n):
    assert eshelby_5n["n_unsettled"] == 0
    assert abs(eshelby_5n["mean_rel_error"]) < ESHELBY_MEAN_RTOL


@pytest.mark.slow
@pytest.mark.parametrize("load", LOADS)
def test_static_emergent_force_cell_average_across_loads(load):
    r = v.eshelby_static(ell=0.4, tip_force=load, n_cells=1)
    assert r["n_unsettled"] == 0
    assert abs(r["mean_rel_error"]) < ESHELBY_MEAN_RTOL
    # the guide is conservative: the potential released per unit length is P sin(theta_L) as well
    assert abs(r["energy_rel_error"]) < ESHELBY_MEAN_RTOL
    assert abs(r["force_energy"] - r["force_mean"]) / r["force_exact"] < SNAP_GAP_MAX


@pytest.mark.slow
def test_static_snap_through_detected_with_overlapping_wall():
    """Walls topped 2 mm below the flare vertex (the previous default): a node pressing into the wall also
    presses into the flare's lower half and then loses the wall abruptly. The chain snaps once per cell;
    the sampled force misses that energy (-10 % at 1.8 N) while the potential still releases P sin(theta_L)."""
    r = v.eshelby_static(ell=0.4, tip_force=1.8, n_cells=1,
                         settings=ModelSettings(n_segments=55, guide=GuideSettings(wall_top=-0.002)))
    assert abs(r["energy_rel_error"]) < ESHELBY_MEAN_RTOL
    assert (r["force_energy"] - r["force_mean"]) / r["force_exact"] > 3 * SNAP_GAP_MAX


@pytest.mark.slow
def test_detent_mechanism_one_node_at_low_load():
    """Why the detent is large at low load (models/README.md): between hinge crossings only nodes on the
    curved flare push axially; at 1.8 N at most one does at a time (none over part of the cell, where the
    held force drops to ~0), at 12 N the rod wraps the flare and two to four share the release."""
    low = v.eshelby_static(ell=0.4, tip_force=1.8, n_cells=1)
    high = v.eshelby_static(ell=0.4, tip_force=12.0, n_cells=1)
    assert low["axial_contacts_min"] == 0 and low["axial_contacts_max"] == 1
    assert min(low["positions"]["force"]) < 0.05 * low["force_mean"]
    assert high["axial_contacts_min"] >= 2


_DETENT_OPEN = pytest.mark.xfail(strict=True, reason="open: with rigid contacts a node unloads over "
                                 "~sqrt(2 R_f pen) + theta_0 R_f of travel, far below ds at low loads, so one node "
                                 "at a time releases the energy (benchmarks/bench_eshelby.txt)")


@pytest.mark.slow
@pytest.mark.parametrize("load", [pytest.param(1.8, marks=_DETENT_OPEN), pytest.param(5.0, marks=_DETENT_OPEN),
                                  8.5, 12.0])
def test_static_emergent_force_detent(load, eshelby_5n):
    r = eshelby_5n if load == 5.0 else v.eshelby_static(ell=0.4, tip_force=load, n_cells=1)
    assert r["detent_peak_to_peak_rel"] < ESHELBY_DETENT_MAX
