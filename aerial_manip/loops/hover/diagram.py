"""The hover closed loop: plant + rotor + helicopter controllers + arm controller.

Continuous by default and every system scalar-convertible, so the same diagram simulates,
trims and linearises; ``time_step`` > 0 builds the discrete twin for simulation only, and
``discrete_context`` carries a continuous context (a trim) over to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder

from aerial_manip.control.helicopter import HelicopterModel
from aerial_manip.core.config import RotorConfig, Scenario, coupled
from aerial_manip.loops.closed_loop import (
    ArmSystems,
    HelicopterSystems,
    add_arm_controller,
    add_helicopter,
    add_pole_environment,
)
from aerial_manip.physics.disturbances import (
    ArmJointSwing,
    EndEffectorTargetMotion,
    FuselageGust,
    joint_swing_amplitudes,
)
from aerial_manip.physics.plant import AerialManipulator, add_aerial_manipulator
from aerial_manip.physics.turbulence import turbulence_forces
from aerial_manip.sensors.ideal import add_ft_sensor


@dataclass
class HoverDiagram:
    """A built hover closed loop and the handles into it.

    ``systems``: the named systems, by role: ``rotor``, ``position``, ``attitude``,
    ``yaw``, ``compensator`` (with C), ``arm`` (the arm's controller), ``ft_sensor``,
    ``gust`` and ``ee_target_motion`` (disturbed hover), ``wind`` and ``aerodynamic_loads``
    (turbulence), ``pole_jam`` and ``grasp`` (the pole scene), ``arm_swing`` (the held
    arm's swing).
    """

    diagram: Diagram
    am: AerialManipulator
    scenario: Scenario
    model: HelicopterModel
    helicopter: HelicopterSystems
    arm: ArmSystems
    systems: dict = field(default_factory=dict)
    # The AutoDiffXd copy of ``diagram``, made on first use (trim.state_jacobian).
    autodiff: Diagram | None = None

    def fuselage_state(self, context) -> np.ndarray:
        """The exported ``fuselage_state`` [rpy_WH (rad), p_WH (m), w_WH_W (rad/s), v_WH_W (m/s)]
        at the root ``context``."""
        return self.diagram.GetOutputPort("fuselage_state").Eval(context)


def make_hover_diagram(
    scenario: Scenario | None = None,
    *,
    open_attitude_loop: bool = False,
    true_rotor: RotorConfig | None = None,
    time_step: float = 0.0,
) -> HoverDiagram:
    """The hover closed loop (continuous unless ``time_step`` > 0).

    The arm is held in joint space (PD + gravity compensation) when
    ``scenario.coupling`` is "none", and otherwise runs the Cartesian impedance
    controller with the null-space CoG control and compensator that the coupling mode
    decides (``config.coupled``). With ``scenario.disturbance.enabled``, a lateral gust
    acts on the fuselage and the end-effector target sways (both start at rest after
    t = 0, so the diagram still trims and linearises at t = 0). With
    ``scenario.turbulence.enabled``, the Dryden wind and its loads on the fuselage and
    rotor act (``turbulence.py``; calm until ``turbulence.start_s`` > 0, so the trim is
    the calm one, while the loads' derivatives, the rotor's damping, enter A).
    ``true_rotor``: the rotor the physics runs when it differs from what the controllers
    know. With ``scenario.arm_swing.enabled`` the held arm swings through its
    workspace (``disturbances.ArmJointSwing``; at rest until it starts). With
    ``scenario.scene.enabled``, the pole stands in its fixing, held by the jam
    (``environment.PoleJam``), and the gripper holds it through the grasp spring
    (``GraspCoupling``) as far as the ``grasp`` input closes it (0 open … 1 closed): a
    closed grasp at a stuck jam couples the hover to the ground, and both springs and
    the jam's stuck point enter A. ``time_step`` > 0 (s): a discrete plant with the rotor's lags in their exact
    sampled form (``closed_loop``), for simulation only: trim and linearise the
    continuous diagram (0, the default) and carry its state over (``discrete_context``).

    Exported inputs: ``position_target`` (3, m, in W), ``yaw_target`` (1, rad; not in
    modes kinematic_yaw and full_yaw, where the manipulator commands yaw), ``ee_target`` (12, the
    impedance controller's world target [p, rpy, v, w]; coupling modes only), and with
    ``open_attitude_loop`` ``angular_acceleration_command`` (2, rad/s²). Exported
    outputs: ``fuselage_state`` (12), ``fuselage_acceleration`` (6, [α_WH_W; a_WHo_W]),
    ``arm_state`` (14), ``ft_wrench`` (6),
    ``rotor_wrench_H`` (6), ``rotor_generated`` (4), ``arm_torque`` (7), ``body_poses``,
    in coupling modes ``ee_position_error`` (3, m) and ``cog_distance`` (1, m), and with
    the scene ``pole_state`` (2: slide m, rate m/s) and ``grasp_force`` (3, N, on the
    gripper, in W).
    """
    scenario = coupled(scenario if scenario is not None else Scenario())
    builder = DiagramBuilder()
    am = add_aerial_manipulator(builder, scenario, time_step=time_step)
    if am.floating_joint is None:
        raise ValueError("airframe.fixed_to_world: a hover needs a free-flying fuselage")
    ft = add_ft_sensor(builder, am)
    systems = dict(ft_sensor=ft)
    disturbance = scenario.disturbance
    extra_forces = []
    if disturbance.enabled:
        gust = builder.AddNamedSystem("disturbance.gust", FuselageGust(int(am.fuselage.index()), disturbance))
        extra_forces.append(gust.GetOutputPort("spatial_force"))
        systems["gust"] = gust
    if scenario.scene.enabled:
        environment = add_pole_environment(builder, am, scenario)
        extra_forces.append(environment.grasp.GetOutputPort("spatial_force"))
        systems.update(pole_jam=environment.jam, grasp=environment.grasp)
        builder.ExportInput(environment.grasp.GetInputPort("grasp"), "grasp")
        builder.ExportOutput(am.plant.get_state_output_port(am.scene), "pole_state")
        builder.ExportOutput(environment.grasp.GetOutputPort("grasp_force"), "grasp_force")
    turbulence = turbulence_forces(builder, am, scenario, rotor_config=true_rotor)
    helicopter = add_helicopter(
        builder,
        am,
        scenario,
        ft_wrench=ft.GetOutputPort("wrench"),
        extra_forces=extra_forces + turbulence,
        true_rotor=true_rotor,
        open_attitude_loop=open_attitude_loop,
        time_step=time_step,
    )
    for force in turbulence:
        systems.update(wind=force.systems.wind, aerodynamic_loads=force.systems.loads)
    systems.update(
        rotor=helicopter.rotor, position=helicopter.position, attitude=helicopter.attitude, yaw=helicopter.yaw
    )
    if helicopter.compensator is not None:
        systems["compensator"] = helicopter.compensator
    joint_target = None
    if scenario.arm_swing.enabled:
        swing = builder.AddNamedSystem("disturbance.arm_swing", _arm_swing(am, scenario))
        joint_target = swing.GetOutputPort("arm_target")
        systems["arm_swing"] = swing
    arm = add_arm_controller(builder, am, scenario, joint_target=joint_target, time_step=time_step)
    systems["arm"] = arm.controller
    yaw_from_arm = arm.impedance and scenario.impedance.mode == "yaw_axis"
    if arm.impedance:
        target_input = arm.controller.GetInputPort("ee_target")
        if disturbance.enabled:
            motion = builder.AddNamedSystem("disturbance.ee_target_motion", EndEffectorTargetMotion(disturbance))
            builder.Connect(motion.GetOutputPort("ee_target"), target_input)
            target_input = motion.GetInputPort("ee_target")
            systems["ee_target_motion"] = motion
        builder.ExportInput(target_input, "ee_target")
        if yaw_from_arm:
            builder.Connect(arm.controller.GetOutputPort("yaw_target"), helicopter.yaw.GetInputPort("yaw_target"))
        builder.ExportOutput(arm.controller.GetOutputPort("ee_position_error"), "ee_position_error")
        builder.ExportOutput(arm.controller.GetOutputPort("cog_distance"), "cog_distance")
    _export(builder, am, helicopter, arm, ft, yaw_from_arm=yaw_from_arm, open_attitude_loop=open_attitude_loop)
    diagram = builder.Build()
    gains = scenario.helicopter_control
    name = f"hover_{scenario.airframe.name}_{gains.decoupling}" + ("_C" if gains.compensator else "")
    diagram.set_name(name if not arm.impedance else f"{name}_{scenario.coupling}")
    return HoverDiagram(
        diagram=diagram,
        am=am,
        scenario=scenario,
        model=helicopter.model,
        helicopter=helicopter,
        arm=arm,
        systems=systems,
    )


def _arm_swing(am: AerialManipulator, scenario: Scenario):
    """The ArmJointSwing of ``scenario.arm_swing`` from the initial pose, at the rated
    joint speeds (the model's velocity limits) inside the joint ranges."""
    joints = am.arm_joints
    limits = [
        np.array([getattr(j, name)()[0] for j in joints])
        for name in ("position_lower_limits", "position_upper_limits", "velocity_upper_limits")
    ]
    q0 = scenario.initial_arm_pose()
    return ArmJointSwing(scenario.arm_swing, q0, joint_swing_amplitudes(scenario.arm_swing, q0, *limits))


def _export(builder, am, helicopter, arm, ft, *, yaw_from_arm: bool, open_attitude_loop: bool) -> None:
    """The hover diagram's exported ports (see make_hover_diagram)."""
    plant = am.plant
    builder.ExportInput(helicopter.position.GetInputPort("position_target"), "position_target")
    if not yaw_from_arm:
        builder.ExportInput(helicopter.yaw.GetInputPort("yaw_target"), "yaw_target")
    if open_attitude_loop:
        builder.ExportInput(
            helicopter.attitude.GetInputPort("angular_acceleration_command"), "angular_acceleration_command"
        )
    builder.ExportOutput(plant.get_state_output_port(am.airframe), "fuselage_state")
    builder.ExportOutput(plant.get_generalized_acceleration_output_port(am.airframe), "fuselage_acceleration")
    builder.ExportOutput(plant.get_state_output_port(am.arm), "arm_state")
    builder.ExportOutput(ft.GetOutputPort("wrench"), "ft_wrench")
    builder.ExportOutput(helicopter.rotor.GetOutputPort("wrench_H"), "rotor_wrench_H")
    builder.ExportOutput(helicopter.rotor.GetOutputPort("generated"), "rotor_generated")
    builder.ExportOutput(arm.torque, "arm_torque")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")


def hover_context(hover: HoverDiagram, position_W=(0.0, 0.0, 0.0), yaw: float = 0.0, grasp: float = 0.0):
    """A context at the hover guess: targets fixed, fuselage level at ``position_W``,
    rotor lift = weight, arm at its initial pose (its end-effector target where that
    pose puts it); with the scene, the gripper's closing command ``grasp`` (0…1)."""
    diagram = hover.diagram
    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("position_target").FixValue(context, np.asarray(position_W, float))
    if diagram.HasInputPort("yaw_target"):
        diagram.GetInputPort("yaw_target").FixValue(context, [yaw])
    if diagram.HasInputPort("angular_acceleration_command"):
        diagram.GetInputPort("angular_acceleration_command").FixValue(context, np.zeros(2))
    if diagram.HasInputPort("grasp"):
        diagram.GetInputPort("grasp").FixValue(context, [grasp])
    plant = hover.am.plant
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, hover.am.airframe, np.r_[0.0, 0.0, yaw, position_W])
    hover.helicopter.hold_weight(context, hover.scenario.gravity_m_s2)
    if diagram.HasInputPort("ee_target"):
        arm = hover.arm.controller
        fuselage = plant.GetPositionsAndVelocities(plant_context, hover.am.airframe)
        arm_state = plant.GetPositionsAndVelocities(plant_context, hover.am.arm)
        diagram.GetInputPort("ee_target").FixValue(context, arm.ee_target_here(fuselage, arm_state))
        if hover.scenario.impedance.mode == "yaw_axis":
            arm.set_yaw_target(arm.GetMyContextFromRoot(context), yaw)
    return context


def discrete_context(discrete: HoverDiagram, continuous: HoverDiagram, context):
    """A context of the ``discrete`` hover (``time_step`` > 0) in the state of the
    ``continuous`` one's ``context`` (e.g. its trim): the same time, exported inputs and
    plant state, and every other system's continuous state as that system's discrete
    state (the rotor's lags, the torque lag, the yaw integrator: same size and order).
    Both diagrams must be built from the same scenario."""
    target = discrete.diagram.CreateDefaultContext()
    target.SetTime(context.get_time())
    for i in range(continuous.diagram.num_input_ports()):
        port = continuous.diagram.get_input_port(i)
        if port.HasValue(context):
            discrete.diagram.GetInputPort(port.get_name()).FixValue(target, port.Eval(context))
    source_plant, target_plant = continuous.am.plant, discrete.am.plant
    target_plant.SetPositionsAndVelocities(
        target_plant.GetMyContextFromRoot(target),
        source_plant.GetPositionsAndVelocities(source_plant.GetMyContextFromRoot(context)),
    )
    for system in continuous.diagram.GetSystems():
        if system is source_plant:
            continue
        x = system.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
        if x.size == 0:
            continue
        twin = discrete.diagram.GetSubsystemByName(system.get_name())
        twin_context = twin.GetMyContextFromRoot(target)
        if twin_context.num_discrete_state_groups() == 1 and twin_context.get_discrete_state(0).size() == x.size:
            twin_context.SetDiscreteState(0, x)
        elif twin_context.num_continuous_states() == x.size:
            twin_context.SetContinuousState(x)
        else:
            raise ValueError(f"discrete_context: {system.get_name()!r} has no discrete twin of its {x.size} states")
    return target
