"""Drake against MuJoCo on the MJCF written from the Drake plant (aerial_manip.studies.crossval)."""

import json
import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo cross-check needs `pip install mujoco`")

from conftest import scenario_for  # noqa: E402

from aerial_manip.core.config import Scenario  # noqa: E402
from aerial_manip.core.frames import rotation_WH  # noqa: E402
from aerial_manip.physics.plant import make_nominal_plant  # noqa: E402
from aerial_manip.studies.crossval import mujoco_compare  # noqa: E402
from aerial_manip.studies.crossval.mujoco_compare import (
    HoverLaw,
    HoverLawSystem,
    compare_closed_loop_hover,
    compare_open_loop,
    mass_matrix_agreement,
    mujoco_crossval,
)
from aerial_manip.studies.crossval.mujoco_model import make_mujoco_model, mjcf_from_plant  # noqa: E402


def test_mjcf_has_the_plants_bodies_joints_and_mass(airframe_name):
    scenario = scenario_for(airframe_name)
    mj = make_mujoco_model(scenario)
    plant, model = mj.am.plant, mj.model
    assert mjcf_from_plant(scenario) == mj.mjcf
    # Same bodies (MuJoCo's world included), one free joint + 7 hinges, 7 motors, no geometry.
    assert model.nbody == plant.num_bodies()
    assert (model.nq, model.nv, model.nu) == (plant.num_positions() + 1, plant.num_velocities(), 7)
    assert model.ngeom == 0
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    context = plant.CreateDefaultContext()
    # A sum of ~15 body masses, in another order in each program: a few eps of the total.
    np.testing.assert_allclose(np.sum(model.body_mass), plant.CalcTotalMass(context), rtol=1e-13)
    np.testing.assert_allclose(np.sum(model.body_mass), 120.0, rtol=1e-13)
    np.testing.assert_allclose(model.opt.gravity, [0.0, 0.0, -9.81], rtol=0, atol=0)
    # Joint damping and effort clamps from the LWR model (0.5 N m s/rad, ±176 N m at A1).
    joint_1 = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "lwr_joint_1")
    assert model.dof_damping[model.jnt_dofadr[joint_1]] == 0.5
    np.testing.assert_array_equal(model.actuator_ctrlrange[mj.actuator_ids[0]], [-176.0, 176.0])


def test_mass_matrix_bias_and_forward_dynamics_agree(airframe_name):
    result = mass_matrix_agreement(scenario_for(airframe_name), samples=6, seed=3)
    assert result["mass_matrix_rel"] <= 1e-9
    assert result["bias_rel"] <= 1e-9
    # Torques up to 1.5x the effort limits: both engines clamp them the same way.
    assert result["acceleration_rel"] <= 1e-9
    assert result["total_mass_diff_kg"] <= 1e-12


def test_armature_is_drakes_reflected_rotor_inertia_on_the_mass_matrix_diagonal():
    mj = make_mujoco_model(Scenario())
    model = mj.model
    data = mujoco.MjData(model)
    q = mj.am.plant.GetPositions(mj.am.plant.CreateDefaultContext())
    data.qpos[:], _ = mj.state_map.to_mujoco(q, np.zeros(model.nv))
    M, M_without = np.zeros((model.nv, model.nv)), np.zeros((model.nv, model.nv))
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, M)
    model.dof_armature[:] = 0.0
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, M_without)
    # J_m N² (models/lwr/lwr.sdf): 1.3e-5 · 160² = 0.3328, 8.5e-6 · 160² = 0.2176, 3e-6 · 160² = 0.0768.
    reflected = np.array([0.3328, 0.3328, 0.2176, 0.2176, 0.2176, 0.0768, 0.0768])
    # A difference of two mass matrices: it rounds at eps of M's largest entries (the
    # 120 kg helicopter's), not of the reflected inertias.
    np.testing.assert_allclose(
        M - M_without, np.diag(np.r_[np.zeros(6), reflected]), rtol=0, atol=1e-14 * np.abs(M).max()
    )


def test_welded_point_masses_are_merged_into_their_parents():
    # MuJoCo rejects a body without rotational inertia; the writer folds it into its parent.
    scenario = scenario_for(
        "main_tail",
        arm={"payload": {"mass_kg": 2.0, "p_com_m": [0.01, 0.0, 0.05]}},
        airframe={"payload": {"mass_kg": 5.0, "p_com_m": [0.3, 0.1, -0.1]}},
    )
    mj = make_mujoco_model(scenario)
    assert mj.model.nbody == mj.am.plant.num_bodies() - 2
    # The fuselage's MuJoCo CoM is the composite's: 5 kg at (0.3, 0.1, -0.1) m with 102.7 kg at 0.
    np.testing.assert_allclose(mj.model.body_ipos[mj.fuselage_id], np.array([0.3, 0.1, -0.1]) * 5 / 107.7, rtol=1e-12)
    result = mass_matrix_agreement(mj=mj, samples=3)
    assert result["mass_matrix_rel"] <= 1e-9 and result["acceleration_rel"] <= 1e-9
    assert result["total_mass_kg"] == 127.0
    with pytest.raises(ValueError, match="fuselage body's CoM"):
        compare_closed_loop_hover(scenario, duration_s=0.01, repeats=1)


def test_state_map_round_trip_and_velocity_convention():
    mj = make_mujoco_model(Scenario())
    smap, model = mj.state_map, mj.model
    rng = np.random.default_rng(4)
    q = np.r_[rng.uniform(-0.8, 0.8, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 7)]
    v = rng.normal(size=13)
    qpos, qvel = smap.to_mujoco(q, v)
    q_back, v_back = smap.from_mujoco(qpos, qvel)
    # Through a quaternion and back (trigonometric functions, whose last bit differs between
    # libms): a few eps of these O(1) values; 1e-13 is ~100x that.
    np.testing.assert_allclose(q_back, q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(v_back, v, rtol=0, atol=1e-13)
    # The fuselage's world-frame spatial velocity, as MuJoCo reports it, is Drake's [w_W; v_W].
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(model, data)
    velocity = np.zeros(6)  # [angular; linear] of the body's CoM (= Ho here), in W.
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, mj.fuselage_id, velocity, 0)
    np.testing.assert_allclose(velocity, v[:6], rtol=0, atol=1e-13)  # rotated there and back: a few eps


def test_open_loop_agrees_over_a_large_motion():
    result = compare_open_loop(duration_s=1.5)
    # The engines agree to ~1e-14 here; the target is 1e-6.
    assert result["arm_q_max_dev_rad"] <= 1e-9
    assert result["fuselage_position_max_dev_m"] <= 1e-9
    assert result["fuselage_rotation_max_dev_rad"] <= 1e-9
    # ... over a motion that makes this mean something, inside the joint limits.
    assert result["arm_q_range_rad"] >= 0.5
    assert result["fuselage_displacement_m"] >= 0.05
    assert result["fuselage_rotation_range_rad"] >= 0.05
    assert result["arm_limit_margin_rad"] > 0.3
    assert result["mujoco_step_s"] == pytest.approx(1e-4)
    json.dumps(result)


def test_open_loop_sees_a_one_ppm_mass_error(monkeypatch):
    # The comparison is sensitive: one link 1 ppm heavier in MuJoCo shows up far above
    # the agreement of the true models.
    def heavier(*args, **kwargs):
        mj = make_mujoco_model(*args, **kwargs)
        link = mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_BODY, "lwr_link_2")
        mj.model.body_mass[link] *= 1.0 + 1e-6
        return mj

    monkeypatch.setattr(mujoco_compare, "make_mujoco_model", heavier)
    result = compare_open_loop(duration_s=1.5)
    assert result["fuselage_position_max_dev_m"] > 1e-8


def _hover_law(am, scenario):
    return HoverLaw.from_plant(am, scenario)


def test_hover_law_holds_an_exact_hover():
    scenario = Scenario()
    am = make_nominal_plant(scenario)
    law = _hover_law(am, scenario)
    plant = am.plant
    context = plant.CreateDefaultContext()
    # At the hover point, level and still, the law's wrench and torques are the exact
    # generalized forces that cancel gravity: the plant does not accelerate.
    wrench = law.helicopter(np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(wrench[3:], [0.0, 0.0, 120.0 * 9.81], rtol=1e-13)  # the mass: a sum, see above
    tau = np.r_[wrench, np.zeros(7)]
    plant.get_applied_generalized_force_input_port().FixValue(context, tau)
    q0 = np.array([joint.get_angle(context) for joint in am.arm_joints])
    plant.get_actuation_input_port().FixValue(context, law.arm(q0, np.zeros(7)))
    vdot = plant.EvalTimeDerivatives(context).get_generalized_velocity().CopyToVector()
    np.testing.assert_allclose(vdot, 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("time_step_s", [0.0, 1e-3])
def test_hover_law_system_holds_the_law_of_the_state_it_drives(time_step_s):
    from pydrake.systems.analysis import Simulator

    scenario = Scenario()
    law = _hover_law(make_nominal_plant(scenario), scenario)
    diagram, am = mujoco_compare._drake_hover_diagram(scenario, law, time_step_s)
    controller = diagram.GetSubsystemByName("hover_law")
    assert isinstance(controller, HoverLawSystem)
    assert controller.GetInputPort("plant_state").size() == 26
    assert controller.GetOutputPort("generalized_force").size() == 13
    assert controller.GetOutputPort("arm_torque").size() == 7
    plant = am.plant
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q0, v0 = mujoco_compare._hover_initial_state(am)
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    controller_context = controller.GetMyContextFromRoot(context)

    def check(t_helicopter: bool):
        x = plant.GetPositionsAndVelocities(plant_context)
        arm = controller.GetOutputPort("arm_torque").Eval(controller_context)
        np.testing.assert_allclose(arm, law.arm(x[6:13], x[19:26]), rtol=1e-14, atol=1e-12)
        if t_helicopter:
            wrench = controller.GetOutputPort("generalized_force").Eval(controller_context)[:6]
            R_WH = rotation_WH(x[0:3])
            np.testing.assert_allclose(wrench, law.helicopter(x[3:6], R_WH, x[16:19], x[13:16]), rtol=1e-14, atol=1e-10)

    simulator.Initialize()
    check(True)
    if time_step_s > 0:
        # Between the arm sample (k h + h/2) and the next plant step the held torque is
        # the law of the plant's current state: the state the next step starts from.
        simulator.AdvanceTo(1.7e-3)
        check(False)
        simulator.AdvanceTo(9.7e-3)
        check(True)


def test_closed_loop_hover_same_law_on_both_engines():
    result = compare_closed_loop_hover(duration_s=0.5, repeats=1)
    assert math.isfinite(result["drake_over_mujoco"]) and result["drake_over_mujoco"] > 0
    # Both runs stay near the hover point (they start 5.4 cm off it).
    assert result["drake_reference_max_distance_m"] < 0.1
    assert result["mujoco_reference_max_distance_m"] < 0.1
    # The two most accurate runs agree; the timed pair is within the tolerance.
    assert result["references_position_m"] <= 1e-9 and result["references_arm_rad"] <= 1e-9
    for key in ("position_m", "rotation_rad", "arm_rad"):
        assert result[f"final_{key}"] <= result[f"max_{key}"] <= 2e-6
    # The first-order schemes: Drake's discrete plant sees no extra sample of delay,
    # so it is as close to the reference as the semi-explicit Euler loop.
    assert (
        result["drake_discrete_1ms_error_position_m"] <= 1.2 * result["drake_semi_explicit_euler_1ms_error_position_m"]
    )
    json.dumps(result)


def test_mujoco_crossval_quick_is_json_ready():
    result = mujoco_crossval(quick=True)
    assert set(result) == {"mujoco_version", "mass_matrix", "open_loop", "closed_loop"}
    assert result["mujoco_version"] == mujoco.__version__
    assert set(result["mass_matrix"]) == {"main_tail", "flettner"}
    assert result["open_loop"]["duration_s"] == 0.5
    assert result["closed_loop"]["duration_s"] == 0.5
    json.loads(json.dumps(result))
