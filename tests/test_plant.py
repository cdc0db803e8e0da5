"""The plant: models, masses, limits, F/T sensor physics, momentum, scalar conversion."""

import numpy as np
import pytest
from conftest import scenario_for
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Sine

from aerial_manip.core.config import ConfigError
from aerial_manip.physics.plant import add_aerial_manipulator, models_dir
from aerial_manip.report.diagrams import make_plant_diagram

TAKEOFF_MASS_KG = 120.0  # paper sec. V: total take-off weight with arm and sensors
# KUKA LWR 4+ datasheet: joint torque limits, N m, and position limits, deg.
LWR_TORQUE_LIMITS = [176, 176, 100, 100, 100, 38, 38]
LWR_POSITION_LIMITS_DEG = [170, 120, 170, 120, 170, 120, 170]


def test_package_xml_is_found():
    assert (models_dir() / "package.xml").is_file()


def test_takeoff_mass_and_arm_mass(airframe_name):
    pd = make_plant_diagram(scenario_for(airframe_name))
    plant = pd.am.plant
    total = plant.CalcTotalMass(plant.CreateDefaultContext())
    np.testing.assert_allclose(total, TAKEOFF_MASS_KG, rtol=1e-12)
    arm_only = sum(body.default_mass() for body in pd.am.arm_bodies)
    assert 14.0 <= arm_only <= 16.5, arm_only


def test_joint_limits_and_rotor_inertia():
    am = make_plant_diagram(scenario_for("main_tail")).am
    plant = am.plant
    assert plant.num_actuators(am.arm) == 7
    for joint, torque, position in zip(am.arm_joints, LWR_TORQUE_LIMITS, LWR_POSITION_LIMITS_DEG):
        actuator = plant.GetJointActuatorByName(joint.name(), am.arm)
        np.testing.assert_allclose(actuator.effort_limit(), torque, rtol=1e-12)
        np.testing.assert_allclose(joint.position_upper_limits(), np.radians(position), rtol=1e-9)
        np.testing.assert_allclose(joint.position_lower_limits(), -np.radians(position), rtol=1e-9)
        assert np.all(joint.velocity_upper_limits() > 0)
        # Reflected rotor inertia is what keeps the wrist modes soft enough (FACTS.md).
        assert actuator.default_rotor_inertia() * actuator.default_gear_ratio() ** 2 > 1e-3


def test_initial_pose_outside_limits_is_rejected():
    with pytest.raises(ConfigError, match=r"arm\.q0_rad\[1\]: .* outside lwr_joint_2's limits"):
        add_aerial_manipulator(DiagramBuilder(), scenario_for("main_tail", arm={"q0_rad": [0, 3.0, 0, 0, 0, 0, 0]}))


def test_arm_first_axis_against_yaw_axis(airframe_name):
    """Main–tail: joint 1 parallel to the yaw axis. Flettner: tilted (paper Fig. 3)."""
    am = make_plant_diagram(scenario_for(airframe_name)).am
    plant = am.plant
    context = plant.CreateDefaultContext()
    joint_1 = am.arm_joints[0]
    axis_W = (
        plant.CalcRelativeTransform(context, plant.world_frame(), joint_1.frame_on_child()).rotation()
        @ joint_1.revolute_axis()
    )
    cosine = abs(axis_W[2])
    if airframe_name == "main_tail":
        np.testing.assert_allclose(cosine, 1.0, atol=1e-12)
    else:
        assert cosine < np.cos(np.radians(10.0))


def _wrench_at_rest(airframe, q_arm, *, gravity_comp, fixed):
    """F/T wrench with the arm at q_arm, at rest, optionally under exact gravity compensation."""
    scenario = scenario_for(airframe, airframe={"name": airframe, "fixed_to_world": fixed}, arm={"q0_rad": list(q_arm)})
    pd = make_plant_diagram(scenario)
    plant, diagram = pd.am.plant, pd.diagram
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    tau = np.zeros(7)
    if gravity_comp:
        tau_g = plant.CalcGravityGeneralizedForces(plant_context)
        tau = -np.array([tau_g[j.velocity_start()] for j in pd.am.arm_joints])
    diagram.GetInputPort("arm_torque").FixValue(context, tau)
    return pd, context, diagram.GetOutputPort("ft_wrench").Eval(context)


@pytest.mark.parametrize("q_arm", [[0.0] * 7, [0.4, 0.9, -0.3, -1.4, 0.5, 1.0, -0.2]])
def test_ft_reads_the_arm_weight_in_static_hover(airframe_name, q_arm):
    pd, context, wrench = _wrench_at_rest(airframe_name, q_arm, gravity_comp=True, fixed=True)
    am, plant = pd.am, pd.am.plant
    pc = plant.GetMyContextFromRoot(context)
    g = 9.81
    R_Wm = am.frame_m.CalcPoseInWorld(pc).rotation()
    p_Wm = am.frame_m.CalcPoseInWorld(pc).translation()
    bodies = [plant.get_body(i) for inst in am.arm_and_gripper_instances() for i in plant.GetBodyIndices(inst)]
    weight_W = np.array([0.0, 0.0, -am.arm_mass() * g])
    torque_W = np.zeros(3)
    for body in bodies:
        p_Wcm = body.body_frame().CalcPoseInWorld(pc).multiply(body.default_com())
        torque_W += np.cross(p_Wcm - p_Wm, body.default_mass() * np.array([0, 0, -g]))
    # Expressed in m: the arm's weight pulls the fuselage down.
    np.testing.assert_allclose(wrench[3:], R_Wm.inverse() @ weight_W, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(wrench[3:]), am.arm_mass() * g, rtol=1e-9)
    np.testing.assert_allclose(wrench[:3], R_Wm.inverse() @ torque_W, rtol=1e-9, atol=1e-9)


def test_ft_reads_zero_in_free_fall(airframe_name):
    _, _, wrench = _wrench_at_rest(airframe_name, [0.3, 0.5, 0.0, -1.0, 0.0, 0.7, 0.0], gravity_comp=False, fixed=False)
    np.testing.assert_allclose(wrench, np.zeros(6), atol=1e-9)


def test_internal_torques_conserve_momentum_without_gravity(airframe_name):
    scenario = scenario_for(airframe_name, gravity_m_s2=0.0)
    builder = DiagramBuilder()
    from aerial_manip.sensors.ideal import add_ft_sensor

    am = add_aerial_manipulator(builder, scenario)
    add_ft_sensor(builder, am)
    plant = am.plant
    torques = builder.AddSystem(
        Sine(
            amplitudes=np.array([20, 25, 10, 15, 5, 3, 2.0]),
            frequencies=np.array([3, 4, 5, 6, 7, 8, 9.0]),
            phases=np.zeros(7),
        )
    )
    builder.Connect(torques.get_output_port(0), plant.get_actuation_input_port(am.arm))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    pc = plant.GetMyContextFromRoot(context)
    # Start with the whole system moving and spinning.
    v0 = plant.GetVelocities(pc)
    v0[:6] = [0.1, -0.2, 0.3, 1.0, -0.5, 0.2]
    plant.SetVelocities(pc, v0)
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(1e-10)

    def momentum():
        return plant.CalcSpatialMomentumInWorldAboutPoint(pc, np.zeros(3)).get_coeffs().copy()

    initial = momentum()
    simulator.AdvanceTo(1.0)  # s: three periods of the slowest torque, 9 of the fastest
    final = momentum()
    assert np.linalg.norm(plant.GetVelocities(pc)[6:]) > 0.1, "the arm did move"
    np.testing.assert_allclose(final, initial, rtol=0, atol=1e-6 * max(1.0, np.abs(initial).max()))


def test_plant_diagram_converts_to_autodiff(airframe_name):
    diagram = make_plant_diagram(scenario_for(airframe_name)).diagram
    assert diagram.ToAutoDiffXdMaybe() is not None


def test_payloads_add_mass():
    scenario = scenario_for(
        "main_tail",
        arm={"payload": {"mass_kg": 1.5, "p_com_m": [0, 0, 0.05], "inertia_kg_m2": [1e-3, 1e-3, 1e-3, 0, 0, 0]}},
    )
    am = make_plant_diagram(scenario).am
    plant = am.plant
    total = plant.CalcTotalMass(plant.CreateDefaultContext())
    np.testing.assert_allclose(total, TAKEOFF_MASS_KG + 1.5, rtol=1e-12)
