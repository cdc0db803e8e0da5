"""The grasp-and-pull mission (paper sec. V): completes, is reproducible, aborts safely."""

import json

import numpy as np
import pytest
from conftest import DEFAULT_MISSION_GROUP
from pydrake.systems.framework import InputPortIndex

from aerial_manip.cli import main
from aerial_manip.core.config import ConfigError, load_scenario
from aerial_manip.core.safety import non_finite_error
from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.loops.mission.run import simulate_mission
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.report.mission import run_mission
from aerial_manip.studies.mission_summary import HEADLINE, mission_summary

ORDER = ["navigate", "tracking_on", "approach", "hover_close", "grasp", "pull", "retreat", "done"]


@DEFAULT_MISSION_GROUP
def test_default_mission_completes(default_mission_run):
    summary, out = default_mission_run
    assert summary["completed"], summary
    assert [p["name"] for p in summary["phases"]] == ORDER
    starts = [p["t_start"] for p in summary["phases"]]
    assert starts == sorted(starts)
    assert summary["grasped"] and summary["pole_extracted"]
    # The jammed pole only came out because the pull exceeded its breakaway force.
    assert summary["max_interaction_force_during_pull_N"] > summary["breakaway_force_N"]
    for name in (
        "summary.json",
        "log.npz",
        "fig6_end_effector.png",
        "fig7_cog.png",
        "fig8_joint_torques.png",
        "fig9_joint_velocities.png",
        "fig10_angular_rates.png",
    ):
        assert (out / name).is_file(), name
    log = np.load(out / "log.npz")
    assert {"time", "fuselage_state", "arm_state", "arm_torque", "grasp_force", "p_mE"} <= set(log.files)


@DEFAULT_MISSION_GROUP
def test_the_default_mission_reports_the_reach_against_the_real_pole_first(default_mission_run):
    """The headline figures lead the summary; the supervisor closed the gripper on its own
    estimate of the miss (below grasp_tolerance_m at its 50 Hz sample, so below the 2×
    at which it would have reopened at the 100 Hz log's sample); every paper check that
    is null says why, Fig. 7 because the default run flies no ablation."""
    summary, _ = default_mission_run
    assert list(summary)[: len(HEADLINE)] == list(HEADLINE)
    assert all(np.isfinite(summary[key]) and summary[key] >= 0.0 for key in HEADLINE)
    assert summary["reach_null_reason"] is None
    phases = {p["name"]: p for p in summary["phases"]}
    assert phases["grasp"]["t_start"] < summary["gripper_closing_onset_s"] < phases["grasp"]["t_end"]
    assert summary["tcp_to_grasp_point_estimated_at_close_m"] < 2 * MissionScenario().mission.grasp_tolerance_m
    assert summary["cog_distance_reference"] == "plane" and set(summary["cog_distance_rms_m"]) == {"plane", "yaw_axis"}
    assert not {"ee_tracking_error_rms_m", "cog_deviation_rms_m"} & set(summary)
    for name, check in summary["paper_checks"].items():
        assert (check["reproduced"] is None) == (check["null_reason"] is not None), name
    assert "no ablation run" in summary["paper_checks"]["fig7_cog_held_in_y"]["null_reason"]


# Who decides (controllers, estimators, the supervisor), what only passes samples on, and
# what the physics is (ground truth may feed only the physics, the sensor models and the
# loggers).
DECIDERS = (
    "helicopter.position_controller",
    "helicopter.attitude_controller",
    "helicopter.yaw_controller",
    "helicopter.compensator",
    "arm.impedance_controller",
    "arm.hold_controller",
    "mission.supervisor",
    "sensors.navigation_filter",
    "sensors.target_tracker",
)
SENSOR_MODELS = ("sensors.imu", "sensors.gps", "sensors.ft", "sensors.joints", "sensors.vision")
PASS_THROUGH = ("helicopter.zoh.", "arm.zoh.", "arm.torque_loop", "sensors.arm_state")


def _sources(diagram, system, port_index, connections, path=()):
    """The systems that feed ``system``'s input ``port_index``: sensor models and
    deciders end the walk; pass-through systems are walked through."""
    source, _ = connections[(system, InputPortIndex(port_index))]
    name = source.get_name()
    path = path + (f"{system.get_name()}.{system.get_input_port(port_index).get_name()} <- {name}",)
    if name.startswith(PASS_THROUGH):
        found = []
        for i in range(source.num_input_ports()):
            found += _sources(diagram, source, i, connections, path)
        return found
    return [(name, path)]


@pytest.mark.parametrize(
    "airframe, coupling", [("main_tail", "kinematic"), ("flettner", "kinematic_yaw"), ("main_tail", "full")]
)
def test_every_decision_reads_sensors_or_estimates_only(airframe, coupling):
    """Walks the mission diagram's connections: every input of every controller, estimator
    and of the supervisor is fed by a sensor model or another decider (through holds and
    multiplexers), never by the plant, the pole, the grasp, the ideal F/T sensor or the
    true camera pose."""
    mission = load_scenario(
        data=f"scenario: {{airframe: {{name: {airframe}}}, coupling: {coupling}}}", schema=MissionScenario
    )
    md = make_mission_diagram(mission)
    connections = md.diagram.connection_map()
    deciders = [system for system in md.diagram.GetSystems() if system.get_name() in DECIDERS]
    assert {
        "mission.supervisor",
        "sensors.navigation_filter",
        "sensors.target_tracker",
        "arm.impedance_controller",
    } <= {system.get_name() for system in deciders}
    # The walk does see ground truth where it flows: the rotor (physics) reads the plant.
    rotor = md.helicopter.rotor
    assert ("plant",) == tuple(
        {name for name, _ in _sources(md.diagram, rotor, rotor.GetInputPort("fuselage_state").get_index(), connections)}
    )
    for system in deciders:
        for i in range(system.num_input_ports()):
            assert (system, InputPortIndex(i)) in connections, (
                f"{system.get_name()}.{system.get_input_port(i).get_name()} unconnected"
            )
            for name, path in _sources(md.diagram, system, i, connections):
                assert name.startswith(SENSOR_MODELS) or name in DECIDERS, " / ".join(path)


def _short(seed, duration=1.0):
    """``duration`` s of the default mission with sensor seed ``seed``: the IMU, the joint and
    F/T sensors, ten 10 Hz GPS fixes and the navigation filter on them."""
    mission = MissionScenario(duration_s=duration)
    mission.sensors.seed = seed
    md = make_mission_diagram(mission)
    return simulate_mission(md)


def test_same_seed_is_bit_identical_and_another_seed_is_not():
    first, again, other = _short(3), _short(3), _short(4)
    for name in ("fuselage_state", "arm_torque", "fuselage_estimated"):
        np.testing.assert_array_equal(first.logs[name], again.logs[name])
    assert not np.array_equal(first.logs["fuselage_estimated"], other.logs["fuselage_estimated"])


def test_losing_the_target_aborts_and_leaves_the_helicopter_hovering(tmp_path):
    mission = MissionScenario(duration_s=30.0)
    mission.mission.phase_timeout_s = 15.0
    # Started at the waypoint: the 8 s navigation leg to it has no camera in it. A narrower
    # camera sees the pole from there but loses it while closing in (hover_close, ~8 s in);
    # the supervisor holds, and 0.1 s later without the target it aborts.
    mission.mission.start_offset_m = list(mission.mission.area_offset_m)
    mission.sensors.vision.fov_half_angle_deg = 30.0
    mission.mission.fault_hold_s = 0.1
    summary = run_mission(mission, tmp_path, replay=False, figures=False)  # the numbers are checked, not figures
    assert not summary["completed"]
    assert summary["phases"][-1]["name"] == "abort"
    assert "target not tracked" in summary["abort_reason"]
    assert [r["response"] for r in summary["fault_responses"]][-2:] == ["hold", "abort"]
    assert [p["name"] for p in summary["phases"]][-3:] == ["approach", "hover_close", "abort"]
    assert summary["divergence"] is None and (tmp_path / "summary.json").is_file()
    log = np.load(tmp_path / "log.npz")
    after = log["time"] > summary["phases"][-1]["t_start"] + 1.0
    assert np.linalg.norm(log["fuselage_state"][after, 9:12], axis=1).max() < 0.5  # hovering, m/s


@pytest.mark.parametrize(
    "text, match",
    [
        ("sensors: {gps: {rate_hz: -10}}", r"sensors\.gps\.rate_hz"),
        ("mission: {cruise_speed: 2}", r"mission\.cruise_speed: unknown key"),
        ("sensors: {seed: lots}", r"sensors\.seed: expected an integer"),
        ("scenario: {scene: {enabled: false}}", r"scenario\.scene\.enabled: the mission needs the pole scene"),
        ("plant_time_step_s: -0.001", r"plant_time_step_s: must be"),
        ("plant_time_step_s: 0.0007", r"plant_time_step_s: the joint sensors' period"),
        ("scenario: {rotor: {model: flapping}}", r"plant_time_step_s: the flapping rotor needs the continuous plant"),
        # Controller holds between the supervisor's period (0.02 s: 50 Hz) and the 1 ms step.
        ("controller_rates: {arm_hz: 0.001}", r"controller_rates\.arm_hz: 0\.001 Hz is slower than the supervisor"),
        (
            "controller_rates: {attitude_hz: 2000}",
            r"controller_rates\.attitude_hz: 2000 Hz is faster than the simulation",
        ),
        ("sensors: {imu: {rate_hz: 5000.0}}", r"sensors\.imu\.rate_hz: 5000 Hz is faster than the simulation step"),
        ("scenario: {coupling: kinematic_yaw}", r"scenario\.coupling: kinematic_yaw uses the helicopter's yaw"),
    ],
)
def test_bad_mission_files_fail_before_simulating(text, match):
    with pytest.raises(ConfigError, match=match):
        load_scenario(data=text, schema=MissionScenario)


def test_discrete_and_continuous_plants_fly_the_same_mission():
    """The simulation's discrete plant (1 ms, TAMSI, the rotor's lags sampled exactly)
    against the continuous one (RK2 at 1 ms) over the first 1.5 s of the default mission
    (the helicopter accelerates toward the target area, the arm holds its pose in the
    null-space loop). They differ by what a discrete plant is: it samples its inputs at
    the step, so each command held by a controller's zero-order hold acts one step (1 ms)
    later than on the continuous plant (measured 2026-12-16: 1.5 cm, 0.3 mrad, 3 mrad of
    joint angle; halving the step leaves it, so it is this latency, not the integration)."""
    logs = {}
    for step in (0.001, 0.0):
        mission = MissionScenario(duration_s=1.5, plant_time_step_s=step)
        md = make_mission_diagram(mission)
        assert md.diagram.CreateDefaultContext().num_continuous_states() == (0 if step else 34)
        logs[step] = simulate_mission(md).logs
    discrete, continuous = logs[0.001], logs[0.0]
    np.testing.assert_array_equal(discrete["time"], continuous["time"])
    fuselage = discrete["fuselage_state"] - continuous["fuselage_state"]
    assert np.linalg.norm(fuselage[:, 3:6], axis=1).max() < 0.03  # m
    assert np.abs(fuselage[:, 0:3]).max() < 1e-3  # rad
    assert np.abs(discrete["arm_state"][:, :7] - continuous["arm_state"][:, :7]).max() < 6e-3  # rad
    # Both follow the same moving target: the difference is a small part of the motion
    # (0.44 m flown in the 1.5 s).
    travelled = np.linalg.norm(continuous["fuselage_state"][-1, 3:6] - continuous["fuselage_state"][0, 3:6])
    assert travelled > 0.3 and np.linalg.norm(fuselage[-1, 3:6]) < 0.1 * travelled


def test_mission_command_writes_results_and_replay(tmp_path):
    out = tmp_path / "run"
    assert main(["mission", "--duration", "1.5", "--seed", "7", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 7 and summary["completed"] is False  # stopped by the time limit
    html = (out / "replay.html").read_text()
    assert "meshcat" in html.lower() and len(html) > 100_000
    # 1.5 s into the flight to the target area: still navigating, the target moving at
    # the cruise speed.
    assert [p["name"] for p in summary["phases"]] == ["navigate"]
    log = np.load(out / "log.npz")
    target = log["position_target"]
    speed = np.linalg.norm(target[-1] - target[0]) / (log["time"][-1] - log["time"][0])
    assert speed == pytest.approx(MissionScenario().mission.cruise_speed_m_s, rel=0.05)


@pytest.mark.parametrize("duration", [0.001, 0.05])
def test_a_short_mission_writes_its_summary_and_files(duration, tmp_path, capsys):
    """Any positive duration finishes: the figures that need more samples are null, with why."""
    out = tmp_path / "run"
    assert main(["mission", "--duration", str(duration), "--no-replay", "--out", str(out)]) == 0
    assert "Traceback" not in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sim_time_s"] == pytest.approx(duration, rel=1e-6)
    assert summary["divergence"] is None and summary["completed"] is False
    assert summary["wall_torque_vibration_rms_Nm"] is None
    assert "fewer than the 50 of one period of the 10 Hz high-pass" in summary["torque_vibration_null_reason"]
    assert summary["estimator"]["position_error_rms_m"] is None
    assert "no sample after 0.5 s" in summary["estimator"]["null_reason"]
    for name in ("log.npz", "fig6_end_effector.png", "fig8_joint_torques.png"):
        assert (out / name).is_file()


def test_a_state_gone_non_finite_within_a_step_is_a_divergence_that_keeps_its_logs():
    """Drake's NaN checks inside a step become the divergence message (when, what), and the
    logs stop before the first non-finite sample, so the summary can be written."""
    mission = MissionScenario(duration_s=0.1).validate()
    md = make_mission_diagram(mission)

    def blow_up(md, context):
        # Stands for any accepted value whose dynamics explode within one monitor period.
        plant_context = md.am.plant.GetMyContextFromRoot(context)
        md.am.plant.SetVelocities(plant_context, md.am.arm, np.full(7, 1e300))

    run = simulate_mission(md, prepare=blow_up)
    assert run.divergence is not None and "became non-finite" in run.divergence
    assert run.divergence.startswith("t = 0.00 s, phase navigate")
    assert all(np.all(np.isfinite(log)) for log in run.logs.values())
    summary = mission_summary(md, run)
    assert summary["divergence"] == run.divergence and summary["safe"] is False


def test_only_drakes_non_finite_errors_count_as_a_divergence():
    assert non_finite_error(RuntimeError("Detected NaN in applied generalized force input port.")) is not None
    assert (
        non_finite_error(
            RuntimeError(
                "Failure at multibody_plant.h:1 in SetPositionsAndVelocities(): condition 'AllFinite(q_v)' failed."
            )
        )
        == "condition 'AllFinite("
    )
    # Anything else is a modelling error and propagates from simulate_mission.
    assert non_finite_error(RuntimeError("Input port 'thrust' is not connected")) is None
