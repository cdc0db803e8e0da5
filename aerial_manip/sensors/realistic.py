"""Sensors of the aerial manipulator, realistic forms (simulation diagrams only).

Each sensor samples its input at a fixed rate, delays the sample by a latency,
and adds Gaussian noise and a bias drawn from a seeded generator: the attitude/IMU
unit and GPS of the helicopter, the F/T sensor between arm base and fuselage
(with a first-order low-pass), the LWR joint position/velocity/torque sensors,
and the camera tracker that reports the target relative to the camera.

**Float-only.** These are plain ``LeafSystem`` s (``double`` only, no scalar
conversion) with discrete state. They belong in *simulation* diagrams; an
analysis diagram keeps the ideal forms of ``aerial_manip.sensors.ideal``: ``Linearize``
refuses a non-templated system, and aborts the process on mixed discrete and
continuous state (FACTS.md).

**Timing.** With ``T = 1 / rate_hz`` the input is sampled at ``t_k = k T``. The
latency is implemented exactly, not rounded: ``latency_s = n T + r``
(``0 <= r < T``) keeps the last ``n + 1`` samples in a ring buffer (discrete state,
written in place: a sample costs no shifting or copying), and the sample
taken at ``t_k`` becomes the output at ``t_k + latency_s`` (a second periodic
event at offset ``r`` when ``r > 0``; one event at ``t_k`` when the latency is a
whole number of periods, within 1e-9 of a period). Outputs are held between
updates (zero-order hold) and are discrete state, so no output depends directly
on an input (no algebraic loops). Drake semantics: an update at time ``t`` is
visible for times after ``t``; a logger that publishes exactly at ``t`` still
reads the previous value. At initialisation the buffer is filled with the
initial sample, so for ``t < latency_s`` the sensor reports the initial value
(no start-up jump from zero).

**Noise.** Noise sample ``k`` (the ``k``-th output update) is a pure function of
``(seed, sensor, k)``: standard normals from ``numpy.random.default_rng`` seeded
with ``[seed, crc32(sensor), k // block]``. The same seed gives bit-identical
outputs (for the same NumPy), whatever else the diagram contains and however
often a context is re-simulated; different seeds differ. Two instances of one
sensor class with the same seed draw the same noise; give them different seeds.

**Correlated errors.** The AHRS attitude and the GPS position also carry a first-order
Gauss–Markov error per axis, ``c_k = φ c_{k−1} + σ √(1 − φ²) m_k`` with ``φ = exp(−T/τ)``
and ``m_k`` the standard normals of the stream ``<sensor>.gm`` (sample ``k`` as above),
started from its stationary distribution (``c_0 = σ m_0``), so every output has the
stated σ and the autocorrelation ``exp(−|Δt|/τ)``. It is discrete state: a re-simulation
from a new context gives the same outputs. It steps at every output update, faults or
not (a dropout does not stop the error's clock); a noise fault scales the white part only.

**Faults** (``faults``: ``faults.FaultWindow`` s, from a mission file's ``faults:``; the
kinds in ``aerial_manip/physics/faults.py``) act on the outputs, so that every consumer sees them
only as measurements: a *dropout* writes nothing (outputs and ``sample_time`` held), a
*freeze* holds the outputs while ``sample_time`` advances, a *bias* adds a step and a
*drift* a ramp to the primary channel, a *noise* burst scales the noise draw, a
*saturation* clips the primary channel, an *occlusion* clears the vision flags, all judged
at the time the sample was taken; an extra *latency* outputs the sample taken whole
periods earlier (the buffer is deeper by that many samples), judged at output time.
"""

import copy
import math
import zlib
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import LeafSystem

from aerial_manip.core.config import (
    ROTOR_BLADES,
    check_at_most,
    check_finite_vector,
    check_positive,
    check_sensor_limits,
    fail,
)
from aerial_manip.core.frames import (
    ARM_STATE_SIZE,
    FUSELAGE_STATE_SIZE,
    NUM_ARM_JOINTS,
    body_rates,
    rotation_WH,
    rpy_from_rotation,
)
from aerial_manip.physics.faults import FaultWindow
from aerial_manip.sensors import sensor_kernel

__all__ = [
    "ImuConfig",
    "GpsConfig",
    "FtSensorConfig",
    "JointSensorConfig",
    "VisionConfig",
    "SensorsConfig",
    "ImuSensor",
    "GpsSensor",
    "RealisticForceTorqueSensor",
    "JointSensors",
    "VisionSensor",
    "CameraPose",
    "split_latency",
]


def _check_rate_and_latency(path: str, rate_hz: float, latency_s: float) -> None:
    check_positive(f"{path}.rate_hz", rate_hz)
    check_positive(f"{path}.latency_s", latency_s, allow_zero=True)


# ---------------------------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------------------------


@dataclass
class ImuConfig:
    """Attitude/IMU unit on the fuselage, at Ho (an AHRS: attitude estimate, gyro rates
    and accelerometer specific force).

    Values of an Xsens MTi-200/300/G-700-class unit (MTi user manual MT0605P,
    sec. 4.3; MTi-1 datasheet for the gyro noise density; MTi-300 datasheet for the
    accelerometer). The attitude's error is what an AHRS's is: slow (a Gauss–Markov
    process of the datasheet's σ, the unit's own filter drifting with the accelerations
    it mistakes for gravity) over a small sample-to-sample scatter. The rates and the
    specific force carry the rotor's 1/rev and 2/rev vibration, which the rigid-body
    plant does not (its displacement, amplitude A/(hΩ)² < 0.1 mm and A/(hΩ) < 0.05 mrad,
    is below every other error of the truth the figures are measured against).
    """

    # Output rate, Hz. AHRS units output 100–400 Hz; 200 Hz is well above the
    # 20–40 Hz rotor torque bandwidth (paper sec. IV).
    rate_hz: float = 200.0
    # Latency from motion to output, s: one sample at 200 Hz (filter + serial transfer).
    latency_s: float = 0.005
    # White (sample-to-sample) roll/pitch/yaw noise, rad (1σ): the gyro's angle random
    # walk (0.007 °/√s, MTi-1) over the AHRS's ~1 s fusion horizon, 0.007° = 1.2e-4 rad.
    angle_noise_std_rad: float = 1.2e-4
    # Correlated roll/pitch/yaw error, rad (1σ per angle, first-order Gauss–Markov):
    # 0.3°, the MTi's dynamic roll/pitch accuracy (typ.; its heading is quoted at 1°,
    # kept at 0.3° here).
    angle_gm_std_rad: float = 0.005236
    # Its correlation time, s: 10–100 s, the time constant of an AHRS's tilt
    # correction by gravity; 30 s. Bounded by MAX_GM_TIME_CONSTANT_S.
    angle_gm_time_constant_s: float = 30.0
    # Gyro white noise, rad/s (1σ): density 0.007 °/s/√Hz over the 100 Hz Nyquist band
    # = 0.07 °/s.
    gyro_noise_std_rad_s: float = 0.0012
    # Known constant gyro bias, rad/s, in H (added to the drawn part below).
    gyro_bias_rad_s: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Standard deviation of the constant gyro bias drawn once per seed, rad/s (1σ per
    # axis): ~0.1 °/s residual after the unit's own bias estimation (turn-on
    # repeatability before it is up to ±0.5 °/s, Xsens).
    gyro_bias_std_rad_s: float = 0.002
    # Accelerometer white noise, m/s² (1σ): density 60 µg/√Hz over the 100 Hz Nyquist
    # band = 0.006 m/s² (MTi-300).
    accel_noise_std_m_s2: float = 0.006
    # Known constant accelerometer bias, m/s², in H (added to the drawn part below).
    accel_bias_m_s2: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Standard deviation of the constant accelerometer bias drawn once per seed, m/s²
    # (1σ per axis): ~1 mg left after calibration (in-run bias stability 15 µg).
    accel_bias_std_m_s2: float = 0.01
    # Rotor vibration at the IMU, amplitudes (0-peak) per axis of H of sinusoids at 1/rev
    # and 2/rev of the rotor speed, phases drawn once per seed. Specific force, m/s²:
    # the rotor track-and-balance limit of 0.2 in/s (5.1 mm/s) vibration velocity at
    # 1/rev, times Ω = 104.7 rad/s, 0.53 m/s² on every axis; at 2/rev (the two-blade
    # rotor's blade passage) the same velocity, 1.06 m/s² vertically and half of that
    # sideways. An isolated IMU mount passes these frequencies (16.7 and 33 Hz, below a
    # typical isolator's corner) and the 200 Hz samples resolve them (no aliasing).
    vibration_accel_1rev_m_s2: list[float] = field(default_factory=lambda: [0.53, 0.53, 0.53])
    vibration_accel_2rev_m_s2: list[float] = field(default_factory=lambda: [0.53, 0.53, 1.06])
    # Body rates, rad/s: the same 5.1 mm/s as a rocking of the fuselage about its centre
    # of mass with ~1 m lever arm, 0.005 rad/s in roll and pitch, less in yaw.
    vibration_gyro_1rev_rad_s: list[float] = field(default_factory=lambda: [0.005, 0.005, 0.002])
    vibration_gyro_2rev_rad_s: list[float] = field(default_factory=lambda: [0.005, 0.005, 0.002])

    def validate(self, path: str = "sensors.imu") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        _check_rate_and_latency(path, self.rate_hz, self.latency_s)
        for name in (
            "angle_noise_std_rad",
            "angle_gm_std_rad",
            "gyro_noise_std_rad_s",
            "gyro_bias_std_rad_s",
            "accel_noise_std_m_s2",
            "accel_bias_std_m_s2",
        ):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        _check_time_constant(f"{path}.angle_gm_time_constant_s", self.angle_gm_time_constant_s)
        check_finite_vector(f"{path}.gyro_bias_rad_s", self.gyro_bias_rad_s, 3)
        check_finite_vector(f"{path}.accel_bias_m_s2", self.accel_bias_m_s2, 3)
        for name in VIBRATION_FIELDS:
            check_finite_vector(f"{path}.{name}", getattr(self, name), 3)
            if any(value < 0.0 for value in getattr(self, name)):
                fail(f"{path}.{name}", f"amplitudes must be >= 0, got {getattr(self, name)}")
        check_sensor_limits(path, self, "imu")

    def vibration_amplitudes(self) -> np.ndarray:
        """(2, 6): rows 1/rev, 2/rev; columns the body rates (rad/s), then the specific
        force (m/s²), in H."""
        return np.array(
            [
                np.r_[self.vibration_gyro_1rev_rad_s, self.vibration_accel_1rev_m_s2],
                np.r_[self.vibration_gyro_2rev_rad_s, self.vibration_accel_2rev_m_s2],
            ],
            float,
        )


# The rotor speed of an IMU built without one, rad/s: the airframes' (both 104.7, 1000 rpm).
DEFAULT_ROTOR_SPEED_RAD_S = ROTOR_BLADES["main_tail"].speed_rad_s
# The IMU's vibration amplitudes (ImuConfig), each a 3-vector in H.
VIBRATION_FIELDS = (
    "vibration_accel_1rev_m_s2",
    "vibration_accel_2rev_m_s2",
    "vibration_gyro_1rev_rad_s",
    "vibration_gyro_2rev_rad_s",
)
# The longest correlation time of a Gauss–Markov error, s: a day. Any longer is a constant
# over every run here (a mission lasts a minute); the lower bound is > 0 (a τ below the
# sample period is white noise, which is allowed: φ = exp(−T/τ) → 0).
MAX_GM_TIME_CONSTANT_S = 86400.0


def _check_time_constant(path: str, value: float) -> None:
    check_positive(path, value)
    check_at_most(path, value, MAX_GM_TIME_CONSTANT_S, why="s; a day: a constant over any run")


@dataclass
class GpsConfig:
    """GPS receiver on the fuselage: position and velocity of H in W (RTK class).

    The antenna is taken at the origin of H (no lever arm). The position error is a
    white part per fix beside a slow Gauss–Markov part (the unmodelled multipath and
    atmosphere of RTK, correlated over minutes: 13–37 min for network RTK, Odolinski
    2012, GPS Solutions 16:147; ~20 min in carrier-phase relative positioning,
    El-Rabbany & Kleusberg 2003, J. Surv. Eng. 129:28). Together they keep the 2 cm per
    axis of the earlier all-white model: √(0.018² + 0.009²) = 2.0 cm, most of it slow.
    """

    # Output rate, Hz: 10 Hz, the common RTK navigation rate (Trimble 5700 max 10 Hz;
    # Ashtech Z "Fast RTK" up to 10 Hz).
    rate_hz: float = 10.0
    # Latency, s: "less than 50 milliseconds" in Ashtech's Fast RTK mode.
    latency_s: float = 0.05
    # White position noise per axis and fix, m (1σ).
    position_noise_std_m: float = 0.009
    # Correlated position error per axis, m (1σ, first-order Gauss–Markov), and its
    # correlation time, s (15 min; at most MAX_GM_TIME_CONSTANT_S).
    position_gm_std_m: float = 0.018
    position_gm_time_constant_s: float = 900.0
    # Velocity noise per axis, m/s (1σ): Doppler velocity, 0.05 m/s (white: the Doppler
    # is measured anew at every epoch).
    velocity_noise_std_m_s: float = 0.05

    def validate(self, path: str = "sensors.gps") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        _check_rate_and_latency(path, self.rate_hz, self.latency_s)
        for name in ("position_noise_std_m", "position_gm_std_m", "velocity_noise_std_m_s"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        _check_time_constant(f"{path}.position_gm_time_constant_s", self.position_gm_time_constant_s)
        check_sensor_limits(path, self, "gps")


@dataclass
class FtSensorConfig:
    """Six-axis force/torque sensor between fuselage and arm base (frame m).

    Wrench order as the ideal sensor: ``[T_inter (N m); F_inter (N)]``. The noise
    figures are illustrative, a few counts of a strain-gauge sensor sized for the
    157 N arm weight plus interaction forces (ATI Delta/Gamma class).
    """

    # Output rate, Hz: 1 kHz, the rate of the compensator's input (EtherCAT/Net-F/T class).
    rate_hz: float = 1000.0
    # Latency, s: one sample (conversion + bus transfer).
    latency_s: float = 0.001
    # Force noise per axis, N (1σ), after the low-pass.
    force_noise_std_N: float = 0.2
    # Torque noise per axis, N m (1σ), after the low-pass.
    torque_noise_std_N_m: float = 0.02
    # Constant force bias (zero after the pre-flight tare), N, in m.
    force_bias_N: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Constant torque bias, N m, in m.
    torque_bias_N_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Cutoff of the first-order low-pass, Hz: above the 20–40 Hz rotor torque
    # bandwidth (paper sec. IV) so that the compensator C is not slowed down.
    cutoff_hz: float = 50.0

    def validate(self, path: str = "sensors.ft") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        _check_rate_and_latency(path, self.rate_hz, self.latency_s)
        for name in ("force_noise_std_N", "torque_noise_std_N_m"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        check_finite_vector(f"{path}.force_bias_N", self.force_bias_N, 3)
        check_finite_vector(f"{path}.torque_bias_N_m", self.torque_bias_N_m, 3)
        check_sensor_limits(path, self, "ft")
        check_positive(f"{path}.cutoff_hz", self.cutoff_hz)
        if math.isfinite(self.rate_hz) and self.cutoff_hz >= self.rate_hz / 2:
            fail(
                f"{path}.cutoff_hz",
                f"must be below the Nyquist frequency rate_hz / 2 = {self.rate_hz / 2}, got {self.cutoff_hz}",
            )


@dataclass
class JointSensorConfig:
    """LWR joint sensors: link position, velocity and joint torque of joints 1..7.

    Illustrative values for the LWR's 1 kHz joint electronics.
    """

    # Output rate, Hz: 1 kHz, the LWR's joint control cycle.
    rate_hz: float = 1000.0
    # Latency, s: one control cycle.
    latency_s: float = 0.001
    # Joint position noise, rad (1σ): 5e-5 rad ~ 0.05 mm at 1 m reach, the order of
    # the LWR's repeatability.
    position_noise_std_rad: float = 5e-5
    # Joint velocity noise, rad/s (1σ): filtered derivative of the position.
    velocity_noise_std_rad_s: float = 0.005
    # Joint torque noise, N m (1σ): strain-gauge joint torque sensors.
    torque_noise_std_N_m: float = 0.2

    def validate(self, path: str = "sensors.joints") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        _check_rate_and_latency(path, self.rate_hz, self.latency_s)
        for name in ("position_noise_std_rad", "velocity_noise_std_rad_s", "torque_noise_std_N_m"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        check_sensor_limits(path, self, "joints")


@dataclass
class VisionConfig:
    """Camera tracker of the target (paper sec. I and V: tracking switched on at the
    target area). Optical axis +z of the camera frame C (Drake's camera convention)."""

    # Frame rate, Hz: 25 Hz (PAL-class video).
    rate_hz: float = 25.0
    # Latency from exposure to result, s: two frames (exposure, transfer, tracking).
    latency_s: float = 0.08
    # Position noise per axis of p_CT, m (1σ): ~1 cm at a few metres (stereo/model tracker).
    position_noise_std_m: float = 0.01
    # Camera orientation error, rad (1σ per axis of a random rotation applied to p_CT):
    # 0.3°, the attitude-estimate class of the IMU.
    orientation_noise_std_rad: float = 0.005
    # Half-angle of the (circular) field-of-view cone about +z_C, deg: a 60° lens.
    fov_half_angle_deg: float = 30.0
    # Largest distance at which the tracker locks, m.
    max_range_m: float = 10.0

    def validate(self, path: str = "sensors.vision") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        _check_rate_and_latency(path, self.rate_hz, self.latency_s)
        for name in ("position_noise_std_m", "orientation_noise_std_rad"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        check_sensor_limits(path, self, "vision")
        if not (math.isfinite(self.fov_half_angle_deg) and 0.0 < self.fov_half_angle_deg <= 90.0):
            fail(f"{path}.fov_half_angle_deg", f"must be in (0, 90], got {self.fov_half_angle_deg}")
        check_positive(f"{path}.max_range_m", self.max_range_m)


@dataclass
class SensorsConfig:
    """The realistic sensors of a simulation and the seed of their noise."""

    imu: ImuConfig = field(default_factory=ImuConfig)
    gps: GpsConfig = field(default_factory=GpsConfig)
    ft: FtSensorConfig = field(default_factory=FtSensorConfig)
    joints: JointSensorConfig = field(default_factory=JointSensorConfig)
    vision: VisionConfig = field(default_factory=VisionConfig)
    # Seed of every noise and bias draw (each sensor its own stream), integer >= 0.
    seed: int = 0

    def validate(self, path: str = "sensors") -> "SensorsConfig":
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range. Returns self."""
        self.imu.validate(f"{path}.imu")
        self.gps.validate(f"{path}.gps")
        self.ft.validate(f"{path}.ft")
        self.joints.validate(f"{path}.joints")
        self.vision.validate(f"{path}.vision")
        _check_seed(f"{path}.seed", self.seed)
        return self


def _check_seed(path: str, seed) -> None:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        fail(path, f"must be an integer >= 0, got {seed!r}")


# ---------------------------------------------------------------------------------------------
# Machinery shared by the sensors
# ---------------------------------------------------------------------------------------------


def split_latency(latency_s: float, period_s: float) -> tuple[int, float]:
    """``latency_s = n · period_s + r`` with ``0 <= r < period_s``: returns ``(n, r)``.

    A latency within 1e-9 periods of a whole number of periods gives ``r = 0``.
    """
    ratio = latency_s / period_s
    whole = round(ratio)
    if abs(ratio - whole) <= 1e-9 * max(1.0, ratio):
        return int(whole), 0.0
    n = math.floor(ratio)
    return n, latency_s - n * period_s


class _GaussianStream:
    """Standard normal vectors indexed by an integer ``k``, a pure function of
    ``(seed, stream, k)`` (generated in blocks; the last block is cached)."""

    _BLOCK = 512

    def __init__(self, seed: int, stream: str, size: int):
        self._entropy = (int(seed), zlib.crc32(stream.encode()))
        self._size = size
        self._block_index = -1
        self._block = np.empty((0, size))

    def __call__(self, k: int) -> np.ndarray:
        block_index, row = divmod(int(k), self._BLOCK)
        if block_index != self._block_index:
            rng = np.random.default_rng([*self._entropy, block_index])
            self._block = rng.standard_normal((self._BLOCK, self._size))
            self._block_index = block_index
        return self._block[row]


class _SampledSensor(LeafSystem):
    """Sample → (condition) → delay buffer → noise/bias → held outputs.

    Subclasses declare their input ports and implement ``_measure`` (the true
    sample, from the inputs) and ``_emit`` (outputs from the delayed sample and the
    noise draw); ``_condition`` (default: identity) may filter the samples. Every sensor
    also has the output ``sample_time`` (1, s): when the sample behind the current
    outputs was taken, so that a consumer knows a new sample from a held one and its age.
    """

    # The primary channel that a bias, drift or saturation fault acts on: (output, slice).
    _FAULT_CHANNELS: tuple = ()

    def __init__(
        self,
        *,
        rate_hz: float,
        latency_s: float,
        sample_size: int,
        outputs: dict[str, int],
        noise_size: int,
        seed: int,
        stream: str,
        faults: tuple[FaultWindow, ...] = (),
        memory_size: int = 0,
        gm_std=(),
        gm_time_constant_s: float = math.inf,
    ):
        LeafSystem.__init__(self)
        _check_seed("seed", seed)
        self._no_noise = np.zeros(0)
        self._period_s = 1.0 / rate_hz
        self._latency_s = float(latency_s)
        self._delay_samples, self._output_offset_s = split_latency(latency_s, self._period_s)
        self._sample_size = sample_size
        self._noise = _GaussianStream(seed, stream, noise_size)
        self._faults = tuple(faults)
        # Extra latency faults: whole periods (rounded up), the buffer that much deeper.
        self._latency_faults = [
            (w, math.ceil(w.magnitude / self._period_s - 1e-9)) for w in self._faults if w.kind == "latency"
        ]
        # The windows judged at the sample time (all but latency); none: the plain path.
        self._sample_faults = tuple(w for w in self._faults if w.kind != "latency")
        depth = self._delay_samples + 1 + max([n for _, n in self._latency_faults], default=0)
        self._depth = depth
        # One group for what the sensor keeps (one state access a sample): [output updates
        # so far, the ring buffer's newest row, the conditioner's memory (memory_size),
        # the ring buffer (depth rows of [sample; its time])]. Row ``(newest + i) % depth``
        # is the sample taken i periods before the newest.
        self._memory = slice(2, 2 + memory_size)
        # First-order Gauss–Markov errors of the sample's first len(gm_std) entries (σ each,
        # one τ): c ← φ c + σ √(1 − φ²) m at every output update (module docstring).
        self._gm_std = np.ascontiguousarray(gm_std, float)
        n_gm = self._gm_std.size
        phi = math.exp(-self._period_s / gm_time_constant_s) if n_gm else 0.0
        self._gm_phi = np.full(n_gm, phi)
        self._gm_drive = self._gm_std * math.sqrt(1.0 - phi * phi)
        self._gm = slice(2 + memory_size, 2 + memory_size + n_gm)
        self._gm_start = 2 + memory_size
        self._gm_noise = _GaussianStream(seed, f"{stream}.gm", n_gm)
        self._rows_start = 2 + memory_size + n_gm
        self._internal_index = self.DeclareDiscreteState(self._rows_start + depth * (sample_size + 1))
        self._output_indices = {}
        for name, size in {**outputs, "sample_time": 1}.items():
            index = self.DeclareDiscreteState(size)
            self._output_indices[name] = index
            self.DeclareStateOutputPort(name, index)
        self._output_items = tuple(
            (name, index) for name, index in self._output_indices.items() if name != "sample_time"
        )
        self._sample_time_index = self._output_indices["sample_time"]
        # The compiled plain path (sensor_kernel.sample_plain), for a sensor with no faults
        # and one event a sample: the subclass sets ``(bias, has_bias, std)`` over the
        # sample's entries (``outputs = (delayed + bias) + std · noise``, the order of its
        # ``_emit``) and may set the low-pass gain ``_plain_alpha``.
        self._plain = None
        self._plain_alpha = -1.0
        self._plain_outputs = tuple(self._output_indices.values())  # sample_time last
        self.DeclareInitializationDiscreteUpdateEvent(self._on_initialize)
        if self._output_offset_s == 0.0:
            self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, 0.0, self._on_sample_and_output)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, 0.0, self._on_sample)
            self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, self._output_offset_s, self._on_output)

    # Timing, for callers and tests.
    @property
    def period_s(self) -> float:
        """Sample (and output) period, s."""
        return self._period_s

    @property
    def latency_s(self) -> float:
        """Time from sampling to output, s (exact)."""
        return self._latency_s

    @property
    def gauss_markov_phi(self) -> float:
        """φ = exp(−T/τ) of the correlated errors per output update, 1 (0: none)."""
        return float(self._gm_phi[0]) if self._gm_phi.size else 0.0

    # Hooks.
    def _measure(self, context) -> np.ndarray:
        raise NotImplementedError

    def _condition(self, sample: np.ndarray, memory: np.ndarray, *, first: bool) -> np.ndarray:
        """The sample as buffered; ``memory`` (``memory_size``, a writable view of the
        state) is the conditioner's own."""
        return sample

    def _emit(
        self, delayed: np.ndarray, noise: np.ndarray, count: int, state, correlated: np.ndarray
    ) -> dict[str, np.ndarray]:
        """The outputs from the delayed sample (a read-only view: do not write into it), the
        noise draw and the Gauss–Markov errors of the sample's first entries (a view);
        ``count``: the output updates so far, this one included."""
        raise NotImplementedError

    # Events.
    def _rows(self, internal: np.ndarray) -> np.ndarray:
        return internal[self._rows_start :].reshape(self._depth, self._sample_size + 1)

    def _on_initialize(self, context, state):
        internal = state.get_mutable_value(self._internal_index)
        sample = self._condition(self._measure(context), internal[self._memory], first=True)
        rows = self._rows(internal)
        rows[:, : self._sample_size] = sample
        rows[:, self._sample_size] = context.get_time()
        internal[1] = 0.0
        self._write_output(internal, state, context.get_time())

    def _on_sample(self, context, state):
        self._push(context, state.get_mutable_value(self._internal_index))

    def _on_output(self, context, state):
        self._write_output(state.get_mutable_value(self._internal_index), state, context.get_time())

    def _on_sample_and_output(self, context, state):
        internal = state.get_mutable_value(self._internal_index)
        if self._plain is not None and not self._faults:
            k = int(internal[0])
            bias, has_bias, std = self._plain
            sensor_kernel.sample_plain(
                internal,
                self._rows_start,
                self._depth,
                self._delay_samples,
                self._plain_measure(context),
                context.get_time(),
                self._plain_alpha,
                bias,
                has_bias,
                std,
                self._noise(k),
                self._second_noise(k + 1),
                self._gm_start,
                self._gm_phi,
                self._gm_drive,
                self._gm_noise(k),
                tuple([state.get_mutable_value(i) for i in self._plain_outputs]),
            )
            return
        t = self._push(context, internal)
        self._write_output(internal, state, t)

    def _plain_measure(self, context) -> np.ndarray:
        return self._measure(context)

    def _second_noise(self, count: int) -> np.ndarray:
        """The noise of the sample's entries beyond the main stream's (none by default)."""
        return self._no_noise

    def _set_plain(self, bias, has_bias, std):
        self._plain = (
            np.ascontiguousarray(bias, float),
            np.ascontiguousarray(has_bias, np.bool_),
            np.ascontiguousarray(std, float),
        )
        sensor_kernel.warm_up()

    def _push(self, context, internal) -> float:
        """The new sample into the ring buffer (no shifting); returns its time."""
        sample = self._condition(self._measure(context), internal[self._memory], first=False)
        newest = (int(internal[1]) - 1) % self._depth
        internal[1] = newest
        t = context.get_time()
        row = internal[self._rows_start + newest * (self._sample_size + 1) :]
        row[: self._sample_size] = sample
        row[self._sample_size] = t
        return t

    def _write_output(self, internal, state, t: float):
        k = int(internal[0])
        internal[0] = k + 1
        if self._gm_std.size:  # the correlated errors' clock runs whatever the faults
            if k == 0:  # their stationary start
                internal[self._gm] = self._gm_std * self._gm_noise(0)
            else:
                sensor_kernel.gauss_markov_step(
                    internal, self._gm_start, self._gm_phi, self._gm_drive, self._gm_noise(k)
                )
        correlated = internal[self._gm]
        n = self._delay_samples
        if self._latency_faults:
            n += max([extra for w, extra in self._latency_faults if w.active(t)], default=0)
        size = self._sample_size + 1
        start = self._rows_start + (int(internal[1]) + n) % self._depth * size
        delayed, sample_time = internal[start : start + self._sample_size], float(internal[start + self._sample_size])
        active = [w for w in self._sample_faults if w.active(sample_time)] if self._sample_faults else ()
        if not active:  # the plain path: no fault on this sample
            outputs = self._emit(delayed, self._noise(k), k + 1, state, correlated)
            for name, index in self._output_items:
                state.get_mutable_value(index)[:] = outputs[name]
            state.get_mutable_value(self._sample_time_index)[0] = sample_time
            return
        kinds = {w.kind for w in active}
        if "dropout" in kinds:  # no sample: everything held, the consumer sees no new sample_time
            return
        noise = self._noise(k)
        for w in active:
            if w.kind == "noise":
                noise = noise * w.magnitude
        if "freeze" not in kinds:  # frozen: the old values, with a fresh sample_time
            outputs = self._emit(delayed, noise, k + 1, state, correlated)
            for w in active:
                self._apply_fault(w, outputs, sample_time, state)
            for name, index in self._output_items:
                if name in outputs:
                    state.get_mutable_value(index)[:] = outputs[name]
        state.get_mutable_value(self._sample_time_index)[0] = sample_time

    def _apply_fault(self, window: FaultWindow, outputs: dict, sample_time: float, state) -> None:
        """A bias step, drift or clip on the primary channels (``_FAULT_CHANNELS``)."""
        for name, part in self._FAULT_CHANNELS:
            value = np.array(outputs[name], float)
            if window.kind == "bias":
                value[part] += window.magnitude
            elif window.kind == "drift":
                value[part] += window.magnitude * (sample_time - window.start_s)
            elif window.kind == "saturation":
                value[part] = np.clip(value[part], -window.magnitude, window.magnitude)
            outputs[name] = value


def _vector(values) -> np.ndarray:
    return np.asarray(values, dtype=float)


# ---------------------------------------------------------------------------------------------
# The sensors
# ---------------------------------------------------------------------------------------------


class ImuSensor(_SampledSensor):
    """Attitude/IMU unit at Ho: noisy roll-pitch-yaw, body rates and specific force.

    ``attitude = rpy_WH + n_a + c_a`` (rad, not re-wrapped; ``c_a`` the Gauss–Markov
    error per angle, module docstring); ``body_rates = R_WHᵀ w_WH_W + v_g + b_g + n_g``
    (rad/s, in H); ``specific_force = R_WHᵀ (a_WHo − g_W) + v_f + b_a + n_f`` (m/s², in H:
    what an accelerometer at Ho reads, (0, 0, g) at rest). ``v = Σ_h A_h sin(h Ω t + φ_h)``
    is the rotor's vibration at 1/rev and 2/rev of ``rotor_speed_rad_s`` (Ω, the
    constant rotor speed of the airframe), phases drawn once from the seed, evaluated at
    the sample's time. The biases are
    ``b = bias + bias_std · z`` with ``z`` drawn once from the seed (properties
    ``gyro_bias_rad_s``, ``accel_bias_m_s2``). Input ``fuselage_acceleration``: the
    plant's generalized acceleration of the airframe, [α_WH_W; a_WHo_W] (rad/s², m/s²).
    Float-only ``LeafSystem``, simulation diagrams only (see the module docstring for
    timing and noise).

    .. pydrake_system::

        name: ImuSensor
        input_ports:
        - fuselage_state
        - fuselage_acceleration
        output_ports:
        - attitude
        - body_rates
        - specific_force
        - sample_time
    """

    _FAULT_CHANNELS = (("body_rates", slice(0, 3)),)

    def __init__(
        self,
        config: ImuConfig | None = None,
        *,
        seed: int = 0,
        gravity_m_s2: float = 9.81,
        faults: tuple[FaultWindow, ...] = (),
        rotor_speed_rad_s: float = DEFAULT_ROTOR_SPEED_RAD_S,
    ):
        config = copy.deepcopy(config) if config is not None else ImuConfig()
        config.validate("sensors.imu")
        check_positive("rotor_speed_rad_s", rotor_speed_rad_s)
        super().__init__(
            rate_hz=config.rate_hz,
            latency_s=config.latency_s,
            sample_size=9,
            outputs={"attitude": 3, "body_rates": 3, "specific_force": 3},
            noise_size=6,
            seed=seed,
            stream="imu",
            faults=faults,
            gm_std=[config.angle_gm_std_rad] * 3,
            gm_time_constant_s=config.angle_gm_time_constant_s,
        )
        self._config = config
        # The rotor's 1/rev and 2/rev at Ω (rad/s), phases drawn once per seed (rad).
        self._rotor_speed_rad_s = float(rotor_speed_rad_s)
        self._vibration_amplitude = config.vibration_amplitudes()
        self._vibration_phase = np.random.default_rng([int(seed), zlib.crc32(b"imu.vibration")]).uniform(
            0.0, 2.0 * math.pi, self._vibration_amplitude.shape
        )
        self._vibration = np.zeros(6)  # the step's vibration, written in place
        draw = np.random.default_rng([int(seed), zlib.crc32(b"imu.gyro_bias")]).standard_normal(3)
        self._gyro_bias = _vector(config.gyro_bias_rad_s) + config.gyro_bias_std_rad_s * draw
        draw = np.random.default_rng([int(seed), zlib.crc32(b"imu.accel_bias")]).standard_normal(3)
        self._accel_bias = _vector(config.accel_bias_m_s2) + config.accel_bias_std_m_s2 * draw
        # Its own stream, so that the attitude and gyro noise do not depend on it.
        self._accel_noise = _GaussianStream(seed, "imu.accel", 3)
        self._g_W = np.array([0.0, 0.0, -float(gravity_m_s2)])
        self._set_plain(
            np.r_[np.zeros(3), self._gyro_bias, self._accel_bias],
            np.repeat([False, True, True], 3),
            np.repeat([config.angle_noise_std_rad, config.gyro_noise_std_rad_s, config.accel_noise_std_m_s2], 3),
        )
        # [rpy, p_WH, w_WH_W, v_WH_W] (rad, m, rad/s, m/s).
        self._fuselage_state_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
        # [α_WH_W (rad/s²); a_WHo_W (m/s²)].
        self._acceleration_port = self.DeclareVectorInputPort("fuselage_acceleration", 6)

    @property
    def gyro_bias_rad_s(self) -> np.ndarray:
        """The constant gyro bias of this instance, rad/s, in H."""
        return self._gyro_bias.copy()

    @property
    def accel_bias_m_s2(self) -> np.ndarray:
        """The constant accelerometer bias of this instance, m/s², in H."""
        return self._accel_bias.copy()

    @property
    def rotor_speed_rad_s(self) -> float:
        """Ω of the vibration's harmonics, rad/s."""
        return self._rotor_speed_rad_s

    @property
    def vibration_phase_rad(self) -> np.ndarray:
        """(2, 6) phases of the 1/rev and 2/rev vibration (rates, then specific force), rad."""
        return self._vibration_phase.copy()

    def vibration(self, t: float) -> np.ndarray:
        """The vibration added to [body rates (rad/s); specific force (m/s²)] at time ``t``."""
        out = np.zeros(6)
        sensor_kernel.rotor_vibration(
            float(t), self._rotor_speed_rad_s, self._vibration_amplitude, self._vibration_phase, out
        )
        return out

    def _measure(self, context):
        x = self._fuselage_state_port.Eval(context)
        R_WH, u = body_rates(x)
        a_W = self._acceleration_port.Eval(context)[3:6]
        sample = np.concatenate([x[0:3], u, R_WH.T @ (a_W - self._g_W)])
        sample[3:9] = sample[3:9] + self.vibration(context.get_time())
        return sample

    def _plain_measure(self, context):
        sensor_kernel.rotor_vibration(
            context.get_time(),
            self._rotor_speed_rad_s,
            self._vibration_amplitude,
            self._vibration_phase,
            self._vibration,
        )
        return sensor_kernel.imu_sample(
            self._fuselage_state_port.Eval(context), self._acceleration_port.Eval(context), self._g_W, self._vibration
        )

    def _second_noise(self, count):
        return self._accel_noise(count)

    def _emit(self, delayed, noise, count, state, correlated):
        c = self._config
        return {
            "attitude": delayed[0:3] + c.angle_noise_std_rad * noise[0:3] + correlated,
            "body_rates": delayed[3:6] + self._gyro_bias + c.gyro_noise_std_rad_s * noise[3:6],
            "specific_force": delayed[6:9] + self._accel_bias + c.accel_noise_std_m_s2 * self._accel_noise(count),
        }


class GpsSensor(_SampledSensor):
    """GPS receiver: noisy position (m) and velocity (m/s) of H's origin in W: position
    ``p + n_p + c_p`` (``c_p`` the Gauss–Markov error per axis), velocity ``v + n_v``.

    Float-only ``LeafSystem``, simulation diagrams only.

    .. pydrake_system::

        name: GpsSensor
        input_ports:
        - fuselage_state
        output_ports:
        - position
        - velocity
    """

    _FAULT_CHANNELS = (("position", slice(0, 3)),)

    def __init__(self, config: GpsConfig | None = None, *, seed: int = 0, faults: tuple[FaultWindow, ...] = ()):
        config = copy.deepcopy(config) if config is not None else GpsConfig()
        config.validate("sensors.gps")
        super().__init__(
            rate_hz=config.rate_hz,
            latency_s=config.latency_s,
            sample_size=6,
            outputs={"position": 3, "velocity": 3},
            noise_size=6,
            seed=seed,
            stream="gps",
            faults=faults,
            gm_std=[config.position_gm_std_m] * 3,
            gm_time_constant_s=config.position_gm_time_constant_s,
        )
        self._config = config
        # [rpy, p_WH, w_WH_W, v_WH_W] (rad, m, rad/s, m/s).
        self._fuselage_state_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)

    def _measure(self, context):
        x = self._fuselage_state_port.Eval(context)
        return np.concatenate([x[3:6], x[9:12]])

    def _emit(self, delayed, noise, count, state, correlated):
        c = self._config
        return {
            "position": delayed[0:3] + c.position_noise_std_m * noise[0:3] + correlated,
            "velocity": delayed[3:6] + c.velocity_noise_std_m_s * noise[3:6],
        }


class RealisticForceTorqueSensor(_SampledSensor):
    """F/T sensor between fuselage and arm base: low-passed, delayed, noisy wrench.

    Input ``wrench``: the true ``[T_inter (N m); F_inter (N)]`` at m, in m (the
    ideal ``ForceTorqueSensor``'s output). Each sample passes a first-order
    low-pass, ``y_k = y_{k-1} + α (u_k − y_{k-1})``, ``α = 1 − exp(−2π f_c T)``
    (matched pole: the step response at the samples is ``1 − exp(−2π f_c t)``
    exactly, one sample early; the gain at ``f_c`` is within 0.5 % of −3 dB for
    ``f_c <= rate/20``), then the latency, then bias and noise (the noise std is
    that of the filtered output, as datasheets quote it). Float-only
    ``LeafSystem``, simulation diagrams only.

    .. pydrake_system::

        name: RealisticForceTorqueSensor
        input_ports:
        - wrench
        output_ports:
        - wrench
    """

    _FAULT_CHANNELS = (("wrench", slice(3, 6)),)  # the force

    def __init__(self, config: FtSensorConfig | None = None, *, seed: int = 0, faults: tuple[FaultWindow, ...] = ()):
        config = copy.deepcopy(config) if config is not None else FtSensorConfig()
        config.validate("sensors.ft")
        # The low-pass's output (6) is the conditioner's memory.
        super().__init__(
            rate_hz=config.rate_hz,
            latency_s=config.latency_s,
            sample_size=6,
            outputs={"wrench": 6},
            noise_size=6,
            seed=seed,
            stream="ft",
            faults=faults,
            memory_size=6,
        )
        self._config = config
        self._alpha = 1.0 - math.exp(-2.0 * math.pi * config.cutoff_hz / config.rate_hz)
        self._bias = np.concatenate([_vector(config.torque_bias_N_m), _vector(config.force_bias_N)])
        self._std = np.array([config.torque_noise_std_N_m] * 3 + [config.force_noise_std_N] * 3)
        self._set_plain(self._bias, np.ones(6, bool), self._std)
        self._plain_alpha = self._alpha
        # True wrench [T_inter; F_inter] at m, in m (N m, N).
        self._wrench_port = self.DeclareVectorInputPort("wrench", 6)

    @property
    def filter_alpha(self) -> float:
        """Low-pass gain α per sample."""
        return self._alpha

    def _measure(self, context):
        return self._wrench_port.Eval(context).copy()

    def _plain_measure(self, context):
        return self._wrench_port.Eval(context)

    def _condition(self, sample, memory, *, first):
        y = sample if first else memory + self._alpha * (sample - memory)
        memory[:] = y
        return y

    def _emit(self, delayed, noise, count, state, correlated):
        return {"wrench": delayed + self._bias + self._std * noise}


class JointSensors(_SampledSensor):
    """LWR joint sensors: noisy link positions (rad), velocities (rad/s) and joint
    torques (N m) of joints 1..7. Float-only ``LeafSystem``, simulation diagrams only.

    .. pydrake_system::

        name: JointSensors
        input_ports:
        - arm_state
        - arm_torque
        output_ports:
        - position
        - velocity
        - torque
    """

    _FAULT_CHANNELS = (("position", slice(0, NUM_ARM_JOINTS)),)

    def __init__(self, config: JointSensorConfig | None = None, *, seed: int = 0, faults: tuple[FaultWindow, ...] = ()):
        config = copy.deepcopy(config) if config is not None else JointSensorConfig()
        config.validate("sensors.joints")
        super().__init__(
            rate_hz=config.rate_hz,
            latency_s=config.latency_s,
            sample_size=3 * NUM_ARM_JOINTS,
            outputs={"position": NUM_ARM_JOINTS, "velocity": NUM_ARM_JOINTS, "torque": NUM_ARM_JOINTS},
            noise_size=3 * NUM_ARM_JOINTS,
            seed=seed,
            stream="joints",
            faults=faults,
        )
        self._config = config
        self._std = np.repeat(
            [config.position_noise_std_rad, config.velocity_noise_std_rad_s, config.torque_noise_std_N_m],
            NUM_ARM_JOINTS,
        )
        self._set_plain(np.zeros(3 * NUM_ARM_JOINTS), np.zeros(3 * NUM_ARM_JOINTS, bool), self._std)
        # [q (rad), v (rad/s)] of the arm's 7 joints, as the plant's arm state output.
        self._arm_state_port = self.DeclareVectorInputPort("arm_state", ARM_STATE_SIZE)
        # Joint torques applied to the arm, N m.
        self._arm_torque_port = self.DeclareVectorInputPort("arm_torque", NUM_ARM_JOINTS)

    def _measure(self, context):
        return np.concatenate([self._arm_state_port.Eval(context), self._arm_torque_port.Eval(context)])

    def _emit(self, delayed, noise, count, state, correlated):
        y = delayed + self._std * noise
        return {"position": y[0:7], "velocity": y[7:14], "torque": y[14:21]}


def _rotation_from_vector(theta: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``theta`` (rad), Rodrigues' formula."""
    angle = float(np.linalg.norm(theta))
    if angle < 1e-12:
        return np.eye(3)
    k = theta / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


class VisionSensor(_SampledSensor):
    """Camera tracker: two points of the scene in the camera frame, each with a tracking
    flag: the target T (the pole's grasp point) and a fixed feature F (the top of the
    pole's fixing), so that the arm can move relative to the world by vision.

    Inputs: ``X_WC``, the camera pose as the 6-vector ``[rpy_WC (rad); p_WC (m)]``
    (the layout of the first six fuselage-state entries, so a camera at H's origin
    takes ``fuselage_state[0:6]``); ``p_WT`` and ``p_WF`` (m), the points in W;
    ``enabled`` (1): > 0.5 switches tracking on. At each frame the true
    ``p_CT = R_WCᵀ (p_WT − p_WC)`` (likewise p_CF) is *valid* when enabled,
    ``0 < |p_CT| <= max_range_m`` and the angle between ``p_CT`` and the optical axis
    +z_C is at most ``fov_half_angle_deg``. After the latency (the enable switch is
    sampled with the frame), a valid frame gives ``p_CT = R(θ) p_CT_true + n_p``
    (θ ~ N(0, σ_θ² I): one camera-orientation error per frame, common to both points;
    ``n_p`` ~ N(0, σ_p² I), per point) and ``tracking = 1``; an invalid one
    ``tracking = 0`` with ``p_CT`` held at the last valid measurement (zero before the
    first). The same for F (``p_CF``, ``fixing_tracking``). Float-only ``LeafSystem``,
    simulation diagrams only.

    .. pydrake_system::

        name: VisionSensor
        input_ports:
        - X_WC
        - p_WT
        - p_WF
        - enabled
        output_ports:
        - p_CT
        - tracking
        - p_CF
        - fixing_tracking
        - sample_time
    """

    _FAULT_CHANNELS = (("p_CT", slice(0, 3)), ("p_CF", slice(0, 3)))

    def __init__(self, config: VisionConfig | None = None, *, seed: int = 0, faults: tuple[FaultWindow, ...] = ()):
        config = copy.deepcopy(config) if config is not None else VisionConfig()
        config.validate("sensors.vision")
        super().__init__(
            rate_hz=config.rate_hz,
            latency_s=config.latency_s,
            sample_size=8,
            outputs={"p_CT": 3, "tracking": 1, "p_CF": 3, "fixing_tracking": 1},
            noise_size=6,
            seed=seed,
            stream="vision",
            faults=faults,
        )
        self._config = config
        self._cos_half_angle = math.cos(math.radians(config.fov_half_angle_deg))
        # The second point's own position noise (the first point's stream stays as it was).
        self._fixing_noise = _GaussianStream(seed, "vision.fixing", 3)
        # Camera pose [rpy_WC (rad); p_WC (m)].
        self._X_WC_port = self.DeclareVectorInputPort("X_WC", 6)
        # Target position in W, m.
        self._p_WT_port = self.DeclareVectorInputPort("p_WT", 3)
        # The fixed feature's position in W, m.
        self._p_WF_port = self.DeclareVectorInputPort("p_WF", 3)
        # Tracking switch: > 0.5 on.
        self._enabled_port = self.DeclareVectorInputPort("enabled", 1)

    def _point(self, R_WC, p_WC, p_W, enabled):
        p_C = R_WC.T @ (p_W - p_WC)
        distance = float(np.linalg.norm(p_C))
        valid = enabled and 0.0 < distance <= self._config.max_range_m and p_C[2] >= distance * self._cos_half_angle
        return np.concatenate([p_C, [1.0 if valid else 0.0]])

    def _measure(self, context):
        X_WC = self._X_WC_port.Eval(context)
        R_WC = rotation_WH(X_WC[0:3])
        enabled = self._enabled_port.Eval(context)[0] > 0.5
        return np.concatenate(
            [
                self._point(R_WC, X_WC[3:6], self._p_WT_port.Eval(context), enabled),
                self._point(R_WC, X_WC[3:6], self._p_WF_port.Eval(context), enabled),
            ]
        )

    def _emit(self, delayed, noise, count, state, correlated):
        c = self._config
        R = _rotation_from_vector(c.orientation_noise_std_rad * noise[0:3])
        outputs = {}
        for name, flag, values, point_noise in (
            ("p_CT", "tracking", delayed[0:4], noise[3:6]),
            ("p_CF", "fixing_tracking", delayed[4:8], self._fixing_noise(count)),
        ):
            if values[3] > 0.5:
                outputs[name] = R @ values[0:3] + c.position_noise_std_m * point_noise
                outputs[flag] = np.array([1.0])
            else:
                outputs[name] = state.get_vector(self._output_indices[name]).CopyToVector()
                outputs[flag] = np.array([0.0])
        return outputs

    def _apply_fault(self, window, outputs, sample_time, state):
        for name, flag in (("p_CT", "tracking"), ("p_CF", "fixing_tracking")):
            if outputs[flag][0] < 0.5:
                continue  # a point not seen is held as it was (a bias must not pile up on it)
            if window.kind == "occlusion":  # frames arrive, the point is not seen
                outputs[name] = state.get_vector(self._output_indices[name]).CopyToVector()
                outputs[flag] = np.array([0.0])
            elif window.kind == "bias":
                outputs[name] = outputs[name] + window.magnitude


class CameraPose(LeafSystem):
    """The camera pose X_WC as ``[rpy_WC (rad); p_WC (m)]`` (the ``X_WC`` input of
    ``VisionSensor``) from a fuselage state and the camera's fixed pose X_HC in H.

    .. pydrake_system::

        name: CameraPose
        input_ports:
        - fuselage_state
        output_ports:
        - X_WC
    """

    def __init__(self, X_HC):
        super().__init__()
        self._R_HC = np.asarray(X_HC.rotation().matrix(), float)
        self._p_HC = np.asarray(X_HC.translation(), float)
        self._state = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
        self.DeclareVectorOutputPort("X_WC", 6, self._calc)

    def _calc(self, context, output):
        s = self._state.Eval(context)
        R_WH = rotation_WH(s[0:3])
        output.SetFromVector(np.concatenate([rpy_from_rotation(R_WH @ self._R_HC), s[3:6] + R_WH @ self._p_HC]))
