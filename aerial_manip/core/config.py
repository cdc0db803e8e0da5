"""Typed scenario parameters, loaded from YAML and validated in one place.

Every number has one default, here, with its unit. Multibody data (link masses,
inertias, kinematics, joint limits) live in the model files under ``models/``
and their derivation in ``models/README.md``; this module holds the choices and
parameters that are not part of a model file.

A YAML scenario is an *overlay*: keys it names replace the defaults, the rest
stay. Unknown keys, wrong types and unphysical values raise ``ConfigError``
naming the field (``airframe.payload.mass_kg: ...``).
"""

import copy
import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from aerial_manip.core.safety import Envelope

AIRFRAMES = ("main_tail", "flettner")
DECOUPLINGS = ("none", "D", "D_tilde")
# The rotor model that blocks D and D̃ invert: "same" as ``rotor.model`` (the designer
# knows the rotor), or "lumped" whatever the rotor is (the mismatched case).
DECOUPLING_ROTOR_MODELS = ("same", "lumped")
IMPEDANCE_MODES = ("plane", "yaw_axis")
COG_FORCE_POINTS = ("elbow", "cog")
TARGET_FRAMES = ("world", "base")
# How helicopter and arm controllers are coupled (DESIGN.md): "none" holds the arm in
# joint space; the others run the Cartesian impedance controller of sec. III.
COUPLINGS = ("none", "independent", "kinematic", "kinematic_yaw", "dynamic", "full", "full_yaw")
# The modes that make the helicopter's yaw the arm's 8th joint (paper sec. III, Fig. 3),
# and the airframes where that joint is a joint: the Flettner's arm axis 1 is tilted
# off the yaw axis. On the main–tail, axis 1 lies on the yaw axis (models/README.md,
# "Mounting conventions"): yaw would only repeat joint 1 and could not move the CoG
# relative to the axis, so the modes are refused there.
YAW_AXIS_COUPLINGS = ("kinematic_yaw", "full_yaw")
YAW_JOINT_AIRFRAMES = ("flettner",)


class ConfigError(ValueError):
    """A scenario value is unknown, of the wrong type, or unphysical (or a file or
    option that should give one cannot be used); the message names what is wrong."""


def fail(path: str, message: str) -> typing.NoReturn:
    """Raises ConfigError("PATH: MESSAGE"): every validation error names its field."""
    raise ConfigError(f"{path}: {message}")


def _is_real(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def is_int(value) -> bool:
    """An integer (Python's or NumPy's), not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def is_finite_number(value) -> bool:
    """A finite real number (Python's or NumPy's), not a bool."""
    return _is_real(value) and math.isfinite(value)


# The validators: each raises ConfigError("PATH: must ..., got VALUE") through ``fail``.


def check_int(path: str, value, *, low: int | None = None) -> None:
    """An integer (not a bool), at least ``low`` when given."""
    if not is_int(value) or (low is not None and value < low):
        fail(path, f"must be an integer{'' if low is None else f' >= {low}'}, got {value!r}")


def check_in(path: str, value, allowed) -> None:
    """One of ``allowed`` (compared with ==, so an unhashable value is refused, not an error)."""
    allowed = tuple(allowed)
    if not any(type(value) is type(a) and value == a for a in allowed):
        fail(path, f"must be one of {allowed}, got {value!r}")


def check_instance(path: str, value, cls: type) -> None:
    """An instance of ``cls`` (a nested section given as the wrong kind of object)."""
    if not isinstance(value, cls):
        fail(path, f"must be a {cls.__name__}, got {value!r}")


def check_sequence(
    path: str,
    values,
    *,
    item=is_finite_number,
    items: str = "finite numbers",
    length: int | None = None,
    distinct: bool = False,
) -> tuple:
    """A list, tuple or 1-D array (not a string) of ``length`` entries (None: at least one),
    each satisfying ``item(entry)`` (described by ``items``, e.g. "finite numbers > 0"),
    no two equal with ``distinct``. Returns the entries as a tuple."""
    sequence = isinstance(values, (list, tuple, np.ndarray)) and np.ndim(values) == 1
    shown = values.tolist() if isinstance(values, np.ndarray) else values  # an array's repr spans lines
    if length is not None and not (sequence and len(values) == length):
        fail(path, f"must be {length} {items}, got {shown!r}")
    if not sequence:
        fail(path, f"must be a non-empty sequence of {items}, got {shown!r}")
    if len(values) == 0:
        fail(path, f"must not be empty (one or more {items})")
    for value in values:
        if not item(value):
            fail(path, f"must contain only {items}, got {value!r}")
    if distinct and any(value in list(values[:i]) for i, value in enumerate(values)):
        fail(path, f"must not name an entry twice, got {list(values)!r}")
    return tuple(values)


def check_finite_vector(path: str, values, size: int, *, bound: float = math.inf, why: str = "") -> None:
    """``size`` finite numbers, each of magnitude <= ``bound`` (``why``: the bound's reason)."""
    if not isinstance(values, (list, tuple, np.ndarray)):
        fail(path, f"expected a list of {size} numbers, got {values!r}")
    if len(values) != size:
        fail(path, f"expected {size} values, got {len(values)}")
    if not all(_is_real(v) and math.isfinite(v) for v in values):
        fail(path, f"values must be finite, got {list(values)}")
    if any(abs(v) > bound for v in values):
        fail(path, f"each value must be within ±{bound:g}{f' ({why})' if why else ''}, got {list(values)}")


def check_finite(path: str, value: float) -> None:
    """Raises ConfigError at ``path`` unless ``value`` is a finite real number."""
    if not _is_real(value) or not math.isfinite(value):
        fail(path, f"must be a finite number, got {value!r}")


def check_positive(path: str, value: float, *, allow_zero: bool = False) -> None:
    """Raises ConfigError at ``path`` unless ``value`` is finite and > 0 (>= 0 with ``allow_zero``)."""
    ok = _is_real(value) and (value >= 0 if allow_zero else value > 0)
    if not (ok and math.isfinite(value)):
        bound = ">= 0" if allow_zero else "> 0"
        fail(path, f"must be finite and {bound}, got {value}")


def check_range(
    path: str, value: float, low: float, high: float, *, why: str = "", low_open: bool = False, high_open: bool = False
) -> None:
    """A finite number in [low, high] (an end excluded with ``low_open``/``high_open``);
    the message gives the interval and ``why`` (the bound's physical reason)."""
    inside = (
        _is_real(value)
        and math.isfinite(value)
        and ((low < value if low_open else low <= value) and (value < high if high_open else value <= high))
    )
    if not inside:
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        fail(path, f"must be in {interval}{f' ({why})' if why else ''}, got {value!r}")


def check_at_least(path: str, value: float, low: float, *, why: str = "") -> None:
    """A finite number >= ``low`` (``why``: the unit and the bound's reason)."""
    if not (is_finite_number(value) and value >= low):
        fail(path, f"must be finite and >= {low:g}{f' ({why})' if why else ''}, got {value!r}")


def check_at_most(path: str, value: float, high: float, *, why: str, allow_zero: bool = False) -> None:
    """check_positive with an upper bound: in (0, high] ([0, high] with ``allow_zero``);
    ``why``: the unit and the bound's physical reason."""
    check_positive(path, value, allow_zero=allow_zero)
    if value > high:
        fail(path, f"must be at most {high:g} ({why}), got {value!r}")


# Physical bounds shared by several sections (each field's comment refers to them).
# The fastest control cycle aboard is the LWR's 1 kHz joint loop (the helicopter's loops
# run at 50-300 Hz, ControllerRates): a loop gain k (1/s) with k·Δt >= 1 at Δt = 1 ms is
# faster than any sampled controller here can realise (at k·Δt >= 2 the sampled loop is
# unstable), so a first-order gain is bounded by 1/Δt and a second-order one (1/s²) by 1/Δt².
FASTEST_CONTROL_PERIOD_S = 0.001
# The rotor and wind models are hover models, first order in the advance ratio
# μ = V/(ΩR) (turbulence.py): flight speeds and winds relative to the air are bounded by
# μ <= 0.1 (16.75 m/s on the main-tail's 1.6 m, 104.7 rad/s rotor; 15.18 m/s on the Flettner's).
MAX_ADVANCE_RATIO = 0.1
# Sensor-class limits: the largest noise (1σ), bias or latency of any sensor of each
# class, field by field (the worst parts of the class, 10-50x the defaults' datasheet
# values); a larger value describes no such sensor. A latency of a second is no feedback
# for loops of 1-300 Hz. Used by the sensors' and estimators' validate(). Fields without a
# limit and why: vision.max_range_m (a longer range only locks earlier); the estimator's
# stale_periods, gps_gate_chi2 and gps_rejections_to_flag and the tracker's max_age_s
# (a larger value only flags a fault later; the phase timeouts still end the mission).
SENSOR_CLASS_LIMITS = {
    # IMU, MEMS AHRS class (defaults: Xsens MTi): consumer AHRS hold 1-2° attitude, their
    # gyros drift up to ±5 °/s at turn-on and their accelerometers ±80 mg. Vibration at
    # the IMU: 2 g (an unisolated mount on a two-blade rotor's airframe; beyond it MEMS
    # gyros and accelerometers rectify and clip) and 0.5 rad/s (29 °/s).
    "imu": dict(
        latency_s=1.0,
        angle_noise_std_rad=0.1,
        angle_gm_std_rad=0.1,
        gyro_noise_std_rad_s=0.1,
        gyro_bias_rad_s=0.1,
        gyro_bias_std_rad_s=0.1,
        accel_noise_std_m_s2=1.0,
        accel_bias_m_s2=1.0,
        accel_bias_std_m_s2=1.0,
        vibration_accel_1rev_m_s2=19.6,
        vibration_accel_2rev_m_s2=19.6,
        vibration_gyro_1rev_rad_s=0.5,
        vibration_gyro_2rev_rad_s=0.5,
    ),
    # GPS: a standalone (non-RTK) receiver, 2-5 m and 0.1-0.2 m/s (1σ).
    "gps": dict(latency_s=1.0, position_noise_std_m=10.0, position_gm_std_m=10.0, velocity_noise_std_m_s=1.0),
    # F/T (ATI Delta class): noise and bias within the 330 N / 30 N m sensing range.
    "ft": dict(
        latency_s=1.0, force_noise_std_N=330.0, torque_noise_std_N_m=30.0, force_bias_N=330.0, torque_bias_N_m=30.0
    ),
    # LWR joint sensors: 0.01 rad is 1 cm at 1 m reach, 200x the arm's repeatability; the
    # torque noise at most the wrist joints' 38 N m rating.
    "joints": dict(latency_s=1.0, position_noise_std_rad=0.01, velocity_noise_std_rad_s=0.5, torque_noise_std_N_m=38.0),
    # Camera tracker at a few metres: a 1 m or 0.1 rad (6°) error tracks nothing.
    "vision": dict(latency_s=1.0, position_noise_std_m=1.0, orientation_noise_std_rad=0.1),
    # The estimators' initial uncertainties and random walks: the GPS class's 10 m, 10 m/s,
    # any attitude (π rad); walks of 1 unit/√s are 100x the sensors' own.
    "estimator": dict(
        initial_position_std_m=10.0,
        initial_velocity_std_m_s=10.0,
        initial_attitude_std_rad=math.pi,
        gyro_bias_walk_rad_s_sqrt_s=1.0,
        accel_bias_walk_m_s2_sqrt_s=1.0,
        process_noise_scale=100.0,
    ),
    "tracker": dict(
        target_walk_m_sqrt_s=1.0,
        velocity_error_walk_m_s_sqrt_s=1.0,
        initial_velocity_error_std_m_s=10.0,
        initial_std_m=10.0,
    ),
}


def check_sensor_limits(path: str, config, sensor_class: str) -> None:
    """Each field of ``config`` named in SENSOR_CLASS_LIMITS[sensor_class]: a number in
    [0, limit], or a 3-vector of magnitudes <= limit (a bias)."""
    for name, limit in SENSOR_CLASS_LIMITS[sensor_class].items():
        value, why = getattr(config, name), f"the {sensor_class} sensor class's limit, config.SENSOR_CLASS_LIMITS"
        if isinstance(value, (list, tuple)):
            check_finite_vector(f"{path}.{name}", value, 3, bound=limit, why=why)
        else:
            check_at_most(f"{path}.{name}", value, limit, allow_zero=True, why=why)


# Fuselage damping the 1 ms discrete plant integrates without overshoot (c Δt / I < 1):
# the smaller smallest principal inertia of the fuselages, 9.42 kg m² (main-tail; Flettner
# 12.15, models/README.md §5), and the 120 kg take-off mass, over FASTEST_CONTROL_PERIOD_S.
MAX_ROTATIONAL_DAMPING_N_M_S = 9.42 / FASTEST_CONTROL_PERIOD_S
MAX_TRANSLATIONAL_DAMPING_N_S_M = 120.0 / FASTEST_CONTROL_PERIOD_S

# The rotor's spare lift on the main-tail at its stall-limited thrust (models/README.md
# §7.5: 1859 N against the 120 kg take-off weight's 1177 N): 69 kg more cannot hover, kg.
# (The default 22 kW engine holds 1428 N, 25.6 kg more; a stronger one, installed_power_W,
# reaches the stall.)
MAX_FUSELAGE_PAYLOAD_KG = 69.0
# Offsets of a payload's centre of mass from its carrying frame, m: on the airframe (its
# bluff components lie within ±1 m of Ho, models/README.md §5) or in the gripper.
MAX_BODY_OFFSET_M = 2.0
# Rotors: a lag faster than the 1 ms step is not resolved, Hz; the rotor of a 120 kg
# helicopter, m; tip speeds below 0.9 Mach (compressibility: real advancing tips stay
# below it), with the ISA sea-level speed of sound, m/s; the densest air at sea level
# (−50 °C, 1.58 kg/m³), kg/m³.
MAX_ROTOR_BANDWIDTH_HZ = 1.0 / (2.0 * math.pi * FASTEST_CONTROL_PERIOD_S)
# The fuselage body that carries the blades, rotor(s) included (models/README.md §3), kg.
FUSELAGE_BODY_MASS_KG = 102.7
MAX_ROTOR_RADIUS_M = 5.0
MAX_TIP_MACH = 0.9
SPEED_OF_SOUND_M_S = 340.3
MAX_AIR_DENSITY_KG_M3 = 1.6

# ISO 80000-3 standard gravity, m/s²; a scenario's gravity is at most twice it (Scenario).
STANDARD_GRAVITY_M_S2 = 9.80665
MAX_GRAVITY_M_S2 = 2.0 * STANDARD_GRAVITY_M_S2
KNOT_M_S = 1852.0 / 3600.0  # exact (the international knot)
# The largest gust force on the fuselage, N: twice the side force of a severe (45 kt =
# 23.2 m/s, MIL-F-8785C) gust on the largest side drag area here (flettner 1.28 m²:
# ½ ρ V² C_D A = 420 N).
MAX_GUST_FORCE_N = 1000.0
# Fuselage drag areas, m² (the 1.6 m main rotor's disc, 8 m², bounds what the airframe
# presents), and centres of pressure, m from Ho: on the airframe (as MAX_BODY_OFFSET_M).
MAX_DRAG_AREA_M2 = 10.0
MAX_CENTRE_OF_PRESSURE_M = 2.0
# The slowest joint-torque loop an LWR model may have, s: 100 of its 1 ms cycles (the
# LWR's own torque loop closes within about one).
MAX_TORQUE_LAG_S = 100 * FASTEST_CONTROL_PERIOD_S
# Half the narrowest LWR joint range (joints 2, 4, 6: ±120°, models/README.md §2.3), rad.
LWR_NARROWEST_HALF_RANGE_RAD = math.radians(120.0)
# Where the scene may stand, m: inside the safe envelope, where a mission can fly to it
# (half safety.Envelope's distance from the origin).
MAX_SCENE_DISTANCE_M = Envelope().max_distance_m / 2
# The LWR's reach from the shoulder (joint 2) to the tcp: 0.40 + 0.39 m links, 0.078 m
# flange, 0.135 m gripper (models/README.md §1), m; and the tcp speed the slowest joint
# (110 °/s = 1.92 rad/s, joints 1-2) gives at that reach, m/s: no tcp target can be
# further or move faster.
LWR_REACH_M = 1.0
LWR_MAX_TCP_SPEED_M_S = 1.9


def check_rotational_inertia(path: str, moments_products) -> None:
    """Rejects an inertia [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (kg m²) that no body has.

    A physical inertia about the centre of mass is positive semi-definite and
    its principal moments obey the triangle inequality.
    """
    check_finite_vector(path, moments_products, 6)
    ixx, iyy, izz, ixy, ixz, iyz = moments_products
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    principal = np.linalg.eigvalsh(inertia)
    scale = max(1.0, float(np.max(np.abs(principal))))
    if principal[0] < -1e-12 * scale:
        fail(path, f"not positive semi-definite (principal moments {principal.tolist()} kg m^2)")
    a, b, c = principal
    if a + b < c - 1e-12 * scale:
        fail(path, f"principal moments {principal.tolist()} violate the triangle inequality")


@dataclass
class RigidPayload:
    """A rigid mass fixed to a body (equipment on the fuselage, an object in the gripper).

    A zero mass adds nothing to the plant.
    """

    # Mass, kg: on the fuselage at most MAX_FUSELAGE_PAYLOAD_KG (the rotor's spare lift),
    # in the gripper the LWR's rated payload (ArmConfig).
    mass_kg: float = 0.0
    # Centre of mass in the carrying frame (H for the fuselage, E for the gripper), m;
    # each component within ±MAX_BODY_OFFSET_M (on the airframe, or held by the gripper).
    p_com_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Inertia about the centre of mass, in the carrying frame's axes:
    # [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], kg m²; positive semi-definite and physical (the
    # triangle inequality), no upper bound of its own.
    inertia_kg_m2: list[float] = field(default_factory=lambda: [0.0] * 6)

    def validate(self, path: str) -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        check_positive(f"{path}.mass_kg", self.mass_kg, allow_zero=True)
        check_finite_vector(
            f"{path}.p_com_m", self.p_com_m, 3, bound=MAX_BODY_OFFSET_M, why="m; on the airframe or in the gripper"
        )
        check_rotational_inertia(f"{path}.inertia_kg_m2", self.inertia_kg_m2)


@dataclass
class AirframeConfig:
    """Which helicopter carries the arm."""

    # "main_tail" (the 120 kg main–tail-rotor helicopter of the paper's Fig. 1) or
    # "flettner" (the intermeshing twin-rotor helicopter of Fig. 3).
    name: str = "main_tail"
    # Weld the fuselage to the world instead of letting it fly (fixed-base studies).
    fixed_to_world: bool = False
    # Extra equipment fixed to the fuselage (frame H); zero by default: the model's
    # fuselage already carries the 120 kg take-off mass.
    payload: RigidPayload = field(default_factory=RigidPayload)

    def validate(self, path: str = "airframe") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        if self.name not in AIRFRAMES:
            fail(f"{path}.name", f"unknown airframe {self.name!r}; allowed: {', '.join(AIRFRAMES)}")
        self.payload.validate(f"{path}.payload")
        check_at_most(
            f"{path}.payload.mass_kg",
            self.payload.mass_kg,
            MAX_FUSELAGE_PAYLOAD_KG,
            allow_zero=True,
            why="kg; the main-tail rotor's spare lift at its stall-limited thrust",
        )


# The LWR 4+'s rated payload at the flange, tool included, kg (KUKA LBR 4+ specification;
# Bischoff et al., ISR/ROBOTIK 2010: models/README.md [KUKA]).
LWR_RATED_PAYLOAD_KG = 7.0
# The gripper on the flange, kg (models/lwr/gripper.sdf, models/README.md §4; a test
# checks the model against it): the held object may weigh the rest of the rating.
GRIPPER_MASS_KG = 1.3


@dataclass
class ArmConfig:
    """The LWR arm under the fuselage."""

    # Initial joint angles q1..q7, rad: 7 values, or null (the default) for the airframe's
    # standard pose, ARM_POSES[airframe.name] (see Scenario.initial_arm_pose); the joint
    # limits are checked against the model's (plant.py).
    q0_rad: list[float] | None = None
    # Mount the gripper on the flange.
    gripper: bool = True
    # An object held by the gripper (frame E); zero by default.
    payload: RigidPayload = field(default_factory=RigidPayload)

    def validate(self, path: str = "arm") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        if self.q0_rad is not None:
            check_finite_vector(
                f"{path}.q0_rad",
                self.q0_rad,
                7,
                bound=math.pi,
                why="no LWR joint turns past ±170°; plant.py checks each joint's limits",
            )
        self.payload.validate(f"{path}.payload")
        if self.payload.mass_kg > 0 and not self.gripper:
            fail(f"{path}.payload", "a payload needs the gripper (arm.gripper: true)")
        allowed = LWR_RATED_PAYLOAD_KG - GRIPPER_MASS_KG
        if self.payload.mass_kg > allowed:
            fail(
                f"{path}.payload.mass_kg",
                f"{self.payload.mass_kg:g} kg exceeds the LWR's rated payload: "
                f"{LWR_RATED_PAYLOAD_KG:g} kg at the flange, of which the gripper takes {GRIPPER_MASS_KG:g} kg, "
                f"so at most {allowed:g} kg",
            )


# The standard arm pose per airframe, q1..q7 in rad: both in the helicopter's symmetry
# plane, elbow bent, well inside the joint limits.
# main_tail: the tcp hangs 0.70 m behind and 1.3 m below the arm base; the arm's CoG is
#   off the rotor axis (0.25 m aft: the bent-arm CoG torque the compensator removes).
# flettner: the arm's CoG on the yaw axis (2 mm off), the start of the 8-DoF scheme
#   of Fig. 3; the tcp 0.45 m behind and 0.88 m below Ho, 0.63 m from the shoulder, so
#   a 0.3 m fuselage excursion leaves the elbow bent.
ARM_POSES = {
    "main_tail": (0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0),
    "flettner": (0.0, -0.34, 0.0, -1.4, 0.0, 0.9, 0.0),
}


@dataclass
class SceneConfig:
    """The grasp experiment's environment: a pole jammed in a fixing (paper sec. V)."""

    # Add the pole and its fixing to the plant.
    enabled: bool = False
    # Position of the fixing's top face centre in W, m. In front of and below the
    # hovering helicopter so the arm can reach the pole's grasp point; each component
    # within ±MAX_SCENE_DISTANCE_M (the mission flies to it inside the safe envelope).
    p_WFixing_m: list[float] = field(default_factory=lambda: [0.9, 0.0, -2.4])
    # The jam (paper sec. V: "the pole was jammed in the fixing"): the pole holds until
    # the pull along its axis exceeds the breakaway force, N (a few times the pole's
    # 10 N weight, well inside the LWR's payload);
    breakaway_force_N: float = 60.0
    # then, once it has slipped release_length_m, slides against this friction, N,
    sliding_friction_N: float = 15.0
    release_length_m: float = 0.005
    # until it leaves the fixing after insertion_depth_m (models/scene: 0.25 m). The lengths
    # have no upper bound: a pole the arm cannot pull out is a scenario the mission fails.
    insertion_depth_m: float = 0.25
    # Contact stiffness, N/m, and damping, N s/m, of the jammed pole in its fixing (with a
    # discrete plant bounded by its step, MissionScenario: k Δt²/m and c Δt/m < 1 for the
    # 1.06 kg pole). The forces have no upper bound: a jam the arm cannot break is a
    # scenario (the mission aborts on mission.max_interaction_force_N).
    jam_stiffness_N_m: float = 20000.0
    jam_damping_N_s_m: float = 200.0
    # How fast the stuck point follows a slipping pole, 1/s (elasto-plastic friction).
    slip_rate_1_s: float = 500.0
    # The grasp: a spring-damper between the gripper tcp and the pole's grasp point,
    # scaled by the gripper closing command (0 open … 1 closed), N/m and N s/m.
    grasp_stiffness_N_m: float = 5000.0
    grasp_damping_N_s_m: float = 100.0

    def validate(self, path: str = "scene") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        check_finite_vector(
            f"{path}.p_WFixing_m",
            self.p_WFixing_m,
            3,
            bound=MAX_SCENE_DISTANCE_M,
            why="m; inside the safe envelope (safety.Envelope)",
        )
        for name in (
            "breakaway_force_N",
            "release_length_m",
            "insertion_depth_m",
            "jam_stiffness_N_m",
            "slip_rate_1_s",
            "grasp_stiffness_N_m",
        ):
            check_positive(f"{path}.{name}", getattr(self, name))
        for name in ("sliding_friction_N", "jam_damping_N_s_m", "grasp_damping_N_s_m"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        if self.sliding_friction_N > self.breakaway_force_N:
            fail(
                f"{path}.sliding_friction_N",
                f"must not exceed breakaway_force_N ({self.breakaway_force_N} N), got {self.sliding_friction_N}",
            )


ROTOR_MODELS = ("lumped", "flapping")


@dataclass(frozen=True)
class RotorBlades:
    """Blade data of one lift rotor of an airframe (a row of ROTOR_BLADES).

    Blades are uniform rods from the hub centre to the tip (models/README.md §5), so
    every inertia below follows from the blade mass and radius. Derivations and
    sources: models/README.md §7 "Rotors".
    """

    # Number of blades, 1.
    blade_count: int
    # Mass of one blade, kg.
    blade_mass_kg: float
    # Rotor radius, m.
    radius_m: float
    # Blade chord (rectangular blade), m.
    chord_m: float
    # Lift-curve slope of the blade section, 1/rad.
    lift_curve_slope_1_rad: float
    # Rotor speed, rad/s.
    speed_rad_s: float
    # Flap stiffness of one blade about the hub centre (an elastomeric hingeless hub,
    # or the centre-spring equivalent e M_β Ω² of a hinge offset e), N m/rad.
    flap_stiffness_N_m_rad: float
    # Mean profile drag coefficient of the blade section in hover, 1 (the rotor's H-force
    # in a relative wind: aerial_manip/physics/turbulence.py).
    profile_drag_coefficient: float
    # Linear blade twist, tip minus root, rad (0: an untwisted blade).
    twist_rad: float

    @property
    def blade_flap_inertia_kg_m2(self) -> float:
        """I_b = m_b R²/3, one blade about the hub centre, kg m²."""
        return self.blade_mass_kg * self.radius_m**2 / 3.0

    @property
    def spin_inertia_kg_m2(self) -> float:
        """I_r = N m_b R²/3, the rotor about its shaft, kg m²."""
        return self.blade_count * self.blade_flap_inertia_kg_m2

    @property
    def solidity(self) -> float:
        """σ = N c/(π R), 1."""
        return self.blade_count * self.chord_m / (math.pi * self.radius_m)

    def lock_number(self, air_density_kg_m3: float) -> float:
        """γ = ρ a c R⁴ / I_b (aerodynamic over inertial flap moments), 1."""
        return (
            air_density_kg_m3
            * self.lift_curve_slope_1_rad
            * self.chord_m
            * self.radius_m**4
            / self.blade_flap_inertia_kg_m2
        )

    def flapping_time_constant_s(self, air_density_kg_m3: float) -> float:
        """τ_f = 16/(γ Ω): the tip-path plane's lag behind cyclic and shaft motion, s."""
        return 16.0 / (self.lock_number(air_density_kg_m3) * self.speed_rad_s)

    @property
    def flap_frequency_ratio_squared(self) -> float:
        """λ_β² = 1 + K_β/(I_b Ω²), the rotating flap frequency over Ω, squared, 1."""
        return 1.0 + self.flap_stiffness_N_m_rad / (self.blade_flap_inertia_kg_m2 * self.speed_rad_s**2)

    def stiffness_number(self, air_density_kg_m3: float) -> float:
        """S_β = 8 (λ_β² − 1)/γ (Padfield): hub spring over aerodynamic flap moments, 1."""
        return 8.0 * (self.flap_frequency_ratio_squared - 1.0) / self.lock_number(air_density_kg_m3)

    @property
    def hub_stiffness_N_m_rad(self) -> float:
        """K_hub = N K_β/2: hub moment per radian of tip-path-plane tilt, N m/rad."""
        return self.blade_count * self.flap_stiffness_N_m_rad / 2.0

    def max_thrust_N(self, air_density_kg_m3: float, max_blade_loading: float) -> float:
        """T_max = (C_T/σ)_max σ ρ π R² (ΩR)²: the thrust at which the blades reach their
        stall blade loading at this tip speed, N (models/README.md §7.5)."""
        return (
            max_blade_loading
            * self.solidity
            * air_density_kg_m3
            * math.pi
            * self.radius_m**2
            * (self.speed_rad_s * self.radius_m) ** 2
        )

    def max_hub_moment_N_m(self, max_flap_angle_rad: float) -> float:
        """K_hub β_max: the flap springs' hub moment with the disc tilted to its stop, N m."""
        return self.hub_stiffness_N_m_rad * max_flap_angle_rad


# The lift rotor of each airframe (the Flettner has two alike). Choices and sources in
# models/README.md §7: blade count, mass and radius are the airframe models' (§5);
# chord for a blade loading C_T/σ ≈ 0.07–0.08 in hover; a = 5.7/rad (NACA 0012 class);
# 1000 rpm; K_β for a flap frequency ratio λ_β² ≈ 1.10 (a stiff hingeless hub); profile
# drag δ = 0.010 (NACA 0012 class at Re ≈ 1e6 with the mean hover incidence); untwisted.
ROTOR_BLADES = {
    "main_tail": RotorBlades(
        blade_count=2,
        blade_mass_kg=3.0,
        radius_m=1.6,
        chord_m=0.13,
        lift_curve_slope_1_rad=5.7,
        speed_rad_s=104.7,
        flap_stiffness_N_m_rad=2800.0,
        profile_drag_coefficient=0.010,
        twist_rad=0.0,
    ),
    "flettner": RotorBlades(
        blade_count=2,
        blade_mass_kg=2.25,
        radius_m=1.45,
        chord_m=0.10,
        lift_curve_slope_1_rad=5.7,
        speed_rad_s=104.7,
        flap_stiffness_N_m_rad=1730.0,
        profile_drag_coefficient=0.010,
        twist_rad=0.0,
    ),
}


@dataclass(frozen=True)
class RotorDrive:
    """The engine and anti-torque data of an airframe (a row of ROTOR_DRIVES; sources and
    derivations: models/README.md §7.5)."""

    # The engine's rated shaft power, W.
    installed_power_W: float
    # The share of it that reaches the lift rotors in hover, 1: the rest drives the tail
    # rotor (its anti-torque thrust) and is lost in the transmission and accessories.
    lift_rotor_power_fraction: float
    # The tail rotor (main_tail): number of blades, radius m, chord m, speed rad/s; the
    # Flettner has none (tail_rotor_blade_count 0): its yaw comes from differential torque.
    tail_rotor_blade_count: int = 0
    tail_rotor_radius_m: float = 0.0
    tail_rotor_chord_m: float = 0.0
    tail_rotor_speed_rad_s: float = 0.0

    def tail_rotor_max_thrust_N(self, air_density_kg_m3: float, max_blade_loading: float) -> float:
        """The tail rotor's thrust at its stall blade loading (either sense: symmetric
        blades), (C_T/σ)_max σ_t ρ π R_t² (Ω_t R_t)², N; 0 without a tail rotor."""
        if self.tail_rotor_blade_count == 0:
            return 0.0
        solidity = self.tail_rotor_blade_count * self.tail_rotor_chord_m / (math.pi * self.tail_rotor_radius_m)
        return (
            max_blade_loading
            * solidity
            * air_density_kg_m3
            * math.pi
            * self.tail_rotor_radius_m**2
            * (self.tail_rotor_speed_rad_s * self.tail_rotor_radius_m) ** 2
        )


# The drive of each airframe (models/README.md §7.5). Installed power: the Yamaha RMAX's
# margin (21 hp = 15.7 kW at its 94 kg maximum take-off mass, 1.57 times its main rotor's
# momentum-theory hover power at FM 0.65) applied to the main_tail at 120 kg (1.57 ×
# 14.0 kW = 22 kW); the Flettner carries the same engine class. Lift-rotor share: a tail
# rotor takes ~10 % and transmission and accessories ~5 % in hover [LEI]; the Flettner has
# no tail rotor. Tail rotor: Ø 0.56 m (models/README.md §5.1), 2 blades, the main rotor's tip
# speed (598 rad/s), a chord (0.045 m) that puts its hover anti-torque thrust at the main
# rotor's hover blade loading (0.082).
ROTOR_DRIVES = {
    "main_tail": RotorDrive(
        installed_power_W=22000.0,
        lift_rotor_power_fraction=0.85,
        tail_rotor_blade_count=2,
        tail_rotor_radius_m=0.28,
        tail_rotor_chord_m=0.045,
        tail_rotor_speed_rad_s=598.0,
    ),
    "flettner": RotorDrive(installed_power_W=22000.0, lift_rotor_power_fraction=0.95),
}
# The largest installed power a scenario may set, W: 5× the airframes' 22 kW; far beyond
# the power at which the blades stall (28 kW on the main_tail), so no limit is lost.
MAX_INSTALLED_POWER_W = 110000.0


@dataclass
class RotorConfig:
    """Rotor dynamics (per rotor; the Flettner has two alike). Hub positions and
    shaft axes come from the airframe model's hub frames; blade data, per airframe,
    from ROTOR_BLADES (``blades``/``for_airframe`` resolve the fields left empty).
    Derivations: models/README.md §7 "Rotors"."""

    # "lumped": hub torques behind a lag plus the gyroscopic torque −ω × h (rotor.py);
    # "flapping": first-order tip-path-plane dynamics per lift rotor (rotor_flapping.py).
    model: str = "lumped"
    # Bandwidths: each > 0 and at most MAX_ROTOR_BANDWIDTH_HZ (a lag faster than the 1 ms
    # step, 1/(2π Δt), is no lag the simulations can resolve).
    # Bandwidth of hub-torque generation (cyclic pitch to hub moment), Hz; lumped
    # model only (the flapping model's tip-path plane sets that lag).
    # Paper sec. IV: "limited usually to 20-40 Hz".
    torque_bandwidth_hz: float = 30.0
    # Bandwidth of lift generation (collective pitch to thrust), Hz.
    lift_bandwidth_hz: float = 15.0
    # Bandwidth of yaw-torque generation (tail-rotor pitch / differential torque), Hz.
    yaw_bandwidth_hz: float = 40.0
    # Spin inertia of one rotor, kg m²; empty: the airframe's N m_b R²/3 (main_tail
    # 2·3·1.6²/3 = 5.12, flettner 2·2.25·1.45²/3 = 3.15). The blade mass it sets, N m_b,
    # at most the 102.7 kg fuselage body that carries the blades (models/README.md §3).
    spin_inertia_kg_m2: float | None = None
    # Rotor speed, rad/s; empty: the airframe's (both 104.7, 1000 rpm). With the radius,
    # the tip speed Ω R at most MAX_TIP_MACH of the speed of sound (compressibility).
    speed_rad_s: float | None = None
    # +1: the (first) rotor spins counter-clockwise seen from above (momentum along +z of
    # its hub frame); -1: clockwise. The Flettner's second rotor turns the other way.
    spin_direction: int = 1
    # Rotor radius, m; empty: the airframe's (main_tail 1.6, flettner 1.45); at most
    # MAX_ROTOR_RADIUS_M.
    radius_m: float | None = None
    # Flap stiffness of one blade, N m/rad (flapping model); empty: the airframe's. No
    # upper bound: the stiff-hub limit K_β → ∞ is the lumped rotor, a study of its own.
    flap_stiffness_N_m_rad: float | None = None
    # Apply the main rotor's drag (reaction) torque, from momentum theory.
    drag_torque: bool = False
    # Figure of merit of the rotor in hover (induced power / shaft power), 1.
    figure_of_merit: float = 0.65
    # Air density (ISA sea level), kg/m³; at most MAX_AIR_DENSITY_KG_M3.
    air_density_kg_m3: float = 1.225
    # Linear aerodynamic damping of fuselage rotation, N m s/rad (0: off), and of its
    # translation, N s/m (0: off): at most MAX_ROTATIONAL_DAMPING_N_M_S and
    # MAX_TRANSLATIONAL_DAMPING_N_S_M, the fuselage's inertia over the 1 ms plant step
    # (c Δt / I < 1: beyond it the discrete plant's damping overshoots and diverges).
    rotational_damping_N_m_s: float = 0.0
    translational_damping_N_s_m: float = 0.0
    # Physical limits (models/README.md §7.5), applied to the commands in every diagram:
    # the blade loading C_T/σ at which the blades stall in hover, 1 (0.12–0.14 [JOH]),
    # which sets the largest thrust at the rotor's tip speed and solidity;
    max_blade_loading: float = 0.13
    # the largest tilt of the tip-path plane relative to the shaft (the flap stops), rad
    # (8°), which sets the largest hub moment of the flap springs;
    max_flap_angle_rad: float = 0.14
    # the engine's rated shaft power, W; empty: the airframe's (ROTOR_DRIVES, 22 kW), at
    # most MAX_INSTALLED_POWER_W. With the figure of merit it sets the largest lift the
    # engine can hold, P = T^1.5/(FM √(2ρA)) per lift rotor;
    installed_power_W: float | None = None
    # false: no limits (the unbounded rotor of the earlier studies).
    limits: bool = True

    def blades(self, airframe: str) -> RotorBlades:
        """The airframe's blade data with the values set here: a spin inertia sets the
        blade mass (m_b = 3 I_r/(N R²)), radius, speed and flap stiffness replace theirs."""
        base = ROTOR_BLADES[airframe]
        radius = self.radius_m if self.radius_m is not None else base.radius_m
        mass = (
            3.0 * self.spin_inertia_kg_m2 / (base.blade_count * radius**2)
            if self.spin_inertia_kg_m2 is not None
            else base.blade_mass_kg
        )
        return dataclasses.replace(
            base,
            blade_mass_kg=mass,
            radius_m=radius,
            speed_rad_s=self.speed_rad_s if self.speed_rad_s is not None else base.speed_rad_s,
            flap_stiffness_N_m_rad=(
                self.flap_stiffness_N_m_rad if self.flap_stiffness_N_m_rad is not None else base.flap_stiffness_N_m_rad
            ),
        )

    def drive(self, airframe: str) -> RotorDrive:
        """The airframe's drive (ROTOR_DRIVES) with the installed power set here."""
        base = ROTOR_DRIVES[airframe]
        if self.installed_power_W is None:
            return base
        return dataclasses.replace(base, installed_power_W=self.installed_power_W)

    def for_airframe(self, airframe: str) -> "RotorConfig":
        """A copy with every empty field filled with the airframe's value."""
        blades = self.blades(airframe)
        return dataclasses.replace(
            self,
            spin_inertia_kg_m2=blades.spin_inertia_kg_m2,
            speed_rad_s=blades.speed_rad_s,
            radius_m=blades.radius_m,
            flap_stiffness_N_m_rad=blades.flap_stiffness_N_m_rad,
            installed_power_W=self.drive(airframe).installed_power_W,
        )

    def validate(self, path: str = "rotor") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        if self.model not in ROTOR_MODELS:
            fail(f"{path}.model", f"unknown rotor model {self.model!r}; allowed: {', '.join(ROTOR_MODELS)}")
        for name in ("torque_bandwidth_hz", "lift_bandwidth_hz", "yaw_bandwidth_hz"):
            check_at_most(
                f"{path}.{name}",
                getattr(self, name),
                MAX_ROTOR_BANDWIDTH_HZ,
                why="Hz; 1/(2π·1 ms): a lag faster than the step is not resolved",
            )
        check_at_most(
            f"{path}.air_density_kg_m3",
            self.air_density_kg_m3,
            MAX_AIR_DENSITY_KG_M3,
            why="kg/m^3; the densest air at sea level, −50 °C",
        )
        for name in ("spin_inertia_kg_m2", "speed_rad_s", "radius_m"):
            if getattr(self, name) is not None:
                check_positive(f"{path}.{name}", getattr(self, name))
        if self.radius_m is not None:
            check_at_most(
                f"{path}.radius_m",
                self.radius_m,
                MAX_ROTOR_RADIUS_M,
                why="m; the rotor of a 120 kg helicopter (the airframes' 1.45-1.6 m)",
            )
        for airframe in AIRFRAMES:
            blades = self.blades(airframe)
            if blades.blade_count * blades.blade_mass_kg > FUSELAGE_BODY_MASS_KG:
                fail(
                    f"{path}.spin_inertia_kg_m2",
                    f"{self.spin_inertia_kg_m2:g} kg m^2 means "
                    f"{blades.blade_count * blades.blade_mass_kg:.4g} kg of blades on the {airframe}, more than the "
                    f"{FUSELAGE_BODY_MASS_KG:g} kg fuselage body that carries them",
                )
            tip = blades.speed_rad_s * blades.radius_m
            if tip > MAX_TIP_MACH * SPEED_OF_SOUND_M_S:
                name = "speed_rad_s" if self.speed_rad_s is not None else "radius_m"
                fail(
                    f"{path}.{name}",
                    f"the tip speed Ω R = {tip:.4g} m/s on the {airframe} exceeds "
                    f"{MAX_TIP_MACH:g} of the speed of sound ({MAX_TIP_MACH * SPEED_OF_SOUND_M_S:.4g} m/s: "
                    "compressibility, which the blade model does not have)",
                )
        if self.flap_stiffness_N_m_rad is not None:
            check_positive(f"{path}.flap_stiffness_N_m_rad", self.flap_stiffness_N_m_rad, allow_zero=True)
        if self.spin_direction not in (1, -1):
            fail(f"{path}.spin_direction", f"must be 1 or -1, got {self.spin_direction}")
        if not 0.0 < self.figure_of_merit <= 1.0:
            fail(f"{path}.figure_of_merit", f"must be in (0, 1], got {self.figure_of_merit}")
        check_at_most(
            f"{path}.rotational_damping_N_m_s",
            self.rotational_damping_N_m_s,
            MAX_ROTATIONAL_DAMPING_N_M_S,
            allow_zero=True,
            why="N m s/rad; the fuselages' smallest principal inertia over the 1 ms plant step",
        )
        check_at_most(
            f"{path}.translational_damping_N_s_m",
            self.translational_damping_N_s_m,
            MAX_TRANSLATIONAL_DAMPING_N_S_M,
            allow_zero=True,
            why="N s/m; the 120 kg take-off mass over the 1 ms plant step",
        )
        if not 0.0 < self.max_blade_loading <= 0.2:
            fail(
                f"{path}.max_blade_loading",
                f"must be a blade loading C_T/sigma in (0, 0.2], got {self.max_blade_loading}",
            )
        if not 0.0 < self.max_flap_angle_rad <= 0.5:
            fail(f"{path}.max_flap_angle_rad", f"must be in (0, 0.5] rad, got {self.max_flap_angle_rad}")
        if self.installed_power_W is not None:
            check_at_most(
                f"{path}.installed_power_W",
                self.installed_power_W,
                MAX_INSTALLED_POWER_W,
                why="W; 5x the airframes' 22 kW, far past the power at which the blades stall",
            )


@dataclass
class HelicopterControlConfig:
    """Position, orientation (paper Fig. 4) and yaw loops of the helicopter."""

    # Every gain > 0 and, as a loop rate, below what the fastest control cycle aboard
    # realises (FASTEST_CONTROL_PERIOD_S: k <= 1/Δt, k_p <= 1/Δt²); a mission also bounds
    # each by its own loop's sample rate (MissionScenario: k·T < 1). No tighter bound here:
    # the stability studies sweep the gains into instability on purpose.
    # Position gain: desired acceleration per metre of position error, 1/s².
    k_p_1_s2: float = 1.0
    # Outer velocity gain k_v of the paper's sec. II (v̇ = -k_v v), 1/s.
    k_v_1_s: float = 1.4
    # Integral gain on the position error, 1/s³ (0: the paper's PD law of sec. II). A
    # nominal model's mass error δ sags a PD-held hover by δ g / k_p (≈ 0.5 m at 5 %);
    # the integral removes it. Stable with k_p and k_v while k_i < k_p k_v (Routh).
    k_i_1_s3: float = 0.0
    # Anti-windup: each axis' error entering the integral clipped to this, m (no upper
    # bound: the integral's output is bounded below), and the integral's acceleration k_i ∫e
    # to ± integral_limit_m_s2 (≈ 10 % of g: a 10 % mass error), at most g0
    # (STANDARD_GRAVITY_M_S2, the whole weight: the integral stands for a mass error, not the lift).
    integral_error_limit_m: float = 0.5
    integral_limit_m_s2: float = 1.0
    # The integral runs only while the measured speed is below this, m/s: in a hover, not
    # while the helicopter flies after a moving target (the PD's lag k_v v / k_p is no offset).
    # At most the airframe's speed limit (MAX_ADVANCE_RATIO; Scenario.validate): above it
    # the integral would never freeze.
    integral_speed_limit_m_s: float = 0.2
    # Orientation gain K_q (roll, pitch): desired angle rate per rad of error, 1/s.
    k_q_1_s: float = 6.0
    # Rotation-speed gain K_u (roll, pitch): desired angular acceleration per rad/s, 1/s.
    k_u_1_s: float = 25.0
    # Yaw angle gain, 1/s, and yaw rate gain, 1/s: fast and precise (paper sec. III).
    k_yaw_1_s: float = 8.0
    k_yaw_rate_1_s: float = 40.0
    # Decoupling block: "none" (diagonal inertia only), "D" (inverse rotational dynamics
    # of the helicopter alone, with the rotor's rate moment: the lumped rotor's gyroscopic
    # term), "D_tilde" (inverse dynamics of the whole system at the current arm configuration).
    decoupling: str = "D"
    # The rotor whose rate moment D and D̃ cancel (DECOUPLING_ROTOR_MODELS): "same" as
    # rotor.model, or "lumped" (the gyroscope −ω × h even on a flapping rotor).
    decoupling_rotor_model: str = "same"
    # Compensator C (paper sec. IV): subtract T_r = F_inter × p_m-cm + T_inter.
    compensator: bool = False

    def validate(self, path: str = "helicopter_control") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        fastest = 1.0 / FASTEST_CONTROL_PERIOD_S
        why = f"a loop faster than the {fastest:g} Hz of the fastest control cycle aboard"
        for name in ("k_v_1_s", "k_q_1_s", "k_u_1_s", "k_yaw_1_s", "k_yaw_rate_1_s"):
            check_at_most(f"{path}.{name}", getattr(self, name), fastest, why=f"1/s; above: {why}")
        check_at_most(f"{path}.k_p_1_s2", self.k_p_1_s2, fastest**2, why=f"1/s^2; above: {why}")
        check_positive(f"{path}.k_i_1_s3", self.k_i_1_s3, allow_zero=True)
        if self.k_i_1_s3 >= self.k_p_1_s2 * self.k_v_1_s:
            fail(
                f"{path}.k_i_1_s3",
                f"{self.k_i_1_s3} makes the position loop unstable: it needs k_i < k_p k_v "
                f"= {self.k_p_1_s2 * self.k_v_1_s:g} 1/s³ (Routh, s³ + k_v s² + k_p s + k_i)",
            )
        for name in ("integral_error_limit_m", "integral_speed_limit_m_s"):
            check_positive(f"{path}.{name}", getattr(self, name))
        check_at_most(
            f"{path}.integral_limit_m_s2",
            self.integral_limit_m_s2,
            STANDARD_GRAVITY_M_S2,
            why="m/s^2; g0: the integral stands for a model mass error, at most the whole weight",
        )
        if self.decoupling not in DECOUPLINGS:
            fail(f"{path}.decoupling", f"unknown decoupling {self.decoupling!r}; allowed: {', '.join(DECOUPLINGS)}")
        if self.decoupling == "D_tilde" and self.compensator:
            # D̃ already holds the arm's reaction (the whole system's inverse dynamics); C
            # would subtract the arm's torque a second time.
            fail(
                f"{path}.compensator",
                "cannot be combined with decoupling D_tilde: D̃ is the whole "
                "system's inverse dynamics and already counts the arm's torque that C would subtract again; "
                "use decoupling D with the compensator, or D_tilde without it",
            )
        if self.decoupling_rotor_model not in DECOUPLING_ROTOR_MODELS:
            fail(
                f"{path}.decoupling_rotor_model",
                f"unknown rotor model {self.decoupling_rotor_model!r}; allowed: {', '.join(DECOUPLING_ROTOR_MODELS)}",
            )
        if self.decoupling == "none" and self.decoupling_rotor_model != "same":
            fail(
                f"{path}.decoupling_rotor_model",
                f"{self.decoupling_rotor_model!r} chooses the rotor that "
                'block D or D̃ inverts; decoupling "none" has no such block',
            )


@dataclass
class ControllerRates:
    """Rates of the sampled controllers in simulation diagrams (zero-order holds on their
    outputs), Hz. The LWR's joint torque interface runs at 1 kHz; the yaw loop is the
    helicopter's fastest (the paper: up to 300 Hz); attitude and position loops run
    at typical flight-controller rates. With the mission's 1 ms plant each default period
    is a whole number of plant steps: a discrete plant sees its inputs only at its
    steps, and an off-grid hold (300 Hz: 3.33 ms) adds event times of its own (a 20 %
    dearer mission) for samples the plant cannot see between its steps."""

    arm_hz: float = 1000.0
    yaw_hz: float = 250.0
    attitude_hz: float = 100.0
    position_hz: float = 50.0

    def validate(self, path: str = "controller_rates", *, min_hz: float = 0.0, max_hz: float = math.inf) -> None:
        """Every rate finite, > 0 and within [min_hz, max_hz] (a mission: its supervisor's
        rate and its simulation step's, MissionScenario.validate)."""
        for name in ("arm_hz", "yaw_hz", "attitude_hz", "position_hz"):
            value = getattr(self, name)
            check_positive(f"{path}.{name}", value)
            # A relative 1e-9 keeps 1/0.001 s and 1000 Hz equal.
            if value > max_hz * (1 + 1e-9):
                fail(
                    f"{path}.{name}",
                    f"{value:g} Hz is faster than the simulation step ({max_hz:g} Hz): "
                    "the plant would never see the extra samples",
                )
            if value < min_hz * (1 - 1e-9):
                fail(
                    f"{path}.{name}",
                    f"{value:g} Hz is slower than the supervisor ({min_hz:g} Hz): "
                    "the loop would skip the supervisor's commands",
                )


@dataclass
class ArmHoldConfig:
    """Joint-space PD + gravity compensation that holds the arm at its initial pose."""

    # Joint stiffness, N m/rad, and damping, N m s/rad, per joint 1..7; > 0, no upper
    # bound: the torque is clipped to the effort limits, and a gain the 1 kHz loop cannot
    # hold diverges, which the run reports.
    stiffness_N_m_rad: list[float] = field(default_factory=lambda: [800.0, 800.0, 500.0, 500.0, 200.0, 100.0, 100.0])
    damping_N_m_s_rad: list[float] = field(default_factory=lambda: [80.0, 80.0, 40.0, 40.0, 10.0, 5.0, 5.0])

    def validate(self, path: str = "arm_hold") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        check_finite_vector(f"{path}.stiffness_N_m_rad", self.stiffness_N_m_rad, 7)
        check_finite_vector(f"{path}.damping_N_m_s_rad", self.damping_N_m_s_rad, 7)
        for i, (k, d) in enumerate(zip(self.stiffness_N_m_rad, self.damping_N_m_s_rad)):
            check_positive(f"{path}.stiffness_N_m_rad[{i}]", k)
            check_positive(f"{path}.damping_N_m_s_rad[{i}]", d)


@dataclass
class ProtectionWallConfig:
    """A virtual wall fixed in the arm base frame m: the allowed side is
    ``n̂ · p_mE ≥ offset_m`` (n̂ = normal_m / |normal_m|, pointing into the allowed side).

    Off by default: a wall belongs to a task and an airframe. The default geometry,
    once enabled, keeps the tcp at least 0.10 m from the plane of the arm's mounting
    face (+z_m points away from the fuselage on both airframes).
    """

    # Apply the wall force.
    enabled: bool = False
    # Wall normal in m (any length > 0), pointing into the allowed half-space, 1.
    normal_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Wall position along the unit normal, m: within ±LWR_REACH_M (a wall beyond the arm's
    # reach is never met, or never left).
    offset_m: float = 0.10
    # Wall stiffness along the normal, N/m (penetration ≈ K_x s / (K_x + k_wall) for a
    # target s beyond the wall: ~1 mm at the defaults for s = 0.05 m).
    stiffness_N_m: float = 20000.0
    # Wall damping along the normal while penetrating, N s/m (≈ critical for ~2 kg).
    damping_N_s_m: float = 400.0

    def validate(self, path: str = "impedance.wall") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        check_finite_vector(f"{path}.normal_m", self.normal_m, 3)
        if np.linalg.norm(self.normal_m) == 0.0:
            fail(f"{path}.normal_m", "must not be the zero vector")
        check_range(f"{path}.offset_m", self.offset_m, -LWR_REACH_M, LWR_REACH_M, why="m; the LWR's reach")
        check_positive(f"{path}.stiffness_N_m", self.stiffness_N_m)
        check_positive(f"{path}.damping_N_s_m", self.damping_N_s_m, allow_zero=True)


@dataclass
class ImpedanceConfig:
    """Cartesian impedance + null-space CoG control of the LWR (paper sec. III).

    The gains (stiffnesses, dampings) are > 0 (or >= 0) with no upper bound: the commanded
    torque is clipped to the joints' effort limits, and a gain the 1 kHz loop cannot hold
    diverges, which the run reports; a larger pinv_damping or yaw_joint_damping only slows
    the arm or the yaw down."""

    # "plane": 7 DoF, arm CoG pulled toward the vertical plane P (experiments of sec. V);
    # "yaw_axis": 8 DoF (Flettner, Fig. 3), helicopter yaw is the first joint and the
    # CoG is pulled toward the yaw axis (output ``yaw_target`` drives the yaw loop).
    mode: str = "plane"
    # K_x, diagonal in the arm-base axes m: [x, y, z] N/m, then [rx, ry, rz] N m/rad; each
    # > 0, no upper bound: the commanded torque is clipped to the joints' effort limits
    # (torque_limit_fraction), and a stiffness the 1 kHz loop cannot hold diverges, which
    # the run reports (studies use stiffer gains to saturate the joints on purpose).
    stiffness_diag: list[float] = field(default_factory=lambda: [800.0, 800.0, 800.0, 60.0, 60.0, 60.0])
    # D_x, diagonal in m: [x, y, z] N s/m, then [rx, ry, rz] N m s/rad. Damping ratio
    # ≈ 0.7 for the default K_x and the LWR's Cartesian inertia at the default pose
    # (translational 1.8–7.4 kg, rotational 0.07–0.32 kg m², rotor inertia included).
    damping_diag: list[float] = field(default_factory=lambda: [60.0, 60.0, 60.0, 4.0, 4.0, 4.0])
    # k_cog of f_CoG = -k_cog d - c_cog ḋ at the elbow, N/m (0: no CoG control).
    cog_stiffness_N_m: float = 800.0
    # c_cog, on the CoG's velocity along d relative to the fuselage, N s/m.
    cog_damping_N_s_m: float = 40.0
    # Plane P in the fuselage frame H (mode "plane"): normal (any length > 0), 1, and a
    # point, m. Default: the helicopter's vertical x–z symmetry plane (y_H = 0), which
    # holds Ho, the yaw axis and the arm base on both airframes. The CoG is kept from
    # moving sideways: sec. V, Fig. 7 — "the implemented manipulator controller tried to
    # prevent the motion of CoG along the y-direction" (lateral CoG motion is what
    # excited the helicopter in x through the rotor's 90° phase shift).
    plane_normal_H: list[float] = field(default_factory=lambda: [0.0, 1.0, 0.0])
    # The point within ±MAX_BODY_OFFSET_M of Ho (the CoG it holds is on the airframe).
    plane_point_H_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Where f_CoG acts: "elbow" (origin of lwr_link_4, the 4th joint; eq. 13 of the paper)
    # or "cog" (the arm's CoM itself: τ_CoG is then the exact gradient of -k_cog |d|²/2,
    # so the null-space motion descends the CoG distance).
    cog_force_point: str = "elbow"
    # Joint damping added to τ_CoG before the projection (damps the self-motion), N m s/rad.
    # At 1 (with k_cog 400) the self-motion of the disturbed hover (gust + sway) swung the
    # elbow round by 2-3 rad into another branch and stayed there, the CoG 55 mm off P;
    # 4 with k_cog 800 brings it back (main_tail: 35 mm RMS, 3 mm at the end).
    null_space_damping_N_m_s_rad: float = 4.0
    # Joint-limit avoidance in the null space: a spring pushes each joint back once it is
    # within the margin of its limit (the continuous plant does not enforce the limits),
    # N m/rad (0: off), and the margin, rad: at most half the narrowest joint range
    # (LWR_NARROWEST_HALF_RANGE_RAD, joints 2, 4, 6: ±120°), else the spring acts on every pose.
    joint_limit_stiffness_N_m_rad: float = 100.0
    joint_limit_margin_rad: float = 0.25
    # λ of the damped pseudo-inverse J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ (0: Moore–Penrose), in the
    # units of J's singular values (m for the translational rows). The LWR's smallest
    # singular value at the default pose is 0.17.
    pinv_damping: float = 0.01
    # Fraction of each joint's effort limit (LWR: 176, 176, 100, 100, 100, 38, 38 N m)
    # that the commanded torque is clipped to, 1.
    torque_limit_fraction: float = 1.0
    # Time constant of the LWR's joint-torque loop (first order), s; 0: ideal (no
    # JointTorqueLag is inserted); at most MAX_TORQUE_LAG_S.
    torque_lag_s: float = 0.0
    # Mode "yaw_axis": admittance of the yaw joint. The controller integrates
    # ψ̇_d = τ_ψ / b_ψ (τ_ψ: the yaw-joint component of the 8-joint null-space torque of
    # eq. 16) into its output yaw_target, which the helicopter's yaw loop follows;
    # b_ψ in N m s/rad (at 50 the yaw took tens of seconds to follow a 0.15 m side
    # offset of the tcp target).
    yaw_joint_damping_N_m_s_rad: float = 10.0
    # Mode "yaw_axis": stiffness of the yaw joint's null-space spring to the home heading
    # (the yaw at start), N m/rad; weak, it only makes the yaw self-motion that leaves the
    # CoG on the axis settle instead of drifting (0: off).
    yaw_home_stiffness_N_m_rad: float = 0.5
    # Mode "yaw_axis": |ψ̇_d| limit, rad/s; at most the safe envelope's rate (safety.Envelope).
    yaw_rate_limit_rad_s: float = 0.3
    # Mode "yaw_axis": anti-windup, yaw_target stops moving away from the measured yaw
    # beyond this lead, rad.
    yaw_offset_limit_rad: float = 0.2
    # Frame of the ``ee_target`` input: "world" (W: a world-fixed target, the arm
    # compensates the helicopter's motion through the measured fuselage state) or "base"
    # (m: the target relative to the arm base, as visual tracking gives it, paper sec.
    # III; the measured fuselage position then cancels out of the tracking error).
    target_frame: str = "world"
    # The protection wall.
    wall: ProtectionWallConfig = field(default_factory=ProtectionWallConfig)

    def plane_unit_normal_H(self) -> np.ndarray:
        """The unit normal of the plane P in H (``plane_normal_H`` normalised), 1."""
        normal = np.asarray(self.plane_normal_H, float)
        return normal / np.linalg.norm(normal)

    def validate(self, path: str = "impedance") -> "ImpedanceConfig":
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range. Returns self."""
        if self.mode not in IMPEDANCE_MODES:
            fail(f"{path}.mode", f"unknown mode {self.mode!r}; allowed: {', '.join(IMPEDANCE_MODES)}")
        if self.target_frame not in TARGET_FRAMES:
            fail(f"{path}.target_frame", f"unknown frame {self.target_frame!r}; allowed: {', '.join(TARGET_FRAMES)}")
        if self.cog_force_point not in COG_FORCE_POINTS:
            fail(
                f"{path}.cog_force_point",
                f"unknown point {self.cog_force_point!r}; allowed: {', '.join(COG_FORCE_POINTS)}",
            )
        for name, matrix in (("stiffness_diag", "K_x"), ("damping_diag", "D_x")):
            values = getattr(self, name)
            check_finite_vector(f"{path}.{name}", values, 6)
            for i, value in enumerate(values):
                if not value > 0.0:
                    fail(f"{path}.{name}[{i}]", f"must be > 0 ({matrix} symmetric positive definite), got {value}")
        for name in (
            "cog_stiffness_N_m",
            "cog_damping_N_s_m",
            "null_space_damping_N_m_s_rad",
            "pinv_damping",
            "torque_lag_s",
            "joint_limit_stiffness_N_m_rad",
        ):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        check_at_most(
            f"{path}.torque_lag_s",
            self.torque_lag_s,
            MAX_TORQUE_LAG_S,
            allow_zero=True,
            why="s; a torque loop 100x slower than the LWR's 1 kHz cycle is no torque-controlled joint",
        )
        check_at_most(
            f"{path}.joint_limit_margin_rad",
            self.joint_limit_margin_rad,
            LWR_NARROWEST_HALF_RANGE_RAD,
            allow_zero=True,
            why="rad; half the narrowest joint range, ±120°: beyond it the spring acts on every pose",
        )
        check_finite_vector(f"{path}.plane_normal_H", self.plane_normal_H, 3)
        if np.linalg.norm(self.plane_normal_H) == 0.0:
            fail(f"{path}.plane_normal_H", "must not be the zero vector")
        check_finite_vector(
            f"{path}.plane_point_H_m",
            self.plane_point_H_m,
            3,
            bound=MAX_BODY_OFFSET_M,
            why="m; P holds the arm's CoG, on the airframe",
        )
        if not 0.0 < self.torque_limit_fraction <= 1.0:
            fail(f"{path}.torque_limit_fraction", f"must be in (0, 1], got {self.torque_limit_fraction}")
        check_positive(f"{path}.yaw_joint_damping_N_m_s_rad", self.yaw_joint_damping_N_m_s_rad)
        check_at_most(
            f"{path}.yaw_rate_limit_rad_s",
            self.yaw_rate_limit_rad_s,
            Envelope().max_rate_rad_s,
            why="rad/s; the safe envelope's rate, beyond which a run counts as diverged",
        )
        check_positive(f"{path}.yaw_home_stiffness_N_m_rad", self.yaw_home_stiffness_N_m_rad, allow_zero=True)
        if not 0.0 < self.yaw_offset_limit_rad <= math.pi:
            fail(f"{path}.yaw_offset_limit_rad", f"must be in (0, pi], got {self.yaw_offset_limit_rad}")
        self.wall.validate(f"{path}.wall")
        return self


@dataclass
class DisturbanceConfig:
    """The disturbed hover that compares coupling modes run against run (issue 4)."""

    # Apply the gust and the end-effector target motion.
    enabled: bool = False
    # Lateral gust on the fuselage: a (1 − cos) pulse of this peak force along W y, N;
    # |peak| <= MAX_GUST_FORCE_N.
    gust_peak_N: float = 80.0
    # Gust start and duration, s; no upper bound: the force is bounded, and a longer
    # gust is a steadier side force.
    gust_start_s: float = 1.0
    gust_duration_s: float = 2.0
    # Slow end-effector target motion along W y: amplitude (m; |A| <= LWR_REACH_M, the
    # arm's reach) and period (s) of a (1 − cos) sway that starts at rest at
    # ``target_start_s``. The start times have no upper bound: a later start only never comes.
    target_amplitude_m: float = 0.05
    target_period_s: float = 8.0
    target_start_s: float = 0.5

    def validate(self, path: str = "disturbance") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        check_range(
            f"{path}.gust_peak_N",
            self.gust_peak_N,
            -MAX_GUST_FORCE_N,
            MAX_GUST_FORCE_N,
            why="N; twice the side force of a severe 45-kt gust on the fuselage",
        )
        check_range(
            f"{path}.target_amplitude_m", self.target_amplitude_m, -LWR_REACH_M, LWR_REACH_M, why="m; the LWR's reach"
        )
        for name in ("gust_start_s", "target_start_s"):
            check_positive(f"{path}.{name}", getattr(self, name), allow_zero=True)
        for name in ("gust_duration_s", "target_period_s"):
            check_positive(f"{path}.{name}", getattr(self, name))


@dataclass
class ArmSwingConfig:
    """The arm swinging through its workspace at its rated speed while it is held in
    joint space (coupling "none"): each joint of ``joints`` follows
    ``q0 + A (1 − cos(2π (t − t0)/P))/2``, one out-and-back swing of period P from rest
    at t0, whose peak rate ``A π / P`` is ``speed_fraction`` times the joint's rated
    speed (the model's velocity limit, models/README.md §2.3: 110–204 °/s), toward the
    middle of the joint's range. A robustness study's time-domain case (issue 15)."""

    enabled: bool = False
    # The swinging joints, numbered 1..7: the shoulder, the elbow and the upper arm
    # move the arm's mass most.
    joints: list[int] = field(default_factory=lambda: [1, 2, 4])
    # Peak joint rate as a fraction of its rated speed, 1: in (0, 1], no joint moves faster
    # than rated. The period and start have no upper bound (a slower or later swing).
    speed_fraction: float = 1.0
    # One swing, s: with P = 2 s joints 1, 2 swing 70°, joint 4 81° at full speed.
    period_s: float = 2.0
    # Swing start, s (at rest before: the diagram trims and linearises at t = 0).
    start_s: float = 0.5

    def validate(self, path: str = "arm_swing") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        if (
            len(self.joints) == 0
            or len(set(self.joints)) != len(self.joints)
            or not all(
                isinstance(j, (int, np.integer)) and not isinstance(j, bool) and 1 <= j <= 7 for j in self.joints
            )
        ):
            fail(f"{path}.joints", f"expected distinct joint numbers in 1..7, got {self.joints}")
        check_at_most(
            f"{path}.speed_fraction", self.speed_fraction, 1.0, why="of the joint's rated speed, which no joint exceeds"
        )
        check_positive(f"{path}.period_s", self.period_s)
        check_positive(f"{path}.start_s", self.start_s, allow_zero=True)


# MIL-F-8785C §3.7.2.3 (fig. 11, low altitude): wind speed at 20 ft, W20, per turbulence
# intensity, kt; σ_w = 0.1 W20. 1 kt = 0.514444 m/s.
TURBULENCE_W20_KT = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
# The low-altitude Dryden scale laws hold for 10 ft <= h <= 1000 ft (MIL-F-8785C §3.7.2.3), m.
TURBULENCE_ALTITUDE_RANGE_M = (3.048, 304.8)
# Taylor's frozen-turbulence hypothesis needs a convection speed; below this mean wind the
# Dryden time scales L/V grow without bound (and the spec pairs turbulence with wind), m/s.
TURBULENCE_MIN_MEAN_WIND_M_S = 0.5
# The surface roughness z0 of MIL-F-8785C's low-altitude mean-wind profile (§3.7.3,
# u(h) = W20 ln(h/z0)/ln(20 ft/z0)): 0.15 ft for Category C flight phases (terminal,
# low and slow near the ground, as the hover over the pole is), ft.
TURBULENCE_ROUGHNESS_FT = 0.15
TURBULENCE_REFERENCE_HEIGHT_FT = 20.0
FT_M = 0.3048  # m per ft (exact)


@dataclass
class AirframeAerodynamics:
    """Fuselage drag of one airframe (derivation: aerial_manip/physics/turbulence.py). The rotor's
    response to the wind reads the blade data of ``RotorConfig.blades`` (ROTOR_BLADES).

    The defaults are the main–tail airframe's; ``TurbulenceConfig.flettner`` holds the Flettner's.
    """

    # Equivalent flat-plate areas Σ C_D A of the fuselage (bluff components of
    # models/README.md §5 projected along x_H, y_H, z_H), m²; each at most
    # MAX_DRAG_AREA_M2 (the main rotor's disc, π 1.6² = 8 m², bounds what the airframe presents).
    fuselage_drag_area_m2: list[float] = field(default_factory=lambda: [0.41, 1.13, 0.87])
    # Where the x, y and z drag forces act (centroids of those C_D A), in H, m:
    # [x, y, z] of the x-force, then of the y-force, then of the z-force (9 values), each
    # within ±MAX_CENTRE_OF_PRESSURE_M of Ho: on the airframe.
    fuselage_centre_of_pressure_H_m: list[float] = field(
        default_factory=lambda: [0.07, 0.0, -0.06, -0.21, 0.0, 0.0, -0.06, 0.0, -0.05]
    )
    # The share of each axis' drag area that lies in the rotor's wake (the components
    # within 0.8 R of a mast, the contracted slipstream below the disc; derivation:
    # aerial_manip/physics/turbulence.py), 1, each in [0, 1]: it sees the downwash besides
    # the wind. main_tail: all of x, the side area but the fin and the aft boom, the plan
    # area but the aft boom.
    wake_fraction: list[float] = field(default_factory=lambda: [1.0, 0.86, 0.94])
    # Where the wake part's x, y and z drag forces act (its C_D A centroids), in H, m (9
    # values as fuselage_centre_of_pressure_H_m, within ±MAX_CENTRE_OF_PRESSURE_M); the rest
    # of each axis acts where the whole axis' moment is kept.
    wake_centre_of_pressure_H_m: list[float] = field(
        default_factory=lambda: [0.07, 0.0, -0.06, 0.04, 0.0, -0.05, 0.04, 0.0, -0.07]
    )

    def validate(self, path: str) -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        check_finite_vector(f"{path}.fuselage_drag_area_m2", self.fuselage_drag_area_m2, 3)
        for i, value in enumerate(self.fuselage_drag_area_m2):
            check_at_most(
                f"{path}.fuselage_drag_area_m2[{i}]",
                value,
                MAX_DRAG_AREA_M2,
                allow_zero=True,
                why="m^2; the main rotor's disc bounds what the airframe presents",
            )
        check_finite_vector(
            f"{path}.fuselage_centre_of_pressure_H_m",
            self.fuselage_centre_of_pressure_H_m,
            9,
            bound=MAX_CENTRE_OF_PRESSURE_M,
            why="m from Ho: on the airframe",
        )
        check_finite_vector(f"{path}.wake_fraction", self.wake_fraction, 3)
        for i, value in enumerate(self.wake_fraction):
            check_at_most(
                f"{path}.wake_fraction[{i}]",
                value,
                1.0,
                allow_zero=True,
                why="of the axis' drag area, the part of it in the rotor's wake",
            )
        check_finite_vector(
            f"{path}.wake_centre_of_pressure_H_m",
            self.wake_centre_of_pressure_H_m,
            9,
            bound=MAX_CENTRE_OF_PRESSURE_M,
            why="m from Ho: on the airframe",
        )


@dataclass
class TurbulenceConfig:
    """Mean wind and Dryden turbulence (MIL-F-8785C low altitude) and the loads they cause.

    Model, derivation and sources: aerial_manip/physics/turbulence.py.
    """

    # Apply the wind and its aerodynamic loads.
    enabled: bool = False
    # Turbulence intensity, one of TURBULENCE_W20_KT: W20 = 15 / 30 / 45 kt.
    intensity: str = "light"
    # W20 in m/s to use instead of the intensity's (0: use ``intensity``), m/s; at most
    # severe's 45 kt (23.2 m/s), where MIL-F-8785C's low-altitude intensities end.
    wind_speed_at_20ft_m_s: float = 0.0
    # Height above ground of the scale laws, m, within TURBULENCE_ALTITUDE_RANGE_M
    # (10-1000 ft); the hover over the pole is ~10 m up.
    altitude_m: float = 10.0
    # The direction the mean wind blows toward, in W (horizontal, z = 0; normalised), 1.
    # Default: a headwind for the helicopter at yaw 0 (toward -x_W). Its speed is not an
    # input: MIL-F-8785C's profile from W20 at altitude_m (mean_wind_speed_m_s; light at
    # 10 m: 8.50 m/s), at least TURBULENCE_MIN_MEAN_WIND_M_S and at most the airframe's
    # speed limit (MAX_ADVANCE_RATIO: the hover models' airspeed; Scenario.validate).
    mean_wind_direction_W: list[float] = field(default_factory=lambda: [-1.0, 0.0, 0.0])
    # The wind (mean and turbulence) is zero until start_s, then fades in over ramp_s with
    # a raised cosine, s.
    start_s: float = 1.0
    ramp_s: float = 3.0
    # Seed of the white noise (the record is a pure function of this section), 1.
    seed: int = 0
    # Sample rate, Hz, and length, s, of the turbulence record generated at construction;
    # past its end the record is read backwards (mirrored), so the wind stays continuous.
    # 5 Hz resolves the spectrum to 2.5 Hz, about V/(2R) = 2.7 Hz (light at 10 m, 8.5 m/s,
    # R = 1.6 m) where the eddies shrink below the rotor disc and average out over it (which
    # a point wind does not represent); a finer record only costs integrator steps (20 Hz:
    # 1.75× the steps, measured with the former 3 m/s mean).
    sample_rate_hz: float = 5.0
    record_s: float = 600.0
    # Fuselage drag per airframe.
    main_tail: AirframeAerodynamics = field(default_factory=AirframeAerodynamics)
    flettner: AirframeAerodynamics = field(
        default_factory=lambda: AirframeAerodynamics(
            fuselage_drag_area_m2=[0.55, 1.28, 1.02],
            fuselage_centre_of_pressure_H_m=[-0.02, 0.0, 0.0, -0.24, 0.0, 0.03, -0.19, 0.0, -0.01],
            wake_fraction=[0.95, 0.83, 0.86],
            wake_centre_of_pressure_H_m=[0.06, 0.0, -0.01, 0.03, 0.0, -0.03, 0.01, 0.0, -0.06],
        )
    )

    def wind_speed_at_20ft_m_s_resolved(self) -> float:
        """W20, m/s: the override when > 0, else the intensity's (MIL-F-8785C)."""
        if self.wind_speed_at_20ft_m_s > 0.0:
            return float(self.wind_speed_at_20ft_m_s)
        return TURBULENCE_W20_KT[self.intensity] * KNOT_M_S

    def mean_wind_speed_m_s(self) -> float:
        """The mean wind at ``altitude_m`` from W20, MIL-F-8785C's low-altitude profile
        u(h) = W20 ln(h/z0)/ln(20 ft/z0), z0 = TURBULENCE_ROUGHNESS_FT, m/s."""
        z0 = TURBULENCE_ROUGHNESS_FT
        return (
            self.wind_speed_at_20ft_m_s_resolved()
            * math.log(self.altitude_m / FT_M / z0)
            / math.log(TURBULENCE_REFERENCE_HEIGHT_FT / z0)
        )

    def mean_wind_W_m_s(self) -> list[float]:
        """The mean wind in W, m/s: ``mean_wind_speed_m_s`` along ``mean_wind_direction_W``."""
        direction = self.mean_wind_direction_W
        norm = math.hypot(direction[0], direction[1])
        speed = self.mean_wind_speed_m_s()
        return [speed * direction[0] / norm, speed * direction[1] / norm, 0.0]

    def w20_field(self) -> str:
        """The field that sets W20 (for an error message): the override or the intensity."""
        return "wind_speed_at_20ft_m_s" if self.wind_speed_at_20ft_m_s > 0.0 else "intensity"

    def aerodynamics(self, airframe: str) -> AirframeAerodynamics:
        """The aerodynamic data of ``airframe`` (one of AIRFRAMES)."""
        if airframe not in AIRFRAMES:
            raise ValueError(f"unknown airframe {airframe!r}; allowed: {', '.join(AIRFRAMES)}")
        return getattr(self, airframe)

    def validate(self, path: str = "turbulence") -> None:
        """Raises ConfigError naming the first bad field (under ``path``) and its allowed range."""
        if self.intensity not in TURBULENCE_W20_KT:
            fail(f"{path}.intensity", f"unknown intensity {self.intensity!r}; allowed: {', '.join(TURBULENCE_W20_KT)}")
        check_at_most(
            f"{path}.wind_speed_at_20ft_m_s",
            self.wind_speed_at_20ft_m_s,
            TURBULENCE_W20_KT["severe"] * KNOT_M_S,
            allow_zero=True,
            why="m/s; MIL-F-8785C's low-altitude intensities end at severe, 45 kt",
        )
        low, high = TURBULENCE_ALTITUDE_RANGE_M
        if not (math.isfinite(self.altitude_m) and low <= self.altitude_m <= high):
            fail(
                f"{path}.altitude_m",
                f"must be in [{low}, {high}] m (10-1000 ft, the low-altitude Dryden model), got {self.altitude_m}",
            )
        check_finite_vector(f"{path}.mean_wind_direction_W", self.mean_wind_direction_W, 3)
        if self.mean_wind_direction_W[2] != 0.0:
            fail(f"{path}.mean_wind_direction_W", f"must be horizontal (z = 0), got {list(self.mean_wind_direction_W)}")
        if math.hypot(self.mean_wind_direction_W[0], self.mean_wind_direction_W[1]) < 1e-6:
            fail(
                f"{path}.mean_wind_direction_W",
                f"must be a horizontal direction (|v| > 0), got {list(self.mean_wind_direction_W)}",
            )
        speed = self.mean_wind_speed_m_s()
        if speed < TURBULENCE_MIN_MEAN_WIND_M_S:
            fail(
                f"{path}.{self.w20_field()}",
                f"gives a mean wind of {speed:.4g} m/s at {self.altitude_m:g} m "
                f"(MIL-F-8785C's profile), which must be >= {TURBULENCE_MIN_MEAN_WIND_M_S} m/s (the frozen "
                "turbulence is convected by the mean wind)",
            )
        check_positive(f"{path}.start_s", self.start_s, allow_zero=True)
        for name in ("ramp_s", "sample_rate_hz", "record_s"):
            check_positive(f"{path}.{name}", getattr(self, name))
        check_int(f"{path}.seed", self.seed, low=0)
        samples = self.record_s * self.sample_rate_hz
        if samples < 2 or samples > 2e7:
            fail(f"{path}.record_s", f"record_s × sample_rate_hz = {samples:.0f} samples; allowed 2 to 2e7")
        for name in AIRFRAMES:
            getattr(self, name).validate(f"{path}.{name}")


@dataclass
class Scenario:
    """Everything one run needs; nested like Drake's hardware_sim ``Scenario``."""

    airframe: AirframeConfig = field(default_factory=AirframeConfig)
    arm: ArmConfig = field(default_factory=ArmConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)
    rotor: RotorConfig = field(default_factory=RotorConfig)
    helicopter_control: HelicopterControlConfig = field(default_factory=HelicopterControlConfig)
    arm_hold: ArmHoldConfig = field(default_factory=ArmHoldConfig)
    impedance: ImpedanceConfig = field(default_factory=ImpedanceConfig)
    # Coupling mode, one of COUPLINGS. Except "none", it also decides the null-space CoG
    # control (impedance.mode, CoG on/off) and the compensator (helicopter_control.compensator):
    # independent: no CoG control, no C; kinematic: CoG plane; kinematic_yaw: CoG to the
    # yaw axis (8 DoF); dynamic: C only; full: CoG plane + C; full_yaw: CoG to the yaw
    # axis (8 DoF) + C.
    coupling: str = "none"
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    arm_swing: ArmSwingConfig = field(default_factory=ArmSwingConfig)
    turbulence: TurbulenceConfig = field(default_factory=TurbulenceConfig)
    # Standard gravity, m/s² (ISO 80000-3); 0 (free-fall and momentum studies) to
    # MAX_GRAVITY_M_S2: no rotor here lifts its airframe at twice g0 (thrust-to-weight 1.58
    # and 1.77 at g0, models/README.md §7.5).
    gravity_m_s2: float = 9.81

    def initial_arm_pose(self) -> list[float]:
        """arm.q0_rad, or the airframe's standard pose (ARM_POSES) when it is null, rad."""
        if self.arm.q0_rad is not None:
            return [float(q) for q in self.arm.q0_rad]
        return list(ARM_POSES[self.airframe.name])

    def rotor_config(self) -> RotorConfig:
        """``rotor`` with its empty fields filled with the airframe's values (ROTOR_BLADES)."""
        return self.rotor.for_airframe(self.airframe.name)

    def validate(self, path: str = "") -> "Scenario":
        """Raises ConfigError naming the bad field (under ``path``, e.g. "scenario" in a
        mission file); returns self."""
        at = f"{path}." if path else ""
        self.airframe.validate(f"{at}airframe")
        self.arm.validate(f"{at}arm")
        self.scene.validate(f"{at}scene")
        self.rotor.validate(f"{at}rotor")
        self.helicopter_control.validate(f"{at}helicopter_control")
        self.arm_hold.validate(f"{at}arm_hold")
        self.impedance.validate(f"{at}impedance")
        self.disturbance.validate(f"{at}disturbance")
        self.arm_swing.validate(f"{at}arm_swing")
        self.turbulence.validate(f"{at}turbulence")
        if self.coupling not in COUPLINGS:
            fail(f"{at}coupling", f"unknown coupling mode {self.coupling!r}; allowed: {', '.join(COUPLINGS)}")
        if self.coupling in YAW_AXIS_COUPLINGS and self.airframe.name not in YAW_JOINT_AIRFRAMES:
            fail(
                f"{at}coupling",
                f"{self.coupling} uses the helicopter's yaw as the arm's 8th joint, which needs "
                f"the arm's first axis off the yaw axis ({', '.join(YAW_JOINT_AIRFRAMES)}); on airframe.name "
                f"{self.airframe.name!r} joint 1 lies on the yaw axis: use kinematic or full there",
            )
        if self.arm_swing.enabled and self.coupling != "none":
            fail(
                f"{at}arm_swing.enabled",
                f"the swing drives the joint hold (coupling none), got coupling {self.coupling!r}",
            )
        check_at_most(
            f"{at}gravity_m_s2",
            self.gravity_m_s2,
            MAX_GRAVITY_M_S2,
            allow_zero=True,
            why="m/s^2; the rotors' stall-limited thrust is 1.58 (main_tail) and 1.77 (flettner) times "
            "the take-off weight at g0: at 2 g0 neither hovers",
        )
        limit = self.speed_limit_m_s()
        why = f"m/s; the hover models' airspeed, advance ratio {MAX_ADVANCE_RATIO:g} of this rotor's tip speed"
        wind = self.turbulence.mean_wind_speed_m_s()
        if wind > limit:
            fail(
                f"{at}turbulence.{self.turbulence.w20_field()}",
                f"gives a mean wind of {wind:.4g} m/s at {self.turbulence.altitude_m:g} m (MIL-F-8785C's profile "
                f"from W20 = {self.turbulence.wind_speed_at_20ft_m_s_resolved():.4g} m/s); it must be at most "
                f"{limit:.4g} ({why})",
            )
        check_at_most(
            f"{at}helicopter_control.integral_speed_limit_m_s",
            self.helicopter_control.integral_speed_limit_m_s,
            limit,
            why=why,
        )
        return self

    def speed_limit_m_s(self) -> float:
        """The fastest flight (or wind) relative to the air the rotor models hold for:
        MAX_ADVANCE_RATIO of the rotor's tip speed Ω R, m/s."""
        blades = self.rotor.blades(self.airframe.name)
        return MAX_ADVANCE_RATIO * blades.speed_rad_s * blades.radius_m


def coupled(scenario: Scenario) -> Scenario:
    """A copy of ``scenario`` with the settings that its coupling mode decides."""
    result = copy.deepcopy(scenario)
    mode = result.coupling
    if mode == "none":
        return result.validate()
    result.helicopter_control.compensator = mode in ("dynamic", "full", "full_yaw")
    result.impedance.mode = "yaw_axis" if mode in ("kinematic_yaw", "full_yaw") else "plane"
    if mode in ("independent", "dynamic"):
        result.impedance.cog_stiffness_N_m = 0.0
        result.impedance.cog_damping_N_s_m = 0.0
    return result.validate()


def resolve_field_types(schema) -> None:
    """Replaces the string annotations of ``schema``'s fields, and of the dataclasses
    nested in it, by the types they name (in place, once per class).

    A module with ``from __future__ import annotations`` (sensors/estimation.py) leaves
    each ``Field.type`` a string; Drake's ``yaml_load_typed`` reads ``Field.type`` and
    asserts (``AssertionError: <value>``) on a string, so such a section could not be loaded."""
    if not dataclasses.is_dataclass(schema) or getattr(schema, "_field_types_resolved", None) is schema:
        return
    hints = typing.get_type_hints(schema)
    for item in dataclasses.fields(schema):
        item.type = hints[item.name]
    schema._field_types_resolved = schema
    for hint in hints.values():
        for inner in (hint, *typing.get_args(hint)):
            resolve_field_types(inner)


def _check_keys(raw, schema, path: str) -> None:
    """Names the first unknown key or mistyped section of a raw YAML mapping."""
    if not isinstance(raw, dict):
        fail(path or "scenario", f"expected a mapping, got {type(raw).__name__}")
    hints = typing.get_type_hints(schema)
    names = [f.name for f in dataclasses.fields(schema)]
    for key, value in raw.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in names:
            fail(where, f"unknown key; allowed: {', '.join(names)}")
        hint, nullable = hints[key], ""
        # `float | None` is a types.UnionType, `Optional[float]` a typing.Union.
        if typing.get_origin(hint) in (typing.Union, types.UnionType) and type(None) in typing.get_args(hint):
            if value is None:
                continue
            hint, nullable = next(a for a in typing.get_args(hint) if a is not type(None)), " or null"
        if dataclasses.is_dataclass(hint):
            _check_keys(value, hint, where)
        elif hint is float and not _is_number(value):
            fail(where, f"expected a number{nullable}, got {value!r}")
        elif hint is int and not is_int(value):
            fail(where, f"expected an integer{nullable}, got {value!r}")
        elif hint is bool and not isinstance(value, bool):
            fail(where, f"expected true or false{nullable}, got {value!r}")
        elif hint is str and not isinstance(value, str):
            fail(where, f"expected a string{nullable}, got {value!r}")
        elif typing.get_origin(hint) is list and dataclasses.is_dataclass(typing.get_args(hint)[0]):
            # A list of sections (a mission's faults): each item is checked as its own section.
            if not isinstance(value, list):
                fail(where, f"expected a list{nullable}, got {value!r}")
            for i, item in enumerate(value):
                _check_keys(item, typing.get_args(hint)[0], f"{where}[{i}]")
        elif typing.get_origin(hint) is list:
            item = typing.get_args(hint)[0]
            ok = {str: lambda v: isinstance(v, str), int: is_int}.get(item, _is_number)
            if not isinstance(value, list) or not all(ok(v) for v in value):
                kind = {str: "strings", int: "integers"}.get(item, "numbers")
                fail(where, f"expected a list of {kind}{nullable}, got {value!r}")


def _is_number(value) -> bool:
    """A YAML number (int or float; NaN and inf are numbers here, validate() refuses them)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


# A configuration file larger than this is not one (a YAML overlay is a few kB), bytes.
MAX_CONFIG_FILE_BYTES = 10_000_000


def read_config_file(filename) -> str:
    """The text of a configuration file. ConfigError naming the path when it is missing,
    not a regular file, unreadable, binary (NUL bytes), not UTF-8 or implausibly large."""
    path = Path(filename)
    if not path.exists():
        raise ConfigError(f"{path}: no such file")
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder, not a file")
    if not path.is_file():
        raise ConfigError(f"{path}: not a regular file")
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_CONFIG_FILE_BYTES + 1)
    except OSError as error:
        raise ConfigError(f"{path}: cannot read it: {error.strerror or error}") from None
    if len(data) > MAX_CONFIG_FILE_BYTES:
        raise ConfigError(f"{path}: larger than {MAX_CONFIG_FILE_BYTES // 1_000_000} MB, not a configuration file")
    if b"\0" in data:
        raise ConfigError(f"{path}: not a text file (it holds NUL bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not UTF-8 text (byte {error.start} is 0x{data[error.start]:02x})") from None


def parse_yaml(text: str, source: str):
    """``yaml.safe_load(text)``; a syntax error becomes a one-line ConfigError naming
    ``source`` and where it is."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise ConfigError(f"{source}: malformed YAML{where}: {problem}") from None


def load_scenario(*, filename: str | Path | None = None, data: str | None = None, defaults=None, schema=None):
    """Loads a YAML overlay onto ``defaults`` (the built-in scenario) and validates it.

    ``schema`` (default ``Scenario``) may be any dataclass of this kind with ``validate()``
    (e.g. the mission's ``MissionScenario``)."""
    schema = schema if schema is not None else Scenario
    if (filename is None) == (data is None):
        raise TypeError("give exactly one of filename= or data=")
    source = str(filename) if filename is not None else "<data>"
    text = read_config_file(filename) if filename is not None else data
    raw = parse_yaml(text, source)
    defaults = defaults if defaults is not None else schema()
    if raw is None:
        return copy.deepcopy(defaults).validate()
    try:
        _check_keys(raw, schema, "")
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None
    resolve_field_types(schema)
    scenario = yaml_load_typed(schema=schema, data=text, defaults=copy.deepcopy(defaults))
    try:
        return scenario.validate()
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None
