"""The mission's figures and the paper's checks on synthetic logs whose answers are known by
hand: the reach against the true grasp point, the lag-tolerant Fig. 10 measure, Fig. 7's
ablation, Fig. 8 with the wall disabled."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from aerial_manip.loops.mission.diagram import flown_scenario
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.studies.campaign import paper_check_fraction
from aerial_manip.studies.paper_checks import (
    FIG7_MIN_REDUCTION,
    REACH_WINDOW_S,
    VIBRATION_CUTOFF_HZ,
    closing_onset,
    dominant_frequency,
    fig7_check,
    has_cog_term,
    lag_tolerant_correlation,
    paper_checks,
    reach_metrics,
    torque_vibration,
    wall_metrics,
    without_cog_term,
)
from aerial_manip.studies.stats import wilson_interval

DT = 0.01  # s, the mission's log period
T = np.arange(0.0, 12.0, DT)
PHASES = [("hover_close", 0.0, 4.0), ("grasp", 4.0, 8.0), ("pull", 8.0, 10.0), ("retreat", 10.0, 12.0)]


def _reach_log():
    """The gripper tries at 5.0 s (closes to 0.2, reopens at 5.2 s) and closes for good
    from 6.0 s; the true tcp is 13 cm from the true grasp point (the offset (0.05, 0.12, 0))
    until 6.0 s and 1 cm after; its estimate 2 mm above the true tcp; the supervisor saw
    the tcp 1.5 cm from the tracked point."""
    grasp = np.zeros(len(T))
    grasp[(T >= 5.0 - 1e-9) & (T < 5.2 - 1e-9)] = 0.2
    grasp[T >= 6.0 - 1e-9] = np.clip((T[T >= 6.0 - 1e-9] - 6.0) / 0.5 + 0.02, 0.0, 1.0)
    p_WT = np.tile([1.0, 2.0, 3.0], (len(T), 1))
    offset = np.where((T < 6.0 - 1e-9)[:, None], [0.05, 0.12, 0.0], [0.0, 0.0, 0.01])
    p_WE = p_WT + offset
    return grasp, p_WT, p_WE, p_WE + [0.0, 0.0, 0.002], np.full(len(T), 0.015)


def test_the_reach_is_measured_against_the_true_grasp_point_before_and_at_closing():
    grasp, p_WT, p_WE, p_WE_estimated, seen = _reach_log()
    k = closing_onset(T, PHASES, grasp)
    assert T[k] == pytest.approx(6.0)  # the last closing, not the attempt at 5.0 s
    reach = reach_metrics(T, PHASES, grasp, p_WE, p_WT, p_WE_estimated, seen)
    # √(0.05² + 0.12²) = 0.13 m over [4.0, 6.0) s, 0.01 m from the onset on.
    assert reach["gripper_closing_onset_s"] == pytest.approx(6.0)
    assert reach["tcp_to_grasp_point_at_close_m"] == pytest.approx(0.01, rel=1e-9)
    assert reach["tcp_to_grasp_point_reach_rms_m"] == pytest.approx(0.13, rel=1e-9)
    assert reach["tcp_to_grasp_point_reach_max_m"] == pytest.approx(0.13, rel=1e-9)
    assert reach["tcp_to_grasp_point_while_closing_rms_m"] == pytest.approx(0.01, rel=1e-9)
    assert reach["tcp_belief_error_at_close_m"] == pytest.approx(0.002, rel=1e-6)
    assert reach["tcp_belief_error_reach_rms_m"] == pytest.approx(0.002, rel=1e-6)
    assert reach["tcp_to_grasp_point_estimated_at_close_m"] == 0.015
    assert reach["reach_null_reason"] is None
    assert REACH_WINDOW_S == 2.0  # the window above is [6.0 − 2.0, 6.0)


def test_a_gripper_that_never_closed_has_no_reach_figures_and_says_why():
    grasp, p_WT, p_WE, p_WE_estimated, seen = _reach_log()
    reach = reach_metrics(T, PHASES, np.zeros(len(T)), p_WE, p_WT, p_WE_estimated, seen)
    assert reach["tcp_to_grasp_point_at_close_m"] is None and reach["tcp_belief_error_reach_rms_m"] is None
    assert reach["reach_null_reason"] == "the gripper never started to close"


def test_the_lag_tolerant_correlation_finds_two_sinusoids_90_degrees_apart_and_not_noise():
    t = np.arange(0.0, 10.0, DT)
    f = 0.4  # Hz: four periods in the window, a bin of the (padded) periodogram
    p, q = np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)
    assert abs(np.corrcoef(p, q)[0, 1]) < 0.05  # the zero-lag measure misses the 90° coupling
    frequency = dominant_frequency(p, q, DT)
    assert frequency == pytest.approx(f, abs=1e-9)
    found = lag_tolerant_correlation(p, q, DT, frequency)
    # At a quarter period (0.625 s) the overlap holds 9.375 s of two equal sinusoids: ≈ 1.
    assert abs(found["correlation"]) > 0.99
    assert abs(found["lag_s"]) == pytest.approx(0.25 / f, abs=DT)
    # Independent white noise: each lag's correlation has σ = 1/√1000 ≈ 0.032; the largest
    # of the ≤ 2·(¼ period)/DT + 1 lags stays within a few σ.
    rng = np.random.default_rng(7)
    a, b = rng.standard_normal(len(t)), rng.standard_normal(len(t))
    noise = lag_tolerant_correlation(a, b, DT, dominant_frequency(a, b, DT))
    assert abs(noise["correlation"]) < 0.15
    assert lag_tolerant_correlation(a[:5], b[:5], DT, 0.4)["correlation"] is None  # too few samples
    assert lag_tolerant_correlation(a, b, DT, None)["correlation"] is None


def test_fig7_is_an_ablation_with_its_margin():
    mission = MissionScenario()
    ablated = without_cog_term(mission)
    assert has_cog_term(flown_scenario(mission.validate())) and not has_cog_term(flown_scenario(ablated))
    # Only the CoG term differs: the same seeds, sensors, supervisor, everything else.
    given, off = dataclasses.asdict(mission.validate()), dataclasses.asdict(ablated)
    for name in ("cog_stiffness_N_m", "cog_damping_N_s_m"):
        assert given["scenario"]["impedance"].pop(name) > 0 and off["scenario"]["impedance"].pop(name) == 0.0
    assert given == off
    assert mission.scenario.impedance.cog_stiffness_N_m > 0  # the mission given is left as it was

    def motion(ratio):
        return dict(
            cog_over_ee_y_std=ratio,
            cog_y_std_m=None if ratio is None else 0.01 * ratio,
            ee_y_std_m=0.01,
            min_norm_cog_over_ee_y=0.3,
        )

    held = fig7_check(motion(0.2), motion(0.3), cog_term=True)  # a third less: 1 − 0.2/0.3
    assert held["reproduced"] is True and held["null_reason"] is None
    assert held["this_run_measures"]["reduction"] == pytest.approx(1.0 / 3.0, rel=1e-12)
    # Below the margin: 0.287 against 0.295 is 2.7 % less, not the 20 % the check asks for.
    assert FIG7_MIN_REDUCTION == 0.2
    assert fig7_check(motion(0.287), motion(0.295), cog_term=True)["reproduced"] is False
    for ablation, cog_term, reason in (
        (None, True, "no ablation run"),
        (motion(0.3), False, "CoG term is off"),
        (dict(motion(0.3), interrupted=True), True, "stopped"),
        (motion(None), True, "too few"),
    ):
        check = fig7_check(motion(0.2), ablation, cog_term=cog_term)
        assert check["reproduced"] is None and reason in check["null_reason"]


def _synthetic_run(wall_enabled: bool):
    """A stand-in mission (diagram, logs, kinematics) for the paper checks: a level hover,
    the arm still but for a 0.4 Hz sway in the pull, torques with a 25 Hz ripple."""
    mission = MissionScenario()
    mission.mission.wall_from_mission = wall_enabled
    md = SimpleNamespace(flown=flown_scenario_mission(mission), log_periods={"arm_torque": 0.002})
    n = len(T)
    sway = 0.02 * np.sin(2 * np.pi * 0.4 * T)
    p_mE = np.column_stack([np.zeros(n), sway, np.full(n, 0.5)])
    kin = SimpleNamespace(R_Hm=np.eye(3), p_mE=p_mE, p_mCoG=p_mE * 0.25, cog_motion_per_ee_motion=lambda arm_state: 0.3)
    fuselage = np.zeros((n, 12))
    fuselage[:, 6], fuselage[:, 7] = 0.01 * np.sin(2 * np.pi * 0.4 * T), 0.01 * np.cos(2 * np.pi * 0.4 * T)
    t_tau = np.arange(0.0, 12.0, 0.002)
    tau = np.tile(np.linspace(1.0, 7.0, 7), (len(t_tau), 1)) + 0.1 * np.sin(2 * np.pi * 25.0 * t_tau)[:, None]
    tau[(t_tau >= 8.0) & (t_tau <= 10.0), 1] += 15.0  # the pull loads joint 2
    arm_state = np.zeros((n, 14))
    arm_state[:, 12] = np.gradient(sway, DT)  # joint 6 moves fastest
    logs = dict(
        time=T,
        fuselage_state=fuselage,
        fuselage_estimated=fuselage,
        arm_state=arm_state,
        arm_torque=tau,
        arm_torque_time=t_tau,
    )
    return md, logs, kin


def flown_scenario_mission(mission: MissionScenario) -> MissionScenario:
    flown = mission.validate()
    flown.scenario = flown_scenario(flown)
    return flown


def test_fig8_cannot_apply_with_the_wall_disabled_and_every_none_says_why():
    md, logs, kin = _synthetic_run(wall_enabled=False)
    assert not md.flown.scenario.impedance.wall.enabled
    wall = wall_metrics(md, logs, PHASES, kin)
    assert wall == dict(wall_enabled=False, wall_contact_time_s=0.0)
    checks = paper_checks(md, logs, PHASES, kin, wall)
    fig8 = checks["fig8_torques_load_and_vibrate_on_wall"]
    assert fig8["reproduced"] is None and "wall is disabled" in fig8["null_reason"]
    # The pull's load is still measured: joint 2, by the 15 N m added in the pull.
    assert fig8["this_run_measures"]["pull_load_change_Nm"][1] == pytest.approx(15.0, rel=1e-3)
    for name, check in checks.items():
        assert (check["reproduced"] is None) == (check["null_reason"] is not None), name
    assert checks["fig9_wrist_moves_most"]["reproduced"] is True
    # 6 s of grasp + pull: bins of 1/6 Hz, padded eightfold to 1/48 Hz.
    assert checks["fig10_rate_correlation_while_arm_moves"]["this_run_measures"][
        "coupling_frequency_hz"
    ] == pytest.approx(0.4, abs=1.0 / 48)
    # With the wall from the mission the same pull never meets it (the arm holds z_m): False, not None.
    md, logs, kin = _synthetic_run(wall_enabled=True)
    wall = wall_metrics(md, logs, PHASES, kin)
    assert wall["wall_enabled"] and wall["wall_contact_time_s"] == 0.0
    assert paper_checks(md, logs, PHASES, kin, wall)["fig8_torques_load_and_vibrate_on_wall"]["reproduced"] is False


def test_the_torque_vibration_filter_keeps_what_is_above_its_cutoff():
    """The zero-phase 4th-order Butterworth high-pass: a 40 Hz ripple passes (gain
    1/√(1 + (10/40)^8) ≈ 0.99998 per pass, squared by filtfilt), a 1 Hz swing is cut to
    (1/10)^8 of itself, the mean goes; away from the ends of the log."""
    t = np.arange(0.0, 4.0, 0.002)
    tau = 5.0 + 2.0 * np.sin(2 * np.pi * 1.0 * t) + 0.3 * np.sin(2 * np.pi * 40.0 * t)
    vibration = torque_vibration(tau[:, None], 0.002)[:, 0]
    inside = (t > 1.0) & (t < 3.0)
    np.testing.assert_allclose(vibration[inside], 0.3 * np.sin(2 * np.pi * 40.0 * t[inside]), atol=0.3 * 1e-3)
    assert VIBRATION_CUTOFF_HZ == 10.0
    assert torque_vibration(tau[:49, None], 0.002) is None  # under one period of the cutoff (50 samples)


def test_a_paper_check_over_runs_counts_the_runs_it_applied_to():
    summary = paper_check_fraction([True, True, False, None, True])
    assert summary == dict(
        applicable=4, reproduced=3, not_applicable=1, fraction=0.75, wilson95=list(wilson_interval(3, 4))
    )
    assert paper_check_fraction([None, None])["fraction"] is None
