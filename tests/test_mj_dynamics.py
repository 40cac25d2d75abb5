"""Short dynamic cross-check with the reduced model in its own limit (the 40 s study with its ds
convergence is benchmarks/bench_light_rod.py; its output is benchmarks/bench_light_rod.txt)."""
import pytest

from reduced import get_preset
from reduced import dynamics
from reduced.analysis import window_stats
from mjsim.simulate import run_mujoco, reduced_orbit_state

#: ell_mean of the chain vs the reduced model over the same window: issue 3 asks 3 % at 40 s; the 40 s
#: runs measured +0.64 % (ds = 10 mm) and +0.75 % (ds = 5 mm).
ELL_MEAN_RTOL = 0.03
DURATION = 8.0   # [s]: 20 periods, ~10 s of wall time at N = 80


@pytest.mark.slow
def test_light_rod_stays_up_near_the_reduced_orbit():
    p = get_preset("B", tip_mass=0.195, rod_mass=0.002)
    ini, _ = reduced_orbit_state(p, 2000)
    t0 = ini.phase / p.omega
    red = dynamics.simulate(p, DURATION, ini, t_start=t0)
    mj = run_mujoco(p, DURATION, start="reduced", initial=ini, n_segments=80)
    assert mj.outcome == "sustained", mj.message
    n = int(DURATION * p.freq) - 2
    ref = window_stats(red.t, red.ell, p.freq, n)["ell_mean"]
    got = window_stats(mj.t, mj.ell, p.freq, n)["ell_mean"]
    assert got == pytest.approx(ref, rel=ELL_MEAN_RTOL)
    # the chain carries the weight through the guide's contact forces alone
    # (over DURATION the mean of m y'' is ~m |dv_y| / T, < 0.5 % of the weight)
    assert mj.extra["axial_contact_force"].mean() == pytest.approx((p.tip_mass + p.rod_mass) * p.gravity, rel=0.01)
