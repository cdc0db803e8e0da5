"""FlappingRotorDynamics: contract, steady hub moment = lumped, the flapping cross-coupling,
the tip-path-plane time constant, the limit in which it is the lumped gyroscope, and the
hover closed loop with it."""

import dataclasses

import numpy as np
import pytest
from conftest import scenario_for
from pydrake.symbolic import Expression
from pydrake.systems.analysis import Simulator

from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.trim import TRIM_TOLERANCE, linearize_hover, trim_hover
from aerial_manip.physics.rotor import RotorDynamics, rotor_layout
from aerial_manip.physics.rotor_flapping import FlappingRotorDynamics, shaft_axes
from aerial_manip.report.diagrams import make_plant_diagram
from aerial_manip.studies.rotor_response import rate_to_moment, rotor_at_hover, torque_to_moment

WEIGHT = 120.0 * 9.81  # the take-off mass's weight (models/README.md §3), N
RHO = 1.225
# Blade data of the main–tail rotor as written in models/README.md §7, for hand formulas.
N, M_B, R, CHORD, A, OMEGA, K_BETA, HUB_HEIGHT = 2, 3.0, 1.6, 0.13, 5.7, 104.7, 2800.0, 0.55


@pytest.fixture(scope="module")
def plants():
    return {name: make_plant_diagram(scenario_for(name)).am for name in ("main_tail", "flettner")}


def _systems(am, airframe, **rotor):
    scenario = scenario_for(airframe, rotor=rotor) if rotor else scenario_for(airframe)
    layout = rotor_layout(am, scenario.rotor)
    return (
        FlappingRotorDynamics(layout, scenario.rotor),
        RotorDynamics(layout, scenario.rotor),
        layout,
        scenario.rotor_config(),
    )


def _context(system, *, lift=WEIGHT, torque=(0.0, 0.0), yaw=0.0, rates_H=(0.0, 0.0, 0.0)):
    """Commands fixed, fuselage level (so w_W = w_H) and turning at ``rates_H``, lift
    state at its command, the rest zero."""
    context = system.CreateDefaultContext()
    system.GetInputPort("lift_command").FixValue(context, [lift])
    system.GetInputPort("hub_torque_command").FixValue(context, list(torque))
    system.GetInputPort("yaw_torque_command").FixValue(context, [yaw])
    fuselage = np.zeros(12)
    fuselage[6:9] = rates_H
    system.GetInputPort("fuselage_state").FixValue(context, fuselage)
    x = np.zeros(context.num_continuous_states())
    x[0] = lift
    context.SetContinuousState(x)
    return context


def _settle(system, context, duration_s=1.5):
    """Simulates ``duration_s`` (≥ 19 flapping time constants) and returns the context."""
    simulator = Simulator(system, context)
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    simulator.AdvanceTo(duration_s)
    return context


def test_ports_states_and_scalar_conversion(plants, airframe_name):
    flapping, _, layout, _ = _systems(plants[airframe_name], airframe_name)
    n_rotors = len(layout.lift_rotors)
    assert n_rotors == (1 if airframe_name == "main_tail" else 2)
    assert flapping.num_continuous_states() == 2 + 2 * n_rotors
    for name, size in (
        ("lift_command", 1),
        ("hub_torque_command", 2),
        ("yaw_torque_command", 1),
        ("fuselage_state", 12),
    ):
        assert flapping.GetInputPort(name).size() == size
    for name, size in (("wrench_H", 6), ("generated", 4), ("flapping", 2 * n_rotors)):
        assert flapping.GetOutputPort(name).size() == size
    assert flapping.HasOutputPort("spatial_force")
    assert flapping.ToAutoDiffXdMaybe() is not None
    symbolic = flapping.ToSymbolicMaybe()
    assert symbolic is not None
    # The symbolic copy evaluates: the derivatives are expressions of the state.
    context = symbolic.CreateDefaultContext()
    for name, size in (
        ("lift_command", 1),
        ("hub_torque_command", 2),
        ("yaw_torque_command", 1),
        ("fuselage_state", 12),
    ):
        symbolic.GetInputPort(name).FixValue(context, [Expression(0.0)] * size)
    xdot = symbolic.EvalTimeDerivatives(context).CopyToVector()
    assert len(xdot) == flapping.num_continuous_states() and isinstance(xdot[0], Expression)


def test_commanded_torque_gives_the_lumped_hub_moment_at_steady_state(plants, airframe_name):
    """At zero rates the settled discs give the commanded roll/pitch moment about Ho,
    exactly as the lumped model's hub torques; the thrust tilts with the discs."""
    flapping, lumped, layout, _ = _systems(plants[airframe_name], airframe_name)
    torque, yaw = (40.0, -25.0), 5.0
    context = _context(flapping, torque=torque, yaw=yaw)
    context.get_mutable_continuous_state_vector()[1] = yaw
    _settle(flapping, context)
    np.testing.assert_allclose(flapping.EvalTimeDerivatives(context).CopyToVector(), 0.0, atol=1e-7)
    np.testing.assert_allclose(
        flapping.GetOutputPort("generated").Eval(context), [WEIGHT, *torque, yaw], rtol=1e-9, atol=1e-7
    )
    lumped_context = _context(lumped)
    lumped_context.SetContinuousState([WEIGHT, *torque, yaw])
    wrench = flapping.GetOutputPort("wrench_H").Eval(context)
    lumped_wrench = lumped.GetOutputPort("wrench_H").Eval(lumped_context)
    np.testing.assert_allclose(wrench[:3], lumped_wrench[:3], rtol=0, atol=1e-7)
    tilts = np.reshape(flapping.GetOutputPort("flapping").Eval(context), (-1, 2))
    if airframe_name == "main_tail":
        # Springs and thrust at the hub 0.55 m above Ho: |τ| = (N K_β/2 + T h) |a|.
        np.testing.assert_allclose(
            np.linalg.norm(tilts[0]), np.linalg.norm(torque) / (N * K_BETA / 2 + WEIGHT * HUB_HEIGHT), rtol=1e-9
        )
        # The thrust vector tilted with the disc: a horizontal force T |a| (the tail
        # rotor's side force is the lumped model's too).
        np.testing.assert_allclose(
            np.linalg.norm(wrench[3:5] - lumped_wrench[3:5]), WEIGHT * np.linalg.norm(tilts[0]), rtol=1e-9
        )
    else:
        # Mirror-image rotors: the allocation tilts both alike.
        np.testing.assert_allclose(tilts[0], tilts[1], rtol=1e-6)  # transient left: e^(-1.5/0.076)
    np.testing.assert_allclose(wrench[5], lumped_wrench[5], rtol=1e-4)  # cos(tilt) ≈ 1


def _hand_numbers():
    """γ, τ_f, S_β and the moment stiffness of the main–tail rotor, written out."""
    I_b = M_B * R**2 / 3
    gamma = RHO * A * CHORD * R**4 / I_b
    tau = 16 / (gamma * OMEGA)
    S_beta = 8 * (K_BETA / (I_b * OMEGA**2)) / gamma
    stiffness = N * K_BETA / 2 + WEIGHT * HUB_HEIGHT
    return gamma, tau, S_beta, stiffness


def test_rotor_parameters_from_the_blade_data(plants):
    flapping, _, _, _ = _systems(plants["main_tail"], "main_tail")
    gamma, tau, S_beta, _ = _hand_numbers()
    np.testing.assert_allclose(
        [
            flapping.lock_number,
            flapping.flapping_time_constant_s,
            flapping.stiffness_number,
            flapping.hub_stiffness_N_m_rad,
        ],
        [gamma, tau, S_beta, N * K_BETA / 2],
        rtol=1e-12,
    )
    # The numbers of models/README.md §7: γ ≈ 2.32, τ_f ≈ 0.066 s (ArduPilot's ~0.07 s).
    np.testing.assert_allclose([gamma, tau], [2.324, 0.0658], rtol=2e-3)


@pytest.mark.parametrize("spin", [1, -1])
def test_roll_rate_gives_the_quasi_steady_flapping_moments(plants, spin):
    """A steady roll rate p: the disc lags the shaft (roll damping) and tilts off-axis. For
    a counter-clockwise rotor (s = +1) with S_β τ_f Ω > 1 the off-axis pitch moment is
    positive — the lumped gyroscope's sense (+h p) — but ~7 % of its size."""
    flapping, _, _, config = _systems(plants["main_tail"], "main_tail", spin_direction=spin)
    p = 0.2
    context = _settle(flapping, _context(flapping, rates_H=(p, 0.0, 0.0)))
    moment = flapping.GetOutputPort("generated").Eval(context)[1:3]
    gamma, tau, S_beta, stiffness = _hand_numbers()
    on_axis = -stiffness * (tau + S_beta / OMEGA) / (1 + S_beta**2) * p
    off_axis = spin * stiffness * (S_beta * tau - 1 / OMEGA) / (1 + S_beta**2) * p
    np.testing.assert_allclose(moment, [on_axis, off_axis], rtol=1e-7)
    h_p = config.spin_inertia_kg_m2 * config.speed_rad_s * p
    assert np.sign(moment[1]) == spin and 0.05 * h_p < abs(moment[1]) < 0.1 * h_p, (moment, h_p)
    # And the whole wrench carries it (the hub moment is all of the rotor's roll/pitch moment).
    np.testing.assert_allclose(flapping.GetOutputPort("wrench_H").Eval(context)[1], off_axis, rtol=1e-7)


def test_time_constant_from_a_step(plants, airframe_name):
    """The tilts approach a commanded step as e^{Re λ t}, −1/Re λ = (τ_f² + 1/Ω²)/(τ_f + S_β/Ω)."""
    flapping, _, _, _ = _systems(plants[airframe_name], airframe_name)
    context = _context(flapping, torque=(30.0, 0.0))
    final = np.reshape(flapping.GetOutputPort("flapping").Eval(_settle(flapping, context.Clone())), (-1, 2))
    simulator = Simulator(flapping, context)
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    times = np.arange(0.0, 0.12, 0.001)
    errors = []
    for t in times:
        simulator.AdvanceTo(t)
        tilts = np.reshape(flapping.GetOutputPort("flapping").Eval(context), (-1, 2))
        errors.append(np.linalg.norm(tilts - final) / np.linalg.norm(final))
    t_e = np.interp(-np.exp(-1.0), -np.asarray(errors), times)  # errors fall monotonically
    tau, S_beta, omega = flapping.flapping_time_constant_s, flapping.stiffness_number, OMEGA
    np.testing.assert_allclose(t_e, (tau**2 + 1 / omega**2) / (tau + S_beta / omega), rtol=5e-3)
    # Within 4 % of τ_f = 16/(γΩ) itself (the spring speeds the disc up a little).
    np.testing.assert_allclose(t_e, tau, rtol=0.04)


def _rate_to_moment(system, frequency_hz):
    """Frequency response (3×3, N m s/rad) from the body rate (level fuselage) to the moment
    about Ho, from Drake's Linearize of the standalone system at hover."""
    return rate_to_moment(system, _context(system), [frequency_hz])[0]


def test_no_aerodynamics_and_a_stiff_hub_give_the_lumped_gyroscope(plants, airframe_name):
    """γ → 0 (air density 1e-5 kg/m³) and K_β = 1e6 N m/rad: the low-frequency moment per
    body rate tends to the lumped −ω × h, i.e. [h×]; on the Flettner only the residual,
    lateral h of the two counter-rotating tilted rotors is left (roll ↔ yaw)."""
    am = plants[airframe_name]
    # Limits off: in air this thin the blades could not lift the weight (T_max ∝ ρ).
    flapping, lumped, layout, config = _systems(
        am, airframe_name, air_density_kg_m3=1e-5, flap_stiffness_N_m_rad=1e6, limits=False
    )
    h = layout.angular_momentum_H(config)
    h_cross = np.array([[0, -h[2], h[1]], [h[2], 0, -h[0]], [-h[1], h[0], 0]])
    scale = config.spin_inertia_kg_m2 * config.speed_rad_s  # one rotor's |h|, kg m²/s
    lumped_response = _rate_to_moment(lumped, 0.05)
    np.testing.assert_allclose(lumped_response, h_cross, atol=1e-9 * scale)
    flapping_response = _rate_to_moment(flapping, 0.05)
    # Within 0.2 % of one rotor's momentum (thrust tilt T h / K_hub = 6e-4 is the rest).
    np.testing.assert_allclose(flapping_response, h_cross, atol=2e-3 * scale)
    if airframe_name == "flettner":
        np.testing.assert_allclose(np.linalg.norm(h), 2 * np.sin(np.radians(12.5)) * scale, rtol=1e-6)
        assert np.abs(flapping_response[:, 1]).max() < 2e-3 * scale  # pitch rate: no moment
        assert abs(flapping_response[2, 0]) > 0.4 * scale  # roll rate -> yaw moment −p h_y
    # With the real rotor the aerodynamics take most of it: the off-axis moment is a
    # small fraction of the gyroscope's, the on-axis damping large.
    flapping, *_ = _systems(am, airframe_name)
    real = _rate_to_moment(flapping, 0.05)
    if airframe_name == "main_tail":
        assert abs(real[1, 0]) < 0.1 * abs(h[2]) and real[0, 0].real < -150.0, real


def test_quasi_steady_rate_moment_is_the_dc_response(plants, airframe_name):
    flapping, *_ = _systems(plants[airframe_name], airframe_name)
    layout_thrust = WEIGHT * rotor_layout(plants[airframe_name], scenario_for(airframe_name).rotor).thrust_per_lift
    C = flapping.quasi_steady_rate_moment_H(layout_thrust)
    np.testing.assert_allclose(_rate_to_moment(flapping, 1e-6), C, rtol=1e-6, atol=1e-6)


def test_hub_torque_command_to_moment_lags(plants, airframe_name):
    """analysis.rotor_response: 1 at DC for both models; the lumped lag's −3 dB point at its
    bandwidth; the flapping disc's far below it (τ_f ~ 0.07 s: a few Hz)."""
    scenario = scenario_for(airframe_name)
    layout = rotor_layout(plants[airframe_name], scenario.rotor)
    bandwidth = scenario.rotor.torque_bandwidth_hz
    for model in ("lumped", "flapping"):
        system, context = rotor_at_hover(layout, dataclasses.replace(scenario.rotor, model=model), WEIGHT)
        assert context.num_continuous_states() == system.num_continuous_states()
        dc, at_bandwidth = torque_to_moment(system, context, [1e-6, bandwidth])
        np.testing.assert_allclose(dc, np.eye(2), atol=1e-6)
        if model == "lumped":
            np.testing.assert_allclose(at_bandwidth, np.eye(2) / (1j + 1), rtol=1e-9, atol=1e-12)
        else:
            tau = system.flapping_time_constant_s
            assert abs(at_bandwidth[0, 0]) < 2.0 / (2 * np.pi * bandwidth * tau), at_bandwidth


def test_shaft_axes_of_a_tilted_shaft():
    n = np.array([0.0, np.sin(np.radians(12.5)), np.cos(np.radians(12.5))])
    x_S, y_S = shaft_axes(n)
    np.testing.assert_allclose(x_S, [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(y_S, np.cross(n, [1, 0, 0]), atol=1e-15)


@pytest.mark.parametrize("decoupling", ["none", "D"])
def test_hover_with_the_flapping_rotor_trims_and_linearises(airframe_name, decoupling):
    """rotor.model: flapping in the hover closed loop, without decoupling and with the
    block D that inverts the flapping rotor: an exact equilibrium, linearisable, stable;
    the discs are part of the state."""
    scenario = scenario_for(airframe_name, rotor={"model": "flapping"}, helicopter_control={"decoupling": decoupling})
    hover = make_hover_diagram(scenario)
    assert hover.systems["rotor"].num_continuous_states() == (4 if airframe_name == "main_tail" else 6)
    trim = trim_hover(hover)
    assert trim.residual <= TRIM_TOLERANCE, trim
    linear, names = linearize_hover(hover, trim)
    assert sum(name.startswith("helicopter.rotor:") for name in names) == hover.systems["rotor"].num_continuous_states()
    eigenvalues = np.linalg.eigvals(linear.A())
    assert np.all(np.isfinite(eigenvalues)) and eigenvalues.real.max() < 0.0, eigenvalues.real.max()


def test_lumped_block_D_on_the_flapping_main_rotor_is_unstable():
    """The mismatched design: D feeds back the lumped gyroscope u × h (536 N m s/rad) that
    the flapping disc reduces to 40, through the disc's lag: the hover trims but a fast
    roll/pitch oscillation grows (Re λ > 0); the matched D is stable (test above)."""
    scenario = scenario_for(
        "main_tail",
        rotor={"model": "flapping"},
        helicopter_control={"decoupling": "D", "decoupling_rotor_model": "lumped"},
    )
    hover = make_hover_diagram(scenario)
    trim = trim_hover(hover)
    assert trim.residual <= TRIM_TOLERANCE, trim
    linear, _ = linearize_hover(hover, trim)
    eigenvalues = np.linalg.eigvals(linear.A())
    worst = eigenvalues[np.argmax(eigenvalues.real)]
    assert worst.real > 0.5 and abs(worst.imag) > 10.0, worst
