"""Coupling modes in the hover closed loop: wiring, trim/linearisation, the disturbed hover."""

import numpy as np
import pytest
from conftest import scenario_for

from aerial_manip.cli import _scenario_from_args, main, make_parser
from aerial_manip.core.config import COUPLINGS, YAW_AXIS_COUPLINGS, ConfigError, coupled
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.simulate import simulate_hover
from aerial_manip.loops.hover.trim import linearize_hover, trim_hover
from aerial_manip.studies.hover_study import hover_study

MODES = [m for m in COUPLINGS if m != "none"]


@pytest.mark.parametrize("mode", MODES)
def test_coupling_mode_decides_cog_control_and_compensator(mode):
    scenario = coupled(scenario_for("flettner", coupling=mode))
    assert scenario.helicopter_control.compensator == (mode in ("dynamic", "full", "full_yaw"))
    assert scenario.impedance.mode == ("yaw_axis" if mode in ("kinematic_yaw", "full_yaw") else "plane")
    assert (scenario.impedance.cog_stiffness_N_m > 0) == (mode in ("kinematic", "kinematic_yaw", "full", "full_yaw"))


@pytest.mark.parametrize("mode", MODES)
def test_hover_with_impedance_control_trims_and_linearises(mode):
    yaw_axis = mode in ("kinematic_yaw", "full_yaw")
    airframe = "flettner" if yaw_axis else "main_tail"
    hover = make_hover_diagram(scenario_for(airframe, coupling=mode))
    scenario = hover.scenario
    assert hover.diagram.HasInputPort("ee_target")
    assert hover.diagram.HasInputPort("yaw_target") == (not yaw_axis)
    assert hover.diagram.HasSubsystemNamed("helicopter.compensator") == (mode in ("dynamic", "full", "full_yaw"))
    trim = trim_hover(hover)
    assert trim.residual <= 1e-9
    # What each mode promises at the equilibrium. The end-effector rests on its target (the
    # yaw-axis modes trade microns of it: the yaw joint's spring to its home heading, below).
    ee_error = np.linalg.norm(hover.diagram.GetOutputPort("ee_position_error").Eval(trim.context))
    assert ee_error < (1e-5 if yaw_axis else 1e-9), ee_error  # measured 1.2, 1.6 µm; else ~1e-16 m
    # CoG control (kinematic, full) puts the arm's CoG in the plane P; without it the CoG
    # stays where the initial pose has it, 1.4 mm (independent) and 1.8 mm (dynamic) off.
    # In the yaw-axis modes the distance is to the yaw axis, held off it by that spring.
    cog = abs(hover.diagram.GetOutputPort("cog_distance").Eval(trim.context)[0])
    if mode in ("kinematic", "full"):
        assert cog < 1e-9, cog
    elif mode in ("independent", "dynamic"):
        assert cog > 1e-3, cog
    else:
        assert cog < 1e-3, cog  # measured 0.65 mm (kinematic_yaw), 0.86 mm (full_yaw)
    # C (dynamic, full, full_yaw) measures the arm's wrench: the helicopter rests on its
    # commanded position. Without C block D does not know the arm's CoG torque, and the
    # position loop pays for it with an offset (8.4 cm main–tail, 0.35 mm Flettner).
    offset = np.linalg.norm(
        hover.fuselage_state(trim.context)[3:6] - hover.diagram.GetInputPort("position_target").Eval(trim.context)
    )
    if scenario.helicopter_control.compensator:
        assert offset < 1e-9, offset
    else:
        assert offset > 1e-4, offset
    linear, names = linearize_hover(hover, trim)
    eigenvalues = np.linalg.eigvals(linear.A())
    assert np.all(np.isfinite(eigenvalues))
    if mode in ("kinematic", "full"):
        # CoG control also stiffens the redundant arm's self-motion: asymptotically stable.
        assert eigenvalues.real.max() < -0.1
    elif mode in ("independent", "dynamic"):
        # Pure Cartesian impedance leaves the self-motion of the 7-DoF arm free: one
        # eigenvalue at zero (marginal), none to the right of it.
        assert abs(eigenvalues.real.max()) < 1e-6
    else:
        # 8-DoF yaw axis (Flettner): the slowest mode is the yaw joint's weak spring to its
        # home heading (0.5 N m/rad against the yaw admittance): stable, but slow.
        assert yaw_axis
        assert -0.1 < eigenvalues.real.max() < -0.005


def test_end_effector_stays_on_the_world_target_through_the_gust():
    hover = make_hover_diagram(
        scenario_for("main_tail", coupling="kinematic", disturbance={"enabled": True, "target_amplitude_m": 0.0})
    )
    trim = trim_hover(hover)
    run = simulate_hover(hover, trim.context, 5.0)
    assert run.divergence is None
    fuselage_motion = np.linalg.norm(run.fuselage_state[:, 3:6] - run.fuselage_state[0, 3:6], axis=1)
    error = np.linalg.norm(run.ee_position_error, axis=1)
    rms = np.sqrt(np.mean(error**2))
    # The gust moves the helicopter by decimetres; the end-effector stays within millimetres.
    assert fuselage_motion.max() > 0.05, fuselage_motion.max()
    assert rms < 0.01 and error.max() < 0.02, (rms, error.max())


def test_hover_command_sets_up_every_coupling_mode_on_the_disturbed_hover():
    parser = make_parser()
    for mode in MODES:
        airframe = "flettner" if mode in YAW_AXIS_COUPLINGS else "main_tail"
        scenario = _scenario_from_args(parser.parse_args(["hover", "--airframe", airframe, "--coupling", mode]))
        assert (scenario.coupling, scenario.airframe.name, scenario.disturbance.enabled) == (mode, airframe, True)
        off = _scenario_from_args(
            parser.parse_args(["hover", "--airframe", airframe, "--coupling", mode, "--no-disturbance"])
        )
        assert off.disturbance.enabled is False, mode


def test_hover_study_of_a_coupling_mode_reports_its_run():
    """The hover command's study in coupling mode kinematic (its scenario, the disturbed
    hover), without its files: the arm figures of the summary are those of its run, the
    controller's CoG distance (from the measured joints) agrees with the nominal model's
    (from the logged states), and the CoG and the end-effector stay where they are held."""
    scenario = _scenario_from_args(make_parser().parse_args(["hover", "--coupling", "kinematic"]))
    study = hover_study(scenario, step_m=0.0, duration_s=1.0)
    summary, run = study.summary, study.run
    assert summary["coupling"] == "kinematic" and summary["disturbance"] is True and not summary["diverged"]
    assert summary["cog_distance_reference"] == "plane"  # the controller's reference in mode kinematic
    error = np.linalg.norm(run.ee_position_error, axis=1)
    assert len(error) == len(run.time) == 101  # the 10 ms log over 1 s
    assert summary["ee_position_error_max_m"] == error.max()
    np.testing.assert_allclose(summary["ee_position_error_rms_m"], np.sqrt(np.mean(error**2)), rtol=1e-12)
    np.testing.assert_allclose(
        summary["cog_distance_to_reference_rms_m"], np.sqrt(np.mean(run.cog_distance[:, 0] ** 2)), rtol=1e-12
    )
    assert summary["max_joint_torque_Nm"] == np.abs(run.arm_torque).max()
    # Two computations of one distance: the nominal model at the logged states (ideal sensors).
    np.testing.assert_allclose(
        summary["cog_distance_rms_m"]["plane"], summary["cog_distance_to_reference_rms_m"], rtol=1e-6
    )
    # The target sways from 0.5 s (1.9 mm by 1 s): the end-effector follows within 1 mm
    # (measured 0.19 mm), and the CoG stays within 1 mm of the plane (measured 0.18 mm rms;
    # without CoG control the trim alone sits 1.4 mm off, see above).
    assert error.max() < 1e-3, error.max()
    assert summary["cog_distance_to_reference_rms_m"] < 1e-3, summary["cog_distance_to_reference_rms_m"]


def test_coupling_and_compensator_flags_conflict(capsys, tmp_path):
    assert main(["hover", "--coupling", "kinematic", "--compensator", "--out", str(tmp_path)]) == 2
    assert "--compensator: the coupling mode decides" in capsys.readouterr().err


def test_unknown_coupling_in_a_scenario_is_rejected():
    with pytest.raises(ConfigError, match=r"coupling: unknown coupling mode 'tight'"):
        scenario_for("main_tail", coupling="tight")
