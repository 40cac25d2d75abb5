"""MuJoCo model: compiles warning-free, names exist, inputs are validated, runs are deterministic."""

import mujoco
import numpy as np
import pytest

from reduced import get_preset
from mjsim.builder import SCENE_XML, ModelSettings, GuideSettings, build_model, write_model
from mjsim.simulate import Simulation, run_mujoco

#: Steps of the warning check: 0.1 s at h = 1e-4 s, enough for any unstable mode to blow up.
N_STEPS_WARNING_CHECK = 1000


def test_scene_loads_alone_and_steps_warning_free():
    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    rng = np.random.default_rng(0)
    for _ in range(N_STEPS_WARNING_CHECK):
        d.ctrl[:] = 1e-3 * rng.standard_normal(m.nu)
        mujoco.mj_step(m, d)
    assert not d.warning.number.any()


@pytest.mark.parametrize("system", ["exp130", "B"])
def test_built_model_names_and_warning_free_steps(system):
    p = get_preset(system) if system == "exp130" else get_preset("B", tip_mass=0.195, rod_mass=0.002)
    built = build_model(p, ModelSettings(n_segments=40, rigid_root_segments=1), ell=0.44)
    m = built.model
    for kind, names in [(mujoco.mjtObj.mjOBJ_BODY, ["sleeve", "rod_0", "rod_39", "tip_mass"]),
                        (mujoco.mjtObj.mjOBJ_JOINT, ["sleeve_slide", "rod_slide", "rod_hinge_1", "rod_hinge_39"]),
                        (mujoco.mjtObj.mjOBJ_ACTUATOR, ["sleeve_drive", "sleeve_drive_velocity"]),
                        (mujoco.mjtObj.mjOBJ_SITE, ["sleeve_exit", "tip"]),
                        (mujoco.mjtObj.mjOBJ_GEOM, ["guide_wall_left", "guide_flare_right", "rod_node_40"])]:
        for nm in names:
            assert mujoco.mj_name2id(m, kind, nm) >= 0, nm
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    # bending stiffness B/ds per hinge and the real distributed mass
    hinges = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"rod_hinge_{k}") for k in range(1, 40)]
    assert len(hinges) == 39 and min(hinges) >= 0
    assert np.allclose(m.jnt_stiffness[hinges], p.bending_stiffness / built.ds)
    rod_mass = sum(m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"rod_{k}")] for k in range(40))
    assert rod_mass == pytest.approx(max(p.rod_mass, 40e-9), rel=1e-9)
    sim = Simulation(built)
    mujoco.mj_forward(sim.m, sim.d)
    assert sim.step(N_STEPS_WARNING_CHECK), sim.failure


def test_bad_inputs_name_the_parameter():
    p = get_preset("exp130")
    with pytest.raises(ValueError, match="n_segments"):
        ModelSettings(n_segments=2)
    with pytest.raises(ValueError, match="timestep"):
        ModelSettings(timestep=0.01)
    with pytest.raises(ValueError, match="integrator"):
        ModelSettings(integrator="leapfrog")
    with pytest.raises(ValueError, match="jacobian"):
        ModelSettings(jacobian="banded")
    with pytest.raises(ValueError, match="clearance"):
        GuideSettings(clearance=-1e-3)
    with pytest.raises(ValueError, match="ell"):
        build_model(p, ModelSettings(n_segments=40), ell=0.9)
    with pytest.raises(ValueError, match="duration"):
        run_mujoco(p, -1.0)


def test_write_model_roundtrip(tmp_path):
    p = get_preset("exp130")
    path = write_model(p, tmp_path / "model.xml", ModelSettings(n_segments=20))
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nq == 2 + 20 - 5   # sleeve slide, rod slide, 15 hinges above the 5-segment rigid root
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tip_mass") >= 0


def test_deterministic_bitwise():
    p = get_preset("B", tip_mass=0.195, rod_mass=0.002)
    kw = dict(start="hold", ell_hold=0.44, hold_time=0.4, n_segments=40, samples_per_period=20)
    a = run_mujoco(p, 0.2, **kw)
    b = run_mujoco(p, 0.2, **kw)
    for name in ("ell", "theta_tip", "x_tip", "y_tip", "u_sleeve"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert a.outcome == b.outcome == "sustained"
    for name in a.extra:
        assert np.array_equal(a.extra[name], b.extra[name]), name


def test_cli_model_is_the_model_a_run_compiles(tmp_path, capsys):
    """`sleeve model` writes the MJCF that `sleeve run --engine mujoco` would use (same start ell, trimmed
    step and rigid root), text for text."""
    import json

    from mjsim.cli import main
    from mjsim.simulate import run_mujoco
    p = get_preset("exp130")
    assert main(["model", "--system", "exp130", "--out", str(tmp_path / "cli.xml"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    r = run_mujoco(p, 0.01, model_out=tmp_path / "run.xml")
    assert r.metadata["rigid_root_segments"] == info["rigid_root_segments"]
    assert (tmp_path / "cli.xml").read_text() == (tmp_path / "run.xml").read_text()


def test_the_dense_jacobian_is_the_default_and_changes_only_rounding():
    """From nv = 60 up MuJoCo's automatic choice is the sparse Jacobian, 1.2-1.4x slower per step here
    (benchmarks/bench_step_profile.txt); the builder asks for the dense one. At N = 160 (nv ~ 100) both
    give the same tip over 0.05 s to 1e-9 m (measured 3e-10 m after 0.5 s at nv = 73): the layout changes
    the floating-point sums, not the equations."""
    p = get_preset("exp130").replace(tip_mass=0.195, rod_mass=0.002)
    tips = {}
    for jac, code in (("dense", mujoco.mjtJacobian.mjJAC_DENSE), ("auto", mujoco.mjtJacobian.mjJAC_AUTO)):
        b = build_model(p, ModelSettings(n_segments=160, jacobian=jac), ell=0.44)
        assert b.model.opt.jacobian == code and b.model.nv >= 60
        sim = Simulation(b, 0.0)
        sim.set_reduced_state(0.02, 0.43)
        sim.step(500)
        tips[jac] = sim.d.xpos[b.tip_body].copy()
    assert np.abs(tips["dense"] - tips["auto"]).max() < 1e-9
    assert "jacobian" not in ModelSettings().to_dict()        # the stores of earlier runs keep their fingerprints
    assert ModelSettings(jacobian="sparse").to_dict()["jacobian"] == "sparse"


@pytest.mark.parametrize("rod_weight", [1.0, 0.4, 0.0])
def test_rod_weight_is_gravity_compensation_of_the_rod_bodies(rod_weight):
    """rod_weight w: the generalized weight on the rod's axial slide (gravity minus MuJoCo's gravity
    compensation, at rest) is (m_L + w gamma L) g to rounding, and the tip mass keeps its whole weight."""
    p = get_preset("exp130", rod_weight=rod_weight)
    b = build_model(p, ModelSettings(), ell=0.5)
    m, d = b.model, mujoco.MjData(b.model)
    mujoco.mj_forward(m, d)
    weight = d.qfrc_bias[b.slide_dof] - d.qfrc_gravcomp[b.slide_dof]
    assert weight == pytest.approx((p.tip_mass + rod_weight * p.rod_mass) * p.gravity, rel=1e-9)
    assert m.body_gravcomp[b.tip_body] == 0.0
