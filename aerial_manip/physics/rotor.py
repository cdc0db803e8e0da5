"""Rotor dynamics: commanded lift and hub torques to the spatial force on the fuselage.

The rotor is not a body of the plant; its spin enters through the gyroscopic
torque ``-ω_WH × h`` with ``h = Σ I_r Ω s_i n_i`` (frame H), the 90° phase shift
of the paper: a roll torque on a spinning rotor produces a pitch rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pydrake.math as drake_math
from numba import njit
from pydrake.common.cpp_param import List
from pydrake.common.value import Value
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.core.config import RotorConfig
from aerial_manip.core.frames import FUSELAGE_STATE_SIZE, body_rates, skew
from aerial_manip.physics.applied_wrench import AppliedWrench
from aerial_manip.physics.faults import FaultWindow


@dataclass(frozen=True)
class RotorLayout:
    """Where the rotors sit on the fuselage (from the airframe's hub frames), in H.

    ``lift_rotors``: (p_H_hub, n_H shaft axis, spin sign) per lift rotor, sharing the
    lift equally. ``tail``: (p_H_hub, a_H thrust axis) of a tail rotor, or None when
    yaw comes from differential rotor torque (Flettner). ``airframe``: its name in
    ``config.AIRFRAMES``, whose blade data (``config.ROTOR_BLADES``) fill the rotor
    parameters a RotorConfig leaves empty.
    """

    fuselage_body_index: int
    lift_rotors: tuple[tuple[tuple[float, ...], tuple[float, ...], int], ...]
    tail: tuple[tuple[float, ...], tuple[float, ...]] | None
    airframe: str

    def angular_momentum_H(self, rotor: RotorConfig) -> np.ndarray:
        """Total rotor angular momentum h in H, kg m²/s."""
        rotor = rotor.for_airframe(self.airframe)
        h = np.zeros(3)
        for _, n_H, sign in self.lift_rotors:
            h += sign * rotor.spin_inertia_kg_m2 * rotor.speed_rad_s * np.asarray(n_H)
        return h

    @property
    def thrust_per_lift(self) -> float:
        """Thrust of each lift rotor per newton of net lift along z_H: tilted shafts
        (Flettner) each give lift/(Σ n_z) so that their resultant along z_H is the lift."""
        return 1.0 / float(np.sum([n_H[2] for _, n_H, _ in self.lift_rotors]))

    def yaw_wrench_per_torque(self) -> np.ndarray:
        """(6,): [τ; f] in H per N m of yaw torque: the tail rotor's thrust at the tail hub
        (with its side force and that force's roll/pitch moments), or a pure torque."""
        w = np.zeros(6)
        if self.tail is None:
            w[2] = 1.0
        else:
            p_tail, a_tail = (np.asarray(v) for v in self.tail)
            w[3:] = a_tail / np.cross(p_tail, a_tail)[2]
            w[:3] = np.cross(p_tail, w[3:])
        return w


def rotor_layout(am, rotor: RotorConfig) -> RotorLayout:
    """Reads the hub frames of the airframe model in ``am`` (an AerialManipulator)."""
    plant = am.plant
    context = plant.CreateDefaultContext()

    def pose(name):
        X = plant.CalcRelativeTransform(context, am.fuselage.body_frame(), plant.GetFrameByName(name, am.airframe))
        return X.translation(), X.rotation().matrix()

    # The hub frames name the airframe (models/README.md §5.3).
    if plant.HasFrameNamed("main_rotor_hub", am.airframe):
        p, R = pose("main_rotor_hub")
        lift = ((tuple(p), tuple(R[:, 2]), rotor.spin_direction),)
        p_tail, R_tail = pose("tail_rotor_hub")
        tail, airframe = (tuple(p_tail), tuple(R_tail[:, 1])), "main_tail"
    else:
        lift = []
        for name, sign in (("left_rotor_hub", 1), ("right_rotor_hub", -1)):
            p, R = pose(name)
            lift.append((tuple(p), tuple(R[:, 2]), sign * rotor.spin_direction))
        lift, tail, airframe = tuple(lift), None, "flettner"
    return RotorLayout(int(am.fuselage.index()), lift, tail, airframe)


def maximum(a, b):
    """max(a, b) for any scalar type (float, AutoDiffXd, Expression)."""
    return max(a, b) if isinstance(a, float) and isinstance(b, float) else drake_math.max(a, b)


def saturate_lower(value, limit):
    """max(value, limit) for any scalar type."""
    return max(value, limit) if isinstance(value, float) else drake_math.max(value, limit)


# The limits a rotor reports (its ``saturation`` output's order; ``limits_binding``).
LIMIT_NAMES = ("lift", "hub_torque", "power", "yaw_torque")

# Thrusts below this (N) count as this in T^{3/2}: its AutoDiff derivative at 0 is 0 · ∞.
_THRUST_FLOOR_N = 1e-6


@dataclass(frozen=True)
class RotorLimits:
    """The physical limits of an airframe's rotors and engine (models/README.md §7.5).

    ``max_thrust_per_rotor_N``: T_max = (C_T/σ)_max σ ρ π R² (ΩR)², the thrust at which the
    blades reach their stall blade loading; ``stall_lift_N``: the net lift along z_H at
    T_max (T_max / thrust_per_lift). ``available_power_W``: the engine's power that reaches
    the lift rotors (installed × lift-rotor share); ``power_thrust_per_rotor_N``: the thrust
    each lift rotor gives on its share of it, from P = T^{3/2}/(FM √(2ρA)) per rotor;
    ``power_lift_N`` its net lift. ``max_lift_N``: the smaller of the two lifts, the lift
    the rotors can hold. ``max_hub_torque_N_m``: the roll/pitch hub moment of the flap
    springs of all lift rotors with the discs at their stops, Σ K_hub β_max (the tilted
    thrust's moment T h β_max about Ho comes on top: a conservative limit for the lumped
    rotor, which counts the gyroscopic moment in it); ``max_flap_angle_rad``: β_max, the
    largest tilt of a tip-path plane relative to its shaft (the flapping rotor's limit).

    Yaw (``yaw_torque_bounds``): main–tail, the tail rotor's stall thrust (either sense) at
    its arm, ``max_tail_torque_N_m``, of which the main rotor's drag torque Q(T) takes its
    share unless the simulation applies that torque itself (``rotor.drag_torque``: then the
    yaw command is the tail rotor's whole torque); Flettner (``max_tail_torque_N_m`` None),
    differential collective at the lift held: one rotor's thrust rises toward T_max while
    the other's falls by as much (to no less than 0), so
    |τ_z| <= n_z (Q(min(2T, T_max)) − Q(max(2T − T_max, 0))).
    """

    max_thrust_per_rotor_N: float
    stall_lift_N: float
    available_power_W: float
    power_thrust_per_rotor_N: float
    power_lift_N: float
    max_lift_N: float
    max_hub_torque_N_m: float
    max_flap_angle_rad: float
    max_tail_torque_N_m: float | None
    # Q(T) = torque_coefficient · T^{3/2}, N m (the drag torque of one lift rotor).
    torque_coefficient: float
    # The main rotor's drag-torque sense that the tail rotor must offset in the yaw
    # command (spin direction; 0 when the simulation applies the drag torque itself).
    anti_torque_sign: float
    # The lift rotors' mean shaft z component (the yaw share of a differential torque).
    shaft_z: float

    @staticmethod
    def of(layout: "RotorLayout", rotor: RotorConfig) -> "RotorLimits":
        """The limits of the rotor of ``layout`` with the blade data of ``rotor``: the thrust
        at the stall blade loading and the hub torque at the flap stops (models/README.md §7.5)."""
        blades = rotor.blades(layout.airframe)
        drive = rotor.drive(layout.airframe)
        rho = rotor.air_density_kg_m3
        thrust = blades.max_thrust_N(rho, rotor.max_blade_loading)
        rotors = len(layout.lift_rotors)
        power = drive.installed_power_W * drive.lift_rotor_power_fraction
        root = np.sqrt(2.0 * rho * np.pi * blades.radius_m**2)
        power_thrust = float((power / rotors * rotor.figure_of_merit * root) ** (2.0 / 3.0))
        if layout.tail is None:
            tail = None
        else:
            p_tail, a_tail = (np.asarray(v) for v in layout.tail)
            arm = abs(float(np.cross(p_tail, a_tail)[2]))
            tail = drive.tail_rotor_max_thrust_N(rho, rotor.max_blade_loading) * arm
        return RotorLimits(
            max_thrust_per_rotor_N=thrust,
            stall_lift_N=thrust / layout.thrust_per_lift,
            available_power_W=power,
            power_thrust_per_rotor_N=power_thrust,
            power_lift_N=power_thrust / layout.thrust_per_lift,
            max_lift_N=min(thrust, power_thrust) / layout.thrust_per_lift,
            max_hub_torque_N_m=rotors * blades.max_hub_moment_N_m(rotor.max_flap_angle_rad),
            max_flap_angle_rad=rotor.max_flap_angle_rad,
            max_tail_torque_N_m=tail,
            torque_coefficient=float(1.0 / (rotor.figure_of_merit * root * blades.speed_rad_s)),
            anti_torque_sign=0.0 if (tail is None or rotor.drag_torque) else float(rotor.spin_direction),
            shaft_z=float(np.mean([n_H[2] for _, n_H, _ in layout.lift_rotors])),
        )

    def drag_torque_N_m(self, thrust):
        """Q(T) = P(T)/Ω of one lift rotor at ``thrust`` N (any scalar type), N m."""
        thrust = maximum(thrust, _THRUST_FLOOR_N)
        return (
            self.torque_coefficient * thrust * drake_math.sqrt(thrust)
            if not isinstance(thrust, float)
            else self.torque_coefficient * thrust**1.5
        )

    def yaw_torque_bounds(self, thrust, scale: float = 1.0):
        """(lowest, highest) yaw torque command, N m about z_H, at ``thrust`` N per lift rotor
        (the generated lift's; any scalar type) with the limits times ``scale`` (a degraded
        rotor)."""
        if self.max_tail_torque_N_m is not None:
            tail = scale * self.max_tail_torque_N_m
            offset = self.anti_torque_sign * self.drag_torque_N_m(thrust) if self.anti_torque_sign else 0.0 * thrust
            return -tail - offset, tail - offset
        t_max = scale * self.max_thrust_per_rotor_N
        loaded = -maximum(-2.0 * thrust, -t_max + 0.0 * thrust)  # min(2T, T_max)
        relieved = maximum(2.0 * thrust - t_max, 0.0 * thrust)
        torque = self.shaft_z * maximum(self.drag_torque_N_m(loaded) - self.drag_torque_N_m(relieved), 0.0 * thrust)
        return -torque, torque


def limit_scale(windows: tuple[FaultWindow, ...], time) -> float:
    """The factor on the limits at ``time`` (s): the smallest magnitude of the active
    ``windows`` (a degraded rotor, fault injection; float time only), else 1."""
    t = float(time)
    return min([1.0] + [w.magnitude for w in windows if w.active(t)])


def scalar_value(x) -> float:
    """The float value of a float, AutoDiffXd or constant Expression."""
    if hasattr(x, "value"):
        return float(x.value())
    if hasattr(x, "Evaluate"):
        return float(x.Evaluate())
    return float(x)


def saturate_upper(value, limit):
    """min(value, limit) for any scalar type (float, AutoDiffXd, Expression)."""
    return min(value, limit) if isinstance(value, float) else drake_math.min(value, limit)


def saturate_norm(vector, limit):
    """``vector`` scaled down to the length ``limit`` when it is longer, for any scalar
    type: the direction kept (the disc tilts toward the commanded azimuth)."""
    squared = vector[0] * vector[0] + vector[1] * vector[1]
    if isinstance(squared, float):
        return vector if squared <= limit * limit else vector * (limit / np.sqrt(squared))
    # No square root of 0 (its AutoDiff derivative is NaN): the max picks limit² below the limit.
    return vector * (limit / np.sqrt(drake_math.max(squared, limit * limit)))


def drag_torque(rotor: RotorConfig, thrust):
    """Momentum-theory drag torque of a rotor giving ``thrust`` N: P/(FM Ω), N m
    (``rotor`` resolved: radius and speed set)."""
    area = np.pi * rotor.radius_m**2
    induced_power = thrust * np.sqrt(thrust / (2.0 * rotor.air_density_kg_m3 * area))
    return induced_power / (rotor.figure_of_merit * rotor.speed_rad_s)


def add_drag_and_damping(wrench, layout: RotorLayout, rotor: RotorConfig, thrust, w_H, v_H):
    """Adds the configured options to ``wrench`` ([τ; f] in H, modified and returned): each
    lift rotor's drag torque at ``thrust`` (N, per rotor), linear damping of the fuselage
    rotation ``w_H`` and translation ``v_H`` (in H)."""
    if rotor.drag_torque:
        for _, n_H, sign in layout.lift_rotors:
            wrench[:3] -= sign * drag_torque(rotor, thrust) * np.asarray(n_H)
    if rotor.rotational_damping_N_m_s > 0:
        wrench[:3] -= rotor.rotational_damping_N_m_s * w_H
    if rotor.translational_damping_N_s_m > 0:
        wrench[3:] -= rotor.translational_damping_N_s_m * v_H
    return wrench


def lumped_rotor_wrench(
    wrench_per_state, h_H, drag_axis_H, drag_coefficient, rotational_damping, translational_damping, x, s, hub_limit
):
    """The lumped rotor's wrench on the fuselage: ([τ; f] about Ho in H, the same in W),
    from the generated state ``x`` [lift, τx, τy, τz] and the fuselage state ``s``
    [rpy, p_WH, w_WH_W, v_WH_W]: ``wrench_per_state @ x`` (6×4), the gyroscopic
    ``−ω_H × h_H``, the drag torque ``−drag_coefficient · T^{3/2}`` about ``drag_axis_H``
    (T = the lift state times the thrust per lift folded into the coefficient; 0: off)
    and the linear damping of ω_H and v_H.

    ``hub_limit`` (N m; 0: none): what the hubs pass to the fuselage in roll and pitch,
    the generated hub torques plus the gyroscopic moment's x, y part (the spinning rotor's
    precession is carried by the hub too), is held to this length, its direction kept:
    with the command clipped to the limit, a body rate still cannot push the hub past it.
    A smooth-enough clip for every scalar type: the scale limit / √max(|m|², limit²), with
    max(a, b) = (a + b + |a − b|)/2 (no comparison, so Expression works too).

    Written once for every scalar type (NumPy object arrays for AutoDiffXd and
    Expression) and compiled with numba for float (``_LUMPED_ROTOR_WRENCH_FLOAT``): the
    1 kHz step pays one call instead of a dozen small NumPy operations."""
    sr, cr, sp, cp, sy, cy = np.sin(s[0]), np.cos(s[0]), np.sin(s[1]), np.cos(s[1]), np.sin(s[2]), np.cos(s[2])
    R = np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
    w_H = R[0] * 0.0  # 3 zeros of the scalar type
    v_H = R[0] * 0.0
    for i in range(3):
        w_H[i] = R[0, i] * s[6] + R[1, i] * s[7] + R[2, i] * s[8]
        v_H[i] = R[0, i] * s[9] + R[1, i] * s[10] + R[2, i] * s[11]
    wrench = np.concatenate((w_H, w_H)) * 0.0
    for i in range(6):
        wrench[i] = (
            wrench_per_state[i, 0] * x[0]
            + wrench_per_state[i, 1] * x[1]
            + wrench_per_state[i, 2] * x[2]
            + wrench_per_state[i, 3] * x[3]
        )
    # −ω × h: its roll/pitch part with the hub torques through the hubs, within the limit.
    hub_x = x[1] - (w_H[1] * h_H[2] - w_H[2] * h_H[1])
    hub_y = x[2] - (w_H[2] * h_H[0] - w_H[0] * h_H[2])
    if hub_limit > 0.0:
        squared, limit_squared = hub_x * hub_x + hub_y * hub_y, hub_limit * hub_limit
        scale = hub_limit / np.sqrt(0.5 * (squared + limit_squared + abs(squared - limit_squared)))
        hub_x, hub_y = hub_x * scale, hub_y * scale
    # Then the options (zero coefficients: off).
    wrench[0] = wrench[0] - x[1] + hub_x - rotational_damping * w_H[0]
    wrench[1] = wrench[1] - x[2] + hub_y - rotational_damping * w_H[1]
    wrench[2] = wrench[2] - (w_H[0] * h_H[1] - w_H[1] * h_H[0]) - rotational_damping * w_H[2]
    if drag_coefficient != 0.0:
        drag = drag_coefficient * x[0] * np.sqrt(x[0])
        for i in range(3):
            wrench[i] = wrench[i] - drag * drag_axis_H[i]
    for i in range(3):
        wrench[3 + i] = wrench[3 + i] - translational_damping * v_H[i]
    wrench_W = wrench * 0.0
    for i in range(3):
        wrench_W[i] = R[i, 0] * wrench[0] + R[i, 1] * wrench[1] + R[i, 2] * wrench[2]
        wrench_W[3 + i] = R[i, 0] * wrench[3] + R[i, 1] * wrench[4] + R[i, 2] * wrench[5]
    return wrench, wrench_W


_LUMPED_ROTOR_WRENCH_FLOAT = njit(cache=True)(lumped_rotor_wrench)


@TemplateSystem.define("RotorDynamics_")
def RotorDynamics_(T):

    class Impl(LeafSystem_[T]):
        """Lift and hub torques behind first-order lags, plus the rotor's gyroscopic torque.

        State: generated [lift (N, net force along z_H), roll torque, pitch torque, yaw torque
        (N m, frame H)]; each follows its command with a first-order lag of bandwidth
        ``lift_bandwidth_hz`` / ``torque_bandwidth_hz`` / ``yaw_bandwidth_hz``. Continuous
        (``time_step`` 0, analysis diagrams), or discrete with period ``time_step`` (a
        discrete plant's simulation): the lag's exact zero-order-hold discretisation
        ``x ← e^{−ωT} x + (1 − e^{−ωT}) u``, the same response at the samples.

        **Limits** (``rotor.limits``, ``RotorLimits``), applied to the commands before the
        lags, so the generated values stay inside them: the lift command to the smaller of
        the lift at the blades' stall loading and the lift the engine's power holds; the
        roll/pitch hub-torque command to the flap springs' moment at the flap stops (its
        length; the direction kept); the yaw-torque command to the tail rotor's range (or
        the Flettner's differential torque) at the generated lift. What the hubs pass on,
        the generated hub torques plus the gyroscopic moment's roll/pitch part, is held to
        the same hub limit (``lumped_rotor_wrench``). ``limit_windows`` (fault injection,
        simulation only) scale the limits down over their time windows (a degraded rotor).
        Output ``saturation`` (4): 1 where, now, the lift command is beyond the stall lift
        / the hub torque (command, or command plus gyroscopic moment) at its limit / the
        lift command beyond the power lift / the yaw command outside its range, else 0.

        Output ``spatial_force``: the wrench on the fuselage, about Ho, expressed in W:
        lift along each shaft at its hub; hub torques; yaw torque by the tail rotor's
        thrust at the tail hub (with its side force) or as a differential rotor torque;
        the gyroscopic torque ``-ω × h``; optionally the main rotor's drag torque and
        linear aerodynamic damping. Output ``wrench_H``: the same as [τ; f] in H.

        .. pydrake_system::

            name: RotorDynamics
            input_ports:
            - lift_command
            - hub_torque_command
            - yaw_torque_command
            - fuselage_state
            output_ports:
            - spatial_force
            - wrench_H
            - generated
            - saturation
        """

        def _construct(
            self,
            layout: RotorLayout,
            rotor: RotorConfig,
            time_step: float = 0.0,
            limit_windows: tuple[FaultWindow, ...] = (),
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            self._layout = layout
            self._time_step = float(time_step)
            self._rotor = rotor.for_airframe(layout.airframe)
            self.limits = RotorLimits.of(layout, rotor) if rotor.limits else None
            self._limit_windows = tuple(limit_windows)
            self._h_H = layout.angular_momentum_H(rotor)
            self._thrust_per_lift = layout.thrust_per_lift
            self._wrench_per_state = self._linear_wrench_map()
            self._wrench_coefficients = self._option_coefficients()
            self._wrench = _LUMPED_ROTOR_WRENCH_FLOAT if T is float else lumped_rotor_wrench
            self._applied = AppliedWrench(T, [(layout.fuselage_body_index, np.zeros(3))])
            two_pi = 2.0 * np.pi
            self._rates = (
                np.array(
                    [
                        rotor.lift_bandwidth_hz,
                        rotor.torque_bandwidth_hz,
                        rotor.torque_bandwidth_hz,
                        rotor.yaw_bandwidth_hz,
                    ]
                )
                * two_pi
            )
            self._lift_port = self.DeclareVectorInputPort("lift_command", 1)
            self._hub_port = self.DeclareVectorInputPort("hub_torque_command", 2)
            self._yaw_port = self.DeclareVectorInputPort("yaw_torque_command", 1)
            self._fuselage_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
            if self._time_step > 0.0:
                state_index = self.DeclareDiscreteState(4)
                self._decay = np.exp(-self._rates * self._time_step)
                self._gain = 1.0 - self._decay
                self.DeclarePeriodicDiscreteUpdateEvent(self._time_step, 0.0, self._discrete_update)
                state_ticket = self.xd_ticket()
            else:
                state_index = self.DeclareContinuousState(4)
                state_ticket = self.xc_ticket()
            self._state_index = state_index
            # The hub limit in the wrench follows the fault windows' time.
            state_only = {state_ticket, self._fuselage_port.ticket(), self.time_ticket()}
            self.DeclareAbstractOutputPort(
                "spatial_force",
                lambda: Value[List[ExternallyAppliedSpatialForce_[T]]]([]),
                self._calc_spatial_force,
                prerequisites_of_calc=state_only,
            )
            self.DeclareVectorOutputPort("wrench_H", 6, self._calc_wrench_H, prerequisites_of_calc=state_only)
            self.DeclareStateOutputPort("generated", state_index)
            self.DeclareVectorOutputPort(
                "saturation",
                len(LIMIT_NAMES),
                self._calc_saturation,
                prerequisites_of_calc={
                    self._lift_port.ticket(),
                    self._hub_port.ticket(),
                    self._yaw_port.ticket(),
                    state_ticket,
                    self._fuselage_port.ticket(),
                    self.time_ticket(),
                },
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self, other._layout, other._rotor, other._time_step, other._limit_windows, converter=converter
            )

        def _scale(self, context) -> float:
            """The factor on the limits at the context's time (fault windows), 1 without."""
            return limit_scale(self._limit_windows, context.get_time()) if self._limit_windows else 1.0

        def _command(self, context, generated=None):
            """The commands [lift, τx, τy, τz], saturated (``RotorLimits``); ``generated``: the
            state, if the caller has it."""
            lift, hub = self._lift_port.Eval(context), self._hub_port.Eval(context)
            yaw = self._yaw_port.Eval(context)
            if self.limits is None:
                return np.concatenate([lift, hub, yaw])
            scale = self._scale(context)
            x = self.generated(context) if generated is None else generated
            low, high = self.limits.yaw_torque_bounds(self._thrust_per_lift * x[0], scale)
            # One array of the four (a concatenation of lists costs more at every step).
            hub = saturate_norm(hub, scale * self.limits.max_hub_torque_N_m)
            return np.array(
                [
                    saturate_upper(lift[0], scale * self.limits.max_lift_N),
                    hub[0],
                    hub[1],
                    saturate_upper(saturate_lower(yaw[0], low), high),
                ]
            )

        def limits_binding(self, context) -> list[str]:
            """Which limits bind in this system's ``context`` (LIMIT_NAMES, float values):
            "lift" / "power" (the lift command at or beyond the stall / power lift),
            "hub_torque" (the command, or the command plus the gyroscopic moment, at the hub
            limit), "yaw_torque" (the yaw command at or outside its range); the trim reports it."""
            if self.limits is None:
                return []
            scale, limits = self._scale(context), self.limits
            lift = scalar_value(self._lift_port.Eval(context)[0])
            hub = np.array([scalar_value(v) for v in self._hub_port.Eval(context)])
            yaw = scalar_value(self._yaw_port.Eval(context)[0])
            x = np.array([scalar_value(v) for v in self.generated(context)])
            s = np.array([scalar_value(v) for v in self._fuselage_port.Eval(context)])
            _, w_H = body_rates(s)
            through_hub = x[1:3] + (skew(self._h_H) @ w_H)[:2]  # generated + (−ω × h)
            hub_limit = scale * limits.max_hub_torque_N_m * (1.0 - 1e-9)
            low, high = (scalar_value(v) for v in limits.yaw_torque_bounds(self._thrust_per_lift * x[0], scale))
            margin = 1e-9 * max(abs(low), abs(high), 1.0)
            binding = dict(
                lift=lift >= scale * limits.stall_lift_N * (1.0 - 1e-9),
                hub_torque=max(float(np.linalg.norm(hub)), float(np.linalg.norm(through_hub))) >= hub_limit,
                power=lift >= scale * limits.power_lift_N * (1.0 - 1e-9),
                yaw_torque=not (low + margin < yaw < high - margin),
            )
            return [name for name in LIMIT_NAMES if binding[name]]

        def _calc_saturation(self, context, output):
            binding = self.limits_binding(context)
            output.SetFromVector([1.0 if name in binding else 0.0 for name in LIMIT_NAMES])

        def generated(self, context) -> np.ndarray:
            """The generated [lift, τx, τy, τz] (the state, continuous or discrete)."""
            if self._time_step > 0.0:
                return context.get_discrete_state(self._state_index).CopyToVector()
            return context.get_continuous_state_vector().CopyToVector()

        def set_generated(self, context, value) -> None:
            """Sets the generated [lift, τx, τy, τz] in this system's ``context``."""
            if self._time_step > 0.0:
                context.SetDiscreteState(self._state_index, np.asarray(value, float))
            else:
                context.SetContinuousState(np.asarray(value, float))

        def _discrete_update(self, context, state):
            x = context.get_discrete_state(self._state_index).get_value()
            state.get_mutable_vector(self._state_index).SetFromVector(
                self._decay * x + self._gain * self._command(context, x)
            )

        def _linear_wrench_map(self) -> np.ndarray:
            """(6, 4): [τ; f] in H per unit of each generated state [lift, τx, τy, τz].

            Lift along each shaft at its hub (with its moment about Ho), the hub
            torques, and the yaw torque: by the tail rotor's thrust at the tail hub
            (with its side force and that force's roll/pitch moments) or directly.
            """
            W = np.zeros((6, 4))
            for p_H, n_H, _ in self._layout.lift_rotors:
                f = self._thrust_per_lift * np.asarray(n_H)
                W[3:, 0] += f
                W[:3, 0] += np.cross(p_H, f)
            W[0, 1] = W[1, 2] = 1.0
            W[:, 3] = self._layout.yaw_wrench_per_torque()
            return W

        def _option_coefficients(self) -> tuple:
            """(drag axis in H (3), drag coefficient (N m per N^{3/2} of lift; 0: off),
            rotational damping (N m s/rad), translational damping (N s/m)) for
            ``lumped_rotor_wrench``: ``add_drag_and_damping``'s options folded into numbers."""
            rotor, axis, coefficient = self._rotor, np.zeros(3), 0.0
            if rotor.drag_torque:
                for _, n_H, sign in self._layout.lift_rotors:
                    axis += sign * np.asarray(n_H)
                # drag_torque(k T) = k^{3/2} drag_torque(T) for the per-rotor thrust k·lift.
                coefficient = float(drag_torque(rotor, 1.0)) * self._thrust_per_lift**1.5
            return axis, coefficient, float(rotor.rotational_damping_N_m_s), float(rotor.translational_damping_N_s_m)

        def quasi_steady_rate_moment_H(self, thrust: float) -> np.ndarray:
            """C (3×3, N m s/rad): the rotor's moment about Ho (in H) per body rate (in H):
            the gyroscope's −ω × h = [h×] ω, whatever the thrust (N per rotor; the
            flapping model's C depends on it); without the damping options."""
            return skew(self._h_H)

        def DoCalcTimeDerivatives(self, context, derivatives):
            if self._time_step > 0.0:
                return
            x = context.get_continuous_state_vector().CopyToVector()
            derivatives.get_mutable_vector().SetFromVector(self._rates * (self._command(context) - x))

        def wrenches(self, context):
            """([τ; f] about Ho in H, the same in W) from the generated state and the
            fuselage motion (``lumped_rotor_wrench``, the hub limit at the context's time)."""
            x = self.generated(context)
            s = np.asarray(self._fuselage_port.Eval(context))
            hub_limit = 0.0 if self.limits is None else self._scale(context) * self.limits.max_hub_torque_N_m
            return self._wrench(self._wrench_per_state, self._h_H, *self._wrench_coefficients, x, s, hub_limit)

        def _calc_wrench_H(self, context, output):
            output.SetFromVector(self.wrenches(context)[0])

        def _calc_spatial_force(self, context, output):
            _, wrench_W = self.wrenches(context)
            self._applied.write(output, wrench_W)

    return Impl


RotorDynamics = RotorDynamics_[None]
