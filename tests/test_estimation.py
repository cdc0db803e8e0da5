"""The navigation filter (INS/GPS error-state EKF) and the target tracker, measured against
the truth of a disturbed hover: errors, consistency (NEES), the GPS latency, and how
little the GPS position enters the tracked target."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from aerial_manip.core.config import load_scenario
from aerial_manip.core.frames import body_rates_series, rotation_WH, rotations_WH, so3_log
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.hover.navigation import NavigationHoverSetup
from aerial_manip.loops.hover.trim import trim_hover
from aerial_manip.physics.faults import FaultWindow
from aerial_manip.sensors.estimation import N_ERROR, NavigationFilter, NavigationFilterConfig, TargetTracker
from aerial_manip.sensors.realistic import (
    CameraPose,
    GpsConfig,
    GpsSensor,
    ImuConfig,
    ImuSensor,
    VisionConfig,
    VisionSensor,
)
from aerial_manip.studies.navigation import NeesStudyConfig, chi2_interval, navigation_consistency

# The camera under the nose, looking forward and 70° down (models/README.md §5.3).
X_HC = RigidTransform(RollPitchYaw(np.radians([-160.0, 0.0, -90.0])), [0.8, 0.0, -0.12])
# A world-fixed point ahead of and below the hover (m), in the camera's view.
P_WT = np.array([1.5, 0.0, -1.8])
P_WF = np.array([1.5, 0.0, -2.4])


def hover_with_estimators(
    duration_s, *, gps=GpsConfig(), gps_known_to_filter=None, seed=3, step_x_m=0.0, gps_faults=()
):
    """A disturbed hover (gust + the true controllers), with the IMU, GPS, vision, the
    navigation filter and the tracker watching it. Returns the logs (name -> (t, data))."""
    hover = make_hover_diagram(load_scenario(data="disturbance: {enabled: true}"))
    trim = trim_hover(hover)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("hover", hover.diagram)
    imu = builder.AddNamedSystem("imu", ImuSensor(seed=seed))
    gps_sensor = builder.AddNamedSystem("gps", GpsSensor(gps, seed=seed, faults=gps_faults))
    navigation = builder.AddNamedSystem(
        "navigation",
        NavigationFilter(imu=ImuConfig(), gps=gps_known_to_filter if gps_known_to_filter is not None else gps),
    )
    fuselage = plant.GetOutputPort("fuselage_state")
    for sensor in (imu, gps_sensor):
        builder.Connect(fuselage, sensor.GetInputPort("fuselage_state"))
    builder.Connect(plant.GetOutputPort("fuselage_acceleration"), imu.GetInputPort("fuselage_acceleration"))
    for name in ("attitude", "body_rates", "specific_force", "sample_time"):
        builder.Connect(imu.GetOutputPort(name), navigation.GetInputPort(f"imu_{name}"))
    for name in ("position", "velocity", "sample_time"):
        builder.Connect(gps_sensor.GetOutputPort(name), navigation.GetInputPort(f"gps_{name}"))
    camera = builder.AddNamedSystem("camera", CameraPose(X_HC))
    vision = builder.AddNamedSystem("vision", VisionSensor(VisionConfig(fov_half_angle_deg=45.0), seed=seed))
    tracker = builder.AddNamedSystem("tracker", TargetTracker(X_HC, vision=VisionConfig()))
    builder.Connect(fuselage, camera.GetInputPort("fuselage_state"))
    builder.Connect(camera.GetOutputPort("X_WC"), vision.GetInputPort("X_WC"))
    for name, value in (("p_WT", P_WT), ("p_WF", P_WF), ("enabled", [1.0])):
        builder.Connect(
            builder.AddSystem(ConstantVectorSource(np.asarray(value, float))).get_output_port(),
            vision.GetInputPort(name),
        )
    for name, port in (
        ("p_CT", "p_CT"),
        ("tracking", "tracking"),
        ("p_CF", "p_CF"),
        ("fixing_tracking", "fixing_tracking"),
        ("vision_sample_time", "sample_time"),
    ):
        builder.Connect(vision.GetOutputPort(port), tracker.GetInputPort(name))
    builder.Connect(navigation.GetOutputPort("fuselage_state"), tracker.GetInputPort("fuselage_state"))
    ports = dict(
        truth=fuselage,
        estimate=navigation.GetOutputPort("fuselage_state"),
        gyro=imu.GetOutputPort("body_rates"),
        ahrs=imu.GetOutputPort("attitude"),
        gps_position=gps_sensor.GetOutputPort("position"),
        p_HT=tracker.GetOutputPort("p_HT"),
        p_HF=tracker.GetOutputPort("p_HF"),
        valid=tracker.GetOutputPort("valid"),
        p_CT=vision.GetOutputPort("p_CT"),
        health=navigation.GetOutputPort("health"),
    )
    loggers = {name: LogVectorOutput(port, builder, 0.01) for name, port in ports.items()}
    loggers["covariance"] = LogVectorOutput(navigation.GetOutputPort("covariance"), builder, 0.1)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    hover_context = plant.GetMyMutableContextFromRoot(context)
    hover_context.SetContinuousState(trim.context.get_continuous_state_vector().CopyToVector())
    for i in range(hover.diagram.num_input_ports()):
        hover.diagram.get_input_port(i).FixValue(hover_context, hover.diagram.get_input_port(i).Eval(trim.context))
    target = hover.diagram.GetInputPort("position_target")
    target.FixValue(hover_context, target.Eval(trim.context) + [step_x_m, 0.0, 0.0])
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(duration_s)
    return {name: (log.FindLog(context).sample_times(), log.FindLog(context).data().T) for name, log in loggers.items()}


@pytest.fixture(scope="module")
def hover_logs():
    return hover_with_estimators(6.0)


# Under pytest-xdist (--dist loadgroup) the tests of hover_logs run on one worker: one 6 s hover.
HOVER_LOGS_GROUP = pytest.mark.xdist_group("estimation_hover_logs")


def _after(logs, name, t0=1.0):
    t, data = logs[name]
    return data[t >= t0]


def test_navigation_filter_ports_and_float_only():
    navigation = NavigationFilter()
    inputs = {
        navigation.get_input_port(i).get_name(): navigation.get_input_port(i).size()
        for i in range(navigation.num_input_ports())
    }
    assert inputs == dict(
        imu_attitude=3,
        imu_body_rates=3,
        imu_specific_force=3,
        imu_sample_time=1,
        gps_position=3,
        gps_velocity=3,
        gps_sample_time=1,
    )
    assert {
        navigation.get_output_port(i).get_name(): navigation.get_output_port(i).size()
        for i in range(navigation.num_output_ports())
    } == dict(fuselage_state=12, covariance=N_ERROR**2, biases=6, health=3)
    assert navigation.ToAutoDiffXdMaybe() is None


@HOVER_LOGS_GROUP
def test_navigation_filter_beats_its_sensors_in_a_disturbed_hover(hover_logs):
    truth, estimate = _after(hover_logs, "truth"), _after(hover_logs, "estimate")
    gps = GpsConfig()
    position = np.sqrt(np.mean(np.sum((estimate[:, 3:6] - truth[:, 3:6]) ** 2, axis=1)))
    velocity = np.sqrt(np.mean(np.sum((estimate[:, 9:12] - truth[:, 9:12]) ** 2, axis=1)))
    attitude = np.sqrt(
        np.mean(
            [
                so3_log(Re.T @ Rt) @ so3_log(Re.T @ Rt)
                for Re, Rt in zip(rotations_WH(estimate[:, 0:3]), rotations_WH(truth[:, 0:3]))
            ]
        )
    )
    rates = np.sqrt(np.mean(np.sum((body_rates_series(estimate) - body_rates_series(truth)) ** 2, axis=1)))
    gyro = np.sqrt(np.mean(np.sum((_after(hover_logs, "gyro") - body_rates_series(truth)) ** 2, axis=1)))
    # The raw GPS fixes and AHRS attitudes of the same run (their noise, their slow
    # correlated errors, their latency in a moving hover). The filter removes the white
    # part and the latency, not the slow part (a GPS error of 15 min, an AHRS error of
    # 30 s, over 5 s): it can only be better than its sensors, not by a factor.
    raw = np.sqrt(np.mean(np.sum((_after(hover_logs, "gps_position") - truth[:, 3:6]) ** 2, axis=1)))
    ahrs = np.sqrt(
        np.mean(
            [
                so3_log(Ra.T @ Rt) @ so3_log(Ra.T @ Rt)
                for Ra, Rt in zip(rotations_WH(_after(hover_logs, "ahrs")), rotations_WH(truth[:, 0:3]))
            ]
        )
    )
    assert position < raw, (position, raw)
    assert attitude < ahrs, (attitude, ahrs)
    # GPS velocity alone would give √3 σ (8.7 cm/s) per 3-D error.
    assert velocity < 0.5 * np.sqrt(3) * gps.velocity_noise_std_m_s, velocity
    # The gyro biases are estimated and removed, the rotor vibration notched (it is 2/3 of the
    # gyro's error here: 0.0073 of 0.0078 rad/s).
    assert rates < 0.5 * gyro, (rates, gyro)


def test_chi2_interval_is_the_two_sided_quantile_of_the_average():
    """Bar-Shalom's interval of the average NEES of N runs, [χ²_{Nn}(α/2), χ²_{Nn}(1 − α/2)]/N,
    against tabulated χ² quantiles (3 decimals: rtol 2e-4 holds them)."""
    np.testing.assert_allclose(chi2_interval(1, 9, 0.95), (2.700, 19.023), rtol=2e-4)
    np.testing.assert_allclose(chi2_interval(3, 9, 0.95), (14.573 / 3, 43.195 / 3), rtol=2e-4)
    np.testing.assert_allclose(chi2_interval(20, 3, 0.95), (40.482 / 20, 83.298 / 20), rtol=2e-4)
    np.testing.assert_allclose(chi2_interval(10, 3, 0.99), (13.787 / 10, 53.672 / 10), rtol=2e-4)


def test_navigation_filter_is_consistent_over_runs_and_the_white_tuning_is_not():
    """A cheap Monte-Carlo NEES (3 runs of 4 s; the full study: aerial-manip analyze nees):
    the time average of the run-averaged NEES of every block inside its χ² interval. The
    same filter fusing the AHRS's and the GPS's correlated errors as white noise of their
    σ (``correlated_errors: false``) is far outside on the attitude: the test can fail."""
    study = navigation_consistency(NeesStudyConfig(runs=3, duration_s=4.0))
    summary = study.summary()
    assert study.intervals["all"] == chi2_interval(3, 9, 0.95)
    assert len(study.time) == 31  # 1.0 to 4.0 s every 0.1 s
    for name, block in summary["blocks"].items():
        assert block["verdict"] == "consistent", (name, block)
    white = navigation_consistency(
        NeesStudyConfig(runs=2, duration_s=3.0),
        NavigationHoverSetup(estimator=NavigationFilterConfig(correlated_errors=False)),
    )
    attitude = white.summary()["blocks"]["attitude"]
    assert attitude["verdict"] == "optimistic" and attitude["time_average"] > 10 * attitude["interval"][1], attitude


def test_gps_latency_is_applied_at_the_fix_time():
    """A 0.2 s GPS latency during a 1.5 m step: applying each fix at its own sample time
    (the filter's history) keeps the position error small; a filter that takes the fixes
    as current is several times worse."""
    slow = GpsConfig(latency_s=0.2, position_gm_std_m=0.0)  # white: the latency's error alone
    right = hover_with_estimators(4.0, gps=slow, step_x_m=1.5)
    wrong = hover_with_estimators(
        4.0, gps=slow, gps_known_to_filter=dataclasses.replace(slow, latency_s=0.0), step_x_m=1.5
    )

    def error(logs):
        return np.sqrt(np.mean(np.sum((_after(logs, "estimate")[:, 3:6] - _after(logs, "truth")[:, 3:6]) ** 2, 1)))

    # Better than one fix's own noise (√3 σ = 3.5 cm) with the history; several times worse without.
    assert error(right) < np.sqrt(3) * slow.position_noise_std_m and error(wrong) > 3.0 * error(right), (
        error(right),
        error(wrong),
    )


def test_gps_outage_and_a_gps_jump_are_flagged_and_do_not_pull_the_estimate():
    """A GPS dropout over [1.5, 2.5) s: flagged stale from 0.35 s (latency + 3 periods) after
    the last fix to the first new one, the estimate propagated on the IMU meanwhile; a 3 m
    jump over [3.0, 3.4) s: every fix rejected by the χ² gate, the estimate not moved."""
    logs = hover_with_estimators(
        4.2, gps_faults=(FaultWindow("dropout", 1.5, 2.5, 0.0), FaultWindow("bias", 3.0, 3.4, 3.0))
    )
    t, health = logs["health"]
    stale = health[:, 1] > 0.5
    np.testing.assert_array_equal(stale, (t > 1.4 + 0.05 + 0.3 + 1e-6) & (t <= 2.55 + 1e-6))
    rejected = health[:, 2] > 0.5
    # Flagged from the second rejected fix in a row (taken at 3.1 s, out at 3.15 s).
    assert rejected[(t > 3.16) & (t < 3.4)].all() and not rejected[(t > 0.5) & (t < 3.1)].any()
    assert not rejected[t > 3.6].any()
    assert not health[:, 0].any()  # the IMU never stale
    error = np.linalg.norm(logs["estimate"][1][:, 3:6] - logs["truth"][1][:, 3:6], axis=1)
    assert error[t > 0.5].max() < 0.1, error.max()  # m: neither the outage nor the jump moves it


@HOVER_LOGS_GROUP
def test_tracker_follows_a_world_fixed_point_from_the_moving_helicopter(hover_logs):
    t, truth = hover_logs["truth"]
    frames = t >= 1.0
    valid = hover_logs["valid"][1][frames, 0] > 0.5
    assert valid.all()
    R = rotations_WH(truth[frames, 0:3])
    for name, point in (("p_HT", P_WT), ("p_HF", P_WF)):
        p_H_true = np.einsum("nji,nj->ni", R, point - truth[frames, 3:6])
        error = np.linalg.norm(hover_logs[name][1][frames] - p_H_true, axis=1)
        # Better than one frame's own position noise (√3 σ = 1.7 cm at 25 Hz) while the helicopter
        # moves decimetres in the gust. Measured 0.9–1.1 cm over seeds 3–5 (0.8–0.9 cm with the
        # earlier white AHRS and GPS: the navigation attitude's slow 0.3° error turns the
        # velocity that carries the points between frames).
        rms = np.sqrt(np.mean(error**2))
        assert rms < np.sqrt(3) * VisionConfig().position_noise_std_m, (name, rms)
    motion = np.linalg.norm(truth[frames, 3:6] - truth[frames, 3:6].mean(axis=0), axis=1).max()
    assert motion > 0.05


def test_tracker_barely_sees_the_gps_position_noise():
    """GPS position noise 10 times larger: the navigation position gets much worse, the
    tracked point (carried with the estimated rotation and velocity, never the position)
    hardly."""
    noisy = GpsConfig(position_noise_std_m=0.2)
    base, loud = hover_with_estimators(4.0, seed=5), hover_with_estimators(4.0, gps=noisy, seed=5)

    def errors(logs):
        t, truth = logs["truth"]
        frames = t >= 1.0
        R = rotations_WH(truth[frames, 0:3])
        p_H_true = np.einsum("nji,nj->ni", R, P_WT - truth[frames, 3:6])
        tracker = np.sqrt(np.mean(np.sum((logs["p_HT"][1][frames] - p_H_true) ** 2, axis=1)))
        position = np.sqrt(np.mean(np.sum((logs["estimate"][1][frames, 3:6] - truth[frames, 3:6]) ** 2, axis=1)))
        return tracker, position

    (tracker_base, position_base), (tracker_loud, position_loud) = errors(base), errors(loud)
    assert position_loud > 3.0 * position_base
    assert tracker_loud < 1.5 * tracker_base + 0.002, (tracker_base, tracker_loud)


def test_tracker_noise_free_frame_moves_an_exact_state_by_nothing():
    """A frame consistent with the truth leaves an exact state where it is: the carried
    frame is z' = p − R_WHᵀ b τ when the navigation velocity runs ahead of the true one by
    b (v_true = v̂ − b) over the latency τ; the wrong sign of that term moved it by 2 R_WHᵀ b τ."""
    tracker = TargetTracker(X_HC, vision=VisionConfig())
    b = np.array([0.4, -0.3, 0.2])  # m/s: large, so a sign error would move the point by cm
    tau = 0.08
    R_then, R_now = rotation_WH([0.05, -0.03, 0.2]), rotation_WH([0.02, 0.04, 0.25])
    p_WH_then, v_true = np.array([1.0, 2.0, 3.0]), np.array([0.5, -0.2, 0.1])
    p_WH_now = p_WH_then + v_true * tau
    d_then = np.array([7.0, -1.0, 0.5])  # the integral of v̂ at the exposure
    d_now = d_then + (v_true + b) * tau  # v̂ = v_true + b
    p_W = P_WT
    z_then = R_then.T @ (p_W - p_WH_then)  # the point in H at the exposure, exactly
    p_C = tracker._R_HC.T @ (z_then - tracker._p_HC)
    p_now = R_now.T @ (p_W - p_WH_now)
    x = np.r_[p_now, np.zeros(3), b]
    P = np.diag(np.r_[np.full(6, 1e-4), np.full(3, 1e-3)])
    status = np.zeros(6)
    status[2] = 1.0  # the grasp point has had its first frame
    poses = np.r_[0.0, R_then.ravel(), d_then][None, :]
    x_new, _ = tracker._fuse(0, x, P, status, poses, 0.0, p_C, R_now, d_now, tau)
    # Rotations and sums of metre-sized values: rounding holds ~1e-15 m.
    np.testing.assert_allclose(x_new, x, rtol=0, atol=1e-12)
    # A first frame starts at the same exact point.
    status[2] = 0.0
    x_first, _ = tracker._fuse(0, np.r_[np.zeros(6), b], P, status, poses, 0.0, p_C, R_now, d_now, tau)
    np.testing.assert_allclose(x_first[0:3], p_now, rtol=0, atol=1e-12)


def _filter_kernel_cases():
    """The navigation kernels' arguments at a random, moving state (seeded)."""
    from aerial_manip.sensors import nav_kernel

    rng = np.random.default_rng(11)
    nominal = np.r_[
        0.3, rng.normal(size=6), rotation_WH(rng.normal(scale=0.3, size=3)).ravel(), rng.normal(scale=1e-3, size=12)
    ]
    A = rng.normal(scale=0.05, size=(N_ERROR, N_ERROR))
    P = A @ A.T + 1e-6 * np.eye(N_ERROR)
    imu_0 = np.r_[rng.normal(scale=0.2, size=3), [0.3, -0.2, 9.9], rng.normal(scale=0.2, size=3)]
    imu_1 = imu_0 + rng.normal(scale=0.05, size=9)
    g, q3, gm = np.array([0.0, 0.0, -9.81]), np.full(3, 2e-5), np.array([30.0, 2.7e-5, 900.0, 3.2e-4])
    M, cos_angle = nav_kernel.attitude_prepare(nominal, imu_1[6:9])
    angle = float(np.arccos(np.float64(cos_angle)))
    coefficients = np.stack(
        [nav_kernel.notch_coefficients(104.7, 200.0, 5.0), nav_kernel.notch_coefficients(209.4, 200.0, 5.0)]
    )
    return [
        (nav_kernel.propagate, (nominal, P, imu_0, imu_1, 0.005, g, q3, q3, 1e-10, 1e-8, gm)),
        (nav_kernel.attitude_prepare, (nominal, imu_1[6:9].copy())),
        (nav_kernel.attitude_finish, (nominal, P, M, angle, imu_1[6:9].copy(), 1.4e-8, np.full(3, 1e-9))),
        (nav_kernel.gps_update, (nominal, P, nominal[1:4] + 0.01, nominal[4:7] - 0.02, 1e-4 * np.eye(6))),
        (nav_kernel.gps_nis, (nominal, P, nominal[1:4] + 0.01, nominal[4:7] - 0.02, 1e-4 * np.eye(6))),
        (nav_kernel.notch_apply, (coefficients, rng.normal(size=24), imu_1[0:6].copy(), False)),
    ]


@pytest.mark.parametrize("index", range(6))
def test_compiled_filter_kernels_equal_their_python_code(index):
    """Each kernel of the navigation filter compiled and as its Python code (``py_func``, on
    NumPy) gives the same numbers to the bit: the kernels are the NumPy arithmetic op for op
    (an in-place kernel is compared on what it writes)."""
    kernel, args = _filter_kernel_cases()[index]
    compiled_args = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    python_args = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    compiled, python = kernel(*compiled_args), kernel.py_func(*python_args)

    def parts(result):
        return () if result is None else result if isinstance(result, tuple) else (result,)

    assert len(parts(compiled)) == len(parts(python))
    for a, b in zip(parts(compiled), parts(python)):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(compiled_args, python_args):
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
