"""Physically absurd values are refused with one line naming the field (exit 2): the
values a generated fuzz of the mission file found accepted (issue 20), and the bounds'
edges."""

import pytest
import yaml
from config_walk import set_leaf
from test_cli_errors import _run

from aerial_manip.core.config import MAX_GRAVITY_M_S2, ConfigError, Scenario, load_scenario
from aerial_manip.loops.mission.scenario import MissionScenario

FOUND_ACCEPTED = [
    ("scenario.helicopter_control.k_p_1_s2", 1e12),
    ("mission.cruise_speed_m_s", 1e12),
    ("mission.pull_speed_m_s", 1e12),
    ("mission.retreat_height_m", 1e12),
    ("mission.gripper_close_s", 1e12),
    ("sensors.imu.angle_noise_std_rad", 1e12),
    ("sensors.ft.force_bias_N", [-1e12, -1e12, -1e12]),
    ("scenario.disturbance.target_amplitude_m", 1e12),
    ("scenario.turbulence.wind_speed_at_20ft_m_s", 1e12),
    ("scenario.turbulence.main_tail.fuselage_centre_of_pressure_H_m", [-1e12] * 9),
    ("scenario.impedance.joint_limit_margin_rad", 1e12),
    ("scenario.helicopter_control.integral_speed_limit_m_s", 1e12),
    ("scenario.arm.q0_rad", []),
    ("scenario.gravity_m_s2", 1e12),
    ("scenario.helicopter_control.k_yaw_1_s", 1e12),
    # Below the 1 kHz bound but not below the mission's 300 Hz yaw loop.
    ("scenario.helicopter_control.k_yaw_rate_1_s", 400.0),
    # Found accepted by the 200-case one-off fuzz of this fix.
    ("mission.fault_hold_s", 1e12),
    ("scenario.impedance.torque_lag_s", 1e12),
    ("sensors.imu.latency_s", 1e12),  # was a traceback: a 2e15-sample delay line
    ("scenario.rotor.yaw_bandwidth_hz", 1e12),
    ("scenario.rotor.radius_m", 1e12),
    ("scenario.arm_swing.speed_fraction", 1e12),
    ("estimator.initial_velocity_std_m_s", 1e12),
    ("tracker.initial_std_m", -1.0),
]


@pytest.mark.parametrize("field, value", FOUND_ACCEPTED, ids=[f for f, _ in FOUND_ACCEPTED])
def test_a_value_the_fuzz_found_accepted_is_one_line_naming_it(field, value, tmp_path, capsys):
    config = tmp_path / "mission.yaml"
    config.write_text(yaml.safe_dump(set_leaf({}, tuple(field.split(".")), value)))
    code, err = _run(
        ["mission", "--config", str(config), "--duration", "0.01", "--no-replay", "--out", str(tmp_path / "out")],
        capsys,
    )
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f": {field}" in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "text, match",
    [
        ("gravity_m_s2: 0.0", None),
        (f"gravity_m_s2: {MAX_GRAVITY_M_S2}", None),
        (f"gravity_m_s2: {MAX_GRAVITY_M_S2 * 1.001}", r"gravity_m_s2: must be at most 19\.6133"),
        ("turbulence: {wind_speed_at_20ft_m_s: 23.5}", r"wind_speed_at_20ft_m_s: must be at most 23\.15"),
        # The main-tail's speed limit, 0.1 of its 104.7 rad/s × 1.6 m tip speed, bounds the
        # mean wind that W20 gives at 10 m (× 1.1012, MIL-F-8785C's profile): W20 <= 15.21 m/s.
        ("turbulence: {wind_speed_at_20ft_m_s: 15.2}", None),
        (
            "turbulence: {wind_speed_at_20ft_m_s: 15.22}",
            r"turbulence\.wind_speed_at_20ft_m_s: gives a mean wind of 16\.76 m/s at 10 m .* at most 16\.75",
        ),
        ("turbulence: {wind_speed_at_20ft_m_s: 23.0}", r"wind_speed_at_20ft_m_s: gives a mean wind of 25\.33 m/s"),
        ("helicopter_control: {k_u_1_s: 1000.0}", None),
        ("helicopter_control: {k_u_1_s: 1001.0}", r"k_u_1_s: must be at most 1000 \(1/s"),
        ("turbulence: {main_tail: {fuselage_centre_of_pressure_H_m: [2, 0, 0, 0, 0, 0, 0, 0, 0]}}", None),
        (
            "turbulence: {main_tail: {fuselage_centre_of_pressure_H_m: [0, 0, 0]}}",
            r"fuselage_centre_of_pressure_H_m: expected 9 values, got 3",
        ),
        ("arm: {q0_rad: null}", None),
        ("airframe: {payload: {mass_kg: 69.0}}", None),
        ("airframe: {payload: {mass_kg: 70.0}}", r"airframe\.payload\.mass_kg: must be at most 69 \(kg; the main-tail"),
        # 0.9 Mach at the tip: 306 m/s on the 1.6 m rotor is 191 rad/s.
        ("rotor: {speed_rad_s: 190.0}", None),
        ("rotor: {speed_rad_s: 200.0}", r"rotor\.speed_rad_s: the tip speed .* exceeds 0\.9 of the speed of sound"),
        ("rotor: {spin_inertia_kg_m2: 1000.0}", r"rotor\.spin_inertia_kg_m2: .* kg of blades on the main_tail"),
        ("rotor: {torque_bandwidth_hz: 160.0}", r"rotor\.torque_bandwidth_hz: must be at most 159\.155"),
        ("arm_swing: {speed_fraction: 1.01}", r"arm_swing\.speed_fraction: must be at most 1 "),
        ("arm: {q0_rad: [0, 0, 0, 4, 0, 0, 0]}", r"arm\.q0_rad: each value must be within ±3\.14159"),
    ],
)
def test_scenario_bounds_at_their_edges(text, match):
    if match is None:
        assert isinstance(load_scenario(data=text), Scenario)
    else:
        with pytest.raises(ConfigError, match=match):
            load_scenario(data=text)


@pytest.mark.parametrize(
    "text, match",
    [
        ("mission: {cruise_speed_m_s: 16.7}", None),
        ("mission: {cruise_speed_m_s: 16.8}", r"mission\.cruise_speed_m_s: must be at most 16\.75"),
        # The Flettner's rotor is smaller: 0.1 × 104.7 rad/s × 1.45 m.
        (
            "scenario: {airframe: {name: flettner}}\nmission: {cruise_speed_m_s: 15.5}",
            r"mission\.cruise_speed_m_s: must be at most 15\.18",
        ),
        ("mission: {release_force_N: 300}", r"mission\.release_force_N: must be below max_interaction_force_N"),
        ("mission: {pull_height_m: 1.0}", None),
        ("mission: {pull_height_m: 1.1}", r"mission\.pull_height_m: must be at most 1 "),
        ("controller_rates: {position_hz: 50}\nscenario: {helicopter_control: {k_v_1_s: 49.0}}", None),
        (
            "scenario: {helicopter_control: {k_v_1_s: 50.0}}",
            r"k_v_1_s: must be below 50 1/s: the loop sampled at "
            r"controller_rates\.position_hz = 50 Hz",
        ),
        ("scenario: {helicopter_control: {k_p_1_s2: 2500.0}}", r"k_p_1_s2: must be below 2500 1/s\^2"),
        ("sensors: {gps: {position_noise_std_m: 10.0}}", None),
        ("sensors: {imu: {latency_s: 1.5}}", r"sensors\.imu\.latency_s: must be at most 1 \(the imu sensor class"),
        ("scenario: {scene: {jam_stiffness_N_m: 1.0e+6}}", None),
        (
            "scenario: {scene: {jam_stiffness_N_m: 1.1e+6}}",
            r"scenario\.scene\.jam_stiffness_N_m: must be below 1\.06e\+06",
        ),
        ("mission: {period_s: 0.3}", r"mission\.period_s: must be at most 0\.2 \(s; release_time_s"),
        ("mission: {max_interaction_force_N: 400}", r"mission\.max_interaction_force_N: must be at most 330"),
        ("mission: {stuck_periods: 3000}", r"mission\.stuck_periods: 3000 periods of 0\.02 s exceed phase_timeout_s"),
        (
            "sensors: {gps: {position_noise_std_m: 11.0}}",
            r"sensors\.gps\.position_noise_std_m: must be at most 10 "
            r"\(the gps sensor class's limit",
        ),
        # The correlated errors: a day's correlation time at most, > 0; the vibration 2 g at most, >= 0.
        ("sensors: {imu: {angle_gm_time_constant_s: 86400.0}, gps: {position_gm_time_constant_s: 86400.0}}", None),
        (
            "sensors: {imu: {angle_gm_time_constant_s: 86401.0}}",
            r"sensors\.imu\.angle_gm_time_constant_s: must be at "
            r"most 86400 \(s; a day",
        ),
        (
            "sensors: {gps: {position_gm_time_constant_s: 0.0}}",
            r"sensors\.gps\.position_gm_time_constant_s: must be finite and > 0",
        ),
        ("sensors: {gps: {position_gm_std_m: 10.5}}", r"sensors\.gps\.position_gm_std_m: must be at most 10 "),
        ("sensors: {imu: {vibration_accel_2rev_m_s2: [0, 0, 19.6]}}", None),
        ("sensors: {imu: {vibration_accel_2rev_m_s2: [0, 0, 19.7]}}", r"sensors\.imu\.vibration_accel_2rev_m_s2: "),
        (
            "sensors: {imu: {vibration_gyro_1rev_rad_s: [0, -0.01, 0]}}",
            r"sensors\.imu\.vibration_gyro_1rev_rad_s: "
            r"amplitudes must be >= 0",
        ),
        ("estimator: {vibration_notch_q: 0.4}", r"estimator\.vibration_notch_q: must be in \[0\.5, 100\]"),
    ],
)
def test_mission_bounds_at_their_edges(text, match):
    if match is None:
        assert isinstance(load_scenario(data=text, schema=MissionScenario), MissionScenario)
    else:
        with pytest.raises(ConfigError, match=match):
            load_scenario(data=text, schema=MissionScenario)
