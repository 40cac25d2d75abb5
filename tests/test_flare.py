"""The flare extension of the reduced model (reduced.flare): the rod wrapping a curved exit."""
import numpy as np
import pytest

from reduced import get_preset
from reduced.dynamics import _flare_force, _force, _table_arrays, _wrapped_excess
from reduced.engine import OrbitStart, ReducedEngine
from reduced.flare import Flare
from reduced.parameters import ParameterError

LIGHT = get_preset("B").replace(tip_mass=0.195, rod_mass=0.002, freq=2.5)
#: The cross-check's light rod at 2 Hz, where the capsule exit's chain was measured (mjsim.reach).
LIGHT2 = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002, freq=2.0)
TABLE = _table_arrays()
B = LIGHT.bending_stiffness


def test_no_wrap_is_the_sharp_exit():
    """A flare curved more than the orbit's exit (1/R_f = 5 1/m against at most 2.3 1/m) is never wrapped:
    the model is the paper's to rounding (1e-12 m over 5 s)."""
    a = ReducedEngine().run(LIGHT, 5.0, OrbitStart())
    b = ReducedEngine(flare=Flare(radius=0.2)).run(LIGHT, 5.0, OrbitStart())
    assert np.abs(a.ell - b.ell).max() < 1e-12


def test_wrapping_force_is_conservative_and_mirror_symmetric():
    """Where the rod wraps the default flare (tip at x = 0.14 m, y = 0.40 m: ell 0.27 mm longer than through
    the sharp exit), the tip force is still the gradient of an energy: its work around a 1 cm circle is
    zero to rounding (1e-12 of the scale |N| 2 pi r), and mirroring the tip mirrors the force."""
    fl = Flare().as_array()
    f = _flare_force(0.14, 0.40, B, fl, *TABLE)
    assert f[2] - _force(0.14, 0.40, B, *TABLE)[2] > 1e-4          # it wraps here
    m = _flare_force(-0.14, 0.40, B, fl, *TABLE)
    assert m[0] == pytest.approx(-f[0], rel=1e-14) and m[1] == pytest.approx(f[1], rel=1e-14)
    th = np.linspace(0.0, 2 * np.pi, 4001)
    xs, ys = 0.14 + 0.01 * np.cos(th), 0.40 + 0.01 * np.sin(th)
    F = np.array([_flare_force(x, y, B, fl, *TABLE)[:2] for x, y in zip(xs, ys)])
    work = np.sum(0.5 * (F[1:, 0] + F[:-1, 0]) * np.diff(xs) + 0.5 * (F[1:, 1] + F[:-1, 1]) * np.diff(ys))
    assert abs(work) < 1e-12 * np.abs(F).max() * 2 * np.pi * 0.01


def test_flare_raises_the_light_rods_height():
    """The default guide's flare (R_f = 0.6 m, 50 mm) lifts the 2.5 Hz orbit's ell_mean by +0.476 % (last
    60 periods of 40 s from the settled orbit; the value benchmarks and the cross-check's error budget
    use: a changed model fails here)."""
    n = 60 * 100
    a = ReducedEngine().run(LIGHT, 40.0, OrbitStart())
    b = ReducedEngine(flare=Flare()).run(LIGHT, 40.0, OrbitStart())
    assert b.outcome == "sustained"
    assert (b.ell[-n:].mean() / a.ell[-n:].mean() - 1) * 100 == pytest.approx(0.476, abs=0.005)


def test_flare_inputs_are_checked():
    with pytest.raises(ParameterError, match="radius"):
        Flare(radius=0.0)
    with pytest.raises(ParameterError, match="height"):
        Flare(height=0.6)
    with pytest.raises(ParameterError, match="flare"):
        ReducedEngine(flare=Flare()).run(LIGHT.replace(lumping="elastica"), 0.2, OrbitStart())


def test_tall_flare_wraps_without_leaving_the_model():
    """A flare as tall as the capsule's lip (c = 0.5 m) keeps the 2 Hz orbit (before, bracketing the separation
    at 0.999 c put the tip beyond the family there and stopped the run at once), and the taller the flare, the
    higher the orbit: +0.41 / +1.42 / +2.90 % at c = 0.05 / 0.2 / 0.5 m over the last 60 periods of 40 s
    (the heights strictly increase, and the tallest stays below the chain's +3.6 %)."""
    n = 60 * 100
    base = ReducedEngine().run(LIGHT2, 40.0, OrbitStart()).ell[-n:].mean()
    rises = []
    for c in (0.05, 0.2, 0.5):
        r = ReducedEngine(flare=Flare(0.6, c)).run(LIGHT2, 40.0, OrbitStart())
        assert r.outcome == "sustained"
        rises.append(r.ell[-n:].mean() / base - 1.0)
    assert rises[0] < rises[1] < rises[2] < 0.036
    assert rises[2] == pytest.approx(0.0290, abs=0.001)


def test_wrapped_arc_length():
    """ell counts the wrapped arc, not its height: the arc of the flare ellipse from the vertex to z exceeds z by
    the integral of sqrt(1 + g'^2) - 1, which the kernel's 8-point Gauss rule gives within 1e-9 of itself
    against a 200001-point trapezoid (3.4e-3 m at 0.19 m up a 0.5 m flare; 5e-6 m at the default flare's
    largest wrap, 21 mm)."""
    for radius, c, z in ((0.6, 0.5, 0.19), (0.6, 0.5, 0.05), (0.6, 0.05, 0.021)):
        a = c * c / radius
        zz = np.linspace(0.0, z, 200001)
        s = zz / c
        gp = a * s / (c * np.sqrt(1.0 - s * s))
        ref = np.trapezoid(np.sqrt(1.0 + gp * gp) - 1.0, zz)
        assert _wrapped_excess(z, a, c) == pytest.approx(ref, rel=1e-9)
    assert _wrapped_excess(0.19, 0.25 / 0.6, 0.5) == pytest.approx(3.4e-3, rel=0.01)
