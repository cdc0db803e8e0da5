"""Fault injection: the faults: list's errors, each fault kind in a sensor alone, and the
fault catalogue run CI-sized (every case safe, with its expected responses and files)."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from aerial_manip.core.config import ConfigError, load_scenario
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.physics.faults import FaultWindow
from aerial_manip.report.mission import run_mission
from aerial_manip.sensors.realistic import GpsConfig, GpsSensor, RealisticForceTorqueSensor, VisionConfig, VisionSensor
from aerial_manip.studies.fault_catalogue import case_names, expected_outcomes, fault_outcome, load_case


@pytest.mark.parametrize(
    "text, match",
    [
        ("faults: 3", r"faults: expected a list"),
        (
            "faults: [{target: gps, kind: dropout}, {target: gps, kind: nope}]",
            r"faults\[1\]\.kind: unknown kind 'nope'",
        ),
        ("faults: [{target: sonar}]", r"faults\[0\]\.target: unknown target 'sonar'"),
        ("faults: [{target: gps, kind: dropout, colour: red}]", r"faults\[0\]\.colour: unknown key"),
        ("faults: [{target: gps, kind: dropout, duration_s: 0}]", r"faults\[0\]\.duration_s: must be > 0"),
        ("faults: [{target: gps, kind: dropout, start_s: -1}]", r"faults\[0\]\.start_s: must be >= 0"),
        (
            "faults: [{target: gps, kind: dropout, magnitude: 2}]",
            r"faults\[0\]\.magnitude: a dropout takes no magnitude",
        ),
        ("faults: [{target: gps, kind: bias}]", r"faults\[0\]\.magnitude: the step of a bias must not be 0 m"),
        ("faults: [{target: gps, kind: noise, magnitude: 0.5}]", r"faults\[0\]\.magnitude: must be a noise factor > 1"),
        ("faults: [{target: rotor, kind: saturation, magnitude: 1.0}]", r"faults\[0\]\.magnitude: must be a fraction"),
        ("faults: [{target: ft, kind: occlusion}]", r"faults\[0\]\.kind: unknown kind 'occlusion' for target ft"),
        ("faults: [{target: pole, kind: jam, magnitude: 900, duration_s: 3}]", r"faults\[0\]\.duration_s: a pole jam"),
        ("faults: [{target: gps, kind: latency, magnitude: x}]", r"faults\[0\]\.magnitude: expected a number"),
    ],
)
def test_bad_faults_name_the_field(text, match):
    with pytest.raises(ConfigError, match=match):
        load_scenario(data=text, schema=MissionScenario)


def _gps(*windows):
    """A noise-free GPS (10 Hz, 50 ms) on a fuselage moving at 1 m/s along x, simulated to 1.0 s."""
    sensor = GpsSensor(
        GpsConfig(position_noise_std_m=0.0, position_gm_std_m=0.0, velocity_noise_std_m_s=0.0), faults=windows
    )
    simulator = Simulator(sensor)
    context = simulator.get_mutable_context()
    samples = []
    for k in range(0, 21):
        t = 0.05 * k
        sensor.GetInputPort("fuselage_state").FixValue(context, np.r_[np.zeros(3), [t, 0, 0], np.zeros(3), [1, 0, 0]])
        if k == 0:
            simulator.Initialize()
            continue
        simulator.AdvanceTo(t + 1e-6)
        samples.append(
            (sensor.GetOutputPort("sample_time").Eval(context)[0], sensor.GetOutputPort("position").Eval(context)[0])
        )
    return np.array(samples)


def test_gps_dropout_freeze_bias_and_latency():
    clean = _gps()
    # At 0.5+ s the output shows the sample taken 0.05 s earlier (x = its time − the step's lag).
    np.testing.assert_allclose(clean[9], [0.4, 0.4], atol=1e-12)
    dropout = _gps(FaultWindow("dropout", 0.3, 0.6, 0.0))
    np.testing.assert_allclose(dropout[9], [0.2, 0.2], atol=1e-12)  # nothing after 0.2 s: sample time held
    np.testing.assert_allclose(dropout[15], clean[15], atol=1e-12)  # back after the window
    freeze = _gps(FaultWindow("freeze", 0.3, 0.6, 0.0))
    np.testing.assert_allclose(freeze[9], [0.4, 0.2], atol=1e-12)  # fresh sample time, the old value
    bias = _gps(FaultWindow("bias", 0.3, 0.6, 3.0))
    np.testing.assert_allclose(bias[9], [0.4, 3.4], atol=1e-12)
    latency = _gps(FaultWindow("latency", 0.3, 0.6, 0.15))  # 1.5 periods: rounded up to 2
    np.testing.assert_allclose(latency[9], [0.2, 0.2], atol=1e-12)
    np.testing.assert_allclose(latency[15], clean[15], atol=1e-12)


def test_ft_saturation_and_drift():
    windows = (FaultWindow("saturation", 0.0, math.inf, 100.0), FaultWindow("drift", 0.5, math.inf, 20.0))
    sensor = RealisticForceTorqueSensor(faults=windows)
    simulator = Simulator(sensor)
    context = simulator.get_mutable_context()
    sensor.GetInputPort("wrench").FixValue(context, [0.0, 0.0, 0.0, 10.0, 0.0, -180.0])
    simulator.AdvanceTo(0.3)
    force = sensor.GetOutputPort("wrench").Eval(context)[3:]
    assert force[2] == -100.0  # clipped at the rail, exactly: no noise left on it
    assert abs(force[0] - 10.0) < 1.0  # within the range: the true value and noise (0.3 N)
    simulator.AdvanceTo(1.0)
    force = sensor.GetOutputPort("wrench").Eval(context)[3:]
    # The drift ramp: 20 N/s from 0.5 s, 10 N at 1.0 s (less the sensor's low-pass lag and latency).
    assert abs(force[0] - 10.0 - 10.0) < 1.0


def test_vision_occlusion_clears_the_flags_and_holds_the_points():
    sensor = VisionSensor(VisionConfig(fov_half_angle_deg=60.0), faults=(FaultWindow("occlusion", 0.5, 1.0, 0.0),))
    simulator = Simulator(sensor)
    context = simulator.get_mutable_context()
    for name, value in (
        ("X_WC", [np.pi, 0, 0, 0, 0, 3.0]),
        ("p_WT", [0.1, 0, 0]),
        ("p_WF", [0.0, 0.1, 0]),
        ("enabled", [1.0]),
    ):
        sensor.GetInputPort(name).FixValue(context, value)
    simulator.AdvanceTo(0.45)
    assert sensor.GetOutputPort("tracking").Eval(context)[0] == 1.0
    simulator.AdvanceTo(0.8)
    assert sensor.GetOutputPort("tracking").Eval(context)[0] == 0.0
    assert sensor.GetOutputPort("fixing_tracking").Eval(context)[0] == 0.0
    held = sensor.GetOutputPort("p_CT").Eval(context).copy()
    simulator.AdvanceTo(0.95)  # frames keep coming, the point stays as last seen
    np.testing.assert_array_equal(sensor.GetOutputPort("p_CT").Eval(context), held)
    simulator.AdvanceTo(1.3)
    assert sensor.GetOutputPort("tracking").Eval(context)[0] == 1.0


def test_the_catalogue_has_twelve_cases_or_more_each_with_its_expectation():
    names = case_names()
    assert len(names) >= 12
    assert set(names) == set(expected_outcomes())
    targets = {load_case(name).faults[0].target for name in names}
    assert targets == {"imu", "gps", "ft", "joints", "vision", "rotor", "pole"}


@pytest.mark.parametrize("name", case_names())
def test_fault_case_is_safe_with_its_expected_response(name, tmp_path):
    summary = run_mission(load_case(name, ci=True), tmp_path, replay=False)
    result = fault_outcome(name, summary, expected_outcomes()[name])
    assert summary["divergence"] is None
    assert result["safe"], summary["safety"]
    assert result["responses"] == expected_outcomes()[name]["responses"], summary["fault_responses"]
    assert result["aborted"] == expected_outcomes()[name]["abort"], summary["abort_reason"]
    assert summary["faults"] and summary["faults"][0]["target"] == load_case(name).faults[0].target
    if result["aborted"]:
        assert summary["abort_reason"] and summary["safety"]["arm_released_after_abort"]
    for file in ("summary.json", "log.npz", "fig6_end_effector.png", "fig10_angular_rates.png"):
        assert (tmp_path / file).is_file(), file
    # The summary reports the pole as flown: a jam fault's breakaway force, else the scene's.
    jams = [fault.magnitude for fault in load_case(name).faults if fault.target == "pole"]
    assert summary["breakaway_force_N"] == (jams[0] if jams else load_case(name).scenario.scene.breakaway_force_N)
    assert name != "pole_jam" or summary["breakaway_force_N"] == 3000.0


def test_station_keeping_counts_a_sample_once_the_target_has_stood_still():
    from aerial_manip.studies.paper_checks import STATION_SETTLE_S, station_keeping_mask

    t = np.arange(0.0, 10.0, 0.01)
    # Still for 1 s, then 2 s at 1 m/s (the cruise), then still.
    target = np.zeros((len(t), 3))
    target[:, 0] = np.clip(t - 1.0, 0.0, 2.0)
    mask = station_keeping_mask(t, target)
    assert mask[t < 1.0].all()  # the run starts on its target
    assert not mask[(t > 1.0) & (t < 3.0 + STATION_SETTLE_S - 0.01)].any()
    assert mask[t > 3.0 + STATION_SETTLE_S + 0.01].all()


def test_the_pole_jam_case_is_flown_and_reported_with_its_3000_N_breakaway():
    """One scenario per mission diagram: the jam's breakaway force is written into the
    scenario the diagram holds (``md.flown``) and the pole's jam system flies it (60 N is
    the scene's default, which the case overrides); the case's run reports it in its
    summary (test_fault_case_is_safe_with_its_expected_response)."""
    from aerial_manip.loops.mission.diagram import flown_scenario, make_mission_diagram

    given = load_case("pole_jam")
    assert given.scenario.scene.breakaway_force_N == 60.0
    assert flown_scenario(given.validate()).scene.breakaway_force_N == 3000.0
    md = make_mission_diagram(given)
    assert not hasattr(md, "scenario") and not hasattr(md, "mission")  # no second scenario to confuse it with
    assert md.flown.scenario.scene.breakaway_force_N == 3000.0
    # The two paths to the flown scenario (the diagram's own plant; flown_scenario's throw-away
    # one) agree field for field, the wall placed across the pull included.
    assert md.flown.mission.wall_from_mission and md.flown.scenario.impedance.wall.enabled
    assert md.flown.scenario == flown_scenario(given.validate())
    assert md.systems["jam"].threshold(0.0, 0.0) == 3000.0
    assert given.scenario.scene.breakaway_force_N == 60.0  # the given mission is left as it was
