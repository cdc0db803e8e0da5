"""Eigen-studies, sweeps and Monte-Carlo robustness of the hover closed loop."""

import numpy as np
import pytest
from conftest import PROCESS_POOL_GROUP

from aerial_manip.core.config import ConfigError, Scenario
from aerial_manip.core.modes import modes
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.trim import linearize_hover, trim_hover
from aerial_manip.studies.eigen import eigen_case, to_control_ss
from aerial_manip.studies.sweeps import hover_eigenvalues, kv_eigenvalues, sweep, with_parameter


def test_phase_cycle_is_the_lightly_damped_roll_pitch_mode_without_decoupling():
    case = eigen_case((Scenario(), "main_tail", "none", "none"))
    cycle = case["phase_cycle"]
    assert cycle is not None
    assert cycle["damping_ratio"] < 0.3 and 0.2 < cycle["frequency_hz"] < 1.0, cycle
    assert {"plant:fuselage_floating_qx", "plant:fuselage_floating_qy"} & set(cycle["dominant_states"])
    with_d = eigen_case((Scenario(), "main_tail", "none", "D"))
    # Block D damps it: the slowest oscillation left is the position loop's (ζ ≈ 0.7).
    assert with_d["phase_cycle"]["damping_ratio"] > 0.6
    # Not the height loop's mode (as slow, ζ = 0.70, a trace of pitch and x in it).
    assert with_d["phase_cycle"]["dominant_states"][0] in (
        "plant:fuselage_floating_x",
        "plant:fuselage_floating_y",
        "plant:fuselage_floating_qx",
        "plant:fuselage_floating_qy",
    )


def test_kv_eigenvalues_are_exactly_affine_in_kv():
    scenario = Scenario()
    values = [0.5, 2.0, 3.3]
    fast = kv_eigenvalues(scenario, values)
    for value, eigenvalues in zip(values, fast):
        direct = hover_eigenvalues(with_parameter(scenario, "k_v", value))
        np.testing.assert_allclose(np.sort_complex(eigenvalues), np.sort_complex(direct), rtol=1e-7, atol=1e-7)


@PROCESS_POOL_GROUP
def test_sweep_serial_equals_process_pool(process_pool):
    scenario = Scenario()
    serial = sweep(scenario, "f_bw", [20.0, 40.0])
    pooled = sweep(scenario, "f_bw", [20.0, 40.0], executor=process_pool)
    assert serial == pooled
    assert all(v < 0 for v in serial["max_real_part"])


def test_sweep_rejects_unknown_and_bad_values():
    with pytest.raises(ConfigError, match="sweep parameter: unknown 'k_z'"):
        sweep(Scenario(), "k_z", [1.0])
    with pytest.raises(ConfigError, match=r"helicopter_control\.k_u_1_s: must be finite and > 0"):
        sweep(Scenario(), "k_u", [10.0, -1.0])


def test_linearisation_matches_finite_differences_and_exports_to_control():
    hover = make_hover_diagram()
    trim = trim_hover(hover)
    linear, names = linearize_hover(hover, trim)
    A = linear.A()
    x0 = trim.context.get_continuous_state_vector().CopyToVector()
    context = trim.context.Clone()
    rng = np.random.default_rng(0)
    columns = rng.choice(len(x0), size=8, replace=False)
    for j in columns:
        h = 1e-6 * max(1.0, abs(x0[j]))
        derivatives = []
        for sign in (1, -1):
            x = x0.copy()
            x[j] += sign * h
            context.SetContinuousState(x)
            derivatives.append(hover.diagram.EvalTimeDerivatives(context).CopyToVector())
        np.testing.assert_allclose(
            A[:, j], (derivatives[0] - derivatives[1]) / (2 * h), rtol=1e-4, atol=1e-4 * max(1.0, np.abs(A[:, j]).max())
        )
    system = to_control_ss(linear)
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(system.A)), np.sort_complex(np.linalg.eigvals(A)), rtol=1e-12
    )
    assert modes(A, names)[0].eigenvalue.real == pytest.approx(np.linalg.eigvals(A).real.max())


def test_linearising_a_linear_block_returns_its_own_matrices():
    """The rotor's lags are linear in their commands: Linearize gives back A = −2πf, B = 2πf."""
    from pydrake.systems.primitives import Linearize

    from aerial_manip.physics.rotor import RotorDynamics, rotor_layout
    from aerial_manip.report.diagrams import make_plant_diagram

    scenario = Scenario()
    am = make_plant_diagram(scenario).am
    rotor = RotorDynamics(rotor_layout(am, scenario.rotor), scenario.rotor)
    context = rotor.CreateDefaultContext()
    commands = {"lift_command": [1177.2], "hub_torque_command": [3.0, -2.0], "yaw_torque_command": [1.0]}
    for name, value in commands.items():
        rotor.GetInputPort(name).FixValue(context, value)
    rotor.GetInputPort("fuselage_state").FixValue(context, np.zeros(12))
    context.SetContinuousState([1177.2, 3.0, -2.0, 1.0])  # at its equilibrium
    linear = Linearize(
        rotor,
        context,
        input_port_index=rotor.GetInputPort("hub_torque_command").get_index(),
        output_port_index=rotor.GetOutputPort("generated").get_index(),
    )
    rates = (
        2
        * np.pi
        * np.array(
            [
                scenario.rotor.lift_bandwidth_hz,
                scenario.rotor.torque_bandwidth_hz,
                scenario.rotor.torque_bandwidth_hz,
                scenario.rotor.yaw_bandwidth_hz,
            ]
        )
    )
    # Autodiff's derivative of the lag (1/τ) against 2π f: a few eps; the zeros are structural.
    np.testing.assert_allclose(linear.A(), -np.diag(rates), rtol=1e-13, atol=0)
    expected_B = np.zeros((4, 2))
    expected_B[1, 0], expected_B[2, 1] = rates[1], rates[2]
    np.testing.assert_allclose(linear.B(), expected_B, rtol=1e-13, atol=0)
    np.testing.assert_allclose(linear.C(), np.eye(4), atol=0)


def test_arm_configuration_sweep_and_stability_map(tmp_path):
    from aerial_manip.report.plotting import plot_stability_map
    from aerial_manip.studies.sweeps import stability_map

    scenario = Scenario()
    arm = sweep(scenario, "q2", [0.2, 0.9])
    assert all(v < 0 for v in arm["max_real_part"])
    assert with_parameter(scenario, "q4", -0.5).arm.q0_rad[3] == -0.5
    grid = stability_map(scenario, "k_u", [10.0, 30.0], "k_q", [3.0, 6.0])
    assert np.asarray(grid["max_real_part"]).shape == (2, 2)
    assert plot_stability_map(grid, tmp_path / "map.png").is_file()


def test_state_jacobian_equals_drake_linearize():
    from aerial_manip.loops.hover.trim import state_jacobian

    hover = make_hover_diagram()
    trim = trim_hover(hover)
    linear, _ = linearize_hover(hover, trim)
    np.testing.assert_allclose(state_jacobian(hover, trim.context), linear.A(), rtol=1e-12, atol=1e-12)
