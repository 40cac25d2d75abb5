"""The rigid root: only the rod that can touch the guide is a chain of hinges (the speed of the default
model, benchmarks/bench_mujoco.txt). It must not change the physics, and it must give its segments back
when the rod climbs toward it."""
import math

import numpy as np
import pytest

import mjsim.simulate as S
from mjsim.builder import ModelSettings, build_model
from reduced import elastica, get_preset

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002)
#: From the same settled state, a 1 nm shift of the tip moves ell by 2.5e-8 m within 0.25 s (the chain's
#: rounding-level sensitivity); rebuilding with another root moves it by 1.2e-8-2.5e-8 m within 0.1 s
#: (measured). 1e-6 m is 40x that, far below the 1e-4 m a lost hinge rate or a misplaced body gives.
ROOT_TRANSFER_ATOL = 1e-6


@pytest.fixture(scope="module")
def settled():
    ini, _ = S.reduced_orbit_state(LIGHT, 300)
    ell_a = elastica.tip_state(ini.x, ini.y, LIGHT.bending_stiffness).ell
    h = LIGHT.period / (100 * math.ceil(LIGHT.period / 100 / 1e-4 - 1e-9))
    st = S.root_for(ModelSettings(n_segments=80, timestep=h), LIGHT, ell_a)
    sim = S.Simulation(build_model(LIGHT, st, ell=ell_a), 0.0)
    sim.set_reduced_state(ini.x, ini.y, ini.vx, ini.vy, t_start=(ini.phase % (2 * math.pi)) / LIGHT.omega)
    assert sim.step(5000)
    return sim


def test_default_root_leaves_root_inner_length_of_chain_inside(settled):
    b = settled.built
    inner = (LIGHT.rod_length - b.ell0) - b.settings.rigid_root_segments * b.ds
    assert b.settings.root_inner_length <= inner < b.settings.root_inner_length + b.ds


@pytest.mark.parametrize("n_new", [20, 10])
def test_shorter_root_carries_the_state_exactly(settled, n_new):
    other = S.shorten_root(settled, LIGHT.rod_length - n_new * settled.built.ds)
    assert other.built.settings.rigid_root_segments == n_new
    same = S.Simulation(settled.built, 0.0)
    same.set_state(settled.get_state())
    same.d.qacc_warmstart[:] = settled.d.qacc_warmstart
    assert other.ell == pytest.approx(same.ell, abs=1e-12)
    assert np.allclose(other.d.site_xpos[other.m.site("tip").id], same.d.site_xpos[same.m.site("tip").id], atol=1e-12)
    err = 0.0
    for _ in range(25):      # 0.1 s
        assert same.step(40) and other.step(40)
        err = max(err, abs(same.ell - other.ell))
    assert err < ROOT_TRANSFER_ATOL


def test_root_is_released_when_the_rod_climbs():
    """With 2 cm of chain inside, the light rod's ell swing (~0.42-0.47 m) reaches the root's top: the run
    must shorten the root instead of stopping."""
    r = S.run_mujoco(LIGHT, 2.0, start="reduced", settle_periods=300,
                     settings=ModelSettings(n_segments=80, root_inner_length=0.02))
    hist = r.metadata["rigid_root_history"]
    assert r.outcome == "sustained"
    assert len(hist) >= 2 and all(b[1] < a[1] for a, b in zip(hist, hist[1:]))
    assert r.ell.max() < r.metadata["ell_cap"]
