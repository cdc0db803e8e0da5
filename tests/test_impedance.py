"""Manipulator control (paper sec. III): Cartesian impedance, null-space CoG control,
protection wall, 8-DoF yaw-axis variant, torque lag — contracts and closed-loop physics."""

import copy

import numpy as np
import pytest
from conftest import scenario_for
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.common.value import AbstractValue
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource, LogVectorOutput

from aerial_manip.control.arm import JointHoldController
from aerial_manip.control.impedance import (
    CartesianImpedanceController,
    ImpedanceConfig,
    JointTorqueLag,
    ProtectionWallConfig,
    ee_target_vector,
)
from aerial_manip.core.config import ARM_POSES, ConfigError
from aerial_manip.loops.closed_loop import add_helicopter
from aerial_manip.physics.plant import add_aerial_manipulator, make_nominal_plant

LWR_TORQUE_LIMITS = np.array([176, 176, 100, 100, 100, 38, 38], float)  # N m, KUKA LWR 4+
# An elbow-out pose of the main–tail arm whose tcp lies in the plane y = 0 (q1 solved for
# that); its arm CoG is 83 mm off the plane.
Q_ELBOW_OUT = [-0.8954536, 0.6, 1.2, -1.2, 0.0, 0.9, 0.0]


def fixed_scenario(airframe="main_tail", q0=None):
    arm = {"q0_rad": [float(x) for x in q0]} if q0 is not None else {}
    return scenario_for(airframe, airframe={"fixed_to_world": True}, arm=arm)


def fix_inputs(controller, arm_state, fuselage_state=None, target=None):
    context = controller.CreateDefaultContext()
    fuselage_state = np.zeros(12) if fuselage_state is None else np.asarray(fuselage_state, float)
    arm_state = np.asarray(arm_state, float)
    if target is None:
        target = controller.ee_target_here(fuselage_state, arm_state)
    controller.GetInputPort("arm_state").FixValue(context, arm_state)
    controller.GetInputPort("fuselage_state").FixValue(context, fuselage_state)
    controller.GetInputPort("ee_target").FixValue(context, np.asarray(target, float))
    return context


def fixed_base_loop(
    config, q0, *, target_offset_W=(0.0, 0.0, 0.0), target_q=None, force_W=None, torque_W=None, log_period_s=0.01
):
    """Fixed fuselage (at the world origin) + arm under the impedance controller; the
    target is the initial tcp pose (or the tcp pose at joint angles ``target_q``) shifted
    by ``target_offset_W``; an optional constant wrench acts at the tcp.
    Returns (simulator, handles)."""
    scenario = fixed_scenario(q0=q0)
    builder = DiagramBuilder()
    am = add_aerial_manipulator(builder, scenario)
    plant = am.plant
    controller = builder.AddNamedSystem("arm.impedance", CartesianImpedanceController(scenario, config))
    target = controller.ee_target_here(np.zeros(12), np.r_[q0 if target_q is None else target_q, np.zeros(7)])
    target[0:3] += target_offset_W
    builder.Connect(plant.get_state_output_port(am.arm), controller.GetInputPort("arm_state"))
    builder.Connect(
        builder.AddNamedSystem("fuselage_pose", ConstantVectorSource(np.zeros(12))).get_output_port(),
        controller.GetInputPort("fuselage_state"),
    )
    builder.Connect(
        builder.AddNamedSystem("ee_target", ConstantVectorSource(target)).get_output_port(),
        controller.GetInputPort("ee_target"),
    )
    builder.Connect(controller.GetOutputPort("arm_torque"), plant.get_actuation_input_port(am.arm))
    if force_W is not None or torque_W is not None:
        wrench = ExternallyAppliedSpatialForce()
        wrench.body_index = am.frame_E.body().index()
        wrench.p_BoBq_B = am.frame_E.GetFixedPoseInBodyFrame().translation()
        wrench.F_Bq_W = SpatialForce(
            np.zeros(3) if torque_W is None else np.asarray(torque_W, float),
            np.zeros(3) if force_W is None else np.asarray(force_W, float),
        )
        source = builder.AddNamedSystem("tcp_wrench", ConstantValueSource(AbstractValue.Make([wrench])))
        builder.Connect(source.get_output_port(), plant.get_applied_spatial_force_input_port())
    logs = {
        name: LogVectorOutput(controller.GetOutputPort(name), builder, log_period_s)
        for name in ("ee_position_error", "cog_distance", "arm_torque")
    }
    logs["arm_state"] = LogVectorOutput(plant.get_state_output_port(am.arm), builder, log_period_s)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    return simulator, dict(diagram=diagram, am=am, controller=controller, target=target, logs=logs)


def log_data(simulator, logger):
    return logger.FindLog(simulator.get_context()).data()


def tcp_pose(handles, simulator):
    am = handles["am"]
    context = am.plant.GetMyContextFromRoot(simulator.get_context())
    return am.plant.CalcRelativeTransform(context, am.plant.world_frame(), am.frame_E)


def R_Wm_of(am):
    plant = am.plant
    return (
        plant.CalcRelativeTransform(plant.CreateDefaultContext(), plant.world_frame(), am.frame_m).rotation().matrix()
    )


# ---------------------------------------------------------------------------- contracts


@pytest.mark.parametrize("mode", ["plane", "yaw_axis"])
def test_ports_state_and_scalar_conversion(mode):
    controller = CartesianImpedanceController(scenario_for("flettner"), ImpedanceConfig(mode=mode))
    inputs = {
        controller.get_input_port(i).get_name(): controller.get_input_port(i).size()
        for i in range(controller.num_input_ports())
    }
    outputs = {
        controller.get_output_port(i).get_name(): controller.get_output_port(i).size()
        for i in range(controller.num_output_ports())
    }
    assert inputs == {"arm_state": 14, "fuselage_state": 12, "ee_target": 12}
    expected = {"arm_torque": 7, "ee_position_error": 3, "cog_distance": 1, "ee_position_m": 3}
    if mode == "yaw_axis":
        expected["yaw_target"] = 1
    assert outputs == expected
    context = controller.CreateDefaultContext()
    assert context.num_continuous_states() == (1 if mode == "yaw_axis" else 0)
    assert controller.ToAutoDiffXdMaybe() is not None
    # cog_distance does not depend on the target; yaw_target (a state) on no input.
    target = controller.GetInputPort("ee_target").get_index()
    assert not controller.HasDirectFeedthrough(target, controller.GetOutputPort("cog_distance").get_index())
    assert controller.HasDirectFeedthrough(target, controller.GetOutputPort("arm_torque").get_index())
    if mode == "yaw_axis":
        assert not controller.HasDirectFeedthrough(controller.GetOutputPort("yaw_target").get_index())


def test_autodiff_matches_float_and_finite_differences():
    scenario = scenario_for("main_tail")
    controller = CartesianImpedanceController(scenario, ImpedanceConfig())
    q = np.array([0.2, 0.7, -0.3, -1.1, 0.4, 0.8, -0.2])
    arm = np.r_[q, 0.1 * np.ones(7)]
    fuselage = np.r_[0.05, -0.03, 0.4, 1.0, -2.0, 3.0, np.zeros(6)]
    target = controller.ee_target_here(fuselage, np.r_[q + 0.05, np.zeros(7)])
    tau = controller.GetOutputPort("arm_torque").Eval(fix_inputs(controller, arm, fuselage, target))
    assert np.all(np.abs(tau) < LWR_TORQUE_LIMITS)  # not clipped: the gradient is the model's

    ad = controller.ToAutoDiffXd()
    context = ad.CreateDefaultContext()
    ad.GetInputPort("arm_state").FixValue(context, InitializeAutoDiff(arm).ravel())
    ad.GetInputPort("fuselage_state").FixValue(context, np.array([AutoDiffXd(x) for x in fuselage]))
    ad.GetInputPort("ee_target").FixValue(context, np.array([AutoDiffXd(x) for x in target]))
    tau_ad = ad.GetOutputPort("arm_torque").Eval(context)
    np.testing.assert_allclose(ExtractValue(tau_ad).ravel(), tau, rtol=1e-12, atol=1e-12)
    gradient = ExtractGradient(tau_ad)
    assert gradient.shape == (7, 14) and np.all(np.isfinite(gradient))
    step = 1e-6
    for j in (1, 3, 5, 9):  # q2, q4, q6, v3
        plus, minus = arm.copy(), arm.copy()
        plus[j] += step
        minus[j] -= step
        numeric = (
            controller.GetOutputPort("arm_torque").Eval(fix_inputs(controller, plus, fuselage, target))
            - controller.GetOutputPort("arm_torque").Eval(fix_inputs(controller, minus, fuselage, target))
        ) / (2 * step)
        np.testing.assert_allclose(gradient[:, j], numeric, rtol=1e-5, atol=1e-5)


def test_at_the_target_at_rest_the_torque_is_gravity_compensation_at_the_measured_attitude():
    """τ_Cart = 0 and (CoG term off) τ_NSp = 0, so τ = g(q) of eq. (11) at a tilted,
    displaced fuselage — the same torque the joint-hold controller gives at its set point."""
    scenario = scenario_for("main_tail")
    controller = CartesianImpedanceController(scenario, ImpedanceConfig(cog_stiffness_N_m=0.0))
    q = np.array([0.3, 0.5, -0.4, -1.3, 0.2, 0.7, 0.1])
    fuselage = np.r_[0.15, -0.1, 0.7, 1.0, 2.0, -3.0, np.zeros(6)]
    tau = controller.GetOutputPort("arm_torque").Eval(fix_inputs(controller, np.r_[q, np.zeros(7)], fuselage))
    hold = JointHoldController(scenario, q, scenario.arm_hold)
    hold_context = hold.CreateDefaultContext()
    hold.GetInputPort("arm_state").FixValue(hold_context, np.r_[q, np.zeros(7)])
    hold.GetInputPort("fuselage_state").FixValue(hold_context, fuselage)
    np.testing.assert_allclose(tau, hold.GetOutputPort("arm_torque").Eval(hold_context), rtol=1e-10, atol=1e-10)
    assert np.linalg.norm(tau) > 10.0  # gravity is really in it


def test_cartesian_spring_pulls_toward_the_target_with_gains_in_the_base_frame():
    """τ − g = J_qᵀ [R_Wm K R_mW δ; R_Wm K_R R_mW e_R] with J_q from an independent plant."""
    scenario = fixed_scenario()
    config = ImpedanceConfig(stiffness_diag=[500.0, 900.0, 1300.0, 30.0, 50.0, 70.0], cog_stiffness_N_m=0.0)
    controller = CartesianImpedanceController(scenario, config)
    q = np.array([0.1, 0.6, 0.2, -1.2, 0.1, 0.9, 0.0])
    arm = np.r_[q, np.zeros(7)]
    base = controller.ee_target_here(np.zeros(12), arm)
    gravity = controller.GetOutputPort("arm_torque").Eval(fix_inputs(controller, arm, target=base))

    builder = DiagramBuilder()
    am = add_aerial_manipulator(builder, scenario)
    plant = am.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, am.arm, q)
    J = plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, am.frame_E, np.zeros(3), plant.world_frame(), plant.world_frame()
    )
    R = R_Wm_of(am)
    K_v = R @ np.diag(config.stiffness_diag[:3]) @ R.T
    K_w = R @ np.diag(config.stiffness_diag[3:]) @ R.T

    delta = np.array([0.01, -0.02, 0.005])  # m, in W
    target = base.copy()
    target[0:3] += delta
    tau = controller.GetOutputPort("arm_torque").Eval(fix_inputs(controller, arm, target=target))
    np.testing.assert_allclose(tau - gravity, J[3:6].T @ (K_v @ delta), rtol=1e-9, atol=1e-9)
    # Positive work along the joint motion that moves the tcp toward the target.
    assert (tau - gravity) @ np.linalg.pinv(J[3:6]) @ delta > 0

    theta = 0.02  # rad about W z
    R_WEd = RotationMatrix.MakeZRotation(theta) @ RollPitchYaw(base[3:6]).ToRotationMatrix()
    target = base.copy()
    target[3:6] = RollPitchYaw(R_WEd).vector()
    tau = controller.GetOutputPort("arm_torque").Eval(fix_inputs(controller, arm, target=target))
    e_R = 2.0 * np.sin(theta / 2) * np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(tau - gravity, J[0:3].T @ (K_w @ e_R), rtol=1e-9, atol=1e-9)


def test_torques_are_clipped_to_the_effort_limits():
    scenario = fixed_scenario()
    q = np.array(scenario.initial_arm_pose())
    far = ImpedanceConfig(stiffness_diag=[5e4, 5e4, 5e4, 500.0, 500.0, 500.0])
    for fraction in (1.0, 0.5):
        far.torque_limit_fraction = fraction
        controller = CartesianImpedanceController(scenario, far)
        target = controller.ee_target_here(np.zeros(12), np.r_[q, np.zeros(7)])
        target[0:3] += [0.4, 0.3, 0.3]
        context = fix_inputs(controller, np.r_[q, np.zeros(7)], target=target)
        terms = controller.torque_terms(context)
        limit = fraction * LWR_TORQUE_LIMITS
        assert np.all(np.abs(terms["total"]) <= limit + 1e-12)
        saturated = np.abs(terms["unclipped"]) > limit
        assert saturated.sum() >= 3
        np.testing.assert_allclose(np.abs(terms["total"][saturated]), limit[saturated], rtol=1e-15)


# ----------------------------------------------------------------- closed loop, fixed base


def test_static_stiffness_on_a_fixed_base():
    """A constant tcp force F (and separately a torque) displaces the tcp by K⁻¹F, ±2 %.
    The CoG term is off so that the null-space torque vanishes at rest (no leak)."""
    config = ImpedanceConfig(stiffness_diag=[800.0, 1200.0, 1000.0, 60.0, 80.0, 70.0], cog_stiffness_N_m=0.0)
    q0 = fixed_scenario().initial_arm_pose()
    force = np.array([10.0, -6.0, 8.0])  # N, in W
    simulator, h = fixed_base_loop(config, q0, force_W=force)
    simulator.AdvanceTo(4.0)
    R = R_Wm_of(h["am"])
    expected = R @ ((R.T @ force) / np.array(config.stiffness_diag[:3]))
    X_WE = tcp_pose(h, simulator)
    displacement = X_WE.translation() - h["target"][0:3]
    error = np.linalg.norm(displacement - expected) / np.linalg.norm(expected)
    assert error < 0.02, (displacement, expected, error)
    rotation = (X_WE.rotation() @ RollPitchYaw(h["target"][3:6]).ToRotationMatrix().inverse()).ToAngleAxis()
    assert abs(rotation.angle()) < 1e-3  # a pure force at E does not turn E

    torque = np.array([1.0, -0.6, 0.8])  # N m, in W
    simulator, h = fixed_base_loop(config, q0, torque_W=torque)
    simulator.AdvanceTo(4.0)
    expected = R @ ((R.T @ torque) / np.array(config.stiffness_diag[3:]))
    X_WE = tcp_pose(h, simulator)
    rotation = (X_WE.rotation() @ RollPitchYaw(h["target"][3:6]).ToRotationMatrix().inverse()).ToAngleAxis()
    rotation_vector = rotation.angle() * rotation.axis()
    error = np.linalg.norm(rotation_vector - expected) / np.linalg.norm(expected)
    assert error < 0.02, (rotation_vector, expected, error)
    assert np.linalg.norm(X_WE.translation() - h["target"][0:3]) < 1e-4


@pytest.mark.parametrize("mode", ["plane", "yaw_axis"])
def test_null_space_torque_exerts_no_task_force(mode):
    """Undamped projector (λ = 0): J⁺ᵀ τ_NSp = 0 at random configurations (1e-9 relative);
    damped (λ > 0): ‖τ_NSp‖ ≤ ‖τ_CoG‖, the projector's norm never exceeds 1."""
    scenario = scenario_for("flettner")
    rng = np.random.default_rng(4)
    exact = CartesianImpedanceController(scenario, ImpedanceConfig(mode=mode, pinv_damping=0.0))
    damped = CartesianImpedanceController(scenario, ImpedanceConfig(mode=mode, pinv_damping=0.05))
    suffix = "_8" if mode == "yaw_axis" else ""
    checked = 0
    worst = 0.0
    while checked < 15:
        q = rng.uniform(-0.8, 0.8, 7) * np.array([2.9, 2.0, 2.9, 2.0, 2.9, 2.0, 2.9])
        arm = np.r_[q, rng.normal(0.0, 0.3, 7)]
        fuselage = np.r_[rng.normal(0, 0.1, 2), rng.uniform(-3, 3), rng.normal(0, 1, 3), rng.normal(0, 0.2, 6)]
        target = exact.ee_target_here(fuselage, np.r_[q + rng.normal(0, 0.05, 7), np.zeros(7)])
        terms = exact.torque_terms(fix_inputs(exact, arm, fuselage, target))
        J = terms["J" + suffix]
        if np.linalg.svd(J, compute_uv=False).min() < 0.05:
            continue  # near a singularity the undamped J⁺ is ill-conditioned by design
        residual = terms["J" + suffix + "_pinv"].T @ terms["null_space" + suffix]
        scale = np.linalg.norm(terms["cog" + suffix])
        assert scale > 1e-3
        worst = max(worst, np.linalg.norm(residual) / scale)
        terms = damped.torque_terms(fix_inputs(damped, arm, fuselage, target))
        assert np.linalg.norm(terms["null_space" + suffix]) <= np.linalg.norm(terms["cog" + suffix]) * (1 + 1e-12)
        checked += 1
    assert worst < 1e-9, worst


def test_cog_approaches_the_plane_while_the_end_effector_stays_on_target():
    simulator, h = fixed_base_loop(ImpedanceConfig(), Q_ELBOW_OUT, log_period_s=0.05)
    simulator.AdvanceTo(8.0)  # the damped self-motion: 83 -> 3 mm in 8 s
    distance = log_data(simulator, h["logs"]["cog_distance"])[0]
    error = np.linalg.norm(log_data(simulator, h["logs"]["ee_position_error"]), axis=0)
    assert abs(distance[0]) > 0.08  # m, start: elbow out
    assert abs(distance[-1]) < 0.1 * abs(distance[0])
    assert np.max(error) < 0.01 and error[-1] < 1e-3  # m


def test_near_singular_wrist_stays_bounded():
    """q6 ≈ 0 aligns joints 5 and 7 (the null space turns into the 5–7 counter-rotation, so
    the CoG can only partly be served, as in the paper's experiment); with q2 = q6 = 0 the
    Jacobian loses rank. The damped J⁺ keeps ‖J⁺‖ ≤ 1/(2λ), torques finite and in limits,
    and the arm can approach q6 = 0 under control."""
    scenario = fixed_scenario()
    config = ImpedanceConfig()
    lam = config.pinv_damping
    controller = CartesianImpedanceController(scenario, config)
    for q in ([0.3, 0.7, 0.4, -1.3, 0.5, 1e-9, 0.2], [0.3, 0.0, 0.4, -1.3, 0.5, 0.0, 0.2]):
        q = np.array(q)
        target = controller.ee_target_here(np.zeros(12), np.r_[q + [0, 0.1, 0, 0.1, 0, 0.2, 0], np.zeros(7)])
        terms = controller.torque_terms(fix_inputs(controller, np.r_[q, 0.2 * np.ones(7)], target=target))
        assert np.all(np.isfinite(terms["total"]))
        assert np.all(np.abs(terms["total"]) <= LWR_TORQUE_LIMITS)
        assert np.linalg.norm(terms["J_pinv"], 2) <= 1.0 / (2.0 * lam) + 1e-9
        assert np.linalg.norm(terms["null_space"]) <= np.linalg.norm(terms["cog"]) * (1 + 1e-12)
    singular_values = np.linalg.svd(terms["J"], compute_uv=False)
    assert singular_values[-1] < 1e-9  # q2 = q6 = 0 really is singular

    q_end = np.array([0.3, 0.7, 0.4, -1.3, 0.5, 0.0, 0.2])
    start = q_end.copy()
    start[5] = 0.15
    simulator, h = fixed_base_loop(config, start, target_q=q_end)
    simulator.AdvanceTo(3.0)
    torque = log_data(simulator, h["logs"]["arm_torque"])
    q6 = log_data(simulator, h["logs"]["arm_state"])[5]
    error = np.linalg.norm(log_data(simulator, h["logs"]["ee_position_error"]), axis=0)
    assert np.all(np.isfinite(torque)) and np.all(np.abs(torque) <= LWR_TORQUE_LIMITS[:, None])
    assert abs(q6[-1]) < 0.05  # rad: the wrist did get near-degenerate
    assert error[-1] < 3e-3  # m


def test_protection_wall_repels_and_lets_the_end_effector_slide():
    """Target 0.10 m beyond a wall and 0.10 m along it: the tcp stops at the wall with the
    series-spring penetration K s / (K + k_wall) and reaches the target's lateral position."""
    scenario = fixed_scenario()
    q0 = scenario.initial_arm_pose()
    config = ImpedanceConfig()
    probe = CartesianImpedanceController(scenario, config)
    am = make_nominal_plant(scenario)  # X_Wm at the fixed fuselage pose (H = W)
    X_Wm = am.plant.CalcRelativeTransform(am.plant.CreateDefaultContext(), am.plant.world_frame(), am.frame_m)
    p_m0 = X_Wm.inverse().multiply(probe.ee_target_here(np.zeros(12), np.r_[q0, np.zeros(7)])[0:3])
    gap = 0.03  # m, wall in front of the tcp along x_m
    config.wall = ProtectionWallConfig(enabled=True, normal_m=[-1.0, 0.0, 0.0], offset_m=-(p_m0[0] + gap))
    beyond = 0.10
    offset_W = X_Wm.rotation().matrix() @ np.array([beyond, 0.10, 0.0])
    simulator, h = fixed_base_loop(config, q0, target_offset_W=offset_W)
    simulator.AdvanceTo(3.0)
    p_W = h["target"][0:3, None] - log_data(simulator, h["logs"]["ee_position_error"])
    p_m = X_Wm.inverse().multiply(p_W)
    penetration = p_m[0] - (p_m0[0] + gap)
    expected = config.stiffness_diag[0] * (beyond - gap) / (config.stiffness_diag[0] + config.wall.stiffness_N_m)
    np.testing.assert_allclose(penetration[-1], expected, rtol=0.1)  # 2.7 mm at the defaults
    assert np.max(penetration) < 5e-3  # m
    assert abs(p_m[1, -1] - (p_m0[1] + 0.10)) < 1e-3  # slid 0.10 m along the wall
    assert abs(p_m[2, -1] - p_m0[2]) < 1e-3


# ------------------------------------------------------------------ hover, 8-DoF yaw axis


def hover_with_impedance(mode, q0, duration_s, target_offset_W=(0.0, 0.0, 0.0)):
    """The Flettner hovering under its helicopter loops with the arm under the impedance
    controller holding the tcp at its initial world pose (moved by ``target_offset_W``,
    m); in mode yaw_axis the yaw loop follows the controller's yaw_target. Returns (CoG
    horizontal distance to the yaw axis at the end, final tcp error, max |roll|, |pitch|)."""
    scenario = scenario_for("flettner", arm={"q0_rad": [float(x) for x in q0]})
    builder = DiagramBuilder()
    am = add_aerial_manipulator(builder, scenario)
    plant = am.plant
    helicopter = add_helicopter(builder, am, scenario)
    controller = builder.AddNamedSystem(
        "arm.impedance", CartesianImpedanceController(scenario, ImpedanceConfig(mode=mode))
    )
    fuselage = plant.get_state_output_port(am.airframe)
    builder.Connect(plant.get_state_output_port(am.arm), controller.GetInputPort("arm_state"))
    builder.Connect(fuselage, controller.GetInputPort("fuselage_state"))
    builder.Connect(controller.GetOutputPort("arm_torque"), plant.get_actuation_input_port(am.arm))
    target = controller.ee_target_here(np.zeros(12), np.r_[q0, np.zeros(7)])
    target[:3] += target_offset_W
    builder.Connect(
        builder.AddNamedSystem("ee_target", ConstantVectorSource(target)).get_output_port(),
        controller.GetInputPort("ee_target"),
    )
    builder.Connect(
        builder.AddNamedSystem("position_target", ConstantVectorSource(np.zeros(3))).get_output_port(),
        helicopter.position.GetInputPort("position_target"),
    )
    if mode == "yaw_axis":
        builder.Connect(controller.GetOutputPort("yaw_target"), helicopter.yaw.GetInputPort("yaw_target"))
    else:
        builder.Connect(
            builder.AddNamedSystem("yaw_target", ConstantVectorSource([0.0])).get_output_port(),
            helicopter.yaw.GetInputPort("yaw_target"),
        )
    log = LogVectorOutput(fuselage, builder, 0.05)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    helicopter.hold_weight(context, scenario.gravity_m_s2)
    simulator = Simulator(diagram, context)
    simulator.get_mutable_integrator().set_target_accuracy(1e-4)
    simulator.AdvanceTo(duration_s)
    plant_context = plant.GetMyContextFromRoot(context)
    r_cog = plant.CalcCenterOfMassPositionInWorld(plant_context, am.arm_and_gripper_instances())
    p_WH = plant.GetPositions(plant_context, am.airframe)[3:6]
    error = controller.GetOutputPort("ee_position_error").Eval(controller.GetMyContextFromRoot(context))
    tilt = np.max(np.abs(log.FindLog(context).data()[0:2]))
    return float(np.hypot(*(r_cog - p_WH)[:2])), float(np.linalg.norm(error)), float(tilt)


def test_yaw_axis_mode_brings_the_cog_closer_to_the_yaw_axis_than_the_plane_mode():
    """Flettner (paper Fig. 3), standard pose (CoG on the yaw axis), the tcp target moved
    0.15 m sideways, 10 s of hover. The plane mode keeps the CoG in the symmetry plane;
    the 8-DoF mode also yaws the helicopter toward the line base-axis-tcp (measured: 25.0
    vs 19.4 mm from the axis)."""
    q0 = list(ARM_POSES["flettner"])
    plane, plane_error, plane_tilt = hover_with_impedance("plane", q0, 10.0, (0.0, 0.15, 0.0))
    yaw, yaw_error, yaw_tilt = hover_with_impedance("yaw_axis", q0, 10.0, (0.0, 0.15, 0.0))
    assert yaw < plane - 0.004, (yaw, plane)
    assert plane_error < 2e-3 and yaw_error < 2e-3  # m: the arm keeps the tcp on the target
    assert max(plane_tilt, yaw_tilt) < 0.05  # rad: a calm hover


def test_yaw_target_integrates_the_yaw_joint_torque():
    scenario = scenario_for("flettner")
    config = ImpedanceConfig(mode="yaw_axis")
    controller = CartesianImpedanceController(scenario, config)
    q = np.array([0.5, -0.34, 0.4, -1.2, 0.2, 0.9, 0.0])
    fuselage = np.r_[0.0, 0.0, 0.4, np.zeros(9)]
    context = fix_inputs(controller, np.r_[q, np.zeros(7)], fuselage)
    controller.set_yaw_target(context, 0.4)  # and the home heading: no home torque here
    np.testing.assert_allclose(controller.GetOutputPort("yaw_target").Eval(context), [0.4], rtol=1e-15)
    tau_psi = controller.torque_terms(context)["yaw_torque"]
    assert abs(tau_psi) > 0.1  # N m: the CoG is 0.05 m off the axis and not in balance
    rate = controller.EvalTimeDerivatives(context).CopyToVector()[0]
    np.testing.assert_allclose(
        rate,
        np.clip(
            tau_psi / config.yaw_joint_damping_N_m_s_rad, -config.yaw_rate_limit_rad_s, config.yaw_rate_limit_rad_s
        ),
        rtol=1e-12,
    )
    # Anti-windup: a target leading the yaw beyond the limit in the rate's direction holds.
    controller.set_yaw_target(context, 0.4 + np.sign(rate) * (config.yaw_offset_limit_rad + 0.01))
    assert controller.EvalTimeDerivatives(context).CopyToVector()[0] == 0.0


# ------------------------------------------------------------------------- torque lag


def test_joint_torque_lag():
    lag = JointTorqueLag(0.005)
    assert lag.ToAutoDiffXdMaybe() is not None
    assert lag.GetInputPort("torque_command").size() == 7 and lag.GetOutputPort("torque").size() == 7
    context = lag.CreateDefaultContext()
    assert context.num_continuous_states() == 7
    command = np.array([1.0, -2.0, 3.0, 0.0, 5.0, -6.0, 7.0])
    lag.GetInputPort("torque_command").FixValue(context, command)
    context.SetContinuousState(0.5 * command)
    np.testing.assert_allclose(lag.EvalTimeDerivatives(context).CopyToVector(), 0.5 * command / 0.005, rtol=1e-12)
    np.testing.assert_allclose(lag.GetOutputPort("torque").Eval(context), 0.5 * command, rtol=1e-15)
    with pytest.raises(ConfigError, match=r"impedance\.torque_lag_s"):
        JointTorqueLag(0.0)


def test_discrete_joint_torque_lag_is_the_exact_sampled_lag():
    """With a discrete plant the lag is its zero-order-hold discretisation: after k steps
    of a held command the torque is the continuous lag's step response at k T, exactly."""
    tau_s, step = 0.005, 0.001
    lag = JointTorqueLag(tau_s, time_step=step)
    context = lag.CreateDefaultContext()
    assert context.num_continuous_states() == 0 and context.get_discrete_state_vector().size() == 7
    command = np.array([1.0, -2.0, 3.0, 0.0, 5.0, -6.0, 7.0])
    lag.GetInputPort("torque_command").FixValue(context, command)
    simulator = Simulator(lag, context)
    simulator.AdvanceTo(0.0105)  # updates at 0, 1, ..., 10 ms: 11 steps
    np.testing.assert_allclose(
        lag.GetOutputPort("torque").Eval(context), command * (1.0 - np.exp(-0.011 / tau_s)), rtol=1e-12
    )


# ---------------------------------------------------------------------------- config


def test_config_loads_from_yaml_with_real_types():
    config = yaml_load_typed(
        schema=ImpedanceConfig,
        data="""
mode: yaw_axis
stiffness_diag: [1000, 1000, 900, 50, 50, 40]
wall: {enabled: true, offset_m: 0.2}
""",
        defaults=ImpedanceConfig(),
    )
    assert config.mode == "yaw_axis" and config.stiffness_diag[2] == 900.0
    assert config.wall.enabled and config.wall.offset_m == 0.2 and config.wall.normal_m == [0.0, 0.0, 1.0]
    assert config.validate() is config


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(mode="flying"), r"impedance\.mode: unknown mode 'flying'"),
        (
            dict(stiffness_diag=[800.0, 800.0, -1.0, 60.0, 60.0, 60.0]),
            r"impedance\.stiffness_diag\[2\]: must be > 0 \(K_x symmetric positive definite\)",
        ),
        (dict(damping_diag=[60.0, 60.0, 60.0, 4.0, 0.0, 4.0]), r"impedance\.damping_diag\[4\]: must be > 0"),
        (dict(stiffness_diag=[800.0] * 5), r"impedance\.stiffness_diag: expected 6 values, got 5"),
        (dict(damping_diag=[60.0] * 7), r"impedance\.damping_diag: expected 6 values, got 7"),
        (dict(cog_stiffness_N_m=-5.0), r"impedance\.cog_stiffness_N_m: must be finite and >= 0"),
        (dict(cog_damping_N_s_m=float("nan")), r"impedance\.cog_damping_N_s_m"),
        (dict(pinv_damping=-0.1), r"impedance\.pinv_damping"),
        (dict(plane_normal_H=[0.0, 0.0, 0.0]), r"impedance\.plane_normal_H: must not be the zero vector"),
        (dict(torque_limit_fraction=1.5), r"impedance\.torque_limit_fraction: must be in \(0, 1\]"),
        (dict(yaw_joint_damping_N_m_s_rad=0.0), r"impedance\.yaw_joint_damping_N_m_s_rad"),
        (dict(cog_force_point="wrist"), r"impedance\.cog_force_point: unknown point 'wrist'"),
        (dict(wall=ProtectionWallConfig(stiffness_N_m=-1.0)), r"impedance\.wall\.stiffness_N_m"),
        (dict(wall=ProtectionWallConfig(normal_m=[1.0, 0.0])), r"impedance\.wall\.normal_m: expected 3 values"),
    ],
)
def test_bad_values_are_rejected_naming_the_field(change, message):
    config = copy.deepcopy(ImpedanceConfig())
    for key, value in change.items():
        setattr(config, key, value)
    with pytest.raises(ConfigError, match=message):
        config.validate()
    with pytest.raises(ConfigError, match=message):
        CartesianImpedanceController(scenario_for("main_tail"), config)


def test_ee_target_vector_layout():
    np.testing.assert_array_equal(ee_target_vector([1, 2, 3], [4, 5, 6], [7, 8, 9], [10, 11, 12]), np.arange(1.0, 13.0))


def test_null_space_keeps_joints_off_their_limits():
    """Joint-limit avoidance: inside the margin a joint is pushed back, only in the null space."""
    from conftest import scenario_for

    from aerial_manip.control.impedance import CartesianImpedanceController
    from aerial_manip.core.config import ImpedanceConfig

    config = ImpedanceConfig(
        cog_stiffness_N_m=0.0, cog_damping_N_s_m=0.0, null_space_damping_N_m_s_rad=0.0, pinv_damping=0.0
    )
    controller = CartesianImpedanceController(scenario_for("main_tail"), config)
    context = controller.CreateDefaultContext()
    q = np.array([0.0, 0.6, 2.9, -1.2, 0.0, 0.9, 0.0])  # joint 3 at 2.9 rad: inside the 0.25 margin
    controller.GetInputPort("arm_state").FixValue(context, np.r_[q, np.zeros(7)])
    controller.GetInputPort("fuselage_state").FixValue(context, np.zeros(12))
    controller.GetInputPort("ee_target").FixValue(
        context, controller.ee_target_here(np.zeros(12), np.r_[q, np.zeros(7)])
    )
    terms = controller.torque_terms(context)
    limit = np.radians(170) - config.joint_limit_margin_rad
    expected = np.zeros(7)
    expected[2] = -config.joint_limit_stiffness_N_m_rad * (2.9 - limit)
    np.testing.assert_allclose(terms["cog"], expected, atol=1e-12)
    # Projected into the null space: no end-effector wrench, J⁺ᵀ τ_NSp = 0.
    np.testing.assert_allclose(terms["J_pinv"].T @ terms["null_space"], np.zeros(6), atol=1e-9)
    assert terms["null_space"][2] < 0


def test_flettner_standard_pose_carries_the_arm_cog_on_the_yaw_axis():
    """The start of the 8-DoF scheme (Fig. 3): with the fuselage level, the arm's CoG is
    within 3 mm of the yaw axis, every joint at least 0.3 rad inside its limits."""
    scenario = scenario_for("flettner")
    am = make_nominal_plant(scenario)
    context = am.plant.CreateDefaultContext()
    r = am.plant.CalcCenterOfMassPositionInWorld(context, am.arm_and_gripper_instances())
    assert np.hypot(r[0], r[1]) < 3e-3, r
    for joint, q in zip(am.arm_joints, ARM_POSES["flettner"]):
        assert joint.position_lower_limits()[0] + 0.3 < q < joint.position_upper_limits()[0] - 0.3


# ------------------------------------------------------------------ targets in the base frame


def _torque(controller, fuselage, arm, target):
    context = controller.CreateDefaultContext()
    controller.GetInputPort("fuselage_state").FixValue(context, fuselage)
    controller.GetInputPort("arm_state").FixValue(context, arm)
    controller.GetInputPort("ee_target").FixValue(context, target)
    return (
        controller.GetOutputPort("arm_torque").Eval(context).copy(),
        controller.GetOutputPort("ee_position_error").Eval(context).copy(),
        controller.GetOutputPort("ee_position_m").Eval(context).copy(),
    )


@pytest.mark.parametrize("airframe", ["main_tail", "flettner"])
def test_a_base_frame_target_is_the_world_target_placed_with_the_fuselage_state(airframe):
    """The same target given in m (with its rate relative to m) or in W (placed with the
    fuselage pose and twist) gives the same torques; in m, the fuselage position does not
    enter the torques at all (what keeps GPS out of the arm's loop)."""
    from pydrake.math import RigidTransform, RollPitchYaw

    scenario = scenario_for(airframe)
    world = CartesianImpedanceController(scenario, ImpedanceConfig())
    base = CartesianImpedanceController(scenario, ImpedanceConfig(target_frame="base"))
    am = make_nominal_plant(scenario)
    X_Hm = am.plant.CalcRelativeTransform(am.plant.CreateDefaultContext(), am.fuselage.body_frame(), am.frame_m)
    rng = np.random.default_rng(4)
    q0 = np.asarray(ARM_POSES[airframe])
    for _ in range(4):
        fuselage = np.concatenate(
            [rng.uniform(-0.2, 0.2, 3), rng.uniform(-5, 5, 3), rng.uniform(-0.3, 0.3, 3), rng.uniform(-1, 1, 3)]
        )
        arm = np.concatenate([q0 + rng.uniform(-0.2, 0.2, 7), rng.uniform(-0.3, 0.3, 7)])
        p_m, rpy_m = rng.uniform(-0.3, 0.3, 3) + [0.3, 0.0, 0.9], rng.uniform(-0.5, 0.5, 3)
        v_m, w_m = rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.2, 0.2, 3)
        X_WH = RigidTransform(RollPitchYaw(fuselage[0:3]), fuselage[3:6])
        X_Wm = X_WH @ X_Hm
        R_Wm = X_Wm.rotation().matrix()
        p_W = X_Wm @ p_m
        w_W = fuselage[6:9]
        v_W = fuselage[9:12] + np.cross(w_W, p_W - fuselage[3:6]) + R_Wm @ v_m
        R_W = X_Wm.rotation() @ RollPitchYaw(rpy_m).ToRotationMatrix()
        target_W = ee_target_vector(p_W, RollPitchYaw(R_W).vector(), v_W, w_W + R_Wm @ w_m)
        target_m = ee_target_vector(p_m, rpy_m, v_m, w_m)
        tau_w, error_w, p_mE_w = _torque(world, fuselage, arm, target_W)
        tau_b, error_b, p_mE_b = _torque(base, fuselage, arm, target_m)
        np.testing.assert_allclose(tau_b, tau_w, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(error_b, error_w, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(p_mE_b, p_mE_w, atol=1e-14)
        moved = fuselage.copy()
        moved[3:6] += rng.uniform(-3, 3, 3)  # another GPS position, the same everything else
        np.testing.assert_allclose(_torque(base, moved, arm, target_m)[0], tau_b, rtol=1e-12, atol=1e-10)
