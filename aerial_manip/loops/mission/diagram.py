"""The mission's simulation diagram: the plant, the realistic sensors, the estimators
that every controller and the supervisor read, the sampled controllers, the pole and the
grasp, the supervisor, and the loggers (truth beside the estimates).

Simulation mode: the controllers run on estimates from the realistic sensors (IMU, GPS,
F/T, LWR joint sensors, vision), sampled at their own rates with latency and noise, and
their outputs pass through zero-order holds at their own rates (``ControllerRates``).
Ground truth feeds only the physics, the sensors and the loggers. This diagram is never
linearised (its sensors are discrete); the analysis diagrams of ``hover`` are.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, System
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Multiplexer

from aerial_manip.core.config import ConfigError, Scenario, coupled
from aerial_manip.loops.closed_loop import (
    ArmSystems,
    HelicopterSystems,
    add_arm_controller,
    add_helicopter,
    add_pole_environment,
)
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.loops.mission.supervisor import MissionSupervisor, hover_point_W
from aerial_manip.physics.disturbances import FuselageGust
from aerial_manip.physics.environment import PoleGraspPoint
from aerial_manip.physics.faults import fault_windows
from aerial_manip.physics.plant import AerialManipulator, add_aerial_manipulator
from aerial_manip.physics.turbulence import turbulence_forces
from aerial_manip.sensors.estimation import NavigationFilter, TargetTracker
from aerial_manip.sensors.ideal import add_ft_sensor
from aerial_manip.sensors.realistic import (
    CameraPose,
    GpsSensor,
    ImuSensor,
    JointSensors,
    RealisticForceTorqueSensor,
    VisionSensor,
)

# Every logged signal is sampled at this period, s (log.npz, the figures, the summary);
# the joint torques at LOG_TORQUE_PERIOD_S (the wall's vibrations), the estimator's
# covariance at LOG_COVARIANCE_PERIOD_S (441 numbers).
LOG_PERIOD_S = 0.01
LOG_TORQUE_PERIOD_S = 0.002
LOG_COVARIANCE_PERIOD_S = 0.1


@dataclass
class MissionDiagram:
    """A built mission diagram and the handles into it (``systems``: by role)."""

    diagram: Diagram
    am: AerialManipulator
    supervisor: MissionSupervisor
    helicopter: HelicopterSystems
    arm: ArmSystems
    systems: dict
    loggers: dict
    # Sample period of every logger, s (most at LOG_PERIOD_S).
    log_periods: dict
    # The mission as flown: the given MissionScenario with its ``scenario`` replaced by the
    # one the diagram was built with (``flown_scenario``: the coupling mode's settings, the
    # mission's wall, a pole-jam fault's breakaway force). The mission as given is not kept:
    # there is one scenario per diagram.
    flown: MissionScenario


@dataclass
class _Sensors:
    imu: System
    gps: System
    ft: System
    joints: System
    vision: System
    navigation: System
    arm_state: Multiplexer  # the measured [q; v] of the joint sensors

    def fuselage_state(self):
        return self.navigation.GetOutputPort("fuselage_state")


def _add_sensors(builder: DiagramBuilder, am: AerialManipulator, mission: MissionScenario, ft_ideal) -> _Sensors:
    """The realistic sensors on the true signals, and the navigation filter on them."""
    sensors, add, plant = mission.sensors, builder.AddNamedSystem, am.plant
    gravity = mission.scenario.gravity_m_s2
    # The injected faults act inside the sensor models (the consumers see measurements only).
    faults = {name: fault_windows(mission.faults, name) for name in ("imu", "gps", "ft", "joints", "vision")}
    # The IMU's rotor vibration at the airframe's (constant) rotor speed.
    rotor_speed = mission.scenario.rotor.blades(mission.scenario.airframe.name).speed_rad_s
    imu = add(
        "sensors.imu",
        ImuSensor(
            sensors.imu, seed=sensors.seed, gravity_m_s2=gravity, faults=faults["imu"], rotor_speed_rad_s=rotor_speed
        ),
    )
    gps = add("sensors.gps", GpsSensor(sensors.gps, seed=sensors.seed, faults=faults["gps"]))
    ft = add("sensors.ft", RealisticForceTorqueSensor(sensors.ft, seed=sensors.seed, faults=faults["ft"]))
    joints = add("sensors.joints", JointSensors(sensors.joints, seed=sensors.seed, faults=faults["joints"]))
    vision = add("sensors.vision", VisionSensor(sensors.vision, seed=sensors.seed, faults=faults["vision"]))
    navigation = add(
        "sensors.navigation_filter",
        NavigationFilter(
            mission.estimator, imu=sensors.imu, gps=sensors.gps, gravity_m_s2=gravity, rotor_speed_rad_s=rotor_speed
        ),
    )
    for sensor in (imu, gps):
        builder.Connect(plant.get_state_output_port(am.airframe), sensor.GetInputPort("fuselage_state"))
    builder.Connect(
        plant.get_generalized_acceleration_output_port(am.airframe), imu.GetInputPort("fuselage_acceleration")
    )
    for sensor, outputs in (
        (imu, ("attitude", "body_rates", "specific_force", "sample_time")),
        (gps, ("position", "velocity", "sample_time")),
    ):
        prefix = "imu" if sensor is imu else "gps"
        for name in outputs:
            builder.Connect(sensor.GetOutputPort(name), navigation.GetInputPort(f"{prefix}_{name}"))
    builder.Connect(ft_ideal.GetOutputPort("wrench"), ft.GetInputPort("wrench"))
    builder.Connect(plant.get_state_output_port(am.arm), joints.GetInputPort("arm_state"))
    arm_state = add("sensors.arm_state", Multiplexer([7, 7]))
    builder.Connect(joints.GetOutputPort("position"), arm_state.get_input_port(0))
    builder.Connect(joints.GetOutputPort("velocity"), arm_state.get_input_port(1))
    return _Sensors(imu=imu, gps=gps, ft=ft, joints=joints, vision=vision, navigation=navigation, arm_state=arm_state)


def _add_vision(builder: DiagramBuilder, am: AerialManipulator, mission: MissionScenario, sensors: _Sensors, X_HC):
    """What the tracker sees (the true camera pose, the pole's true grasp point), and the
    target tracker on the tracker's frames and the navigation estimate."""
    plant, add = am.plant, builder.AddNamedSystem
    camera = add("sensors.camera_pose", CameraPose(X_HC))
    builder.Connect(plant.get_state_output_port(am.airframe), camera.GetInputPort("fuselage_state"))
    grasp_point = add("environment.grasp_point", PoleGraspPoint(am.grasp_point_W))
    builder.Connect(plant.get_state_output_port(am.scene), grasp_point.GetInputPort("pole_state"))
    # The fixing's top face centre (welded to W), the tracker's fixed feature.
    fixing = add("environment.fixing_top", ConstantVectorSource(np.asarray(mission.scenario.scene.p_WFixing_m, float)))
    builder.Connect(camera.GetOutputPort("X_WC"), sensors.vision.GetInputPort("X_WC"))
    builder.Connect(grasp_point.GetOutputPort("p_WT"), sensors.vision.GetInputPort("p_WT"))
    builder.Connect(fixing.get_output_port(), sensors.vision.GetInputPort("p_WF"))
    tracker = add(
        "sensors.target_tracker",
        TargetTracker(X_HC, mission.tracker, vision=mission.sensors.vision, period_s=1.0 / mission.sensors.imu.rate_hz),
    )
    for name, port in (
        ("p_CT", "p_CT"),
        ("tracking", "tracking"),
        ("p_CF", "p_CF"),
        ("fixing_tracking", "fixing_tracking"),
        ("vision_sample_time", "sample_time"),
    ):
        builder.Connect(sensors.vision.GetOutputPort(port), tracker.GetInputPort(name))
    builder.Connect(sensors.fuselage_state(), tracker.GetInputPort("fuselage_state"))
    return tracker, grasp_point


def flown_scenario(mission: MissionScenario) -> Scenario:
    """The physical scenario that ``mission`` (as given) flies: its coupling mode applied
    (``coupled``), a pole-jam fault's breakaway force written into the scene, and, with
    ``mission.wall_from_mission``, the protection wall placed across the pull
    (``_place_wall``; the plant it needs is built here and thrown away:
    ``make_mission_diagram`` places the wall with its own)."""
    scenario = _coupled_and_jammed(mission)
    if not mission.mission.wall_from_mission:
        return scenario
    return _place_wall(scenario, mission, add_aerial_manipulator(DiagramBuilder(), scenario))


def _coupled_and_jammed(mission: MissionScenario) -> Scenario:
    """A copy of the mission's scenario with its coupling mode applied and a pole-jam
    fault's breakaway force in the scene (what the plant is built from)."""
    scenario = coupled(mission.scenario)
    for jam in fault_windows(mission.faults, "pole"):  # a pole jammed far beyond its breakaway force
        scenario.scene.breakaway_force_N = jam.magnitude
        scenario.scene.sliding_friction_N = min(scenario.scene.sliding_friction_N, jam.magnitude)
    return scenario


def _place_wall(scenario: Scenario, mission: MissionScenario, am: AerialManipulator) -> Scenario:
    """``scenario`` (changed and returned) with the impedance controller's wall across the
    pull: normal along W up expressed in m at a level hover, so the pull pushes into it,
    ``wall_clearance_m`` beyond where the pole leaves its fixing; ``am``: the plant built
    from ``scenario`` (the wall does not change it)."""
    X_Hm, X_H_tcp = am.X_Hm, am.X_H_tcp_default
    up_m = X_Hm.rotation().inverse() @ np.array([0.0, 0.0, 1.0])
    # The tcp at the grasp: the ready tcp lowered by the standoff (the hover goal).
    p_m_grasp = X_Hm.inverse() @ (X_H_tcp.translation() - np.array([0.0, 0.0, mission.mission.standoff_m]))
    reach = scenario.scene.insertion_depth_m + mission.mission.wall_clearance_m
    wall = scenario.impedance.wall
    wall.enabled = True
    # Allowed side n̂·p_mE ≥ offset with n̂ = −up: the tcp may rise at most `reach` above the grasp.
    wall.normal_m = (-up_m).tolist()
    wall.offset_m = float(-up_m @ p_m_grasp - reach)
    return scenario.validate()


def make_mission_diagram(mission: MissionScenario, *, meshcat=None) -> MissionDiagram:
    """The mission in simulation mode: realistic sensors and estimators in every loop, the
    jammed pole, the grasp, the supervisor, the loggers; optionally a Meshcat visualizer
    (for the replay)."""
    mission = copy.deepcopy(mission).validate()
    scenario = _coupled_and_jammed(mission)
    builder = DiagramBuilder()
    time_step = mission.plant_time_step_s
    am = add_aerial_manipulator(builder, scenario, time_step=time_step)
    if am.floating_joint is None:
        raise ConfigError("scenario.airframe.fixed_to_world: the mission needs a flying helicopter")
    if mission.mission.wall_from_mission:  # as flown_scenario, with this plant
        scenario = _place_wall(scenario, mission, am)
    mission.scenario = scenario  # from here on the mission is the one flown
    plant = am.plant
    ft_ideal = add_ft_sensor(builder, am)
    sensors = _add_sensors(builder, am, mission, ft_ideal)
    environment = add_pole_environment(builder, am, scenario, time_step)
    jam, grasp = environment.jam, environment.grasp
    rates = mission.controller_rates
    forces = [grasp.GetOutputPort("spatial_force"), *turbulence_forces(builder, am, scenario)]
    if scenario.disturbance.enabled:  # the lateral gust (its start in mission time); no target sway here
        gust = builder.AddNamedSystem("disturbance.gust", FuselageGust(int(am.fuselage.index()), scenario.disturbance))
        forces.append(gust.get_output_port())
    helicopter = add_helicopter(
        builder,
        am,
        scenario,
        ft_wrench=sensors.ft.GetOutputPort("wrench"),
        fuselage_state=sensors.fuselage_state(),
        arm_state=sensors.arm_state.get_output_port(),
        rates=rates,
        extra_forces=forces,
        time_step=time_step,
        rotor_limit_windows=fault_windows(mission.faults, "rotor"),
    )
    arm = add_arm_controller(
        builder,
        am,
        scenario,
        arm_state=sensors.arm_state.get_output_port(),
        fuselage_state=sensors.fuselage_state(),
        rate_hz=rates.arm_hz,
        time_step=time_step,
    )
    builder.Connect(arm.torque, sensors.joints.GetInputPort("arm_torque"))
    X_HC = plant.CalcRelativeTransform(
        am.default_context, am.fuselage.body_frame(), plant.GetFrameByName("camera", am.airframe)
    )
    tracker, grasp_point = _add_vision(builder, am, mission, sensors, X_HC)
    X_H_tcp = am.X_H_tcp_default
    hover_point = hover_point_W(am.grasp_point_W, X_H_tcp.translation(), mission.mission.standoff_m)
    supervisor = builder.AddNamedSystem(
        "mission.supervisor",
        MissionSupervisor(
            mission.mission,
            hover_point_W=hover_point,
            ready_tcp_H=X_H_tcp,
            X_Hm=am.X_Hm,
            insertion_depth_m=scenario.scene.insertion_depth_m,
        ),
    )
    for name, port in (
        ("fuselage_state", sensors.fuselage_state()),
        ("p_HT", tracker.GetOutputPort("p_HT")),
        ("v_HT", tracker.GetOutputPort("v_HT")),
        ("target_valid", tracker.GetOutputPort("valid")),
        ("p_HF", tracker.GetOutputPort("p_HF")),
        ("v_HF", tracker.GetOutputPort("v_HF")),
        ("fixing_valid", tracker.GetOutputPort("fixing_valid")),
        ("ee_position_m", arm.controller.GetOutputPort("ee_position_m")),
        ("ft_wrench", sensors.ft.GetOutputPort("wrench")),
        ("navigation_health", sensors.navigation.GetOutputPort("health")),
    ):
        builder.Connect(port, supervisor.GetInputPort(name))
    builder.Connect(supervisor.GetOutputPort("position_target"), helicopter.position.GetInputPort("position_target"))
    if scenario.impedance.mode != "yaw_axis":
        builder.Connect(supervisor.GetOutputPort("yaw_target"), helicopter.yaw.GetInputPort("yaw_target"))
    else:  # 8 DoF: the manipulator commands the helicopter's yaw
        builder.Connect(arm.controller.GetOutputPort("yaw_target"), helicopter.yaw.GetInputPort("yaw_target"))
    builder.Connect(supervisor.GetOutputPort("ee_target"), arm.controller.GetInputPort("ee_target"))
    builder.Connect(supervisor.GetOutputPort("grasp"), grasp.GetInputPort("grasp"))
    builder.Connect(supervisor.GetOutputPort("vision_enabled"), sensors.vision.GetInputPort("enabled"))
    systems = dict(
        imu=sensors.imu,
        gps=sensors.gps,
        ft=sensors.ft,
        ft_ideal=ft_ideal,
        joints=sensors.joints,
        vision=sensors.vision,
        navigation=sensors.navigation,
        tracker=tracker,
        jam=jam,
        grasp=grasp,
        grasp_point=grasp_point,
    )
    loggers, log_periods = _add_loggers(
        builder, am, sensors, tracker, arm, supervisor, ft_ideal, grasp, grasp_point, helicopter.rotor
    )
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        MeshcatVisualizer.AddToBuilder(builder, am.scene_graph, meshcat, MeshcatVisualizerParams(publish_period=0.04))
    diagram = builder.Build()
    diagram.set_name(f"mission_{scenario.airframe.name}_{scenario.coupling}")
    return MissionDiagram(
        diagram=diagram,
        am=am,
        supervisor=supervisor,
        helicopter=helicopter,
        arm=arm,
        systems=systems,
        loggers=loggers,
        log_periods=log_periods,
        flown=mission,
    )


def _add_loggers(builder, am, sensors: _Sensors, tracker, arm, supervisor, ft_ideal, grasp, grasp_point, rotor) -> dict:
    """Every logged signal: the truth (``*_true`` or the plant's states), the sensors and
    the estimates, the commands."""
    plant = am.plant
    periodic = dict(
        fuselage_state=plant.get_state_output_port(am.airframe),
        arm_state=plant.get_state_output_port(am.arm),
        phase=supervisor.GetOutputPort("phase"),
        ft_wrench=sensors.ft.GetOutputPort("wrench"),
        ft_wrench_true=ft_ideal.GetOutputPort("wrench"),
        grasp_force=grasp.GetOutputPort("grasp_force"),
        grasp_command=supervisor.GetOutputPort("grasp"),
        pole_state=plant.get_state_output_port(am.scene),
        grasp_point_true=grasp_point.GetOutputPort("p_WT"),
        ee_target=supervisor.GetOutputPort("ee_target"),
        ee_position_m_estimated=arm.controller.GetOutputPort("ee_position_m"),
        ee_position_error_estimated=arm.controller.GetOutputPort("ee_position_error"),
        cog_distance_estimated=arm.controller.GetOutputPort("cog_distance"),
        fuselage_estimated=sensors.fuselage_state(),
        gyro=sensors.imu.GetOutputPort("body_rates"),
        estimator_biases=sensors.navigation.GetOutputPort("biases"),
        p_HT_estimated=tracker.GetOutputPort("p_HT"),
        target_valid=tracker.GetOutputPort("valid"),
        p_HF_estimated=tracker.GetOutputPort("p_HF"),
        fixing_valid=tracker.GetOutputPort("fixing_valid"),
        tracking=sensors.vision.GetOutputPort("tracking"),
        position_target=supervisor.GetOutputPort("position_target"),
        navigation_health=sensors.navigation.GetOutputPort("health"),
        rotor_saturation=rotor.GetOutputPort("saturation"),
    )
    ports = {name: (port, LOG_PERIOD_S) for name, port in periodic.items()}
    ports["arm_torque"] = (arm.torque, LOG_TORQUE_PERIOD_S)
    ports["estimator_covariance"] = (sensors.navigation.GetOutputPort("covariance"), LOG_COVARIANCE_PERIOD_S)
    loggers = {}
    for name, (port, period) in ports.items():
        loggers[name] = LogVectorOutput(port, builder, period)
        loggers[name].set_name(f"log.{name}")
    return loggers, {name: period for name, (_, period) in ports.items()}
