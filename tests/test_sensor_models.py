"""Realistic sensors: ports, timing (rate, exact latency), noise statistics, the F/T
low-pass, the vision field of view, seeded determinism, and config validation.

Timing is measured on a ramp input: with zero noise the output value tells when
its sample was taken, and a fixed-step integrator (step ``h = T/20``) makes the
logger see each output change at the first step after the update. The measured
lag ``t_change − t_sample`` therefore lies in ``[latency, latency + h]``.
"""

import copy
import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator, LogVectorOutput, Sine, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from aerial_manip.core.config import ConfigError
from aerial_manip.sensors.realistic import (
    VIBRATION_FIELDS,
    FtSensorConfig,
    GpsConfig,
    GpsSensor,
    ImuConfig,
    ImuSensor,
    JointSensorConfig,
    JointSensors,
    RealisticForceTorqueSensor,
    SensorsConfig,
    VisionConfig,
    VisionSensor,
    split_latency,
)

SUBSTEPS = 20  # integrator steps per sample period in the timing tests
N_STATS = 2500  # samples for the noise statistics (>= 2000)


def quiet(config):
    """A copy of ``config`` without noise, correlated error, drawn bias and vibration."""
    config = copy.deepcopy(config)
    for f in dataclasses.fields(config):
        if "noise_std" in f.name or "bias_std" in f.name or "gm_std" in f.name:
            setattr(config, f.name, 0.0)
        elif f.name.startswith("vibration_"):
            setattr(config, f.name, [0.0, 0.0, 0.0])
    return config


# Inputs that most tests do not care about: a fuselage at rest (the IMU then reads
# gravity) and the vision's second point where the first one defaults to.
DEFAULT_INPUTS = {"fuselage_acceleration": np.zeros(6), "p_WF": [0.0, 0.0, 2.0]}


def run(
    sensor,
    inputs: dict,
    t_final: float,
    *,
    ramp: tuple | None = None,
    max_step: float | None = None,
    log_period: float | None = None,
):
    """Simulates ``sensor`` with constant ``inputs`` (port name → value or a callable
    ``builder -> OutputPort``; DEFAULT_INPUTS for the sensor's ports not given) and
    optionally ``ramp = (port, x0, slope)`` (an Integrator). Returns {output port name:
    (times, data (N, size))}."""
    builder = DiagramBuilder()
    builder.AddNamedSystem("sensor", sensor)
    integrator = None
    ramped = {ramp[0]} if ramp is not None else set()
    inputs = {
        **{name: value for name, value in DEFAULT_INPUTS.items() if sensor.HasInputPort(name) and name not in ramped},
        **inputs,
    }
    for name, value in inputs.items():
        port = (
            value(builder)
            if callable(value)
            else builder.AddSystem(ConstantVectorSource(np.asarray(value, dtype=float))).get_output_port()
        )
        builder.Connect(port, sensor.GetInputPort(name))
    if ramp is not None:
        name, x0, slope = ramp
        integrator = builder.AddSystem(Integrator(len(x0)))
        integrator.set_default_integral_value(np.asarray(x0, dtype=float))
        rate = builder.AddSystem(ConstantVectorSource(np.asarray(slope, dtype=float)))
        builder.Connect(rate.get_output_port(), integrator.get_input_port())
        builder.Connect(integrator.get_output_port(), sensor.GetInputPort(name))
    loggers = {}
    for i in range(sensor.num_output_ports()):
        port = sensor.get_output_port(i)
        kwargs = {"publish_period": log_period} if log_period else {}
        loggers[port.get_name()] = LogVectorOutput(port, builder, **kwargs)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    if max_step is not None:
        ApplySimulatorConfig(
            SimulatorConfig(integration_scheme="runge_kutta2", max_step_size=max_step, use_error_control=False),
            simulator,
        )
    simulator.AdvanceTo(t_final)
    result = {}
    for name, logger in loggers.items():
        log = logger.FindLog(simulator.get_context())
        result[name] = (log.sample_times().copy(), log.data().T.copy())
    return result


def fuselage_state(rpy=(0, 0, 0), p=(0, 0, 0), w=(0, 0, 0), v=(0, 0, 0)):
    return np.concatenate([rpy, p, w, v]).astype(float)


def unit(n, i, scale=1.0):
    e = np.zeros(n)
    e[i] = scale
    return e


# ---------------------------------------------------------------------------------------------
# Contract
# ---------------------------------------------------------------------------------------------

CONTRACTS = [
    (
        ImuSensor,
        {"fuselage_state": 12, "fuselage_acceleration": 6},
        {"attitude": 3, "body_rates": 3, "specific_force": 3, "sample_time": 1},
    ),
    (GpsSensor, {"fuselage_state": 12}, {"position": 3, "velocity": 3, "sample_time": 1}),
    (RealisticForceTorqueSensor, {"wrench": 6}, {"wrench": 6, "sample_time": 1}),
    (JointSensors, {"arm_state": 14, "arm_torque": 7}, {"position": 7, "velocity": 7, "torque": 7, "sample_time": 1}),
    (
        VisionSensor,
        {"X_WC": 6, "p_WT": 3, "p_WF": 3, "enabled": 1},
        {"p_CT": 3, "tracking": 1, "p_CF": 3, "fixing_tracking": 1, "sample_time": 1},
    ),
]


@pytest.mark.parametrize("cls, inputs, outputs", CONTRACTS, ids=[c[0].__name__ for c in CONTRACTS])
def test_ports_and_scalar_types(cls, inputs, outputs):
    sensor = cls()
    assert {
        sensor.get_input_port(i).get_name(): sensor.get_input_port(i).size() for i in range(sensor.num_input_ports())
    } == inputs
    assert {
        sensor.get_output_port(i).get_name(): sensor.get_output_port(i).size() for i in range(sensor.num_output_ports())
    } == outputs
    context = sensor.CreateDefaultContext()
    assert context.num_continuous_states() == 0
    assert context.num_discrete_state_groups() > 0
    # Outputs are held discrete state: no direct feedthrough, no algebraic loops.
    assert not sensor.HasAnyDirectFeedthrough()
    # Float-only by design (simulation diagrams only).
    assert sensor.ToAutoDiffXdMaybe() is None


@pytest.mark.parametrize(
    "latency, period, expected",
    [
        (0.05, 0.1, (0, 0.05)),
        (0.08, 0.04, (2, 0.0)),
        (0.3, 0.1, (3, 0.0)),
        (0.0, 0.005, (0, 0.0)),
        (0.0123, 0.005, (2, 0.0023)),
        (0.13, 0.1, (1, 0.03)),
    ],
)
def test_split_latency(latency, period, expected):
    n, r = split_latency(latency, period)
    assert n == expected[0]
    np.testing.assert_allclose(r, expected[1], rtol=0, atol=1e-12)


def test_imu_body_rates_in_H_and_initial_sample():
    """Yaw 90°, w_WH_W = x_W: in H the rate is −y_H. Reported from t = 0 (buffer prefilled)."""
    state = fuselage_state(rpy=(0, 0, math.pi / 2), w=(1.0, 0, 0))
    logs = run(ImuSensor(quiet(ImuConfig())), {"fuselage_state": state}, 0.05)
    _, body_rates = logs["body_rates"]
    _, attitude = logs["attitude"]
    np.testing.assert_allclose(body_rates, np.tile([0.0, -1.0, 0.0], (len(body_rates), 1)), rtol=0, atol=1e-12)
    # Yaw through a rotation and back (trigonometric functions): a few eps of π/2.
    np.testing.assert_allclose(attitude[:, 2], math.pi / 2, rtol=0, atol=1e-13)


# ---------------------------------------------------------------------------------------------
# Rate and latency (ramp input, zero noise)
# ---------------------------------------------------------------------------------------------


def _arm_inputs(**override):
    inputs = {"arm_state": np.zeros(14), "arm_torque": np.zeros(7)}
    inputs.update(override)
    return inputs


def _vision_inputs(**override):
    inputs = {"X_WC": np.zeros(6), "p_WT": [0.0, 0.0, 2.0], "enabled": [1.0]}
    inputs.update(override)
    return inputs


# (id, sensor factory, constant inputs, ramp (port, x0, slope), output, component, t_final)
TIMING = [
    (
        "imu_attitude",
        lambda: ImuSensor(quiet(ImuConfig())),
        {},
        ("fuselage_state", np.zeros(12), unit(12, 0, 0.1)),
        "attitude",
        0,
        0.2,
    ),
    (
        "imu_body_rates",
        lambda: ImuSensor(quiet(ImuConfig())),
        {},
        ("fuselage_state", np.zeros(12), unit(12, 6, 0.5)),
        "body_rates",
        0,
        0.2,
    ),
    (
        "imu_zero_latency",
        lambda: ImuSensor(quiet(ImuConfig(latency_s=0.0))),
        {},
        ("fuselage_state", np.zeros(12), unit(12, 1, 0.1)),
        "attitude",
        1,
        0.1,
    ),
    (
        "gps_position",
        lambda: GpsSensor(quiet(GpsConfig())),
        {},
        ("fuselage_state", np.zeros(12), unit(12, 3, 2.0)),
        "position",
        0,
        1.5,
    ),
    (
        "gps_velocity",
        lambda: GpsSensor(quiet(GpsConfig())),
        {},
        ("fuselage_state", np.zeros(12), unit(12, 9, 2.0)),
        "velocity",
        0,
        1.5,
    ),
    (
        "gps_latency_0.13",
        lambda: GpsSensor(quiet(GpsConfig(latency_s=0.13))),
        {},
        ("fuselage_state", np.zeros(12), unit(12, 5, 1.0)),
        "position",
        2,
        1.5,
    ),
    (
        "joint_position",
        lambda: JointSensors(quiet(JointSensorConfig())),
        {"arm_torque": np.zeros(7)},
        ("arm_state", np.zeros(14), unit(14, 3, 1.0)),
        "position",
        3,
        0.05,
    ),
    (
        "joint_velocity",
        lambda: JointSensors(quiet(JointSensorConfig())),
        {"arm_torque": np.zeros(7)},
        ("arm_state", np.zeros(14), unit(14, 7, 1.0)),
        "velocity",
        0,
        0.05,
    ),
    (
        "joint_torque",
        lambda: JointSensors(quiet(JointSensorConfig())),
        {"arm_state": np.zeros(14)},
        ("arm_torque", np.zeros(7), unit(7, 6, 10.0)),
        "torque",
        6,
        0.05,
    ),
    (
        "vision",
        lambda: VisionSensor(quiet(VisionConfig())),
        {"X_WC": np.zeros(6), "enabled": [1.0]},
        ("p_WT", [0.0, 0.0, 2.0], [0.0, 0.0, 0.5]),
        "p_CT",
        2,
        0.6,
    ),
]


def _changes(times, values):
    """Log times at which ``values`` changes, and the new values."""
    changed = np.flatnonzero(np.diff(values) != 0.0) + 1
    return times[changed], values[changed]


@pytest.mark.parametrize("case", TIMING, ids=[c[0] for c in TIMING])
def test_rate_and_latency(case):
    _, factory, inputs, ramp, output, component, t_final = case
    sensor = factory()
    T, latency = sensor.period_s, sensor.latency_s
    h = T / SUBSTEPS
    times, data = run(sensor, inputs, t_final, ramp=ramp, max_step=h)[output]
    t_change, value = _changes(times, data[:, component])
    assert len(t_change) >= 8
    # (a) Update rate: one change per period, 1/rate_hz apart.
    np.testing.assert_allclose(np.diff(t_change), T, rtol=0, atol=1e-9)
    # (b) Latency: the value shown since t_change was sampled at t_sample = (value − x0)/slope.
    port, x0, slope = ramp
    index = int(np.flatnonzero(np.asarray(slope))[0])
    t_sample = (value - np.asarray(x0)[index]) / np.asarray(slope)[index]
    lag = t_change - t_sample
    assert np.all(lag >= latency - 1e-9), (lag.min(), latency)
    assert np.all(lag <= latency + h + 1e-9), (lag.max(), latency + h)
    # Sample instants on the grid k T.
    np.testing.assert_allclose(t_sample / T, np.round(t_sample / T), rtol=0, atol=1e-6)


def test_ft_rate_and_latency_through_low_pass():
    """On a ramp the matched-pole low-pass lags by T(1 − α)/α in steady state; the
    total lag is that plus the latency (to one integrator step)."""
    config = quiet(FtSensorConfig())
    sensor = RealisticForceTorqueSensor(config)
    T, latency, alpha = sensor.period_s, sensor.latency_s, sensor.filter_alpha
    h = T / SUBSTEPS
    slope = 100.0  # N/s on F_x
    times, data = run(sensor, {}, 0.12, ramp=("wrench", np.zeros(6), unit(6, 3, slope)), max_step=h)["wrench"]
    t_change, value = _changes(times, data[:, 3])
    np.testing.assert_allclose(np.diff(t_change), T, rtol=0, atol=1e-9)
    settled = t_change > 0.07  # (1 − α)^70 < 1e-9
    lag = t_change[settled] - value[settled] / slope
    filter_lag = T * (1.0 - alpha) / alpha
    assert np.all(lag >= latency + filter_lag - 1e-9)
    assert np.all(lag <= latency + filter_lag + h + 1e-9)


# ---------------------------------------------------------------------------------------------
# Noise statistics (constant input, one log per sample)
# ---------------------------------------------------------------------------------------------


def _samples(sensor, inputs, output):
    T = sensor.period_s
    times, data = run(sensor, inputs, (N_STATS + 1.5) * T, log_period=T)[output]
    samples = data[1 : N_STATS + 1]
    assert len(samples) == N_STATS
    assert len(np.unique(samples[:, 0])) == N_STATS  # one distinct draw per log
    return samples


def _check_statistics(samples, truth, std, bias):
    error = samples - np.asarray(truth)
    std = np.broadcast_to(np.asarray(std, dtype=float), error.shape[1:])
    bias = np.broadcast_to(np.asarray(bias, dtype=float), error.shape[1:])
    # (c) Sample std within ±10 % of the configured std; mean = bias within 4 σ/√N.
    np.testing.assert_allclose(error.std(axis=0, ddof=1), std, rtol=0.10, atol=0)
    assert np.all(np.abs(error.mean(axis=0) - bias) <= 4 * std / math.sqrt(len(samples)))


def test_imu_noise_and_bias():
    # The white parts alone (the correlated attitude error and the vibration: tests below).
    config = ImuConfig(angle_gm_std_rad=0.0, **{name: [0.0, 0.0, 0.0] for name in VIBRATION_FIELDS})
    sensor = ImuSensor(config, seed=7)
    state = fuselage_state(rpy=(0.1, -0.2, 0.3), w=(0.2, -0.1, 0.05))
    from pydrake.math import RollPitchYaw

    w_H = RollPitchYaw(state[0:3]).ToRotationMatrix().matrix().T @ state[6:9]
    _check_statistics(
        _samples(sensor, {"fuselage_state": state}, "attitude"), state[0:3], config.angle_noise_std_rad, 0.0
    )
    _check_statistics(
        _samples(ImuSensor(config, seed=7), {"fuselage_state": state}, "body_rates"),
        w_H,
        config.gyro_noise_std_rad_s,
        sensor.gyro_bias_rad_s,
    )
    # The drawn bias is of the configured size and reproducible; without a draw it is the given one.
    assert np.all(np.abs(sensor.gyro_bias_rad_s) <= 5 * config.gyro_bias_std_rad_s)
    np.testing.assert_array_equal(ImuSensor(config, seed=7).gyro_bias_rad_s, sensor.gyro_bias_rad_s)
    assert not np.array_equal(ImuSensor(config, seed=8).gyro_bias_rad_s, sensor.gyro_bias_rad_s)
    given = ImuConfig(gyro_bias_rad_s=[0.01, -0.02, 0.03], gyro_bias_std_rad_s=0.0)
    np.testing.assert_array_equal(ImuSensor(given, seed=3).gyro_bias_rad_s, [0.01, -0.02, 0.03])


def test_gps_noise():
    config = GpsConfig(position_gm_std_m=0.0)  # the white part alone
    state = fuselage_state(p=(10.0, -5.0, 30.0), v=(1.0, 0.5, -0.2))
    _check_statistics(
        _samples(GpsSensor(config, seed=1), {"fuselage_state": state}, "position"),
        state[3:6],
        config.position_noise_std_m,
        0.0,
    )
    _check_statistics(
        _samples(GpsSensor(config, seed=1), {"fuselage_state": state}, "velocity"),
        state[9:12],
        config.velocity_noise_std_m_s,
        0.0,
    )


def _gauss_markov_check(errors, std, phi, period_s):
    """Each column of ``errors`` (N, axes; zero mean by construction) a first-order
    Gauss–Markov process of stationary σ = ``std`` and φ = exp(−T/τ) per sample: the
    sample variance and the lag-1 autocorrelation (τ̂ = −T/ln φ̂) within 4 standard
    errors of their estimators for an AR(1) sample of this length, Var(σ̂²) =
    2σ⁴(1 + φ²)/((1 − φ²) N) and Var(φ̂) = (1 − φ²)/N (Bartlett)."""
    n = len(errors)
    tau = -period_s / math.log(phi)
    se_variance = math.sqrt(2.0 * (1.0 + phi**2) / ((1.0 - phi**2) * n)) * std**2
    se_phi = math.sqrt((1.0 - phi**2) / n)
    se_tau = period_s * se_phi / (phi * math.log(phi) ** 2)
    for x in errors.T:
        variance = float(np.mean(x**2))
        phi_hat = float(np.dot(x[:-1], x[1:]) / np.dot(x[:-1], x[:-1]))
        tau_hat = -period_s / math.log(phi_hat)
        assert abs(variance - std**2) <= 4 * se_variance, (variance, std**2, se_variance)
        assert abs(tau_hat - tau) <= 4 * se_tau, (tau_hat, tau, se_tau)


@pytest.mark.parametrize("output", ["attitude", "position"])
def test_correlated_errors_have_their_sigma_and_time_constant(output):
    """The AHRS attitude's and the GPS position's Gauss–Markov errors, alone (no white
    noise), from 20000 samples (2000 correlation times at τ = 10 samples of the IMU, 4000
    at τ = 5 of the GPS: the estimators' standard errors 2–3 %): σ and τ as configured."""
    if output == "attitude":
        std, tau = 0.005, 0.05
        sensor = ImuSensor(
            dataclasses.replace(quiet(ImuConfig()), angle_gm_std_rad=std, angle_gm_time_constant_s=tau), seed=3
        )
        truth = slice(0, 3)
    else:
        std, tau = 0.02, 0.5
        sensor = GpsSensor(
            dataclasses.replace(quiet(GpsConfig()), position_gm_std_m=std, position_gm_time_constant_s=tau), seed=3
        )
        truth = slice(3, 6)
    samples = 20000
    state = fuselage_state(rpy=(0.1, -0.2, 0.3), p=(10.0, -5.0, 30.0))
    T = sensor.period_s
    _, data = run(sensor, {"fuselage_state": state}, (samples + 1.5) * T, log_period=T)[output]
    errors = data[1 : samples + 1] - state[truth]
    assert len(np.unique(errors[:, 0])) == samples  # one output per log
    assert sensor.gauss_markov_phi == math.exp(-T / tau)
    _gauss_markov_check(errors, std, sensor.gauss_markov_phi, T)


def test_imu_rotor_vibration_is_its_two_harmonics_at_the_sample_times():
    """A quiet IMU at rest with only the vibration: the rates and specific force minus the
    truth are Σ_h A_h sin(h Ω t_s + φ_h) at each output's sample time t_s (an independent
    NumPy evaluation; the arguments reach ~150 rad, whose rounding holds 1e-13), at the
    rotor speed it was given."""
    config = dataclasses.replace(
        quiet(ImuConfig()),
        vibration_accel_1rev_m_s2=[0.5, 0.4, 0.3],
        vibration_accel_2rev_m_s2=[0.2, 0.3, 1.0],
        vibration_gyro_1rev_rad_s=[0.005, 0.004, 0.002],
        vibration_gyro_2rev_rad_s=[0.003, 0.006, 0.001],
    )
    sensor = ImuSensor(config, seed=4, rotor_speed_rad_s=90.0)
    logs = run(sensor, {"fuselage_state": fuselage_state()}, 0.8, log_period=sensor.period_s)
    t_s = logs["sample_time"][1][:, 0]
    phase = sensor.vibration_phase_rad
    amplitude = config.vibration_amplitudes()
    expected = sum(amplitude[h] * np.sin((h + 1) * 90.0 * t_s[:, None] + phase[h]) for h in range(2))
    measured = np.concatenate([logs["body_rates"][1], logs["specific_force"][1] - [0.0, 0.0, 9.81]], axis=1)
    np.testing.assert_allclose(measured, expected, rtol=0, atol=1e-13)
    assert np.ptp(t_s) > 0.7 and np.all(np.ptp(measured, axis=0) > 0.5 * amplitude.sum(axis=0))
    # Another seed, other phases; no vibration configured, none added.
    assert not np.array_equal(ImuSensor(config, seed=5).vibration_phase_rad, phase)
    assert not np.any(ImuSensor(quiet(ImuConfig())).vibration(0.37))


def test_ft_noise_and_bias():
    config = FtSensorConfig(force_bias_N=[1.0, -2.0, 0.5], torque_bias_N_m=[0.1, 0.0, -0.1])
    wrench = np.array([3.0, -1.0, 0.5, 20.0, -10.0, -156.96])
    std = [config.torque_noise_std_N_m] * 3 + [config.force_noise_std_N] * 3
    bias = config.torque_bias_N_m + config.force_bias_N
    _check_statistics(
        _samples(RealisticForceTorqueSensor(config, seed=2), {"wrench": wrench}, "wrench"), wrench, std, bias
    )


def test_joint_noise():
    config = JointSensorConfig()
    q_v = np.linspace(-1.0, 1.0, 14)
    tau = np.linspace(-20.0, 20.0, 7)
    inputs = {"arm_state": q_v, "arm_torque": tau}
    for output, truth, std in (
        ("position", q_v[:7], config.position_noise_std_rad),
        ("velocity", q_v[7:], config.velocity_noise_std_rad_s),
        ("torque", tau, config.torque_noise_std_N_m),
    ):
        _check_statistics(_samples(JointSensors(config, seed=4), inputs, output), truth, std, 0.0)


def test_vision_noise():
    d = 2.0
    inputs = _vision_inputs(p_WT=[0.0, 0.0, d])
    position_only = VisionConfig(orientation_noise_std_rad=0.0)
    _check_statistics(
        _samples(VisionSensor(position_only, seed=5), inputs, "p_CT"),
        [0.0, 0.0, d],
        position_only.position_noise_std_m,
        0.0,
    )
    # A camera orientation error σ_θ moves a target at distance d sideways by d σ_θ (1σ).
    orientation_only = VisionConfig(position_noise_std_m=0.0)
    samples = _samples(VisionSensor(orientation_only, seed=5), inputs, "p_CT")
    _check_statistics(samples[:, :2], [0.0, 0.0], d * orientation_only.orientation_noise_std_rad, 0.0)


# ---------------------------------------------------------------------------------------------
# F/T low-pass
# ---------------------------------------------------------------------------------------------


def test_ft_step_response_time_constant():
    config = quiet(FtSensorConfig())
    sensor = RealisticForceTorqueSensor(config)
    T = sensor.period_s
    step = PiecewisePolynomial.ZeroOrderHold([0.0, 0.0205, 1.0], np.outer(unit(6, 5), [0.0, 1.0, 1.0]))
    times, data = run(
        sensor, {"wrench": lambda b: b.AddSystem(TrajectorySource(step)).get_output_port()}, 0.1, log_period=T
    )["wrench"]
    y = data[:, 5]
    rising = (y > 0.0) & (y < 0.99)
    # log(1 − y) is a line of slope −1/τ over the samples of the step response.
    slope = np.polyfit(times[rising], np.log(1.0 - y[rising]), 1)[0]
    tau = 1.0 / (2.0 * math.pi * config.cutoff_hz)
    np.testing.assert_allclose(-1.0 / slope, tau, rtol=0.10)
    np.testing.assert_allclose(-1.0 / slope, tau, rtol=1e-9)  # matched pole: exact at the samples


@pytest.mark.parametrize("ratio, gain", [(1.0, 1.0 / math.sqrt(2.0)), (0.1, 1.0 / math.sqrt(1.01))])
def test_ft_frequency_response(ratio, gain):
    """|H| at the cutoff is −3 dB (±10 %); a decade below it the gain is ~1."""
    config = quiet(FtSensorConfig())
    sensor = RealisticForceTorqueSensor(config)
    T = sensor.period_s
    f = ratio * config.cutoff_hz
    omega = 2 * math.pi * f
    t_final = 0.1 + 10.0 / f
    times, data = run(
        sensor, {"wrench": lambda b: b.AddSystem(Sine(1.0, omega, 0.0, 6)).GetOutputPort("y0")}, t_final, log_period=T
    )["wrench"]
    keep = times > 0.1 + 5.0 / min(f, config.cutoff_hz)  # transients gone
    basis = np.column_stack([np.sin(omega * times[keep]), np.cos(omega * times[keep]), np.ones(keep.sum())])
    coefficients = np.linalg.lstsq(basis, data[keep, 0], rcond=None)[0]
    amplitude = math.hypot(coefficients[0], coefficients[1])
    np.testing.assert_allclose(amplitude, gain, rtol=0.10)
    np.testing.assert_allclose(amplitude, gain, rtol=0.01)


# ---------------------------------------------------------------------------------------------
# Vision: field of view, range, switch, hold
# ---------------------------------------------------------------------------------------------


def _off_axis(angle_deg, distance):
    a = math.radians(angle_deg)
    return [distance * math.sin(a), 0.0, distance * math.cos(a)]


@pytest.mark.parametrize(
    "p_WT, enabled, tracking",
    [
        (_off_axis(29.0, 3.0), 1.0, 1.0),
        (_off_axis(31.0, 3.0), 1.0, 0.0),  # outside the 30° cone
        ([0.0, 0.0, -3.0], 1.0, 0.0),  # behind the camera
        ([0.0, 0.0, 9.9], 1.0, 1.0),
        ([0.0, 0.0, 10.1], 1.0, 0.0),  # beyond max_range_m = 10
        ([0.0, 0.0, 3.0], 0.0, 0.0),  # switched off
    ],
    ids=["in_fov", "outside_fov", "behind", "in_range", "out_of_range", "disabled"],
)
def test_vision_fov_range_and_switch(p_WT, enabled, tracking):
    logs = run(VisionSensor(), _vision_inputs(p_WT=p_WT, enabled=[enabled]), 0.3)
    _, flag = logs["tracking"]
    assert flag[-1, 0] == tracking
    if tracking == 0.0:
        np.testing.assert_array_equal(flag[:, 0], 0.0)
        np.testing.assert_array_equal(logs["p_CT"][1], 0.0)  # nothing valid yet: zero held


def test_vision_camera_pose_frame():
    """A camera at p_WC rolled by −90° looks along +y_W: a target 3 m along +y_W is on its
    axis, p_CT = [0, 0, 3]; a target 3 m along +z_W is outside the view."""
    X_WC = [-math.pi / 2, 0.0, 0.0, 1.0, 2.0, 3.0]
    logs = run(VisionSensor(quiet(VisionConfig())), _vision_inputs(X_WC=X_WC, p_WT=[1.0, 5.0, 3.0]), 0.3)
    np.testing.assert_allclose(logs["p_CT"][1][-1], [0.0, 0.0, 3.0], rtol=0, atol=1e-12)
    assert logs["tracking"][1][-1, 0] == 1.0
    logs = run(VisionSensor(), _vision_inputs(X_WC=X_WC, p_WT=[1.0, 2.0, 6.0]), 0.3)
    assert logs["tracking"][1][-1, 0] == 0.0


def test_vision_switch_off_holds_last_measurement():
    """Switched off at 0.5 s: tracking drops one latency later (the switch travels with the
    frame), and p_CT keeps the last valid measurement."""
    config = VisionConfig()
    switch = PiecewisePolynomial.ZeroOrderHold([0.0, 0.5, 10.0], [[1.0, 0.0, 0.0]])
    logs = run(
        VisionSensor(config, seed=1),
        _vision_inputs(enabled=lambda b: b.AddSystem(TrajectorySource(switch)).get_output_port()),
        1.0,
        log_period=1.0 / config.rate_hz,
    )
    times, flag = logs["tracking"]
    _, p_CT = logs["p_CT"]
    # Logs at k T show the update at (k − 1) T; the last frame sampled on is t = 0.48 s.
    last_on = times[flag[:, 0] == 1.0].max()
    np.testing.assert_allclose(last_on, 0.48 + config.latency_s + 1.0 / config.rate_hz, rtol=0, atol=1e-9)
    off = times > last_on
    np.testing.assert_array_equal(p_CT[off], np.tile(p_CT[~off][-1], (off.sum(), 1)))


# ---------------------------------------------------------------------------------------------
# Seeded determinism
# ---------------------------------------------------------------------------------------------

SEEDED = [
    (ImuSensor, {"fuselage_state": fuselage_state(rpy=(0.1, 0.0, 0.0), w=(0.0, 0.2, 0.0))}),
    (GpsSensor, {"fuselage_state": fuselage_state(p=(1.0, 2.0, 3.0))}),
    (RealisticForceTorqueSensor, {"wrench": [0.0, 0.0, 0.0, 0.0, 0.0, -157.0]}),
    (JointSensors, _arm_inputs()),
    (VisionSensor, _vision_inputs()),
]


@pytest.mark.parametrize("cls, inputs", SEEDED, ids=[c[0].__name__ for c in SEEDED])
def test_same_seed_identical_different_seed_different(cls, inputs):
    def logs(seed):
        sensor = cls(seed=seed)
        return run(sensor, inputs, 50.0 * sensor.period_s)

    first, again, other = logs(11), logs(11), logs(12)
    for name in first:
        np.testing.assert_array_equal(first[name][0], again[name][0])
        np.testing.assert_array_equal(first[name][1], again[name][1])  # bit-identical
        if name not in ("tracking", "fixing_tracking", "sample_time"):  # noise-free outputs
            assert not np.array_equal(first[name][1], other[name][1])


def test_rerun_from_a_fresh_context_is_identical():
    builder = DiagramBuilder()
    sensor = builder.AddSystem(GpsSensor(seed=3))
    source = builder.AddSystem(ConstantVectorSource(fuselage_state(p=(1.0, 2.0, 3.0))))
    builder.Connect(source.get_output_port(), sensor.GetInputPort("fuselage_state"))
    diagram = builder.Build()

    def final_position():
        simulator = Simulator(diagram)
        simulator.AdvanceTo(2.0)
        return sensor.GetOutputPort("position").Eval(sensor.GetMyContextFromRoot(simulator.get_context()))

    np.testing.assert_array_equal(final_position(), final_position())


# ---------------------------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------------------------


def test_defaults_validate_and_load_from_yaml():
    assert SensorsConfig().validate() is not None
    loaded = yaml_load_typed(
        schema=SensorsConfig,
        data="seed: 3\ngps: {rate_hz: 5.0}\nimu: {gyro_bias_rad_s: [0.1, 0.0, 0.0]}\n",
        defaults=SensorsConfig(),
    )
    assert loaded.seed == 3 and loaded.gps.rate_hz == 5.0 and loaded.gps.latency_s == GpsConfig().latency_s
    assert loaded.imu.gyro_bias_rad_s == [0.1, 0.0, 0.0]
    loaded.validate()


@pytest.mark.parametrize(
    "config, message",
    [
        (SensorsConfig(gps=GpsConfig(rate_hz=-1)), r"sensors\.gps\.rate_hz: must be finite and > 0, got -1"),
        (SensorsConfig(imu=ImuConfig(rate_hz=math.inf)), r"sensors\.imu\.rate_hz: must be finite"),
        (SensorsConfig(imu=ImuConfig(latency_s=-0.001)), r"sensors\.imu\.latency_s: must be finite and >= 0"),
        (SensorsConfig(vision=VisionConfig(latency_s=-1.0)), r"sensors\.vision\.latency_s"),
        (SensorsConfig(imu=ImuConfig(angle_noise_std_rad=-0.1)), r"sensors\.imu\.angle_noise_std_rad"),
        (SensorsConfig(imu=ImuConfig(gyro_bias_std_rad_s=-0.1)), r"sensors\.imu\.gyro_bias_std_rad_s"),
        (SensorsConfig(imu=ImuConfig(gyro_bias_rad_s=[0.0, 0.0])), r"sensors\.imu\.gyro_bias_rad_s: expected 3"),
        (SensorsConfig(gps=GpsConfig(velocity_noise_std_m_s=-1.0)), r"sensors\.gps\.velocity_noise_std_m_s"),
        (SensorsConfig(ft=FtSensorConfig(force_noise_std_N=-0.1)), r"sensors\.ft\.force_noise_std_N"),
        (SensorsConfig(ft=FtSensorConfig(cutoff_hz=0.0)), r"sensors\.ft\.cutoff_hz: must be finite and > 0"),
        (SensorsConfig(ft=FtSensorConfig(cutoff_hz=600.0)), r"sensors\.ft\.cutoff_hz: must be below the Nyquist"),
        (SensorsConfig(joints=JointSensorConfig(torque_noise_std_N_m=-1.0)), r"sensors\.joints\.torque_noise_std_N_m"),
        (
            SensorsConfig(vision=VisionConfig(fov_half_angle_deg=0.0)),
            r"sensors\.vision\.fov_half_angle_deg: must be in \(0, 90\]",
        ),
        (SensorsConfig(vision=VisionConfig(fov_half_angle_deg=90.5)), r"sensors\.vision\.fov_half_angle_deg"),
        (SensorsConfig(vision=VisionConfig(fov_half_angle_deg=math.nan)), r"sensors\.vision\.fov_half_angle_deg"),
        (SensorsConfig(vision=VisionConfig(max_range_m=0.0)), r"sensors\.vision\.max_range_m"),
        (SensorsConfig(vision=VisionConfig(position_noise_std_m=-0.01)), r"sensors\.vision\.position_noise_std_m"),
        (SensorsConfig(seed=-1), r"sensors\.seed: must be an integer >= 0"),
        (SensorsConfig(seed=1.5), r"sensors\.seed: must be an integer >= 0"),
    ],
)
def test_bad_configs_rejected_naming_the_field(config, message):
    with pytest.raises(ConfigError, match=message):
        config.validate()


def test_fov_of_90_degrees_is_allowed():
    VisionConfig(fov_half_angle_deg=90.0).validate()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: ImuSensor(ImuConfig(rate_hz=0.0)), r"sensors\.imu\.rate_hz"),
        (lambda: GpsSensor(GpsConfig(latency_s=-0.1)), r"sensors\.gps\.latency_s"),
        (lambda: RealisticForceTorqueSensor(FtSensorConfig(torque_noise_std_N_m=-1.0)), r"sensors\.ft\.torque"),
        (lambda: JointSensors(JointSensorConfig(rate_hz=-5.0)), r"sensors\.joints\.rate_hz"),
        (lambda: VisionSensor(VisionConfig(fov_half_angle_deg=120.0)), r"sensors\.vision\.fov_half_angle_deg"),
        (lambda: GpsSensor(seed=-2), r"seed: must be an integer >= 0"),
    ],
)
def test_constructors_validate(make, message):
    with pytest.raises(ConfigError, match=message):
        make()


# ---------------------------------------------------------------------------------------------
# Sample times, the accelerometer, the vision's second point
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cls, inputs", SEEDED, ids=[c[0].__name__ for c in SEEDED])
def test_sample_time_says_when_the_held_sample_was_taken(cls, inputs):
    sensor = cls(seed=1)
    T, latency = sensor.period_s, sensor.latency_s
    times, stamps = run(sensor, inputs, 30.5 * T, max_step=T / SUBSTEPS)["sample_time"]
    stamps = stamps[:, 0]
    phase = (times - latency) / T
    # Exactly at an update the logger may see either side of it: leave those instants out.
    later = (times > latency + T) & (np.abs(phase - np.round(phase)) > 1e-6)
    # The output held at time t is the sample taken at the last k T with k T + latency < t.
    expected = np.floor(phase[later]) * T
    np.testing.assert_allclose(stamps[later], expected, rtol=0, atol=1e-9)
    assert np.all(stamps[~later] <= times[~later])


def test_accelerometer_reads_specific_force_in_H():
    """Level at rest: +g along z_H; rolled 90° about x: gravity along y_H; an upward
    acceleration adds to it; a forward acceleration in W shows up along x_H at yaw 0."""
    g = 9.81
    cases = [
        (fuselage_state(), np.zeros(6), [0.0, 0.0, g]),
        (fuselage_state(rpy=(math.pi / 2, 0.0, 0.0)), np.zeros(6), [0.0, g, 0.0]),
        (fuselage_state(), np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 2.0], [0.0, 0.0, g + 2.0]),
        (fuselage_state(rpy=(0.0, 0.0, math.pi / 2)), np.r_[0.0, 0.0, 0.0, 1.5, 0.0, 0.0], [0.0, -1.5, g]),
    ]
    for state, acceleration, expected in cases:
        logs = run(
            ImuSensor(quiet(ImuConfig())), {"fuselage_state": state, "fuselage_acceleration": acceleration}, 0.05
        )
        np.testing.assert_allclose(logs["specific_force"][1][-1], expected, rtol=0, atol=1e-12)


def test_accelerometer_noise_and_seeded_bias():
    config = ImuConfig(**{name: [0.0, 0.0, 0.0] for name in VIBRATION_FIELDS})  # the noise alone
    sensor = ImuSensor(config, seed=7)
    bias = sensor.accel_bias_m_s2
    assert np.all(np.abs(bias) < 5 * config.accel_bias_std_m_s2) and np.any(bias != 0.0)
    _check_statistics(
        _samples(ImuSensor(config, seed=7), {"fuselage_state": fuselage_state()}, "specific_force"),
        [0.0, 0.0, 9.81],
        config.accel_noise_std_m_s2,
        bias,
    )
    np.testing.assert_array_equal(ImuSensor(config, seed=7).accel_bias_m_s2, bias)
    assert not np.array_equal(ImuSensor(config, seed=8).accel_bias_m_s2, bias)
    # The accelerometer has its own noise stream: the gyro's noise does not depend on it.
    quiet_accel = dataclasses.replace(config, accel_noise_std_m_s2=0.0, accel_bias_std_m_s2=0.0)
    state = {"fuselage_state": fuselage_state(w=(0.0, 0.2, 0.0))}
    np.testing.assert_array_equal(
        run(ImuSensor(config, seed=3), state, 0.1)["body_rates"][1],
        run(ImuSensor(quiet_accel, seed=3), state, 0.1)["body_rates"][1],
    )


def test_vision_second_point_shares_the_frames_orientation_error():
    """p_CF is measured like p_CT, with the same camera-orientation error in a frame and
    its own position noise; each point has its own field-of-view check."""
    orientation_only = VisionConfig(position_noise_std_m=0.0)
    inputs = _vision_inputs(p_WT=[0.0, 0.0, 2.0], p_WF=[0.0, 0.0, 2.0])
    logs = run(VisionSensor(orientation_only, seed=2), inputs, 0.5)
    np.testing.assert_allclose(logs["p_CF"][1], logs["p_CT"][1], rtol=0, atol=1e-15)
    logs = run(VisionSensor(VisionConfig(), seed=2), inputs, 0.5)
    assert not np.array_equal(logs["p_CF"][1][-1], logs["p_CT"][1][-1])
    outside = run(VisionSensor(), _vision_inputs(p_WF=[3.0, 0.0, 1.0]), 0.3)  # 72° off the axis
    assert outside["tracking"][1][-1, 0] == 1.0 and outside["fixing_tracking"][1][-1, 0] == 0.0


@pytest.mark.parametrize(
    "cls, inputs",
    [case for case in SEEDED if case[0] in (ImuSensor, RealisticForceTorqueSensor, JointSensors)],
    ids=lambda value: value.__name__ if isinstance(value, type) else "",
)
def test_compiled_plain_sample_equals_the_python_path(cls, inputs):
    """A sensor without faults samples in one compiled kernel; with a fault window (here
    one that opens only after the run) it takes the Python path. Both give the same
    outputs, to the bit: the kernel is the Python arithmetic op for op."""
    from aerial_manip.physics.faults import FaultWindow

    plain = cls(seed=5)
    python_path = cls(seed=5, faults=(FaultWindow("bias", 1e3, 2e3, 1.0),))
    t_final = 50.0 * plain.period_s
    first, second = run(plain, inputs, t_final), run(python_path, inputs, t_final)
    for name in first:
        np.testing.assert_array_equal(first[name][1], second[name][1], err_msg=name)
