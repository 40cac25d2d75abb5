"""The exit's sliding drag by pull-through (mjsim.pull): the static force, the energy identity, bad input."""
import math

import pytest

from mjsim.builder import ModelSettings
from mjsim.pull import exit_pull_through, exit_ds_at
from reduced.parameters import ParameterError, get_preset

LIGHT = get_preset("B", tip_mass=0.195, rod_mass=0.002)
COARSE = ModelSettings(n_segments=80, timestep=1e-4)
KW = dict(cells=2, settle_time=0.5)


@pytest.fixture(scope="module")
def pulls():
    """The coarse chain pulled at 0.1 m/s under P = 4 N, without and with hinge damping c = 2e-4 s (the first with
    its dissipation resolved by height)."""
    r0 = exit_pull_through(LIGHT, COARSE, 0.44, 4.0, 0.1, profile=True, **KW)
    rc = exit_pull_through(LIGHT, COARSE.replace(hinge_damping=2e-4), 0.44, 4.0, 0.1, **KW)
    return r0, rc


def test_pull_keeps_the_static_force(pulls):
    # the mean of the two directions is the static force P sin theta_L of any frictionless guide; 1 %: the cell
    # average of the 10 mm chain's detent is within 0.2 % of it statically, and drag * v is ~1 % of it here
    r0, _ = pulls
    assert r0.ds == pytest.approx(0.01)
    assert 0.5 * (r0.force_out + r0.force_in) == pytest.approx(r0.force_exact, rel=0.01)
    assert r0.force_in > r0.force_out          # the guide resists sliding both ways
    assert r0.hinge_drag == 0.0
    assert r0.speed_error < 0.05               # the equality follows the prescribed speed


def test_hinge_damping_adds_the_power_it_dissipates(pulls):
    # energy: the pull's extra work per unit length is what the hinge dampers dissipate, sum c k q'^2 / v^2;
    # 15 %: the contacts' own dissipation changes a little with the damped rod (added / hinge drag measured 0.88
    # here over 2 cells, 0.93-0.97 over 8 cells in benchmarks/bench_pull_through.txt)
    r0, rc = pulls
    assert rc.hinge_drag > 0.02
    assert rc.drag - r0.drag == pytest.approx(rc.hinge_drag, rel=0.15)


def test_the_contacts_dissipate_the_drag_the_force_measures(pulls):
    # two routes to the drag: the axial force (drag) and the guide contacts' own dissipation by their work
    # (contact_drag) plus the hinge dampers' (hinge_drag). What they leave is the integrator's: measured 9.5 %
    # (undamped) and 2.5 % (damped) on this coarse chain, 6 % at h = 5e-5 (benchmarks/bench_orbit_dissipation.txt);
    # 12 %. The contacts' share does not depend on the hinges' damping (measured 0.4 %; 5 %).
    r0, rc = pulls
    assert r0.contact_drag > 0.0
    for r in (r0, rc):
        assert r.contact_drag + r.hinge_drag == pytest.approx(r.drag, rel=0.12)
    assert rc.contact_drag == pytest.approx(r0.contact_drag, rel=0.05)


def test_the_dissipation_profile_adds_up_and_sits_at_the_exit(pulls):
    """The profile by contact height and the split by guide geom both sum to the contacts' dissipation (the
    same terms binned; 1e-9 relative: rounding). Most of it is taken within 1 mm of the exit, where the walls
    end in the flare: measured 0.70 of it in 2 of the profile's 70 mm here (0.5 in the 5 mm chain,
    benchmarks/bench_contact_drag.txt); bound 0.4, where an even spread would put 0.03. A pull not asked for the
    profile has none, and the same drag to the last bit (the profile only reads the contacts)."""
    import numpy as np
    from mjsim.pull import PROFILE_EDGES
    from mjsim.simulation import GUIDE_KINDS
    r0, rc = pulls
    prof = np.array(r0.profile_drag)
    assert prof.shape == (len(PROFILE_EDGES) - 1,) and len(r0.kind_drag) == len(GUIDE_KINDS)
    assert prof.sum() == pytest.approx(r0.contact_drag, rel=1e-9)
    assert sum(r0.kind_drag) == pytest.approx(r0.contact_drag, rel=1e-9)
    assert r0.kind_drag[GUIDE_KINDS.index("wall")] > 0.0 and r0.kind_drag[GUIDE_KINDS.index("flare")] > 0.0
    mid = 0.5 * (PROFILE_EDGES[1:] + PROFILE_EDGES[:-1])
    assert prof[np.abs(mid) < 0.001].sum() > 0.4 * r0.contact_drag
    assert rc.profile_drag == () and rc.kind_drag == ()
    plain = exit_pull_through(LIGHT, COARSE, 0.44, 4.0, 0.1, **KW)
    assert plain.drag == r0.drag
    assert plain.contact_drag == pytest.approx(r0.contact_drag, rel=1e-12)     # the same terms summed otherwise


def test_harder_contacts_drag_less_in_proportion(pulls):
    """The guide's sliding drag is the contacts' softness: with solref's time constant halved (h halved with it,
    the same h / tc) the contacts dissipate about half as much: measured 0.42 of it on this coarse chain, 0.52 at
    the cross-check's 5 mm exit and 0.65 at 2.5 mm (benchmarks/bench_contact_drag.txt). Bounds 0.25-0.75: linear
    in tc is 0.5, and the coarse window's two cells scatter by ~35 %. A frictionless sleeve has no drag: it
    vanishes as the contacts are made hard."""
    import dataclasses
    r0, _ = pulls
    st = COARSE.replace(timestep=0.5 * COARSE.timestep)
    st = st.replace(guide=dataclasses.replace(st.guide, solref=(0.5 * st.guide.solref[0], st.guide.solref[1])))
    hard = exit_pull_through(LIGHT, st, 0.44, 4.0, 0.1, **KW)
    assert 0.25 < hard.contact_drag / r0.contact_drag < 0.75


def test_a_smooth_one_geom_exit_drags_less_than_walls_handing_over_to_a_flare(pulls):
    """Most of the drag is taken where the box walls hand the rod to the ellipsoidal flare (the walls' top 2 mm
    carry 0.4-0.84 of it, benchmarks/bench_contact_drag.txt). With each wall one capsule whose rounded top is the
    lip (exit_shape 'capsule') there is no hand-over and the contacts dissipate 0.38 as much here (0.36 / 0.33 /
    0.31 at 5 / 2.5 / 1.25 mm, where the ellipsoid's drag grows with refinement and the capsule's hardly does).
    Bound 0.6: a third of the ellipsoid's, with the coarse window's scatter."""
    import dataclasses
    r0, _ = pulls
    st = COARSE.replace(guide=dataclasses.replace(COARSE.guide, exit_shape="capsule"))
    smooth = exit_pull_through(LIGHT, st, 0.44, 4.0, 0.1, **KW)
    assert 0.5 * (smooth.force_out + smooth.force_in) == pytest.approx(smooth.force_exact, rel=0.01)
    assert 0.0 < smooth.contact_drag < 0.6 * r0.contact_drag


def test_a_one_mesh_exit_drags_less_with_the_default_flare(pulls):
    """The 'mesh' exit is one convex geom per wall, its flat side the wall and its top the default's 50 mm flare
    ellipse: the lip of the default exit without the hand-over. Its contacts dissipate 0.41 of the default's here
    (0.40 at the cross-check's numerics, benchmarks/bench_contact_drag.txt) and its static force is P sin theta_L
    within 0.3 % (0.04 % there). Bounds as the capsule's: 0.6 of the default's drag, 1 % of the force."""
    import dataclasses
    r0, _ = pulls
    st = COARSE.replace(guide=dataclasses.replace(COARSE.guide, exit_shape="mesh"))
    one = exit_pull_through(LIGHT, st, 0.44, 4.0, 0.1, **KW)
    assert 0.5 * (one.force_out + one.force_in) == pytest.approx(one.force_exact, rel=0.01)
    assert 0.0 < one.contact_drag < 0.6 * r0.contact_drag


def test_the_settled_bent_rod_holds_its_moment_with_large_stiff_contacts():
    """At rest under P = 4 N at ell = 0.44 m the guide holds the exit moment P ell ~ 1.7 N m with contacts
    millimetres apart, so their normal forces sum to many times P (279 N on the 5 mm chain,
    benchmarks/bench_contact_drag.txt; 10 mm here), and every contact has the same stiffness force / depth (one
    solref and solimp, one effective mass of the node spheres): measured within 0.09 % here after 0.5 s of
    settling (the damper's share of what is left of the motion); bound 0.3 %. Bad input is refused by name."""
    import numpy as np
    from mjsim.pull import settled_bent_rod
    from mjsim.simulation import GUIDE_KINDS
    sim = settled_bent_rod(LIGHT, COARSE, 0.44, 4.0, settle_time=0.5)
    c = sim.guide_contacts(sim.d.qvel)
    loaded = c.force > 1.0
    assert c.force.sum() > 20.0 * 4.0
    assert {GUIDE_KINDS[k] for k in c.kind[loaded]} == {"wall", "flare"}
    k = c.force[loaded] / c.depth[loaded]
    assert np.ptp(k) < 3e-3 * k.mean()
    with pytest.raises(ParameterError, match="tip_force"):
        settled_bent_rod(LIGHT, COARSE, 0.44, -1.0)
    with pytest.raises(ParameterError, match="ell"):
        settled_bent_rod(LIGHT, COARSE, 0.9, 4.0)


def test_cell_ripple_recovers_a_harmonic_on_a_drift():
    """A cell harmonic of 3 mN on a drifting mean, sampled unevenly over 2.3 cells, comes back to 1e-9 (the fit's
    basis holds it exactly); noise of 1 mN rms over 400 samples moves it by ~0.1 mN (bound 0.5 mN). Fewer than
    8 samples, or less than a cell, are refused."""
    import numpy as np
    from mjsim.pull import cell_ripple
    rng = np.random.default_rng(3)
    ds = 0.005
    ell = np.sort(0.44 + rng.uniform(0.0, 2.3 * ds, 400))
    r = 1.2 + 40.0 * (ell - 0.44) + 0.003 * np.cos(2 * np.pi * ell / ds + 0.7)
    assert cell_ripple(ell, r, ds) == pytest.approx(0.003, rel=1e-9)
    assert cell_ripple(ell, r + 0.001 * rng.standard_normal(ell.size), ds) == pytest.approx(0.003, abs=5e-4)
    with pytest.raises(ValueError, match="whole cell"):
        cell_ripple(ell[:7], r[:7], ds)
    with pytest.raises(ValueError, match="whole cell"):
        cell_ripple(ell[ell < 0.44 + 0.5 * ds], r[ell < 0.44 + 0.5 * ds], ds)


def test_exit_ds_follows_the_band():
    st = ModelSettings(n_segments=80, fine_band=(0.28, 0.75), fine_factor=2)
    assert exit_ds_at(LIGHT, st, 0.44) == pytest.approx(0.005)
    assert exit_ds_at(LIGHT, COARSE, 0.44) == pytest.approx(0.01)


@pytest.mark.parametrize("kw, name", [
    (dict(tip_force=-1.0), "tip_force"), (dict(tip_force=80.0), "tip_force"), (dict(speed=0.0), "speed"),
    (dict(speed=3.0), "speed"), (dict(ell=0.7), "ell"), (dict(cells=0), "cells"), (dict(settle_time=0.0), "settle_time"),
])
def test_bad_input_names_the_parameter(kw, name):
    args = dict(ell=0.44, tip_force=4.0, speed=0.05)
    args.update(kw)
    ell, P, v = args.pop("ell"), args.pop("tip_force"), args.pop("speed")
    with pytest.raises(ParameterError, match=name):
        exit_pull_through(LIGHT, COARSE, ell, P, v, **args)


def test_drag_law_recovers_a_known_law_and_clamps_its_exit():
    from mjsim.pull import DragLaw
    law = DragLaw.fit([(th, 0.18 - 0.7 * th * th) for th in (0.14, 0.27, 0.44)])
    assert (law.drag, law.drag_theta2) == (pytest.approx(0.18, abs=1e-12), pytest.approx(-0.7, abs=1e-12))
    det = DragLaw(-0.01, 0.2).detent()
    assert (det.scale, det.drag, det.drag_theta2) == (0.0, 0.0, 0.2)   # no ripple; a negative d_0 feeds no energy


def test_drag_table_keeps_the_pulls_as_measured():
    """The table holds each pull's point, sorted, a negative drag held at 0, short rows left out; its detent
    gives back the points (the kernel's interpolation is tested in tests/test_exit_force.py)."""
    from mjsim.pull import DragTable
    t = DragTable.from_points({0.65: [(0.44, 0.074), (0.14, 0.182), (0.27, 0.169)], 0.44: [(0.3, -0.01), (0.1, 0.2)],
                               0.55: [(0.2, 0.1)]})
    assert [ell for ell, _ in t.rows] == [0.44, 0.65]
    assert t.rows[0][1] == ((0.1, 0.2), (0.3, 0.0))
    det = t.detent()
    assert det.scale == 0.0 and det.drag == 0.0 and det.drag_table == t.rows
    assert det.drag_at(0.27, 0.65) == pytest.approx(0.169) and det.drag_at(0.3, 0.44) == 0.0
    with pytest.raises(ParameterError, match="two pulls"):
        DragTable.from_points({0.44: [(0.1, 0.2)]})


def test_the_drag_comes_with_its_cells_and_their_scatter(pulls):
    """The window's drag is the mean of its cells' drags (two computations of one integral over the same
    samples; 1e-3 relative: interpolation between them), and its standard error is their scatter over
    sqrt(cells): positive, and below the drag where the guide plainly resists (measured 0.023 against
    0.063 N s/m over the two cells of this coarse pull)."""
    import math
    import statistics
    r0, _ = pulls
    assert len(r0.drag_cells) == KW["cells"]
    assert statistics.fmean(r0.drag_cells) == pytest.approx(r0.drag, rel=1e-3)
    assert r0.drag_error == pytest.approx(statistics.stdev(r0.drag_cells) / math.sqrt(KW["cells"]), rel=1e-12)
    assert 0.0 < r0.drag_error < r0.drag


@pytest.fixture(scope="module")
def shakes():
    """The coarse chain shaken axially as the 2.5 Hz orbit slides (5 Hz, 6 mm) under P = 4 N, without and
    with hinge damping c = 2e-4 s."""
    from mjsim.pull import exit_shake
    kw = dict(cycles=4, settle_time=0.5)
    return (exit_shake(LIGHT, COARSE, 0.44, 4.0, 5.0, 0.006, **kw),
            exit_shake(LIGHT, COARSE.replace(hinge_damping=2e-4), 0.44, 4.0, 5.0, 0.006, **kw))


def test_a_shake_adds_the_power_the_hinges_dissipate(shakes):
    """The energy identity of the pull, for the oscillating motion: the fitted drag's power D <ell'^2> grows by
    what the hinge dampers dissipate. Measured: +0.0292 against 0.0293 N s/m (the static part without the
    tip's axial inertia; +0.0291 with it); 10 %: the contacts' own
    dissipation changes a little with the damped rod (15 % for the pull, above). The speed is the
    prescribed motion's, A w / sqrt(2), within 2 % (the equality's compliance)."""
    import math
    s0, sc = shakes
    assert s0.hinge_drag == 0.0 and sc.hinge_drag > 0.02
    assert sc.drag - s0.drag == pytest.approx(sc.hinge_drag, rel=0.10)
    assert s0.speed_rms == pytest.approx(0.006 * 2 * math.pi * 5.0 / math.sqrt(2), rel=0.02)
    assert 0.0 < s0.drag_error < s0.drag        # the guide resists the oscillating slide too


def test_a_shakes_static_part_holds_the_tips_axial_inertia(shakes):
    """The frictionless exit's static axial force is P_x sin theta_L + P_y (cos theta_L - 1) for a tip load
    (P_x, P_y); shaken axially, the tip mass loads the rod with P_y = -m y''. Left out, the fit's in-phase part
    would be -m w^2 (1 - cos theta_L) = -6.8 N/m here (measured -5.2); taken in, what is left in phase is
    under half of that (measured +1.6 N/m)."""
    import math
    s0, _ = shakes
    w = 2 * math.pi * s0.freq
    assert abs(s0.stiffness) < 0.5 * LIGHT.tip_mass * w * w * (1.0 - math.cos(s0.theta_tip))


@pytest.mark.parametrize("kw, name", [(dict(freq=0.0), "freq"), (dict(freq=80.0), "freq"),
                                      (dict(amplitude=0.2), "amplitude"), (dict(cycles=1), "cycles"),
                                      (dict(ell=0.648), "ell")])
def test_bad_shake_input_names_the_parameter(kw, name):
    from mjsim.pull import exit_shake
    args = dict(ell=0.44, tip_force=4.0, freq=5.0, amplitude=0.006)
    args.update(kw)
    with pytest.raises(ParameterError, match=name):
        exit_shake(LIGHT, COARSE, args.pop("ell"), args.pop("tip_force"), args.pop("freq"), args.pop("amplitude"),
                   **args)


def test_a_bending_shake_turns_the_rod_in_the_exit_and_its_damping_is_viscous():
    """Held at ell and swung both ways at 1 Hz, the rod turns in the exit without sliding (ell' rms below
    1e-4 m/s while the tip moves at ~0.4-0.8 m/s), and the contacts' dissipation goes with theta_L'^2: C at
    0.21 and 0.43 rad of swing measured 15 % apart on this coarse chain (9 % at the cross-check's numerics);
    25 % (a Coulomb-like dissipation, growing as |theta_L'|, would halve C when the swing doubles)."""
    from mjsim.pull import exit_bending_shake
    small, large = (exit_bending_shake(LIGHT, COARSE, 0.44, P, 1.0, cycles=3, settle_time=0.5) for P in (2.5, 5.0))
    assert 0.18 < small.theta_amplitude < 0.25 and 0.38 < large.theta_amplitude < 0.48
    assert max(small.ell_rate_rms, large.ell_rate_rms) < 1e-4
    assert small.theta_rate_damping > 0.0 and large.contact_power > 3.0 * small.contact_power
    assert large.theta_rate_damping == pytest.approx(small.theta_rate_damping, rel=0.25)
    assert large.contact_power_error < 0.1 * large.contact_power
    assert large.to_dict()["theta_rate_damping"] == large.theta_rate_damping


@pytest.mark.parametrize("kw, name", [(dict(freq=0.0), "freq"), (dict(freq=80.0), "freq"), (dict(cycles=1), "cycles"),
                                      (dict(ell=0.66), "ell"), (dict(tip_force=-1.0), "tip_force"),
                                      (dict(sample_every=0), "sample_every"),
                                      (dict(slide_phase=float("nan")), "slide_phase")])
def test_bad_bending_shake_input_names_the_parameter(kw, name):
    from mjsim.pull import exit_bending_shake
    args = dict(ell=0.44, tip_force=4.0, freq=1.0)
    args.update(kw)
    with pytest.raises(ParameterError, match=name):
        exit_bending_shake(LIGHT, COARSE, args.pop("ell"), args.pop("tip_force"), args.pop("freq"), **args)


def test_a_bending_shake_with_a_slide_follows_it_and_the_slide_adds_dissipation():
    """With slide_amplitude A the hold prescribes ell + A sin(4 pi f t + phi) over the measured cycles: rms ell'
    = A 4 pi f / sqrt(2) within 3 % (the equality's compliance; the swing alone slides ~1e-5 m/s), and sliding
    adds to what the contacts dissipate (the samples it returns weigh any drag law on the same motion)."""
    from mjsim.pull import exit_bending_shake
    kw = dict(cycles=3, settle_time=0.5)
    alone = exit_bending_shake(LIGHT, COARSE, 0.44, 5.0, 1.0, **kw)
    slid = exit_bending_shake(LIGHT, COARSE, 0.44, 5.0, 1.0, slide_amplitude=0.004, slide_phase=0.5, **kw)
    assert slid.ell_rate_rms == pytest.approx(0.004 * 4.0 * math.pi / math.sqrt(2.0), rel=0.03)
    assert slid.contact_power > 1.2 * alone.contact_power
    assert len(slid.theta_tip) == len(slid.ell_rate) == len(slid.t) > 100
    assert slid.t[0] >= 2.0 and slid.t[-1] <= 5.0 + 1e-9          # the ramp's two cycles are left out
    with pytest.raises(ParameterError, match="slide_amplitude"):
        exit_bending_shake(LIGHT, COARSE, 0.44, 5.0, 1.0, slide_amplitude=0.2)


def test_a_roller_sleeve_drags_several_times_the_walls():
    """A sleeve of discrete frictionless rollers (radius 4 mm, pitch 12 mm) hands the rod from roller to roller
    under the exit couple at every pitch: on the coarse chain (the rod colliding as capsules, five pitches at
    0.1 m/s) its contacts dissipate 4.9 times the walls' (0.51 against 0.11 N s/m; 15 times at the cross-check's
    numerics, benchmarks/bench_roller_drag.txt). Bound 3: well above the walls, below the measurement."""
    import dataclasses
    st = COARSE.replace(collision="capsules")
    rollers = st.replace(guide=dataclasses.replace(st.guide, sleeve="rollers", roller_radius=0.004,
                                                   roller_pitch=0.012, roller_count=20))
    walls = exit_pull_through(LIGHT, st, 0.44, 4.0, 0.1, cells=6, settle_time=0.5)
    roll = exit_pull_through(LIGHT, rollers, 0.44, 4.0, 0.1, cells=6, settle_time=0.5)
    assert roll.contact_drag > 3.0 * walls.contact_drag > 0.0
