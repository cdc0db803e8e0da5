"""The wiring that both closed loops share: the helicopter (rotor + its controllers) and
the arm controller, added to a builder that holds the plant.

The continuous analysis loop (``hover``) and the sampled simulation loop (``mission``)
differ in what the controllers read (the true state or the sensors' estimate), in the
sample rates of the controllers' outputs, and in the forces that act besides the
rotor's; these are arguments here, so neither loop rewires what the other built.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
from pydrake.systems.framework import DiagramBuilder, OutputPort, System
from pydrake.systems.primitives import ZeroOrderHold

from aerial_manip.control.arm import JointHoldController
from aerial_manip.control.helicopter import (
    AttitudeController,
    Compensator,
    HelicopterModel,
    PositionController,
    YawController,
)
from aerial_manip.control.impedance import CartesianImpedanceController, JointTorqueLag
from aerial_manip.core.config import ControllerRates, RotorConfig, Scenario
from aerial_manip.physics.environment import GraspCoupling, PoleJam
from aerial_manip.physics.plant import AerialManipulator
from aerial_manip.physics.rotor import RotorDynamics, rotor_layout
from aerial_manip.physics.rotor_flapping import rotor_dynamics


@dataclass
class HelicopterSystems:
    """The helicopter's systems in a diagram and the controllers' model of it."""

    rotor: System
    position: System
    attitude: System
    yaw: System
    compensator: System | None
    model: HelicopterModel

    def hold_weight(self, root_context, gravity_m_s2: float) -> None:
        """Sets the rotor's generated lift to the flying system's weight and the rest of
        its state (hub torques, disc tilts) to zero (the hover guess), in the diagram's
        ``root_context``. Both rotor models keep the lift first."""
        weight = self.model.total_mass_kg * gravity_m_s2
        rotor_context = self.rotor.GetMyContextFromRoot(root_context)
        if isinstance(self.rotor, RotorDynamics):
            self.rotor.set_generated(rotor_context, [weight, 0.0, 0.0, 0.0])
        else:
            rotor_context.SetContinuousState(np.r_[weight, np.zeros(rotor_context.num_continuous_states() - 1)])


def add_sample_hold(
    builder: DiagramBuilder, source: OutputPort, rate_hz: float | None, name: str, plant_time_step: float = 0.0
) -> OutputPort:
    """``source`` through a zero-order hold at ``rate_hz`` (a sampled controller's output),
    or ``source`` itself when ``rate_hz`` is None (continuous) or its period is the
    discrete plant's ``plant_time_step``: the plant's step holds its inputs already, and a
    hold in front would add a step of delay (both update at the same instants, the
    plant from the hold's value before its update)."""
    if rate_hz is None or (plant_time_step > 0.0 and abs(1.0 / rate_hz - plant_time_step) <= 1e-12):
        return source
    hold = builder.AddNamedSystem(name, ZeroOrderHold(1.0 / rate_hz, source.size()))
    builder.Connect(source, hold.get_input_port())
    return hold.get_output_port()


def add_applied_forces(builder: DiagramBuilder, am: AerialManipulator, forces: Sequence[OutputPort]) -> None:
    """Connects every spatial-force output in ``forces`` to the plant's one applied
    spatial-force input (through a multiplexer when there are several)."""
    if len(forces) == 1:
        builder.Connect(forces[0], am.plant.get_applied_spatial_force_input_port())
        return
    mux = builder.AddNamedSystem("applied_forces", ExternallyAppliedSpatialForceMultiplexer(len(forces)))
    for i, force in enumerate(forces):
        builder.Connect(force, mux.get_input_port(i))
    builder.Connect(mux.get_output_port(), am.plant.get_applied_spatial_force_input_port())


@dataclass
class EnvironmentSystems:
    """The pole scene's force systems in a diagram."""

    # PoleJam: the fixing's friction on the pole (to the plant's generalized-force input).
    jam: System
    # GraspCoupling: the gripper–pole spring; its ``grasp`` input (0 open … 1 closed) is
    # left unconnected, its ``spatial_force`` output is for the applied forces.
    grasp: System


def add_pole_environment(
    builder: DiagramBuilder, am: AerialManipulator, scenario: Scenario, time_step: float = 0.0
) -> EnvironmentSystems:
    """Adds the jam on the pole's slide (wired to the plant's applied generalized force)
    and the grasp between the tcp and the pole's grasp point (its ``spatial_force`` for
    ``add_helicopter``'s ``extra_forces``). Needs ``scenario.scene.enabled``.
    ``time_step``: the discrete plant's period (s; the jam's states become discrete), 0:
    continuous."""
    plant, add = am.plant, builder.AddNamedSystem
    if am.scene is None:
        raise ValueError("scene.enabled: the pole environment needs the pole scene in the plant")
    jam = add(
        "environment.pole_jam",
        PoleJam(scenario.scene, plant.num_velocities(), am.pole_slide.velocity_start(), time_step),
    )
    builder.Connect(plant.get_state_output_port(am.scene), jam.GetInputPort("pole_state"))
    builder.Connect(jam.GetOutputPort("generalized_force"), plant.get_applied_generalized_force_input_port())
    pole = plant.GetBodyByName("pole", am.scene)
    grasp_frame = plant.GetFrameByName("grasp_point", am.scene)
    grasp = add(
        "environment.grasp",
        GraspCoupling(
            scenario.scene,
            int(am.frame_E.body().index()),
            am.frame_E.GetFixedPoseInBodyFrame().translation(),
            int(pole.index()),
            grasp_frame.GetFixedPoseInBodyFrame().translation(),
        ),
    )
    builder.Connect(plant.get_body_poses_output_port(), grasp.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), grasp.GetInputPort("body_spatial_velocities"))
    return EnvironmentSystems(jam=jam, grasp=grasp)


def add_helicopter(
    builder: DiagramBuilder,
    am: AerialManipulator,
    scenario: Scenario,
    *,
    ft_wrench: OutputPort | None = None,
    fuselage_state: OutputPort | None = None,
    arm_state: OutputPort | None = None,
    rates: ControllerRates | None = None,
    extra_forces: Sequence[OutputPort | Callable[[object], OutputPort]] = (),
    true_rotor: RotorConfig | None = None,
    open_attitude_loop: bool = False,
    time_step: float = 0.0,
    rotor_limit_windows: tuple = (),
) -> HelicopterSystems:
    """Adds the rotor and the position, attitude and yaw loops (and C when configured),
    wired to the plant.

    - ``fuselage_state`` / ``arm_state``: what the controllers read (e.g. the
      estimate of realistic sensors); default the plant's true state. The rotor always
      reads the true fuselage motion.
    - ``ft_wrench``: the F/T wrench that C reads (required when C is configured).
    - ``rates``: sample the controllers' outputs through zero-order holds at their
      rates (lift and attitude target at ``position_hz``, hub torques at
      ``attitude_hz``, yaw torque at ``yaw_hz``); None: continuous.
    - ``extra_forces``: spatial-force outputs that act besides the rotor's (a gust, the
      grasp); all go to the plant's applied-force input. An entry may instead be a
      function of the rotor system that adds a force depending on the rotor (the
      turbulence loads, which read its lift: ``turbulence.turbulence_forces``) and returns
      its spatial-force output; it is called once the rotor exists.
    - ``true_rotor``: the rotor the physics runs (a robustness study's perturbed one);
      the controllers know ``scenario.rotor`` (``HelicopterModel.from_plant``).
    - ``time_step``: the plant's period (s) when it is discrete; the rotor's lags are then
      discrete too (their exact sampled form), 0: continuous.
    - ``rotor_limit_windows``: ``faults.FaultWindow`` s that scale the rotor's limits down
      over time (a degraded rotor; simulation diagrams only).

    Leaves unconnected: ``helicopter.position_controller`` ``position_target``,
    ``helicopter.yaw_controller`` ``yaw_target`` (and, with the attitude loop open,
    ``helicopter.attitude_controller`` ``angular_acceleration_command``).
    """
    gains = scenario.helicopter_control
    plant = am.plant
    model = HelicopterModel.from_plant(am, scenario)
    true_fuselage = plant.get_state_output_port(am.airframe)
    fuselage_state = fuselage_state if fuselage_state is not None else true_fuselage
    arm_state = arm_state if arm_state is not None else plant.get_state_output_port(am.arm)
    true_rotor = true_rotor if true_rotor is not None else scenario.rotor
    add = builder.AddNamedSystem
    rotor = add(
        "helicopter.rotor", rotor_dynamics(rotor_layout(am, true_rotor), true_rotor, time_step, rotor_limit_windows)
    )
    # The position integral (if any) advances at the loop's sample period, or with the
    # discrete plant's step, or continuously.
    integral_period_s = 1.0 / rates.position_hz if rates is not None else time_step
    position = add("helicopter.position_controller", PositionController(model, gains, integral_period_s))
    attitude = add("helicopter.attitude_controller", AttitudeController(model, gains, scenario, open_attitude_loop))
    yaw = add("helicopter.yaw_controller", YawController(model, gains))
    builder.Connect(true_fuselage, rotor.GetInputPort("fuselage_state"))
    for system in (position, attitude, yaw):
        builder.Connect(fuselage_state, system.GetInputPort("fuselage_state"))

    def sampled(port, rate, name):
        return add_sample_hold(builder, port, rate, f"helicopter.zoh.{name}", time_step)

    position_hz = rates.position_hz if rates is not None else None
    builder.Connect(
        sampled(position.GetOutputPort("lift_command"), position_hz, "lift"), rotor.GetInputPort("lift_command")
    )
    builder.Connect(
        sampled(position.GetOutputPort("attitude_target"), position_hz, "attitude_target"),
        attitude.GetInputPort("attitude_target"),
    )
    builder.Connect(
        sampled(
            attitude.GetOutputPort("hub_torque_command"), rates.attitude_hz if rates is not None else None, "hub_torque"
        ),
        rotor.GetInputPort("hub_torque_command"),
    )
    builder.Connect(
        sampled(yaw.GetOutputPort("yaw_torque_command"), rates.yaw_hz if rates is not None else None, "yaw_torque"),
        rotor.GetInputPort("yaw_torque_command"),
    )
    if gains.decoupling == "D_tilde":
        builder.Connect(arm_state, attitude.GetInputPort("arm_state"))
        builder.Connect(position.GetOutputPort("acceleration_target"), attitude.GetInputPort("acceleration_target"))
    compensator = None
    if gains.compensator:
        if ft_wrench is None:
            raise ValueError("helicopter_control.compensator needs the F/T wrench (ft_wrench)")
        compensator = add("helicopter.compensator", Compensator(model))
        builder.Connect(ft_wrench, compensator.GetInputPort("ft_wrench"))
        for system in (attitude, yaw):
            builder.Connect(
                compensator.GetOutputPort("compensation_torque"), system.GetInputPort("compensation_torque")
            )
        builder.Connect(compensator.GetOutputPort("interaction_force"), position.GetInputPort("interaction_force"))
    forces = [force(rotor) if callable(force) else force for force in extra_forces]
    add_applied_forces(builder, am, [rotor.GetOutputPort("spatial_force"), *forces])
    return HelicopterSystems(
        rotor=rotor, position=position, attitude=attitude, yaw=yaw, compensator=compensator, model=model
    )


@dataclass
class ArmSystems:
    """The arm's controller in a diagram and the port of the torque the arm receives."""

    controller: System
    # The joint torques applied to the arm (after the torque lag or the sample hold), N m.
    torque: OutputPort
    # True: the Cartesian impedance controller (coupling modes); False: the joint hold.
    impedance: bool


def add_arm_controller(
    builder: DiagramBuilder,
    am: AerialManipulator,
    scenario: Scenario,
    *,
    arm_state: OutputPort | None = None,
    fuselage_state: OutputPort | None = None,
    rate_hz: float | None = None,
    time_step: float = 0.0,
    joint_target: OutputPort | None = None,
) -> ArmSystems:
    """Adds the arm's controller, wired to the plant's actuation: the joint hold (PD +
    gravity compensation) when ``scenario.coupling`` is "none", else the Cartesian
    impedance controller (its ``ee_target`` input left unconnected), behind the joint
    torque lag when ``impedance.torque_lag_s`` > 0.

    ``arm_state`` / ``fuselage_state``: what it reads (default the true states);
    ``rate_hz``: its output sampled through a zero-order hold (None: continuous);
    ``time_step``: the discrete plant's period (s; its states, the yaw integrator and the
    torque lag, become discrete), 0: continuous;
    ``joint_target``: a ``[q_d; v_d]`` (14) output the joint hold follows instead of
    holding the initial pose (coupling "none" only).
    """
    plant = am.plant
    arm_state = arm_state if arm_state is not None else plant.get_state_output_port(am.arm)
    fuselage_state = fuselage_state if fuselage_state is not None else plant.get_state_output_port(am.airframe)
    impedance = scenario.coupling != "none"
    if impedance and joint_target is not None:
        raise ValueError("add_arm_controller.joint_target: the joint hold's target; coupling modes track ee_target")
    if impedance:
        controller = builder.AddNamedSystem(
            "arm.impedance_controller", CartesianImpedanceController(scenario, scenario.impedance, time_step)
        )
    else:
        controller = builder.AddNamedSystem(
            "arm.hold_controller",
            JointHoldController(scenario, scenario.initial_arm_pose(), scenario.arm_hold, joint_target is not None),
        )
        if joint_target is not None:
            builder.Connect(joint_target, controller.GetInputPort("arm_target"))
    builder.Connect(arm_state, controller.GetInputPort("arm_state"))
    builder.Connect(fuselage_state, controller.GetInputPort("fuselage_state"))
    torque = add_sample_hold(builder, controller.GetOutputPort("arm_torque"), rate_hz, "arm.zoh.torque", time_step)
    if impedance and scenario.impedance.torque_lag_s > 0:
        lag = builder.AddNamedSystem(
            "arm.torque_loop", JointTorqueLag(scenario.impedance.torque_lag_s, time_step=time_step)
        )
        builder.Connect(torque, lag.GetInputPort("torque_command"))
        torque = lag.GetOutputPort("torque")
    builder.Connect(torque, plant.get_actuation_input_port(am.arm))
    return ArmSystems(controller=controller, torque=torque, impedance=impedance)
