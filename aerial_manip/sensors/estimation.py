"""State estimation: the measurements turned into the states the controllers use.

``NavigationFilter``: the helicopter's INS/GPS filter (error-state EKF), whose output is
the fuselage state every helicopter controller, the arm's gravity compensation and the
supervisor read. ``TargetTracker``: the grasp point relative to the helicopter, from the
camera tracker's frames propagated with the inertial motion between them. Both are
float ``LeafSystem``s for simulation diagrams (the analysis diagrams use the true state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from aerial_manip.core.config import check_positive, check_sensor_limits, fail
from aerial_manip.core.frames import FUSELAGE_STATE_SIZE, body_rates, cross3, rotation_WH
from aerial_manip.sensors import nav_kernel
from aerial_manip.sensors.realistic import (
    DEFAULT_ROTOR_SPEED_RAD_S,
    GpsConfig,
    ImuConfig,
    VisionConfig,
    split_latency,
)

# Error state of the navigation filter: δp (W, m), δv (W, m/s), δθ (body frame H, rad),
# δb_g (rad/s), δb_a (m/s²), δc_a (the AHRS's roll-pitch-yaw error, rad), δc_p (the GPS
# position's correlated error, W, m).
ERROR_STATE_NAMES = (
    "p_x",
    "p_y",
    "p_z",
    "v_x",
    "v_y",
    "v_z",
    "theta_x",
    "theta_y",
    "theta_z",
    "b_g_x",
    "b_g_y",
    "b_g_z",
    "b_a_x",
    "b_a_y",
    "b_a_z",
    "c_a_roll",
    "c_a_pitch",
    "c_a_yaw",
    "c_p_x",
    "c_p_y",
    "c_p_z",
)
N_ERROR = len(ERROR_STATE_NAMES)
_P, _V, _TH, _BG, _BA, _CA, _CP = (slice(3 * i, 3 * i + 3) for i in range(7))
# The nominal state vector: [t, p (3), v (3), R_WH (9, row-major), b_g (3), b_a (3), c_a (3),
# c_p (3)].
N_NOMINAL = 28
# One IMU sample as the filter keeps it: [body rates (3), specific force (3), rpy (3)].
N_IMU = 9


def vibration_variances(imu: ImuConfig, rotor_speed_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The variances (per axis) that the IMU's rotor vibration leaves in the integrated
    states: (attitude, rad², in H; velocity, (m/s)², per axis of W).

    A sinusoid A sin(hΩt + φ) integrates to a bounded oscillation of amplitude A/(hΩ)
    (variance A²/(2(hΩ)²)), not to a random walk: the filter's attitude and velocity carry
    it between measurements and the AHRS attitude and the GPS velocity see it as noise on
    their residuals, so it is added to those measurements' noise (not to the process
    noise, where a white model would make it a random walk, ~3× too large over a GPS
    period). The velocity's axes of W mix H's with the attitude: each takes the largest
    of H's three. Defaults: 1.4e-9 rad² (10 % of the AHRS's white variance) and 2.6e-5
    (m/s)² (1 % of the GPS velocity's)."""
    amplitude = imu.vibration_amplitudes()
    harmonic = (np.arange(amplitude.shape[0]) + 1.0)[:, None] * float(rotor_speed_rad_s)
    variance = np.sum((amplitude / harmonic) ** 2 / 2.0, axis=0)
    return variance[0:3], np.full(3, variance[3:6].max())


@dataclass
class NavigationFilterConfig:
    """Tuning of the INS/GPS filter. The measurement noises are the sensors' own
    (``sensors.imu``, ``sensors.gps``: the filter knows their datasheets); these are the
    filter's choices beyond them."""

    # Random walk of the gyro bias, rad/s/√s: the MTi's in-run bias stability
    # (~10 °/h = 5e-5 rad/s) reached over minutes.
    gyro_bias_walk_rad_s_sqrt_s: float = 1e-5
    # Random walk of the accelerometer bias, m/s²/√s (in-run stability 15 µg).
    accel_bias_walk_m_s2_sqrt_s: float = 1e-4
    # Inflation of the IMU noise in the process model, 1 (covers the sampling of a
    # moving fuselage at 200 Hz: the filter integrates held samples).
    process_noise_scale: float = 1.5
    # Initial standard deviations: position, m; velocity, m/s; attitude, rad (the first
    # GPS fix and AHRS attitude set the state, these their uncertainty).
    initial_position_std_m: float = 0.05
    initial_velocity_std_m_s: float = 0.1
    initial_attitude_std_rad: float = 0.01
    # Use the AHRS attitude (its roll-pitch-yaw output) as a measurement at every IMU
    # sample; without it, yaw is unobservable in a still hover.
    attitude_measurement: bool = True
    # Model the sensors' Gauss–Markov errors (the AHRS attitude's, the GPS position's) as
    # states c_a, c_p of the filter (Bar-Shalom's coloured measurement noise by state
    # augmentation). false: fuse them as white noise of the same total σ at every sample,
    # the naive tuning, which is inconsistent (its NEES measures how much); c_a, c_p then
    # stay 0.
    correlated_errors: bool = True
    # Notch the IMU's rates and specific force at 1/rev and 2/rev of the rotor speed (as
    # helicopter flight software does) before the filter integrates them; its quality Q
    # (centre over −3 dB width, 1): 5 takes 1.4° of phase at 2 Hz and leaves > 30 dB at
    # ±2 % of the rotor speed. false: the vibration is integrated and its bounded
    # oscillation added to the measurement noises (vibration_variances).
    vibration_notch: bool = True
    vibration_notch_q: float = 5.0
    # Health: a sensor with no new sample for this many of its periods (beyond its
    # latency) is stale, and the filter propagates on what it has (the held IMU sample
    # predicts the output; no GPS fix corrects it). A sample bit-identical to the last one
    # counts as no sample: a sensor with noise never repeats exactly (a frozen sensor does).
    stale_periods: float = 3.0
    # GPS innovation gate: a fix whose normalised innovation squared exceeds this χ²(6)
    # value is rejected (27.9: probability 1e-4 for a consistent fix).
    gps_gate_chi2: float = 27.9
    # GPS counts as rejected (health) after this many rejected fixes in a row (one in 10⁴
    # consistent fixes fails the gate: a single one is no fault).
    gps_rejections_to_flag: int = 2

    def validate(self, path: str = "estimator") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        for name in ("gyro_bias_walk_rad_s_sqrt_s", "accel_bias_walk_m_s2_sqrt_s"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        for name in (
            "process_noise_scale",
            "initial_position_std_m",
            "initial_velocity_std_m_s",
            "initial_attitude_std_rad",
            "stale_periods",
            "gps_gate_chi2",
        ):
            check_positive(f"{path}.{name}", getattr(self, name))
        # Q from 0.5 (a notch wider than its frequency, eating the loops' band) to 100 (narrower
        # than 1 % of the rotor speed: a governor's speed changes would slip out of it).
        check_positive(f"{path}.vibration_notch_q", self.vibration_notch_q)
        if not 0.5 <= self.vibration_notch_q <= 100.0:
            fail(f"{path}.vibration_notch_q", f"must be in [0.5, 100], got {self.vibration_notch_q!r}")
        if (
            isinstance(self.gps_rejections_to_flag, bool)
            or not isinstance(self.gps_rejections_to_flag, int)
            or self.gps_rejections_to_flag < 1
        ):
            fail(f"{path}.gps_rejections_to_flag", f"must be an integer >= 1, got {self.gps_rejections_to_flag!r}")
        check_sensor_limits(path, self, "estimator")


class NavigationFilter(LeafSystem):
    """An error-state extended Kalman filter over position, velocity, attitude, gyro bias,
    accelerometer bias and the sensors' correlated errors, driven by the IMU and corrected
    by GPS and the AHRS attitude.

    **Nominal state** (W: world, z up; H: fuselage): p = p_WHo, v = v_WHo_W, R = R_WH,
    b_g, b_a (the IMU's biases, in H), c_a (the AHRS's roll-pitch-yaw error, rad), c_p (the
    GPS position's correlated error, in W, m). **Propagation**, at every new IMU sample k
    (rates ω̃, specific force f̃, the trapezoid of samples k−1 and k over Δt = t_k − t_{k−1}):
    ``ω = ω̃ − b_g``, ``f = f̃ − b_a``, ``R ← R Exp(ω Δt)``, ``a = R_½ f + g_W``
    (R_½ = R Exp(ω Δt/2)), ``p ← p + v Δt + a Δt²/2``, ``v ← v + a Δt``, ``c ← φ c``
    (φ = exp(−Δt/τ), each c its sensor's τ).

    **Error state** δx = [δp, δv, δθ, δb_g, δb_a, δc_a, δc_p] (21; R_true = R Exp(δθ), δθ
    in H): ``δṗ = δv``, ``δv̇ = −R [f]× δθ − R δb_a − R n_f``, ``δθ̇ = −[ω]× δθ − δb_g −
    n_g``, ``δḃ = n_b``, ``δc_{k+1} = φ δc_k + w`` (first-order Gauss–Markov); discretised
    as Φ = I + F Δt (φ on the c blocks), Q = diag(0, σ_f² Δt² s, σ_g² Δt² s, q_g Δt, q_a Δt,
    σ_a²(1 − φ_a²), σ_c²(1 − φ_p²)) with the IMU's per-sample noises σ_f, σ_g (held over Δt),
    the inflation s (``process_noise_scale``), the bias random walks q and the sensors'
    Gauss–Markov σ and τ (``imu.angle_gm_*``, ``gps.position_gm_*``). With
    ``correlated_errors`` false the c states are not modelled (σ² = 0 for them) and the
    sensors' correlated σ is added to their white noise instead.

    **Vibration.** The IMU's rates and specific force pass notches at 1/rev and 2/rev of
    the rotor speed (``vibration_notch``; below the Nyquist frequency) as they arrive,
    and the filter integrates and outputs the notched samples. Without the notches the
    rotor vibration integrates to bounded oscillations of the attitude and the velocity,
    added to the AHRS's and the GPS velocity's measurement noise
    (``vibration_variances``), and the estimated body rates carry it as the gyro does.
    The output's prediction over the IMU's latency uses the last (notched) sample.

    **Measurements** (Joseph-form updates, the error injected and reset):
    - GPS position and velocity, z_p = p + c_p + n_p, z_v = v + n_v: H = [I 0 0 0 0 0 I;
      0 I 0 0 0 0 0], R = diag(σ_p² I, (σ_v² + vibration) I).
      GPS arrives ``gps.latency_s`` late: the filter keeps the states and IMU samples of
      the last latency + 4 IMU periods, applies the fix at its sample time (every GPS
      time is an IMU sample time) and propagates again to the newest IMU sample, so the
      latency costs no accuracy.
    - the AHRS attitude z = rpy + c_a + n_a (with every IMU sample): residual
      ``Log(Rᵀ R(z − c_a))``, H = [0 0 I 0 0 E 0], R = E σ_n² Eᵀ + vibration (E maps
      roll-pitch-yaw errors to body angles).

    The first GPS fix and AHRS attitude set p and R (c at 0); their initial errors are
    correlated with c's (P0's cross terms −σ², capped by the prior).

    **Output** ``fuselage_state`` (12): [rpy, p, R ω, v], the newest estimate predicted
    from its IMU sample time to the current time with the last ω and f (the IMU's
    latency removed); ``covariance`` (441): P of δx (row-major, ERROR_STATE_NAMES);
    ``biases`` (6): [b_g; b_a]. The state waits for the first IMU and GPS samples (its
    outputs until then are the raw samples). ``health`` (3, 0/1): [IMU stale, GPS stale,
    GPS rejected]: no new (not bit-identical) sample for ``stale_periods`` periods beyond
    the sensor's latency, and the last ``gps_rejections_to_flag`` GPS fixes failed the χ²
    gate (NIS = rᵀ S⁻¹ r > ``gps_gate_chi2``; a rejected fix is not applied). While a sensor is stale
    the filter propagates on the rest; a fix older than the history (an extra latency) is
    dropped, so the GPS then counts as stale.

    .. pydrake_system::

        name: NavigationFilter
        input_ports:
        - imu_attitude
        - imu_body_rates
        - imu_specific_force
        - imu_sample_time
        - gps_position
        - gps_velocity
        - gps_sample_time
        output_ports:
        - fuselage_state
        - covariance
        - biases
        - health
    """

    def __init__(
        self,
        config: NavigationFilterConfig | None = None,
        *,
        imu: ImuConfig | None = None,
        gps: GpsConfig | None = None,
        gravity_m_s2: float = 9.81,
        rotor_speed_rad_s: float = DEFAULT_ROTOR_SPEED_RAD_S,
    ):
        super().__init__()
        self._config = config if config is not None else NavigationFilterConfig()
        self._config.validate()
        self._imu = imu if imu is not None else ImuConfig()
        self._gps = gps if gps is not None else GpsConfig()
        self._g_W = np.array([0.0, 0.0, -float(gravity_m_s2)])
        self._period_s = 1.0 / self._imu.rate_hz
        n_latency, _ = split_latency(self._gps.latency_s + self._imu.latency_s, self._period_s)
        self._history = n_latency + 4
        c, imu, gps = self._config, self._imu, self._gps
        self._rotor_speed_rad_s = float(rotor_speed_rad_s)
        attitude_vibration2, velocity_vibration2 = vibration_variances(imu, self._rotor_speed_rad_s)
        # The notches at hΩ (h = 1, 2) below the Nyquist frequency; with them the vibration
        # is removed, not added to the noise.
        nyquist = math.pi * imu.rate_hz
        frequencies = [h * self._rotor_speed_rad_s for h in (1, 2) if h * self._rotor_speed_rad_s < 0.99 * nyquist]
        self._notch = (
            np.array([nav_kernel.notch_coefficients(f, imu.rate_hz, c.vibration_notch_q) for f in frequencies]).reshape(
                -1, 5
            )
            if c.vibration_notch
            else np.zeros((0, 5))
        )
        if c.vibration_notch:
            attitude_vibration2, velocity_vibration2 = np.zeros(3), np.zeros(3)
        # The Gauss–Markov errors: [τ_a, σ_a², τ_p, σ_p²] modelled, or folded into the white noise.
        var_a, var_p = imu.angle_gm_std_rad**2, gps.position_gm_std_m**2
        modelled = c.correlated_errors
        self._gm = np.array(
            [
                imu.angle_gm_time_constant_s,
                var_a if modelled else 0.0,
                gps.position_gm_time_constant_s,
                var_p if modelled else 0.0,
            ]
        )
        white_p2 = gps.position_noise_std_m**2 + (0.0 if modelled else var_p)
        self._R_gps = np.diag([white_p2] * 3 + list(gps.velocity_noise_std_m_s**2 + velocity_vibration2))
        self._sigma_attitude2 = imu.angle_noise_std_rad**2 + (0.0 if modelled else var_a)
        self._attitude_extra = np.ascontiguousarray(attitude_vibration2)
        self._q_f = np.full(3, c.process_noise_scale * imu.accel_noise_std_m_s2**2)
        self._q_g = np.full(3, c.process_noise_scale * imu.gyro_noise_std_rad_s**2)
        self._P0 = np.diag(
            np.repeat(
                [
                    c.initial_position_std_m,
                    c.initial_velocity_std_m_s,
                    c.initial_attitude_std_rad,
                    max(imu.gyro_bias_std_rad_s, 1e-6),
                    max(imu.accel_bias_std_m_s2, 1e-5),
                    math.sqrt(self._gm[1]),
                    math.sqrt(self._gm[3]),
                ],
                3,
            )
            ** 2
        )
        # The first AHRS attitude and GPS fix set θ and p, so their errors start as minus the
        # sensors' correlated ones: Cov(δp, δc_p) = −σ_p², Cov(δθ, δc_a) ≈ −σ_a² (E ≈ I near
        # level), each capped by the prior's variance so that P0 stays positive semi-definite.
        for state, error, variance in ((_P, _CP, self._gm[3]), (_TH, _CA, self._gm[1])):
            cross = -min(variance, self._P0[state, state][0, 0]) * np.eye(3)
            self._P0[state, error], self._P0[error, state] = cross, cross
        ports = dict(
            imu_attitude=3,
            imu_body_rates=3,
            imu_specific_force=3,
            imu_sample_time=1,
            gps_position=3,
            gps_velocity=3,
            gps_sample_time=1,
        )
        self._in = {name: self.DeclareVectorInputPort(name, size) for name, size in ports.items()}
        # [initialised, last IMU time, last GPS time, entries in the history, fixes rejected
        # in a row, last fix applied or rejected at (s), the history's newest row]; the last
        # GPS values (6).
        self._status_index = self.DeclareDiscreteState(7)
        self._last_gps_index = self.DeclareDiscreteState(6)
        # The last raw IMU sample (9: a repeat of it is no new sample) and the notches' state
        # (notch, channel, 2).
        self._last_imu_index = self.DeclareDiscreteState(N_IMU)
        self._notch_index = self.DeclareDiscreteState(max(1, self._notch.shape[0] * 12))
        self._gps_period_s = 1.0 / self._gps.rate_hz
        # The history, a ring: row (newest + i) % history is the entry i IMU samples before
        # the newest, entry = [nominal (28), P (441), IMU sample (9)]. An update writes one
        # row in place (nothing shifts).
        self._entry_size = nav_kernel.ENTRY_SIZE
        self._history_index = self.DeclareDiscreteState(self._history * self._entry_size)
        # What the update publishes as it is (no callback): P of the newest entry, its biases.
        self._covariance_index = self.DeclareDiscreteState(N_ERROR * N_ERROR)
        self._biases_index = self.DeclareDiscreteState(6)
        # The filter's arithmetic, compiled (nav_kernel: the same numbers as NumPy's).
        nav_kernel.warm_up()
        self._bias_walks = (c.gyro_bias_walk_rad_s_sqrt_s**2, c.accel_bias_walk_m_s2_sqrt_s**2)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, 0.0, self._on_update)
        status, history = (
            self.discrete_state_ticket(self._status_index),
            self.discrete_state_ticket(self._history_index),
        )
        # The newest estimate predicted to the current time: it changes with time between
        # the updates, so it is computed when read (a compiled kernel), not held.
        self.DeclareVectorOutputPort(
            "fuselage_state",
            FUSELAGE_STATE_SIZE,
            self._calc_state,
            prerequisites_of_calc={status, history, self.time_ticket()},
        )
        self.DeclareStateOutputPort("covariance", self._covariance_index)
        self.DeclareStateOutputPort("biases", self._biases_index)
        self.DeclareVectorOutputPort("health", 3, self._calc_health, prerequisites_of_calc={status, self.time_ticket()})

    @property
    def config(self) -> NavigationFilterConfig:
        return self._config

    # -- entries of the history ---------------------------------------------------------
    def _entries(self, state_or_context) -> np.ndarray:
        """The history as rows, newest first (a copy)."""
        if hasattr(state_or_context, "get_discrete_state"):
            status = state_or_context.get_discrete_state(self._status_index).get_value()
            rows = state_or_context.get_discrete_state(self._history_index).get_value()
        else:
            status, rows = (
                state_or_context.get_value(self._status_index),
                state_or_context.get_value(self._history_index),
            )
        rows = rows.reshape(self._history, self._entry_size)
        return rows[(int(status[6]) + np.arange(self._history)) % self._history].copy()

    @staticmethod
    def _unpack(entry):
        nominal = entry[:N_NOMINAL]
        P = entry[N_NOMINAL : N_NOMINAL + N_ERROR * N_ERROR].reshape(N_ERROR, N_ERROR)
        return nominal, P, entry[N_NOMINAL + N_ERROR * N_ERROR :]

    @staticmethod
    def _pack(nominal, P, imu_sample):
        return np.concatenate([nominal, P.ravel(), imu_sample])

    def _imu_sample(self, context) -> np.ndarray:
        """The raw IMU sample [body rates, specific force, rpy] (a new array)."""
        return np.concatenate(
            [
                self._in["imu_body_rates"].Eval(context),
                self._in["imu_specific_force"].Eval(context),
                self._in["imu_attitude"].Eval(context),
            ]
        )

    def _notched(self, state, imu: np.ndarray, *, first: bool) -> np.ndarray:
        """``imu`` with its rates and specific force through the notches (in place)."""
        if self._notch.shape[0]:
            nav_kernel.notch_apply(self._notch, state.get_mutable_value(self._notch_index), imu[0:6], first)
        return imu

    # -- events -----------------------------------------------------------------------
    def _initialize(self, context, state):
        """The state from the first samples (the sensors write their first samples at
        initialisation, so the first periodic update can read them)."""
        imu = self._imu_sample(context)
        state.get_mutable_value(self._last_imu_index)[:] = imu
        imu = self._notched(state, imu, first=True)
        t = float(self._in["imu_sample_time"].Eval(context)[0])
        nominal = np.concatenate(
            [
                [t],
                self._in["gps_position"].Eval(context),
                self._in["gps_velocity"].Eval(context),
                rotation_WH(imu[6:9]).ravel(),
                np.zeros(12),
            ]
        )
        rows = state.get_mutable_value(self._history_index).reshape(self._history, self._entry_size)
        rows[:] = self._pack(nominal, self._P0, imu)
        gps_time = float(self._in["gps_sample_time"].Eval(context)[0])
        state.get_mutable_value(self._status_index)[:] = [1.0, t, gps_time, 1.0, 0.0, gps_time, 0.0]
        state.get_mutable_value(self._last_gps_index)[:] = self._gps_sample(context)
        self._publish(state, rows[0])

    def _gps_sample(self, context) -> np.ndarray:
        return np.concatenate([self._in["gps_position"].Eval(context), self._in["gps_velocity"].Eval(context)])

    def _publish(self, state, entry):
        state.get_mutable_value(self._covariance_index)[:] = entry[N_NOMINAL : N_NOMINAL + N_ERROR * N_ERROR]
        state.get_mutable_value(self._biases_index)[:] = entry[16:22]

    def _on_update(self, context, state):
        status = state.get_mutable_value(self._status_index)
        if status[0] < 0.5:
            self._initialize(context, state)
            return
        rows = state.get_mutable_value(self._history_index).reshape(self._history, self._entry_size)
        newest = int(status[6])
        changed = False
        imu_time = float(self._in["imu_sample_time"].Eval(context)[0])
        if imu_time > status[1] + 1e-9:  # a new sample time: read the sample
            imu = self._imu_sample(context)
            entry = rows[newest]
            last_imu = state.get_mutable_value(self._last_imu_index)
            if not np.array_equal(imu, last_imu):
                last_imu[:] = imu
                imu = self._notched(state, imu, first=False)
                newest = (newest - 1) % self._history  # the oldest row becomes the newest
                self._step(entry, imu, imu_time - entry[0], rows[newest])
                status[1], status[6] = imu_time, newest
                status[3] = min(status[3] + 1, self._history)
                changed = True
        gps_time = float(self._in["gps_sample_time"].Eval(context)[0])
        if gps_time > status[2] + 1e-9:
            gps = self._gps_sample(context)
            last_gps = state.get_mutable_value(self._last_gps_index)
            if not np.array_equal(gps, last_gps):
                outcome = self._gps_update(rows, newest, int(status[3]), gps_time, gps[0:3], gps[3:6])
                status[2] = gps_time
                if outcome is not None:  # applied or rejected (not dropped as too old)
                    status[4], status[5] = (status[4] + 1.0 if outcome == "rejected" else 0.0), gps_time
                    changed = changed or outcome == "applied"
                last_gps[:] = gps
        if changed:
            self._publish(state, rows[newest])

    def _step(self, entry, imu, dt: float, out):
        """The entry after ``entry`` (propagated with the new IMU sample over ``dt``, the
        attitude measured), written into ``out``."""
        if self._config.attitude_measurement:  # propagate and attitude_update, two kernel calls
            nominal, P, M, cos_angle = nav_kernel.step_prepare(
                entry, imu, dt, self._g_W, self._q_f, self._q_g, *self._bias_walks, self._gm
            )
            nav_kernel.step_finish(
                nominal,
                P,
                M,
                float(np.arccos(np.float64(cos_angle))),
                imu,
                self._sigma_attitude2,
                self._attitude_extra,
                out,
            )
            return
        nominal, P, previous = self._unpack(entry)
        nominal, P = self.propagate(nominal, P, previous, imu, dt)
        nav_kernel.pack(nominal, P, imu, out)

    def _gps_update(self, rows, newest: int, filled: int, gps_time: float, position, velocity):
        """Applies a GPS fix at its sample time within the history and propagates the
        entries after it again: "applied"; a fix that fails the gate: "rejected"; one older
        than the history is dropped: None. ``rows``: the history's ring (changed in place)."""
        order = (newest + np.arange(filled)) % self._history  # newest first
        matches = np.nonzero(np.abs(rows[order, 0] - gps_time) < 1e-6)[0]
        if matches.size == 0:
            return None
        j = int(matches[0])
        nominal, P, imu = self._unpack(rows[order[j]])
        if self.gps_nis(nominal, P, position, velocity) > self._config.gps_gate_chi2:
            return "rejected"
        nominal, P = self.gps_update(nominal, P, position, velocity)
        nav_kernel.pack(nominal, P, imu, rows[order[j]])
        for i in range(j - 1, -1, -1):  # newer entries, oldest first
            self._step(
                rows[order[i + 1]],
                rows[order[i], N_NOMINAL + N_ERROR * N_ERROR :].copy(),
                rows[order[i], 0] - rows[order[i + 1], 0],
                rows[order[i]],
            )
        return "applied"

    # -- the filter's maths (pure functions of their arguments; compiled in nav_kernel) ----
    def propagate(self, nominal, P, imu_previous, imu, dt: float):
        """(nominal, P) propagated over ``dt`` with the trapezoid of two IMU samples."""
        return nav_kernel.propagate(
            np.ascontiguousarray(nominal, float),
            np.ascontiguousarray(P, float),
            np.ascontiguousarray(imu_previous, float),
            np.ascontiguousarray(imu, float),
            float(dt),
            self._g_W,
            self._q_f,
            self._q_g,
            *self._bias_walks,
            self._gm,
        )

    def gps_update(self, nominal, P, position, velocity):
        """The filter's nominal state and covariance corrected by one GPS fix (position m,
        velocity m/s, both in W): (nominal, P)."""
        return nav_kernel.gps_update(
            np.ascontiguousarray(nominal, float),
            np.ascontiguousarray(P, float),
            np.ascontiguousarray(position, float),
            np.ascontiguousarray(velocity, float),
            self._R_gps,
        )

    def gps_nis(self, nominal, P, position, velocity) -> float:
        """The fix's normalised innovation squared rᵀ (H P Hᵀ + R)⁻¹ r (χ²(6) when consistent)."""
        return float(
            nav_kernel.gps_nis(
                np.ascontiguousarray(nominal, float),
                np.ascontiguousarray(P, float),
                np.ascontiguousarray(position, float),
                np.ascontiguousarray(velocity, float),
                self._R_gps,
            )
        )

    def attitude_update(self, nominal, P, rpy_measured):
        """The filter's nominal state and covariance corrected by the IMU's measured attitude
        ``rpy_measured`` (rad): (nominal, P)."""
        nominal, rpy = np.ascontiguousarray(nominal, float), np.ascontiguousarray(rpy_measured, float)
        M, cos_angle = nav_kernel.attitude_prepare(nominal, rpy)
        # NumPy's arccos (a SIMD routine, not libm's): the residual's angle as so3_log takes it.
        angle = float(np.arccos(np.float64(cos_angle)))
        return nav_kernel.attitude_finish(
            nominal, np.ascontiguousarray(P, float), M, angle, rpy, self._sigma_attitude2, self._attitude_extra
        )

    # -- outputs ------------------------------------------------------------------------
    def estimate(self, context):
        """(nominal state, P, the newest IMU sample) in this system's ``context``."""
        newest = int(context.get_discrete_state(self._status_index).GetAtIndex(6))
        start = newest * self._entry_size
        return self._unpack(
            context.get_discrete_state(self._history_index).get_value()[start : start + self._entry_size].copy()
        )

    def initialised(self, context) -> bool:
        """Whether the filter has taken its first samples (before that it outputs the raw ones)."""
        return bool(context.get_discrete_state(self._status_index).GetAtIndex(0) > 0.5)

    def _calc_state(self, context, output):
        values = context.get_discrete_state()
        status = values.get_value(self._status_index)
        if status[0] < 0.5:  # before the first update: the raw samples
            rpy = self._in["imu_attitude"].Eval(context)
            output.SetFromVector(
                np.concatenate(
                    [
                        rpy,
                        self._in["gps_position"].Eval(context),
                        rotation_WH(rpy) @ self._in["imu_body_rates"].Eval(context),
                        self._in["gps_velocity"].Eval(context),
                    ]
                )
            )
            return
        start = int(status[6]) * self._entry_size
        entry = values.get_value(self._history_index)[start : start + self._entry_size]
        nav_kernel.predict(entry, context.get_time(), self._g_W, output.get_mutable_value())

    def health(self, context) -> np.ndarray:
        """[IMU stale, GPS stale, GPS rejected] (0/1) in this system's ``context``."""
        status = context.get_discrete_state(self._status_index).CopyToVector()
        if status[0] < 0.5:
            return np.zeros(3)
        t, n = context.get_time(), self._config.stale_periods
        imu_stale = t - status[1] > self._imu.latency_s + n * self._period_s + 1e-9
        gps_stale = t - status[5] > self._gps.latency_s + n * self._gps_period_s + 1e-9
        rejected = status[4] >= self._config.gps_rejections_to_flag
        return np.array([float(imu_stale), float(gps_stale), float(rejected)])

    def _calc_health(self, context, output):
        output.SetFromVector(self.health(context))


@dataclass
class TargetTrackerConfig:
    """Tuning of the target tracker (the grasp point and the fixing relative to the helicopter)."""

    # Random walk of each point in W, m/√s: the pole stands still until it is pulled.
    target_walk_m_sqrt_s: float = 0.01
    # Random walk of the navigation filter's velocity error, m/s/√s (it follows the GPS
    # velocity's noise over seconds), and its initial standard deviation, m/s.
    velocity_error_walk_m_s_sqrt_s: float = 0.02
    initial_velocity_error_std_m_s: float = 0.03
    # A point whose last frame is older than this (s) is stale: its ``valid`` drops to 0.
    max_age_s: float = 0.5
    # Initial standard deviation of a point's first frame, m (per axis, added to the
    # frame's own noise).
    initial_std_m: float = 0.02

    def validate(self, path: str = "tracker") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        for name in (
            "target_walk_m_sqrt_s",
            "velocity_error_walk_m_s_sqrt_s",
            "initial_velocity_error_std_m_s",
            "initial_std_m",
        ):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        check_positive(f"{path}.max_age_s", self.max_age_s)
        check_sensor_limits(path, self, "tracker")


# The tracker's points: (camera-frame input, its tracking flag, outputs p, v, valid).
_TRACKED_POINTS = (
    ("p_CT", "tracking", "p_HT", "v_HT", "valid"),
    ("p_CF", "fixing_tracking", "p_HF", "v_HF", "fixing_valid"),
)
_N_TRACKER = 3 * len(_TRACKED_POINTS) + 3


class TargetTracker(LeafSystem):
    """The grasp point T and the fixing's top F relative to the helicopter, in H, from the
    camera tracker's frames carried between them with the inertial motion of H, so that
    the arm reaches (T) and pulls (relative to F, fixed in the world) by vision (paper
    sec. III: "x_d and ẋ_d are provided by the visual tracking"), and the GPS position
    never enters its targets.

    One Kalman filter over x = [p_HT, p_HF (in H, m), b (the navigation filter's velocity
    error in W, m/s: v_true = v̂ − b)]. Model: the points are fixed in W up to a random
    walk (``target_walk_m_sqrt_s``), b is a random walk. At every update (period Δt,
    the navigation filter's rate) each point is carried from the previous pose of H to
    the current one with the estimated rotation and velocity, never the position:
    ``p ← R_WHᵀ (R'_WH p − (v̂_WH − b) Δt)`` (primes: the previous update). A frame
    (``p_C`` in the camera frame C, exposed at ``vision_sample_time``) is put into H with
    the camera mount, ``z = p_HC + R_HC p_C``, and carried from the pose at its exposure
    (kept over the vision latency τ) to now with the integral d of v̂:
    ``z' = R_WHᵀ (R_WH,then z + d_then − d_now) = p − R_WHᵀ b τ + n`` (d overshoots the
    true displacement by b τ; a point's first frame starts at ``z' + R_WHᵀ b τ``), fused with
    R = σ_p² I + σ_θ² |z|² (I − ẑẑᵀ) (position and camera-orientation noise of
    ``sensors.vision``; the orientation error common to both points of a frame is
    treated as independent). The two points observe b together, so a slowly wrong
    velocity (the GPS velocity's noise through the navigation filter) is estimated
    instead of carried into the targets. Frames where a point is not tracked are ignored
    for that point; a point enters the filter with its first frame.

    Outputs: ``p_HT`` / ``p_HF`` (3, m, in H); ``v_HT`` / ``v_HF`` (3, m/s, in H: the
    rate of the point for a point fixed in W, ``−R_WHᵀ (v̂_WH − b) − u × p``);
    ``valid`` / ``fixing_valid`` (1: a frame of the point was fused less than
    ``max_age_s`` ago); ``covariance`` (9, of p_HT).

    .. pydrake_system::

        name: TargetTracker
        input_ports:
        - p_CT
        - tracking
        - p_CF
        - fixing_tracking
        - vision_sample_time
        - fuselage_state
        output_ports:
        - p_HT
        - v_HT
        - valid
        - p_HF
        - v_HF
        - fixing_valid
        - covariance
    """

    def __init__(
        self,
        X_HC,
        config: TargetTrackerConfig | None = None,
        *,
        vision: VisionConfig | None = None,
        period_s: float = 0.005,
    ):
        super().__init__()
        self._config = config if config is not None else TargetTrackerConfig()
        self._config.validate()
        self._vision = vision if vision is not None else VisionConfig()
        self._R_HC = np.asarray(X_HC.rotation().matrix(), float)
        self._p_HC = np.asarray(X_HC.translation(), float)
        self._period_s = float(period_s)
        n, _ = split_latency(self._vision.latency_s, self._period_s)
        self._history = n + 4
        ports = dict(
            p_CT=3, tracking=1, p_CF=3, fixing_tracking=1, vision_sample_time=1, fuselage_state=FUSELAGE_STATE_SIZE
        )
        self._in = {name: self.DeclareVectorInputPort(name, size) for name, size in ports.items()}
        points = len(_TRACKED_POINTS)
        # [sample time of the last frame seen, poses recorded, per point: initialised,
        #  time of its last fused frame]
        self._status_index = self.DeclareDiscreteState(np.r_[-math.inf, 0.0, np.tile([0.0, -math.inf], points)])
        # [x (9), P (81)]
        P0 = np.zeros((_N_TRACKER, _N_TRACKER))
        P0[-3:, -3:] = self._config.initial_velocity_error_std_m_s**2 * np.eye(3)
        self._filter_index = self.DeclareDiscreteState(np.r_[np.zeros(_N_TRACKER), P0.ravel()])
        # Poses of H, newest first: [t, R_WH (9), d_W (3)], d_W the integral of v̂_WH (a
        # displacement of H relative to an arbitrary origin, free of the GPS position).
        self._poses_index = self.DeclareDiscreteState(self._history * 13)
        nav_kernel.warm_up()  # the carry is compiled
        self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, 0.0, self._on_update)
        state = {self.all_state_ticket()}
        for i, (_, _, p_name, v_name, valid_name) in enumerate(_TRACKED_POINTS):
            self.DeclareVectorOutputPort(p_name, 3, self._position_calc(i), prerequisites_of_calc=state)
            self.DeclareVectorOutputPort(
                v_name, 3, self._velocity_calc(i), prerequisites_of_calc=state | {self._in["fuselage_state"].ticket()}
            )
            self.DeclareVectorOutputPort(
                valid_name, 1, self._valid_calc(i), prerequisites_of_calc=state | {self.time_ticket()}
            )
        self.DeclareVectorOutputPort(
            "covariance",
            9,
            lambda c, o: o.SetFromVector(self._filter(c)[1][0:3, 0:3].ravel()),
            prerequisites_of_calc=state,
        )

    def _filter(self, context):
        v = context.get_discrete_state(self._filter_index).CopyToVector()
        return v[:_N_TRACKER], v[_N_TRACKER:].reshape(_N_TRACKER, _N_TRACKER)

    def _position_calc(self, i):
        return lambda context, output: output.SetFromVector(
            context.get_discrete_state(self._filter_index).get_value()[3 * i : 3 * i + 3]
        )

    def _velocity_calc(self, i):
        def calc(context, output):
            x = context.get_discrete_state(self._filter_index).get_value()[:_N_TRACKER]
            s = self._in["fuselage_state"].Eval(context)
            R_WH, u = body_rates(s)
            # cross3: numpy.cross's arithmetic (two products, one difference) without its overhead
            output.SetFromVector(-R_WH.T @ (s[9:12] - x[-3:]) - cross3(u, x[3 * i : 3 * i + 3]))

        return calc

    def _valid_calc(self, i):
        def calc(context, output):
            status = context.get_discrete_state(self._status_index).get_value()
            initialised, fused_time = status[2 + 2 * i] > 0.5, status[3 + 2 * i]
            fresh = initialised and context.get_time() - fused_time <= self._config.max_age_s
            output.SetFromVector([1.0 if fresh else 0.0])

        return calc

    def _measurement_noise(self, z) -> np.ndarray:
        v = self._vision
        distance2 = float(z @ z)
        direction = z / math.sqrt(distance2) if distance2 > 0 else np.zeros(3)
        return v.position_noise_std_m**2 * np.eye(3) + v.orientation_noise_std_rad**2 * distance2 * (
            np.eye(3) - np.outer(direction, direction)
        )

    def _on_update(self, context, state):
        status = state.get_mutable_value(self._status_index)
        v = state.get_mutable_value(self._filter_index)
        x, P = v[:_N_TRACKER], v[_N_TRACKER:].reshape(_N_TRACKER, _N_TRACKER)
        s = self._in["fuselage_state"].Eval(context)
        t, R_WH = context.get_time(), rotation_WH(s[0:3])
        poses = state.get_mutable_value(self._poses_index).reshape(self._history, 13)
        if status[1] < 0.5:  # the first update: no previous pose
            poses[:] = np.concatenate([[t], R_WH.ravel(), np.zeros(3)])
            status[1] = 1.0
        previous_R, previous_d, dt = poses[0, 1:10].reshape(3, 3).copy(), poses[0, 10:13].copy(), t - poses[0, 0]
        d_W = previous_d + s[9:12] * dt
        poses[1:] = poses[:-1]  # newest first (NumPy buffers the overlap)
        poses[0, 0], poses[0, 1:10], poses[0, 10:13] = t, R_WH.ravel(), d_W
        x, P = self._carry(x, P, status, R_WH, previous_R, s[9:12], dt)
        frame_time = float(self._in["vision_sample_time"].Eval(context)[0])
        if frame_time > status[0] + 1e-9:
            status[0] = frame_time
            for i, (p_input, flag, *_) in enumerate(_TRACKED_POINTS):
                if self._in[flag].Eval(context)[0] > 0.5:
                    x, P = self._fuse(i, x, P, status, poses, frame_time, self._in[p_input].Eval(context), R_WH, d_W, t)
        v[:_N_TRACKER] = x
        v[_N_TRACKER:] = P.ravel()

    def _carry(self, x, P, status, R_WH, previous_R, v_W, dt):
        """The points carried from the previous pose of H to the current one (compiled:
        ``nav_kernel.tracker_carry``)."""
        c = self._config
        return nav_kernel.tracker_carry(
            np.ascontiguousarray(x, float),
            np.ascontiguousarray(P, float),
            float(status[2]),
            float(status[4]),
            R_WH,
            np.ascontiguousarray(previous_R),
            np.ascontiguousarray(v_W, float),
            float(dt),
            c.target_walk_m_sqrt_s**2,
            c.velocity_error_walk_m_s_sqrt_s**2,
        )

    def _fuse(self, i, x, P, status, poses, frame_time, p_C, R_WH, d_W, t):
        """The frame of point ``i`` seen at ``frame_time`` carried to now and fused (or,
        for the point's first frame, its initial estimate)."""
        matches = np.nonzero(np.abs(poses[:, 0] - frame_time) < 1e-6)[0]
        if matches.size == 0:
            return x, P
        R_then, d_then = poses[matches[0], 1:10].reshape(3, 3), poses[matches[0], 10:13]
        z_then = self._p_HC + self._R_HC @ p_C
        z = R_WH.T @ (R_then @ z_then + d_then - d_W)
        R_meas = R_WH.T @ R_then @ self._measurement_noise(z_then) @ R_then.T @ R_WH
        block = slice(3 * i, 3 * i + 3)
        H = np.zeros((3, _N_TRACKER))
        H[:, block] = np.eye(3)
        H[:, -3:] = -R_WH.T * (t - frame_time)  # z' = p − R_WHᵀ b τ: d ran ahead by b τ
        x, P = x.copy(), P.copy()
        if status[2 + 2 * i] < 0.5:  # the point's first frame: its estimate starts there
            x[block] = z - H[:, -3:] @ x[-3:]
            P[block, :], P[:, block] = 0.0, 0.0
            P[block, block] = R_meas + self._config.initial_std_m**2 * np.eye(3)
        else:
            S = H @ P @ H.T + R_meas
            K = np.linalg.solve(S, H @ P).T
            x = x + K @ (z - H @ x)
            I_KH = np.eye(_N_TRACKER) - K @ H
            P = I_KH @ P @ I_KH.T + K @ R_meas @ K.T
        status[2 + 2 * i], status[3 + 2 * i] = 1.0, frame_time
        return x, 0.5 * (P + P.T)
