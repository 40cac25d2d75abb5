"""Where the guide touches the rod on its orbit (mjsim.reach)."""
import pytest

from mjsim.builder import GuideSettings, ModelSettings
from mjsim.reach import contact_reach
from reduced import get_preset
from reduced.parameters import ParameterError

LIGHT = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.0)


def test_capsule_lip_touches_the_free_rod_far_above_the_exit():
    """The default exit's flare is 50 mm tall, so nothing higher can touch the rod. The capsule exit's lip is a
    half circle of radius 0.6 m: on the 2 Hz orbit (N = 80, h = 1e-4 s) the swinging rod lies on it up to
    0.24 m above the exit, in 41 % of the samples (2.3 N on average). Bounds: the lip's reach above 0.1 m
    and in a fifth of the samples, far from either shape's measured value. The mesh exit, one geom whose top is
    the default's flare, reaches no higher than the default."""
    base = ModelSettings(n_segments=80, timestep=1e-4)
    ell = contact_reach(LIGHT, base, above=0.05)
    cap = contact_reach(LIGHT, base.replace(guide=GuideSettings(exit_shape="capsule")), above=0.05)
    one = contact_reach(LIGHT, base.replace(guide=GuideSettings(exit_shape="mesh")), above=0.05)
    assert ell.height_max < 0.05 and ell.far_fraction == 0.0
    assert one.height_max < 0.05 and one.far_fraction == 0.0     # the mesh exit's lip is the default's flare
    # so is its orbit: +0.24 % here over 4 periods of a quasi-periodic orbit (within 0.03 % over the cross-check's
    # 60 periods at 1.5-3.0 Hz); bound 0.5 %, a quarter of the capsule's lift
    assert abs(one.ell_mean / ell.ell_mean - 1.0) < 0.005
    assert cap.height_max > 0.1 and cap.far_fraction > 0.2 and cap.far_force > 0.5
    # the far touches lift the orbit (1.9 % here; +3.6 % against the reduced model in the cross-check's chain)
    assert cap.ell_mean > 1.01 * ell.ell_mean


def test_contact_reach_inputs_are_checked():
    with pytest.raises(ParameterError, match="periods"):
        contact_reach(LIGHT, ModelSettings(), periods=0)
