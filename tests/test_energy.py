"""The chain's dissipation audit: the energy the rod loses beyond the tip damper is the integrator's
numerical damping plus a little contact damping, and the integrator's part scales with the step; the contacts'
part measured on its own (mjsim.energy.exit_dissipation) closes the balance."""
import math

import pytest

from mjsim.energy import dissipation_audit, exit_dissipation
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


def test_the_audit_less_the_contacts_is_the_integrators_damping():
    # the contacts' dissipation measured by their own work (the audit's count, and exit_dissipation on nearly the
    # same trajectory) leaves the integrator's share: pi f h of the tip damper's work, measured within 6 % at h = 1e-4 and 4 % at
    # 5e-5 over these two periods; 10 %. What is left halves with h (2.02 measured; 5 %).
    from mjsim.builder import ModelSettings
    rest = {}
    for h in (1e-4, 5e-5):
        a = dissipation_audit(LIGHT, periods=2, settle_seconds=0.4, timestep=h)
        c = exit_dissipation(LIGHT, 2, settle_seconds=0.4, settings=ModelSettings(timestep=h), samples_per_period=40)
        seconds = 2 / LIGHT.freq
        assert c.outcome == "sustained" and len(c.power) == 80
        assert 0.0 < c.mean_power * seconds < a.dissipated
        # the audit's own count of the contacts is the same measure on nearly the same steps: its extra mj_forward
        # per step re-solves the contacts from a different warm start, which moves the unconverged solve (3.8 %
        # apart at h = 1e-4, 0.1 % at 5e-5); 5 %
        assert a.contacts == pytest.approx(c.mean_power * seconds, rel=0.05)
        rest[h] = a.dissipated - a.contacts
        assert rest[h] == pytest.approx(a.zeta_numerical / a.zeta * abs(a.work_damper), rel=0.10)
    assert rest[1e-4] / rest[5e-5] == pytest.approx(2.0, rel=0.05)


def test_exit_dissipation_bins_share_the_power_and_bad_input_is_named():
    from reduced.parameters import ParameterError
    c = exit_dissipation(LIGHT, 1, settle_seconds=0.2, samples_per_period=40)
    bins = c.drag_by_theta([0.0, 0.2, 0.4, 2.0])
    assert sum(share for _, _, share in bins) == pytest.approx(1.0)
    assert all(0.0 <= th < 2.0 for th, _, _ in bins)
    d = c.to_dict()
    assert d["mean_power"] == c.mean_power and len(d["power"]) == 40
    for kw, name in ((dict(periods=0), "periods"), (dict(samples_per_period=4), "samples_per_period"),
                     (dict(settle_seconds=-1.0), "settle_seconds")):
        args = dict(periods=1, settle_seconds=0.2, samples_per_period=40) | kw
        with pytest.raises(ParameterError, match=name):
            exit_dissipation(LIGHT, args.pop("periods"), **args)
