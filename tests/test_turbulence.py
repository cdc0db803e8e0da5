"""Dryden turbulence and the wind loads: configuration, contract, statistics and spectra of
the generated wind against MIL-F-8785C, loads at hand-computed points, the rotor
derivatives against a numerical blade-element solution, scalar conversion."""

import dataclasses

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.signal
from conftest import assert_matrix_close, scenario_for
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.symbolic import Expression, Variable
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from aerial_manip.core.config import ROTOR_BLADES, ConfigError, RotorConfig, TurbulenceConfig, load_scenario
from aerial_manip.core.frames import skew
from aerial_manip.loops.hover.diagram import make_hover_diagram
from aerial_manip.loops.mission.diagram import make_mission_diagram
from aerial_manip.loops.mission.scenario import MissionScenario
from aerial_manip.physics import turbulence as tb
from aerial_manip.physics.plant import add_aerial_manipulator
from aerial_manip.physics.rotor import RotorDynamics, rotor_layout
from aerial_manip.report.diagrams import make_plant_diagram

RHO = 1.225
HOVER_LIFT_N = 120.0 * 9.81


def _config(**overrides) -> TurbulenceConfig:
    return dataclasses.replace(TurbulenceConfig(enabled=True), **overrides)


# ---------------------------------------------------------------------------------------
# Configuration


def test_scenario_holds_a_disabled_turbulence_section():
    turbulence = load_scenario(data="").turbulence
    assert turbulence == TurbulenceConfig()
    assert turbulence.enabled is False
    overlay = load_scenario(
        data="turbulence: {enabled: true, flettner: {fuselage_drag_area_m2: [0.5, 1.2, 1.0]}}"
    ).turbulence
    # A nested overlay keeps the Flettner's own defaults for the keys it does not name.
    assert overlay.flettner.fuselage_drag_area_m2 == [0.5, 1.2, 1.0]
    assert (
        overlay.flettner.fuselage_centre_of_pressure_H_m == TurbulenceConfig().flettner.fuselage_centre_of_pressure_H_m
    )


@pytest.mark.parametrize(
    "text, match",
    [
        ("turbulence: {intensity: storm}", r"turbulence\.intensity: unknown intensity 'storm'"),
        ("turbulence: {wind_speed_at_20ft_m_s: -1.0}", r"turbulence\.wind_speed_at_20ft_m_s: must be finite and >= 0"),
        ("turbulence: {altitude_m: 2.0}", r"turbulence\.altitude_m: must be in \[3\.048, 304\.8\]"),
        ("turbulence: {altitude_m: 400.0}", r"turbulence\.altitude_m: must be in"),
        # W20 = 0.4 m/s gives 0.4 · 1.1012 = 0.4405 m/s at 10 m, below the 0.5 m/s convection floor.
        (
            "turbulence: {wind_speed_at_20ft_m_s: 0.4}",
            r"turbulence\.wind_speed_at_20ft_m_s: gives a mean wind of 0\.4405",
        ),
        (
            "turbulence: {mean_wind_direction_W: [0.0, 0.0, 0.0]}",
            r"turbulence\.mean_wind_direction_W: must be a horizontal direction",
        ),
        (
            "turbulence: {mean_wind_direction_W: [3.0, 0.0, 0.5]}",
            r"turbulence\.mean_wind_direction_W: must be horizontal",
        ),
        ("turbulence: {mean_wind_direction_W: [3.0, 0.0]}", r"turbulence\.mean_wind_direction_W: expected 3 values"),
        (
            "turbulence: {main_tail: {wake_fraction: [1.2, 0.5, 0.5]}}",
            r"turbulence\.main_tail\.wake_fraction\[0\]: must be at most 1",
        ),
        (
            "turbulence: {flettner: {wake_centre_of_pressure_H_m: [0, 0, 3, 0, 0, 0, 0, 0, 0]}}",
            r"turbulence\.flettner\.wake_centre_of_pressure_H_m: ",
        ),
        ("turbulence: {start_s: -1.0}", r"turbulence\.start_s: must be finite and >= 0"),
        ("turbulence: {ramp_s: 0.0}", r"turbulence\.ramp_s: must be finite and > 0"),
        ("turbulence: {seed: -3}", r"turbulence\.seed: must be an integer >= 0"),
        ("turbulence: {seed: 1.5}", r"turbulence\.seed: expected an integer"),
        ("turbulence: {sample_rate_hz: 0.0}", r"turbulence\.sample_rate_hz: must be finite and > 0"),
        ("turbulence: {record_s: 10000000.0}", r"turbulence\.record_s: .* samples; allowed 2 to 2e7"),
        (
            "turbulence: {main_tail: {fuselage_drag_area_m2: [0.4, -1.0, 0.8]}}",
            r"turbulence\.main_tail\.fuselage_drag_area_m2\[1\]: must be finite and >= 0",
        ),
        (
            "turbulence: {flettner: {fuselage_centre_of_pressure_H_m: [0, 0, 0]}}",
            r"turbulence\.flettner\.fuselage_centre_of_pressure_H_m: expected 9 values",
        ),
        # The blade data live in one place, the rotor's (config.ROTOR_BLADES).
        ("turbulence: {main_tail: {blades: {chord_m: 0.1}}}", r"turbulence\.main_tail\.blades: unknown key"),
    ],
)
def test_bad_turbulence_values_are_rejected_naming_the_field(text, match):
    with pytest.raises(ConfigError, match=match):
        load_scenario(data=text)


def test_scales_follow_mil_f_8785c_low_altitude():
    # Hand computation at h = 10 m = 32.808 ft, light (W20 = 15 kt = 7.7167 m/s):
    # 0.177 + 0.000823 × 32.808 = 0.20400; L_u = 32.808 / 0.20400^1.2 = 221.0 ft = 67.37 m;
    # σ_w = 0.77167 m/s; σ_u = σ_w / 0.20400^0.4 = 1.4574 m/s.
    # The convection speed is the mean wind there from the same W20 (MIL-F-8785C's profile,
    # z0 = 0.15 ft): 7.7167 ln(32.808/0.15)/ln(20/0.15) = 7.7167 · 5.3878/4.8929 = 8.497 m/s.
    scales = tb.dryden_scales(_config())
    np.testing.assert_allclose(scales.length_m, [67.37, 67.37, 10.0], rtol=2e-4)
    np.testing.assert_allclose(scales.sigma_m_s, [1.4574, 1.4574, 0.77167], rtol=1e-4)
    np.testing.assert_allclose(scales.convection_speed_m_s, 8.497, rtol=1e-4)
    np.testing.assert_allclose(_config().mean_wind_W_m_s(), [-8.497, 0.0, 0.0], rtol=1e-4)
    # σ_u/V = 0.17, τ_u = L_u/V = 7.9 s (the reviewer's 3 m/s mean gave 0.49 and 22 s).
    np.testing.assert_allclose(scales.time_constants_s()[0], 67.37 / 8.497, rtol=3e-4)
    # At 20 ft the mean wind is W20 itself.
    at_20_ft = _config(altitude_m=20 * 0.3048, mean_wind_direction_W=[0.0, 2.0, 0.0])
    np.testing.assert_allclose(at_20_ft.mean_wind_W_m_s(), [0.0, 15 * 1852 / 3600, 0.0], rtol=1e-12)
    # At 1000 ft the three scales meet: L = 1000 ft, σ_u = σ_w; severe: σ_w = 4.5 kt.
    top = tb.dryden_scales(_config(altitude_m=304.8, intensity="severe"))
    np.testing.assert_allclose(top.length_m, [304.8] * 3, rtol=1e-12)
    np.testing.assert_allclose(top.sigma_m_s, [4.5 * 1852 / 3600] * 3, rtol=1e-12)
    # The numeric W20 replaces the intensity's.
    assert tb.dryden_scales(_config(wind_speed_at_20ft_m_s=10.0)).sigma_m_s[2] == pytest.approx(1.0, rel=1e-12)


# ---------------------------------------------------------------------------------------
# The shaping filters and their exact sampling


@pytest.mark.parametrize("axis", tb.AXES)
def test_filters_have_the_dryden_variance_and_spectrum(axis):
    sigma, tau = 1.3, 2.0
    A, B, C = tb.dryden_state_space(axis, sigma, tau)
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    np.testing.assert_allclose((C @ P @ C.T)[0, 0], sigma**2, rtol=1e-12)
    # One-sided G(f) = 2 |H(j 2π f)|² for unit-intensity noise; and ∫ G df = σ².
    f = np.logspace(-3, 2, 11)
    H = np.array([(C @ np.linalg.solve(2j * np.pi * x * np.eye(len(A)) - A, B))[0, 0] for x in f])
    np.testing.assert_allclose(2 * np.abs(H) ** 2, tb.dryden_psd(axis, f, sigma, tau), rtol=1e-10)
    total, _ = scipy.integrate.quad(lambda x: tb.dryden_psd(axis, x, sigma, tau), 0, np.inf, limit=200)
    np.testing.assert_allclose(total, sigma**2, rtol=1e-8)


@pytest.mark.parametrize("axis", tb.AXES)
def test_van_loan_discretisation_keeps_the_stationary_covariance(axis):
    # For a stationary process P = Φ P Φᵀ + Q_d: the sampled state keeps the covariance P
    # at any step, here from Δ ≪ τ to Δ > τ.
    A, B, _ = tb.dryden_state_space(axis, 1.0, 2.0)
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    for dt in (1e-3, 0.1, 5.0):
        Phi, Qd = tb.exact_discretisation(A, B, dt)
        # Relative to the norm: P's off-diagonal is zero in exact arithmetic and comes out at
        # ~1e-14 (a few dozen eps of ‖P‖ = 2, from expm's scaling and squaring at Δ = 5 s),
        # which an entry-wise atol of 1e-14 held on one CPU and not on another. 1e-12 of the
        # norm is ~100× what rounding leaves here; a wrong Φ or Q_d is off by O(1).
        assert_matrix_close(Phi, scipy.linalg.expm(A * dt), rtol=1e-12)
        assert_matrix_close(Phi @ P @ Phi.T + Qd, P, rtol=1e-12)


@pytest.mark.parametrize("axis", tb.AXES)
def test_sampling_filter_equals_the_plain_recursion(axis):
    sigma, tau, dt, count = 1.3, 2.0, 0.1, 200
    y = tb.sample_dryden(axis, sigma, tau, dt, count, np.random.default_rng(7))
    A, B, C = tb.dryden_state_space(axis, sigma, tau)
    Phi, Qd = tb.exact_discretisation(A, B, dt)
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    rng = np.random.default_rng(7)
    x = tb._sqrt_psd(P) @ rng.standard_normal(A.shape[0])
    steps = rng.standard_normal((count - 1, A.shape[0])) @ tb._sqrt_psd(Qd).T
    expected = [C[0] @ x]
    for q in steps:
        x = Phi @ x + q
        expected.append(C[0] @ x)
    np.testing.assert_allclose(y, expected, rtol=1e-9, atol=1e-12)


def _sigma_standard_error(axis, sigma, tau, dt, count):
    """Standard error of the sample σ of ``count`` correlated Gaussian samples: for large N,
    Var(σ̂²) = (2σ⁴/N) Σ_k ρ_k², so SE(σ̂)/σ = √(Σ_k ρ_k² / (2N)), ρ_k = C Φ^k P Cᵀ / σ²."""
    A, B, C = tb.dryden_state_space(axis, sigma, tau)
    Phi, _ = tb.exact_discretisation(A, B, dt)
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    lags = int(min(count, 40 * tau / dt + 50))
    rho, x = np.empty(lags), P @ C.T
    for k in range(lags):
        rho[k] = (C @ x)[0, 0] / sigma**2
        x = Phi @ x
    return np.sqrt((1.0 + 2.0 * np.sum(rho[1:] ** 2)) / (2.0 * count))


@pytest.mark.parametrize(
    "sample_rate_hz, record_s",
    [
        (2.0, 50000.0),  # Δ = 0.5 s ≪ τ_u = 22 s, Δ = τ_w / 7
        (0.2, 400000.0),  # Δ = 5 s > τ_w = 3.3 s: only an exact discretisation keeps σ here
    ],
)
def test_record_standard_deviations_match_the_spec(sample_rate_hz, record_s):
    # The default case (10 m, light, 3 m/s). Tolerance: 4 standard errors of the sample σ
    # for this record (SE u, v, w: 1.5, 1.2, 0.46 % at 2 Hz; 0.53, 0.43, 0.25 % at 0.2 Hz;
    # for u about √(τ_u / 2T); 200 seeds at 0.5 Hz, 20 000 s gave a scatter within 10 % of
    # the formula). Forward-Euler sampling would give σ_w × 1.07 at 2 Hz and × 4.1 at 0.2 Hz.
    config = _config(sample_rate_hz=sample_rate_hz, record_s=record_s, seed=3)
    record = tb.generate_record(config)
    scales, taus = record.scales, record.scales.time_constants_s()
    for i, axis in enumerate(tb.AXES):
        se = _sigma_standard_error(axis, scales.sigma_m_s[i], taus[i], record.sample_period_s, len(record.turbulence_D))
        assert se < 0.04
        np.testing.assert_allclose(np.std(record.turbulence_D[:, i]), scales.sigma_m_s[i], rtol=4 * se)
    # In W: u along the mean wind (−x_W), w up, v = w × u (−y_W); the turbulence has zero mean.
    np.testing.assert_allclose(record.R_WD, [[-1, 0, 0], [0, -1, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(record.turbulence_W, record.turbulence_D @ record.R_WD.T, atol=1e-15)


def _band_average(f, G, edges):
    centres, means = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (f >= lo) & (f < hi)
        if inside.any():
            centres.append(np.exp(np.mean(np.log(f[inside]))))
            means.append(G[inside].mean())
    return np.array(centres), np.array(means)


@pytest.mark.parametrize(
    "axes, sample_rate_hz, record_s",
    [
        ((0, 1), 10.0, 40000.0),  # u, v: τ = 6.7 s, f_b = 0.024 Hz; the record is 5900 τ
        ((2,), 50.0, 8000.0),  # w: τ = 1.0 s, f_b = 0.16 Hz; the record is 8000 τ
    ],
)
def test_welch_spectra_match_the_dryden_spectra(axes, sample_rate_hz, record_s):
    """Welch PSD (Hann, 8192-sample segments, 50 % overlap: 96 segments for u, v, 96 for w)
    of a 10 m/s wind at 10 m, light.

    Checked per axis, against the analytic G(f) of dryden_psd:
    * fit of G's shape to the log of 10-per-decade band averages from f_b/10 to 30 f_b: the
      fitted σ within 4 % and the fitted τ = L/V (the break frequency V/(2πL)) within 8 %;
    * plateau: the mean ratio estimate/analytic over the bins below f_b/3 within 30 %;
    * slope over [10, 30] f_b within 1 dB/decade of the analytic slope there (u −19.93,
      v, w −19.88; asymptote −20).
    Scatter of these over 12 seeds at these record lengths (1σ): fitted σ 0.8 %, fitted τ
    1.6-1.9 %, plateau 3.4-6.5 %, slope 0.17-0.27 dB/dec; each tolerance is ≥ 4 of them. A
    one-/two-sided mix-up (factor 2: 3 dB, σ × 1.41) or an L/V error fails them.
    """
    # W20 for a 10 m/s mean wind at 10 m (the records' lengths were chosen for it).
    profile = _config().mean_wind_speed_m_s() / _config().wind_speed_at_20ft_m_s_resolved()
    config = _config(
        wind_speed_at_20ft_m_s=10.0 / profile,
        mean_wind_direction_W=[1.0, 0.0, 0.0],
        sample_rate_hz=sample_rate_hz,
        record_s=record_s,
        seed=11,
    )
    record = tb.generate_record(config)
    scales, taus = record.scales, record.scales.time_constants_s()
    for i in axes:
        axis, sigma, tau = tb.AXES[i], scales.sigma_m_s[i], taus[i]
        f, G = scipy.signal.welch(record.turbulence_D[:, i], fs=sample_rate_hz, nperseg=8192)
        f_b = 1.0 / (2 * np.pi * tau)
        np.testing.assert_allclose(f_b, 10.0 / (2 * np.pi * scales.length_m[i]), rtol=1e-9)
        centres, means = _band_average(f, G, f_b * np.logspace(-1, np.log10(30), 26))

        def log_model(x, log_sigma, log_tau, axis=axis):
            return np.log(tb.dryden_psd(axis, x, np.exp(log_sigma), np.exp(log_tau)))

        fit, _ = scipy.optimize.curve_fit(log_model, centres, np.log(means), p0=[0.0, 0.0])
        np.testing.assert_allclose(np.exp(fit[0]), sigma, rtol=0.04, err_msg=f"{axis}: fitted σ")
        np.testing.assert_allclose(np.exp(fit[1]), tau, rtol=0.08, err_msg=f"{axis}: fitted L/V")
        low = (f > 0) & (f <= f_b / 3)
        assert low.sum() >= 6
        plateau = np.mean(G[low] / tb.dryden_psd(axis, f[low], sigma, tau))
        np.testing.assert_allclose(plateau, 1.0, rtol=0.3, err_msg=f"{axis}: plateau")
        band = (f >= 10 * f_b) & (f <= 30 * f_b)
        slope = np.polyfit(np.log10(f[band]), 10 * np.log10(G[band]), 1)[0]
        analytic = np.polyfit(np.log10(f[band]), 10 * np.log10(tb.dryden_psd(axis, f[band], sigma, tau)), 1)[0]
        assert -20.0 < analytic < -19.8
        np.testing.assert_allclose(slope, analytic, atol=1.0, err_msg=f"{axis}: slope dB/decade")


# ---------------------------------------------------------------------------------------
# DrydenWind


def test_wind_ports_and_scalar_conversion():
    wind = tb.DrydenWind(_config(record_s=60.0))
    assert wind.num_input_ports() == 0
    assert wind.GetOutputPort("wind_velocity_W").size() == 3
    assert wind.num_continuous_states() == 0 and wind.num_discrete_state_groups() == 0
    assert wind.ToAutoDiffXdMaybe() is not None
    assert wind.ToSymbolicMaybe() is not None


def _wind_at(system, t):
    context = system.CreateDefaultContext()
    context.SetTime(t)
    return system.GetOutputPort("wind_velocity_W").Eval(context)


def test_wind_is_zero_before_start_then_ramps_into_the_record():
    config = _config(start_s=2.0, ramp_s=4.0, record_s=60.0, sample_rate_hz=10.0)
    wind = tb.DrydenWind(config)
    record = wind.record
    for t in (0.0, 1.0, 2.0):
        np.testing.assert_array_equal(_wind_at(wind, t), np.zeros(3))
    # Mid-ramp (t − start = 2 s = sample 20): half of mean + record[20].
    np.testing.assert_allclose(
        _wind_at(wind, 4.0), 0.5 * (record.mean_W + record.turbulence_W[20]), rtol=1e-12, atol=1e-12
    )
    # After the ramp: exactly the record at the samples, linear in between.
    np.testing.assert_allclose(
        _wind_at(wind, 2.0 + 7.3), record.mean_W + record.turbulence_W[73], rtol=1e-12, atol=1e-12
    )
    mid = 0.5 * (record.turbulence_W[73] + record.turbulence_W[74])
    np.testing.assert_allclose(_wind_at(wind, 2.0 + 7.35), record.mean_W + mid, rtol=1e-10, atol=1e-12)


def test_wind_past_the_record_is_the_record_read_backwards():
    config = _config(start_s=0.5, record_s=30.0, sample_rate_hz=10.0)
    wind = tb.DrydenWind(config)
    end = 0.5 + wind.record.duration_s
    for x in (0.05, 3.21, 17.0):
        np.testing.assert_allclose(_wind_at(wind, end + x), _wind_at(wind, end - x), rtol=1e-10, atol=1e-12)
    # And forwards again after a second fold.
    np.testing.assert_allclose(_wind_at(wind, end + 30.0 + 4.4), _wind_at(wind, 0.5 + 4.4), rtol=1e-10, atol=1e-12)


def test_record_is_a_pure_function_of_the_config_and_seed():
    a = tb.generate_record(_config(record_s=100.0, seed=5))
    b = tb.generate_record(_config(record_s=100.0, seed=5))
    c = tb.generate_record(_config(record_s=100.0, seed=6))
    np.testing.assert_array_equal(a.turbulence_W, b.turbulence_W)
    assert np.min(np.abs(a.turbulence_D - c.turbulence_D).max(axis=0)) > 0.1
    # A longer record begins with the shorter one (one generator per axis).
    longer = tb.generate_record(_config(record_s=200.0, seed=5))
    np.testing.assert_allclose(longer.turbulence_W[: len(a.turbulence_W)], a.turbulence_W, rtol=1e-9, atol=1e-12)


# ---------------------------------------------------------------------------------------
# AerodynamicLoads


@pytest.fixture(scope="module")
def layouts():
    result = {}
    for name in ("main_tail", "flettner"):
        scenario = scenario_for(name)
        result[name] = rotor_layout(make_plant_diagram(scenario).am, scenario.rotor)
    return result


def _loads(layouts, airframe):
    config = TurbulenceConfig()
    return tb.AerodynamicLoads(layouts[airframe], config.aerodynamics(airframe), RotorConfig())


def _derivatives(layouts, airframe, lift=HOVER_LIFT_N):
    """The rotor derivatives of ``airframe``'s blades at its share of ``lift``."""
    return tb.rotor_wind_derivatives(lift * layouts[airframe].thrust_per_lift, RotorConfig().blades(airframe), RHO)


def _evaluate(loads, fuselage_state, wind_W, lift=HOVER_LIFT_N):
    context = loads.CreateDefaultContext()
    loads.GetInputPort("fuselage_state").FixValue(context, np.asarray(fuselage_state, float))
    loads.GetInputPort("wind_velocity_W").FixValue(context, np.asarray(wind_W, float))
    loads.GetInputPort("lift").FixValue(context, [lift])
    return context, loads.GetOutputPort("wrench_H").Eval(context)


def _downwash(layouts, airframe, lift=HOVER_LIFT_N):
    """v_h = √(T/(2ρπR²)) of one lift rotor at its share of ``lift``, m/s."""
    return np.sqrt(
        lift * layouts[airframe].thrust_per_lift / (2 * RHO * np.pi * RotorConfig().blades(airframe).radius_m ** 2)
    )


def _parts(airframe):
    """Per axis: (free area, free centre, wake area, wake centre) of the fuselage drag."""
    aero = TurbulenceConfig().aerodynamics(airframe)
    area, fraction = np.asarray(aero.fuselage_drag_area_m2), np.asarray(aero.wake_fraction)
    centres = np.reshape(aero.fuselage_centre_of_pressure_H_m, (3, 3))
    wake_centres = np.reshape(aero.wake_centre_of_pressure_H_m, (3, 3))
    wake, free = area * fraction, area * (1 - fraction)
    free_centres = [
        (area[i] * centres[i] - wake[i] * wake_centres[i]) / free[i] if free[i] > 0 else centres[i] for i in range(3)
    ]
    return free, free_centres, wake, wake_centres


def test_loads_ports_and_scalar_conversion(layouts, airframe_name):
    loads = _loads(layouts, airframe_name)
    for name, size in (("fuselage_state", 12), ("wind_velocity_W", 3), ("lift", 1)):
        assert loads.GetInputPort(name).size() == size
    assert loads.GetOutputPort("wrench_H").size() == 6
    assert loads.HasOutputPort("spatial_force")
    assert loads.num_continuous_states() == 0
    assert loads.ToAutoDiffXdMaybe() is not None
    assert loads.ToSymbolicMaybe() is not None


def test_zero_relative_wind_gives_exactly_zero_load(layouts, airframe_name):
    loads = _loads(layouts, airframe_name)
    _, wrench = _evaluate(loads, np.zeros(12), np.zeros(3))
    np.testing.assert_array_equal(wrench, np.zeros(6))
    # Drifting with the wind (tilted, translating, not rotating): no relative air, no load.
    state = np.r_[0.1, -0.05, 0.7, 1.0, 2.0, 3.0, 0, 0, 0, -3.0, 1.0, 0.5]
    _, wrench = _evaluate(loads, state, [-3.0, 1.0, 0.5])
    np.testing.assert_allclose(wrench, np.zeros(6), atol=1e-12)


def test_rotor_derivatives_at_hover_by_hand(layouts, airframe_name):
    # From the raw blade data (ROTOR_BLADES), not RotorBlades' derived properties, and in
    # the θ₀ form of the blade-element integrals (the code uses the C_T form):
    # V_t = ΩR, σ = Nc/(πR), C_T = T/(ρπR²V_t²), λ₀ = √(C_T/2), θ₀ = 6C_T/(aσ) − ¾θ_tw + 3/2 λ₀;
    # spring-less blowback δ₀/μ = 2(4/3 θ₀ + θ_tw − λ₀); hub spring I_b = m_b R²/3,
    # γ = ρacR⁴/I_b, S_β = 8 K_β/(I_b Ω² γ); tilt = δ₀/(1 + S_β²) along the air, −S_β that
    # across; in-plane force per μ / (ρπR²V_t²) = (C_T − aσλ₀/8)·tilt/μ + σ(aλ₀θ₀/4 +
    # aλ₀θ_tw/8 + δ/4); spring moment N K_β/2 × tilt; heave ρπR²V_t · 2aσλ₀/(16λ₀ + aσ).
    # main_tail gives K_ip 2.31, K_x −0.42, K_m 4.83, K_ax 43.5; flettner (602.8 N per rotor)
    # 1.16, −0.24, 2.80, 27.7 (N s/m; K_m N m s/m).
    b = ROTOR_BLADES[airframe_name]
    thrust = HOVER_LIFT_N * layouts[airframe_name].thrust_per_lift
    R, omega, a = b.radius_m, b.speed_rad_s, b.lift_curve_slope_1_rad
    tip = omega * R
    dynamic = RHO * np.pi * R**2 * tip**2
    sigma = b.blade_count * b.chord_m / (np.pi * R)
    ct = thrust / dynamic
    lam = np.sqrt(ct / 2)
    theta0 = 6 * ct / (a * sigma) - 0.75 * b.twist_rad + 1.5 * lam
    blowback = 2 * (4 / 3 * theta0 + b.twist_rad - lam)
    I_b = b.blade_mass_kg * R**2 / 3
    S = 8 * b.flap_stiffness_N_m_rad / (I_b * omega**2) / (RHO * a * b.chord_m * R**4 / I_b)
    tilt = blowback / (1 + S**2)
    per_tilt = ct - a * sigma * lam / 8
    h_force = sigma * (a * lam * theta0 / 4 + a * lam * b.twist_rad / 8 + b.profile_drag_coefficient / 4)
    expected = [
        dynamic / tip * (per_tilt * tilt + h_force),
        -dynamic / tip * S * per_tilt * tilt,
        b.blade_count * b.flap_stiffness_N_m_rad / 2 * tilt / tip,
        S * b.blade_count * b.flap_stiffness_N_m_rad / 2 * tilt / tip,
        dynamic / tip * 2 * a * sigma * lam / (16 * lam + a * sigma),
    ]
    d = _derivatives(layouts, airframe_name)
    np.testing.assert_allclose(list(d), expected, rtol=1e-12)
    # Without the spring the in-plane force is Padfield's teetering X_u form: T δ₀/μ plus the
    # H-force C_H/μ = δσ/4 + (aσλ₀/8)(λ₀ − 4C_T/(aσ) − θ_tw/2).
    c_h = b.profile_drag_coefficient * sigma / 4 + a * sigma * lam / 8 * (lam - 4 * ct / (a * sigma) - b.twist_rad / 2)
    teetering = tb.rotor_wind_derivatives(thrust, dataclasses.replace(b, flap_stiffness_N_m_rad=0.0), RHO)
    np.testing.assert_allclose(teetering.in_plane_N_s_m, (thrust * blowback + dynamic * c_h) / tip, rtol=1e-12)
    assert teetering.cross_N_s_m == 0.0 and teetering.moment_N_s == 0.0
    # No thrust, no rotor response.
    assert tuple(tb.rotor_wind_derivatives(0.0, b, RHO)) == (0.0,) * 5


def test_loads_for_a_headwind_and_an_updraft_by_hand(layouts):
    loads = _loads(layouts, "main_tail")
    free, free_centres, wake, wake_centres = _parts("main_tail")
    assert free[0] == 0.0  # all of x (shell, mount, mast, skids, bows) is in the wake
    v_h = _downwash(layouts, "main_tail")
    np.testing.assert_allclose(v_h, 7.729, atol=1e-3)  # √(1177.2/(2 · 1.225 · π 1.6²))
    # The plant's hub: (0, 0, h = 0.55) in H, shaft +z_H (models/README.md §7).
    ((p_hub, n_hub, spin),) = layouts["main_tail"].lift_rotors
    np.testing.assert_allclose(p_hub, [0, 0, 0.55], atol=1e-12)
    np.testing.assert_allclose(n_hub, [0, 0, 1], atol=1e-12)
    h = p_hub[2]
    d = _derivatives(layouts, "main_tail")
    # Headwind −3 m/s along x_W at rest, level. Fuselage: the wake part meets (−3, 0, −v_d),
    # v_d Glauert's downwash at V = 3 m/s, v_d² = (√(3⁴ + 4 v_h⁴) − 3²)/2: x drag
    # ½ρ f_x √(9 + v_d²)(−3), z ½ρ f_wz (√(9 + v_d²)(−v_d) + v_h²) (less the calm download);
    # the free part meets (−3, 0, 0): no y or z force. At the hub the air v = (−3, 0, 0),
    # n × v = (0, −3, 0): rotor force (−3 K_ip, −3 s K_x, 0), moment h z × F + K_m (0, −3, 0)
    # + s S K_m (−3, 0, 0).
    _, wrench = _evaluate(loads, np.zeros(12), [-3.0, 0.0, 0.0])
    v_d = np.sqrt((np.sqrt(3.0**4 + 4 * v_h**4) - 3.0**2) / 2)
    np.testing.assert_allclose(v_d, 7.444, atol=1e-3)
    speed = np.hypot(3.0, v_d)
    drag_x = 0.5 * RHO * wake[0] * speed * -3.0
    drag_z = 0.5 * RHO * wake[2] * (speed * -v_d + v_h**2)
    rotor = np.array([-3.0 * d.in_plane_N_s_m, -3.0 * spin * d.cross_N_s_m, 0.0])
    torque = (
        np.cross(wake_centres[0], [drag_x, 0, 0])
        + np.cross(wake_centres[2], [0, 0, drag_z])
        + [-h * rotor[1], h * rotor[0], 0]
        + [-3.0 * spin * d.moment_cross_N_s, -3.0 * d.moment_N_s, 0]
    )
    np.testing.assert_allclose(wrench, np.r_[torque, rotor + [drag_x, 0, drag_z]], rtol=1e-12, atol=1e-12)
    # A headwind pitches the nose up (−y), the hub spring more than the tilted thrust.
    assert wrench[1] < 0 and d.moment_N_s > h * d.in_plane_N_s_m
    # Updraft +2 m/s: the free z part ½ρ f_fz 4 up, the wake part's download relieved,
    # ½ρ f_wz (v_h² − (v_h − 2)²) = ½ρ f_wz (4 v_h − 4), each at its centre; the thrust rises
    # by 2 K_ax along the shaft, through the hub (no moment about Ho).
    _, wrench = _evaluate(loads, np.zeros(12), [0.0, 0.0, 2.0])
    free_z, wake_z = 0.5 * RHO * free[2] * 4.0, 0.5 * RHO * wake[2] * (4.0 * v_h - 4.0)
    torque = np.cross(free_centres[2], [0, 0, free_z]) + np.cross(wake_centres[2], [0, 0, wake_z])
    np.testing.assert_allclose(
        wrench, np.r_[torque, 0, 0, free_z + wake_z + 2.0 * d.axial_N_s_m], rtol=1e-12, atol=1e-12
    )


def test_fuselage_gust_drag_is_linear_about_the_downwash():
    """The finding's numbers, by hand: v_h = √(1177.2/(2 · 1.225 · π · 1.6²)) = 7.729 m/s; a
    side gust v meets the wake part (0.86 of f_y = 1.13 m², all but the fin and the aft
    boom) as (0, v, −v_h), so ∂F_y/∂v = ½ρ · 0.972 m² · v_h = 4.60 N s/m (the whole side
    area would give 5.35), twice the rotor's K_ip = 2.31; vertically ρ f_wz v_h = 1.225 ·
    0.818 · 7.729 = 7.74 N s/m. A 1.5 m/s side gust (Glauert's downwash there 7.657 m/s):
    ½ρ (0.972 √(1.5² + 7.657²) + 0.158 · 1.5) 1.5 = 7.18 N, 4.6 × the 1.56 N the quadratic
    drag alone gives."""
    layouts = {"main_tail": rotor_layout(make_plant_diagram(scenario_for("main_tail")).am, RotorConfig())}
    loads = _loads(layouts, "main_tail").ToAutoDiffXd()
    context = loads.CreateDefaultContext()
    loads.GetInputPort("fuselage_state").FixValue(context, [AutoDiffXd(0.0, np.zeros(3))] * 12)
    loads.GetInputPort("wind_velocity_W").FixValue(context, InitializeAutoDiff(np.zeros(3)).ravel())
    loads.GetInputPort("lift").FixValue(context, [AutoDiffXd(HOVER_LIFT_N, np.zeros(3))])
    gradient = ExtractGradient(loads.GetOutputPort("wrench_H").Eval(context))
    d = _derivatives(layouts, "main_tail")
    v_h = 7.7294
    side, vertical = 0.5 * 1.225 * 1.13 * 0.86 * v_h, 1.225 * 0.87 * 0.94 * v_h
    np.testing.assert_allclose([side, vertical], [4.60, 7.74], atol=0.01)
    # Hand-rounded v_h (5 digits): rtol 1e-4; the rotor's share is the module's derivative.
    np.testing.assert_allclose(gradient[4, 1], side + d.in_plane_N_s_m, rtol=1e-4)
    np.testing.assert_allclose(gradient[5, 2], vertical + d.axial_N_s_m, rtol=1e-4)
    np.testing.assert_allclose(gradient[3, 0], 0.5 * 1.225 * 0.41 * v_h + d.in_plane_N_s_m, rtol=1e-4)
    _, wrench = _evaluate(_loads(layouts, "main_tail"), np.zeros(12), [0.0, 1.5, 0.0])
    v_d = np.sqrt((np.sqrt(1.5**4 + 4 * v_h**4) - 1.5**2) / 2)
    np.testing.assert_allclose(v_d, 7.657, atol=1e-3)
    fuselage = 0.5 * 1.225 * (1.13 * 0.86 * np.hypot(1.5, v_d) + 1.13 * 0.14 * 1.5) * 1.5
    np.testing.assert_allclose(fuselage, 7.18, atol=0.01)
    np.testing.assert_allclose(wrench[4], fuselage + 1.5 * d.in_plane_N_s_m, rtol=1e-4)
    assert fuselage / (0.5 * 1.225 * 1.13 * 1.5**2) > 4.5


def test_loads_follow_the_fuselage_attitude_and_rotation(layouts):
    loads = _loads(layouts, "main_tail")
    # Yawed 90°: a wind along +y_W is a wind along +x_H, the headwind case reversed.
    _, head = _evaluate(loads, np.zeros(12), [-3.0, 0.0, 0.0])
    yawed = np.r_[0, 0, np.pi / 2, np.zeros(9)]
    context, wrench = _evaluate(loads, yawed, [0.0, 3.0, 0.0])
    np.testing.assert_allclose(wrench, -head, rtol=1e-12, atol=1e-12)
    # The spatial force is the same wrench in W, about Ho.
    (force,) = loads.GetOutputPort("spatial_force").Eval(context)
    R_WH = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    np.testing.assert_allclose(force.F_Bq_W.rotational(), R_WH @ wrench[:3], atol=1e-12)
    np.testing.assert_allclose(force.F_Bq_W.translational(), R_WH @ wrench[3:], atol=1e-12)
    np.testing.assert_allclose(force.p_BoBq_B, np.zeros(3))
    assert int(force.body_index) == layouts["main_tail"].fuselage_body_index
    # Pitching at q = 0.5 rad/s in calm air: the hub moves at ω × p = (0.275, 0, 0) m/s,
    # the air meets it at −0.275 m/s: the rotor force is −0.275 K_ip along x_H.
    pitching = np.r_[np.zeros(6), 0, 0.5, 0, np.zeros(3)]
    _, wrench = _evaluate(loads, pitching, np.zeros(3))
    rotor_x = -0.275 * _derivatives(layouts, "main_tail").in_plane_N_s_m
    # Fuselage x drag, all of it in the wake, at (0.07, 0, −0.06): the air there is
    # (0.03, 0, 0.035) m/s plus the downwash.
    fuselage_x = 0.5 * RHO * 0.41 * np.hypot(0.03, 0.035 - _downwash(layouts, "main_tail")) * 0.03
    np.testing.assert_allclose(wrench[3], rotor_x + fuselage_x, rtol=1e-12)


def test_flettner_rotors_share_the_lift_on_tilted_shafts(layouts):
    loads = _loads(layouts, "flettner")
    hubs = layouts["flettner"].lift_rotors
    tilt = np.radians(12.5)
    np.testing.assert_allclose(
        [h[1] for h in hubs], [[0, np.sin(tilt), np.cos(tilt)], [0, -np.sin(tilt), np.cos(tilt)]], atol=1e-8
    )
    (_, _, s_left), (_, _, s_right) = hubs
    assert s_left == -s_right
    # Each rotor gives 1177.2 / (2 cos 12.5°) = 602.84 N.
    np.testing.assert_allclose(layouts["flettner"].thrust_per_lift, 1 / (2 * np.cos(tilt)), rtol=1e-7)
    d = _derivatives(layouts, "flettner")
    # A 2 m/s updraft: axial 2 cos 12.5° per rotor; in-plane (0, ∓2 sin cos, 2 sin²), their
    # y parts cancel; n × v_ip = (±2 sin, 0, 0), so the counter-rotating discs' sideways
    # tilts add along x: s_left K_x 2 sin − s_right K_x 2 sin.
    _, wrench = _evaluate(loads, np.zeros(12), [0.0, 0.0, 2.0])
    axial, in_plane_z = 2 * np.cos(tilt), 2 * np.sin(tilt) ** 2
    rotor_x = 2 * np.sin(tilt) * d.cross_N_s_m * (s_left - s_right)
    rotor_z = 2 * (d.axial_N_s_m * axial * np.cos(tilt) + d.in_plane_N_s_m * in_plane_z)
    free, _, wake, _ = _parts("flettner")
    v_h = _downwash(layouts, "flettner")  # each rotor's: 6.10 m/s
    drag = 0.5 * RHO * (free[2] * 4.0 + wake[2] * (4.0 * v_h - 4.0))
    # The model's shaft tilt is 12.5° rounded to 1e-8 rad (0.21816616): rtol 1e-7.
    np.testing.assert_allclose(wrench[3:], [rotor_x, 0, rotor_z + drag], rtol=1e-7, atol=1e-7)


def test_hover_linearisation_of_the_loads_is_the_rotor_derivatives(layouts):
    # d(wrench)/d(v_WH) at hover in calm air, by AutoDiff: the force −(K_ip (I − zzᵀ) +
    # s K_x [z×] + K_ax zzᵀ) and the fuselage's wake part linear about the downwash,
    # −diag(½ρ f_wx v_h, ½ρ f_wy v_h, ρ f_wz v_h); the free part's |v| v has zero slope (no NaN).
    loads = _loads(layouts, "main_tail").ToAutoDiffXd()
    context = loads.CreateDefaultContext()
    loads.GetInputPort("fuselage_state").FixValue(context, InitializeAutoDiff(np.zeros(12)).ravel())
    loads.GetInputPort("wind_velocity_W").FixValue(context, [AutoDiffXd(0.0, np.zeros(12))] * 3)
    loads.GetInputPort("lift").FixValue(context, [AutoDiffXd(HOVER_LIFT_N, np.zeros(12))])
    gradient = ExtractGradient(loads.GetOutputPort("wrench_H").Eval(context))
    assert np.all(np.isfinite(gradient))
    d = _derivatives(layouts, "main_tail")
    ((p_hub, _, spin),) = layouts["main_tail"].lift_rotors
    z = np.array([0.0, 0.0, 1.0])
    _, _, wake, wake_centres = _parts("main_tail")
    fuselage = 0.5 * RHO * _downwash(layouts, "main_tail") * wake * [1.0, 1.0, 2.0]
    expected = -(
        d.in_plane_N_s_m * (np.eye(3) - np.outer(z, z))
        + spin * d.cross_N_s_m * skew(z)
        + d.axial_N_s_m * np.outer(z, z)
        + np.diag(fuselage)
    )
    np.testing.assert_allclose(gradient[3:, 9:12], expected, rtol=1e-12, atol=1e-12)
    # Moment per m/s of forward speed: the in-plane forces 0.55 m above Ho plus the spring's,
    # and the fuselage's x force at its wake centre's height.
    h = p_hub[2]
    np.testing.assert_allclose(
        gradient[1, 9], -(h * d.in_plane_N_s_m + d.moment_N_s) - wake_centres[0][2] * fuselage[0], rtol=1e-12
    )
    np.testing.assert_allclose(gradient[0, 9], spin * (h * d.cross_N_s_m - d.moment_cross_N_s), rtol=1e-12)


# ---------------------------------------------------------------------------------------
# The rotor derivatives against a numerical blade-element / momentum solution


def _blade_element_rotor(blades, small_angles, nr=100, npsi=32):
    """A numerical blade-element / momentum model of a rotor with ``blades`` (a
    ``RotorBlades``: its radius, chord, lift slope, profile drag, twist, speed and flap
    spring), spinning counter-clockwise (s = +1): ``hub_loads(theta0, mu, lambda_c,
    thrust=None)`` gives the mean hub force (N) and the flap springs' moment on the hub
    (N m), in shaft axes (x with the in-plane air, z up), at collective ``theta0`` (or,
    with ``thrust``, at the collective that gives it, returned too), advance ratio ``mu``
    and climb inflow ``lambda_c``.

    Uniform inflow from momentum theory (Glauert) and first-harmonic flapping
    β = −a₁ cos ψ − b₁ sin ψ solved so that each blade's flap moment balances its spring,
    K_β β = M_aero (first harmonic; the 1/rev inertia and centrifugal moments cancel);
    blade-element forces integrated numerically (midpoint rule in r and ψ), exact angles
    unless ``small_angles``; spring moment Σ K_β β f over the blades (f the flap axis)."""
    R = blades.radius_m
    tip = blades.speed_rad_s * R
    c, a, cd0 = blades.chord_m, blades.lift_curve_slope_1_rad, blades.profile_drag_coefficient
    # K_β per ρ V_t² R², the scale of the numerical flap moment.
    spring = blades.flap_stiffness_N_m_rad / (RHO * tip**2 * R**2)
    r = (np.arange(nr) + 0.5) / nr
    psi = 2 * np.pi * np.arange(npsi) / npsi
    rr, pp = np.meshgrid(r, psi, indexing="ij")

    def loads(theta0, mu, lambda_c, lambda_i, a1, b1):
        beta = -a1 * np.cos(pp) - b1 * np.sin(pp)
        dbeta = a1 * np.sin(pp) - b1 * np.cos(pp)
        ut = rr + mu * np.sin(pp)
        if small_angles:
            up = lambda_c + lambda_i + mu * np.cos(pp) * beta + rr * dbeta
            phi, u2, cb, sb = up / ut, ut**2, 1.0, beta
        else:
            up = (lambda_c + lambda_i) * np.cos(beta) + mu * np.cos(pp) * np.sin(beta) + rr * dbeta
            phi, u2, cb, sb = np.arctan2(up, ut), ut**2 + up**2, np.cos(beta), np.sin(beta)
        lift = 0.5 * c * u2 * a * (theta0 + blades.twist_rad * rr - phi)
        drag = 0.5 * c * u2 * cd0
        if small_angles:
            normal, in_plane = lift, lift * phi + drag
        else:
            normal = lift * np.cos(phi) - drag * np.sin(phi)
            in_plane = lift * np.sin(phi) + drag * np.cos(phi)
        force = np.stack(
            [
                -np.cos(pp) * sb * normal + np.sin(pp) * in_plane,
                -np.sin(pp) * sb * normal - np.cos(pp) * in_plane,
                cb * normal,
            ]
        )
        force = blades.blade_count * force.mean(axis=(1, 2)) * RHO * tip**2 * R
        moment = (rr * normal).mean(axis=0)
        return force, 2 * np.mean(moment * np.cos(psi)), 2 * np.mean(moment * np.sin(psi))

    def spring_moment(a1, b1):
        beta = -a1 * np.cos(psi) - b1 * np.sin(psi)
        axis = np.stack([np.sin(psi), -np.cos(psi), np.zeros_like(psi)])
        return blades.blade_count * blades.flap_stiffness_N_m_rad * (beta * axis).mean(axis=1)

    def hub_loads(theta0, mu, lambda_c, thrust=None):
        # Unknowns: λ_i, then a₁, b₁ (zero by symmetry at μ = 0, where fsolve's relative
        # step test could not settle on them), then θ₀ when the thrust is given.
        flapping = mu != 0.0

        def unpack(x):
            a1, b1 = (x[1], x[2]) if flapping else (0.0, 0.0)
            return x[0], a1, b1, (x[-1] if thrust is not None else theta0)

        def residual(x):
            lambda_i, a1, b1, theta = unpack(x)
            force, m1c, m1s = loads(theta, mu, lambda_c, lambda_i, a1, b1)
            ct = force[2] / (RHO * np.pi * R**2 * tip**2)
            result = [lambda_i - ct / (2 * np.hypot(mu, lambda_c + lambda_i))]
            if flapping:
                # K_β β_c = M_c with β_c = −a₁, β_s = −b₁ (flap moments per ρ V_t² R²).
                result += [100 * (m1c + spring * a1) / c, 100 * (m1s + spring * b1) / c]
            return result + ([(force[2] - thrust) / thrust] if thrust is not None else [])

        guess = [0.05] + ([0.0, 0.0] if flapping else []) + ([0.15] if thrust is not None else [])
        lambda_i, a1, b1, theta = unpack(scipy.optimize.fsolve(residual, guess, xtol=1e-12))
        result = (loads(theta, mu, lambda_c, lambda_i, a1, b1)[0], spring_moment(a1, b1))
        return result + (theta,) if thrust is not None else result

    return hub_loads


@pytest.mark.parametrize(
    "small_angles, tolerance",
    [
        # Same idealisation as the closed form: agreement to the quadrature (100 × 32 points,
        # converged: 400 × 64 changes the derivatives by < 1e-4) and to the inflow's change with
        # μ, λ_i ∝ 1/√(μ² + λ²), a relative (μ/λ₀)²/2 = 2e-4 at μ = 0.001 (at μ = 0.004 it gave
        # K_x 0.4 % off). Measured (main_tail, flettner): K_ip 0.010, 0.011 %; K_x 0.029, 0.034 %;
        # K_m 0.006, 0.007 %; S_β K_m 0.011, 0.012 %; K_ax 0.004, 0.006 %: tolerance 0.1 %.
        (True, 1e-3),
        # Exact inflow angles: near the root φ = λ/r is not small. Measured: K_ip +5.2, +5.0 %;
        # K_x +1.6, +1.2 %; K_m +0.31, +0.19 %; S_β K_m +0.88, +0.60 %; K_ax −0.37, −0.25 %: 6 %.
        (False, 0.06),
    ],
)
def test_rotor_derivatives_match_a_blade_element_solution(layouts, airframe_name, small_angles, tolerance):
    blades = RotorConfig().blades(airframe_name)
    thrust = HOVER_LIFT_N * layouts[airframe_name].thrust_per_lift
    hub_loads = _blade_element_rotor(blades, small_angles)
    _, _, theta0 = hub_loads(None, 0.0, 0.0, thrust=thrust)
    tip, mu, lam = blades.speed_rad_s * blades.radius_m, 0.001, 0.002
    (f_plus, m_plus), (f_minus, m_minus) = hub_loads(theta0, mu, 0.0), hub_loads(theta0, -mu, 0.0)
    # Per m/s of in-plane air along x (s = +1, n × x = y): F = (K_ip, K_x, 0), M = (S K_m, K_m, 0).
    force, moment = (f_plus - f_minus) / (2 * mu * tip), (m_plus - m_minus) / (2 * mu * tip)
    # An updraft w lowers λ_c by w / V_t.
    k_ax = -(hub_loads(theta0, 0.0, lam)[0][2] - hub_loads(theta0, 0.0, -lam)[0][2]) / (2 * lam * tip)
    d = tb.rotor_wind_derivatives(thrust, blades, RHO)
    measured = [force[0], force[1], moment[1], moment[0], k_ax]
    np.testing.assert_allclose(measured, list(d), rtol=tolerance)
    # No force across, no moment along z to this order.
    np.testing.assert_allclose([force[2], moment[2]], 0.0, atol=1e-6 * abs(d.in_plane_N_s_m))
    # The hover collective: θ₀ = 6 C_T/(aσ) − ¾ θ_tw + 3/2 λ₀ in the closed form.
    ct = thrust / (RHO * np.pi * blades.radius_m**2 * tip**2)
    a_sigma = blades.lift_curve_slope_1_rad * blades.solidity
    np.testing.assert_allclose(theta0, 6 * ct / a_sigma - 0.75 * blades.twist_rad + 1.5 * np.sqrt(ct / 2), rtol=2e-3)


# ---------------------------------------------------------------------------------------
# The two together in a diagram


def _wind_and_loads_diagram(layouts, config, state=np.zeros(12), lift=HOVER_LIFT_N):
    builder = DiagramBuilder()
    wind = builder.AddNamedSystem("turbulence.wind", tb.DrydenWind(config))
    loads = builder.AddNamedSystem(
        "turbulence.loads", tb.AerodynamicLoads(layouts["main_tail"], config.aerodynamics("main_tail"), RotorConfig())
    )
    fuselage = builder.AddSystem(ConstantVectorSource(np.asarray(state, float)))
    thrust = builder.AddSystem(ConstantVectorSource([lift]))
    builder.Connect(wind.GetOutputPort("wind_velocity_W"), loads.GetInputPort("wind_velocity_W"))
    builder.Connect(fuselage.get_output_port(), loads.GetInputPort("fuselage_state"))
    builder.Connect(thrust.get_output_port(), loads.GetInputPort("lift"))
    builder.ExportOutput(loads.GetOutputPort("wrench_H"), "wrench_H")
    builder.ExportOutput(wind.GetOutputPort("wind_velocity_W"), "wind_velocity_W")
    return builder.Build()


def test_wind_and_loads_diagram_converts_and_agrees_across_scalars(layouts):
    config = _config(start_s=1.0, ramp_s=2.0, record_s=60.0)
    diagram = _wind_and_loads_diagram(layouts, config)
    autodiff = diagram.ToAutoDiffXd()
    symbolic = diagram.ToSymbolic()
    for t in (0.0, 1.0, 2.5, 17.3):
        context = diagram.CreateDefaultContext()
        context.SetTime(t)
        expected = diagram.GetOutputPort("wrench_H").Eval(context)
        if t <= 1.0:
            # Calm air before the start: the trim is untouched.
            np.testing.assert_array_equal(expected, np.zeros(6))
        ad_context = autodiff.CreateDefaultContext()
        ad_context.SetTime(t)
        values = [x.value() for x in autodiff.GetOutputPort("wrench_H").Eval(ad_context)]
        np.testing.assert_allclose(values, expected, rtol=1e-12, atol=1e-12)
        sym_context = symbolic.CreateDefaultContext()
        sym_context.SetTime(t)
        values = [x.Evaluate() for x in symbolic.GetOutputPort("wrench_H").Eval(sym_context)]
        np.testing.assert_allclose(values, expected, rtol=1e-12, atol=1e-12)
    # The loads are symbolic in their inputs: a free lift gives an expression in it.
    loads = tb.AerodynamicLoads_[Expression](layouts["main_tail"], config.aerodynamics("main_tail"), RotorConfig())
    context = loads.CreateDefaultContext()
    lift = Variable("lift")
    loads.GetInputPort("fuselage_state").FixValue(context, [Expression(0.0)] * 12)
    loads.GetInputPort("wind_velocity_W").FixValue(context, [Expression(0.0), Expression(0.0), Expression(2.0)])
    loads.GetInputPort("lift").FixValue(context, [Expression(lift)])
    f_z = loads.GetOutputPort("wrench_H").Eval(context)[5]
    assert f_z.GetVariables().include(lift)
    free, _, wake, _ = _parts("main_tail")
    v_h = _downwash(layouts, "main_tail")
    drag = 0.5 * RHO * (free[2] * 4 + wake[2] * (4 * v_h - 4))
    np.testing.assert_allclose(
        f_z.Evaluate({lift: HOVER_LIFT_N}), drag + 2 * _derivatives(layouts, "main_tail").axial_N_s_m, rtol=1e-12
    )


def test_add_turbulence_wires_wind_lift_and_true_state():
    scenario = scenario_for("main_tail", turbulence={"enabled": True, "start_s": 0.0, "ramp_s": 1.0, "record_s": 30.0})
    builder = DiagramBuilder()
    am = add_aerial_manipulator(builder, scenario)
    rotor = builder.AddNamedSystem("helicopter.rotor", RotorDynamics(rotor_layout(am, scenario.rotor), scenario.rotor))
    systems = tb.add_turbulence(builder, am, scenario, rotor)
    builder.ExportOutput(systems.loads.GetOutputPort("wrench_H"), "aero_wrench_H")
    for name in ("lift_command", "hub_torque_command", "yaw_torque_command"):
        builder.ExportInput(rotor.GetInputPort(name), name)
    builder.ExportInput(am.plant.get_actuation_input_port(am.arm), "arm_torque")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    context.SetTime(5.0)
    rotor.GetMyContextFromRoot(context).SetContinuousState([HOVER_LIFT_N, 0.0, 0.0, 0.0])
    plant_context = am.plant.GetMyContextFromRoot(context)
    state = np.r_[0.02, -0.01, 0.3, 0, 0, 0, 0.1, 0, 0, 0.2, -0.1, 0.05]
    am.plant.SetPositionsAndVelocities(plant_context, am.airframe, state)
    # The same loads, evaluated alone on the same wind, lift and true fuselage state.
    wind = systems.wind.wind_velocity_W(5.0)
    _, expected = _evaluate(systems.loads, state, wind, HOVER_LIFT_N)
    np.testing.assert_allclose(diagram.GetOutputPort("aero_wrench_H").Eval(context), expected, rtol=1e-12)
    assert diagram.ToAutoDiffXdMaybe() is not None


def _assert_turbulence_wired(diagram, am, rotor):
    """The loads read the plant's true fuselage state, the wind and the rotor's lift, and
    their spatial force joins the plant's applied forces."""
    loads = diagram.GetSubsystemByName("turbulence.loads")
    wind = diagram.GetSubsystemByName("turbulence.wind")
    lift = diagram.GetSubsystemByName("turbulence.lift")
    forces = diagram.GetSubsystemByName("applied_forces")
    assert diagram.AreConnected(am.plant.get_state_output_port(am.airframe), loads.GetInputPort("fuselage_state"))
    assert diagram.AreConnected(wind.GetOutputPort("wind_velocity_W"), loads.GetInputPort("wind_velocity_W"))
    assert diagram.AreConnected(rotor.GetOutputPort("generated"), lift.get_input_port())
    assert diagram.AreConnected(lift.get_output_port(0), loads.GetInputPort("lift"))
    assert (
        sum(
            diagram.AreConnected(loads.GetOutputPort("spatial_force"), forces.get_input_port(i))
            for i in range(forces.num_input_ports())
        )
        == 1
    )
    assert diagram.AreConnected(forces.get_output_port(), am.plant.get_applied_spatial_force_input_port())
    return loads


def test_mission_diagram_with_turbulence_has_the_loads_connected():
    mission = MissionScenario()
    mission.scenario.turbulence.enabled = True
    built = make_mission_diagram(mission)
    loads = _assert_turbulence_wired(built.diagram, built.am, built.helicopter.rotor)
    # Next to the rotor's and the grasp's forces; the loads run the mission rotor's blades.
    assert built.diagram.GetSubsystemByName("applied_forces").num_input_ports() == 3
    assert loads._blades == mission.scenario.rotor.blades(mission.scenario.airframe.name)
    # Without turbulence, nothing of it is added.
    assert tb.turbulence_forces(DiagramBuilder(), built.am, MissionScenario().scenario) == []


@pytest.mark.parametrize("airframe, rotor_model", [("main_tail", "lumped"), ("flettner", "flapping")])
def test_hover_diagram_with_turbulence_has_the_loads_connected(airframe, rotor_model):
    scenario = scenario_for(airframe, turbulence={"enabled": True}, rotor={"model": rotor_model})
    hover = make_hover_diagram(scenario)
    loads = _assert_turbulence_wired(hover.diagram, hover.am, hover.helicopter.rotor)
    assert hover.systems["aerodynamic_loads"] is loads
    assert hover.systems["wind"] is hover.diagram.GetSubsystemByName("turbulence.wind")
