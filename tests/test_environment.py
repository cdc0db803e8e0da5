"""The jammed pole (elasto-plastic friction with breakaway) and the grasp coupling."""

import numpy as np
import pytest
from conftest import scenario_for
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from aerial_manip.control.arm import JointHoldController
from aerial_manip.core.config import ConfigError
from aerial_manip.physics.environment import GraspCoupling, PoleJam
from aerial_manip.physics.plant import add_aerial_manipulator


def _pull_the_pole(pull_N, duration_s=0.6, time_step=0.0):
    """Pulls the jammed pole up with a constant force; the plant and the jam continuous
    (error-controlled) or both discrete with period ``time_step``."""
    scenario = scenario_for(
        "main_tail", airframe={"name": "main_tail", "fixed_to_world": True}, scene={"enabled": True}
    )
    builder = DiagramBuilder()
    am = add_aerial_manipulator(builder, scenario, time_step=time_step)
    plant = am.plant
    hold = builder.AddSystem(JointHoldController(scenario, scenario.initial_arm_pose(), scenario.arm_hold))
    builder.Connect(plant.get_state_output_port(am.arm), hold.GetInputPort("arm_state"))
    fuselage = builder.AddSystem(ConstantVectorSource(np.zeros(12)))
    builder.Connect(fuselage.get_output_port(), hold.GetInputPort("fuselage_state"))
    builder.Connect(hold.GetOutputPort("arm_torque"), plant.get_actuation_input_port(am.arm))
    jam = builder.AddSystem(PoleJam(scenario.scene, plant.num_velocities(), am.pole_slide.velocity_start(), time_step))
    builder.Connect(plant.get_state_output_port(am.scene), jam.GetInputPort("pole_state"))
    builder.Connect(jam.GetOutputPort("generalized_force"), plant.get_applied_generalized_force_input_port())
    pull = ExternallyAppliedSpatialForce()
    pull.body_index = plant.GetBodyByName("pole", am.scene).index()
    pull.p_BoBq_B = np.zeros(3)
    pull.F_Bq_W = SpatialForce(tau=np.zeros(3), f=[0.0, 0.0, pull_N])
    source = builder.AddSystem(ConstantValueSource(AbstractValue.Make([pull])))
    builder.Connect(source.get_output_port(), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(1e-6)
    simulator.AdvanceTo(duration_s)
    context = simulator.get_context()
    q = am.pole_slide.get_translation(plant.GetMyContextFromRoot(context))
    jam_context = jam.GetMyContextFromRoot(context)
    jam_state = jam_context.get_discrete_state_vector() if time_step > 0 else jam_context.get_continuous_state_vector()
    return q, jam_state.CopyToVector(), scenario


# The continuous jam, and the discrete one with the mission's 1 ms plant.
TIME_STEPS = pytest.mark.parametrize("time_step", [0.0, 0.001])


@TIME_STEPS
def test_pole_holds_below_the_breakaway_force(time_step):
    q, (x_s, loosened), scenario = _pull_the_pole(40.0, time_step=time_step)
    weight = 1.06 * 9.81
    np.testing.assert_allclose(q, (40.0 - weight) / scenario.scene.jam_stiffness_N_m, rtol=0.02)
    assert x_s == 0.0 and loosened == 0.0


@TIME_STEPS
def test_pole_breaks_loose_and_comes_out_above_it(time_step):
    q, (_, loosened), scenario = _pull_the_pole(100.0, time_step=time_step)
    assert q > scenario.scene.insertion_depth_m
    assert loosened > 0.99


def test_jam_force_saturates_at_the_threshold():
    jam = PoleJam(scenario_for("main_tail", scene={"enabled": True}).scene, 3, 2)
    assert jam.ToAutoDiffXdMaybe() is not None
    context = jam.CreateDefaultContext()
    for q, expected in ((0.001, -20.0), (0.01, -60.0), (0.3, 0.0)):
        jam.GetInputPort("pole_state").FixValue(context, [q, 0.0])
        force = jam.GetOutputPort("friction_force").Eval(context)[0]
        np.testing.assert_allclose(force, expected, atol=1e-9)
        np.testing.assert_allclose(jam.GetOutputPort("generalized_force").Eval(context), [0, 0, expected], atol=1e-9)


def test_grasp_coupling_pulls_tcp_and_pole_together():
    from pydrake.math import RigidTransform
    from pydrake.multibody.math import SpatialVelocity

    config = scenario_for("main_tail", scene={"enabled": True}).scene
    grasp = GraspCoupling(config, 1, [0, 0, 0.1], 2, [0, 0, 0.5])
    assert grasp.ToAutoDiffXdMaybe() is not None
    context = grasp.CreateDefaultContext()
    poses = [RigidTransform(), RigidTransform([0, 0, 0.0]), RigidTransform([0.02, 0, -0.4])]
    grasp.GetInputPort("body_poses").FixValue(context, poses)
    grasp.GetInputPort("body_spatial_velocities").FixValue(context, [SpatialVelocity.Zero()] * 3)
    for closing in (0.0, 1.0):
        grasp.GetInputPort("grasp").FixValue(context, [closing])
        force = grasp.GetOutputPort("grasp_force").Eval(context)
        # tcp at (0, 0, 0.1), grasp point at (0.02, 0, 0.1): 2 cm apart along x.
        np.testing.assert_allclose(force, closing * config.grasp_stiffness_N_m * np.array([0.02, 0, 0]), atol=1e-9)
        forces = grasp.GetOutputPort("spatial_force").Eval(context)
        if closing == 0.0:
            assert forces == []  # the open gripper applies nothing
            continue
        np.testing.assert_allclose(forces[0].F_Bq_W.translational(), force)
        np.testing.assert_allclose(forces[1].F_Bq_W.translational(), -force)


def test_bad_scene_values_are_rejected():
    with pytest.raises(ConfigError, match=r"scene\.sliding_friction_N: must not exceed breakaway_force_N"):
        scenario_for("main_tail", scene={"sliding_friction_N": 100.0})
    with pytest.raises(ConfigError, match=r"scene\.breakaway_force_N: must be finite and > 0"):
        scenario_for("main_tail", scene={"breakaway_force_N": -5.0})
