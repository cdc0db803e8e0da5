"""Helicopter controllers: position loop, orientation loop (paper Fig. 4), yaw loop, compensator C.

Angles are Drake roll-pitch-yaw (R_WH = Rz(yaw) Ry(pitch) Rx(roll)); body rates u are
the fuselage angular velocity in H. The fuselage state input is the plant's airframe
state [rpy, p_WH, w_WH_W, v_WH_W] (12).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from aerial_manip.control.nominal import NUMERIC_SCALARS, NominalModel
from aerial_manip.core.config import HelicopterControlConfig, Scenario
from aerial_manip.core.frames import (
    FUSELAGE_STATE_SIZE,
    body_rates,
    cross3,
    euler_rates_to_body_rates,
    rotation_WH,
    wrap_angle,
    yaw_rate_from_body_rates,
)
from aerial_manip.physics.rotor import rotor_layout
from aerial_manip.physics.rotor_flapping import rotor_dynamics


@dataclass(frozen=True)
class HelicopterModel:
    """What blocks D and C know of the helicopter alone (nominal, from the model)."""

    # Total take-off mass incl. arm, kg (the position loop's mass without C).
    total_mass_kg: float
    # The helicopter alone (the airframe model, without arm and gripper), kg: the position
    # loop's mass with C, which measures the arm's force instead of modelling it.
    helicopter_mass_kg: float
    # Fuselage (helicopter alone) inertia about its CoM Ho, in H, kg m² (3x3, row-major).
    inertia_H: tuple[float, ...]
    # C_r, the rotor's quasi-steady rate-moment matrix at hover: the moment about Ho on
    # the fuselage per body rate, both in H, N m s/rad (3x3, row-major). Lumped rotor:
    # [h×] (−ω × h = h × ω); flapping: FlappingRotorDynamics.quasi_steady_rate_moment_H.
    rotor_rate_moment_H: tuple[float, ...]
    # Pose of the F/T frame m in H: rotation (3x3, row-major) and position, m.
    R_Hm: tuple[float, ...]
    p_Hm_H: tuple[float, float, float]
    gravity_m_s2: float

    @staticmethod
    def from_plant(am, scenario: Scenario) -> "HelicopterModel":
        """From the plant of ``am`` and the rotor the controllers know: ``scenario.rotor``,
        or its lumped form with ``helicopter_control.decoupling_rotor_model: lumped``;
        C_r at the hover thrust (the flying system's weight)."""
        plant = am.plant
        context = am.default_context
        X_Hm = am.X_Hm
        inertia = am.fuselage.default_rotational_inertia().CopyToFullMatrix3()
        # The flying system only: the scene (pole, fixing) is not carried.
        mass = float(plant.CalcTotalMass(context, [am.airframe] + am.arm_and_gripper_instances()))
        rotor = scenario.rotor
        if scenario.helicopter_control.decoupling_rotor_model == "lumped":
            rotor = dataclasses.replace(rotor, model="lumped")
        layout = rotor_layout(am, rotor)
        thrust = mass * scenario.gravity_m_s2 * layout.thrust_per_lift
        rate_moment = rotor_dynamics(layout, rotor).quasi_steady_rate_moment_H(thrust)
        return HelicopterModel(
            total_mass_kg=mass,
            helicopter_mass_kg=float(plant.CalcTotalMass(context, [am.airframe])),
            inertia_H=tuple(inertia.ravel()),
            rotor_rate_moment_H=tuple(np.asarray(rate_moment, float).ravel()),
            R_Hm=tuple(X_Hm.rotation().matrix().ravel()),
            p_Hm_H=tuple(X_Hm.translation()),
            gravity_m_s2=scenario.gravity_m_s2,
        )

    # Cached: the controllers read them at every evaluation (a frozen dataclass
    # still lets cached_property fill the instance dict).
    @cached_property
    def I(self) -> np.ndarray:
        return np.reshape(self.inertia_H, (3, 3))

    @cached_property
    def rotor_rate_moment(self) -> np.ndarray:
        """C_r (3×3, N m s/rad)."""
        return np.reshape(self.rotor_rate_moment_H, (3, 3))

    @cached_property
    def h_rotor(self) -> np.ndarray:
        """The rotor's effective angular momentum, kg m²/s in H: h with [h×] the skew part
        of C_r (its off-axis, gyroscopic part; the lumped rotor's h exactly)."""
        C = self.rotor_rate_moment
        return 0.5 * np.array([C[2, 1] - C[1, 2], C[0, 2] - C[2, 0], C[1, 0] - C[0, 1]])

    @cached_property
    def rotor_rate_damping(self) -> np.ndarray | None:
        """C_r − [h×], the symmetric (on-axis damping) part of C_r, N m s/rad; None when it
        is zero (the lumped rotor)."""
        C = self.rotor_rate_moment
        symmetric = 0.5 * (C + C.T)
        return symmetric if np.any(symmetric != 0.0) else None


def rotor_rate_torque(model: HelicopterModel, u, fuselage_momentum=None):
    """−C_r u = u × (h + I u) − S u (N m, in H): the torque that cancels the rotor's moment
    per body rate ``u`` (S = ``rotor_rate_damping``). ``fuselage_momentum`` (I u, or
    None) joins h in the one cross product, so that block D of the lumped rotor is the
    textbook τ = I u̇ + u × (I u + h) to the last bit."""
    momentum = model.h_rotor if fuselage_momentum is None else fuselage_momentum + model.h_rotor
    torque = cross3(u, momentum)
    if model.rotor_rate_damping is not None:
        torque = torque - model.rotor_rate_damping @ u
    return torque


def inverse_rotational_dynamics(model: HelicopterModel, u, u_dot_desired):
    """Block D: hub torque (H) that gives the helicopter alone, with its rotor, the angular
    acceleration ``u_dot_desired``: τ = I u̇_d + u × (I u) − C_r u.

    Lumped rotor: −C_r u = u × h, the gyroscopic term. Flapping rotor: D cancels the
    whole quasi-steady rate moment C_r, its off-axis (gyroscopic) part and its on-axis
    rate damping: cancelling only the off-axis part leaves the discs' roll/pitch damping
    in the rate loop and lowers the phase cycle's damping below that of the loop the gains
    were tuned on; cancelling all of C_r gives that loop back, at the cost of a little
    cross-coupling. The lumped D on the flapping rotor (``decoupling_rotor_model:
    lumped``) feeds back the whole gyroscope, which the discs reduce by an order of
    magnitude, and destabilises the main–tail (notebook 07 compares the two).
    """
    I = model.I
    return I @ u_dot_desired + rotor_rate_torque(model, u, I @ u)


@TemplateSystem.define("PositionController_")
def PositionController_(T):

    class Impl(LeafSystem_[T]):
        """Position loop: desired acceleration ``a = k_p (p_d − p) − k_v v`` (paper sec. II),
        turned into the lift and the desired roll/pitch with eqs. (4)–(5) in 3-D:
        the lift vector ``f = m (a + g ẑ)`` in the heading frame gives
        ``pitch_d = atan2(f_x, f_z)``, ``roll_d = atan2(−f_y, √(f_x² + f_z²))``, ``F = |f|``.

        Without C, m is the total mass (the hanging arm's weight carried statically). With C
        (the dynamical coupling of sec. IV, which "feeds the measured resultant force and the
        torque between the manipulator and the fuselage directly to the actuators of the main
        rotor blades"), the vertical part of the lift vector is that of the helicopter alone
        plus the measured vertical force: ``f_z = m_H (a_z + g) − (R_WH F_inter)_z`` (input
        ``interaction_force``: the arm's force on the fuselage, in H, from the F/T sensor),
        so a pull on a jammed pole does not sink the helicopter; the horizontal part stays
        ``m a_xy`` (the measured horizontal force would tilt the helicopter against every
        arm motion, which C's torque part is there to keep the attitude from).

        With ``k_i_1_s3`` > 0 the law is PID: ``a = k_p e + k_i z − k_v v`` with the integral
        state z (3, m s, in W) of the error e = p_d − p, each axis' error clipped to
        ``integral_error_limit_m`` and z held within ``integral_limit_m_s2 / k_i`` (so the
        integral's acceleration stays within ± integral_limit_m_s2), and z frozen while the
        measured speed is at or above ``integral_speed_limit_m_s`` (anti-windup: a hover's
        offset is integrated, a moving target's lag is not). z is
        continuous (ż = clip(e)) when ``integral_period_s`` is 0, else discrete, updated
        every ``integral_period_s`` (the loop's sample period: z ← z + h clip(e)). With
        k_i = 0 (the default, the paper's law) the system has no state.

        .. pydrake_system::

            name: PositionController
            input_ports:
            - fuselage_state
            - position_target
            - interaction_force (with compensator only)
            output_ports:
            - lift_command
            - attitude_target
            - acceleration_target
        """

        def _construct(
            self, model: HelicopterModel, gains: HelicopterControlConfig, integral_period_s: float = 0.0, converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            self._model, self._gains, self._integral_period_s = model, gains, integral_period_s
            self._state_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
            self._target_port = self.DeclareVectorInputPort("position_target", 3)
            inputs = {self._state_port.ticket(), self._target_port.ticket()}
            self._integral = None  # "continuous", "discrete" or None (no integral action)
            if gains.k_i_1_s3 > 0.0:
                if integral_period_s > 0.0:
                    self.DeclareDiscreteState(3)
                    self.DeclarePeriodicDiscreteUpdateEvent(integral_period_s, 0.0, self._update_integral)
                    self._integral = "discrete"
                    inputs.add(self.all_state_ticket())
                else:
                    self.DeclareContinuousState(3)
                    self._integral = "continuous"
                    inputs.add(self.all_state_ticket())
                self._z_limit = gains.integral_limit_m_s2 / gains.k_i_1_s3
            self._force_port = None
            if gains.compensator:
                self._force_port = self.DeclareVectorInputPort("interaction_force", 3)
                inputs.add(self._force_port.ticket())
            # The three outputs share one computation per context.
            self._lift_cache = self.DeclareCacheEntry(
                description="acceleration and lift vector",
                value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_lift_cache),
                prerequisites_of_calc=inputs,
            )
            cached = {self._lift_cache.ticket()}
            self.DeclareVectorOutputPort("lift_command", 1, self._calc_lift, prerequisites_of_calc=cached)
            self.DeclareVectorOutputPort("attitude_target", 2, self._calc_attitude, prerequisites_of_calc=cached)
            self.DeclareVectorOutputPort(
                "acceleration_target", 3, self._calc_acceleration, prerequisites_of_calc=cached
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._model, other._gains, other._integral_period_s, converter=converter)

        def continuous_state_names(self):
            """Names of the continuous state: the position error's integral along W x, y, z (m s)."""
            return ["integral_x", "integral_y", "integral_z"]

        def _clipped_error(self, context):
            """The error the integral integrates: clipped, and zero while the helicopter
            moves at or above the speed limit."""
            s = self._state_port.Eval(context)
            limit = self._gains.integral_error_limit_m
            e = np.clip(self._target_port.Eval(context) - s[3:6], -limit, limit)
            speed_squared = s[9] * s[9] + s[10] * s[10] + s[11] * s[11]
            return e if speed_squared < self._gains.integral_speed_limit_m_s**2 else 0.0 * e

        def _integral_state(self, context):
            if self._integral == "continuous":
                return context.get_continuous_state_vector().CopyToVector()
            return context.get_discrete_state_vector().CopyToVector()

        def DoCalcTimeDerivatives(self, context, derivatives):
            if self._integral != "continuous":  # Drake calls it with no continuous state too
                return
            z, e = self._integral_state(context), self._clipped_error(context)
            # Held at its bound while the error pushes it further (anti-windup).
            held = ((z >= self._z_limit) & (e > 0)) | ((z <= -self._z_limit) & (e < 0))
            derivatives.get_mutable_vector().SetFromVector(np.where(held, 0.0 * e, e))

        def _update_integral(self, context, discrete_state):
            z = self._integral_state(context) + self._integral_period_s * self._clipped_error(context)
            discrete_state.set_value(np.clip(z, -self._z_limit, self._z_limit))

        def _calc_lift_cache(self, context, value):
            s = self._state_port.Eval(context)
            error = self._target_port.Eval(context) - s[3:6]
            a = self._gains.k_p_1_s2 * error - self._gains.k_v_1_s * s[9:12]
            if self._integral is not None:
                a = a + self._gains.k_i_1_s3 * self._integral_state(context)
            if self._force_port is None:
                m = self._model.total_mass_kg
                f_x, f_y, f_z = m * a[0], m * a[1], m * (a[2] + self._model.gravity_m_s2)
            else:
                m = self._model.total_mass_kg
                F_z = (rotation_WH(s[0:3]) @ self._force_port.Eval(context))[2]
                f_x, f_y = m * a[0], m * a[1]
                f_z = self._model.helicopter_mass_kg * (a[2] + self._model.gravity_m_s2) - F_z
            c, sn = np.cos(s[2]), np.sin(s[2])
            value.set_value((a, (c * f_x + sn * f_y, -sn * f_x + c * f_y, f_z)))

        def acceleration(self, context):
            """Desired acceleration a (in W), m/s²."""
            return self._lift_cache.Eval(context)[0]

        def lift_vector_heading(self, context):
            """Lift vector f = m (a + g ẑ) in the heading frame (yawed W), N."""
            return self._lift_cache.Eval(context)[1]

        def _calc_lift(self, context, output):
            f = self.lift_vector_heading(context)
            output.SetFromVector([np.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])])

        def _calc_attitude(self, context, output):
            f = self.lift_vector_heading(context)
            pitch = np.arctan2(f[0], f[2])
            roll = np.arctan2(-f[1], np.sqrt(f[0] * f[0] + f[2] * f[2]))
            output.SetFromVector([roll, pitch])

        def _calc_acceleration(self, context, output):
            output.SetFromVector(self.acceleration(context))

    return Impl


# float and AutoDiffXd only: a symbolic MultibodyPlant inside would make Drake's
# feedthrough inspection (and every symbolic use) intractably slow.
@TemplateSystem.define("AttitudeController_", T_list=NUMERIC_SCALARS)
def AttitudeController_(T):

    class Impl(LeafSystem_[T]):
        """Roll/pitch loop of Fig. 4: ``u_d = Q⁻¹ K_q (q_d − q)``, ``u̇_d = K_u (u_d − u)``,
        then a decoupling block turns u̇_d into hub torques (N m, in H):

        - ``none``: ``τ = diag(I) u̇_d``, no decoupling;
        - ``D``: inverse rotational dynamics of the helicopter alone, with the rotor's
          rate moment (``inverse_rotational_dynamics``: the gyroscopic term of the lumped
          rotor, the quasi-steady flapping response of the flapping one);
        - ``D_tilde``: inverse dynamics of the whole system (nominal helicopter + arm at
          the measured arm configuration, arm joints not accelerating, fuselage at the
          position loop's ``acceleration_target``), plus the same rotor term.

        With the compensator, its torque T_r (input ``compensation_torque``) is
        subtracted. Yaw is not controlled here (YawController); in ``u_d`` the yaw rate
        is the measured one.

        .. pydrake_system::

            name: AttitudeController
            input_ports:
            - fuselage_state
            - attitude_target
            - arm_state (D_tilde only)
            - acceleration_target (D_tilde only)
            - compensation_torque (with compensator only)
            output_ports:
            - hub_torque_command
        """

        def _construct(
            self,
            model: HelicopterModel,
            gains: HelicopterControlConfig,
            scenario: Scenario | None = None,
            open_loop: bool = False,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            self._model, self._gains, self._scenario = model, gains, scenario
            self._open_loop = open_loop
            self._state_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
            self._target_port = self.DeclareVectorInputPort("attitude_target", 2)
            if open_loop:
                # Loops opened (for step tests): u̇_d (roll, pitch; rad/s²) comes straight in.
                self._open_loop_port = self.DeclareVectorInputPort("angular_acceleration_command", 2)
            self._nominal = None
            if gains.decoupling == "D_tilde":
                if scenario is None:
                    raise ValueError(
                        "helicopter_control.decoupling: D_tilde needs the scenario (nominal whole-system model)"
                    )
                self._nominal = NominalModel(scenario, T)
                self._arm_port = self.DeclareVectorInputPort("arm_state", 14)
                self._accel_port = self.DeclareVectorInputPort("acceleration_target", 3)
            self._compensation_port = None
            if gains.compensator:
                self._compensation_port = self.DeclareVectorInputPort("compensation_torque", 3)
            self.DeclareVectorOutputPort(
                "hub_torque_command", 2, self._calc_torque, prerequisites_of_calc={self.all_input_ports_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._model, other._gains, other._scenario, other._open_loop, converter=converter)

        def desired_angular_acceleration(self, context):
            """(u̇_d in H, u, R_WH, state): the Fig. 4 cascade up to the block D."""
            s = self._state_port.Eval(context)
            R_WH, u = body_rates(s)
            target = self._target_port.Eval(context)
            k_q, k_u = self._gains.k_q_1_s, self._gains.k_u_1_s
            rpy_dot_d = [k_q * (target[0] - s[0]), k_q * (target[1] - s[1]), yaw_rate_from_body_rates(s[0:3], u)]
            u_d = euler_rates_to_body_rates(s[0:3], rpy_dot_d)
            u_dot_d = np.array([k_u * (u_d[0] - u[0]), k_u * (u_d[1] - u[1]), 0.0 * u[2]])
            if self._open_loop:
                command = self._open_loop_port.Eval(context)
                u_dot_d = np.array([command[0], command[1], 0.0 * u[2]])
            return u_dot_d, u, R_WH, s

        def _calc_torque(self, context, output):
            u_dot_d, u, R_WH, s = self.desired_angular_acceleration(context)
            decoupling = self._gains.decoupling
            if decoupling == "none":
                torque = np.diag(self._model.I) * u_dot_d
            elif decoupling == "D":
                torque = inverse_rotational_dynamics(self._model, u, u_dot_d)
            else:
                self._nominal.set_state(s, self._arm_port.Eval(context))
                generalized = self._nominal.fuselage_inverse_dynamics(R_WH @ u_dot_d, self._accel_port.Eval(context))
                torque = R_WH.T @ generalized[:3] + rotor_rate_torque(self._model, u)
            if self._compensation_port is not None:
                torque = torque - self._compensation_port.Eval(context)
            output.SetFromVector(torque[:2])

    return Impl


@TemplateSystem.define("YawController_")
def YawController_(T):

    class Impl(LeafSystem_[T]):
        """Fast yaw loop: ``r_d = k_yaw (ψ_d − ψ)`` (through Q⁻¹), ``ṙ_d = k_yaw_rate (r_d − r)``,
        yaw torque = z row of block D (``none``: ``I_zz ṙ_d``), minus the compensator's
        z torque when C is on. Input ``yaw_target`` (rad) may come from the manipulator
        controller (8-DoF mode).

        .. pydrake_system::

            name: YawController
            input_ports:
            - fuselage_state
            - yaw_target
            - compensation_torque (with compensator only)
            output_ports:
            - yaw_torque_command
        """

        def _construct(self, model: HelicopterModel, gains: HelicopterControlConfig, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._model, self._gains = model, gains
            self._state_port = self.DeclareVectorInputPort("fuselage_state", FUSELAGE_STATE_SIZE)
            self._target_port = self.DeclareVectorInputPort("yaw_target", 1)
            self._compensation_port = None
            if gains.compensator:
                self._compensation_port = self.DeclareVectorInputPort("compensation_torque", 3)
            self.DeclareVectorOutputPort(
                "yaw_torque_command", 1, self._calc_torque, prerequisites_of_calc={self.all_input_ports_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._model, other._gains, converter=converter)

        def _calc_torque(self, context, output):
            s = self._state_port.Eval(context)
            _, u = body_rates(s)
            yaw_error = self._target_port.Eval(context)[0] - s[2]
            # Wrap the error to (-π, π] so a target across ±π turns the short way.
            yaw_error = wrap_angle(yaw_error)
            rpy_dot_d = [0.0 * s[0], 0.0 * s[0], self._gains.k_yaw_1_s * yaw_error]
            r_d = euler_rates_to_body_rates(s[0:3], rpy_dot_d)[2]
            r_dot_d = self._gains.k_yaw_rate_1_s * (r_d - u[2])
            u_dot_d = np.array([0.0 * r_dot_d, 0.0 * r_dot_d, r_dot_d])
            if self._gains.decoupling == "none":
                torque = self._model.I[2, 2] * r_dot_d
            else:
                torque = inverse_rotational_dynamics(self._model, u, u_dot_d)[2]
            if self._compensation_port is not None:
                torque = torque - self._compensation_port.Eval(context)[2]
            output.SetFromVector([torque])

    return Impl


@TemplateSystem.define("Compensator_")
def Compensator_(T):

    class Impl(LeafSystem_[T]):
        """Compensator C (paper sec. IV): ``T_r = F_inter × p_m-cm + T_inter`` in H, N m, for
        the attitude and yaw loops; and ``F_inter`` in H (output ``interaction_force``), N,
        for the position loop's lift.

        The F/T wrench ``[T_inter; F_inter]`` (in m) is the arm's action on the fuselage
        at m; ``p_m-cm`` runs from m to the centre of mass about which block D writes the
        rotational dynamics. Block D is that of the helicopter alone, so the point is the
        helicopter's CoM Ho (the paper says "CoG of the system"; with D about Ho, only Ho
        makes T_r the exact torque of the arm on the fuselage).

        .. pydrake_system::

            name: Compensator
            input_ports:
            - ft_wrench
            output_ports:
            - compensation_torque
            - interaction_force
        """

        def _construct(self, model: HelicopterModel, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._model = model
            self._R_Hm = np.reshape(model.R_Hm, (3, 3))
            self._p_m_cm_H = -np.asarray(model.p_Hm_H)
            self._wrench_port = self.DeclareVectorInputPort("ft_wrench", 6)
            self.DeclareVectorOutputPort(
                "compensation_torque", 3, self._calc, prerequisites_of_calc={self.all_input_ports_ticket()}
            )
            self.DeclareVectorOutputPort(
                "interaction_force", 3, self._calc_force, prerequisites_of_calc={self.all_input_ports_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._model, converter=converter)

        def _calc(self, context, output):
            wrench_m = self._wrench_port.Eval(context)
            T_inter_H = self._R_Hm @ wrench_m[:3]
            F_inter_H = self._R_Hm @ wrench_m[3:]
            output.SetFromVector(cross3(F_inter_H, self._p_m_cm_H) + T_inter_H)

        def _calc_force(self, context, output):
            output.SetFromVector(self._R_Hm @ self._wrench_port.Eval(context)[3:])

    return Impl


PositionController = PositionController_[None]
AttitudeController = AttitudeController_[None]
YawController = YawController_[None]
Compensator = Compensator_[None]
