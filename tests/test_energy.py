"""The chain's dissipation audit: the energy the rod loses beyond the tip damper is the integrator's
numerical damping plus a little contact damping, and the integrator's part scales with the step."""
import math

import pytest

from mjsim.energy import dissipation_audit
from reduced.parameters import get_preset

LIGHT = get_preset("B", tip_mass=0.195, rod_mass=0.002, freq=2.5)


def test_extra_dissipation_is_the_integrators_and_halves_with_h():
    a = dissipation_audit(LIGHT, periods=2, settle_seconds=0.4, timestep=1e-4)
    b = dissipation_audit(LIGHT, periods=2, settle_seconds=0.4, timestep=5e-5)
    assert a.work_damper < 0 and a.dissipated > 0
    # zeta_num = pi f h (free decay of the clamped chain, benchmarks/bench_validation.txt); the contacts add
    # 1.0-1.4e-4 over 8 periods at 2.0-3.0 Hz: allow 0 to +50 % of zeta_num over two short periods
    for x in (a, b):
        assert x.zeta_numerical <= x.zeta_extra <= 1.5 * x.zeta_numerical + 2e-4, x
    assert a.zeta_numerical == pytest.approx(math.pi * 2.5 * a.timestep)
    assert a.zeta_extra - b.zeta_extra == pytest.approx(a.zeta_numerical - b.zeta_numerical, abs=2.5e-4)


def test_settings_replace_n_segments_and_timestep():
    # the graded chains' audits go through ``settings``: for the uniform chain it is the same run
    from mjsim.builder import ModelSettings
    a = dissipation_audit(LIGHT, periods=1, settle_seconds=0.2, n_segments=40, timestep=1e-4)
    b = dissipation_audit(LIGHT, periods=1, settle_seconds=0.2, settings=ModelSettings(n_segments=40))
    assert b.n_segments == 40 and b.dissipated == a.dissipated and b.work_sleeve == a.work_sleeve
