"""RotorDynamics: contract, hand-computed outputs, gyroscopic torque, torque bandwidth."""

import numpy as np
import pytest
from conftest import scenario_for
from pydrake.systems.primitives import Linearize

from aerial_manip.core.config import ConfigError, RotorConfig
from aerial_manip.physics.faults import FaultWindow
from aerial_manip.physics.rotor import RotorDynamics, rotor_layout
from aerial_manip.report.diagrams import make_plant_diagram


def _rotor(airframe, **rotor_overrides):
    scenario = scenario_for(airframe, rotor=rotor_overrides) if rotor_overrides else scenario_for(airframe)
    am = make_plant_diagram(scenario).am
    layout = rotor_layout(am, scenario.rotor)
    # The configuration with the airframe's blade data filled in (what the rotor runs).
    return RotorDynamics(layout, scenario.rotor), layout, scenario.rotor_config()


def _evaluate(rotor, state, fuselage_state):
    context = rotor.CreateDefaultContext()
    context.SetContinuousState(state)
    for name, size in (("lift_command", 1), ("hub_torque_command", 2), ("yaw_torque_command", 1)):
        rotor.GetInputPort(name).FixValue(context, np.zeros(size))
    rotor.GetInputPort("fuselage_state").FixValue(context, fuselage_state)
    return context, rotor.GetOutputPort("wrench_H").Eval(context)


def test_ports_state_and_scalar_conversion(airframe_name):
    rotor, _, _ = _rotor(airframe_name)
    assert rotor.num_continuous_states() == 4
    for name, size in (
        ("lift_command", 1),
        ("hub_torque_command", 2),
        ("yaw_torque_command", 1),
        ("fuselage_state", 12),
    ):
        assert rotor.GetInputPort(name).size() == size
    assert rotor.GetOutputPort("wrench_H").size() == 6
    assert rotor.GetOutputPort("generated").size() == 4
    assert rotor.HasOutputPort("spatial_force")
    assert rotor.ToAutoDiffXdMaybe() is not None


def test_zero_state_at_rest_gives_zero_wrench(airframe_name):
    rotor, _, _ = _rotor(airframe_name)
    _, wrench = _evaluate(rotor, np.zeros(4), np.zeros(12))
    np.testing.assert_allclose(wrench, np.zeros(6), atol=1e-12)


def test_lift_is_the_net_force_along_z(airframe_name):
    rotor, _, _ = _rotor(airframe_name)
    lift = 1177.2
    _, wrench = _evaluate(rotor, [lift, 0, 0, 0], np.zeros(12))
    # Tilted Flettner shafts: their side forces cancel, the resultant is the command.
    np.testing.assert_allclose(wrench[3:], [0, 0, lift], atol=1e-9)
    np.testing.assert_allclose(wrench[:3], np.zeros(3), atol=1e-9)


def test_hub_and_yaw_torques_pass_through(airframe_name):
    rotor, layout, _ = _rotor(airframe_name)
    _, wrench = _evaluate(rotor, [0, 12.0, -7.0, 5.0], np.zeros(12))
    np.testing.assert_allclose(wrench[2], 5.0, rtol=1e-12)
    if layout.tail is None:
        np.testing.assert_allclose(wrench[:3], [12.0, -7.0, 5.0], rtol=1e-12)
        np.testing.assert_allclose(wrench[3:], np.zeros(3), atol=1e-12)
    else:
        # The tail rotor makes the yaw torque with a side force (and a small roll torque,
        # its hub sits above Ho).
        p_tail, a_tail = map(np.asarray, layout.tail)
        thrust = 5.0 / np.cross(p_tail, a_tail)[2]
        np.testing.assert_allclose(wrench[3:], thrust * a_tail, rtol=1e-12)
        np.testing.assert_allclose(wrench[:2], [12.0, -7.0] + thrust * np.cross(p_tail, a_tail)[:2], rtol=1e-12)


@pytest.mark.parametrize("spin", [1, -1])
def test_gyroscopic_torque_of_the_main_rotor(spin):
    """A roll rate p on a rotor with momentum h ẑ gives the pitch torque +p h (−ω × h)."""
    rotor, layout, config = _rotor("main_tail", spin_direction=spin)
    h = spin * config.spin_inertia_kg_m2 * config.speed_rad_s
    np.testing.assert_allclose(layout.angular_momentum_H(config), [0, 0, h], atol=1e-12)
    state = np.zeros(12)
    state[6] = 0.2  # roll rate, level fuselage: w_W = w_H
    _, wrench = _evaluate(rotor, np.zeros(4), state)
    np.testing.assert_allclose(wrench[:3], [0.0, 0.2 * h, 0.0], rtol=1e-12, atol=1e-12)


def test_per_airframe_rotor_data():
    """main_tail keeps its numbers; the Flettner has its own blades (models/README.md §7)."""
    main = scenario_for("main_tail").rotor_config()
    assert (main.spin_inertia_kg_m2, main.speed_rad_s, main.radius_m) == pytest.approx((5.12, 104.7, 1.6), rel=1e-12)
    flettner = scenario_for("flettner").rotor_config()
    # Two blades of 2.25 kg, R = 1.45 m: 2 · 2.25 · 1.45² / 3.
    assert (flettner.spin_inertia_kg_m2, flettner.speed_rad_s, flettner.radius_m) == pytest.approx(
        (2 * 2.25 * 1.45**2 / 3, 104.7, 1.45), rel=1e-12
    )
    # A value set in the scenario wins over the airframe's.
    overridden = scenario_for("flettner", rotor={"spin_inertia_kg_m2": 4.0}).rotor_config()
    assert overridden.spin_inertia_kg_m2 == 4.0 and overridden.radius_m == pytest.approx(1.45)


def test_flettner_momenta_largely_cancel():
    _, flettner, config = _rotor("flettner")
    h_flettner = flettner.angular_momentum_H(scenario_for("flettner").rotor)
    # What is left follows from the lateral shaft tilt δ = 12.5°: |h| = 2 sin δ I_r Ω, along y,
    # with the Flettner's own rotor (I_r = 3.15 kg m²; the main rotor's 5.12 kg m² was
    # used before, which made this residual 62 % too large).
    h_one = config.spin_inertia_kg_m2 * config.speed_rad_s
    np.testing.assert_allclose(h_one, 3.1538 * 104.7, rtol=1e-4)
    np.testing.assert_allclose(np.linalg.norm(h_flettner), 2 * np.sin(np.radians(12.5)) * h_one, rtol=1e-6)
    np.testing.assert_allclose(h_flettner[[0, 2]], [0, 0], atol=1e-9)


@pytest.mark.parametrize("f_bw", [20.0, 30.0, 40.0])
def test_hub_torque_bandwidth_is_minus_3_db_at_f_bw(f_bw):
    rotor, _, _ = _rotor("main_tail", torque_bandwidth_hz=f_bw)
    context = rotor.CreateDefaultContext()
    for name, size in (
        ("lift_command", 1),
        ("hub_torque_command", 2),
        ("yaw_torque_command", 1),
        ("fuselage_state", 12),
    ):
        rotor.GetInputPort(name).FixValue(context, np.zeros(size))
    linear = Linearize(
        rotor,
        context,
        input_port_index=rotor.GetInputPort("hub_torque_command").get_index(),
        output_port_index=rotor.GetOutputPort("generated").get_index(),
    )
    A, B, C, D = linear.A(), linear.B(), linear.C(), linear.D()

    def gain_db(f):
        G = C @ np.linalg.solve(2j * np.pi * f * np.eye(4) - A, B) + D
        return 20 * np.log10(abs(G[1, 0]))  # roll command -> generated roll torque

    frequencies = np.linspace(0.5 * f_bw, 1.5 * f_bw, 2001)
    gains = np.array([gain_db(f) for f in frequencies])
    f_3db = frequencies[np.argmin(np.abs(gains + 3.0103))]
    np.testing.assert_allclose(f_3db, f_bw, rtol=0.05)
    np.testing.assert_allclose(gain_db(f_bw), -3.0103, atol=0.01)


@pytest.mark.parametrize(
    "overlay, match",
    [
        ({"torque_bandwidth_hz": 0.0}, r"rotor\.torque_bandwidth_hz: must be finite and > 0"),
        ({"spin_inertia_kg_m2": -5.0}, r"rotor\.spin_inertia_kg_m2: must be finite and > 0"),
        ({"spin_direction": 2}, r"rotor\.spin_direction: must be 1 or -1"),
        ({"figure_of_merit": 1.5}, r"rotor\.figure_of_merit: must be in \(0, 1\]"),
        ({"model": "blade_element"}, r"rotor\.model: unknown rotor model 'blade_element'; allowed: lumped, flapping"),
        ({"flap_stiffness_N_m_rad": -1.0}, r"rotor\.flap_stiffness_N_m_rad: must be finite and >= 0"),
        ({"speed_rad_s": "fast"}, r"rotor\.speed_rad_s: expected a number or null"),
    ],
)
def test_bad_rotor_parameters_are_rejected(overlay, match):
    with pytest.raises(ConfigError, match=match):
        scenario_for("main_tail", rotor=overlay)


def test_drag_torque_from_momentum_theory():
    rotor, _, config = _rotor("main_tail", drag_torque=True)
    lift = 1177.2
    _, wrench = _evaluate(rotor, [lift, 0, 0, 0], np.zeros(12))
    area = np.pi * config.radius_m**2
    power = lift**1.5 / np.sqrt(2 * config.air_density_kg_m3 * area) / config.figure_of_merit
    # Counter-clockwise rotor: its drag turns the fuselage clockwise (−z).
    np.testing.assert_allclose(wrench[2], -power / config.speed_rad_s, rtol=1e-12)
    assert RotorConfig().drag_torque is False


def test_limits_from_blade_loading_and_flap_stops(airframe_name):
    """T_max = (C_T/σ)_max σ ρ π R² (ΩR)² and Σ K_hub β_max, hand-computed from §7.1."""
    rotor, layout, config = _rotor(airframe_name)
    blades = config.blades(airframe_name)
    sigma = blades.blade_count * blades.chord_m / (np.pi * blades.radius_m)
    t_max = 0.13 * sigma * 1.225 * np.pi * blades.radius_m**2 * (blades.speed_rad_s * blades.radius_m) ** 2
    np.testing.assert_allclose(rotor.limits.max_thrust_per_rotor_N, t_max, rtol=1e-12)
    expected = dict(main_tail=(1859.1, 392.0), flettner=(1064.4, 2 * 242.2))[airframe_name]
    np.testing.assert_allclose(rotor.limits.max_thrust_per_rotor_N, expected[0], atol=0.1)
    np.testing.assert_allclose(rotor.limits.max_hub_torque_N_m, expected[1], atol=0.1)
    # The blades alone would lift 1.58 (main_tail) / 1.77 (flettner) times the 1177.2 N weight.
    assert rotor.limits.stall_lift_N > 1.5 * 1177.2


def test_power_limit_from_momentum_theory(airframe_name):
    """P = T^1.5/(FM √(2ρA)) per lift rotor on the engine's lift-rotor share: by hand,
    main_tail 0.85 · 22 kW = 18.7 kW → T = (18700 · 0.65 · √(2 · 1.225 · π 1.6²))^(2/3)
    = 1427.9 N, 1.21 × the hover weight, below the 1859 N stall thrust, so the power binds
    first; flettner 0.95 · 22 kW shared by two rotors → 907.2 N each, lift 1771.4 N (1.50 ×)."""
    rotor, layout, config = _rotor(airframe_name)
    limits = rotor.limits
    rotors = len(layout.lift_rotors)
    share = dict(main_tail=0.85, flettner=0.95)[airframe_name] * 22000.0
    area = np.pi * config.radius_m**2
    thrust = (share / rotors * 0.65 * np.sqrt(2 * 1.225 * area)) ** (2 / 3)
    np.testing.assert_allclose(limits.power_thrust_per_rotor_N, thrust, rtol=1e-12)
    np.testing.assert_allclose(
        limits.power_thrust_per_rotor_N, dict(main_tail=1427.9, flettner=907.2)[airframe_name], atol=0.1
    )
    np.testing.assert_allclose(limits.max_lift_N, thrust / layout.thrust_per_lift, rtol=1e-12)
    assert limits.max_lift_N < limits.stall_lift_N and limits.max_lift_N > 1.2 * 1177.2
    # The power at the limit is the share: P(T) = Ω Q(T) per rotor.
    np.testing.assert_allclose(rotors * config.speed_rad_s * limits.drag_torque_N_m(thrust), share, rtol=1e-12)
    # A lift command just above the power lift is clipped to it, one just below passes
    # (from hover, where the yaw command 0 is inside its range).
    context = rotor.CreateDefaultContext()
    context.SetContinuousState([1177.2, 0.0, 0.0, 0.0])
    rotor.GetInputPort("hub_torque_command").FixValue(context, [0.0, 0.0])
    rotor.GetInputPort("yaw_torque_command").FixValue(context, [0.0])
    rotor.GetInputPort("fuselage_state").FixValue(context, np.zeros(12))
    rate = 2 * np.pi * config.lift_bandwidth_hz
    for command, passed in ((1.01 * limits.max_lift_N, limits.max_lift_N), (0.99 * limits.max_lift_N, None)):
        rotor.GetInputPort("lift_command").FixValue(context, [command])
        xdot = rotor.EvalTimeDerivatives(context).CopyToVector()
        np.testing.assert_allclose(xdot[0], rate * ((passed if passed is not None else command) - 1177.2), rtol=1e-12)
        assert rotor.limits_binding(context) == (["power"] if passed else [])
    # Twice the installed power: the stall binds instead (main_tail's stall needs 28 kW).
    strong, _, _ = _rotor(airframe_name, installed_power_W=44000.0)
    assert strong.limits.max_lift_N == pytest.approx(strong.limits.stall_lift_N, rel=1e-12)


def test_yaw_torque_limit_of_the_tail_rotor():
    """Tail rotor stall thrust 0.13 σ_t ρ π R_t² (Ω_t R_t)² (2 blades, c 0.045 m, R 0.28 m,
    598 rad/s: 112.5 N) at the 1.90 m arm: ±213.8 N m, of which the main rotor's drag torque
    Q = P/Ω (14.0 kW / 104.7 rad/s = 133.7 N m at the 1177.2 N hover) is the tail's to carry
    while the simulation leaves that torque out (rotor.drag_torque false): the yaw command
    may span [−213.8 − 133.7, 213.8 − 133.7] N m. With the drag torque applied the command
    is the tail rotor's whole torque, ±213.8."""
    rotor, layout, config = _rotor("main_tail")
    sigma = 2 * 0.045 / (np.pi * 0.28)
    tail = 0.13 * sigma * 1.225 * np.pi * 0.28**2 * (598.0 * 0.28) ** 2 * 1.90
    np.testing.assert_allclose(rotor.limits.max_tail_torque_N_m, tail, rtol=1e-12)
    np.testing.assert_allclose(tail, 213.8, atol=0.1)
    area = np.pi * 1.6**2
    drag = 1177.2**1.5 / (0.65 * np.sqrt(2 * 1.225 * area)) / 104.7
    np.testing.assert_allclose(drag, 133.7, atol=0.1)
    low, high = rotor.limits.yaw_torque_bounds(1177.2)
    np.testing.assert_allclose([low, high], [-tail - drag, tail - drag], rtol=1e-12)
    context = rotor.CreateDefaultContext()
    context.SetContinuousState([1177.2, 0.0, 0.0, 0.0])
    rotor.GetInputPort("lift_command").FixValue(context, [1177.2])
    rotor.GetInputPort("hub_torque_command").FixValue(context, [0.0, 0.0])
    rotor.GetInputPort("fuselage_state").FixValue(context, np.zeros(12))
    rate = 2 * np.pi * config.yaw_bandwidth_hz
    for command, clipped in ((high + 5.0, high), (low - 5.0, low), (high - 5.0, high - 5.0), (low + 5.0, low + 5.0)):
        rotor.GetInputPort("yaw_torque_command").FixValue(context, [command])
        np.testing.assert_allclose(rotor.EvalTimeDerivatives(context).CopyToVector()[3], rate * clipped, rtol=1e-12)
        assert ("yaw_torque" in rotor.limits_binding(context)) == (clipped != command)
    with_drag, _, _ = _rotor("main_tail", drag_torque=True)
    np.testing.assert_allclose(with_drag.limits.yaw_torque_bounds(1177.2), [-tail, tail], rtol=1e-12)


def test_yaw_torque_limit_of_the_flettner_differential_torque():
    """Differential collective at the lift held: one rotor's thrust up to its 1064.4 N stall,
    the other's down to 2 · 602.9 − 1064.4 = 141.5 N (per-rotor hover 1177.2/(2 cos 12.5°);
    below half the stall thrust the other's down to 0 and the first's up to 2T),
    the torque difference along the shafts' z share: n_z (Q(1064.4) − Q(141.5)), Q =
    T^1.5/(FM √(2ρA) Ω), by hand 0.976 (126.8 − 6.1) = 117.8 N m."""
    rotor, layout, config = _rotor("flettner")
    thrust = 1177.2 * layout.thrust_per_lift
    t_max = rotor.limits.max_thrust_per_rotor_N
    q = lambda t: t**1.5 / (0.65 * np.sqrt(2 * 1.225 * np.pi * 1.45**2) * 104.7)  # noqa: E731
    n_z = np.cos(np.radians(12.5))
    expected = n_z * (q(t_max) - q(2 * thrust - t_max))
    np.testing.assert_allclose(rotor.limits.yaw_torque_bounds(thrust), [-expected, expected], rtol=1e-9)
    np.testing.assert_allclose(expected, 117.8, atol=0.1)
    # With both rotors at their stall thrust no thrust is left to shift, nor with none: the range closes.
    assert rotor.limits.yaw_torque_bounds(0.0)[1] == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(rotor.limits.yaw_torque_bounds(300.0)[1], n_z * q(600.0), rtol=1e-9)
    assert rotor.limits.yaw_torque_bounds(t_max)[1] == pytest.approx(0.0, abs=1e-9)


def test_the_gyroscopic_moment_counts_in_the_hub_limit():
    """Main rotor (h = 536.1 kg m²/s along z_H): a pitch rate q gives −ω × h = (−h q, 0, 0),
    a roll moment through the hub. With a 300 N m roll torque generated and q = −0.5 rad/s
    the hub would pass 300 + 268 = 568 N m; it is held to 392 N m (the direction kept, here
    pure roll), and flagged; at q = −0.1 (300 + 53.6 N m) it passes untouched."""
    rotor, layout, config = _rotor("main_tail")
    h = layout.angular_momentum_H(config)[2]
    np.testing.assert_allclose(h, 536.1, atol=0.1)
    for q, roll in ((-0.5, 392.0), (-0.1, 300.0 + 0.1 * h)):
        context, wrench = _evaluate(rotor, [0.0, 300.0, 0.0, 0.0], np.r_[np.zeros(6), 0.0, q, 0.0, np.zeros(3)])
        np.testing.assert_allclose(wrench[:2], [roll, 0.0], rtol=1e-9, atol=1e-9)
        rotor.GetInputPort("hub_torque_command").FixValue(context, [300.0, 0.0])
        assert ("hub_torque" in rotor.limits_binding(context)) == (q == -0.5)
    # The same under AutoDiffXd: the values and, inside the limit, the slope ∂τx/∂q = −h.
    from pydrake.autodiffutils import AutoDiffXd

    ad = rotor.ToAutoDiffXd()
    context = ad.CreateDefaultContext()
    context.SetContinuousState([AutoDiffXd(v) for v in (0.0, 300.0, 0.0, 0.0)])
    for name, size in (("lift_command", 1), ("hub_torque_command", 2), ("yaw_torque_command", 1)):
        ad.GetInputPort(name).FixValue(context, [AutoDiffXd(0.0)] * size)
    for q, roll, slope in ((-0.5, 392.0, 0.0), (-0.1, 300.0 + 0.1 * h, -h)):
        state = [AutoDiffXd(v) for v in np.r_[np.zeros(7)]] + [AutoDiffXd(q, [1.0])] + [AutoDiffXd(0.0)] * 4
        ad.GetInputPort("fuselage_state").FixValue(context, state)
        tau_x = ad.GetOutputPort("wrench_H").Eval(context)[0]
        np.testing.assert_allclose(tau_x.value(), roll, rtol=1e-9)
        np.testing.assert_allclose(tau_x.derivatives(), [slope], rtol=1e-9, atol=1e-9)


def test_commands_beyond_the_limits_are_clipped_and_flagged(airframe_name):
    rotor, _, _ = _rotor(airframe_name)
    context = rotor.CreateDefaultContext()
    lift_max, hub_max = rotor.limits.max_lift_N, rotor.limits.max_hub_torque_N_m
    rotor.GetInputPort("lift_command").FixValue(context, [3.0 * lift_max])
    rotor.GetInputPort("hub_torque_command").FixValue(context, [3.0 * hub_max, 4.0 * hub_max])
    rotor.GetInputPort("yaw_torque_command").FixValue(context, [10.0])
    rotor.GetInputPort("fuselage_state").FixValue(context, np.zeros(12))
    # The lags' derivative ω (u − x) at x = 0 is ω times the clipped command: the same as
    # with the command at the limit; the hub torque's direction is kept.
    xdot = rotor.EvalTimeDerivatives(context).CopyToVector()
    at_limit = context.Clone()
    rotor.GetInputPort("lift_command").FixValue(at_limit, [lift_max])
    rotor.GetInputPort("hub_torque_command").FixValue(at_limit, [0.6 * hub_max, 0.8 * hub_max])
    np.testing.assert_allclose(xdot, rotor.EvalTimeDerivatives(at_limit).CopyToVector(), rtol=1e-12)
    # At zero lift the yaw range: main_tail ±213.8 N m (no drag torque at zero thrust),
    # flettner none (no thrust to shift between the rotors).
    assert (xdot[3] > 0.0) == (airframe_name == "main_tail")
    binding = ["lift", "hub_torque", "power"] + (["yaw_torque"] if airframe_name == "flettner" else [])
    assert rotor.limits_binding(context) == binding
    np.testing.assert_array_equal(
        rotor.GetOutputPort("saturation").Eval(context), [1.0, 1.0, 1.0, 1.0 if airframe_name == "flettner" else 0.0]
    )
    context.SetContinuousState([1177.2, 0.0, 0.0, 0.0])
    rotor.GetInputPort("lift_command").FixValue(context, [0.5 * lift_max])
    rotor.GetInputPort("hub_torque_command").FixValue(context, [0.1 * hub_max, 0.0])
    np.testing.assert_array_equal(rotor.GetOutputPort("saturation").Eval(context), [0.0, 0.0, 0.0, 0.0])
    unlimited, _, _ = _rotor(airframe_name, limits=False)
    assert unlimited.limits is None


def test_a_degraded_rotor_window_scales_the_limits():
    rotor, layout, config = _rotor("main_tail")
    degraded = RotorDynamics(layout, config, 0.0, (FaultWindow("saturation", 1.0, 2.0, 0.5),))
    context = degraded.CreateDefaultContext()
    # 0.55 of the power lift: above half of it (the degraded power lift), below half the stall lift.
    degraded.GetInputPort("lift_command").FixValue(context, [0.55 * rotor.limits.max_lift_N])
    degraded.GetInputPort("hub_torque_command").FixValue(context, [0.0, 0.0])
    degraded.GetInputPort("yaw_torque_command").FixValue(context, [0.0])
    degraded.GetInputPort("fuselage_state").FixValue(context, np.zeros(12))
    assert degraded.limits_binding(context) == []
    context.SetTime(1.5)
    assert degraded.limits_binding(context) == ["power"]
    context.SetTime(2.0)
    assert degraded.limits_binding(context) == []
    assert degraded.ToAutoDiffXd() is not None


@pytest.mark.parametrize("airframe", ["main_tail", "flettner"])
def test_compiled_wrench_equals_the_generic_one_and_the_hand_sum(airframe):
    """The float step's compiled ``lumped_rotor_wrench`` against its own Python source and
    against the wrench summed by hand from its parts (``add_drag_and_damping``), at
    rates and tilts far from hover, with every option on; AutoDiff gives the same values."""
    from aerial_manip.core.frames import cross3, rotation_WH
    from aerial_manip.physics.rotor import _LUMPED_ROTOR_WRENCH_FLOAT, add_drag_and_damping, lumped_rotor_wrench

    rotor, layout, config = _rotor(
        airframe, drag_torque=True, rotational_damping_N_m_s=3.0, translational_damping_N_s_m=7.0
    )
    rng = np.random.default_rng(4)
    for _ in range(5):
        x = np.r_[rng.uniform(500.0, 1800.0), rng.normal(0.0, 40.0, 3)]
        s = np.r_[rng.normal(0.0, 0.4, 3), rng.normal(0.0, 5.0, 3), rng.normal(0.0, 1.0, 3), rng.normal(0.0, 4.0, 3)]
        hub_limit = rotor.limits.max_hub_torque_N_m
        arguments = (rotor._wrench_per_state, rotor._h_H, *rotor._wrench_coefficients, x, s, hub_limit)
        compiled_H, compiled_W = _LUMPED_ROTOR_WRENCH_FLOAT(*arguments)
        generic_H, generic_W = lumped_rotor_wrench(*arguments)
        R_WH = rotation_WH(s[0:3])
        w_H = R_WH.T @ s[6:9]
        by_hand = rotor._wrench_per_state @ x
        by_hand[:3] -= cross3(w_H, rotor._h_H)
        # What passes the hubs in roll and pitch, hub torques plus gyroscope, held to the limit.
        hub = by_hand[:2] - (rotor._wrench_per_state @ np.r_[x[0], 0.0, 0.0, x[3]])[:2]
        by_hand[:2] += hub * min(1.0, hub_limit / np.linalg.norm(hub)) - hub
        add_drag_and_damping(by_hand, layout, config, layout.thrust_per_lift * x[0], w_H, R_WH.T @ s[9:12])
        # Sums of a few terms of up to ~2e3 N: rounding holds ~1e-12 of the wrench's size.
        scale = np.linalg.norm(by_hand)
        np.testing.assert_allclose(generic_H, by_hand, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(compiled_H, by_hand, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(
            compiled_W, np.r_[R_WH @ by_hand[:3], R_WH @ by_hand[3:]], rtol=0, atol=1e-12 * scale
        )
    context, wrench = _evaluate(rotor.ToAutoDiffXd(), x, s)
    np.testing.assert_allclose([v.value() for v in wrench], compiled_H, rtol=0, atol=1e-12 * scale)
