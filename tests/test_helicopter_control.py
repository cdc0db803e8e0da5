"""Helicopter controllers: contracts and outputs at hand-computed points."""

import dataclasses

import numpy as np
import pytest
from conftest import scenario_for

from aerial_manip.control.helicopter import (
    AttitudeController,
    Compensator,
    HelicopterModel,
    PositionController,
    YawController,
    euler_rates_to_body_rates,
    inverse_rotational_dynamics,
    rotor_rate_torque,
)
from aerial_manip.core.config import ConfigError, Scenario
from aerial_manip.core.frames import cross3, skew
from aerial_manip.physics.rotor import rotor_layout
from aerial_manip.physics.rotor_flapping import FlappingRotorDynamics
from aerial_manip.report.diagrams import make_plant_diagram

G = 9.81


@pytest.fixture(scope="module")
def setup():
    scenario = scenario_for("main_tail")
    am = make_plant_diagram(scenario).am
    model = HelicopterModel.from_plant(am, scenario)
    return scenario, model


def _fix(system, values):
    context = system.CreateDefaultContext()
    for name, value in values.items():
        system.GetInputPort(name).FixValue(context, np.atleast_1d(np.asarray(value, float)))
    return context


def test_position_loop_at_hover_and_with_an_error(setup):
    scenario, model = setup
    controller = PositionController(model, scenario.helicopter_control)
    assert controller.ToAutoDiffXdMaybe() is not None
    context = _fix(controller, {"fuselage_state": np.zeros(12), "position_target": np.zeros(3)})
    np.testing.assert_allclose(
        controller.GetOutputPort("lift_command").Eval(context), [model.total_mass_kg * G], rtol=1e-12
    )
    np.testing.assert_allclose(controller.GetOutputPort("attitude_target").Eval(context), [0, 0], atol=1e-15)
    # 1 m behind the target (x) and moving sideways: pitch forward, roll against the motion.
    state = np.zeros(12)
    state[10] = 0.5  # v_y
    context = _fix(controller, {"fuselage_state": state, "position_target": [1.0, 0, 0]})
    k_p, k_v = scenario.helicopter_control.k_p_1_s2, scenario.helicopter_control.k_v_1_s
    a = np.array([k_p, -k_v * 0.5, 0.0])
    f = model.total_mass_kg * (a + [0, 0, G])
    roll, pitch = controller.GetOutputPort("attitude_target").Eval(context)
    np.testing.assert_allclose(pitch, np.arctan2(f[0], f[2]), rtol=1e-12)
    np.testing.assert_allclose(roll, np.arctan2(-f[1], np.hypot(f[0], f[2])), rtol=1e-12)
    assert pitch > 0 and roll > 0  # +pitch tilts the lift toward +x; +roll toward -y
    np.testing.assert_allclose(controller.GetOutputPort("lift_command").Eval(context), [np.linalg.norm(f)], rtol=1e-12)


def test_position_integral_discrete_and_continuous(setup):
    scenario, model = setup
    gains = dataclasses.replace(
        scenario.helicopter_control, k_i_1_s3=0.2, integral_error_limit_m=0.5, integral_limit_m_s2=1.0
    )
    h = 0.02
    discrete = PositionController(model, gains, h)
    error = np.array([0.3, -0.8, 0.1])  # the y error beyond the 0.5 m clip
    context = _fix(discrete, {"fuselage_state": np.zeros(12), "position_target": error})
    assert context.num_discrete_state_groups() == 1 and context.num_continuous_states() == 0
    # One period: z = h clip(e); the acceleration gains k_i z on top of k_p e.
    state = discrete.EvalUniquePeriodicDiscreteUpdate(context)
    np.testing.assert_allclose(state.get_vector().CopyToVector(), h * np.array([0.3, -0.5, 0.1]), rtol=1e-15)
    context.SetDiscreteState(np.array([1.0, -2.0, 100.0]))
    np.testing.assert_allclose(
        discrete.GetOutputPort("acceleration_target").Eval(context),
        gains.k_p_1_s2 * error + 0.2 * np.array([1.0, -2.0, 100.0]),
        rtol=1e-15,
    )
    # Anti-windup: z is held within integral_limit / k_i = 5 m s.
    np.testing.assert_allclose(
        discrete.EvalUniquePeriodicDiscreteUpdate(context).get_vector().CopyToVector(),
        [1.0 + h * 0.3, -2.0 - h * 0.5, 5.0],
        rtol=1e-15,
    )
    continuous = PositionController(model, gains)
    context = _fix(continuous, {"fuselage_state": np.zeros(12), "position_target": error})
    context.SetContinuousState([0.0, -5.0, 0.0])
    # ż = clip(e), held at the bound while the error pushes outward.
    np.testing.assert_allclose(continuous.EvalTimeDerivatives(context).CopyToVector(), [0.3, 0.0, 0.1])
    assert continuous.ToAutoDiffXdMaybe() is not None
    # Flying at 0.5 m/s (above the 0.2 m/s limit): the integral holds.
    moving = np.zeros(12)
    moving[9] = 0.5
    context = _fix(discrete, {"fuselage_state": moving, "position_target": error})
    context.SetDiscreteState(np.array([1.0, -2.0, 3.0]))
    np.testing.assert_allclose(
        discrete.EvalUniquePeriodicDiscreteUpdate(context).get_vector().CopyToVector(), [1.0, -2.0, 3.0], rtol=0
    )
    # k_i = 0 (the paper's PD): no state at all.
    assert PositionController(model, scenario.helicopter_control, h).CreateDefaultContext().num_total_states() == 0


def test_position_integral_unstable_gain_is_refused():
    scenario = Scenario()
    scenario.helicopter_control.k_i_1_s3 = 1.5  # k_p k_v = 1.4
    with pytest.raises(ConfigError, match=r"helicopter_control.k_i_1_s3: 1.5 makes the position loop unstable"):
        scenario.validate()


def test_block_D_inverts_the_rotational_dynamics(setup):
    _, model = setup
    u = np.array([0.3, -0.2, 0.1])
    u_dot = np.array([1.0, 2.0, -0.5])
    tau = inverse_rotational_dynamics(model, u, u_dot)
    I, h = model.I, model.h_rotor
    # The helicopter alone: I u̇ = τ − u × (I u) − u × h.
    np.testing.assert_allclose(np.linalg.solve(I, tau - np.cross(u, I @ u) - np.cross(u, h)), u_dot, rtol=1e-12)


def test_block_D_of_the_lumped_rotor_is_the_gyroscopic_one_to_the_bit(airframe_name):
    """C_r = [h×] for the lumped rotor: D is τ = I u̇ + u × (I u + h) exactly, D̃'s rotor
    term u × h, at random states."""
    scenario = scenario_for(airframe_name)
    am = make_plant_diagram(scenario).am
    model = HelicopterModel.from_plant(am, scenario)
    h = rotor_layout(am, scenario.rotor).angular_momentum_H(scenario.rotor)
    np.testing.assert_array_equal(model.rotor_rate_moment, skew(h))
    np.testing.assert_array_equal(model.h_rotor, h)
    assert model.rotor_rate_damping is None
    I = model.I
    rng = np.random.default_rng(15)
    for _ in range(20):
        u, u_dot = rng.normal(scale=0.5, size=3), rng.normal(scale=5.0, size=3)
        np.testing.assert_array_equal(inverse_rotational_dynamics(model, u, u_dot), I @ u_dot + cross3(u, I @ u + h))
        np.testing.assert_array_equal(rotor_rate_torque(model, u), cross3(u, h))


def test_block_D_of_the_flapping_rotor_cancels_its_quasi_steady_rate_moment(airframe_name):
    """rotor.model flapping: C_r is the rotor's quasi-steady response at the hover thrust,
    and D gives τ = I u̇ + u × (I u) − C_r u; ``decoupling_rotor_model: lumped`` keeps
    the lumped gyroscope (the mismatched design)."""
    scenario = scenario_for(airframe_name, rotor={"model": "flapping"})
    am = make_plant_diagram(scenario).am
    model = HelicopterModel.from_plant(am, scenario)
    layout = rotor_layout(am, scenario.rotor)
    C = FlappingRotorDynamics(layout, scenario.rotor).quasi_steady_rate_moment_H(
        model.total_mass_kg * G * layout.thrust_per_lift
    )
    np.testing.assert_allclose(model.rotor_rate_moment, C, rtol=0, atol=1e-12 * np.abs(C).max())
    # Most of it is on-axis damping (main–tail: −213 N m s/rad roll and pitch).
    assert model.rotor_rate_damping[0, 0] < -150.0 and model.rotor_rate_damping[1, 1] < -150.0
    I = model.I
    u, u_dot = np.array([0.3, -0.2, 0.1]), np.array([1.0, 2.0, -0.5])
    np.testing.assert_allclose(
        inverse_rotational_dynamics(model, u, u_dot), I @ u_dot + np.cross(u, I @ u) - C @ u, rtol=1e-12
    )
    scenario.helicopter_control.decoupling_rotor_model = "lumped"
    mismatched = HelicopterModel.from_plant(am, scenario)
    np.testing.assert_array_equal(mismatched.h_rotor, layout.angular_momentum_H(scenario.rotor))
    assert mismatched.rotor_rate_damping is None


def test_q_inverse_at_level_is_the_identity_and_handles_tilt():
    np.testing.assert_allclose(euler_rates_to_body_rates([0, 0, 0], [0.1, 0.2, 0.3]), [0.1, 0.2, 0.3])
    from pydrake.math import RollPitchYaw

    rpy = RollPitchYaw([0.2, -0.3, 0.5])
    rpy_dot = np.array([0.4, -0.1, 0.7])
    expected = rpy.CalcAngularVelocityInChildFromRpyDt(rpy_dot)
    np.testing.assert_allclose(euler_rates_to_body_rates(rpy.vector(), rpy_dot), expected, rtol=1e-12)


@pytest.mark.parametrize("decoupling", ["none", "D", "D_tilde"])
def test_attitude_controller_ports_and_level_hover(setup, decoupling):
    scenario, model = setup
    scenario.helicopter_control.decoupling = decoupling
    controller = AttitudeController(model, scenario.helicopter_control, scenario)
    assert controller.ToAutoDiffXdMaybe() is not None
    inputs = {"fuselage_state": np.zeros(12), "attitude_target": [0.1, -0.05]}
    if decoupling == "D_tilde":
        arm = np.r_[[0.0] * 7, np.zeros(7)]  # arm straight down: no gravity torque on Ho
        inputs.update(arm_state=arm, acceleration_target=np.zeros(3))
    context = _fix(controller, inputs)
    torque = controller.GetOutputPort("hub_torque_command").Eval(context)
    k_q, k_u = scenario.helicopter_control.k_q_1_s, scenario.helicopter_control.k_u_1_s
    u_dot = k_u * k_q * np.array([0.1, -0.05, 0.0])
    if decoupling == "none":
        np.testing.assert_allclose(torque, np.diag(model.I)[:2] * u_dot[:2], rtol=1e-12)
    elif decoupling == "D":
        np.testing.assert_allclose(torque, (model.I @ u_dot)[:2], rtol=1e-12)
    else:
        # The whole system's inertia about Ho is larger than the helicopter's alone.
        assert np.all(np.abs(torque) > np.abs((model.I @ u_dot)[:2]))
    scenario.helicopter_control.decoupling = "D"


def test_compensator_torque_about_the_helicopter_com(setup):
    scenario, model = setup
    compensator = Compensator(model)
    assert compensator.ToAutoDiffXdMaybe() is not None
    wrench_m = np.array([1.0, -2.0, 0.5, 10.0, -20.0, 150.0])
    context = _fix(compensator, {"ft_wrench": wrench_m})
    R_Hm = np.reshape(model.R_Hm, (3, 3))
    p_Hm = np.asarray(model.p_Hm_H)
    # Torque about Ho of the wrench applied at m: T + (p_Hm × F) = F × (−p_Hm) + T.
    expected = R_Hm @ wrench_m[:3] + np.cross(p_Hm, R_Hm @ wrench_m[3:])
    np.testing.assert_allclose(compensator.GetOutputPort("compensation_torque").Eval(context), expected, rtol=1e-12)


def test_yaw_loop_turns_the_short_way(setup):
    scenario, model = setup
    controller = YawController(model, scenario.helicopter_control)
    assert controller.ToAutoDiffXdMaybe() is not None
    state = np.zeros(12)
    state[2] = np.radians(170)
    context = _fix(controller, {"fuselage_state": state, "yaw_target": [np.radians(-170)]})
    # 20° to go through ±180°: a positive torque, not a 340° turn the other way.
    torque = controller.GetOutputPort("yaw_torque_command").Eval(context)[0]
    gains = scenario.helicopter_control
    np.testing.assert_allclose(
        torque, model.I[2, 2] * gains.k_yaw_rate_1_s * gains.k_yaw_1_s * np.radians(20), rtol=1e-9
    )


def test_unknown_decoupling_is_rejected():
    from aerial_manip.core.config import ConfigError

    with pytest.raises(ConfigError, match=r"helicopter_control\.decoupling: unknown decoupling 'E'"):
        scenario_for("main_tail", helicopter_control={"decoupling": "E"})
    with pytest.raises(
        ConfigError,
        match=r"helicopter_control\.decoupling_rotor_model: unknown rotor model "
        r"'flapping'; allowed: same, lumped",
    ):
        scenario_for("main_tail", helicopter_control={"decoupling_rotor_model": "flapping"})
    with pytest.raises(ConfigError, match=r"helicopter_control\.k_v_1_s: must be finite and > 0"):
        scenario_for("main_tail", helicopter_control={"k_v_1_s": -1.0})
