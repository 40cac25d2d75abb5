import math

import pytest

from reduced import PRESETS, ParameterError, SystemParameters, get_preset


def test_presets_match_the_paper():
    assert get_preset("A").mass == pytest.approx(0.1) and get_preset("A").zeta == 0.02
    assert get_preset("B").mass == pytest.approx(0.197) and get_preset("B").zeta == 0.005
    # exp130 under the paper's lumping is System B's mass: m = m_L + gamma L = 0.130 + 0.067
    assert get_preset("exp130").mass == pytest.approx(get_preset("B").mass)
    assert get_preset("exp303").mass == pytest.approx(0.370)
    for p in PRESETS.values():
        assert p.bending_stiffness == 1.4363 and p.rod_length == 0.8 and p.u_amp == 0.005


def test_lumping_rules():
    p = get_preset("exp130")
    assert p.replace(lumping="none").mass == pytest.approx(0.130)
    assert p.replace(lumping=0.0158).mass == pytest.approx(0.1458)
    assert p.rod_density == pytest.approx(0.067 / 0.8)


@pytest.mark.parametrize("field, value", [
    ("bending_stiffness", -1.0), ("bending_stiffness", 0.0), ("rod_length", 0.0), ("zeta", -0.1),
    ("freq", 0.0), ("u_amp", -1e-3), ("tip_mass", -0.1), ("gravity", math.nan), ("lumping", "half"),
    ("rod_weight", 1.5), ("rod_weight", -0.1), ("rod_weight", math.nan),
])
def test_rejects_unphysical_values_naming_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        get_preset("B", **{field: value})


def test_zero_effective_mass_is_rejected():
    with pytest.raises(ParameterError, match="effective mass"):
        SystemParameters(tip_mass=0.0, rod_mass=0.0)


def test_unknown_preset():
    with pytest.raises(ParameterError, match="system"):
        get_preset("C")


def test_rod_weight_weighs_tip_and_a_share_of_the_rod():
    """w = rod_weight: the tip-model rules weigh m_L + w Delta m through g_w = g (m_L + w Delta m) / m; the
    physical rod (w = 1) keeps g and leaves the field out of its record (store fingerprints unchanged)."""
    p = get_preset("exp130")
    assert p.weight_gravity == p.gravity and "rod_weight" not in p.to_dict()
    for rule, dm in (("paper", 0.067), ("rayleigh", 0.067), ("none", 0.0), (0.01, 0.01)):
        q = p.replace(lumping=rule, rod_weight=0.25)
        assert q.mass * q.weight_gravity == pytest.approx((0.130 + 0.25 * dm) * 9.81, rel=1e-14)
        assert q.to_dict()["rod_weight"] == 0.25
        assert SystemParameters.from_dict(q.to_dict()) == q


def test_damper_mass_paper_sizes_every_rule_s_damper_with_the_lumped_mass():
    """damper_mass='paper': c = 2 zeta sqrt(3 (m_L + gamma L) B / ell^3) under every rule; 'rule' (default,
    left out of records) keeps each rule's lateral mass."""
    p = get_preset("exp130", lumping="rayleigh")
    assert p.damper_mass_coefficients == p.lateral_mass_coefficients != (0.197, 0.0)
    assert "damper_mass" not in p.to_dict()
    for rule in ("paper", "rayleigh", "elastica", "none"):
        q = p.replace(lumping=rule, damper_mass="paper")
        assert q.damper_mass_coefficients == pytest.approx((0.197, 0.0))
        assert SystemParameters.from_dict(q.to_dict()).damper_mass_coefficients == q.damper_mass_coefficients
    with pytest.raises(ParameterError, match="damper_mass"):
        p.replace(damper_mass="lateral")
    # under the paper's rule both are the paper's damper: one record, so stores keep their fingerprints
    assert p.replace(lumping="paper", damper_mass="paper").to_dict() == p.replace(lumping="paper").to_dict()
